//! Every default has one home (issue 11): the template shows exactly those defaults, and a
//! validated scene's `file` (every default filled in) validates to the same scene.

use saltation::collision::bed::{
    DEFAULT_CREST_LEVEL_IN_D_BED, DEFAULT_MAX_REPEATED_IMPACTS, DEFAULT_STOP_APEX_FRACTION,
};
use saltation::collision::pair::{PAPER_MU_LN, PAPER_SIGMA_LN};
use saltation::collision::{BedModel, BetaLaw, OnStop, ReboundLaw};
use saltation::integrators::{ATOL_PER_RTOL, DEFAULT_DT, DEFAULT_RTOL};
use saltation::physics::flow::DEFAULT_KAPPA;
use saltation::physics::forces::{
    DEFAULT_ADDED_MASS_COEFFICIENT, DEFAULT_LIFT_COEFFICIENT, DEFAULT_SAFFMAN_ALPHA,
};
use saltation::physics::{numbers, DragLaw, Fluid, ForceSet, Grain, LiftModel};
use saltation::scene::{
    FlowSection, IntegratorChoice, IntegratorSection, Scene, SceneFile, DEFAULT_DT_OUT,
    DEFAULT_DURATION, DEFAULT_RELEASE_HEIGHT, DEFAULT_SEED, DEFAULT_WINDOW_MAX, PAPER_BATCHES,
    PAPER_RELEASE_HEIGHTS, PAPER_RELEASE_INTERVAL, PAPER_RELEASE_JITTER, TEMPLATE,
};

/// `text` with `from` (which must occur exactly once) replaced by `to`.
fn edit(text: &str, from: &str, to: &str) -> String {
    assert_eq!(text.matches(from).count(), 1, "`{from}` once in\n{text}");
    text.replace(from, to)
}

/// `text` with each of `edits` applied in turn.
fn edits(text: &str, edits: &[(&str, &str)]) -> String {
    edits
        .iter()
        .fold(text.to_string(), |t, (a, b)| edit(&t, a, b))
}

fn scene(text: &str) -> Scene {
    Scene::from_toml(text).unwrap_or_else(|e| panic!("{e}\n{text}"))
}

/// The only values the template gives that are not defaults: run C-3's flow (Table 1).
fn c3_flow_only() -> SceneFile {
    SceneFile::default().with_flow(FlowSection {
        shear_velocity: Some(0.0429),
        depth: Some(0.05),
        slope: Some(0.005),
        critical_shear_velocity: Some(0.0168),
        ..FlowSection::default()
    })
}

#[test]
fn the_template_parses_and_is_the_builders_base() {
    assert_eq!(SceneFile::template(), SceneFile::parse(TEMPLATE).unwrap());
    SceneFile::template().validate().unwrap();
}

/// Every key the template writes out, apart from C-3's flow, is a default: the template's
/// scene equals the scene of a file with only those flow keys (their filled-in files too).
#[test]
fn the_template_writes_only_defaults_besides_the_c3_flow() {
    let template = SceneFile::template().validate().unwrap();
    let minimal = c3_flow_only().validate().unwrap();
    assert_eq!(template, minimal);
}

/// The template's values are the ones of each default's home.
#[test]
fn the_template_defaults_are_the_homes() {
    let s = scene(TEMPLATE);
    assert_eq!(s.seed, DEFAULT_SEED);
    assert_eq!(s.duration, DEFAULT_DURATION);
    assert_eq!(s.fluid, Fluid::default());
    assert_eq!(s.grain, Grain::default());
    assert_eq!(s.count, 1);
    assert_eq!(s.release(0).height, DEFAULT_RELEASE_HEIGHT);
    assert_eq!(s.flow.kappa, DEFAULT_KAPPA);
    assert_eq!(s.bed.model, BedModel::default());
    assert_eq!(s.bed.geometry.diameter, s.grain.diameter);
    assert_eq!(
        s.bed.geometry.crest_level,
        DEFAULT_CREST_LEVEL_IN_D_BED * s.grain.diameter
    );
    assert_eq!(s.bed.rebound, ReboundLaw::default());
    assert_eq!(s.bed.stop_apex_fraction, DEFAULT_STOP_APEX_FRACTION);
    assert_eq!(s.bed.max_repeated_impacts, DEFAULT_MAX_REPEATED_IMPACTS);
    assert_eq!(s.bed.on_stop, OnStop::default());
    assert_eq!(s.collision, None);
    assert_eq!(
        s.forces,
        ForceSet {
            drag: DragLaw::CliftGauvin,
            lift: LiftModel::WibergSmith {
                coefficient: DEFAULT_LIFT_COEFFICIENT
            },
            added_mass_coefficient: DEFAULT_ADDED_MASS_COEFFICIENT,
        }
    );
    // The flight's own default force set agrees with the homes.
    assert_eq!(s.forces, ForceSet::default());
    assert_eq!(
        s.integrator,
        IntegratorChoice::Dopri5 {
            rtol: DEFAULT_RTOL,
            atol: DEFAULT_RTOL * ATOL_PER_RTOL
        }
    );
    assert_eq!(s.trajectories_dt, None);
    // u*c: the template gives C-3's measured value; without it, van Rijn's chain.
    let mut f = SceneFile::template();
    f.flow.critical_shear_velocity = None;
    let v = f.validate().unwrap();
    assert_eq!(
        v.critical_shear_velocity,
        numbers::critical_shear_velocity_van_rijn(&v.grain, &v.fluid)
    );
    assert_eq!(v.critical_shear_velocity_source, "van_rijn_1984");
}

/// The keys the template shows commented out with their default value, uncommented, give the
/// same scene as leaving them out (under the options they apply to).
#[test]
fn the_templates_commented_out_defaults_are_the_defaults() {
    // Keys that always apply.
    let written = edits(
        TEMPLATE,
        &[
            ("# roughness_height = 0.006", "roughness_height = 0.006"),
            (
                "# diameter = 0.006        # m, default the grain",
                "diameter = 0.006 #",
            ),
        ],
    );
    assert_eq!(scene(&written), scene(TEMPLATE));

    // The crest level is shown rounded: 0.2 × 0.006 is 0.0012 to 16 digits.
    let crest = scene(&edit(
        TEMPLATE,
        "# crest_level = 0.0012",
        "crest_level = 0.0012",
    ));
    let default = scene(TEMPLATE).bed.geometry.crest_level;
    assert!((crest.bed.geometry.crest_level - default).abs() <= 1e-15 * default);

    // Collision keys, under a collision model.
    let paper = edit(TEMPLATE, "model = \"none\"", "model = \"paper\"");
    let written = edits(
        &paper,
        &[
            ("# beta = \"lognormal\"", "beta = \"lognormal\""),
            ("# beta_mu_ln = -0.354", "beta_mu_ln = -0.354"),
            ("# beta_sigma_ln = 1.761", "beta_sigma_ln = 1.761"),
            ("# window_max = 5e-3", "window_max = 5e-3"),
        ],
    );
    let s = scene(&written);
    assert_eq!(s, scene(&paper));
    let c = s.collision.unwrap();
    assert_eq!(c.window_max, DEFAULT_WINDOW_MAX);
    assert_eq!(
        c.beta,
        BetaLaw::LogNormal {
            mu_ln: PAPER_MU_LN,
            sigma_ln: PAPER_SIGMA_LN,
            max: f64::INFINITY
        }
    );
    assert_eq!(c.beta, BetaLaw::default());

    // Saffman lift.
    let saffman = edits(
        TEMPLATE,
        &[
            ("lift = \"wiberg_smith\"", "lift = \"saffman\""),
            ("lift_coefficient = 0.2 ", "# "),
        ],
    );
    let s = scene(&edit(
        &saffman,
        "# saffman_alpha = 20.0",
        "saffman_alpha = 20.0",
    ));
    assert_eq!(s, scene(&saffman));
    assert_eq!(
        s.forces.lift,
        LiftModel::Saffman {
            alpha: DEFAULT_SAFFMAN_ALPHA
        }
    );

    // Fixed-step methods.
    for method in ["rk4", "verlet"] {
        let fixed = edits(
            TEMPLATE,
            &[
                ("method = \"dopri5\"", &format!("method = \"{method}\"")),
                ("rtol = 1e-6 ", "# "),
            ],
        );
        let mut written = edit(&fixed, "# dt = 1e-4", "dt = 1e-4");
        if method == "verlet" {
            written = edit(
                &written,
                "# implicit = \"fixed_point\"",
                "implicit = \"fixed_point\"",
            );
        }
        let s = scene(&written);
        assert_eq!(s, scene(&fixed), "{method}");
        match s.integrator {
            IntegratorChoice::Rk4 { dt } | IntegratorChoice::Verlet { dt, newton: false } => {
                assert_eq!(dt, DEFAULT_DT)
            }
            other => panic!("{other:?}"),
        }
    }

    // Trajectory sampling.
    let traj = edit(TEMPLATE, "trajectories = false", "trajectories = true");
    let s = scene(&edit(&traj, "# dt_out = 1e-3", "dt_out = 1e-3"));
    assert_eq!(s, scene(&traj));
    assert_eq!(s.trajectories_dt, Some(DEFAULT_DT_OUT));

    // The paper schedule's defaults, as the template's comments state them.
    let paper = edits(
        TEMPLATE,
        &[
            ("count = 1 ", "# "),
            ("schedule = \"uniform\"", "schedule = \"paper\""),
            ("height = 0.5 ", "# "),
            ("w = 0.0 ", "# "),
            ("interval = 0.0 ", "# "),
        ],
    );
    let written = edits(
        &paper,
        &[
            ("# jitter = 0.1", "jitter = 0.1"),
            (
                "[grains.release]\n",
                "[grains.release]\nheights = [0.5, 2.0, 3.5]\ninterval = 0.1\n",
            ),
            ("[grains]\n", "[grains]\ncount = 30\n"),
        ],
    );
    let s = scene(&written);
    assert_eq!(s, scene(&paper));
    assert_eq!(s.count, PAPER_BATCHES * PAPER_RELEASE_HEIGHTS.len());
    assert_eq!(s.release_jitter, PAPER_RELEASE_JITTER);
    assert_eq!(s.release(3).t, PAPER_RELEASE_INTERVAL);
}

/// Scenes covering every option (and the files in `scenes/`).
fn variants() -> Vec<(String, String)> {
    let mut v: Vec<(String, String)> = vec![("template".into(), TEMPLATE.into())];
    let mut paths: Vec<_> = std::fs::read_dir("scenes")
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    paths.sort();
    for p in paths {
        v.push((
            p.display().to_string(),
            std::fs::read_to_string(&p).unwrap(),
        ));
    }
    let t = |name: &str, e: &[(&str, &str)]| (name.to_string(), edits(TEMPLATE, e));
    v.extend([
        t(
            "rk4",
            &[
                ("method = \"dopri5\"", "method = \"rk4\""),
                ("rtol = 1e-6 ", "dt = 2e-4 #"),
            ],
        ),
        t(
            "verlet newton",
            &[
                ("method = \"dopri5\"", "method = \"verlet\""),
                ("rtol = 1e-6 ", "# "),
                ("# implicit = \"fixed_point\"", "implicit = \"newton\""),
            ],
        ),
        t(
            "dopri5 atol",
            &[("rtol = 1e-6 ", "rtol = 1e-8\natol = 1e-12 #")],
        ),
        t(
            "flume",
            &[
                ("shear_velocity = 0.0429 ", "# "),
                ("# flume_width = 0.30", "flume_width = 0.30"),
            ],
        ),
        t(
            "fitted",
            &[
                ("roughness = \"rough\"", "roughness = \"fitted\""),
                ("# mean_velocity = 0.603", "mean_velocity = 0.603"),
            ],
        ),
        t(
            "given",
            &[
                ("roughness = \"rough\"", "roughness = \"given\""),
                ("# z0 = 0.0002", "z0 = 0.0002"),
            ],
        ),
        t(
            "van rijn u*c",
            &[("critical_shear_velocity = 0.0168 ", "# ")],
        ),
        t(
            "saffman",
            &[
                ("lift = \"wiberg_smith\"", "lift = \"saffman\""),
                ("lift_coefficient = 0.2 ", "# "),
            ],
        ),
        t(
            "no lift",
            &[
                ("lift = \"wiberg_smith\"", "lift = \"none\""),
                ("lift_coefficient = 0.2 ", "# "),
            ],
        ),
        t(
            "constant drag",
            &[(
                "drag = \"clift_gauvin\"",
                "drag = \"constant\"\ndrag_coefficient = 0.45 #",
            )],
        ),
        t(
            "geometric, capped",
            &[
                ("model = \"stochastic\"", "model = \"geometric\""),
                ("model = \"none\"", "model = \"geometric\""),
                ("# beta_max = 1.0", "beta_max = 1.0"),
                ("count = 1 ", "count = 2 "),
                ("interval = 0.0 ", "interval = 0.5 "),
            ],
        ),
        t(
            "constant beta",
            &[
                (
                    "model = \"none\"",
                    "model = \"paper\"\nbeta = \"constant\"\nbeta_constant = 0.8",
                ),
                ("on_stop = \"relaunch\"", "on_stop = \"rest\""),
                ("stokes_damping = false", "stokes_damping = true"),
            ],
        ),
        t(
            "trajectories",
            &[("trajectories = false", "trajectories = true")],
        ),
        t(
            "list",
            &[
                ("schedule = \"uniform\"", "schedule = \"list\""),
                ("x = 0.0 ", "# "),
                ("height = 0.5 ", "# "),
                ("w = 0.0 ", "# "),
                ("interval = 0.0 ", "# "),
                ("count = 1 ", "# "),
                (
                    "[bed]\n",
                    "[[grains.release.grain]]\nt = 0.0\nx = 0.0\nheight = 0.5\n\n\
                     [[grains.release.grain]]\nt = 0.2\nx = 0.01\nheight = 1.0\nu = 0.2\nw = 0.1\n\
                     diameter = 0.004\n\n[bed]\n",
                ),
            ],
        ),
    ]);
    v.push(("u* alone".into(), "[flow]\nshear_velocity = 0.05\n".into()));
    v
}

/// `scene.file` (every default filled in) validates to the same scene, and so does its TOML
/// echo; filling in is idempotent.
#[test]
fn the_filled_in_file_validates_to_the_same_scene() {
    for (name, text) in variants() {
        let s = Scene::from_toml(&text).unwrap_or_else(|e| panic!("{name}: {e}"));
        let again = s
            .file
            .validate()
            .unwrap_or_else(|e| panic!("{name}: the filled-in file is refused: {e}"));
        assert_eq!(again, s, "{name}");
        let echo = toml::to_string(&s.file).unwrap();
        assert_eq!(Scene::from_toml(&echo).unwrap(), s, "{name}:\n{echo}");
    }
}

/// What "filled in" means: defaults written out, keys of options not chosen absent.
#[test]
fn the_filled_in_file_has_the_defaults_and_only_applicable_keys() {
    let f = c3_flow_only().validate().unwrap().file;
    assert_eq!(f.seed, Some(DEFAULT_SEED));
    assert_eq!(f.fluid.density, Some(Fluid::default().density));
    assert_eq!(f.bed.restitution, Some(ReboundLaw::default().restitution));
    assert_eq!(f.flow.kappa, Some(DEFAULT_KAPPA));
    assert_eq!(f.flow.roughness.as_deref(), Some("rough"));
    assert_eq!(f.integrator.method.as_deref(), Some("dopri5"));
    assert_eq!(f.integrator.rtol, Some(DEFAULT_RTOL));
    assert_eq!(f.integrator.dt, None);
    assert_eq!(f.integrator.implicit, None);
    assert_eq!(f.collision.model.as_deref(), Some("none"));
    assert_eq!(f.collision.window_max, None);
    assert_eq!(f.forces.saffman_alpha, None);
    assert_eq!(f.output.dt_out, None);
    assert_eq!(f.grains.release.u, None);
    assert_eq!(f.flow.critical_shear_velocity, Some(0.0168));

    let rk4 = c3_flow_only()
        .with_integrator(IntegratorSection::rk4(1e-3))
        .validate()
        .unwrap()
        .file;
    assert_eq!(rk4.integrator.dt, Some(1e-3));
    assert_eq!(rk4.integrator.rtol, None);
}
