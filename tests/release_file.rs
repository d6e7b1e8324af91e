//! A `list` release read from a CSV file (`grains.release.file`): the same run as the same
//! grains written as `[[grains.release.grain]]` tables, its path relative to the scene file,
//! and every bad file refused with a message naming the field, the file, the line and the
//! column.

use std::path::Path;
use std::process::Command;

fn saltation(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_saltation"))
        .args(args)
        .output()
        .unwrap()
}

fn run(scene: &Path, out: &Path) -> std::process::Output {
    saltation(&[
        "run",
        scene.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ])
}

fn ok(o: &std::process::Output) {
    assert!(
        o.status.success(),
        "failed: {}",
        String::from_utf8_lossy(&o.stderr)
    );
}

const HEAD: &str = r#"duration = 0.3
[flow]
shear_velocity = 0.0429
depth = 0.05
[grains]
diameter = 0.006
density = 1080.0
[grains.release]
schedule = "list"
"#;

const TAIL: &str = r#"[collision]
model = "paper"
[output]
trajectories = true
"#;

/// Six grains, three of their own size or density, some with velocities, released at three
/// times; the columns out of order, spaces around cells, empty optional cells. (The fifth
/// was released at x = 0.02 m until 18 Dec, onto grain 1 in flight: the overlap check at
/// t = 0.05 s was skipped, because the summed window ends fell a few ulps short of the release
/// and the window across it was at least 1 ns long; trial 8.)
const CSV: &str = "height, t, x, u, w, diameter, density\n\
0.5,0.0,0.0,,,,\n\
2.0,0.0,0.006,0.2,0.05,,\n\
3.5, 0.0, 0.012,,,0.004,\n\
0.5,0.05,0.0,,-0.1,0.008,2650\n\
2.0,0.05,0.2,0.1,,,\n\
1.0,0.1,0.06,,,0.005,1500\n";

/// The same grains as tables.
const TABLES: &str = "[[grains.release.grain]]\nt = 0.0\nx = 0.0\nheight = 0.5\n\
[[grains.release.grain]]\nt = 0.0\nx = 0.006\nheight = 2.0\nu = 0.2\nw = 0.05\n\
[[grains.release.grain]]\nt = 0.0\nx = 0.012\nheight = 3.5\ndiameter = 0.004\n\
[[grains.release.grain]]\nt = 0.05\nx = 0.0\nheight = 0.5\nw = -0.1\ndiameter = 0.008\ndensity = 2650.0\n\
[[grains.release.grain]]\nt = 0.05\nx = 0.2\nheight = 2.0\nu = 0.1\n\
[[grains.release.grain]]\nt = 0.1\nx = 0.06\nheight = 1.0\ndiameter = 0.005\ndensity = 1500.0\n";

/// The run of a CSV release is the run of the same grains as tables, byte for byte (hops,
/// collisions, trajectories; the summary but for its wall time and the echoed release), and
/// the CSV's relative path is read from the scene file's directory, not the working one.
#[test]
fn a_csv_release_runs_as_the_same_tables_and_is_found_beside_its_scene() {
    let tmp = tempfile::tempdir().unwrap();
    let sub = tmp.path().join("scenes");
    std::fs::create_dir(&sub).unwrap();
    std::fs::write(sub.join("grains.csv"), CSV).unwrap();
    let csv_scene = sub.join("csv.toml");
    std::fs::write(&csv_scene, format!("{HEAD}file = \"grains.csv\"\n{TAIL}")).unwrap();
    let toml_scene = sub.join("tables.toml");
    std::fs::write(&toml_scene, format!("{HEAD}{TAIL}{TABLES}")).unwrap();
    // Run from another directory: the path is relative to the scene file.
    let (a, b) = (tmp.path().join("a"), tmp.path().join("b"));
    ok(&run(&csv_scene, &a));
    ok(&run(&toml_scene, &b));
    for f in ["hops.csv", "collisions.csv", "trajectories.csv"] {
        let (x, y) = (
            std::fs::read(a.join(f)).unwrap(),
            std::fs::read(b.join(f)).unwrap(),
        );
        assert!(!x.is_empty(), "{f} empty");
        assert_eq!(x, y, "{f} differs");
    }
    let summary = |d: &Path| -> serde_json::Value {
        serde_json::from_slice(&std::fs::read(d.join("summary.json")).unwrap()).unwrap()
    };
    let (mut sa, mut sb) = (summary(&a), summary(&b));
    // The echoed release names the file, absolute, instead of listing the grains.
    let release = &sa["scene"]["grains"]["release"];
    let echoed = release["file"].as_str().unwrap();
    assert!(Path::new(echoed).is_absolute(), "{echoed}");
    assert_eq!(
        std::fs::canonicalize(echoed).unwrap(),
        std::fs::canonicalize(sub.join("grains.csv")).unwrap()
    );
    assert!(release["grain"].is_null());
    assert_eq!(
        sb["scene"]["grains"]["release"]["grain"]
            .as_array()
            .unwrap()
            .len(),
        6
    );
    for s in [&mut sa, &mut sb] {
        s["counters"]["wall_seconds"] = serde_json::Value::Null;
        s["scene"]["grains"]["release"] = serde_json::Value::Null;
    }
    assert_eq!(sa, sb);
    // Several collisions and every grain's hops: the comparison compares something.
    assert!(sa["counters"]["hops"].as_u64().unwrap() >= 6);
}

/// Every bad file is refused before anything runs, naming `grains.release.file`, the file,
/// and the line and column or field at fault; never a panic; no output written.
#[test]
fn bad_release_files_are_refused_naming_the_line_and_column() {
    let tmp = tempfile::tempdir().unwrap();
    let case = |name: &str, csv: Option<&str>, release: &str, needles: &[&str]| {
        let scene = tmp.path().join(format!("{name}.toml"));
        if let Some(csv) = csv {
            std::fs::write(tmp.path().join(format!("{name}.csv")), csv).unwrap();
        }
        let head = HEAD.replace("schedule = \"list\"\n", "");
        std::fs::write(&scene, format!("{head}{release}{TAIL}")).unwrap();
        let out = tmp.path().join(format!("{name}.out"));
        let o = run(&scene, &out);
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success(), "{name}: accepted");
        assert!(!err.contains("panicked"), "{name}: {err}");
        for n in needles {
            assert!(err.contains(n), "{name}: {n:?} not in {err}");
        }
        assert!(!out.exists(), "{name}: an output appeared");
    };
    let list = |name: &str| format!("schedule = \"list\"\nfile = \"{name}.csv\"\n");
    case(
        "missing",
        None,
        &list("missing"),
        &["grains.release.file", "missing.csv", "cannot be read"],
    );
    case(
        "unknown_column",
        Some("t,x,height,speed\n0,0,0.5,1\n"),
        &list("unknown_column"),
        &["grains.release.file", "line 1: unknown column `speed`"],
    );
    case(
        "missing_column",
        Some("t,x\n0,0\n"),
        &list("missing_column"),
        &["grains.release.file", "line 1: no column `height`"],
    );
    case(
        "not_a_number",
        Some("t,x,height\n0,0,0.5\n0,0.01,high\n"),
        &list("not_a_number"),
        &["grains.release.file", "line 3", "column height"],
    );
    case(
        "ragged",
        Some("t,x,height\n0,0,0.5\n0,0.01\n"),
        &list("ragged"),
        &[
            "grains.release.file",
            "line 3: 2 cells where the header row",
        ],
    );
    case(
        "comment_line",
        Some("# grains measured on 17 Dec\nt,x,height\n0,0,0.5\n"),
        &list("comment_line"),
        &[
            "grains.release.file",
            "line 1 is a comment where the header row should be",
        ],
    );
    case(
        "nan_height",
        Some("t,x,height\n0,0,0.5\n0,0.01,NaN\n"),
        &list("nan_height"),
        &[
            "grains.release.grain.height",
            "NaN",
            "grain 1 (line 3 of",
            "nan_height.csv",
        ],
    );
    case(
        "negative_diameter",
        Some("t,x,height,diameter\n0,0,0.5,-0.006\n"),
        &list("negative_diameter"),
        &[
            "grains.release.grain.diameter",
            "-0.006",
            "grain 0 (line 2 of",
            "[1e-5, 0.5]",
        ],
    );
    case(
        "header_only",
        Some("t,x,height\n"),
        &list("header_only"),
        &[
            "grains.release.grain, grains.release.schedule",
            "lists no grain",
        ],
    );
    case(
        "both",
        Some("t,x,height\n0,0,0.5\n"),
        &format!(
            "{}[[grains.release.grain]]\nt = 0.0\nx = 0.0\nheight = 0.5\n",
            list("both")
        ),
        &["grains.release.grain, grains.release.file", "not both"],
    );
    case(
        "not_list",
        Some("t,x,height\n0,0,0.5\n"),
        "file = \"not_list.csv\"\n",
        &[
            "grains.release.file, grains.release.schedule",
            "schedule = \"list\"",
        ],
    );
}

/// A sweep whose base scene lies in another directory reads the base's CSV relative to the
/// base, and each run's `scene.toml` (which names the file, absolute) runs alone to the
/// sweep's bytes.
#[test]
fn a_sweep_reads_the_base_scenes_file_beside_the_base() {
    let tmp = tempfile::tempdir().unwrap();
    let sub = tmp.path().join("base");
    std::fs::create_dir(&sub).unwrap();
    std::fs::write(sub.join("grains.csv"), CSV).unwrap();
    std::fs::write(
        sub.join("scene.toml"),
        format!("{HEAD}file = \"grains.csv\"\n{TAIL}"),
    )
    .unwrap();
    let sweep = tmp.path().join("sweep.toml");
    std::fs::write(
        &sweep,
        "base = \"base/scene.toml\"\nseeds = 1\nrecords = true\n[axes]\n\"bed.restitution\" = [0.5, 0.65]\n",
    )
    .unwrap();
    let out = tmp.path().join("sw");
    ok(&saltation(&[
        "sweep",
        sweep.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]));
    let runs: Vec<_> = std::fs::read_dir(out.join("runs"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    assert_eq!(runs.len(), 2);
    for dir in runs {
        let alone = tmp.path().join(format!(
            "alone-{}",
            dir.file_name().unwrap().to_string_lossy()
        ));
        ok(&run(&dir.join("scene.toml"), &alone));
        assert_eq!(
            std::fs::read(dir.join("hops.csv")).unwrap(),
            std::fs::read(alone.join("hops.csv")).unwrap()
        );
    }
}
