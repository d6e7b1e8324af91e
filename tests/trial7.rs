//! Trial 7 (18 Dec): a new user's trial of the features added for trial 6: a `list` release
//! read from a CSV file (`grains.release.file`), bounded trajectory output without
//! collisions, the one-line messages for wrong-typed scene values, and the note for a flow
//! below the threshold of motion. The trial's five findings were fixed the same night; their
//! tests now assert the fixed behaviour (their doc comments still say what the trial saw);
//! the others check behaviour that held up.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn run_in(cwd: &Path, scene: &Path, out: &Path, threads: Option<&str>) -> Output {
    let mut c = bin();
    c.current_dir(cwd).args([
        "run",
        scene.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    if let Some(n) = threads {
        c.env("RAYON_NUM_THREADS", n);
    }
    c.output().unwrap()
}

fn run(scene: &Path, out: &Path) -> Output {
    run_in(scene.parent().unwrap(), scene, out, None)
}

mod common;
use common::cli::{bin, ok, refused, stderr};

const HEAD: &str = "duration = 0.3\n[flow]\nshear_velocity = 0.0429\ndepth = 0.05\n\
[grains]\ndiameter = 0.006\ndensity = 1080.0\n[grains.release]\nschedule = \"list\"\n";
const TAIL: &str = "[output]\ntrajectories = true\n";
/// Three grains as tables (one of its own size and density).
const TABLES: &str = "[[grains.release.grain]]\nt = 0.0\nx = 0.0\nheight = 0.5\n\
[[grains.release.grain]]\nt = 0.0\nx = 0.1\nheight = 2.0\nu = 0.2\n\
[[grains.release.grain]]\nt = 0.05\nx = 0.2\nheight = 1.0\ndiameter = 0.004\ndensity = 2650.0\n";
/// The same grains as CSV rows.
const ROWS: &[&str] = &["0,0,0.5,,,", "0,0.1,2.0,0.2,,", "0.05,0.2,1.0,,0.004,2650"];

/// A scene whose grains are the CSV file `file` (as written in the scene).
fn csv_scene(dir: &Path, name: &str, file: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(
        &p,
        format!("{HEAD}file = \"{}\"\n{TAIL}", file.replace('\\', "\\\\")),
    )
    .unwrap();
    p
}

fn files_equal(a: &Path, b: &Path, what: &str) {
    for f in ["hops.csv", "trajectories.csv"] {
        let (x, y) = (
            std::fs::read(a.join(f)).unwrap(),
            std::fs::read(b.join(f)).unwrap(),
        );
        assert!(!x.is_empty());
        assert!(x == y, "{what}: {f} differs from the tables' run");
    }
}

/// README (Run a scene): "the same columns in a CSV file, one row per grain … An empty cell
/// takes the default … The run is the same as with the same grains as tables, byte for
/// byte". Held up: a BOM, CRLF or CR line ends, quoted cells, blank lines, no final line end,
/// spaces around header names and the columns in another order give the tables' bytes.
#[test]
fn csv_dialects_run_as_the_same_tables() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    let tables = d.join("tables.toml");
    std::fs::write(&tables, format!("{HEAD}{TAIL}{TABLES}")).unwrap();
    let reference = d.join("ref.out");
    ok(&run(&tables, &reference));
    let plain = format!("t,x,height,u,diameter,density\n{}\n", ROWS.join("\n"));
    let quoted: String = plain
        .lines()
        .map(|l| {
            l.split(',')
                .map(|c| format!("\"{c}\""))
                .collect::<Vec<_>>()
                .join(",")
                + "\n"
        })
        .collect();
    let reordered = {
        let mut s = String::from(" density , diameter ,u, height,x,t\n");
        for r in ROWS {
            let c: Vec<&str> = r.split(',').collect();
            s += &format!("{},{},{},{},{},{}\n", c[5], c[4], c[3], c[2], c[1], c[0]);
        }
        s
    };
    let cases: Vec<(&str, Vec<u8>)> = vec![
        ("plain", plain.clone().into_bytes()),
        (
            "bom",
            [b"\xef\xbb\xbf".as_slice(), plain.as_bytes()].concat(),
        ),
        ("crlf", plain.replace('\n', "\r\n").into_bytes()),
        ("cr", plain.replace('\n', "\r").into_bytes()),
        ("quoted", quoted.into_bytes()),
        ("blank_lines", plain.replace('\n', "\n\n").into_bytes()),
        ("no_final_newline", plain.trim_end().as_bytes().to_vec()),
        ("reordered", reordered.into_bytes()),
    ];
    for (name, bytes) in cases {
        std::fs::write(d.join(format!("{name}.csv")), bytes).unwrap();
        let scene = csv_scene(d, &format!("{name}.toml"), &format!("{name}.csv"));
        let out = d.join(format!("{name}.out"));
        ok(&run(&scene, &out));
        files_equal(&out, &reference, name);
    }
}

/// docs/model.md §5.3: "A relative path is relative to the scene file's directory … and made
/// absolute". Held up: spaces in names, `..`, an absolute path, a symlinked CSV, and the run
/// started from `/` or from a subdirectory; a directory, an empty path and a missing file are
/// refused in one line naming `grains.release.file`.
#[test]
fn csv_paths_resolve_beside_the_scene_from_any_working_directory() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    let tables = d.join("tables.toml");
    std::fs::write(&tables, format!("{HEAD}{TAIL}{TABLES}")).unwrap();
    let reference = d.join("ref.out");
    ok(&run(&tables, &reference));
    let csv = format!("t,x,height,u,diameter,density\n{}\n", ROWS.join("\n"));
    std::fs::create_dir_all(d.join("sp ace/in ner")).unwrap();
    std::fs::write(d.join("sp ace/g r.csv"), &csv).unwrap();
    std::os::unix::fs::symlink(d.join("sp ace/g r.csv"), d.join("link.csv")).unwrap();
    let abs = d.join("sp ace/g r.csv");
    let cases = [
        ("space", d.to_path_buf(), "sp ace/g r.csv".to_string()),
        ("dotdot", d.join("sp ace/in ner"), "../g r.csv".to_string()),
        (
            "absolute",
            d.to_path_buf(),
            abs.to_str().unwrap().to_string(),
        ),
        ("symlink", d.to_path_buf(), "link.csv".to_string()),
    ];
    for (name, dir, file) in cases {
        let scene = csv_scene(&dir, &format!("{name}.toml"), &file);
        for (i, cwd) in [Path::new("/"), d.join("sp ace").as_path()]
            .iter()
            .enumerate()
        {
            let out = d.join(format!("{name}{i}.out"));
            ok(&run_in(cwd, &scene, &out, None));
            files_equal(&out, &reference, name);
        }
    }
    for (name, file, needle) in [
        ("directory", "..", "Is a directory"),
        ("empty_path", "", "grains.release.file"),
        ("missing", "nowhere.csv", "cannot be read"),
    ] {
        let scene = csv_scene(&d.join("sp ace/in ner"), &format!("{name}.toml"), file);
        let out = d.join(format!("{name}.out"));
        let err = refused(&run_in(Path::new("/"), &scene, &out, None));
        assert!(
            err.contains("grains.release.file") && err.contains(needle),
            "{name}: {err}"
        );
        assert!(!out.exists());
    }
}

/// Held up: bad rows are refused in one line naming the field and the line: a trailing comma
/// (an empty-named column), a duplicate column (both named at the header, line 1, since the
/// header is checked before any row), NaN, ±inf, a negative time or height, a cell
/// of another delimiter.
#[test]
fn bad_csv_rows_are_refused_in_one_line() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    for (name, csv, needles) in [
        (
            "trailing_comma",
            "t,x,height,\n0,0,0.5,\n",
            &["line 1: unknown column ``"][..],
        ),
        (
            "trailing_comma_row",
            "t,x,height\n0,0,0.5,\n",
            &["line 2: 4 cells"][..],
        ),
        (
            "duplicate",
            "t,x,height,height\n0,0,0.5,1\n",
            &["line 1: column `height` twice"][..],
        ),
        (
            "nan_u",
            "t,x,height,u\n0,0,0.5,NaN\n",
            &["grains.release.grain.u", "line 2"][..],
        ),
        (
            "inf_x",
            "t,x,height\n0,inf,0.5\n",
            &["grains.release.grain.x", "finite"][..],
        ),
        (
            "minus_inf_w",
            "t,x,height,w\n0,0,0.5,-inf\n",
            &["grains.release.grain.w"][..],
        ),
        (
            "negative_t",
            "t,x,height\n-1,0,0.5\n",
            &["grains.release.grain.t", "[0, 1000000]"][..],
        ),
        (
            "negative_height",
            "t,x,height\n0,0,-0.5\n",
            &["grains.release.grain.height"][..],
        ),
        (
            "semicolons",
            "t;x;height\n0;0;0.5\n",
            &["line 1: unknown column `t;x;height`"][..],
        ),
        ("empty_x", "t,x,height\n0,,0.5\n", &["line 2: column x"][..]),
        ("empty_file", "", &["lists no grain"][..]),
    ] {
        std::fs::write(d.join(format!("{name}.csv")), csv).unwrap();
        let scene = csv_scene(d, &format!("{name}.toml"), &format!("{name}.csv"));
        let out = d.join(format!("{name}.out"));
        let err = refused(&run(&scene, &out));
        for n in needles {
            assert!(err.contains(n), "{name}: {n:?} not in {err}");
        }
        assert!(!out.exists());
    }
}

/// docs/model.md §5.3: the file is read "with the `csv` crate when the scene is validated", and
/// a file of more than `GRAINS_COUNT_MAX` rows is refused, "read no further". Expected: a
/// file that never ends a line (here `/dev/zero`; equally a large binary file named by
/// mistake) is refused in bounded memory, exit status 1, naming `grains.release.file`.
/// Observed: the reader grows its one record without bound: on this 24 GB machine
/// `file = "/dev/zero"` was killed by the kernel's OOM killer at 24 GB resident; a 100 MB
/// single-line file peaks at 234 MB. Under `ulimit -v 1000000` the run aborts on a failed
/// allocation instead of refusing the file.
#[test]
fn a_release_file_without_line_ends_is_refused_in_bounded_memory() {
    let tmp = tempfile::tempdir().unwrap();
    let scene = csv_scene(tmp.path(), "zero.toml", "/dev/zero");
    let out = tmp.path().join("o");
    let o = Command::new("sh")
        .arg("-c")
        .arg(format!(
            "ulimit -v 1000000; exec '{}' run '{}' --out '{}'",
            env!("CARGO_BIN_EXE_saltation"),
            scene.display(),
            out.display()
        ))
        .output()
        .unwrap();
    let err = refused(&o);
    assert!(err.contains("grains.release.file"), "{err}");
}

/// docs/model.md §3.6 (a grain whose own trajectory exceeds 2¹⁹ samples "runs alone and hands
/// its samples on in chunks of 2¹⁴") and README "The same scene and seed give the same bytes
/// whatever the thread count". Held up: one grain × 30 s at 5e-5 s (600 001 samples) and 60
/// grains × 0.5 s at 1e-4: the same bytes on 1 and 2 threads, each grain's samples complete
/// and evenly spaced (also 200 grains × 2 s: 35 MB peak on 1 and 2 threads; 3 grains × 30 s:
/// 11 MB; SIGKILL and SIGTERM at 12 moments left the old set or, once swapped in, the new).
#[test]
fn bounded_trajectories_are_the_same_bytes_on_one_and_two_threads() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    let flow = "[flow]\nshear_velocity = 0.0429\ncritical_shear_velocity = 0.0168\ndepth = 0.05\nslope = 0.005\n";
    for (name, text, grains, samples) in [
        ("long", format!("duration = 30.0\n{flow}[output]\ntrajectories = true\ndt_out = 5e-5\n"), 1, 600_001),
        ("many", format!("duration = 0.5\n{flow}[grains]\ncount = 60\n[output]\ntrajectories = true\ndt_out = 1e-4\n"), 60, 5_001),
    ] {
        let scene = d.join(format!("{name}.toml"));
        std::fs::write(&scene, text).unwrap();
        let (a, b) = (d.join(format!("{name}1")), d.join(format!("{name}2")));
        ok(&run_in(d, &scene, &a, Some("1")));
        ok(&run_in(d, &scene, &b, Some("2")));
        for f in ["hops.csv", "trajectories.csv"] {
            assert!(std::fs::read(a.join(f)).unwrap() == std::fs::read(b.join(f)).unwrap(), "{name}: {f}");
        }
        let text = std::fs::read_to_string(a.join("trajectories.csv")).unwrap();
        let mut counts = vec![0usize; grains];
        for l in text.lines().skip(1) {
            counts[l.split(',').next().unwrap().parse::<usize>().unwrap()] += 1;
        }
        assert!(counts.iter().all(|&c| c == samples), "{name}: {counts:?}");
    }
}

/// A scene file's refusal (exit status 1, one line, no panic), for a scene text.
fn check(text: &str) -> String {
    let tmp = tempfile::tempdir().unwrap();
    let scene = tmp.path().join("s.toml");
    std::fs::write(&scene, text).unwrap();
    let out = tmp.path().join("o");
    let err = refused(&run(&scene, &out));
    assert!(!out.exists());
    err
}

const FLOW: &str = "duration = 0.01\nflow.shear_velocity = 0.0429\nflow.depth = 0.05\n";

/// README: "A bad scene gets one line naming the field, its value and what is allowed, and
/// exit status 1". Held up in these syntaxes: a table key, a top-level dotted key, a comment
/// after the value, a quoted whole key, a spaced header, a multi-line string.
#[test]
fn wrong_typed_values_name_the_dotted_field_in_most_syntaxes() {
    let cases: &[(&str, &[&str])] = &[
        ("grains.count = -1\n", &["`grains.count` = -1", "[1, 1000000]"]),
        ("[grains]\ncount = -1 # was 3\n", &["`grains.count` = -1", "[1, 1000000]"]),
        ("[grains]\n\"count\" = 1.5\n", &["`grains.count` = 1.5", "[1, 1000000]"]),
        ("[grains]\ncount = \"3\"\n", &["`grains.count` = \"3\"", "[1, 1000000]"]),
        ("[ bed ]\nmax_repeated_impacts = -2\n", &["`bed.max_repeated_impacts` = -2", "[1, 1000]"]),
        ("bed.on_stop = \"bogus\"\n", &["`bed.on_stop` = \"bogus\"", "relaunch, rest"]),
        // The value as every choice key echoes it (quoted and escaped; until trial 17 the
        // file's literal 'bogus').
        ("[bed]\non_stop = 'bogus' # rest?\n", &["`bed.on_stop` = \"bogus\"", "relaunch, rest"]),
        ("[bed]\nstokes_damping = \"true\"\n", &["`bed.stokes_damping`", "true or false"]),
        ("[output]\ntrajectories = 1\n", &["`output.trajectories` = 1", "true or false"]),
        ("[bed]\nmodel = 5\n", &["`bed.model` = 5", "stochastic, geometric"]),
        ("flow.slope = \"0.005\"\n", &["`flow.slope` = \"0.005\"", "must be in [0, 1] (got a string)"]),
        ("[grains.release]\nschedule = \"list\"\n[[grains.release.grain]]\nt = \"0\"\nx = 0\nheight = 0.5\n", &["`grains.release.grain.t` = \"0\""]),
    ];
    for (extra, needles) in cases {
        let err = check(&format!("{FLOW}{extra}"));
        for n in *needles {
            assert!(err.contains(n), "{extra:?}: {n:?} not in {err}");
        }
    }
    for (text, needles) in [
        (
            "seed = 1.5\n",
            &["`seed` = 1.5", "[0, 18446744073709551615]"],
        ),
        (
            "seed = \"1\"\n",
            &["`seed` = \"1\"", "[0, 18446744073709551615]"],
        ),
    ] {
        let err = check(&format!("{text}{FLOW}"));
        for n in needles {
            assert!(err.contains(n), "{text:?}: {n:?} not in {err}");
        }
    }
}

/// README: "A bad scene gets one line naming the field, its value and what is allowed".
/// Observed with inline tables: `grains = { count = -1 }` gives "scene does not parse: TOML
/// parse error at line 2, column 20 | 2 | grains = { count = -1 } | ^^ invalid value:
/// integer `-1`, expected usize" (no `grains.count`, no range); `bed = { on_stop = "bogus" }`
/// likewise. `typed_field_error` (src/scene/file.rs) returns `None` for a value starting with
/// `{` ("would need its own path: keep the parser's").
#[test]
fn wrong_typed_values_in_inline_tables_name_the_dotted_field() {
    let err = check(&format!("{FLOW}grains = {{ count = -1 }}\n"));
    assert!(
        err.contains("grains.count") && err.contains("[1, 1000000]"),
        "{err}"
    );
    let err = check(&format!("{FLOW}bed = {{ on_stop = \"bogus\" }}\n"));
    assert!(
        err.contains("bed.on_stop") && err.contains("relaunch, rest"),
        "{err}"
    );
}

/// Observed: a quoted segment of a dotted key, or a literal-string key, is named as written
/// with its quotes cut unevenly, and without the range: `grains."count" = -1` names
/// `` `grains."count` ``, `"grains".count = -1` names `` `grains".count` ``,
/// `grains . count = -1` names `` `grains . count` ``, `'seed' = 1.5` names `` `'seed'` ``
/// (`typed_field_error` only trims `"` from both ends of the whole key).
#[test]
fn quoted_key_segments_name_the_dotted_field() {
    for (text, field, range) in [
        ("grains.\"count\" = -1\n", "`grains.count`", "[1, 1000000]"),
        ("\"grains\".count = -1\n", "`grains.count`", "[1, 1000000]"),
        ("grains . count = -1\n", "`grains.count`", "[1, 1000000]"),
        ("'seed' = 1.5\n", "`seed`", "[0, 18446744073709551615]"),
    ] {
        let err = check(&format!("{text}{FLOW}"));
        assert!(
            err.contains(field) && err.contains(range),
            "{text:?}: {err}"
        );
    }
}

/// Observed: `"grains.count" = 5` at top level (in TOML one key named `grains.count`, which
/// the scene does not know) is refused as "scene field `grains.count` = 5: must be an integer
/// in [1, 1000000] (unknown field `grains.count`, expected one of `seed`, …)": the message
/// says an in-range value is out of range. Expected: the unknown key, without the range.
#[test]
fn an_unknown_quoted_dotted_key_is_not_called_out_of_range() {
    let err = check(&format!("\"grains.count\" = 5\n{FLOW}"));
    assert!(err.contains("unknown field"), "{err}");
    assert!(!err.contains("must be an integer in [1, 1000000]"), "{err}");
}

/// Whether `saltation run` of `text` printed the below-threshold note.
fn noted(text: &str) -> bool {
    let tmp = tempfile::tempdir().unwrap();
    let scene = tmp.path().join("s.toml");
    std::fs::write(&scene, text).unwrap();
    let o = run(&scene, &tmp.path().join("o"));
    ok(&o);
    stderr(&o).contains("below the grain's critical shear velocity")
}

/// README: "A flow below the grain's threshold of motion (u* < u*c, T* < 0) runs, with a note
/// on standard error". Held up for the scene's grain: u* below, equal to and above a given
/// u*c, below and above van Rijn's u*c, and a u* from the flume.
#[test]
fn the_threshold_note_appears_exactly_below_the_threshold() {
    let f = |flow: &str| format!("duration = 0.05\n[flow]\ndepth = 0.05\n{flow}");
    assert!(noted(&f(
        "shear_velocity = 0.0167\ncritical_shear_velocity = 0.0168\n"
    )));
    assert!(!noted(&f(
        "shear_velocity = 0.0168\ncritical_shear_velocity = 0.0168\n"
    )));
    assert!(!noted(&f(
        "shear_velocity = 0.0169\ncritical_shear_velocity = 0.0168\n"
    )));
    assert!(noted(&f("shear_velocity = 0.005\n")));
    assert!(!noted(&f("shear_velocity = 0.0429\n")));
    assert!(noted(&f("flume_width = 0.3\nslope = 0.00001\n")));
    assert!(!noted(&f("flume_width = 0.3\nslope = 0.005\n")));
}

/// README: the note appears for "a flow below the grain's threshold of motion (u* < u*c,
/// T* < 0)"; docs/model.md §5.3: listed grains each fly "with its own size and density".
/// Observed: `below_threshold_note` (src/main.rs) compares u* with the scene's
/// `critical_shear_velocity`, that of `[grains]`'s diameter and density, whatever the listed
/// grains are: a 2 cm quartz grain (van Rijn u*c = 0.133 m/s) at u* = 0.02 m/s gets no note,
/// and a 1 mm grain of s = 1.08 (u*c = 0.0051 m/s) at u* = 0.01 m/s gets one, naming u*c =
/// 0.1334 m/s of a `[grains]` grain that is not released.
#[test]
fn the_threshold_note_judges_the_listed_grains() {
    let scene = |us: f64, d: f64, rho: f64, own_d: f64, own_rho: f64| {
        format!(
            "duration = 0.05\n[flow]\nshear_velocity = {us}\ndepth = 0.05\n[grains]\n\
             diameter = {d}\ndensity = {rho}\n[grains.release]\nschedule = \"list\"\n\
             [[grains.release.grain]]\nt = 0.0\nx = 0.0\nheight = 0.5\ndiameter = {own_d}\n\
             density = {own_rho}\n"
        )
    };
    // Every released grain is below its threshold: a note.
    assert!(noted(&scene(0.02, 0.006, 1080.0, 0.02, 2650.0)));
    // Every released grain is above its threshold: none.
    assert!(!noted(&scene(0.01, 0.02, 2650.0, 0.001, 1080.0)));
}

/// Held up: a sweep whose base scene's CSV changes between two runs of the sweep into one
/// directory is refused (the point's hash covers the grains read, not only the file's name),
/// so no stale run is taken for the new grains.
#[test]
fn a_sweep_notices_an_edited_release_file() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    std::fs::create_dir(d.join("sub")).unwrap();
    std::fs::write(d.join("sub/grains.csv"), "t,x,height\n0,0,0.5\n").unwrap();
    std::fs::write(
        d.join("sub/scene.toml"),
        "duration = 0.1\n[flow]\nshear_velocity = 0.0429\ndepth = 0.05\n[grains.release]\nschedule = \"list\"\nfile = \"grains.csv\"\n",
    )
    .unwrap();
    std::fs::write(
        d.join("sweep.toml"),
        "base = \"sub/scene.toml\"\nseeds = 1\n[axes]\n\"bed.restitution\" = [0.5]\n",
    )
    .unwrap();
    let sweep = |out: &str| {
        bin()
            .current_dir("/")
            .args([
                "sweep",
                d.join("sweep.toml").to_str().unwrap(),
                "--out",
                d.join(out).to_str().unwrap(),
            ])
            .output()
            .unwrap()
    };
    ok(&sweep("sw"));
    std::fs::write(d.join("sub/grains.csv"), "t,x,height\n0,0,3.5\n0,0.3,1.0\n").unwrap();
    let o = sweep("sw");
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("holds a different sweep"),
        "{}",
        stderr(&o)
    );
}
