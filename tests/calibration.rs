//! The paper's experimental analysis, Eqs. 4–10 (issue 7), on synthetic measurements from the
//! forward model (`synth-collisions`), where the truth is known.

use saltation::analysis::calibration::{
    analyse, calibrate, calibrate_with, chi_square_angles, gamma_q, min_norm_k, momentum_system,
    parse_csv, CalibrationError, Measurement, Method, Options,
};
use saltation::collision::pair::{PAPER_MU_LN, PAPER_SIGMA_LN};
use saltation::studies::synth::{synthesize, synthesize_with_truth};

const G: f64 = 9.81;

/// Noise-free data: the measurements conserve momentum once the gravity impulse is counted,
/// so k = 0 (to roundoff), and β and Φ are recovered per collision to 1e-12.
#[test]
fn noise_free_data_is_recovered_exactly() {
    for (m, phi, beta) in synthesize_with_truth(500, 1, 0.0, G) {
        let a = analyse(&m, 0.5, G);
        assert!(a.k.iter().all(|k| k.abs() < 1e-12), "k = {:?}", a.k);
        assert!((a.big_phi - phi).abs() < 1e-12, "Φ {} vs {phi}", a.big_phi);
        assert!(
            ((a.beta - beta) / beta).abs() < 1e-12 || (a.beta - beta).abs() < 1e-12,
            "β {} vs {beta}",
            a.beta
        );
        assert!(a.tangential_residual < 1e-12);
    }
}

/// n = 2000 with 0.1 % multiplicative noise on each measured velocity vector: μ_ln and σ_ln
/// within 3 standard errors of the paper's −0.354 and 1.761; the χ² test does not reject the
/// true angle law at 5 %, and does reject uniform angles.
#[test]
fn noisy_data_recovers_the_laws() {
    let rows = synthesize(2000, 4, 0.001, G);
    let c = calibrate(&rows, Vec::new(), 0.5, G).unwrap();
    assert_eq!(c.n_kept, 2000);
    assert!(
        (c.beta.mu_ln + 0.354).abs() < 3.0 * c.beta.se_mu,
        "{:?}",
        c.beta
    );
    assert!(
        (c.beta.sigma_ln - 1.761).abs() < 3.0 * c.beta.se_sigma,
        "{:?}",
        c.beta
    );
    assert!(c.angle.p_value > 0.05, "{:?}", c.angle);
    assert_eq!(c.angle.dof, 19);
    // Uniform |Φ|π on [0, π/2] (|Φ| uniform on [0, ½]) is clearly wrong: rejected.
    let uniform: Vec<f64> = (0..2000).map(|i| 0.5 * (i as f64 + 0.5) / 2000.0).collect();
    assert!(chi_square_angles(&uniform).p_value < 1e-6);
}

/// Measurement noise inflates the naive σ_ln (errors in variables): at 5 % noise it is well
/// above the true 1.761, while the corrected fit (the default) is within 3 of its standard
/// errors of it, and of the paper's μ_ln −0.354.
#[test]
fn measurement_noise_inflates_sigma() {
    let c = calibrate(&synthesize(2000, 4, 0.05, G), Vec::new(), 0.5, G).unwrap();
    assert_eq!(c.method, Method::Corrected);
    assert!(c.beta_naive.sigma_ln > 2.2, "{:?}", c.beta_naive);
    assert!(
        c.beta_naive.n_censored > 50,
        "β ≤ 0 estimates are kept as censored: {:?}",
        c.beta_naive
    );
    assert!(
        (c.beta.sigma_ln - PAPER_SIGMA_LN).abs() < 3.0 * c.beta.se_sigma,
        "{:?}",
        c.beta
    );
    assert!(
        (c.beta.mu_ln - PAPER_MU_LN).abs() < 3.0 * c.beta.se_mu,
        "{:?}",
        c.beta
    );
}

/// The noise estimate ŝ = √(Σ|k|²/(2n)) (docs/model.md §8) against the noise s the films were
/// made with: within 3 % for s from 0.5 % to 10 % (n = 2000; the relative sampling error of ŝ
/// is about 1/√(4n) ≈ 1.1 %, and its O(s²) bias is below 1 % at 10 %); 0 without noise.
#[test]
fn the_noise_is_estimated_from_the_adjustment_factors() {
    for s in [0.005, 0.02, 0.05, 0.1] {
        let mut o = Options::new(0.5, G);
        o.method = Method::Naive;
        o.bootstrap = None;
        let c = calibrate_with(&synthesize(2000, 11, s, G), Vec::new(), &o).unwrap();
        assert!(
            (c.noise.sigma / s - 1.0).abs() < 0.03,
            "s = {s}: estimated {}",
            c.noise.sigma
        );
        assert!(!c.noise.given);
    }
    let c = calibrate(&synthesize(360, 11, 0.0, G), Vec::new(), 0.5, G).unwrap();
    assert!(c.noise.sigma < 1e-14, "{}", c.noise.sigma);
}

/// Without noise the corrected fit is the naive one, to 1e-9 (the binding function is then
/// the identity by construction), and so are its intervals' bootstrap estimates.
#[test]
fn without_noise_the_corrected_fit_is_the_naive_one() {
    for seed in [1, 2, 3] {
        let c = calibrate(&synthesize(360, seed, 0.0, G), Vec::new(), 0.5, G).unwrap();
        let (a, b) = (c.beta, c.beta_naive);
        for (x, y, what) in [
            (a.mu_ln, b.mu_ln, "mu_ln"),
            (a.sigma_ln, b.sigma_ln, "sigma_ln"),
            (a.se_mu, b.se_mu, "se_mu"),
            (a.se_sigma, b.se_sigma, "se_sigma"),
        ] {
            assert!((x - y).abs() < 1e-9, "seed {seed}: {what} {x} vs naive {y}");
        }
        let i = c.intervals.unwrap();
        let (p, q) = (i.sigma_ln.unwrap(), i.naive_sigma_ln.unwrap());
        assert!((p.lo - q.lo).abs() < 1e-9 && (p.hi - q.hi).abs() < 1e-9);
    }
}

/// The issue-16 goal at the paper's sample size: n = 360, 1 % noise, 50 datasets (seeds
/// 1–50). The corrected σ_ln lies within 3 of its own standard errors of the true 1.761 in
/// ≥ 90 % of them (measured: 98 %, `figures/studies/noise_bias.md`; naive: 76 %), and its
/// bootstrap 95 % intervals (400 resamples here, 1 000 in the study) hold the truth in
/// ≥ 86 % (measured 96 %; with 50 datasets a true 95 % gives fewer than 86 % with probability
/// ≈ 1 %). The mean corrected σ_ln is within 0.05 of the truth (naive: +0.16).
#[test]
fn corrected_fit_at_one_percent_noise_meets_the_goal() {
    let (mut within, mut cover, mut cover_mu, mut sum) = (0, 0, 0, 0.0);
    let mut o = Options::new(0.5, G);
    o.bootstrap = Some(saltation::analysis::bootstrap::Bootstrap {
        resamples: 400,
        seed: 1,
        level: 0.95,
    });
    for seed in 1..=50 {
        let c = calibrate_with(&synthesize(360, seed, 0.01, G), Vec::new(), &o).unwrap();
        let i = c.intervals.unwrap();
        within += ((c.beta.sigma_ln - PAPER_SIGMA_LN).abs() <= 3.0 * c.beta.se_sigma) as usize;
        cover += i.sigma_ln.unwrap().contains(PAPER_SIGMA_LN) as usize;
        cover_mu += i.mu_ln.unwrap().contains(PAPER_MU_LN) as usize;
        sum += c.beta.sigma_ln;
    }
    assert!(within >= 45, "within 3 SE: {within} of 50");
    assert!(cover >= 43, "σ_ln intervals cover: {cover} of 50");
    assert!(cover_mu >= 43, "μ_ln intervals cover: {cover_mu} of 50");
    let bias = sum / 50.0 - PAPER_SIGMA_LN;
    assert!(bias.abs() < 0.05, "bias {bias}");
}

/// The issue-16 goal at 5 % noise: the corrected σ_ln's bias ≤ 0.2 (20 datasets of n = 360,
/// seeds 1–20; the study's 50 give −0.05, naive +0.62). Also |bias of μ_ln| ≤ 0.1.
#[test]
fn corrected_fit_at_five_percent_noise_has_small_bias() {
    let mut o = Options::new(0.5, G);
    o.bootstrap = None;
    let (mut s, mut m, mut sn) = (0.0, 0.0, 0.0);
    for seed in 1..=20 {
        let c = calibrate_with(&synthesize(360, seed, 0.05, G), Vec::new(), &o).unwrap();
        s += c.beta.sigma_ln;
        m += c.beta.mu_ln;
        sn += c.beta_naive.sigma_ln;
    }
    let (bias, bias_mu, bias_naive) = (
        s / 20.0 - PAPER_SIGMA_LN,
        m / 20.0 - PAPER_MU_LN,
        sn / 20.0 - PAPER_SIGMA_LN,
    );
    assert!(bias.abs() <= 0.2, "σ_ln bias {bias}");
    assert!(bias_mu.abs() <= 0.1, "μ_ln bias {bias_mu}");
    assert!(
        bias_naive > 0.4,
        "the naive bias {bias_naive} is what is corrected"
    );
}

/// Determinism: the same data and seed give the same corrected fit and intervals, bit for bit.
#[test]
fn the_corrected_fit_is_deterministic() {
    let rows = synthesize(200, 8, 0.02, G);
    let a = calibrate(&rows, Vec::new(), 0.5, G).unwrap();
    let b = calibrate(&rows, Vec::new(), 0.5, G).unwrap();
    assert_eq!(a.beta, b.beta);
    assert_eq!(a.intervals, b.intervals);
}

/// The round trip (issue 16): films of 360 synthetic collisions (1 % noise) → `calibrate
/// --out` → its `collision.toml` in the paper's multi-particle scene → `run` → `synth-collisions
/// --from-run` (1 % noise) → `calibrate --json`: the law it started from lies in the recovered
/// 95 % intervals of μ_ln and σ_ln.
#[test]
fn round_trip_through_the_simulator_recovers_the_law() {
    let dir = tempfile::tempdir().unwrap();
    let bin = env!("CARGO_BIN_EXE_saltation");
    let run = |args: &[&str]| {
        let o = std::process::Command::new(bin).args(args).output().unwrap();
        assert!(
            o.status.success(),
            "{args:?}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        o.stdout
    };
    let p = |name: &str| dir.path().join(name).to_str().unwrap().to_string();
    std::fs::write(
        p("films.csv"),
        run(&[
            "synth-collisions",
            "--n",
            "360",
            "--seed",
            "5",
            "--noise",
            "0.01",
        ]),
    )
    .unwrap();
    run(&["calibrate", &p("films.csv"), "--out", &p("cal")]);
    let section = std::fs::read_to_string(dir.path().join("cal/collision.toml")).unwrap();
    let num = |key: &str| -> f64 {
        let line = section.lines().find(|l| l.starts_with(key)).unwrap();
        line.split('=').nth(1).unwrap().trim().parse().unwrap()
    };
    let (mu0, sigma0) = (num("beta_mu_ln"), num("beta_sigma_ln"));
    let scene = std::fs::read_to_string(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/paper-multi.toml"),
    )
    .unwrap();
    assert!(scene.contains("[collision]\nmodel = \"paper\"\n"));
    // 16 s rather than the scene's 10 s: enough collisions (about 300) for the interval to
    // be a test of the law, now that the flicker re-collisions are gone (docs/model.md §5.3).
    assert!(scene.contains("duration = 10.0\n"));
    let scene = scene
        .replace("[collision]\nmodel = \"paper\"\n", &section)
        .replace("duration = 10.0\n", "duration = 16.0\n");
    std::fs::write(p("scene.toml"), scene).unwrap();
    run(&["run", &p("scene.toml"), "--out", &p("run")]);
    std::fs::write(
        p("refilmed.csv"),
        run(&[
            "synth-collisions",
            "--from-run",
            &p("run"),
            "--noise",
            "0.01",
            "--seed",
            "7",
        ]),
    )
    .unwrap();
    let v: serde_json::Value =
        serde_json::from_slice(&run(&["calibrate", &p("refilmed.csv"), "--json"])).unwrap();
    let n = v["n_kept"].as_u64().unwrap();
    assert!(n > 280, "{n} collisions filmed");
    let ci = |k: &str| {
        (
            v["beta"][k][0].as_f64().unwrap(),
            v["beta"][k][1].as_f64().unwrap(),
        )
    };
    let (m, s) = (ci("mu_ln_ci"), ci("sigma_ln_ci"));
    assert!(m.0 <= mu0 && mu0 <= m.1, "μ_ln {mu0} not in {m:?}: {v}");
    assert!(
        s.0 <= sigma0 && sigma0 <= s.1,
        "σ_ln {sigma0} not in {s:?}: {v}"
    );
    let noise = v["noise"]["sigma"].as_f64().unwrap();
    assert!((noise / 0.01 - 1.0).abs() < 0.1, "noise {noise}");
}

/// `synth-collisions --from-run` without noise: the films of a run give back the β the run
/// drew, collision by collision (to 1e-9), so the film convention matches the analysis.
#[test]
fn films_of_a_run_give_back_its_beta() {
    let dir = tempfile::tempdir().unwrap();
    let bin = env!("CARGO_BIN_EXE_saltation");
    let scene = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/paper-multi.toml");
    let out = dir.path().join("run");
    let o = std::process::Command::new(bin)
        .args([
            "run",
            scene.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let film = saltation::studies::synth::Film {
        dt: 1.0 / 30.0,
        noise: 0.0,
        seed: 1,
        gravity: G,
    };
    let (rows, unequal) = saltation::studies::synth::from_run(&out, &film).unwrap();
    assert_eq!(unequal, 0);
    let text = std::fs::read_to_string(out.join("collisions.csv")).unwrap();
    let mut rdr = csv::Reader::from_reader(text.as_bytes());
    let hdr = rdr.headers().unwrap().clone();
    let col = hdr.iter().position(|h| h == "beta").unwrap();
    let betas: Vec<f64> = rdr
        .records()
        .map(|r| r.unwrap()[col].parse().unwrap())
        .collect();
    assert_eq!(betas.len(), rows.len());
    for (m, b) in rows.iter().zip(&betas) {
        let a = analyse(m, 0.5, G);
        assert!(a.k.iter().all(|k| k.abs() < 1e-9), "k {:?}", a.k);
        assert!(
            (a.beta - b).abs() < 1e-9 * b.max(1.0),
            "β {} vs run {b}",
            a.beta
        );
    }
    // A directory without a run: one line naming the file, exit 1.
    let o = std::process::Command::new(bin)
        .args([
            "synth-collisions",
            "--from-run",
            dir.path().to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("summary.json"));
}

/// The minimum-norm k satisfies Eqs. 7–8 exactly and equals the closed form
/// k = Mᵀ(MMᵀ)⁻¹r.
#[test]
fn minimum_norm_solution_matches_the_closed_form() {
    for m in synthesize(200, 2, 0.05, G) {
        let (mm, r) = momentum_system(&m, G);
        let k = min_norm_k(&mm, &r);
        for row in 0..2 {
            let lhs: f64 = (0..4).map(|j| mm[row][j] * k[j]).sum();
            assert!(
                (lhs - r[row]).abs() < 1e-13,
                "Eq. {}: {lhs} vs {}",
                7 + row,
                r[row]
            );
        }
        let a = [
            [
                mm[0].iter().map(|x| x * x).sum::<f64>(),
                mm[0].iter().zip(&mm[1]).map(|(x, y)| x * y).sum::<f64>(),
            ],
            [0.0, mm[1].iter().map(|x| x * x).sum::<f64>()],
        ];
        let (a00, a01, a11) = (a[0][0], a[0][1], a[1][1]);
        let det = a00 * a11 - a01 * a01;
        let y = [
            (a11 * r[0] - a01 * r[1]) / det,
            (a00 * r[1] - a01 * r[0]) / det,
        ];
        for j in 0..4 {
            let kj = mm[0][j] * y[0] + mm[1][j] * y[1];
            assert!(
                (kj - k[j]).abs() < 1e-12,
                "k[{j}] {} vs closed form {kj}",
                k[j]
            );
        }
    }
}

/// χ² p-values: the 5 % critical value of χ²(19) is 30.144 (tables).
#[test]
fn chi_square_p_value() {
    assert!((gamma_q(9.5, 30.144 / 2.0) - 0.05).abs() < 1e-4);
    assert!((gamma_q(1.0, 2.0) - (-2.0f64).exp()).abs() < 1e-12);
}

fn csv_of(rows: &[Measurement]) -> String {
    let mut w = csv::Writer::from_writer(Vec::new());
    for r in rows {
        w.serialize(r).unwrap();
    }
    String::from_utf8(w.into_inner().unwrap()).unwrap()
}

/// Bad rows are reported by line number and reason and are never silently dropped; a file
/// with no usable row fails; a missing column fails naming it.
#[test]
fn bad_input_is_reported() {
    let good = csv_of(&synthesize(6, 1, 0.0, G));
    let mut lines: Vec<String> = good.lines().map(String::from).collect();
    let header = lines[0].clone();
    let cols: Vec<&str> = header.split(',').collect();
    let set = |line: &str, col: &str, v: &str| {
        let i = cols.iter().position(|c| *c == col).unwrap();
        let mut cells: Vec<String> = line.split(',').map(String::from).collect();
        cells[i] = v.into();
        cells.join(",")
    };
    lines[1] = set(&lines[1], "uai", "fast"); // line 2: non-numeric
    lines[2] = set(&lines[2], "wbf", "NaN"); // line 3: NaN
    lines[3] = set(&lines[3], "dt", "0"); // line 4: zero time step
    let (xa, za) = (
        lines[4].split(',').nth(6).unwrap().to_string(),
        lines[4].split(',').nth(7).unwrap().to_string(),
    );
    lines[4] = set(&set(&lines[4], "xb", &xa), "zb", &za); // line 5: identical positions
    let text = lines.join("\n");
    let (rows, bad) = parse_csv(&text, "t.csv").unwrap();
    assert_eq!(rows.len(), 2);
    let got: Vec<(usize, bool)> = bad.iter().map(|b| (b.line, !b.reason.is_empty())).collect();
    assert_eq!(got, vec![(2, true), (3, true), (4, true), (5, true)]);
    assert!(
        bad[0].reason.contains("uai") && bad[0].reason.contains("not a number"),
        "{}",
        bad[0].reason
    );
    assert!(bad[1].reason.contains("wbf"));
    assert!(bad[2].reason.contains("dt"));
    assert!(bad[3].reason.contains("identical positions"));
    // Missing column.
    let no_dt = good.replacen("dt,", "t,", 1);
    let e = parse_csv(&no_dt, "t.csv").unwrap_err().to_string();
    assert!(e.contains("missing column `dt`"), "{e}");
    // Nothing usable.
    let all_bad = [
        header.clone(),
        set(good.lines().nth(1).unwrap(), "dt", "-1"),
    ]
    .join("\n");
    let e = parse_csv(&all_bad, "t.csv").unwrap_err().to_string();
    assert!(
        e.contains("no usable collision") && e.contains("line 2"),
        "{e}"
    );
    // A header and no data rows: said so, not "0 bad rows; first: line 0: " (found by a
    // trial: `calibrate` of a file holding only the header).
    let e = parse_csv(&header, "t.csv").unwrap_err().to_string();
    assert_eq!(
        e,
        "t.csv: no usable collision: the file has a header but no data rows"
    );
}

/// Through the binary: synth → calibrate --json, and --out writes the collision section of a
/// scene that the scene parser accepts (measure → calibrate → simulate).
#[test]
fn synth_and_calibrate_commands_close_the_loop() {
    let dir = tempfile::tempdir().unwrap();
    let bin = env!("CARGO_BIN_EXE_saltation");
    let o = std::process::Command::new(bin)
        .args(["synth-collisions", "--n", "300", "--seed", "9"])
        .output()
        .unwrap();
    assert!(o.status.success());
    let f = dir.path().join("m.csv");
    std::fs::write(&f, &o.stdout).unwrap();
    let out = dir.path().join("cal");
    let o = std::process::Command::new(bin)
        .args([
            "calibrate",
            f.to_str().unwrap(),
            "--json",
            "--out",
            out.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    // The numbers against the committed reference (seed-fixed); a change must be explained.
    compare_with_reference(&v, "calibrate-synth-n300-seed9.json");
    for name in [
        "calibration.json",
        "collision.toml",
        "k.png",
        "phi.png",
        "beta.png",
        "beta_fits.png",
        "collisions_analysed.csv",
    ] {
        assert!(out.join(name).exists(), "{name}");
    }
    let section = std::fs::read_to_string(out.join("collision.toml")).unwrap();
    let scene = format!("[flow]\nshear_velocity = 0.04\n{section}");
    let s = saltation::scene::Scene::from_toml(&scene).unwrap();
    assert!(s.collision.is_some());
    // A bad file: exit 1 and the line.
    std::fs::write(&f, "id,dt\n1,2\n").unwrap();
    let o = std::process::Command::new(bin)
        .args(["calibrate", f.to_str().unwrap()])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("missing column"));
}

/// Compares `got` with the committed reference `tests/reference/{name}`, numbers to 1e-9
/// relative (the calculation is deterministic; the slack only absorbs libm differences between
/// platforms). Regenerate with `SALTATION_UPDATE_REFERENCE=1 cargo test --release --test
/// calibration` and explain the change in the commit message.
fn compare_with_reference(got: &serde_json::Value, name: &str) {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/reference")
        .join(name);
    if std::env::var_os("SALTATION_UPDATE_REFERENCE").is_some() {
        std::fs::create_dir_all(path.parent().unwrap()).unwrap();
        let mut text = serde_json::to_string_pretty(got).unwrap();
        text.push('\n');
        std::fs::write(&path, text).unwrap();
        return;
    }
    let want: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&path).unwrap_or_else(|e| {
            panic!(
                "{}: {e} (SALTATION_UPDATE_REFERENCE=1 writes it)",
                path.display()
            )
        }))
        .unwrap();
    fn walk(at: &str, got: &serde_json::Value, want: &serde_json::Value) {
        use serde_json::Value::*;
        match (got, want) {
            (Number(a), Number(b)) => {
                let (a, b) = (a.as_f64().unwrap(), b.as_f64().unwrap());
                assert!(
                    a == b || (a - b).abs() <= 1e-9 * a.abs().max(b.abs()),
                    "{at}: {a} vs reference {b}"
                );
            }
            (Object(a), Object(b)) => {
                let ka: Vec<_> = a.keys().collect();
                let kb: Vec<_> = b.keys().collect();
                assert_eq!(ka, kb, "{at}: keys");
                for (k, va) in a {
                    walk(&format!("{at}.{k}"), va, &b[k]);
                }
            }
            (Array(a), Array(b)) => {
                assert_eq!(a.len(), b.len(), "{at}: length");
                for (i, (x, y)) in a.iter().zip(b).enumerate() {
                    walk(&format!("{at}[{i}]"), x, y);
                }
            }
            (a, b) => assert_eq!(a, b, "{at}"),
        }
    }
    walk("", got, &want);
}

/// One collision worked by hand through Eqs. 3–8 and 12 (module convention: frames dt apart,
/// contact halfway). Equal grains, ρs = 2000, ρf = 1000 kg/m³, g = 10 m/s², dt = 0.02 s, so
/// the drift over dt/2 is (1 − ρf/ρs) g dt/2 = 0.05 m/s and the pair's impulse J/m = −0.2 m/s.
/// Before: A (1.0, 0.1), B (0.2, 0.1); after: A (0.4, 0.0), B (0.7, 0.0) m/s; B lies on the
/// x axis from A (φ = 0).
///
/// Eqs. 7–8, M k = r: M = [[1, 0.2, −0.4, −0.7], [0.1, 0.1, 0, 0]],
/// r = [0.4 + 0.7 − 1.0 − 0.2, 0 + 0 − 0.1 − 0.1 + 0.2] = [−0.1, 0].
/// Min-norm k = Mᵀ (M Mᵀ)⁻¹ r: M Mᵀ = [[1.69, 0.12], [0.12, 0.02]], det = 0.0194,
/// y = (−10/97, 60/97), k = (−4/97, 4/97, 4/97, 7/97).
/// Adjusted, at contact: v_A = (93/97, 9.3/97 − 0.05), v_B = (20.2/97, 10.1/97 − 0.05),
/// w_A = (40.4/97, 0.05), w_B = (72.8/97, 0.05).
/// Eq. 3 along n = (1, 0): β = −(72.8 − 40.4)/(20.2 − 93) = 32.4/72.8 = 81/182.
/// Eq. 12: Φ = (φ − atan2(−0.8, 72.8))/π = 0.010988569/π = 0.0034977700.
/// Tangential residual |0.05 − (9.3/97 − 0.05)| + |0.05 − (10.1/97 − 0.05)| = 0.8/97.
#[test]
fn one_collision_worked_by_hand() {
    let m = Measurement {
        id: 7,
        dt: 0.02,
        m: None,
        d: 0.006,
        rho_s: 2000.0,
        rho_f: 1000.0,
        xa: 0.0,
        za: 0.01,
        xb: 0.006,
        zb: 0.01,
        uai: 1.0,
        wai: 0.1,
        ubi: 0.2,
        wbi: 0.1,
        uaf: 0.4,
        waf: 0.0,
        ubf: 0.7,
        wbf: 0.0,
    };
    let (mm, r) = momentum_system(&m, 10.0);
    assert_eq!(mm, [[1.0, 0.2, -0.4, -0.7], [0.1, 0.1, -0.0, -0.0]]);
    assert!(
        (r[0] + 0.1).abs() < 1e-15 && r[1].abs() < 1e-15,
        "r = {r:?}"
    );
    let a = analyse(&m, 0.5, 10.0);
    let k = [-4.0 / 97.0, 4.0 / 97.0, 4.0 / 97.0, 7.0 / 97.0];
    for j in 0..4 {
        assert!(
            (a.k[j] - k[j]).abs() < 1e-14,
            "k[{j}] = {} vs {}",
            a.k[j],
            k[j]
        );
    }
    assert!(a.kept);
    assert_eq!(a.phi, 0.0);
    assert!((a.beta - 81.0 / 182.0).abs() < 1e-13, "β = {}", a.beta);
    assert!(
        (a.big_phi - 0.003_497_770_046_723_7).abs() < 1e-13,
        "Φ = {}",
        a.big_phi
    );
    assert!((a.tangential_residual - 0.8 / 97.0).abs() < 1e-14);
}

/// Line numbers are physical lines: a blank line and a quoted field with a line break before
/// a bad row move it; the reported line is where the row starts in an editor.
#[test]
fn bad_rows_are_reported_at_their_physical_line() {
    let good = csv_of(&synthesize(3, 1, 0.0, G));
    let mut lines: Vec<String> = good.lines().map(String::from).collect();
    // Line 2: a good row; then a blank line 3; line 4–5: a row whose id cell is a quoted
    // two-line string (bad id); line 6: a row with a bad uai.
    let header: Vec<&str> = lines[0].split(',').collect();
    let uai = header.iter().position(|c| *c == "uai").unwrap();
    let mut cells: Vec<String> = lines[2].split(',').map(String::from).collect();
    cells[0] = "\"1\n2\"".into();
    let quoted = cells.join(",");
    let mut cells: Vec<String> = lines[3].split(',').map(String::from).collect();
    cells[uai] = "fast".into();
    let bad_uai = cells.join(",");
    lines.truncate(2);
    let text = format!("{}\n\n{quoted}\n{bad_uai}\n", lines.join("\n"));
    assert_eq!(text.lines().nth(5).unwrap(), bad_uai, "row at line 6");
    let (rows, bad) = parse_csv(&text, "t.csv").unwrap();
    assert_eq!(rows.len(), 1);
    let got: Vec<usize> = bad.iter().map(|b| b.line).collect();
    assert_eq!(got, vec![4, 6], "{bad:?}");
    assert!(bad[1].reason.contains("uai"), "{}", bad[1].reason);
}

/// Rows whose velocities are the same before and after are no collisions: refused, not fitted
/// with standard errors of 0.
#[test]
fn unchanged_velocities_are_refused() {
    let rows: Vec<Measurement> = synthesize(50, 3, 0.0, G)
        .into_iter()
        .map(|mut r| {
            (r.uaf, r.waf, r.ubf, r.wbf) = (r.uai, r.wai, r.ubi, r.wbi);
            r
        })
        .collect();
    match calibrate(&rows, Vec::new(), 0.5, G) {
        Err(CalibrationError::NoVelocityChange { rows: 50 }) => {}
        Err(e) => panic!("expected NoVelocityChange, got {e}"),
        Ok(c) => panic!("expected NoVelocityChange, got a fit of {} kept", c.n_kept),
    }
    // Through the binary: exit 1, the reason on stderr.
    let dir = tempfile::tempdir().unwrap();
    let f = dir.path().join("same.csv");
    std::fs::write(&f, csv_of(&rows)).unwrap();
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_saltation"))
        .args(["calibrate", f.to_str().unwrap()])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("no collision in the data"), "{err}");
}

/// Absurd velocities are refused per row naming the column (1e300 m/s); handed to the library
/// directly, velocities whose momentum sums overflow (1e307 m/s) end in a fit failure that says
/// why, not "only N kept".
#[test]
fn a_failed_fit_says_why() {
    let scaled = |f: f64| -> Vec<Measurement> {
        synthesize(200, 5, 0.0, G)
            .into_iter()
            .map(|mut r| {
                for v in [
                    &mut r.uai, &mut r.wai, &mut r.ubi, &mut r.wbi, &mut r.uaf, &mut r.waf,
                    &mut r.ubf, &mut r.wbf,
                ] {
                    *v *= f;
                }
                r
            })
            .collect()
    };
    let e = parse_csv(&csv_of(&scaled(1e300)), "h.csv")
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("no usable collision") && e.contains("line 2") && e.contains("within ±1e3 m/s"),
        "{e}"
    );
    match calibrate(&scaled(1e307), Vec::new(), 0.5, G) {
        Err(e @ CalibrationError::FitFailed { .. }) => {
            let msg = e.to_string();
            assert!(msg.contains("overflow") && msg.contains("e307"), "{msg}");
        }
        Err(e) => panic!("expected FitFailed, got {e}"),
        Ok(c) => panic!("expected FitFailed, got a fit of {} kept", c.n_kept),
    }
}

/// The library writes a calibration as one set (`io::write_calibration`): exactly
/// `CALIBRATE_FILES`, `calibration.json` the pretty JSON of the result, the CSV one row per
/// collision; a second call replaces the first set.
#[test]
fn write_calibration_writes_its_files_as_one_set() {
    let c = calibrate(&synthesize(300, 9, 0.02, G), Vec::new(), 0.5, G).unwrap();
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("cal");
    for _ in 0..2 {
        saltation::io::write_calibration(&out, &c).unwrap();
    }
    let mut names: Vec<String> = std::fs::read_dir(&out)
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .collect();
    names.sort();
    let mut expected: Vec<String> = saltation::io::CALIBRATE_FILES
        .iter()
        .map(|s| s.to_string())
        .collect();
    expected.sort();
    assert_eq!(names, expected);
    let json = std::fs::read(out.join("calibration.json")).unwrap();
    assert_eq!(
        json,
        saltation::io::to_json(std::path::Path::new("calibration.json"), &c).unwrap()
    );
    let csv = std::fs::read_to_string(out.join("collisions_analysed.csv")).unwrap();
    assert_eq!(csv.lines().count(), 1 + c.collisions.len());
}
