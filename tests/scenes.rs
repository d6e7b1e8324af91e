//! Scene validation (issue 3): every bad input gets a named error, never a panic; the template
//! and the Table 1 scenes are valid.

use std::process::Command;

use saltation::scene::{Scene, SceneError, TEMPLATE};

fn field_of(text: &str) -> String {
    match Scene::from_toml(text) {
        Err(SceneError::Invalid { field, .. }) => field.to_string(),
        Err(SceneError::Contradiction { fields, .. }) => fields.to_string(),
        Err(SceneError::Parse(msg)) => format!("parse: {msg}"),
        Err(e) => panic!("an unknown kind of error: {e}"),
        Ok(_) => panic!("accepted:\n{text}"),
    }
}

fn with(old: &str, new: &str) -> String {
    assert!(TEMPLATE.contains(old), "template lacks {old}");
    TEMPLATE.replacen(old, new, 1)
}

#[test]
fn template_and_table1_scenes_are_valid() {
    let s = Scene::from_toml(TEMPLATE).unwrap();
    assert_eq!(s.count, 1);
    assert_eq!(s.flow.shear_velocity, 0.0429);
    for run in ["C-1", "C-2", "C-3", "C-4", "C-5", "C-6"] {
        let text = std::fs::read_to_string(format!("scenes/{run}.toml")).unwrap();
        Scene::from_toml(&text).unwrap_or_else(|e| panic!("{run}: {e}"));
    }
    // An empty scene needs at least the shear velocity.
    assert_eq!(field_of(""), "flow.shear_velocity, flow.flume_width");
    Scene::from_toml("[flow]\nshear_velocity = 0.04\n").unwrap();
}

#[test]
fn negative_diameter() {
    assert_eq!(
        field_of(&with("diameter = 0.006 ", "diameter = -0.006 ")),
        "grains.diameter"
    );
}

#[test]
fn zero_diameter() {
    assert_eq!(
        field_of(&with("diameter = 0.006 ", "diameter = 0.0 ")),
        "grains.diameter"
    );
}

#[test]
fn nan_value() {
    assert_eq!(
        field_of(&with("restitution = 0.65", "restitution = nan")),
        "bed.restitution"
    );
}

#[test]
fn infinite_value() {
    assert_eq!(
        field_of(&with("shear_velocity = 0.0429", "shear_velocity = inf")),
        "flow.shear_velocity"
    );
}

#[test]
fn grain_not_denser_than_water() {
    assert_eq!(
        field_of(&with("density = 1080.0", "density = 1000.0")),
        "grains.density"
    );
    assert_eq!(
        field_of(&with("density = 1080.0", "density = 900.0")),
        "grains.density"
    );
}

#[test]
fn non_positive_shear_velocity() {
    assert_eq!(
        field_of(&with("shear_velocity = 0.0429", "shear_velocity = 0.0")),
        "flow.shear_velocity"
    );
    assert_eq!(
        field_of(&with("shear_velocity = 0.0429", "shear_velocity = -0.01")),
        "flow.shear_velocity"
    );
}

#[test]
fn depth_smaller_than_a_grain() {
    assert_eq!(
        field_of(&with("depth = 0.05 ", "depth = 0.004 ")),
        "flow.depth"
    );
}

#[test]
fn unknown_key() {
    let f = field_of(&with("diameter = 0.006 ", "diamter = 0.006 "));
    assert!(f.starts_with("parse:") && f.contains("diamter"), "{f}");
}

#[test]
fn contradictory_options() {
    // dt with an adaptive method, rtol with a fixed-step one.
    assert_eq!(
        field_of(&with("rtol = 1e-6 ", "rtol = 1e-6\ndt = 1e-4 ")),
        "integrator.dt, integrator.method"
    );
    assert_eq!(
        field_of(&with("method = \"dopri5\"", "method = \"rk4\"")),
        "integrator.rtol/atol, integrator.method"
    );
    // A lift coefficient for a lift model that has none.
    assert_eq!(
        field_of(&with("lift = \"wiberg_smith\"", "lift = \"none\"")),
        "forces.lift_coefficient, forces.lift"
    );
    // A fitted z0 without the mean velocity it is fitted to.
    assert_eq!(
        field_of(&with("roughness = \"rough\"", "roughness = \"fitted\"")),
        "flow.roughness, flow.mean_velocity"
    );
    // dt_out without trajectories.
    assert_eq!(
        field_of(&with("# dt_out = 1e-3", "dt_out = 1e-3")),
        "output.dt_out, output.trajectories"
    );
    // A collision model that does not exist; collision options without a collision model;
    // a lognormal β with a constant.
    assert_eq!(
        field_of(&with("model = \"none\"", "model = \"quantum\"")),
        "collision.model"
    );
    assert_eq!(
        field_of(&with("# beta_max = 1.0", "beta_max = 1.0")),
        "collision.*, collision.model"
    );
    assert_eq!(
        field_of(&with(
            "model = \"none\"",
            "model = \"paper\"\nbeta_constant = 0.5"
        )),
        "collision.beta_constant, collision.beta"
    );
    // The paper release schedule takes heights, not a height; a list needs its grains.
    assert_eq!(
        field_of(&with("schedule = \"uniform\"", "schedule = \"paper\"")),
        "grains.release.height, grains.release.schedule"
    );
    assert_eq!(
        field_of(&with("schedule = \"uniform\"", "schedule = \"list\"")),
        "grains.release.*, grains.release.schedule"
    );
}

#[test]
fn out_of_range_values() {
    assert_eq!(
        field_of(&with("restitution = 0.65", "restitution = 1.5")),
        "bed.restitution"
    );
    assert_eq!(
        field_of(&with("slope = 0.005", "slope = -0.1")),
        "flow.slope"
    );
    assert_eq!(
        field_of(&with("duration = 10.0", "duration = 0.0")),
        "duration"
    );
    assert_eq!(field_of(&with("count = 1 ", "count = 0 ")), "grains.count");
    assert_eq!(
        field_of(&with("method = \"dopri5\"", "method = \"euler\"")),
        "integrator.method"
    );
}

/// Through the binary: a one-line reason naming the field, exit status 1, no panic, no output
/// directory left behind.
#[test]
fn invalid_scenes_through_the_binary() {
    let dir = tempfile::tempdir().unwrap();
    let cases = [
        (
            with("diameter = 0.006 ", "diameter = -0.006 "),
            "grains.diameter",
        ),
        (
            with("restitution = 0.65", "restitution = nan"),
            "bed.restitution",
        ),
        (
            with("density = 1080.0", "density = 990.0"),
            "grains.density",
        ),
        (
            with("shear_velocity = 0.0429", "shear_velocity = 0.0"),
            "flow.shear_velocity",
        ),
        (with("depth = 0.05 ", "depth = 0.003 "), "flow.depth"),
        (
            with("diameter = 0.006 ", "colour = \"red\"\ndiameter = 0.006 "),
            "colour",
        ),
        (
            with("rtol = 1e-6 ", "rtol = 1e-6\ndt = 1e-4 "),
            "integrator.dt",
        ),
    ];
    for (i, (text, needle)) in cases.iter().enumerate() {
        let path = dir.path().join(format!("bad{i}.toml"));
        std::fs::write(&path, text).unwrap();
        let out_dir = dir.path().join(format!("out{i}"));
        let out = Command::new(env!("CARGO_BIN_EXE_saltation"))
            .args([
                "run",
                path.to_str().unwrap(),
                "--out",
                out_dir.to_str().unwrap(),
            ])
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "case {i}: {err}");
        assert!(err.contains(needle), "case {i}: {err}");
        assert!(!err.contains("panicked"), "case {i}: {err}");
        assert_eq!(err.trim().lines().count(), 1, "case {i}: one line: {err}");
        assert!(
            !out_dir.exists(),
            "case {i}: nothing written for an invalid scene"
        );
    }
}

/// A refused value is named by the key the user wrote (found by a trial): z0 set by a
/// roughness height is reported as `flow.roughness_height`, not as `flow.z0` (a key the scene
/// does not hold), with the bound in round numbers; a mean velocity under the default
/// roughness is refused, not ignored; a listed grain too large for the depth names itself.
#[test]
fn refusals_name_the_key_written() {
    let err = Scene::from_toml(&with(
        "# roughness_height = 0.006",
        "roughness_height = 10.0",
    ))
    .unwrap_err()
    .to_string();
    assert!(err.contains("flow.roughness_height"), "{err}");
    // z0 = ks/30 = 10/30 m, printed to six digits, as the bound (not 0.004200000000000001).
    assert!(err.contains("z0 = 0.333333 m"), "{err}");
    assert!(!err.contains("00000000"), "{err}");
    assert_eq!(
        field_of(
            &with("# mean_velocity = 0.603", "mean_velocity = 0.603").replacen(
                "roughness = \"rough\"",
                "# roughness left out",
                1
            )
        ),
        "flow.mean_velocity, flow.roughness"
    );
    let big = "duration = 1.0\n[flow]\nshear_velocity = 0.0429\ndepth = 0.05\n[grains]\n\
               diameter = 0.006\n[grains.release]\nschedule = \"list\"\n\
               [[grains.release.grain]]\nt = 0.0\nx = 0.0\nheight = 0.5\n\
               [[grains.release.grain]]\nt = 0.0\nx = 1.0\nheight = 0.5\ndiameter = 0.06\n";
    let err = Scene::from_toml(big).unwrap_err().to_string();
    assert!(
        err.contains("flow.depth") && err.contains("grain 1"),
        "{err}"
    );
    assert!(
        err.contains("grains.release.grain[1].diameter = 0.06 m"),
        "{err}"
    );
}

/// A `list` release is kept once, in the scene's file (issue 12: the validated copy beside it
/// was 2.6 MB of the 30 000-grain strip), and read back as validated: every value as written,
/// `w` defaulted to 0, a grain's own size and density when either is written (the other the
/// scene's), and the scene's grain otherwise. Reference: the entries written below.
#[test]
fn a_list_release_reads_back_as_written() {
    let text = "duration = 1.0\n[flow]\nshear_velocity = 0.0429\ndepth = 0.05\n[grains]\n\
                diameter = 0.006\ndensity = 2650.0\n[grains.release]\nschedule = \"list\"\n\
                [[grains.release.grain]]\nt = 0.5\nx = 0.25\nheight = 0.5\n\
                [[grains.release.grain]]\nt = 0.0\nx = 1.0\nheight = 2.0\ndiameter = 0.004\n\
                [[grains.release.grain]]\nt = 0.0\nx = 2.0\nheight = 1.0\ndensity = 1080.0\n\
                [[grains.release.grain]]\nt = 0.1\nx = -3.0\nheight = 0.0\nu = 0.3\nw = -0.1\n\
                diameter = 0.008\ndensity = 1500.0\n";
    let s = Scene::from_toml(text).unwrap();
    assert_eq!(s.count, 4);
    let r: Vec<_> = s.releases().collect();
    assert_eq!(
        (r[0].t, r[0].x, r[0].height, r[0].u, r[0].w),
        (0.5, 0.25, 0.5, None, 0.0)
    );
    assert_eq!(r[0].grain, None);
    assert_eq!(s.grain_of(0), s.grain);
    assert_eq!(s.grain_of(1).diameter, 0.004);
    assert_eq!(s.grain_of(1).density, 2650.0);
    assert_eq!(s.grain_of(2).diameter, 0.006);
    assert_eq!(s.grain_of(2).density, 1080.0);
    assert_eq!(
        (r[3].t, r[3].x, r[3].height, r[3].u, r[3].w),
        (0.1, -3.0, 0.0, Some(0.3), -0.1)
    );
    assert_eq!(s.grain_of(3).diameter, 0.008);
    assert_eq!(s.grain_of(3).density, 1500.0);
    assert_eq!(s.min_diameter(), 0.004);
    // The echoed file gives the same scene back.
    assert_eq!(s.file.validate().unwrap(), s);
}

mod list_release_property {
    use proptest::prelude::*;
    use saltation::scene::{ReleaseEntry, SceneFile};

    /// One listed grain, apart from the others by 0.1 m in x (no overlap), with each optional
    /// value written or left out.
    fn entry(i: usize) -> impl Strategy<Value = ReleaseEntry> {
        (
            0.0f64..1.0,
            0.0f64..3.0,
            proptest::option::of(-0.5f64..0.5),
            proptest::option::of(-0.5f64..0.5),
            proptest::option::of(0.001f64..0.008),
            proptest::option::of(1100.0f64..3000.0),
        )
            .prop_map(move |(t, height, u, w, diameter, density)| ReleaseEntry {
                t,
                x: 0.1 * i as f64,
                height,
                u,
                w,
                diameter,
                density,
            })
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]
        /// A `list` release read back (`Scene::release`, from the scene's one copy of the
        /// list) equals the entry as written, with `w` defaulted to 0 and a grain's own size
        /// and density when either is written, the scene's otherwise. Reference: the entries
        /// the strategy wrote. (The validator's `debug_assert` of the same runs only in debug
        /// builds; CI runs this in release.)
        #[test]
        fn list_releases_read_back_as_written(
            list in (1usize..12).prop_flat_map(|n| {
                (0..n).map(entry).collect::<Vec<_>>()
            })
        ) {
            let mut file = SceneFile::parse(
                "duration = 0.5\n[flow]\nshear_velocity = 0.0429\ndepth = 0.5\n[grains]\n\
                 diameter = 0.006\ndensity = 2650.0\n[grains.release]\nschedule = \"list\"\n",
            )
            .unwrap();
            file.grains.release.grain = Some(list.clone());
            let s = file.validate().unwrap();
            prop_assert_eq!(s.count, list.len());
            for (i, e) in list.iter().enumerate() {
                let r = s.release(i);
                prop_assert_eq!((r.t, r.x, r.height, r.u, r.w), (e.t, e.x, e.height, e.u, e.w.unwrap_or(0.0)));
                let own = e.diameter.is_some() || e.density.is_some();
                prop_assert_eq!(r.grain.is_some(), own);
                let g = s.grain_of(i);
                prop_assert_eq!(g.diameter, e.diameter.unwrap_or(0.006));
                prop_assert_eq!(g.density, e.density.unwrap_or(2650.0));
            }
            prop_assert_eq!(s.file.validate().unwrap(), s);
        }
    }
}
