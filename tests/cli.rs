//! The small commands: `numbers` and `scene`.

use std::process::Command;

fn saltation(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_saltation"))
        .args(args)
        .output()
        .unwrap()
}

/// `numbers` for the paper's C-3 grain and flume: u* from the geometry is the printed
/// 4.29 cm/s (Table 1), D* = 55.34, T* from the printed u*c = 1.68 cm/s.
#[test]
fn numbers_for_table1_c3() {
    let o = saltation(&[
        "numbers",
        "--diameter",
        "0.006",
        "--density",
        "1080",
        "--critical-shear-velocity",
        "0.0168",
        "--flume-width",
        "0.30",
        "--depth",
        "0.05",
        "--slope",
        "0.005",
        "--json",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let f = |k: &str| v[k].as_f64().unwrap_or_else(|| panic!("{k}: {v}"));
    // Worked by hand (python, double precision): R_h = 0.3·0.05/0.4 = 0.0375 m,
    // u* = √(9.81·0.0375·0.005) = 0.0428879354 m/s; T* = (u*² − 0.0168²)/0.0168² = 5.51705995;
    // θ = u*²/((1.08 − 1)·9.81·0.006) = 0.390625 exactly; D* = 0.006·(0.08·9.81/1e-12)^(1/3).
    assert!((f("shear_velocity") - 0.042_887_935_366).abs() < 1e-11);
    assert!((f("d_star") - 55.344_047_215).abs() < 1e-8);
    assert!((f("t_star") - 5.517_059_949).abs() < 1e-8);
    assert!((f("theta") - 0.390_625).abs() < 1e-12);
    assert_eq!(f("critical_shear_velocity"), 0.0168);
    assert!((f("settling_velocity") - 0.1091).abs() < 1e-3);
}

/// Keys whose inputs are missing are null; van Rijn's curve gives u*c when none is given.
#[test]
fn numbers_without_a_flow() {
    let o = saltation(&[
        "numbers",
        "--diameter",
        "0.006",
        "--density",
        "1080",
        "--json",
    ]);
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert!(v["theta"].is_null() && v["t_star"].is_null() && v["shear_velocity"].is_null());
    assert!((v["critical_shear_velocity"].as_f64().unwrap() - 0.0140).abs() < 1e-4);
    // van Rijn (1984): θc = 0.013 D*^0.29 for 20 < D* ≤ 150; D* = 55.344047 gives
    // θc = 0.0416326368 and u*c = √(θc·0.08·9.81·0.006) = 0.0140014 m/s (worked by hand).
    assert!((v["theta_c"].as_f64().unwrap() - 0.041_632_637).abs() < 1e-8);
    assert!((v["critical_shear_velocity"].as_f64().unwrap() - 0.014_001_42).abs() < 1e-7);
}

#[test]
fn numbers_rejects_bad_input() {
    for args in [
        vec!["--diameter=-1", "--density", "1080"],
        vec!["--diameter", "0.006", "--density", "900"],
        vec![
            "--diameter",
            "0.006",
            "--density",
            "1080",
            "--depth",
            "0.05",
        ],
    ] {
        let o = saltation(&[&["numbers"][..], &args[..]].concat());
        assert_eq!(o.status.code(), Some(1), "{args:?}");
        assert!(String::from_utf8_lossy(&o.stderr).starts_with("saltation: error:"));
    }
}

/// `scene --template` prints a scene that `scene --check` accepts.
#[test]
fn scene_template_round_trips() {
    let o = saltation(&["scene", "--template"]);
    assert!(o.status.success());
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("t.toml");
    std::fs::write(&p, &o.stdout).unwrap();
    let c = saltation(&["scene", "--check", p.to_str().unwrap()]);
    assert!(c.status.success());
    assert_eq!(String::from_utf8_lossy(&c.stdout).trim(), "ok");
    // The template's integrator comments name every adaptive method, `auto` included.
    let text = String::from_utf8_lossy(&o.stdout).into_owned();
    assert!(
        text.contains("# adaptive methods (dopri5, dop853, rodas, auto) only"),
        "{text}"
    );
    // --template and --check together are refused before anything is printed (found by a
    // trial: both printed the template to stdout, then failed the check with exit 1).
    let both = saltation(&["scene", "--template", "--check", p.to_str().unwrap()]);
    assert_eq!(both.status.code(), Some(2));
    assert!(both.stdout.is_empty());
    assert!(
        String::from_utf8_lossy(&both.stderr).contains("cannot be used with"),
        "{}",
        String::from_utf8_lossy(&both.stderr)
    );
}

/// `help` is a command like the others: `help --help` describes it, `help run` prints the
/// help of `run`, an unknown name is an error.
#[test]
fn help_command_and_its_own_help() {
    let o = saltation(&["help", "--help"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stdout).contains("Usage: saltation help"));
    let o = saltation(&["help", "run"]);
    assert!(o.status.success());
    let t = String::from_utf8_lossy(&o.stdout);
    assert!(
        t.contains("Usage: saltation run") && t.contains("--out <DIR>"),
        "{t}"
    );
    let o = saltation(&["help", "no-such-command"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("no-such-command"));
}

/// `reproduce --help` says how many conditions `--quick` runs, and that number is the one the
/// library runs.
#[test]
fn reproduce_help_counts_the_quick_conditions() {
    let n = saltation::studies::reproduce::conditions(true).len();
    assert_eq!(n, 9);
    let o = saltation(&["reproduce", "--help"]);
    assert!(o.status.success());
    let t = String::from_utf8_lossy(&o.stdout);
    assert!(t.contains(&format!("{n} conditions")), "{t}");
}

/// `run --help` states the rules for an existing `--out`.
#[test]
fn run_help_states_the_out_rules() {
    let o = saltation(&["run", "--help"]);
    let t = String::from_utf8_lossy(&o.stdout);
    assert!(
        t.contains("refused") && t.contains("130") && t.contains("staging"),
        "{t}"
    );
}

/// Contradictory or out-of-range flags and keys that were accepted silently or failed late
/// (new-user trial): each is refused up front with a non-zero exit and a message naming it.
#[test]
fn contradictions_and_ranges_refused_up_front() {
    let refused = |args: &[&str], needle: &str| {
        let o = saltation(args);
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success(), "{args:?} was accepted");
        assert!(err.contains(needle), "{args:?}: {err}");
        assert!(!err.contains("panicked"), "{args:?}: {err}");
    };
    // numbers: u* given twice.
    refused(
        &[
            "numbers",
            "--diameter",
            "0.006",
            "--density",
            "1080",
            "--shear-velocity",
            "0.0429",
            "--flume-width",
            "0.3",
            "--depth",
            "0.05",
            "--slope",
            "0.005",
        ],
        "--shear-velocity and --flume-width",
    );
    // numbers outside the scene's ranges.
    refused(
        &["numbers", "--diameter", "1e-9", "--density", "2650"],
        "--diameter = 1e-9: must be in [1e-5, 0.5]",
    );
    refused(
        &["numbers", "--diameter", "5", "--density", "2650"],
        "--diameter = 5: must be in [1e-5, 0.5]",
    );
    // bench-problem --repeat 0.
    refused(
        &[
            "bench-problem",
            "--problem",
            "hop",
            "--integrator",
            "dopri5",
            "--repeat",
            "0",
        ],
        "--repeat = 0",
    );
    // reproduce --beta-max outside the scene's range, before anything runs (--out is never
    // created).
    let out = std::env::temp_dir().join(format!("saltation-cli-beta-{}", std::process::id()));
    refused(
        &[
            "reproduce",
            "--beta-max",
            "1e9",
            "--out",
            out.to_str().unwrap(),
        ],
        "--beta-max = 1000000000: must be in [1e-6, 1e6]",
    );
    assert!(!out.exists());
    // A scene with u* and the flume geometry both.
    let scene =
        std::env::temp_dir().join(format!("saltation-cli-flume-{}.toml", std::process::id()));
    std::fs::write(
        &scene,
        "[flow]\nshear_velocity = 0.0429\nflume_width = 0.3\ndepth = 0.05\nslope = 0.005\n",
    )
    .unwrap();
    refused(
        &["scene", "--check", scene.to_str().unwrap()],
        "flow.shear_velocity, flow.flume_width",
    );
    std::fs::remove_file(&scene).unwrap();
}

/// A study's seeds `seed … seed + seeds − 1` may not pass u64::MAX (they wrapped round to 0,
/// 1, … and repeated other seeds' runs; found by a trial): refused naming both flags and the
/// largest allowed `--seed`, exit 1, nothing written. At the limit itself, the range is valid.
#[test]
fn seed_ranges_past_the_largest_seed_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("o");
    let o = out.to_str().unwrap();
    for args in [
        vec![
            "reproduce",
            "--quick",
            "--seed",
            "18446744073709551615",
            "--out",
            o,
        ],
        vec![
            "study",
            "sensitivity",
            "--seed",
            "18446744073709551614",
            "--out",
            o,
        ],
        vec![
            "study",
            "readings",
            "--seed",
            "18446744073709551610",
            "--out",
            o,
        ],
    ] {
        let r = saltation(&args);
        let err = String::from_utf8_lossy(&r.stderr).into_owned();
        assert_eq!(r.status.code(), Some(1), "{args:?}: {err}");
        assert!(
            err.contains("--seed = ") && err.contains("--seed must be at most"),
            "{err}"
        );
        assert!(!out.exists());
    }
    let r = saltation(&[
        "reproduce",
        "--quick",
        "--seeds",
        "1",
        "--seed",
        "18446744073709551615",
        "--out",
        o,
    ]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
}
