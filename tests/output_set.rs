//! A command's outputs are one consistent set, or nothing (issue 10, "Outputs as one set"):
//! the real binary on small scenes, and the library's `OutputSet` for the merge rule of
//! `reproduce`.

use std::collections::BTreeMap;
use std::os::unix::fs::PermissionsExt;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::Duration;

use saltation::io::{
    to_json, write_json_atomic, EncodeError, OutputError, OutputSet, REPRODUCE_FILES, RUN_FILES,
};

const BIN: &str = env!("CARGO_BIN_EXE_saltation");

fn saltation(args: &[&str]) -> Output {
    Command::new(BIN).args(args).output().unwrap()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// The flow of run C-3 with one grain, 1 s: a fraction of a second to run.
const ONE_GRAIN: &str = "seed = 1\nduration = 1.0\n\
    [flow]\nshear_velocity = 0.0429\ncritical_shear_velocity = 0.0168\ndepth = 0.05\nslope = 0.005\n\
    [grains]\ndiameter = 0.006\ndensity = 1080.0\n";

/// The paper's multi-grain scene, 6 grains for 0.5 s, with collisions and trajectories: it
/// writes all four files.
const MULTI_GRAIN: &str = "seed = 1\nduration = 0.5\n\
    [flow]\nshear_velocity = 0.0429\ncritical_shear_velocity = 0.0168\ndepth = 0.05\nslope = 0.005\n\
    [grains]\ndiameter = 0.006\ndensity = 1080.0\ncount = 6\n\
    [grains.release]\nschedule = \"paper\"\nheights = [0.5, 2.0, 3.5]\ninterval = 0.1\njitter = 0.1\n\
    [collision]\nmodel = \"paper\"\n\
    [output]\ntrajectories = true\ndt_out = 1e-2\n";

/// One grain with RK4 at dt = 10 µs for 900 s: 9·10⁷ steps (18 s or more), far longer than any
/// test waits for it (it is always stopped, or refused before it starts), and within the
/// default step budget of 10⁸. (At dt = 1 µs for 100 s it needed the whole budget: after its
/// first hop the rest no longer fit, and the run ended by itself with a step-budget error
/// about 0.11 s after it started, racing the signal sent 0.1 s after its staging directory
/// appeared.)
const LONG: &str = "seed = 1\nduration = 900.0\n\
    [flow]\nshear_velocity = 0.0429\ncritical_shear_velocity = 0.0168\ndepth = 0.05\nslope = 0.005\n\
    [grains]\ndiameter = 0.006\ndensity = 1080.0\n\
    [integrator]\nmethod = \"rk4\"\ndt = 1e-5\n";

fn write_scene(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

/// Every entry of `dir` with its bytes (directories as `name/`, symbolic links as `name@`,
/// without bytes).
fn contents(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    std::fs::read_dir(dir)
        .unwrap()
        .map(|e| {
            let e = e.unwrap();
            let name = e.file_name().to_string_lossy().into_owned();
            let t = e.file_type().unwrap();
            if t.is_symlink() {
                (format!("{name}@"), Vec::new())
            } else if t.is_dir() {
                (format!("{name}/"), Vec::new())
            } else {
                (name, std::fs::read(e.path()).unwrap())
            }
        })
        .collect()
}

fn names(dir: &Path) -> Vec<String> {
    contents(dir).into_keys().collect()
}

/// Entries of `dir` that look like this module's staging or old directories.
fn leftovers(dir: &Path) -> Vec<String> {
    names(dir)
        .into_iter()
        .filter(|n| n.contains("saltation-staging") || n.contains("saltation-old"))
        .collect()
}

/// A one-grain run into a directory that held a multi-grain run (collisions.csv and
/// trajectories.csv) leaves exactly the new run's two files, and nothing beside the directory.
#[test]
fn a_one_grain_run_replaces_a_multi_grain_set_exactly() {
    let tmp = tempfile::tempdir().unwrap();
    let multi = write_scene(tmp.path(), "multi.toml", MULTI_GRAIN);
    let one = write_scene(tmp.path(), "one.toml", ONE_GRAIN);
    let out = tmp.path().join("out");
    let o = saltation(&["run", s(&multi), "--out", s(&out)]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(
        names(&out),
        [
            "collisions.csv",
            "hops.csv",
            "summary.json",
            "trajectories.csv"
        ]
    );
    let o = saltation(&["run", s(&one), "--out", s(&out)]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(names(&out), ["hops.csv", "summary.json"]);
    let summary: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("summary.json")).unwrap()).unwrap();
    assert!(summary.get("collisions").is_none(), "the one-grain summary");
    let hops = std::fs::read_to_string(out.join("hops.csv")).unwrap();
    assert!(
        hops.lines().skip(1).all(|l| l.starts_with("0,")),
        "one grain's hops only"
    );
    assert_eq!(names(tmp.path()), ["multi.toml", "one.toml", "out/"]);
}

/// A `--out` that is a symbolic link to a previous run: the directory it points to is
/// replaced, and the link still points to it.
#[test]
fn a_symlinked_out_replaces_the_directory_it_points_to() {
    let tmp = tempfile::tempdir().unwrap();
    let multi = write_scene(tmp.path(), "multi.toml", MULTI_GRAIN);
    let one = write_scene(tmp.path(), "one.toml", ONE_GRAIN);
    let real = tmp.path().join("real");
    let link = tmp.path().join("link");
    let o = saltation(&["run", s(&multi), "--out", s(&real)]);
    assert!(o.status.success(), "{}", stderr(&o));
    std::os::unix::fs::symlink(&real, &link).unwrap();
    let o = saltation(&["run", s(&one), "--out", s(&link)]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(std::fs::symlink_metadata(&link)
        .unwrap()
        .file_type()
        .is_symlink());
    assert_eq!(names(&real), ["hops.csv", "summary.json"]);
    assert_eq!(
        names(tmp.path()),
        ["link@", "multi.toml", "one.toml", "real/"]
    );
}

/// A directory holding anything the run does not write is refused before the simulation
/// (the long scene would run for minutes), and nothing in it is touched.
#[test]
fn a_directory_with_other_files_is_refused_up_front_and_kept() {
    let tmp = tempfile::tempdir().unwrap();
    let long = write_scene(tmp.path(), "long.toml", LONG);
    let out = tmp.path().join("out");
    std::fs::create_dir(&out).unwrap();
    std::fs::write(out.join("hops.csv"), "an older hops.csv\n").unwrap();
    std::fs::write(out.join("notes.txt"), "the user's notes\n").unwrap();
    let before = contents(&out);
    let o = saltation(&["run", s(&long), "--out", s(&out)]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    let e = stderr(&o);
    assert!(e.starts_with("saltation: error:"), "{e}");
    assert!(e.contains(s(&out)) && e.contains("notes.txt"), "{e}");
    assert_eq!(e.lines().count(), 1, "{e}");
    assert_eq!(contents(&out), before);
    assert!(leftovers(tmp.path()).is_empty());

    // A subdirectory, even one named like an output, is not ours either.
    std::fs::remove_file(out.join("notes.txt")).unwrap();
    std::fs::remove_file(out.join("hops.csv")).unwrap();
    std::fs::create_dir(out.join("hops.csv")).unwrap();
    let o = saltation(&["run", s(&long), "--out", s(&out)]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("hops.csv"), "{}", stderr(&o));
    assert_eq!(names(&out), ["hops.csv/"]);
}

/// `--out FILE` fails at once (before the long simulation), naming the path; the file stays.
#[test]
fn out_that_is_a_file_fails_before_simulating() {
    let tmp = tempfile::tempdir().unwrap();
    let long = write_scene(tmp.path(), "long.toml", LONG);
    let file = tmp.path().join("results");
    std::fs::write(&file, "not a directory\n").unwrap();
    let o = saltation(&["run", s(&long), "--out", s(&file)]);
    assert_eq!(o.status.code(), Some(1));
    let e = stderr(&o);
    assert!(e.contains(s(&file)) && e.contains("not a directory"), "{e}");
    assert_eq!(std::fs::read(&file).unwrap(), b"not a directory\n");
    // A path under a regular file cannot be created either.
    let under = file.join("sub");
    let o = saltation(&["run", s(&long), "--out", s(&under)]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains(s(&under)), "{}", stderr(&o));
    assert_eq!(names(tmp.path()), ["long.toml", "results"]);
}

/// An unwritable parent fails up front with a message naming the path. Root writes anywhere,
/// so under root (CI) the check cannot be provoked and the test says so.
#[test]
fn unwritable_parent_fails_up_front() {
    let tmp = tempfile::tempdir().unwrap();
    let long = write_scene(tmp.path(), "long.toml", LONG);
    let parent = tmp.path().join("ro");
    std::fs::create_dir(&parent).unwrap();
    std::fs::set_permissions(&parent, std::fs::Permissions::from_mode(0o555)).unwrap();
    if std::fs::create_dir(parent.join("probe")).is_ok() {
        eprintln!("skipped: this user can write into a 0555 directory (root)");
        return;
    }
    let out = parent.join("out");
    let o = saltation(&["run", s(&long), "--out", s(&out)]);
    std::fs::set_permissions(&parent, std::fs::Permissions::from_mode(0o755)).unwrap();
    assert_eq!(o.status.code(), Some(1));
    let e = stderr(&o);
    assert!(e.contains(s(&out)) && e.contains(s(&parent)), "{e}");
    assert!(names(&parent).is_empty());
}

/// Files are created like `File::create` (0666 less the umask), directories 0777 less the
/// umask: 0644/0755 under umask 022, 0640/0750 under 027; not tempfile's 0600.
#[test]
fn output_files_get_the_usual_permissions() {
    let tmp = tempfile::tempdir().unwrap();
    let multi = write_scene(tmp.path(), "multi.toml", MULTI_GRAIN);
    for (umask, file_mode, dir_mode) in [("022", 0o644, 0o755), ("027", 0o640, 0o750)] {
        let out = tmp.path().join(format!("out{umask}"));
        let o = Command::new("sh")
            .arg("-c")
            .arg(format!("umask {umask}; exec \"$0\" \"$@\""))
            .arg(BIN)
            .args(["run", s(&multi), "--out", s(&out)])
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", stderr(&o));
        let mode = |p: &Path| std::fs::metadata(p).unwrap().permissions().mode() & 0o777;
        assert_eq!(mode(&out), dir_mode, "umask {umask}: {}", out.display());
        for f in names(&out) {
            assert_eq!(mode(&out.join(&f)), file_mode, "umask {umask}: {f}");
        }
        assert_eq!(names(&out).len(), 4);
    }
}

/// Starts the long scene into `out` and waits until its staging directory exists (the run
/// has checked `--out` and is simulating or about to).
fn start_long_run(tmp: &Path, out: &Path) -> std::process::Child {
    let long = write_scene(tmp, "long.toml", LONG);
    start_and_wait_for_staging(&["run", s(&long), "--out", s(out)], out.parent().unwrap())
}

/// Starts the binary with `args` and waits until a staging directory appears in `parent`.
fn start_and_wait_for_staging(args: &[&str], parent: &Path) -> std::process::Child {
    let mut child = Command::new(BIN)
        .args(args)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    loop {
        if !leftovers(parent).is_empty() {
            // Let the simulation itself start, so that the signal usually reaches a running
            // simulation (either way the outcome asserted is the same).
            std::thread::sleep(Duration::from_millis(100));
            return child;
        }
        if let Some(status) = child.try_wait().unwrap() {
            let mut e = String::new();
            std::io::Read::read_to_string(child.stderr.as_mut().unwrap(), &mut e).unwrap();
            panic!("the long run ended by itself ({status}): {e}");
        }
        std::thread::sleep(Duration::from_millis(5));
    }
}

fn signal(child: &std::process::Child, sig: &str) {
    let st = Command::new("kill")
        .args(["-s", sig, &child.id().to_string()])
        .status()
        .unwrap();
    assert!(st.success());
}

/// SIGTERM or SIGINT during a run: exit status 130, the previous complete set untouched, no
/// staging leftovers; without a previous set, no output directory at all.
#[test]
fn a_signal_mid_run_leaves_the_old_set_or_nothing() {
    for sig in ["TERM", "INT"] {
        let tmp = tempfile::tempdir().unwrap();
        let one = write_scene(tmp.path(), "one.toml", ONE_GRAIN);
        let out = tmp.path().join("out");
        let o = saltation(&["run", s(&one), "--out", s(&out)]);
        assert!(o.status.success(), "{}", stderr(&o));
        let before = contents(&out);

        let child = start_long_run(tmp.path(), &out);
        signal(&child, sig);
        let o = child.wait_with_output().unwrap();
        assert_eq!(o.status.code(), Some(130), "SIG{sig}: {}", stderr(&o));
        assert!(stderr(&o).contains("interrupted"), "{}", stderr(&o));
        assert_eq!(contents(&out), before, "SIG{sig}");
        assert_eq!(
            names(tmp.path()),
            ["long.toml", "one.toml", "out/"],
            "SIG{sig}"
        );

        let fresh = tmp.path().join("fresh");
        let child = start_long_run(tmp.path(), &fresh);
        signal(&child, sig);
        let o = child.wait_with_output().unwrap();
        assert_eq!(o.status.code(), Some(130), "SIG{sig}: {}", stderr(&o));
        assert!(!fresh.exists());
        assert!(leftovers(tmp.path()).is_empty());
    }
}

/// SIGTERM during `reproduce` (which cannot stop cooperatively: the handler removes the
/// staging directory and exits): status 130, and its shared directory exactly as before.
#[test]
fn a_signal_during_reproduce_replaces_nothing() {
    let tmp = tempfile::tempdir().unwrap();
    let figures = tmp.path().join("figures");
    std::fs::create_dir_all(figures.join("accuracy")).unwrap();
    std::fs::write(figures.join("accuracy/accuracy.md"), "other set").unwrap();
    std::fs::write(figures.join("report.md"), "old report").unwrap();
    let before = contents(&figures);
    let child = start_and_wait_for_staging(&["reproduce", "--out", s(&figures)], &figures);
    signal(&child, "TERM");
    let o = child.wait_with_output().unwrap();
    assert_eq!(o.status.code(), Some(130), "{}", stderr(&o));
    assert_eq!(contents(&figures), before);
    assert_eq!(names(tmp.path()), ["figures/"]);
}

/// Staging directories of a process that is gone (killed outright) are removed by the next
/// run for the same directory; those of a living process are not.
#[test]
fn leftovers_of_a_dead_process_are_removed_by_the_next_run() {
    let tmp = tempfile::tempdir().unwrap();
    let one = write_scene(tmp.path(), "one.toml", ONE_GRAIN);
    // A finished child's pid is free (Linux: no /proc entry).
    let mut dead = Command::new("true").spawn().unwrap();
    dead.wait().unwrap();
    let dead = dead.id();
    let alive = std::process::id();
    let stale = tmp.path().join(format!(".out.saltation-staging.{dead}.0"));
    let live = tmp.path().join(format!(".out.saltation-staging.{alive}.0"));
    for d in [&stale, &live] {
        std::fs::create_dir(d).unwrap();
        std::fs::write(d.join("hops.csv"), "partial").unwrap();
    }
    let o = saltation(&["run", s(&one), "--out", s(&tmp.path().join("out"))]);
    assert!(o.status.success(), "{}", stderr(&o));
    if Path::new("/proc").join(dead.to_string()).exists() {
        eprintln!("skipped: pid {dead} was reused");
        return;
    }
    assert!(!stale.exists());
    assert!(
        live.exists(),
        "a living process's staging directory is kept"
    );
}

/// `summary.json`'s SH/D and SL/D normalise every counted hop by its own grain's diameter:
/// computed here from `hops.csv` and the listed diameters, independently of the library.
#[test]
fn summary_normalises_each_hop_by_its_own_grains_diameter() {
    let tmp = tempfile::tempdir().unwrap();
    let text = "seed = 3\nduration = 4.0\n\
        [flow]\nshear_velocity = 0.0429\ncritical_shear_velocity = 0.0168\ndepth = 0.05\nslope = 0.005\n\
        [grains]\ndiameter = 0.006\ndensity = 1080.0\n\
        [grains.release]\nschedule = \"list\"\n\
        [[grains.release.grain]]\nt = 0.0\nx = 0.0\nheight = 0.5\n\
        [[grains.release.grain]]\nt = 0.0\nx = 0.5\nheight = 0.5\ndiameter = 0.003\ndensity = 1500.0\n";
    let scene = write_scene(tmp.path(), "two.toml", text);
    let out = tmp.path().join("out");
    let o = saltation(&["run", s(&scene), "--out", s(&out)]);
    assert!(o.status.success(), "{}", stderr(&o));
    let diameter = [0.006, 0.003];
    let mut rd = csv::Reader::from_path(out.join("hops.csv")).unwrap();
    let h = rd.headers().unwrap().clone();
    let col = |name: &str| h.iter().position(|c| c == name).unwrap();
    let (ip, ish, isl, ic) = (col("particle"), col("sh"), col("sl"), col("counted"));
    let (mut sh, mut sl, mut sh_one_d) = (Vec::new(), Vec::new(), Vec::new());
    let mut per_grain = [0usize; 2];
    for r in rd.records() {
        let r = r.unwrap();
        if &r[ic] != "true" {
            continue;
        }
        let g: usize = r[ip].parse().unwrap();
        let d = diameter[g];
        per_grain[g] += 1;
        sh.push(r[ish].parse::<f64>().unwrap() / d);
        sl.push(r[isl].parse::<f64>().unwrap() / d);
        sh_one_d.push(r[ish].parse::<f64>().unwrap() / 0.006);
    }
    assert!(per_grain.iter().all(|&n| n >= 5), "{per_grain:?}");
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    let max = |v: &[f64]| v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let summary: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("summary.json")).unwrap()).unwrap();
    let st = &summary["stats"];
    let close = |a: f64, b: f64| (a - b).abs() <= 1e-12 * b.abs();
    assert_eq!(st["sh_over_d"]["n"].as_u64().unwrap() as usize, sh.len());
    assert!(close(st["sh_over_d"]["mean"].as_f64().unwrap(), mean(&sh)));
    assert!(close(st["sh_over_d"]["max"].as_f64().unwrap(), max(&sh)));
    assert!(close(st["sl_over_d"]["mean"].as_f64().unwrap(), mean(&sl)));
    assert!(close(st["sl_over_d"]["max"].as_f64().unwrap(), max(&sl)));
    // The check tells the two normalisations apart.
    assert!((mean(&sh) - mean(&sh_one_d)).abs() > 0.05 * mean(&sh));
}

/// On a pseudo-terminal (`script`), `run` draws a progress bar with grains and hops; with
/// stderr not a terminal it prints only its one summary line.
#[test]
fn progress_bar_only_on_a_terminal() {
    let tmp = tempfile::tempdir().unwrap();
    let multi = write_scene(tmp.path(), "multi.toml", MULTI_GRAIN);
    let out = tmp.path().join("out");
    let o = saltation(&["run", s(&multi), "--out", s(&out)]);
    assert!(o.status.success());
    let e = stderr(&o);
    assert_eq!(e.lines().count(), 1, "{e:?}");
    assert!(
        e.starts_with("saltation: 6 grains,") && !e.contains('\r'),
        "{e:?}"
    );

    let script = Command::new("script")
        .args(["-qec"])
        .arg(format!("{BIN} run {} --out {}", s(&multi), s(&out)))
        .arg("/dev/null")
        .stdin(Stdio::null())
        .output();
    match script {
        Ok(o) if o.status.success() => {
            let t = String::from_utf8_lossy(&o.stdout);
            assert!(t.contains("of 0.5 s simulated, 6 grains,"), "{t:?}");
            assert!(
                t.contains(" hops") && t.contains("saltation: 6 grains,"),
                "{t:?}"
            );
        }
        other => eprintln!("skipped the terminal half: `script` unavailable ({other:?})"),
    }
}

/// `calibrate --out` writes its seven files as one set, replaces its own previous set, and
/// refuses a directory with other files before reading the measurements.
#[test]
fn calibrate_writes_one_set() {
    let tmp = tempfile::tempdir().unwrap();
    let o = saltation(&["synth-collisions", "--n", "300", "--seed", "2"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let data = tmp.path().join("c.csv");
    std::fs::write(&data, &o.stdout).unwrap();
    let out = tmp.path().join("cal");
    for _ in 0..2 {
        let o = saltation(&["calibrate", s(&data), "--out", s(&out)]);
        assert!(o.status.success(), "{}", stderr(&o));
        assert_eq!(
            names(&out),
            [
                "beta.png",
                "beta_fits.png",
                "calibration.json",
                "collision.toml",
                "collisions_analysed.csv",
                "k.png",
                "phi.png"
            ]
        );
    }
    std::fs::write(out.join("mine.txt"), "keep").unwrap();
    let missing = tmp.path().join("missing.csv");
    let o = saltation(&["calibrate", s(&missing), "--out", s(&out)]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("mine.txt"), "{}", stderr(&o));
    assert!(out.join("mine.txt").exists());
    assert!(leftovers(tmp.path()).is_empty());
}

/// `accuracy --quick --out` writes its four files as one set and replaces its own set.
#[test]
fn accuracy_writes_one_set() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("acc");
    for _ in 0..2 {
        let o = saltation(&["accuracy", "--quick", "--out", s(&out)]);
        assert!(o.status.success(), "{}", stderr(&o));
        assert_eq!(
            names(&out),
            [
                "accuracy.json",
                "accuracy.md",
                "work_precision.csv",
                "work_precision.png"
            ]
        );
    }
    assert_eq!(names(tmp.path()), ["acc/"]);
}

/// The merge rule of `reproduce`: its files replace same-named files only at the commit, and
/// everything else in the directory (another command's subdirectory, the user's files) stays.
#[test]
fn a_merge_set_replaces_only_its_own_files_and_only_at_the_commit() {
    let tmp = tempfile::tempdir().unwrap();
    let figures = tmp.path().join("figures");
    std::fs::create_dir_all(figures.join("accuracy")).unwrap();
    std::fs::write(figures.join("accuracy/accuracy.md"), "other set").unwrap();
    std::fs::write(figures.join("README"), "mine").unwrap();
    std::fs::write(figures.join("report.md"), "old report").unwrap();
    let before = contents(&figures);

    let set = OutputSet::merge(&figures, REPRODUCE_FILES).unwrap();
    for f in REPRODUCE_FILES {
        std::fs::write(set.dir().join(f), format!("new {f}")).unwrap();
    }
    // Nothing has changed yet but the hidden staging directory.
    let mut now = contents(&figures);
    now.retain(|k, _| !k.contains("saltation-staging"));
    assert_eq!(now, before);
    // Dropped uncommitted: nothing changes at all.
    drop(set);
    assert_eq!(contents(&figures), before);

    let set = OutputSet::merge(&figures, REPRODUCE_FILES).unwrap();
    for f in REPRODUCE_FILES {
        std::fs::write(set.dir().join(f), format!("new {f}")).unwrap();
    }
    set.commit().unwrap();
    let after = contents(&figures);
    for f in REPRODUCE_FILES {
        assert_eq!(after[*f], format!("new {f}").into_bytes());
    }
    assert_eq!(after["README"], b"mine");
    assert!(after.contains_key("accuracy/"));
    assert_eq!(
        std::fs::read(figures.join("accuracy/accuracy.md")).unwrap(),
        b"other set"
    );
    assert_eq!(after.len(), REPRODUCE_FILES.len() + 2);

    // A same-named entry that is not a regular file is refused up front.
    std::fs::remove_file(figures.join("report.md")).unwrap();
    std::fs::create_dir(figures.join("report.md")).unwrap();
    let e = OutputSet::merge(&figures, REPRODUCE_FILES).unwrap_err();
    assert!(matches!(e, OutputError::NotAFile { .. }), "{e}");
    assert!(e.to_string().contains("report.md"), "{e}");
}

/// The library's set refuses files it does not declare, and a dropped set leaves the previous
/// one whole.
#[test]
fn a_replace_set_is_all_or_nothing_in_the_library() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("out");
    let set = OutputSet::replace(&out, RUN_FILES).unwrap();
    set.write("summary.json", b"{}\n").unwrap();
    set.write("hops.csv", b"particle\n").unwrap();
    assert!(matches!(
        set.write("notes.txt", b"x"),
        Err(OutputError::Undeclared { .. })
    ));
    assert!(!out.exists(), "nothing at the target before the commit");
    set.commit().unwrap();
    let before = contents(&out);
    assert_eq!(names(&out), ["hops.csv", "summary.json"]);

    let set = OutputSet::replace(&out, RUN_FILES).unwrap();
    set.write("summary.json", b"{\"new\": 1}\n").unwrap();
    drop(set);
    assert_eq!(contents(&out), before);
    assert_eq!(names(tmp.path()), ["out/"]);
}

/// Found by a new-user trial: `run --out .` swapped out the working directory, leaving the
/// shell in a deleted directory. Refused before simulating, for `.` and for an ancestor; the
/// directory keeps what it held.
#[test]
fn the_working_directory_is_not_an_output_directory() {
    let tmp = tempfile::tempdir().unwrap();
    let wd = tmp.path().join("wd");
    std::fs::create_dir(&wd).unwrap();
    std::fs::write(wd.join("summary.json"), b"{}").unwrap();
    let scene = format!("{}/scenes/C-3.toml", env!("CARGO_MANIFEST_DIR"));
    for out in [".", ".."] {
        let o = Command::new(BIN)
            .args(["run", &scene, "--out", out])
            .current_dir(&wd)
            .output()
            .unwrap();
        assert_eq!(o.status.code(), Some(1), "{out}: {}", stderr(&o));
        assert!(stderr(&o).contains("working directory"), "{}", stderr(&o));
    }
    assert_eq!(names(&wd), vec!["summary.json".to_string()]);
    assert_eq!(std::fs::read(wd.join("summary.json")).unwrap(), b"{}");
}

/// Every JSON file is pretty-printed with a trailing newline, whether written into a set
/// (`OutputSet::write_json`) or on its own (`write_json_atomic`): the bytes of `to_json`.
#[test]
fn json_files_are_pretty_with_a_trailing_newline() {
    let value = serde_json::json!({"a": [1, 2], "b": {"c": "d"}, "e": null});
    let mut expected = serde_json::to_vec_pretty(&value).unwrap();
    expected.push(b'\n');
    assert_eq!(to_json(Path::new("x.json"), &value).unwrap(), expected);
    let tmp = tempfile::tempdir().unwrap();
    let single = tmp.path().join("deep").join("x.json");
    write_json_atomic(&single, &value).unwrap();
    assert_eq!(std::fs::read(&single).unwrap(), expected);
    let out = tmp.path().join("set");
    let set = OutputSet::replace(&out, RUN_FILES).unwrap();
    set.write_json("summary.json", &value).unwrap();
    assert!(matches!(
        set.write_json("other.json", &value),
        Err(OutputError::Undeclared { .. })
    ));
    set.commit().unwrap();
    assert_eq!(std::fs::read(out.join("summary.json")).unwrap(), expected);
    // A map with non-string keys has no JSON form: the error names the file, and keeps the
    // encoder's error as its source.
    let bad: BTreeMap<(u8, u8), u8> = [((1, 2), 3)].into_iter().collect();
    match to_json(Path::new("bad.json"), &bad) {
        Err(OutputError::Encode {
            path,
            source: EncodeError::Json(_),
        }) => assert_eq!(path, Path::new("bad.json")),
        other => panic!("{other:?}"),
    }
}

/// A run killed between the two renames of its commit (found by reading `io/set.rs` in a
/// trial) leaves no `out` and the previous set aside as `.out.saltation-old.<pid>.<n>` of a
/// process that is gone. The next set made for `out` renames it back before anything else:
/// a set that is then dropped (an error, Ctrl-C) leaves the previous run exactly as it was,
/// byte for byte, and nothing hidden beside it.
#[test]
fn a_kill_between_the_commit_renames_loses_no_work() {
    let tmp = tempfile::tempdir().unwrap();
    let one = write_scene(tmp.path(), "one.toml", ONE_GRAIN);
    let out = tmp.path().join("out");
    let o = saltation(&["run", s(&one), "--out", s(&out)]);
    assert!(o.status.success(), "{}", stderr(&o));
    let before = contents(&out);
    // The state a SIGKILL between the renames leaves (pid 4 000 000 000 is never alive).
    std::fs::rename(&out, tmp.path().join(".out.saltation-old.4000000000.0")).unwrap();
    let set = OutputSet::replace(&out, RUN_FILES).unwrap();
    drop(set);
    assert_eq!(contents(&out), before);
    assert!(leftovers(tmp.path()).is_empty(), "{:?}", names(tmp.path()));
}

/// A replaced output directory keeps its permissions: a read-only one (`chmod 555`) stays
/// read-only, a `chmod 750` one stays 750 (until 18 Dec both came back 755, the default: the
/// set swaps a new directory in; trial 16), and nothing is left beside it (for a non-root
/// user the read-only old set could not be removed: its files cannot be unlinked until the
/// directory is writable again).
#[test]
fn a_replaced_directory_keeps_its_permissions() {
    let tmp = tempfile::tempdir().unwrap();
    let one = write_scene(tmp.path(), "one.toml", ONE_GRAIN);
    let parent = tmp.path().join("results");
    std::fs::create_dir(&parent).unwrap();
    let out = parent.join("out");
    let mode = |p: &Path| std::fs::metadata(p).unwrap().permissions().mode() & 0o777;
    let o = saltation(&["run", s(&one), "--out", s(&out)]);
    assert!(o.status.success(), "{}", stderr(&o));
    for want in [0o555, 0o750] {
        std::fs::set_permissions(&out, std::fs::Permissions::from_mode(want)).unwrap();
        let o = saltation(&["run", s(&one), "--out", s(&out)]);
        assert!(o.status.success(), "{}", stderr(&o));
        assert_eq!(mode(&out), want, "{:o}", want);
        assert_eq!(names(&parent), ["out/"], "{:o}", want);
        assert_eq!(names(&out), ["hops.csv", "summary.json"]);
    }
    std::fs::set_permissions(&out, std::fs::Permissions::from_mode(0o755)).unwrap();
}
