//! The documented ranges and bounds of a scene (issue 10, "Bad input that is accepted
//! today"): each rule refuses with the field's TOML path, its value and what is allowed; the
//! CLI exits 1 with one bounded line and writes nothing. Ranges: `saltation::scene::limits`.

use std::process::Command;

use proptest::prelude::*;
use saltation::scene::{limits, Scene, SceneError, MAX_ECHO_CHARS, MAX_PART_CHARS};

const FLOW: &str = "[flow]\nshear_velocity = 0.0429\ndepth = 0.05\n";

/// (field or fields, full message) of a refused scene.
fn refused(text: &str) -> (String, String) {
    match Scene::from_toml(text) {
        Err(e @ SceneError::Invalid { field, .. }) => (field.to_string(), e.to_string()),
        Err(e @ SceneError::Contradiction { fields, .. }) => (fields.to_string(), e.to_string()),
        Err(e @ SceneError::Parse(_)) => ("parse".into(), e.to_string()),
        Err(e) => panic!("an unknown kind of error: {e}"),
        Ok(_) => panic!("accepted:\n{text}"),
    }
}

fn accepted(text: &str) -> Scene {
    Scene::from_toml(text).unwrap_or_else(|e| panic!("refused: {e}\n{text}"))
}

/// Crest level Δ = 0.2 D = 1.2 mm, D = 6 mm, surface at 50 mm: the top of a grain released
/// at bottom height h (in D) is Δ + D + h·D, below 50 mm for h < (50 − 1.2 − 6)/6 = 7.1333.
#[test]
fn a_grain_released_above_the_surface_is_refused() {
    let (field, msg) = refused(&format!("{FLOW}[grains.release]\nheight = 20\n"));
    assert_eq!(field, "grains.release.height");
    assert!(
        msg.contains("= 20:") && msg.contains("height < 7.133333"),
        "{msg}"
    );
    accepted(&format!("{FLOW}[grains.release]\nheight = 7.13\n"));
    refused(&format!("{FLOW}[grains.release]\nheight = 7.134\n"));
    // Paper schedule: the `heights` list is named.
    let (field, _) = refused(&format!(
        "{FLOW}[grains.release]\nschedule = \"paper\"\nheights = [0.5, 2.0, 9.0]\n"
    ));
    assert_eq!(field, "grains.release.heights");
    // List schedule: the entry is named by its index; its own diameter counts (D = 10 mm:
    // top 1.2 + 10 + 4·10 = 51.2 mm > 50 mm).
    let (field, msg) = refused(&format!(
        "{FLOW}[grains.release]\nschedule = \"list\"\n[[grains.release.grain]]\nt = 0.0\nx = 0.0\nheight = 1.0\n[[grains.release.grain]]\nt = 0.0\nx = 0.1\nheight = 4.0\ndiameter = 0.01\n"
    ));
    assert_eq!(field, "grains.release.grain.height");
    assert!(msg.contains("grain 1:"), "{msg}");
}

/// With a collision model, grains released at the same time must be at least the contact
/// distance (D_a + D_b)/2 apart (MODEL.md §3, Eq. 11).
#[test]
fn overlapping_releases_with_collisions_are_refused() {
    let coll = "[collision]\nmodel = \"paper\"\n";
    let (fields, msg) = refused(&format!("{FLOW}[grains]\ncount = 3\n{coll}"));
    assert_eq!(fields, "grains.release.interval, collision.model");
    assert!(
        msg.contains("grains 0 and 1") && msg.contains("0 m apart") && msg.contains("= 0.006 m"),
        "{msg}"
    );
    // Without collisions the same scene is fine (grains do not see each other).
    accepted(&format!("{FLOW}[grains]\ncount = 3\n"));
    // With an interval they are released one after the other: accepted.
    accepted(&format!(
        "{FLOW}[grains]\ncount = 3\n[grains.release]\ninterval = 0.1\n{coll}"
    ));
    // Paper batches 1.5 D apart are fine; 0.5 D apart overlap.
    accepted(&format!(
        "{FLOW}[grains]\ncount = 30\n[grains.release]\nschedule = \"paper\"\n{coll}"
    ));
    let (fields, _) = refused(&format!(
        "{FLOW}[grains]\ncount = 6\n[grains.release]\nschedule = \"paper\"\nheights = [0.5, 1.0, 3.0]\n{coll}"
    ));
    assert_eq!(fields, "grains.release.heights, collision.model");
    // List: grains 0 and 2 at 5 mm (D = 6 mm, contact 6 mm); at exactly 6 mm they touch and
    // are accepted.
    let list = |dx: f64| {
        format!(
            "{FLOW}[grains.release]\nschedule = \"list\"\n[[grains.release.grain]]\nt = 0.0\nx = 0.0\nheight = 0.5\n[[grains.release.grain]]\nt = 0.5\nx = 0.0\nheight = 0.5\n[[grains.release.grain]]\nt = 0.0\nx = {dx}\nheight = 0.5\n{coll}"
        )
    };
    let (fields, msg) = refused(&list(0.005));
    assert_eq!(fields, "grains.release.grain, collision.model");
    assert!(
        msg.contains("grains 0 and 2") && msg.contains("0.005 m apart"),
        "{msg}"
    );
    // Exactly touching (6 mm apart, contact 6 mm) is refused too: a gap that starts at zero
    // is never seen to close (a new user found such a pair overlapping for 0.28 s).
    refused(&list(0.006));
    accepted(&list(0.0061));
    // Unequal sizes: contact (6 + 10)/2 = 8 mm; centres at z = 1.2 + 3 + 3 = 7.2 mm and
    // 1.2 + 5 + 5 = 11.2 mm, 6 mm apart in x: distance √(36 + 16) = 7.21 mm.
    let (_, msg) = refused(&format!(
        "{FLOW}[grains.release]\nschedule = \"list\"\n[[grains.release.grain]]\nt = 0.0\nx = 0.0\nheight = 0.5\n[[grains.release.grain]]\nt = 0.0\nx = 0.006\nheight = 0.5\ndiameter = 0.01\ndensity = 1080.0\n{coll}"
    ));
    assert!(
        msg.contains("0.0072111 m apart") && msg.contains("= 0.008 m"),
        "{msg}"
    );
}

/// |x| ≤ 10⁶ D (6000 m for D = 6 mm) and release time + duration ≤ 10⁶ s.
#[test]
fn positions_and_times_that_lose_precision_are_refused() {
    let (field, msg) = refused(&format!("{FLOW}[grains.release]\nx = 1e16\n"));
    assert_eq!(field, "grains.release.x");
    assert!(msg.contains("= 1e16:") && msg.contains("6e3 m"), "{msg}");
    accepted(&format!("{FLOW}[grains.release]\nx = -6000.0\n"));
    refused(&format!("{FLOW}[grains.release]\nx = 6000.1\n"));
    let (field, _) = refused(&format!(
        "{FLOW}[grains.release]\nschedule = \"list\"\n[[grains.release.grain]]\nt = 0.0\nx = 1e9\nheight = 0.5\n"
    ));
    assert_eq!(field, "grains.release.grain.x");
    // The 10⁶-hop run of tests/extremes.rs: one grain, 10⁶ s, is at the bound.
    accepted(&format!("duration = 1e6\n{FLOW}"));
    let (field, msg) = refused(&format!(
        "duration = 1e6\n{FLOW}[grains.release]\nschedule = \"list\"\n[[grains.release.grain]]\nt = 1.0\nx = 0.0\nheight = 0.5\n"
    ));
    assert_eq!(field, "grains.release.grain.t");
    assert!(msg.contains("1e6 s"), "{msg}");
    let (field, _) = refused(&format!(
        "duration = 1e5\n{FLOW}[grains]\ncount = 2\n[grains.release]\ninterval = 999999.0\n"
    ));
    assert_eq!(field, "grains.release.interval");
    let (field, msg) = refused(&format!("duration = 1e9\n{FLOW}"));
    assert_eq!(field, "duration");
    assert!(msg.contains("[1e-6, 1000000]"), "{msg}");
}

/// Extreme values name their own field (not a derived one), echoed in exponent form.
#[test]
fn extreme_physical_values_name_their_field() {
    for (section, key, value, field, range) in [
        (
            "fluid",
            "density",
            "1e-300",
            "fluid.density",
            "[0.1, 20000]",
        ),
        ("fluid", "gravity", "1e300", "fluid.gravity", "[0.1, 100]"),
        (
            "fluid",
            "kinematic_viscosity",
            "1e-300",
            "fluid.kinematic_viscosity",
            "[1e-7, 0.01]",
        ),
        (
            "grains",
            "diameter",
            "5e-324",
            "grains.diameter",
            "[1e-5, 0.5]",
        ),
        ("grains", "density", "1e300", "grains.density", "(0, 25000]"),
        ("bed", "diameter", "1e-300", "bed.diameter", "[1e-5, 0.5]"),
    ] {
        let (got, msg) = refused(&format!("{FLOW}[{section}]\n{key} = {value}\n"));
        assert_eq!(got, field, "{msg}");
        assert!(msg.contains(range), "{msg}");
        assert!(msg.len() < 200, "{msg}");
    }
    let (got, msg) = refused("[flow]\nshear_velocity = 1e300\n");
    assert_eq!(got, "flow.shear_velocity");
    assert!(
        msg.contains("= 1e300:") && msg.contains("[1e-7, 10]"),
        "{msg}"
    );
    // The ends of a range are accepted.
    accepted(&format!(
        "{FLOW}[fluid]\ngravity = 100.0\n[grains]\ndensity = 25000.0\n"
    ));
}

/// The work bounds: grains × duration, fixed steps, trajectory samples, world memory.
#[test]
fn work_beyond_the_bounds_is_refused_with_its_estimate() {
    let (field, msg) = refused(&format!(
        "duration = 2000.0\n{FLOW}[grains]\ncount = 1000\n[grains.release]\ninterval = 0.1\n"
    ));
    assert_eq!(field, "duration");
    assert!(
        msg.contains("2e6 grain·s") && msg.contains("1e6 grain·s"),
        "{msg}"
    );
    // The paper's scene is far below (30 × 10 s).
    accepted(&std::fs::read_to_string("scenes/paper-multi.toml").unwrap());
    // RK4 at dt = 1e-9 for 10 s: 10¹⁰ steps per grain, beyond the solver's budget of 10⁸.
    let (field, msg) = refused(&format!(
        "{FLOW}[integrator]\nmethod = \"rk4\"\ndt = 1e-9\n"
    ));
    assert_eq!(field, "integrator.dt");
    assert!(msg.contains("1e10 steps"), "{msg}");
    // 30 grains × 10 s at dt = 2e-7: 5·10⁷ per grain (within the budget), 1.5·10⁹ in all.
    let (field, msg) = refused(&format!(
        "{FLOW}[grains]\ncount = 30\n[integrator]\nmethod = \"verlet\"\ndt = 2e-7\n"
    ));
    assert_eq!(field, "integrator.dt");
    assert!(
        msg.contains("1.5e9 steps") && msg.contains("work bound 1e9"),
        "{msg}"
    );
    let (field, msg) = refused(&format!(
        "duration = 1000.0\n{FLOW}[output]\ntrajectories = true\ndt_out = 1e-5\n"
    ));
    assert_eq!(field, "output.dt_out");
    assert!(msg.contains("1e8 trajectory samples exceeds 2e7"), "{msg}");
    // Grains with collisions: 3 kB each, above 1 GiB (1.07 GB) past 3.6·10⁵.
    let (field, msg) = refused(&format!(
        "duration = 1.0\n{FLOW}[grains]\ncount = 400000\n[grains.release]\ninterval = 0.1\n[collision]\nmodel = \"paper\"\n"
    ));
    assert_eq!(field, "grains.count");
    assert!(
        msg.contains("about 1.2 GB") && msg.contains("limit 1.07 GB"),
        "{msg}"
    );
    let max = (limits::WORLD_BYTES_MAX / limits::WORLD_BYTES_PER_GRAIN).floor();
    assert!(msg.contains(&format!("at most {max} grains")), "{msg}");
}

/// Messages are bounded: a 20 MB string value and a 10⁵-deep nesting.
#[test]
fn error_lines_are_bounded() {
    let long = "a".repeat(20_000_000);
    let (field, msg) = refused(&format!("{FLOW}[forces]\ndrag = \"{long}\"\n"));
    assert_eq!(field, "forces.drag");
    // A string value is echoed in quotes: its opening quote, then as much as fits.
    assert!(
        msg.contains(&format!("= \"{}…", "a".repeat(MAX_ECHO_CHARS - 3))),
        "{}",
        msg.chars().take(200).collect::<String>()
    );
    assert!(msg.len() < 400, "{} bytes", msg.len());
    let deep = format!("x = {}{}\n", "[".repeat(100_000), "]".repeat(100_000));
    let (field, msg) = refused(&deep);
    assert_eq!(field, "parse");
    assert!(
        msg.chars().count() <= MAX_PART_CHARS + 40,
        "{} chars",
        msg.chars().count()
    );
    assert!(!msg.contains('\n'));
}

/// Through the binary: `scene --check` and `run --out` exit 1 with one line naming the field,
/// and `run` writes nothing.
#[test]
fn the_cli_refuses_and_writes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let bin = env!("CARGO_BIN_EXE_saltation");
    for (name, text, field) in [
        (
            "surface",
            format!("{FLOW}[grains.release]\nheight = 20\n"),
            "grains.release.height",
        ),
        (
            "far",
            format!("{FLOW}[grains.release]\nx = 1e16\n"),
            "grains.release.x",
        ),
        (
            "rho",
            format!("{FLOW}[fluid]\ndensity = 1e-300\n"),
            "fluid.density",
        ),
        ("long", format!("duration = 1e9\n{FLOW}"), "duration"),
        (
            "overlap",
            format!("{FLOW}[grains]\ncount = 2\n[collision]\nmodel = \"paper\"\n"),
            "grains.release.interval",
        ),
    ] {
        let f = dir.path().join(format!("{name}.toml"));
        std::fs::write(&f, text).unwrap();
        let out = dir.path().join(format!("out-{name}"));
        for args in [
            vec!["scene", "--check", f.to_str().unwrap()],
            vec!["run", f.to_str().unwrap(), "--out", out.to_str().unwrap()],
        ] {
            let o = Command::new(bin).args(&args).output().unwrap();
            let err = String::from_utf8_lossy(&o.stderr);
            assert_eq!(o.status.code(), Some(1), "{args:?}: {err}");
            assert!(err.contains(field), "{args:?}: {err}");
            assert_eq!(err.trim_end().lines().count(), 1, "{err}");
            assert!(!out.exists(), "{name}: {} was written", out.display());
        }
    }
}

/// The fields the property test sets, and whether 0 and tiny values are out of range too.
const FIELDS: &[(&str, &str, &str, bool)] = &[
    ("", "duration", "duration", true),
    ("fluid", "density", "fluid.density", true),
    (
        "fluid",
        "kinematic_viscosity",
        "fluid.kinematic_viscosity",
        true,
    ),
    ("fluid", "gravity", "fluid.gravity", true),
    ("grains", "diameter", "grains.diameter", true),
    ("grains", "density", "grains.density", true),
    ("flow", "depth", "flow.depth", true),
    ("flow", "slope", "flow.slope", false),
    ("flow", "kappa", "flow.kappa", true),
    ("flow", "roughness_height", "flow.roughness_height", true),
    (
        "flow",
        "critical_shear_velocity",
        "flow.critical_shear_velocity",
        true,
    ),
    ("bed", "diameter", "bed.diameter", true),
    ("bed", "restitution", "bed.restitution", false),
    ("bed", "friction", "bed.friction", false),
    ("grains.release", "x", "grains.release.x", false),
    ("grains.release", "height", "grains.release.height", false),
    ("grains.release", "u", "grains.release.u", false),
    ("grains.release", "w", "grains.release.w", false),
    ("integrator", "rtol", "integrator.rtol", true),
];

fn scene_with(field: usize, value: &str, count: usize, interval: f64) -> String {
    let (section, key, _, _) = FIELDS[field];
    let mut sections: Vec<(String, Vec<String>)> = vec![
        ("".into(), vec!["duration = 1.0".into()]),
        (
            "flow".into(),
            vec!["shear_velocity = 0.0429".into(), "depth = 0.05".into()],
        ),
        ("grains".into(), vec![format!("count = {count}")]),
        (
            "grains.release".into(),
            vec![format!("interval = {interval}")],
        ),
        ("collision".into(), vec!["model = \"paper\"".into()]),
    ];
    let line = format!("{key} = {value}");
    match sections.iter_mut().find(|(s, _)| s == section) {
        Some((_, lines)) => {
            lines.retain(|l| !l.starts_with(&format!("{key} =")));
            lines.push(line);
        }
        None => sections.push((section.into(), vec![line])),
    }
    sections
        .iter()
        .map(|(s, lines)| {
            let head = if s.is_empty() {
                String::new()
            } else {
                format!("[{s}]\n")
            };
            format!("{head}{}\n", lines.join("\n"))
        })
        .collect()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    /// Random scenes (1–5 grains, collisions on, released 0.1–1 s apart) with one field set to
    /// NaN, ±inf, ±1e300 (or, for a positive field, 1e-300, 0 or −1) never panic, and the
    /// error names that field.
    #[test]
    fn one_bad_field_is_named(
        field in 0..FIELDS.len(),
        which in 0..8usize,
        count in 1..=5usize,
        interval in 0.1..1.0f64,
    ) {
        let (_, _, path, positive) = FIELDS[field];
        let mut bad = vec!["nan", "inf", "-inf", "1e300", "-1e300"];
        if positive {
            bad.extend(["1e-300", "0.0", "-1.0"]);
        }
        let value = bad[which % bad.len()];
        let text = scene_with(field, value, count, interval);
        let r = std::panic::catch_unwind(|| Scene::from_toml(&text));
        prop_assert!(r.is_ok(), "panicked on\n{}", text);
        match r.unwrap() {
            Err(SceneError::Invalid { field: got, .. }) => {
                prop_assert_eq!(got, path, "{}", text)
            }
            Err(e) => prop_assert!(false, "{}: expected {} named, got {}", text, path, e),
            Ok(_) => prop_assert!(false, "accepted {} = {}:\n{}", path, value, text),
        }
    }
}

/// A refused value of a `list` release names its grain (0-based), whichever key it is: in a
/// list of hundreds of grains the field alone does not say which entry to fix. Before, only
/// `x` and `height` did (from the release checks); `t`, `u`, `w`, `diameter` and `density`
/// gave the field and value alone.
#[test]
fn a_refused_list_entry_names_its_grain() {
    let good = "[[grains.release.grain]]\nt = 0.0\nx = 0.0\nheight = 0.5\n";
    for (key, bad, field, allowed) in [
        (
            "t",
            "-1.0",
            "grains.release.grain.t",
            "must be in [0, 1000000]",
        ),
        (
            "u",
            "1e6",
            "grains.release.grain.u",
            "must be in [-100, 100]",
        ),
        (
            "w",
            "nan",
            "grains.release.grain.w",
            "must be in [-100, 100]",
        ),
        (
            "diameter",
            "-0.001",
            "grains.release.grain.diameter",
            "must be in [1e-5, 0.5]",
        ),
        (
            "density",
            "500.0",
            "grains.release.grain.density",
            "must exceed fluid.density = 1000 (s > 1)",
        ),
    ] {
        let entry = if key == "t" {
            format!("[[grains.release.grain]]\nt = {bad}\nx = 0.1\nheight = 0.5\n")
        } else {
            format!("[[grains.release.grain]]\nt = 0.0\nx = 0.1\nheight = 0.5\n{key} = {bad}\n")
        };
        let text = format!("{FLOW}[grains.release]\nschedule = \"list\"\n{good}{good}{entry}");
        let (f, msg) = refused(&text);
        assert_eq!(f, field, "{msg}");
        assert!(
            msg.contains(&format!(": grain 2: {allowed}")),
            "{key}: {msg}"
        );
    }
}
