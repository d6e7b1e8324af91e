//! The paper's experimental analysis, Eqs. 4–10 (issue 7), on synthetic measurements from the
//! forward model (`synth-collisions`), where the truth is known.

use saltation::analysis::calibration::{
    analyse, calibrate, chi_square_angles, gamma_q, min_norm_k, momentum_system, parse_csv,
    synthesize, synthesize_with_truth, Measurement,
};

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

/// Measurement noise inflates σ_ln (errors in variables): larger noise, larger bias. At 5 %
/// noise the fitted σ_ln is well above the true 1.761. A calibration from noisy films
/// overstates the spread of β.
#[test]
fn measurement_noise_inflates_sigma() {
    let c = calibrate(&synthesize(2000, 4, 0.05, G), Vec::new(), 0.5, G).unwrap();
    assert!(c.beta.sigma_ln > 2.2, "{:?}", c.beta);
    assert!(
        c.beta.n_censored > 50,
        "β ≤ 0 estimates are kept as censored: {:?}",
        c.beta
    );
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
    for key in ["n_rows", "n_kept", "k_share_05", "k_share_1"] {
        assert!(v[key].is_number(), "{key}");
    }
    for key in ["mu_ln", "sigma_ln", "se_mu", "se_sigma"] {
        assert!(v["beta"][key].is_number(), "beta.{key}");
    }
    for key in ["chi2", "dof", "p_value"] {
        assert!(v["angle"][key].is_number(), "angle.{key}");
    }
    assert_eq!(v["n_rows"], 300);
    for name in [
        "calibration.json",
        "collision.toml",
        "k.png",
        "phi.png",
        "beta.png",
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
