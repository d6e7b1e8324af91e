//! `saltation accuracy --quick` (issue 6, work–precision part): the study runs, writes its
//! files, its reference is converged, and errors fall with cost.

#[test]
fn quick_accuracy_study() {
    let dir = tempfile::tempdir().unwrap();
    let s = saltation::accuracy::study(dir.path(), true).unwrap();
    for f in [
        "work_precision.png",
        "work_precision.csv",
        "accuracy.md",
        "accuracy.json",
    ] {
        assert!(dir.path().join(f).exists(), "{f}");
    }
    // The reference (Dopri5, rtol 1e-13) agrees with rtol 1e-12 and with SciPy's DOP853.
    let c = &s.reference_check;
    assert!(c["hop_event_time_rtol12_vs_13"].as_f64().unwrap() < 1e-12);
    assert!(c["hop_event_time_vs_scipy_dop853"].as_f64().unwrap() < 1e-12);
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
    assert!(s.sampling_error > 0.0 && s.sampling_error < 0.2);
    let md = std::fs::read_to_string(dir.path().join("accuracy.md")).unwrap();
    assert!(md.contains("Crossover") && md.contains("0.01 %"));
}
