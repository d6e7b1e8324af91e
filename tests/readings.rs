//! Issue 14: the readings of the paper's text as scene options (the angle of Eq. 9, fixed-step
//! contacts, exclusion, the surface, the release at rest), the readings and sensitivity
//! studies, the lead and the published regressions in the report.

mod common;

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use saltation::collision::pair::AngleLaw;
use saltation::scene::{Scene, SceneError};
use saltation::sim::simulate_scene;
use saltation::studies::{readings, reproduce, sensitivity, NoProgress};

/// Two grains released at the same height moving at each other (list schedule), the paper's
/// collision model with `extra` collision keys.
fn head_on(extra: &str) -> String {
    format!(
        r#"
seed = 3
duration = 0.05
[flow]
shear_velocity = 0.0429
[grains]
diameter = 0.006
density = 2650.0
[grains.release]
schedule = "list"
[[grains.release.grain]]
t = 0.0
x = 0.0
height = 3.0
u = 0.5
[[grains.release.grain]]
t = 0.0
x = 0.03
height = 3.0
u = -0.5
[collision]
model = "paper"
{extra}
"#
    )
}

fn refused(text: &str) -> SceneError {
    Scene::from_toml(text).expect_err("refused")
}

/// Each new key is checked: an unknown value names the field and the allowed values; an
/// impossible combination names both fields.
#[test]
fn reading_keys_are_validated() {
    let e = refused(&head_on("angle = \"cosine\"")).to_string();
    assert!(
        e.contains("collision.angle") && e.contains("sin2_density"),
        "{e}"
    );
    let e = refused(&head_on("exclusion = \"none\"")).to_string();
    assert!(
        e.contains("collision.exclusion") && e.contains("collision.contact"),
        "{e}"
    );
    let e = refused(&head_on("check_interval = 1e-3")).to_string();
    assert!(e.contains("collision.check_interval"), "{e}");
    let e = refused(&head_on("contact = \"fixed_step\"\ncheck_interval = 0.0")).to_string();
    assert!(
        e.contains("collision.check_interval") && e.contains("1e-6"),
        "{e}"
    );
    let e = refused(&head_on("contact = \"sometimes\"")).to_string();
    assert!(
        e.contains("collision.contact") && e.contains("fixed_step"),
        "{e}"
    );
    let geometric = head_on("").replace("model = \"paper\"", "model = \"geometric\"");
    let e = refused(&format!("{geometric}angle = \"uniform\"\n")).to_string();
    assert!(
        e.contains("collision.angle") && e.contains("geometric"),
        "{e}"
    );
    let no_depth = head_on("").replace("[flow]\n", "[flow]\nsurface = \"absent\"\n");
    let e = refused(&no_depth).to_string();
    assert!(
        e.contains("flow.surface") && e.contains("flow.depth"),
        "{e}"
    );
    let bad = head_on("").replace("[flow]\n", "[flow]\ndepth = 0.05\nsurface = \"foam\"\n");
    let e = refused(&bad).to_string();
    assert!(
        e.contains("flow.surface") && e.contains("reflecting"),
        "{e}"
    );
    // Without a collision model none of them may be given.
    let e =
        refused(&head_on("angle = \"uniform\"").replace("model = \"paper\"", "model = \"none\""))
            .to_string();
    assert!(e.contains("collision"), "{e}");
}

/// The filled-in scene echoes every reading key with its default.
#[test]
fn defaults_are_echoed() {
    let s = Scene::from_toml(&head_on("")).unwrap();
    let c = &s.file.collision;
    assert_eq!(c.angle.as_deref(), Some("sin2_cdf"));
    assert_eq!(c.contact.as_deref(), Some("located"));
    assert_eq!(c.exclusion.as_deref(), Some("until_separated"));
    assert_eq!(c.check_interval, None);
    let s = Scene::from_toml(&head_on("contact = \"fixed_step\"")).unwrap();
    assert_eq!(s.file.collision.check_interval, Some(1e-3));
    // The echoed file validates to the same scene.
    assert_eq!(s.file.validate().unwrap(), s);
}

/// `sin2_density`: φ' = Φπ has the density (2/π) sin²φ on [0, π], whose distribution function
/// is (φ − sin φ cos φ)/π (analytic); `uniform`: Φ uniform on [−1/2, 1/2]. KS statistics of
/// 20 000 draws below the 1 % critical value 1.63/√n, and each law rejected by the other's
/// test.
#[test]
fn angle_readings_follow_their_laws() {
    let n = 20_000;
    let pi = std::f64::consts::PI;
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let dens: Vec<f64> = (0..n)
        .map(|_| AngleLaw::Sin2Density.sample(&mut rng) * pi)
        .collect();
    assert!(dens.iter().all(|p| (0.0..=pi).contains(p)));
    let f_dens = |x: f64| (x - x.sin() * x.cos()) / pi;
    let crit = 1.63 / (n as f64).sqrt();
    assert!(common::ks(dens.clone(), f_dens) < crit);
    assert!(common::ks(dens, |x| x / pi) > 0.05);
    let unif: Vec<f64> = (0..n).map(|_| AngleLaw::Uniform.sample(&mut rng)).collect();
    assert!(common::ks(unif.clone(), |x| (x + 0.5).clamp(0.0, 1.0)) < crit);
    // The default law through the same interface is today's sample_phi (same stream, same
    // draws).
    let (mut r1, mut r2) = (ChaCha8Rng::seed_from_u64(5), ChaCha8Rng::seed_from_u64(5));
    for _ in 0..100 {
        assert_eq!(
            AngleLaw::Sin2Cdf.sample(&mut r1),
            saltation::collision::pair::sample_phi(&mut r2)
        );
    }
}

/// Fixed-step contacts: the head-on pair collides at the first check time after its located
/// contact (the gap closes at ~1 m/s, so the pair overlaps at the next check), a time that is
/// an exact multiple of the interval.
#[test]
fn fixed_step_collides_at_the_first_check_after_contact() {
    let located = simulate_scene(&Scene::from_toml(&head_on("beta_max = 1.0")).unwrap()).unwrap();
    let t_l = located.collisions.first().expect("the pair meets").t;
    let dt = 1e-3;
    let fixed = simulate_scene(
        &Scene::from_toml(&head_on(
            "beta_max = 1.0\ncontact = \"fixed_step\"\ncheck_interval = 1e-3",
        ))
        .unwrap(),
    )
    .unwrap();
    let t_f = fixed.collisions.first().expect("the pair meets").t;
    assert_eq!(t_f, (t_l / dt).ceil() * dt, "located {t_l}, fixed {t_f}");
    assert!(t_f >= t_l && t_f < t_l + dt);
}

/// Without exclusion, a perfectly plastic pair (β = 0: no normal relative velocity after)
/// stays overlapping and collides again at every check while it overlaps, one interval
/// apart; with the default exclusion it collides once.
#[test]
fn no_exclusion_collides_again_while_overlapping() {
    let plastic = "beta = \"constant\"\nbeta_constant = 0.0\ncontact = \"fixed_step\"";
    let once = simulate_scene(&Scene::from_toml(&head_on(plastic)).unwrap()).unwrap();
    assert_eq!(once.collisions.len(), 1, "{:?}", once.collisions);
    let again = simulate_scene(
        &Scene::from_toml(&head_on(&format!("{plastic}\nexclusion = \"none\""))).unwrap(),
    )
    .unwrap();
    assert!(again.collisions.len() >= 2, "{}", again.collisions.len());
    for w in again.collisions.windows(2) {
        let k = (w[1].t - w[0].t) / 1e-3;
        assert!((k - k.round()).abs() < 1e-6 && k.round() >= 1.0, "{k}");
    }
}

/// `flow.surface = "absent"`: the same u* and z0 (the depth still sets them), no reflections
/// and no velocity cap; with the reflecting surface a grain hopping in a shallow, strong flow
/// is reflected.
#[test]
fn absent_surface_reflects_nothing() {
    let text = r#"
seed = 2
duration = 3.0
[flow]
shear_velocity = 0.08
depth = 0.02
[grains]
diameter = 0.006
density = 1080.0
"#;
    let reflecting = Scene::from_toml(text).unwrap();
    let absent =
        Scene::from_toml(&text.replace("depth = 0.02", "depth = 0.02\nsurface = \"absent\""))
            .unwrap();
    assert_eq!(reflecting.flow.shear_velocity, absent.flow.shear_velocity);
    assert_eq!(reflecting.flow.z0, absent.flow.z0);
    assert_eq!(absent.flow.depth, None);
    assert_eq!(absent.file.flow.surface.as_deref(), Some("absent"));
    let hits = |s: &Scene| -> u64 {
        simulate_scene(s)
            .unwrap()
            .run
            .grains
            .iter()
            .map(|g| g.grain.surface_hits)
            .sum()
    };
    assert!(hits(&reflecting) > 0);
    assert_eq!(hits(&absent), 0);
}

/// The paper schedule takes `u`, `w`: `u = w = 0` releases at rest.
#[test]
fn paper_schedule_releases_at_rest() {
    let text = reproduce::PAPER_SCENE.replace("jitter = 0.1", "jitter = 0.1\nu = 0.0\nw = 0.0");
    let s = Scene::from_toml(&text).unwrap();
    assert!(s.releases().all(|r| r.u == Some(0.0) && r.w == 0.0));
    let d = Scene::from_toml(reproduce::PAPER_SCENE).unwrap();
    assert!(d.releases().all(|r| r.u.is_none()));
}

/// The readings study on the quick matrix: every file, one row per reading asked for; the
/// default row's ratios equal the reproduction's own (an independent path: `reproduce::compute`
/// with no reading), and a preset's report names it and equals its row.
#[test]
fn readings_study_quick() {
    let dir = tempfile::tempdir().unwrap();
    let opts = readings::Options {
        seeds: 4,
        quick: true,
        readings: Some(vec!["default".into(), "beta-cap-1".into()]),
        ..readings::Options::new(dir.path())
    };
    let st = readings::study(&opts, &NoProgress).unwrap();
    for f in saltation::io::READINGS_FILES {
        assert!(dir.path().join(f).metadata().unwrap().len() > 0, "{f}");
    }
    assert_eq!(st.rows.len(), 2);
    let base = reproduce::Options {
        seeds: 4,
        quick: true,
        ..reproduce::Options::new(dir.path())
    };
    let plain = reproduce::compute(&base, &NoProgress).unwrap();
    assert_eq!(
        st.rows[0].sh_mean.unwrap().value,
        plain.single_vs_multi.sh_mean.mean
    );
    assert_eq!(
        st.rows[0].sv_mean.unwrap().value,
        plain.single_vs_multi.sv_mean.mean
    );
    let capped = reproduce::compute(
        &reproduce::Options {
            reading: readings::preset("beta-cap-1"),
            ..base.clone()
        },
        &NoProgress,
    )
    .unwrap();
    assert_eq!(capped.reading.as_deref(), Some("beta-cap-1"));
    assert_eq!(
        st.rows[1].sh_mean.unwrap().value,
        capped.single_vs_multi.sh_mean.mean
    );
    // The cap is a reading of the multi runs only: the single runs are the same runs.
    for (a, b) in plain.runs.iter().zip(&capped.runs) {
        assert_eq!(a.single, b.single);
    }
    // Capped β never adds energy: no runaway.
    assert_eq!(st.rows[1].failed_runs, 0);
    let csv = std::fs::read_to_string(dir.path().join("readings.csv")).unwrap();
    assert_eq!(csv.lines().count(), 3);
    assert!(std::fs::read_to_string(dir.path().join("readings.json"))
        .unwrap()
        .contains("summary_md"));
}

/// The report's lead: Eq. 15 over the single-particle p95, recomputed here from the rows and
/// the printed Eq. 15; and the published distances from the rows with van Rijn's formula.
#[test]
fn lead_and_published_recomputed() {
    let dir = tempfile::tempdir().unwrap();
    let r = reproduce::compute(
        &reproduce::Options {
            seeds: 1,
            quick: true,
            ..reproduce::Options::new(dir.path())
        },
        &NoProgress,
    )
    .unwrap();
    let c3 = r.runs.iter().find(|x| x.condition.label == "C-3").unwrap();
    let eq15 = 1.112 * c3.d_star.powf(0.325) * c3.t_star.powf(0.511);
    let lead = r.lead.table1.iter().find(|x| x.label == "C-3").unwrap();
    let want = eq15 / c3.single.unwrap().sh_p95;
    assert!((lead.eq15_over_single_p95.unwrap() - want).abs() < 1e-12 * want);
    let vr = r
        .published
        .iter()
        .find(|p| p.regression == "van_rijn_1984")
        .unwrap();
    let (mut sum, mut n) = (0.0, 0.0);
    for x in r.runs.iter().filter(|x| x.condition.in_matrix) {
        if let Some(m) = x.multi {
            let pred = 0.3 * x.d_star.powf(0.7) * x.t_star.powf(0.5);
            sum += (m.sh_mean / pred).ln().powi(2);
            n += 1.0;
        }
    }
    assert!((vr.sh_multi.unwrap() - (sum / n).sqrt()).abs() < 1e-12);
}

/// The sensitivity study at its smallest: files written, indices finite and non-negative,
/// each factor with one elementary effect per trajectory (no run fails with β capped).
#[test]
fn sensitivity_study_smallest() {
    let dir = tempfile::tempdir().unwrap();
    let st = sensitivity::study(
        &sensitivity::Options {
            trajectories: 2,
            seeds: 1,
            quick: true,
            ..sensitivity::Options::new(dir.path())
        },
        &NoProgress,
    )
    .unwrap();
    for f in saltation::io::SENSITIVITY_FILES {
        assert!(dir.path().join(f).metadata().unwrap().len() > 0, "{f}");
    }
    assert_eq!(st.failed_runs, 0);
    assert_eq!(st.outputs.len(), 5);
    for (_, idx) in &st.outputs {
        assert_eq!(idx.len(), sensitivity::Factor::ALL.len());
        for x in idx {
            assert_eq!(x.n, 2);
            assert!(x.mu_star.is_finite() && x.mu_star >= 0.0);
            assert!(x.mu_star >= x.mu.abs() - 1e-12);
        }
    }
}

/// Bad input to the studies' command line: a message naming the flag and its range, a
/// non-zero exit, nothing written.
#[test]
fn study_flags_refused_with_their_ranges() {
    let bin = env!("CARGO_BIN_EXE_saltation");
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("o");
    let o = out.to_str().unwrap();
    for (args, want) in [
        (
            vec!["study", "readings", "--readings", "bogus", "--out", o],
            "bogus",
        ),
        (
            vec!["study", "readings", "--seeds", "0", "--out", o],
            "--seeds = 0",
        ),
        (
            vec!["study", "sensitivity", "--trajectories", "1", "--out", o],
            "--trajectories = 1",
        ),
        (
            vec!["study", "sensitivity", "--beta-max", "-1", "--out", o],
            "--beta-max = -1",
        ),
        (vec!["reproduce", "--preset", "nope", "--out", o], "nope"),
        (
            vec![
                "reproduce",
                "--preset",
                "beta-cap-1",
                "--beta-max",
                "5",
                "--out",
                o,
            ],
            "--preset beta-cap-1 sets",
        ),
        (
            vec!["study", "readings", "--seeds", "2", "--out", o],
            "[4, 1000]",
        ),
        (
            vec![
                "study",
                "readings",
                "--readings",
                "default,default",
                "--out",
                o,
            ],
            "twice",
        ),
    ] {
        let r = std::process::Command::new(bin)
            .args(&args)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&r.stderr);
        assert!(!r.status.success(), "{args:?}");
        assert!(err.contains(want), "{args:?}: {err}");
        assert!(!out.exists(), "{args:?} wrote {}", out.display());
    }
    // A study refuses an --out holding someone else's files, as `run` does.
    std::fs::create_dir_all(&out).unwrap();
    std::fs::write(out.join("notes.txt"), "mine").unwrap();
    let r = std::process::Command::new(bin)
        .args(["study", "sensitivity", "--out", o])
        .output()
        .unwrap();
    assert!(!r.status.success());
    assert!(String::from_utf8_lossy(&r.stderr).contains("notes.txt"));
    assert_eq!(std::fs::read_dir(&out).unwrap().count(), 1);
}
