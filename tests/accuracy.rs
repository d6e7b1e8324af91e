//! `saltation accuracy --quick` (issue 6, work–precision part): the study runs, writes its
//! files, its reference agrees with SciPy's DOP853, errors fall with cost, and its numbers
//! equal the committed reference (`tests/reference/accuracy_quick.json`).

mod common;

#[test]
fn quick_accuracy_study() {
    let dir = tempfile::tempdir().unwrap();
    let s = saltation::studies::accuracy::study(dir.path(), true).unwrap();
    for f in [
        "work_precision.png",
        "work_precision.csv",
        "accuracy.md",
        "accuracy.json",
    ] {
        assert!(dir.path().join(f).exists(), "{f}");
    }
    // The reference (Dopri5, rtol 1e-13) against an independent solver: SciPy's DOP853 at
    // rtol 1e-13 (tests/common/mod.rs), landing time and apex. The scene's mean SH has no
    // outside reference; its self-convergence (rtol 1e-12 vs 1e-13) is all there is.
    let c = &s.reference_check;
    assert!(c["hop_event_time_vs_scipy_dop853"].as_f64().unwrap() < 1e-12);
    assert!(c["hop_apex_vs_scipy_dop853"].as_f64().unwrap() < 1e-11);
    assert!(c["scene_mean_sh_rtol12_vs_13"].as_f64().unwrap() < 1e-9);
    // Dopri5 on the hop problem: the error falls as rtol falls, from 1e-3 to 1e-8.
    let mut hop: Vec<_> = s
        .rows
        .iter()
        .filter(|r| r.case == "hop" && r.integrator == "dopri5")
        .collect();
    hop.sort_by(|a, b| b.setting.total_cmp(&a.setting));
    assert!(hop.len() >= 6);
    assert!(hop.last().unwrap().error < 1e-3 * hop[0].error, "{hop:?}");
    assert!(hop.windows(2).all(|w| w[1].rhs_evals >= w[0].rhs_evals));
    // RK4 at 2e-3 s is far costlier than Dopri5 at 1e-3 for a smaller error on mean SH.
    let scene = |i: &str, x: f64| {
        s.rows
            .iter()
            .find(|r| r.case == "scene" && r.integrator == i && r.setting == x)
            .unwrap()
    };
    assert!(scene("rk4", 2e-3).rhs_evals > 10.0 * scene("dopri5", 1e-3).rhs_evals);
    // The sampling error of mean SH/D is the standard error of a mean, CV/√n, over the
    // scene's counted hops; the quick study's scene has fewer hops than the full one
    // (README: 2.6 %), here about 6.5 %.
    let se = s.sh_cv / (s.scene_hops as f64).sqrt();
    assert!(
        (s.sampling_error - se).abs() <= 1e-12 * se
            && s.sampling_error > 0.03
            && s.sampling_error < 0.1,
        "{} vs CV/√n = {se}",
        s.sampling_error
    );
    common::golden::check(
        "accuracy_quick",
        &serde_json::json!({
            "sampling_error": s.sampling_error,
            "sh_cv": s.sh_cv,
            "scene_hops": s.scene_hops,
            "crossover_rtol": s.crossover_rtol,
        }),
        1e-9,
        1e-15,
    );
    let md = std::fs::read_to_string(dir.path().join("accuracy.md")).unwrap();
    assert!(md.contains("Crossover") && md.contains("0.01 %"));
}

/// `saltation accuracy --quick` through the binary: exits 0, writes its four files, and its
/// accuracy.json carries the same sampling error as the committed reference.
#[test]
fn quick_accuracy_through_the_binary() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("a");
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_saltation"))
        .args(["accuracy", "--quick", "--out", out.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for f in [
        "work_precision.png",
        "work_precision.csv",
        "accuracy.md",
        "accuracy.json",
    ] {
        assert!(std::fs::metadata(out.join(f)).unwrap().len() > 0, "{f}");
    }
    let v: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("accuracy.json")).unwrap()).unwrap();
    let reference: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(common::golden::path("accuracy_quick")).unwrap(),
    )
    .unwrap();
    for key in ["sampling_error", "sh_cv", "scene_hops"] {
        let (a, b) = (v[key].as_f64(), reference[key].as_f64());
        assert!(
            a.is_some() && (a.unwrap() - b.unwrap()).abs() <= 1e-9 * b.unwrap().abs(),
            "{key}: {a:?} vs {b:?}"
        );
    }
}
