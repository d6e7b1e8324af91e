//! Running scenes end to end (issue 3).

use std::process::Command;

mod common;

use saltation::scene::{Scene, TEMPLATE};
use saltation::sim::{run_scene, HopRecord};

fn scene(edits: &[(&str, &str)]) -> Scene {
    let mut text = TEMPLATE.to_string();
    for (old, new) in edits {
        assert!(text.contains(old), "template lacks {old}");
        text = text.replacen(old, new, 1);
    }
    Scene::from_toml(&text).unwrap()
}

/// No flow to speak of (u* = 1 µm/s): a grain released 2 D above the bed falls, bounces ever
/// lower, stops, and rests (a relaunch at 2u* could not leave the bed, so it rests even with
/// `on_stop = "relaunch"`). The run ends cleanly, long before its duration.
#[test]
fn no_flow_grain_settles_stops_and_the_run_ends() {
    for on_stop in ["relaunch", "rest"] {
        let s = scene(&[
            ("shear_velocity = 0.0429", "shear_velocity = 1e-6"),
            ("height = 0.5 ", "height = 2.0 "),
            (
                "on_stop = \"relaunch\"",
                &format!("on_stop = \"{on_stop}\""),
            ),
        ]);
        let out = run_scene(&s).unwrap();
        let g = &out.grains[0];
        assert!(g.resting, "{on_stop}: the grain must come to rest");
        assert_eq!(g.grain.relaunches, 0);
        assert_eq!(g.grain.stops, 1);
        assert!(
            !g.hops.is_empty() && g.hops.len() < 30,
            "{} hops",
            g.hops.len()
        );
        // Each rebound is lower than the one before.
        for w in g.hops.windows(2).skip(1) {
            assert!(w[1].sh < w[0].sh);
        }
        let last = g.hops.last().unwrap();
        assert!(last.t_impact < 2.0, "came to rest at {}", last.t_impact);
        // Drifting sideways only by the bed's random normals: no flow pushes it.
        assert!(last.x_impact.abs() < 0.05);
    }
}

fn first_hops(s: &Scene, n: usize) -> Vec<HopRecord> {
    let out = run_scene(s).unwrap();
    let hops: Vec<HopRecord> = out.hops().cloned().collect();
    assert!(hops.len() >= n, "only {} hops", hops.len());
    hops[..n].to_vec()
}

/// The same scene and random stream with Dopri5 at rtol 1e-10 and RK4 at dt = 2e-5 s gives the
/// same first 50 hops to 1e-6 relative: two independent discretisations converge to the same
/// sequence of bed impacts.
#[test]
fn dopri5_and_rk4_give_the_same_first_50_hops() {
    let base = [("duration = 10.0", "duration = 40.0")];
    let a = scene(&[base[0], ("rtol = 1e-6 ", "rtol = 1e-10 ")]);
    let b = scene(&[
        base[0],
        ("method = \"dopri5\"", "method = \"rk4\""),
        ("rtol = 1e-6 ", "dt = 2e-5 "),
    ]);
    let (ha, hb) = (first_hops(&a, 50), first_hops(&b, 50));
    let rel = |x: f64, y: f64| (x - y).abs() / y.abs().max(1e-300);
    for (p, q) in ha.iter().zip(&hb) {
        assert_eq!(p.hop, q.hop);
        assert!(
            rel(p.t_impact, q.t_impact) < 1e-6,
            "hop {}: t {} vs {}",
            p.hop,
            p.t_impact,
            q.t_impact
        );
        assert!(
            rel(p.x_impact, q.x_impact) < 1e-6,
            "hop {}: x {} vs {}",
            p.hop,
            p.x_impact,
            q.x_impact
        );
        assert!(
            rel(p.sh, q.sh) < 1e-6,
            "hop {}: sh {} vs {}",
            p.hop,
            p.sh,
            q.sh
        );
        assert!(rel(p.u_impact, q.u_impact) < 1e-6, "hop {}", p.hop);
    }
}

/// Statistics leave out each grain's release hop (hop 0, release to first impact), its first
/// two bed-to-bed hops (the start-up, MODEL §4: "the first 2 hops of every particle are left
/// out"), hops started by a relaunch and hops cut by a stop. Checked against the records
/// independently of the flags: the start-up by position in the grain's list; a relaunch by
/// its take-off velocity, exactly (2u*, 2u*) (van Rijn 1984; no bed rebound gives w = u
/// exactly); a cut hop by what follows it: a stop, hence a relaunched hop.
#[test]
fn counted_hops_exclude_start_up_and_relaunches() {
    let s = std::fs::read_to_string("scenes/C-4.toml").unwrap();
    let scene = Scene::from_toml(&s).unwrap();
    let ustar = scene.flow.shear_velocity;
    assert!((ustar - 0.0470).abs() < 5e-5, "C-4: u* = 4.70 cm/s");
    let out = run_scene(&scene).unwrap();
    let mut n_relaunched = 0;
    let mut n_counted = 0;
    for g in &out.grains {
        for (pos, h) in g.hops.iter().enumerate() {
            assert_eq!(h.hop as usize, pos, "hops numbered from 0 in order");
            let by_velocity = h.u_takeoff == 2.0 * ustar && h.w_takeoff == 2.0 * ustar;
            assert_eq!(h.relaunched, by_velocity, "hop {pos}: {h:?}");
            if h.cut {
                if let Some(next) = g.hops.get(pos + 1) {
                    assert!(next.relaunched, "a cut hop ends in a stop: {next:?}");
                }
            }
            let expected = pos >= 3 && !by_velocity && !h.cut;
            assert_eq!(h.counted, expected, "hop {pos}: {h:?}");
            n_relaunched += usize::from(by_velocity);
            n_counted += usize::from(expected);
            assert!(h.sh >= 0.0 && h.duration > 0.0);
            // SV = SL / duration from the take-off and impact records themselves.
            let sv = (h.x_impact - h.x_takeoff) / (h.t_impact - h.t_takeoff);
            assert!((h.sv - sv).abs() <= 1e-12 * sv.abs().max(1.0), "hop {pos}");
        }
    }
    assert!(n_relaunched > 0, "C-4 has relaunches (near threshold)");
    let c = out.counters();
    assert_eq!(c.hops_counted as usize, n_counted);
    // Every relaunch starts a hop; the last may be unfinished when the run ends.
    assert!(
        c.relaunches as usize - n_relaunched <= out.grains.len(),
        "{c:?}"
    );
    assert!(c.relaunches >= n_relaunched as u64);
}

/// The geometric bed runs too: hops land on explicit bed grains. A rebound into the next bed
/// grain is a repeated impact, not a hop, so every hop takes off upward; SH can be slightly
/// negative for a hop that starts in the valley between two bed grains and never clears the
/// crests (a grain resting in the valley sits (D + D_bed)/2 (1 − cos 30°) = 0.134 D low), and
/// can reach at most the water surface: (H − crest − D)/D = (0.05 − 0.0012 − 0.006)/0.006 =
/// 7.133 (geometry). The run's numbers are compared with the committed seed-1 reference
/// (`tests/reference/run_geometric_bed.json`), so a change in them is seen.
#[test]
fn geometric_bed_runs() {
    let s = scene(&[("model = \"stochastic\"", "model = \"geometric\"")]);
    let out = run_scene(&s).unwrap();
    let c = out.counters();
    assert!(c.hops_counted > 10, "{c:?}");
    for h in out.hops().filter(|h| h.hop > 0) {
        assert!(h.w_takeoff > 0.0, "hop {} takes off downward", h.hop);
        let sh = h.sh / 0.006;
        assert!(
            sh.is_finite() && sh > -0.134 && sh <= (0.05 - 0.0012 - 0.006) / 0.006 + 1e-9,
            "hop {}: SH/D = {sh}",
            h.hop
        );
    }
    let hops: Vec<_> = out
        .hops()
        .map(|h| [h.t_impact, h.x_impact, h.sh, h.u_impact, h.w_impact])
        .collect();
    common::golden::check(
        "run_geometric_bed",
        &serde_json::json!({ "counters": c, "hops": hops }),
        REF_REL,
        REF_ABS,
    );
}

/// Tolerance of the comparisons with committed reference outputs: the runs are deterministic,
/// so with the same code they agree to the last bit; 1e-9 relative leaves room for libm
/// differences across platforms on a few hops, and is a thousand times below what a changed
/// model moves (a 0.1 % change of any coefficient).
const REF_REL: f64 = 1e-9;
/// Absolute floor for numbers near zero (m, m/s, s).
const REF_ABS: f64 = 1e-12;

/// A violent flow in shallow water sends grains to the surface: they are reflected, counted,
/// and the grain's top never passes the surface. A hop that met the surface has SH equal to
/// the surface's cap, H − crest − D = 0.02 − 0.0012 − 0.006 = 0.0128 m (geometry: its top
/// touched the surface), to the event location's accuracy; the highest trajectory sample
/// lies within one sampling interval of it (max |w| · dt_out below).
#[test]
fn surface_reflects_grains() {
    let s = scene(&[
        ("shear_velocity = 0.0429", "shear_velocity = 0.15"),
        ("depth = 0.05 ", "depth = 0.02 "),
        ("trajectories = false", "trajectories = true"),
        ("# dt_out = 1e-3", "dt_out = 1e-3"),
        ("duration = 10.0", "duration = 3.0"),
    ]);
    let out = run_scene(&s).unwrap();
    assert!(out.counters().surface_hits > 0);
    let top = out.grains[0]
        .trajectory
        .iter()
        .map(|p| p.z + 0.003)
        .fold(0.0, f64::max);
    assert!(top <= 0.02 + 1e-9, "grain top at {top}");
    let cap = 0.02 - 0.0012 - 0.006;
    let hit: Vec<_> = out.hops().filter(|h| h.surface_hits > 0).collect();
    assert!(!hit.is_empty());
    for h in &hit {
        assert!(
            (h.sh - cap).abs() < 1e-9,
            "hop {}: SH {} vs cap {cap}",
            h.hop,
            h.sh
        );
    }
    let w_max = out.grains[0]
        .trajectory
        .iter()
        .map(|p| p.w.abs())
        .fold(0.0, f64::max);
    assert!(
        top >= 0.02 - w_max * 1e-3,
        "the top sample {top} is within max|w| dt_out = {} of the surface",
        w_max * 1e-3
    );
    // Samples every dt_out from the release.
    let t = &out.grains[0].trajectory;
    assert!((t[1].t - t[0].t - 1e-3).abs() < 1e-12 && t[0].t == 0.0);
}

fn saltation(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_saltation"))
        .args(args)
        .output()
        .unwrap()
}

/// `saltation run` writes the documented files: summary.json and hops.csv compared with the
/// committed seed-1 reference output of C-3 (`tests/reference/run_c3_summary.json`,
/// `run_c3_hops.json`; key by key, number by number, `wall_seconds` left out), D* against its
/// definition, one hops.csv row per hop, and nothing else left in the directory.
#[test]
fn run_command_writes_summary_and_hops() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("c3");
    let o = saltation(&["run", "scenes/C-3.toml", "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let mut v: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("summary.json")).unwrap()).unwrap();
    assert!(v["counters"]["wall_seconds"].as_f64().unwrap() >= 0.0);
    v["counters"]["wall_seconds"] = serde_json::Value::Null;
    // D* = D ((s − 1) g/ν²)^(1/3) = 0.006 (0.08 · 9.81 / 1e-12)^(1/3) = 55.344 (definition).
    let d_star = 0.006 * (0.08f64 * 9.81 / 1e-12).cbrt();
    assert!((v["numbers"]["d_star"].as_f64().unwrap() - d_star).abs() < 1e-9 * d_star);
    assert_eq!(v["scene"]["flow"]["shear_velocity"].as_f64(), Some(0.0429));
    common::golden::check("run_c3_summary", &v, REF_REL, REF_ABS);
    let hops = std::fs::read_to_string(out.join("hops.csv")).unwrap();
    assert_eq!(
        hops.lines().count() as u64,
        1 + v["counters"]["hops"].as_u64().unwrap()
    );
    common::golden::check("run_c3_hops", &common::golden::csv(&hops), REF_REL, REF_ABS);
    // The counted column and the summary's n agree with the counted-hop rule applied here.
    let parsed = common::golden::csv(&hops);
    let header: Vec<&str> = hops.lines().next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|c| *c == name).unwrap();
    let (ih, ir, ic, ik) = (col("hop"), col("relaunched"), col("cut"), col("counted"));
    let mut n = 0;
    for row in parsed["rows"].as_array().unwrap() {
        let hop = row[ih].as_f64().unwrap();
        let flag = |i: usize| row[i].as_str() == Some("true") || row[i].as_f64() == Some(1.0);
        let counted = hop >= 3.0 && !flag(ir) && !flag(ic);
        assert_eq!(flag(ik), counted, "{row}");
        n += usize::from(counted);
    }
    assert_eq!(v["stats"]["sh_over_d"]["n"].as_u64(), Some(n as u64));
    assert!(!out.join("trajectories.csv").exists(), "not asked for");
    // No temporary files left behind.
    let names: Vec<_> = std::fs::read_dir(&out)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(names.len(), 2, "{names:?}");
}

/// `saltation run` notes on standard error a flow below the grain's threshold of motion (u* <
/// u*c from van Rijn's Shields curve: here u* = 0.01 m/s against u*c = 0.0168 m/s for the
/// 6 mm grain of C-3, T* = (0.01/0.0168)² − 1 = −0.65), and runs it all the same; C-3 itself
/// (T* = 5.5) gets no note.
#[test]
fn a_flow_below_the_threshold_of_motion_is_noted() {
    let dir = tempfile::tempdir().unwrap();
    let scene = dir.path().join("weak.toml");
    std::fs::write(
        &scene,
        "duration = 0.5\n[flow]\nshear_velocity = 0.01\ndepth = 0.05\ncritical_shear_velocity = 0.0168\n",
    )
    .unwrap();
    let out = dir.path().join("weak");
    let o = saltation(&[
        "run",
        scene.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    assert!(
        err.contains("note: u* = 0.01 m/s is below the grain's critical shear velocity u*c = 0.0168 m/s (T* = -0.65, scene)"),
        "{err}"
    );
    // Speeds keep 4 significant digits however small (`{:.4}` printed u* = 1e-7 m/s as
    // 0.0000 m/s; trial 16).
    let still = dir.path().join("still.toml");
    std::fs::write(
        &still,
        "duration = 0.2\n[flow]\nshear_velocity = 1e-7\ndepth = 0.05\ncritical_shear_velocity = 0.0168\n",
    )
    .unwrap();
    let o = saltation(&[
        "run",
        still.to_str().unwrap(),
        "--out",
        dir.path().join("still").to_str().unwrap(),
    ]);
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{e}");
    assert!(e.contains("note: u* = 1e-7 m/s is below"), "{e}");
    assert!(out.join("summary.json").exists());
    let c3 = dir.path().join("c3");
    let o = saltation(&["run", "scenes/C-3.toml", "--out", c3.to_str().unwrap()]);
    assert!(!String::from_utf8_lossy(&o.stderr).contains("note:"));
}

/// trajectories.csv through the binary: every row is the library's trajectory sample of the
/// same scene (the CLI writes what the library computes), sampled every dt_out from the
/// release, and the file is compared with the committed reference
/// (`tests/reference/run_trajectories.json`).
#[test]
fn run_command_writes_trajectories() {
    let dir = tempfile::tempdir().unwrap();
    let text = TEMPLATE
        .replace("trajectories = false", "trajectories = true")
        .replace("# dt_out = 1e-3", "dt_out = 5e-3")
        .replace("duration = 10.0", "duration = 0.5");
    let path = dir.path().join("t.toml");
    std::fs::write(&path, &text).unwrap();
    let out = dir.path().join("o");
    let o = saltation(&[
        "run",
        path.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let csv = std::fs::read_to_string(out.join("trajectories.csv")).unwrap();
    let lib = run_scene(&Scene::from_toml(&text).unwrap()).unwrap();
    let samples = &lib.grains[0].trajectory;
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |name: &str| {
        header
            .iter()
            .position(|c| *c == name)
            .unwrap_or_else(|| panic!("trajectories.csv lacks {name}: {header:?}"))
    };
    let cols = [col("t"), col("x"), col("z"), col("u"), col("w")];
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|f| f.parse().unwrap()).collect())
        .collect();
    assert_eq!(rows.len(), samples.len());
    assert_eq!(rows.len(), 101, "t = 0, 5 ms, …, 0.5 s");
    for (k, (r, p)) in rows.iter().zip(samples).enumerate() {
        assert!((p.t - k as f64 * 5e-3).abs() < 1e-12);
        for (c, x) in cols.iter().zip([p.t, p.x, p.z, p.u, p.w]) {
            assert!(
                (r[*c] - x).abs() <= 1e-15 * x.abs().max(1e-3),
                "row {k}: {r:?} vs {p:?}"
            );
        }
    }
    common::golden::check(
        "run_trajectories",
        &common::golden::csv(&csv),
        REF_REL,
        REF_ABS,
    );
}

/// Same scene and seed: byte-identical hops.csv, with 1 or 2 threads; another seed changes it.
#[test]
fn same_seed_same_bytes_whatever_the_thread_count() {
    let dir = tempfile::tempdir().unwrap();
    let scene_path = dir.path().join("four.toml");
    std::fs::write(
        &scene_path,
        TEMPLATE
            .replace("count = 1 ", "count = 4 ")
            .replace("interval = 0.0 ", "interval = 0.1 "),
    )
    .unwrap();
    let run = |name: &str, threads: &str, seed: &str| {
        let out = dir.path().join(name);
        let o = Command::new(env!("CARGO_BIN_EXE_saltation"))
            .env("RAYON_NUM_THREADS", threads)
            .args([
                "run",
                scene_path.to_str().unwrap(),
                "--out",
                out.to_str().unwrap(),
                "--seed",
                seed,
            ])
            .output()
            .unwrap();
        assert!(o.status.success());
        std::fs::read(out.join("hops.csv")).unwrap()
    };
    let a = run("a", "1", "7");
    let b = run("b", "2", "7");
    let c = run("c", "2", "8");
    assert_eq!(a, b);
    assert_ne!(a, c);
}

/// A run with no hop and no collision (1 µs of 30 grains) still writes the header rows of
/// `hops.csv` and `collisions.csv`, so that a CSV reader sees the columns and no rows; it
/// used to write both files empty (0 bytes), which readers such as pandas refuse.
#[test]
fn empty_record_files_keep_their_header() {
    let dir = tempfile::tempdir().unwrap();
    let scene = std::fs::read_to_string("scenes/paper-multi.toml")
        .unwrap()
        .replacen("duration = 10.0", "duration = 1e-6", 1);
    assert!(scene.contains("duration = 1e-6"));
    let path = dir.path().join("empty.toml");
    std::fs::write(&path, scene).unwrap();
    let out = dir.path().join("out");
    let o = saltation(&[
        "run",
        path.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(v["counters"]["hops"].as_u64(), Some(0));
    assert_eq!(v["collisions"]["count"].as_u64(), Some(0));
    assert_eq!(
        std::fs::read_to_string(out.join("hops.csv")).unwrap(),
        "particle,hop,t_takeoff,t_impact,duration,x_takeoff,x_impact,sl,sh,sv,u_takeoff,\
         w_takeoff,u_impact,w_impact,takeoff_angle_deg,impact_angle_deg,relaunched,cut,\
         pair_collisions,surface_hits,counted\n"
    );
    assert_eq!(
        std::fs::read_to_string(out.join("collisions.csv")).unwrap(),
        "t,a,b,m_a,m_b,ua_before,wa_before,ub_before,wb_before,ua_after,wa_after,ub_after,\
         wb_after,phi,Phi,beta,ke_before,ke_after\n"
    );
}
