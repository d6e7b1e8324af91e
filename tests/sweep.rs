//! `sweep` and `merge`: shards partition the runs, a killed sweep resumes without recomputing,
//! a sharded sweep merges to the bytes of the whole one, a run in a sweep is the run alone,
//! bad sweep files are refused with a field-naming line, and the bootstrap intervals cover.

use std::path::Path;
use std::process::Command;

use proptest::prelude::*;
use saltation::analysis::bootstrap::Bootstrap;
use saltation::studies::sweep::{Shard, Sweep};

fn saltation(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_saltation"))
        .args(args)
        .output()
        .unwrap()
}

fn ok(o: &std::process::Output) -> String {
    assert!(
        o.status.success(),
        "status {:?}: {}",
        o.status,
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn scenes() -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes")
}

/// A small sweep: C-3, one grain, 2 s; two diameters × two T* × `seeds` seeds.
fn small_sweep(dir: &Path, seeds: usize) -> std::path::PathBuf {
    let p = dir.join("small.toml");
    std::fs::write(
        &p,
        format!(
            "base = {:?}\nseeds = {seeds}\nrecords = true\n[axes]\nduration = [2.0]\n\"grains.diameter\" = [0.004, 0.006]\nt_star = [2, 5]\n",
            scenes().join("C-3.toml").to_str().unwrap()
        ),
    )
    .unwrap();
    p
}

fn read(p: &Path) -> Vec<u8> {
    std::fs::read(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    /// Shards 0..N of any sweep partition its runs: their union is every run, none twice.
    #[test]
    fn shards_partition_the_runs(points in 1usize..12, seeds in 1usize..9, n in 1usize..8) {
        let values: Vec<String> = (0..points).map(|i| format!("{}", 0.003 + 1e-4 * i as f64)).collect();
        let text = format!(
            "base = \"C-3.toml\"\nseeds = {seeds}\n[axes]\n\"grains.diameter\" = [{}]\n",
            values.join(", ")
        );
        let sweep = Sweep::parse(&text, &scenes()).unwrap();
        prop_assert_eq!(sweep.runs.len(), points * seeds);
        let mut seen = vec![0usize; sweep.runs.len()];
        for k in 0..n {
            for r in sweep.shard(Shard::new(k, n).unwrap()) {
                seen[r.index] += 1;
            }
        }
        prop_assert!(seen.iter().all(|&c| c == 1), "{:?}", seen);
        // Ids are distinct and stable (the same text gives the same ids).
        let again = Sweep::parse(&text, &scenes()).unwrap();
        prop_assert_eq!(&sweep.runs, &again.runs);
        let mut ids: Vec<_> = sweep.runs.iter().map(|r| r.id.clone()).collect();
        ids.sort();
        ids.dedup();
        prop_assert_eq!(ids.len(), sweep.runs.len());
    }
}

/// A run's id depends on what it simulates, not on where its point sits: the same point in
/// a reordered axis gets the same id.
#[test]
fn ids_follow_the_scene_not_the_position() {
    let a = Sweep::parse(
        "base = \"C-3.toml\"\nseeds = 2\n[axes]\n\"grains.diameter\" = [0.004, 0.006]\n",
        &scenes(),
    )
    .unwrap();
    let b = Sweep::parse(
        "base = \"C-3.toml\"\nseeds = [2, 1]\n[axes]\n\"grains.diameter\" = [0.006, 0.004]\n",
        &scenes(),
    )
    .unwrap();
    let mut ia: Vec<_> = a.runs.iter().map(|r| r.id.clone()).collect();
    let mut ib: Vec<_> = b.runs.iter().map(|r| r.id.clone()).collect();
    assert_ne!(ia, ib);
    ia.sort();
    ib.sort();
    assert_eq!(ia, ib);
}

/// The derived axis: `t_star` sets u* = u*c √(1 + T*) with the scene's u*c (C-3: 1.68 cm/s).
#[test]
fn t_star_sets_the_shear_velocity() {
    let s = Sweep::parse(
        "base = \"C-3.toml\"\nseeds = 1\n[axes]\nt_star = [3.0]\n",
        &scenes(),
    )
    .unwrap();
    let u = s.points[0].scene.flow.shear_velocity.unwrap();
    assert!((u - 0.0168 * 2.0).abs() < 1e-15, "{u}");
}

/// Shards run separately (as Slurm array tasks would, in any order) and merged give the
/// bytes of the whole sweep merged, for runs.csv and points.csv; and the thread count does
/// not matter.
#[test]
fn sharded_sweep_merges_to_the_whole_sweeps_bytes() {
    let tmp = tempfile::tempdir().unwrap();
    let file = small_sweep(tmp.path(), 4);
    let f = file.to_str().unwrap();
    let whole = tmp.path().join("whole");
    let parts = tmp.path().join("parts");
    ok(&saltation(&[
        "sweep",
        f,
        "--out",
        whole.to_str().unwrap(),
        "--threads",
        "2",
    ]));
    for k in [2, 0, 1] {
        let shard = format!("{k}/3");
        ok(&saltation(&[
            "sweep",
            f,
            "--out",
            parts.to_str().unwrap(),
            "--shard",
            &shard,
            "--threads",
            "1",
        ]));
    }
    for d in [&whole, &parts] {
        ok(&saltation(&["merge", d.to_str().unwrap()]));
    }
    for name in ["sweep.json", "runs.csv", "points.csv"] {
        assert_eq!(read(&whole.join(name)), read(&parts.join(name)), "{name}");
    }
    let runs = String::from_utf8(read(&whole.join("runs.csv"))).unwrap();
    assert_eq!(runs.lines().count(), 1 + 16);
}

/// A run of a sweep is the run alone: `saltation run` of its scene.toml writes the same
/// summary.json (apart from the wall time) and the same records.
#[test]
fn a_run_in_a_sweep_is_the_run_alone() {
    let tmp = tempfile::tempdir().unwrap();
    let file = small_sweep(tmp.path(), 1);
    let out = tmp.path().join("sw");
    ok(&saltation(&[
        "sweep",
        file.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]));
    let sweep = Sweep::from_path(&file).unwrap();
    let id = &sweep.runs[3].id;
    let dir = out.join("runs").join(id);
    let alone = tmp.path().join("alone");
    ok(&saltation(&[
        "run",
        dir.join("scene.toml").to_str().unwrap(),
        "--out",
        alone.to_str().unwrap(),
    ]));
    let strip = |p: &Path| {
        let mut v: serde_json::Value = serde_json::from_slice(&read(p)).unwrap();
        v["counters"]["wall_seconds"] = serde_json::Value::Null;
        v
    };
    assert_eq!(
        strip(&dir.join("summary.json")),
        strip(&alone.join("summary.json"))
    );
    assert_eq!(read(&dir.join("hops.csv")), read(&alone.join("hops.csv")));
}

/// A sweep killed mid-way (SIGKILL: no clean-up) resumes: the runs that were complete are not
/// recomputed (their files keep their bytes, wall time included), no partial run is taken for
/// complete, and the result merges to the bytes of an uninterrupted sweep.
#[test]
fn a_killed_sweep_resumes_without_recomputing() {
    let tmp = tempfile::tempdir().unwrap();
    let file = tmp.path().join("slow.toml");
    std::fs::write(
        &file,
        format!(
            "base = {:?}\nseeds = 12\n[axes]\nduration = [3.0]\n\"grains.diameter\" = [0.005, 0.006]\n",
            scenes().join("paper-multi.toml").to_str().unwrap()
        ),
    )
    .unwrap();
    let out = tmp.path().join("sw");
    let mut child = Command::new(env!("CARGO_BIN_EXE_saltation"))
        .args([
            "sweep",
            file.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--threads",
            "1",
        ])
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let complete = |out: &Path| -> Vec<(String, Vec<u8>)> {
        let mut v: Vec<_> = std::fs::read_dir(out.join("runs"))
            .map(|d| {
                d.filter_map(Result::ok)
                    .filter_map(|e| {
                        let name = e.file_name().to_string_lossy().into_owned();
                        if name.starts_with('.') {
                            return None; // a staging directory: not a run
                        }
                        ["summary.json", "failure.json"]
                            .iter()
                            .map(|f| e.path().join(f))
                            .find(|p| p.is_file())
                            .map(|p| (name, read(&p)))
                    })
                    .collect()
            })
            .unwrap_or_default();
        v.sort();
        v
    };
    let t0 = std::time::Instant::now();
    while complete(&out).len() < 3 && t0.elapsed().as_secs() < 60 {
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
    child.kill().unwrap();
    child.wait().unwrap();
    let before = complete(&out);
    assert!(!before.is_empty());
    let stderr = ok(&saltation(&[
        "sweep",
        file.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]));
    assert!(
        stderr.contains(&format!("{} complete before", before.len())),
        "{stderr}"
    );
    let after = complete(&out);
    assert_eq!(after.len(), 24);
    for (id, bytes) in &before {
        let now = &after.iter().find(|(i, _)| i == id).unwrap().1;
        assert_eq!(bytes, now, "{id} was recomputed");
    }
    // No staging directory is left among the runs, and the merge equals a clean sweep's.
    let hidden: Vec<_> = std::fs::read_dir(out.join("runs"))
        .unwrap()
        .filter_map(Result::ok)
        .filter(|e| e.file_name().to_string_lossy().starts_with('.'))
        .collect();
    assert!(hidden.is_empty(), "{hidden:?}");
    let clean = tmp.path().join("clean");
    ok(&saltation(&[
        "sweep",
        file.to_str().unwrap(),
        "--out",
        clean.to_str().unwrap(),
    ]));
    for d in [&out, &clean] {
        ok(&saltation(&["merge", d.to_str().unwrap()]));
    }
    assert_eq!(read(&out.join("runs.csv")), read(&clean.join("runs.csv")));
}

/// Merge refuses missing and mismatched runs, naming them, and writes nothing.
#[test]
fn merge_refuses_missing_and_inconsistent_runs() {
    let tmp = tempfile::tempdir().unwrap();
    let file = small_sweep(tmp.path(), 2);
    let out = tmp.path().join("sw");
    let o = out.to_str().unwrap();
    ok(&saltation(&[
        "sweep",
        file.to_str().unwrap(),
        "--out",
        o,
        "--shard",
        "0/2",
    ]));
    let e = saltation(&["merge", o]);
    assert!(!e.status.success());
    let msg = String::from_utf8_lossy(&e.stderr);
    assert!(msg.contains("4 of 8 runs are missing: p"), "{msg}");
    assert!(!out.join("runs.csv").exists());
    ok(&saltation(&[
        "sweep",
        file.to_str().unwrap(),
        "--out",
        o,
        "--shard",
        "1/2",
    ]));
    // Swap two runs' summaries: both are now inconsistent with the manifest.
    let sweep = Sweep::from_path(&file).unwrap();
    let (a, b) = (&sweep.runs[0].id, &sweep.runs[2].id);
    let (pa, pb) = (
        out.join("runs").join(a).join("summary.json"),
        out.join("runs").join(b).join("summary.json"),
    );
    let (ba, bb) = (read(&pa), read(&pb));
    std::fs::write(&pa, &bb).unwrap();
    std::fs::write(&pb, &ba).unwrap();
    let e = saltation(&["merge", o]);
    let msg = String::from_utf8_lossy(&e.stderr);
    assert!(!e.status.success());
    assert!(
        msg.contains("2 runs do not match sweep.json") && msg.contains(a.as_str()),
        "{msg}"
    );
    // A sweep file changed under the same --out is refused.
    let other = tmp.path().join("other.toml");
    std::fs::write(
        &other,
        std::fs::read_to_string(&file)
            .unwrap()
            .replace("seeds = 2", "seeds = 3"),
    )
    .unwrap();
    let e = saltation(&["sweep", other.to_str().unwrap(), "--out", o]);
    let msg = String::from_utf8_lossy(&e.stderr);
    assert!(
        !e.status.success() && msg.contains("holds a different sweep"),
        "{msg}"
    );
}

/// Bad sweep files: one line naming the field (or the point and the scene field), the value
/// and what is allowed, a non-zero exit, before anything runs.
#[test]
fn bad_sweep_files_are_refused_naming_the_field() {
    let tmp = tempfile::tempdir().unwrap();
    let c3 = scenes().join("C-3.toml");
    let base = format!("base = {:?}\n", c3.to_str().unwrap());
    let cases: &[(&str, &str)] = &[
        ("seeds = 0\n", "sweep field `seeds` = 0: must be a count in [1, 100000]"),
        ("seeds = [1, 1]\n", "sweep field `seeds` = 1: each seed at most once"),
        ("[axes]\n\"grains.diameter\" = []\n", "sweep field `axes.\"grains.diameter\"` = []: must be a non-empty list"),
        ("[axes]\n\"grains.diameter\" = [0.004, -0.001]\n", "sweep point 1 (grains.diameter = -0.001): scene field `grains.diameter` = -0.001: must be in [1e-5, 0.5]"),
        ("[axes]\n\"grains.diamter\" = [0.004]\n", "sweep point 0 (grains.diamter = 0.004): scene does not parse: unknown field `diamter`"),
        ("[axes]\nseed = [1, 2]\n", "sweep field `axes.\"seed\"` = [1, 2]: the seed is not an axis"),
        ("[axes]\nt_star = [-2]\n", "sweep point 0 (t_star = -2): scene field `t_star` = -2: must be in (-1, 10000]"),
        ("[axes]\n\"grains.diameter\" = [0.006, 0.006]\n", "sweep points 0 and 1 give the same scene"),
        ("bogus = 1\n", "sweep field `bogus` = 1: unknown key"),
        ("[axes]\nt_star = [2]\n\"flow.shear_velocity\" = [0.03]\n", "sweep point 0: keys `t_star` and `flow.shear_velocity` overlap"),
        ("[axes]\n\"grains.diameter\" = [0.004]\ngrains = [{diameter = 0.005}]\n", "sweep point 0: keys `grains.diameter` and `grains` overlap"),
        ("[axes]\n\"collision.model\" = [\"paper\"]\n\"collision.beta_max\" = [nan]\n", "scene field `collision.beta_max` = NaN"),
        // A string value is shown as the string it is (trial 14: bare, `grains.count = 3`).
        ("[axes]\n\"grains.count\" = [\"3\"]\n", "sweep point 0 (grains.count = \"3\"): scene field `grains.count` = \"3\""),
    ];
    for (i, (body, want)) in cases.iter().enumerate() {
        let p = tmp.path().join(format!("bad{i}.toml"));
        let seeds = if body.contains("seeds") {
            ""
        } else {
            "seeds = 2\n"
        };
        std::fs::write(&p, format!("{base}{seeds}{body}")).unwrap();
        let out = tmp.path().join(format!("out{i}"));
        let o = saltation(&["sweep", p.to_str().unwrap(), "--out", out.to_str().unwrap()]);
        let msg = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(1), "{body}: {msg}");
        assert!(msg.contains(want), "{body}:\n{msg}\nwants: {want}");
        assert_eq!(msg.trim().lines().count(), 1, "{msg}");
        assert!(!out.exists(), "{body}: wrote {}", out.display());
    }
    // No seeds: refused (a forgotten `seeds` would be a one-seed study without intervals).
    let p = tmp.path().join("noseeds.toml");
    std::fs::write(&p, format!("base = {:?}\n", c3.to_str().unwrap())).unwrap();
    let o = saltation(&["sweep", p.to_str().unwrap(), "--out", "/tmp/unused"]);
    assert!(String::from_utf8_lossy(&o.stderr).contains("sweep field `seeds` = missing"));
    // An --out holding the user's own files is refused before anything runs.
    let own = tmp.path().join("own");
    std::fs::create_dir_all(&own).unwrap();
    std::fs::write(own.join("notes.txt"), "mine").unwrap();
    let o = saltation(&[
        "sweep",
        small_sweep(tmp.path(), 1).to_str().unwrap(),
        "--out",
        own.to_str().unwrap(),
    ]);
    let msg = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success() && msg.contains("holds `notes.txt`, which is not a sweep's"),
        "{msg}"
    );
    assert!(!own.join("sweep.json").exists());
    let o = saltation(&[
        "sweep",
        small_sweep(tmp.path(), 1).to_str().unwrap(),
        "--out",
        "/tmp/unused",
        "--threads",
        "100000",
    ]);
    assert!(String::from_utf8_lossy(&o.stderr).contains("--threads = 100000: must be in [1, 1024]"));
    let missing = tmp.path().join("nobase.toml");
    std::fs::write(&missing, "base = \"nowhere.toml\"\n").unwrap();
    let o = saltation(&["sweep", missing.to_str().unwrap(), "--out", "/tmp/unused"]);
    assert!(String::from_utf8_lossy(&o.stderr).contains("sweep field `base`"));
    for shard in ["3/3", "x/2", "1/0", "1", "-1/3"] {
        let o = saltation(&[
            "sweep",
            small_sweep(tmp.path(), 1).to_str().unwrap(),
            "--out",
            "/tmp/unused",
            "--shard",
            shard,
        ]);
        assert!(
            String::from_utf8_lossy(&o.stderr).contains("must be K/N with 0 <= K < N"),
            "{shard}"
        );
    }
}

/// The shard of a Slurm array task from its environment (sbatch --array=0-3 sets _ID, _MIN
/// 0, _MAX 3, _COUNT 4; --array=1-4 shifts them).
#[test]
fn slurm_array_variables_choose_the_shard() {
    let env = |vars: &'static [(&'static str, &'static str)]| {
        move |k: &str| {
            vars.iter()
                .find(|(n, _)| *n == k)
                .map(|(_, v)| v.to_string())
        }
    };
    let s = |vars| Shard::from_slurm(env(vars)).unwrap();
    assert_eq!(s(&[]), None);
    assert_eq!(
        s(&[
            ("SLURM_ARRAY_TASK_ID", "2"),
            ("SLURM_ARRAY_TASK_MIN", "0"),
            ("SLURM_ARRAY_TASK_MAX", "3")
        ]),
        Shard::new(2, 4)
    );
    assert_eq!(
        s(&[
            ("SLURM_ARRAY_TASK_ID", "4"),
            ("SLURM_ARRAY_TASK_MIN", "1"),
            ("SLURM_ARRAY_TASK_MAX", "4")
        ]),
        Shard::new(3, 4)
    );
    assert_eq!(
        s(&[
            ("SLURM_ARRAY_TASK_ID", "1"),
            ("SLURM_ARRAY_TASK_COUNT", "3")
        ]),
        Shard::new(1, 3)
    );
    assert!(Shard::from_slurm(env(&[("SLURM_ARRAY_TASK_ID", "1")])).is_err());
    // --array=0-6:2: tasks 0, 2, 4, 6 are shards 0..3 of 4 (none lost).
    let step = |id: &'static str| -> &'static [(&'static str, &'static str)] {
        match id {
            "0" => &[
                ("SLURM_ARRAY_TASK_ID", "0"),
                ("SLURM_ARRAY_TASK_MIN", "0"),
                ("SLURM_ARRAY_TASK_MAX", "6"),
                ("SLURM_ARRAY_TASK_STEP", "2"),
                ("SLURM_ARRAY_TASK_COUNT", "4"),
            ],
            _ => &[
                ("SLURM_ARRAY_TASK_ID", "6"),
                ("SLURM_ARRAY_TASK_MIN", "0"),
                ("SLURM_ARRAY_TASK_MAX", "6"),
                ("SLURM_ARRAY_TASK_STEP", "2"),
                ("SLURM_ARRAY_TASK_COUNT", "4"),
            ],
        }
    };
    assert_eq!(s(step("0")), Shard::new(0, 4));
    assert_eq!(s(step("6")), Shard::new(3, 4));
    // --array=1,3 (a list: COUNT 2, MIN 1, MAX 3): refused, naming the variables.
    let e = Shard::from_slurm(env(&[
        ("SLURM_ARRAY_TASK_ID", "3"),
        ("SLURM_ARRAY_TASK_MIN", "1"),
        ("SLURM_ARRAY_TASK_MAX", "3"),
        ("SLURM_ARRAY_TASK_COUNT", "2"),
    ]))
    .unwrap_err()
    .to_string();
    assert!(
        e.contains("SLURM_ARRAY_TASK_COUNT=2") && e.contains("--shard"),
        "{e}"
    );
}

/// The bootstrap's 95 % interval of a mean covers the true mean at about its nominal rate:
/// 1 000 synthetic ensembles of `n` normal replicates each (a seeded stream), true mean 0.
/// Measured coverage (this test's numbers, in docs/model.md §11): n = 4: 0.876, 5: 0.920,
/// 6: 0.934, 8: 0.943, 16: 0.945.
/// Skewed replicates (lognormal σ = 0.5) at n = 8 cover less (0.917), as every
/// percentile-type interval does.
#[test]
fn bootstrap_intervals_cover_at_the_nominal_rate() {
    use rand::SeedableRng;
    use rand_distr::{Distribution, LogNormal, Normal};
    let boot = Bootstrap {
        resamples: 1000,
        ..Default::default()
    };
    let coverage = |n: usize, skewed: bool| {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7 + n as u64);
        let normal = Normal::new(0.0, 1.0).unwrap();
        let logn = LogNormal::new(0.0, 0.5).unwrap();
        let truth = if skewed { (0.125f64).exp() } else { 0.0 };
        let mut hits = 0;
        for _ in 0..1000 {
            let v: Vec<f64> = (0..n)
                .map(|_| {
                    if skewed {
                        logn.sample(&mut rng)
                    } else {
                        normal.sample(&mut rng)
                    }
                })
                .collect();
            if boot.mean(&v).unwrap().contains(truth) {
                hits += 1;
            }
        }
        hits as f64 / 1000.0
    };
    for n in [4, 5, 6] {
        // Reported, not asserted: too few replicates for a percentile-type interval.
        eprintln!("normal n = {n}: coverage {}", coverage(n, false));
    }
    for n in [8, 16] {
        let c = coverage(n, false);
        eprintln!("normal n = {n}: coverage {c}");
        assert!((0.92..=0.98).contains(&c), "n = {n}: {c}");
    }
    let c = coverage(8, true);
    eprintln!("lognormal n = 8: coverage {c}");
    assert!((0.89..=0.98).contains(&c), "skewed: {c}");
}

/// `t_star` on an inline base that gives no u* and no u*c: u* = u*c √(1 + T*) with van Rijn's
/// u*c of each point's own grain (independent computation: `numbers::critical_shear_velocity_van_rijn`).
#[test]
fn t_star_uses_each_grains_van_rijn_critical_velocity() {
    use saltation::physics::{numbers, Fluid, Grain};
    let s = Sweep::parse(
        "seeds = 1\n[scene]\nduration = 1.0\n[scene.grains]\ndensity = 1080.0\n[axes]\n\"grains.diameter\" = [0.004, 0.006]\nt_star = [2.0]\n",
        Path::new("."),
    )
    .unwrap();
    for (p, d) in s.points.iter().zip([0.004, 0.006]) {
        let g = Grain {
            diameter: d,
            density: 1080.0,
        };
        let uc = numbers::critical_shear_velocity_van_rijn(&g, &Fluid::default());
        let u = p.scene.flow.shear_velocity.unwrap();
        assert!(
            (u / (uc * 3f64.sqrt()) - 1.0).abs() < 1e-14,
            "{d}: {u} vs {uc}"
        );
    }
}

/// A run whose `summary.json` was damaged after the sweep wrote it (truncated, as a full disk
/// or a copy cut short leaves it) is not complete: `--check` counts it among the runs to do,
/// and a resumed sweep runs it again (its summary then equals an undamaged sweep's), while
/// the intact runs keep their bytes. Reference: the same sweep written once, undamaged.
#[test]
fn a_damaged_summary_is_run_again_on_resume() {
    let tmp = tempfile::tempdir().unwrap();
    let file = small_sweep(tmp.path(), 2);
    let out = tmp.path().join("sw");
    let (f, o) = (file.to_str().unwrap(), out.to_str().unwrap());
    ok(&saltation(&["sweep", f, "--out", o]));
    let mut runs: Vec<_> = std::fs::read_dir(out.join("runs"))
        .unwrap()
        .filter_map(Result::ok)
        .map(|e| e.path())
        .collect();
    runs.sort();
    assert_eq!(runs.len(), 8);
    let damaged = runs[3].join("summary.json");
    let whole = read(&damaged);
    std::fs::write(&damaged, &whole[..whole.len() / 2]).unwrap();
    let intact = read(&runs[0].join("summary.json"));
    let check = saltation(&["sweep", f, "--out", o, "--check"]);
    let said = String::from_utf8_lossy(&check.stdout).into_owned();
    assert!(
        check.status.success()
            && said.contains("7 of the shard's 8 runs complete (skipped), 1 to run"),
        "{said}"
    );
    ok(&saltation(&["sweep", f, "--out", o]));
    let strip = |b: &[u8]| {
        let mut v: serde_json::Value = serde_json::from_slice(b).unwrap();
        v["counters"]["wall_seconds"] = serde_json::Value::Null;
        v
    };
    assert_eq!(strip(&read(&damaged)), strip(&whole));
    assert_eq!(read(&runs[0].join("summary.json")), intact);
    // Valid JSON that is not a run's summary (found by a trial: `{}`) is not complete either.
    std::fs::write(&damaged, b"{}").unwrap();
    let check = saltation(&["sweep", f, "--out", o, "--check"]);
    let said = String::from_utf8_lossy(&check.stdout).into_owned();
    assert!(said.contains("7 of the shard's 8 runs complete"), "{said}");
    ok(&saltation(&["sweep", f, "--out", o]));
    assert_eq!(strip(&read(&damaged)), strip(&whole));
}

/// A damaged `sweep.json` (cut short after the sweep wrote it) is named as damaged, with the
/// way to keep the runs, not called "a different sweep ... or remove it", which would have the
/// user delete complete runs (found by a trial). Deleting only sweep.json and running the
/// sweep again keeps every complete run and recomputes none; merge then reads them all.
#[test]
fn a_damaged_manifest_is_named_and_the_runs_kept() {
    let tmp = tempfile::tempdir().unwrap();
    let file = small_sweep(tmp.path(), 2);
    let out = tmp.path().join("sw");
    let (f, o) = (file.to_str().unwrap(), out.to_str().unwrap());
    ok(&saltation(&["sweep", f, "--out", o]));
    let manifest = out.join("sweep.json");
    let whole = read(&manifest);
    std::fs::write(&manifest, &whole[..whole.len() / 2]).unwrap();
    for args in [
        vec!["sweep", f, "--out", o],
        vec!["sweep", f, "--out", o, "--check"],
    ] {
        let e = saltation(&args);
        let msg = String::from_utf8_lossy(&e.stderr).into_owned();
        assert!(
            !e.status.success()
                && msg.contains("sweep.json is damaged")
                && msg.contains("delete only sweep.json")
                && !msg.contains("different sweep"),
            "{msg}"
        );
    }
    std::fs::remove_file(&manifest).unwrap();
    let said = ok(&saltation(&["sweep", f, "--out", o]));
    assert!(said.contains("8 complete before, 0 run now"), "{said}");
    assert_eq!(read(&manifest), whole);
    ok(&saltation(&["merge", o]));
}

/// `sweep --check` needs no output directory (found by trial 6: it required `--out` to check a
/// sweep file alone): without `--out` it validates the file and lists its points and runs,
/// and says nothing of a directory; a bad point is still refused, and running (no `--check`)
/// still requires `--out`. Reference: the sweep's own point and run counts.
#[test]
fn sweep_check_needs_no_output_directory() {
    let tmp = tempfile::tempdir().unwrap();
    let file = small_sweep(tmp.path(), 2);
    let f = file.to_str().unwrap();
    let check = saltation(&["sweep", f, "--check"]);
    let said = String::from_utf8_lossy(&check.stdout).into_owned();
    assert!(check.status.success(), "{said}");
    let last = said.lines().last().unwrap_or_default();
    assert!(
        last.starts_with("ok: 4 points × 2 seeds = 8 runs; shard 0/1: 8 runs")
            && !last.contains("is new")
            && !last.contains("holds"),
        "{said}"
    );
    assert_eq!(said.lines().filter(|l| l.starts_with("point ")).count(), 4);
    // With `--out`, the directory's state as before.
    let out = tmp.path().join("sw");
    let check = saltation(&["sweep", f, "--out", out.to_str().unwrap(), "--check"]);
    let said = String::from_utf8_lossy(&check.stdout).into_owned();
    assert!(said.trim_end().ends_with("is new"), "{said}");
    assert!(!out.exists(), "a check creates nothing");
    // Running needs the directory.
    let run = saltation(&["sweep", f]);
    let msg = String::from_utf8_lossy(&run.stderr).into_owned();
    assert!(!run.status.success() && msg.contains("--out"), "{msg}");
    // A bad sweep file is refused by the check alone too.
    let bad = tmp.path().join("bad.toml");
    let text = String::from_utf8(read(&file)).unwrap();
    std::fs::write(&bad, text.replace("seeds", "sedes")).unwrap();
    let e = saltation(&["sweep", bad.to_str().unwrap(), "--check"]);
    assert!(
        !e.status.success(),
        "{}",
        String::from_utf8_lossy(&e.stdout)
    );
}

/// The statistics a merge reads, known before any run exists
/// (`merge::prospective_columns`, which `merge DIR --check SWEEP` and `submit.sh` use to
/// refuse a misspelt `--fit` before queueing), are exactly the statistic columns of the
/// `runs.csv` that merging the runs writes: for a sweep of one grain without collisions and
/// for one of many grains with them (its `collisions.*` columns). Reference: the merged file.
/// (Four points, two D* by two T*: the check also refuses a design no fit can be made on.)
#[test]
fn the_prospective_columns_are_the_merged_runs_columns() {
    use saltation::studies::merge::{check_fits, prospective_columns};
    let tmp = tempfile::tempdir().unwrap();
    for (name, base, duration) in [
        ("single", "C-3.toml", 2.0),
        ("multi", "paper-multi.toml", 0.3),
    ] {
        let file = tmp.path().join(format!("{name}.toml"));
        std::fs::write(
            &file,
            format!(
                "base = {:?}\nseeds = 2\n[axes]\nduration = [{duration}]\n\"grains.diameter\" = [0.004, 0.006]\nt_star = [2, 5]\n",
                scenes().join(base).to_str().unwrap()
            ),
        )
        .unwrap();
        let out = tmp.path().join(name);
        let (f, o) = (file.to_str().unwrap(), out.to_str().unwrap());
        ok(&saltation(&["sweep", f, "--out", o]));
        ok(&saltation(&["merge", o]));
        let runs = String::from_utf8(read(&out.join("runs.csv"))).unwrap();
        let header: Vec<&str> = runs.lines().next().unwrap().split(',').collect();
        let sweep = Sweep::from_path(&file).unwrap();
        let prospective = prospective_columns(&sweep).unwrap();
        // runs.csv: the run and point columns, then the statistics.
        let merged = &header[header.len() - prospective.len()..];
        assert_eq!(prospective, merged, "{name}");
        assert!(
            !header[..header.len() - prospective.len()]
                .iter()
                .any(|c| prospective.iter().any(|p| p == c)),
            "{name}: {header:?}"
        );
        assert_eq!(
            name == "multi",
            merged.iter().any(|c| c.starts_with("collisions.")),
            "{name}"
        );
        assert!(check_fits(&sweep, &["stats.sh_over_d.mean".into()]).is_ok());
        let e = check_fits(&sweep, &["stats.sh_over_d.meen".into()]).unwrap_err();
        assert!(
            e.to_string()
                .contains("--fit stats.sh_over_d.meen: not a statistic"),
            "{e}"
        );
        // The command: refuses before any run, touches nothing in DIR.
        let fresh = tmp.path().join(format!("{name}-fresh"));
        let e = saltation(&[
            "merge",
            fresh.to_str().unwrap(),
            "--check",
            f,
            "--fit",
            "stats.nosuch",
        ]);
        assert!(!e.status.success() && !fresh.exists());
        ok(&saltation(&[
            "merge",
            fresh.to_str().unwrap(),
            "--check",
            f,
            "--fit",
            "stats.sh_over_d.mean",
        ]));
        assert!(!fresh.exists());
    }
}
