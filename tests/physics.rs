//! Physics of one grain (issue 3): settling velocity, Table 1, the flight model against the
//! reference model, and the flow profiles.

use saltation::integrators::System;
use saltation::physics::reference::{Ref2002, Ref2002Params};
use saltation::physics::{
    flume_shear_velocity, numbers, DragLaw, Flight, Fluid, ForceSet, Grain, LogLaw, Roughness,
};

const WATER: Fluid = Fluid {
    density: 1000.0,
    kinematic_viscosity: 1.0e-6,
    gravity: 9.81,
};

/// A 10 µm quartz grain settles at Re ≈ 1e-3, where Clift–Gauvin's correction
/// `0.15 Re^0.687` is about 1e-3: the Stokes velocity `(s − 1) g D²/(18ν)` (analytic) to 0.2 %.
#[test]
fn settling_velocity_of_a_tiny_grain_is_the_stokes_velocity() {
    let g = Grain {
        diameter: 10e-6,
        density: 2650.0,
    };
    let stokes = 1.65 * 9.81 * g.diameter.powi(2) / (18.0 * 1.0e-6);
    let w = numbers::settling_velocity(&g, &WATER, DragLaw::CliftGauvin).unwrap();
    assert!(
        ((w - stokes) / stokes).abs() < 2e-3,
        "{w} vs Stokes {stokes}"
    );
    assert!(w < stokes, "the inertial correction slows the grain");
}

/// A 6 mm grain of s = 1.08 (the paper's flume grains): the drag balance
/// `½ρA C_D(Re) w² = (ρs − ρ)Vg` solved independently here by Newton's method on
/// Clift–Gauvin's C_D written out from its formula.
#[test]
fn settling_velocity_of_a_6mm_grain_solves_the_drag_balance() {
    let (d, rho_s) = (0.006, 1080.0);
    let g = Grain {
        diameter: d,
        density: rho_s,
    };
    let cd = |re: f64| {
        24.0 / re * (1.0 + 0.15 * re.powf(0.687)) + 0.42 / (1.0 + 42500.0 * re.powf(-1.16))
    };
    let weight = (rho_s - 1000.0) * std::f64::consts::PI * d.powi(3) / 6.0 * 9.81;
    let area = std::f64::consts::PI * d * d / 4.0;
    let f = |w: f64| 0.5 * 1000.0 * area * cd(w * d / 1e-6) * w * w - weight;
    let mut w = 0.1;
    for _ in 0..50 {
        let h = 1e-7 * w;
        w -= f(w) / ((f(w + h) - f(w - h)) / (2.0 * h));
    }
    let ours = numbers::settling_velocity(&g, &WATER, DragLaw::CliftGauvin).unwrap();
    assert!(((ours - w) / w).abs() < 1e-9, "{ours} vs independent {w}");
    assert!((ours - 0.1091).abs() < 1e-3);
}

/// The paper's Table 1 (`reference/table1.csv`): B = 0.30 m, H = 0.05 m.
const TABLE1: [(&str, f64, f64, f64, f64, f64); 6] = [
    // run, density g/cm³, slope, u* cm/s, u*c cm/s, θ as printed
    ("C-1", 1.08, 0.003, 3.32, 1.68, 0.066),
    ("C-2", 1.08, 0.004, 3.84, 1.68, 0.099),
    ("C-3", 1.08, 0.005, 4.29, 1.68, 0.131),
    ("C-4", 1.78, 0.006, 4.70, 4.41, 0.234),
    ("C-5", 1.08, 0.007, 5.07, 1.68, 0.391),
    ("C-6", 1.78, 0.008, 5.42, 4.41, 0.546),
];

/// `u* = √(g R_h S0)` with `R_h = BH/(B + 2H)` reproduces the printed u* of every run to
/// 0.01 cm/s (the printed precision).
#[test]
fn table1_shear_velocity_follows_from_the_flume_geometry() {
    for (run, _, slope, ustar, _, _) in TABLE1 {
        let u = flume_shear_velocity(9.81, 0.30, 0.05, slope) * 100.0;
        assert!(
            (u - ustar).abs() <= 0.005 + 1e-9,
            "{run}: {u:.4} cm/s vs printed {ustar}"
        );
    }
}

/// D* and T* of every run from the printed D, ρs, u*, u*c: D* = 55.34 (s = 1.08) and
/// 118.23 (s = 1.78); T* from its definition.
#[test]
fn table1_d_star_and_t_star() {
    for (run, rho, _, ustar, ucrit, _) in TABLE1 {
        let g = Grain {
            diameter: 0.006,
            density: rho * 1000.0,
        };
        let ds = numbers::d_star(&g, &WATER);
        let expected = if rho == 1.08 { 55.344 } else { 118.233 };
        assert!((ds - expected).abs() < 0.01, "{run}: D* = {ds}");
        // T* = (u*² − u*c²)/u*c², worked out by hand from the printed columns.
        let expected_ts = match run {
            "C-1" => 2.905329,
            "C-2" => 4.224490,
            "C-3" => 5.520727,
            "C-4" => 0.135844,
            "C-5" => 8.107462,
            _ => 0.510502,
        };
        let ts = numbers::transport_stage(ustar / 100.0, ucrit / 100.0);
        assert!((ts - expected_ts).abs() < 1e-6, "{run}: T* = {ts}");
    }
    // T* ranges over 0.136 (C-4) … 8.11 (C-5).
    let ts = |u: f64, c: f64| numbers::transport_stage(u, c);
    assert!((ts(0.0470, 0.0441) - 0.1359).abs() < 1e-3);
    assert!((ts(0.0507, 0.0168) - 8.108).abs() < 1e-2);
}

/// The printed "dimensionless shear stress" column is NOT θ = u*²/((s − 1)gD) of its own row
/// (C-1: printed 0.066, computed 0.234). Three printed values equal the computed θ of other
/// rows (printed C-4 = θ(C-1), C-5 = θ(C-3), C-6 = θ(C-5)), which suggests rows mixed up in
/// print. We use θ computed from u*, s and D (docs/model.md, "Misprints").
#[test]
fn table1_printed_theta_is_not_reproducible() {
    let theta = |rho: f64, u: f64| {
        numbers::shields(
            &Grain {
                diameter: 0.006,
                density: rho * 1000.0,
            },
            &WATER,
            u / 100.0,
        )
    };
    let computed: Vec<f64> = TABLE1.iter().map(|r| theta(r.1, r.3)).collect();
    for (r, c) in TABLE1.iter().zip(&computed) {
        assert!(
            (c - r.5).abs() > 0.01,
            "{}: printed θ unexpectedly reproducible",
            r.0
        );
    }
    assert!((computed[0] - TABLE1[3].5).abs() < 0.0015);
    assert!((computed[2] - TABLE1[4].5).abs() < 0.0015);
    assert!((computed[4] - TABLE1[5].5).abs() < 0.0015);
}

/// van Rijn's critical Shields curve does not give the printed u*c (1.68 and 4.41 cm/s): it
/// gives 1.40 and 4.88 cm/s. The scenes therefore use the printed u*c (docs/model.md).
#[test]
fn table1_critical_shear_velocity_is_not_van_rijn() {
    for (rho, printed, expected) in [(1.08, 1.68, 1.40), (1.78, 4.41, 4.88)] {
        let g = Grain {
            diameter: 0.006,
            density: rho * 1000.0,
        };
        let tc = numbers::critical_shields_van_rijn(numbers::d_star(&g, &WATER));
        let u = numbers::critical_shear_velocity(&g, &WATER, tc) * 100.0;
        assert!((u - expected).abs() < 0.01, "{u}");
        assert!((u - printed).abs() > 0.2);
    }
}

/// With the reference settings the configurable flight model is "ref-2002" to roundoff (it
/// evaluates `ln z − ln z0` where the reference has `ln(z/z0)`).
#[test]
fn flight_model_with_reference_settings_is_ref2002() {
    let p = Ref2002Params::default();
    let reference = Ref2002::new(p, false);
    let flow = LogLaw::with_roughness(
        p.shear_velocity,
        p.kappa,
        Roughness::Rough,
        p.diameter,
        p.nu,
        None,
    )
    .unwrap();
    let flight = Flight::new(
        Grain {
            diameter: p.diameter,
            density: p.s * p.rho,
        },
        WATER,
        flow,
        ForceSet::default(),
        p.slope,
    );
    for y in [
        [0.0, 0.012, 0.1, 0.1],
        [0.3, 0.0043, 0.5, -0.2],
        [0.0, 0.05, 0.0, 0.0],
        [1.0, 0.0031, 0.3, 0.0],
    ] {
        let (mut a, mut b) = ([0.0; 4], [0.0; 4]);
        reference.rhs(0.0, &y, &mut a);
        flight.rhs(&y, &mut b);
        for i in 0..4 {
            assert!(
                (a[i] - b[i]).abs() <= 1e-13 * a[i].abs().max(1e-12),
                "{y:?}: {a:?} vs {b:?}"
            );
        }
    }
}

/// z0 fitted to a mean velocity reproduces that mean velocity; van Rijn's blend adds the
/// smooth-wall part `0.11 ν/u*`; the surface caps the profile.
#[test]
fn flow_profiles() {
    let (ustar, h, ks) = (0.0429, 0.05, 0.006);
    let fitted = LogLaw::with_roughness(
        ustar,
        0.41,
        Roughness::FittedToMeanVelocity(0.603),
        ks,
        1e-6,
        Some(h),
    )
    .unwrap();
    assert!((fitted.mean_velocity().unwrap() - 0.603).abs() < 1e-12);
    let vr = LogLaw::with_roughness(ustar, 0.41, Roughness::VanRijn, ks, 1e-6, None).unwrap();
    // 0.11 · 1e-6/0.0429 + 0.033 · 0.006 = 2.5641e-6 + 1.98e-4 m, worked out by hand.
    assert!((vr.z0 - 2.005641e-4).abs() < 1e-10, "{}", vr.z0);
    let rough = LogLaw::with_roughness(ustar, 0.41, Roughness::Rough, ks, 1e-6, Some(h)).unwrap();
    assert_eq!(rough.velocity(0.2), rough.velocity(h));
    assert_eq!(rough.velocity(rough.z0 * 0.5), 0.0);
    assert!((rough.velocity(rough.z0 * std::f64::consts::E) - ustar / 0.41).abs() < 1e-15);
    // Unreachable mean velocity: an error, not a wrong z0.
    assert!(LogLaw::with_roughness(
        ustar,
        0.41,
        Roughness::FittedToMeanVelocity(100.0),
        ks,
        1e-6,
        Some(h)
    )
    .is_err());
}

/// The options no other test exercised, each against a value computed here by hand from its
/// formula (not through the library's code), at one state: C-3 flow (u* = 0.0429 m/s,
/// κ = 0.41, z0 = k_s/30 = 2e-4 m), a 6 mm grain of s = 1.08, slope 0, centre at z = 0.01 m,
/// at rest (u = w = 0), so u_r = u_f(z) = (u*/κ) ln(z/z0), w_r = 0.
fn c3_state_flight(forces: ForceSet) -> (Flight, f64, f64, f64, f64) {
    let (ustar, z0, z) = (0.0429, 0.006 / 30.0, 0.01);
    let flow = LogLaw::new(ustar, 0.41, z0, None);
    let grain = Grain {
        diameter: 0.006,
        density: 1080.0,
    };
    let flight = Flight::new(grain, WATER, flow, forces, 0.0);
    let uf = ustar / 0.41 * (z / z0).ln();
    let vol = std::f64::consts::PI * 0.006f64.powi(3) / 6.0;
    let area = std::f64::consts::PI * 0.006 * 0.006 / 4.0;
    let m_eff = (1080.0 + forces.added_mass_coefficient * 1000.0) * vol;
    let weight = 80.0 * vol * 9.81;
    (flight, uf, area, m_eff, weight)
}

/// Constant drag C_D = 0.8: du/dt = ½ ρ A C_D u_r² / m_eff, dw/dt = −W/m_eff (no lift).
#[test]
fn constant_drag_against_its_formula() {
    let forces = ForceSet {
        drag: DragLaw::Constant(0.8),
        lift: saltation::physics::LiftModel::None,
        added_mass_coefficient: 0.5,
    };
    let (f, uf, area, m_eff, weight) = c3_state_flight(forces);
    let (du, dw) = f.acceleration(0.01, 0.0, 0.0);
    let du_hand = 0.5 * 1000.0 * area * 0.8 * uf * uf / m_eff;
    assert!((du - du_hand).abs() < 1e-12 * du_hand, "{du} vs {du_hand}");
    assert!((dw + weight / m_eff).abs() < 1e-12, "{dw}");
    // Against Clift–Gauvin at the same state: C_D(Re) with Re = u_r D/ν ≈ 2456 is ≈ 0.40.
    let re = uf * 0.006 / 1e-6;
    let cd_cg = 24.0 / re * (1.0 + 0.15 * re.powf(0.687)) + 0.42 / (1.0 + 42500.0 * re.powf(-1.16));
    let cg = Flight::new(
        f.grain,
        WATER,
        f.flow,
        ForceSet {
            drag: DragLaw::CliftGauvin,
            ..forces
        },
        0.0,
    );
    let (du_cg, _) = cg.acceleration(0.01, 0.0, 0.0);
    assert!((du_cg / du - cd_cg / 0.8).abs() < 1e-12);
}

/// Saffman-type lift, α_L = 20 (van Rijn 1984): F_L = α_L ρ ν^½ D² u_r |du_f/dz|^½ with
/// du_f/dz = u*/(κ z); dw/dt = (F_L − W)/m_eff.
#[test]
fn saffman_lift_against_its_formula() {
    let forces = ForceSet {
        drag: DragLaw::CliftGauvin,
        lift: saltation::physics::LiftModel::Saffman { alpha: 20.0 },
        added_mass_coefficient: 0.5,
    };
    let (f, uf, _, m_eff, weight) = c3_state_flight(forces);
    let dudz: f64 = 0.0429 / (0.41 * 0.01);
    let lift = 20.0 * 1000.0 * 1e-3 * 0.006 * 0.006 * uf * dudz.sqrt();
    let (_, dw) = f.acceleration(0.01, 0.0, 0.0);
    let hand = (lift - weight) / m_eff;
    assert!((dw - hand).abs() < 1e-12 * hand.abs(), "{dw} vs {hand}");
    // The numbers: u_r = 0.409331 m/s, |du/dz|^½ = 3.2347 s^-½, F_L = 9.5333e-4 N.
    assert!(
        (uf - 0.409331).abs() < 1e-6 && (lift - 9.5333e-4).abs() < 1e-7,
        "{uf} {lift}"
    );
}

/// Stokes damping of the restitution (Legendre et al. 2006): e_wet = e exp(−35/St),
/// St = ρs |v_n| D/(9μ). A 6 mm grain of 1080 kg/m³ hitting at 0.1 m/s in water
/// (μ = 1e-3 Pa s): St = 72, e_wet = 0.65 exp(−35/72) = 0.39976; off, e is returned as is;
/// at rest (St = 0) nothing rebounds.
#[test]
fn stokes_damping_against_its_formula() {
    use saltation::collision::ReboundLaw;
    let on = ReboundLaw {
        stokes_damping: true,
        ..ReboundLaw::default()
    };
    let st: f64 = 1080.0 * 0.1 * 0.006 / (9.0 * 1e-3);
    assert!((st - 72.0).abs() < 1e-12);
    let e = on.effective_restitution(0.1, 1080.0, 0.006, 1e-3);
    assert!((e - 0.65 * (-35.0f64 / 72.0).exp()).abs() < 1e-15);
    assert!((e - 0.39976).abs() < 1e-5, "{e}");
    assert_eq!(
        ReboundLaw::default().effective_restitution(0.1, 1080.0, 0.006, 1e-3),
        0.65
    );
    assert_eq!(on.effective_restitution(0.0, 1080.0, 0.006, 1e-3), 0.0);
    // And a scene switches it on.
    let s = saltation::scene::Scene::from_toml(
        "[flow]\nshear_velocity = 0.0429\n[bed]\nstokes_damping = true\n",
    )
    .unwrap();
    assert!(s.bed.rebound.stokes_damping);
    assert!((WATER.density * WATER.kinematic_viscosity - 1e-3).abs() < 1e-18);
}

/// Every roughness choice of a scene gives the z0 of its formula, with k_s = 6 mm:
/// rough k_s/30 = 2e-4 m; van Rijn 0.11 ν/u* + 0.033 k_s = 2.0056e-4 m; given as given;
/// fitted such that the depth average (u*/κ)(ln(H/z0) − 1 + z0/H) is the mean velocity.
#[test]
fn every_roughness_choice_of_a_scene() {
    let z0 = |extra: &str| {
        saltation::scene::Scene::from_toml(&format!(
            "[flow]\nshear_velocity = 0.0429\ndepth = 0.05\n{extra}"
        ))
        .unwrap()
        .flow
        .z0
    };
    assert!((z0("roughness = \"rough\"\n") - 2e-4).abs() < 1e-18);
    let vr = 0.11 * 1e-6 / 0.0429 + 0.033 * 0.006;
    assert!((z0("roughness = \"van_rijn\"\n") - vr).abs() < 1e-18);
    assert!((vr - 2.00564e-4).abs() < 1e-9);
    assert_eq!(z0("roughness = \"given\"\nz0 = 3e-4\n"), 3e-4);
    let fitted = z0("roughness = \"fitted\"\nmean_velocity = 0.603\n");
    let mean = 0.0429 / 0.41 * ((0.05 / fitted).ln() - 1.0 + fitted / 0.05);
    assert!((mean - 0.603).abs() < 1e-9, "{mean}");
    // C-3's 60.3 cm/s needs z0 = 5.786e-5 m (bisection by hand), smoother than k_s/30.
    assert!((fitted - 5.7858e-5).abs() < 1e-9, "{fitted}");
}
