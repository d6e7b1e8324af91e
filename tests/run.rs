//! Running scenes end to end (issue 3).

use std::process::Command;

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
            (
                "critical_shear_velocity = 0.0168",
                "critical_shear_velocity = 0.0168",
            ),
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

/// Statistics leave out each grain's first 2 hops and hops started by a relaunch.
#[test]
fn counted_hops_exclude_start_up_and_relaunches() {
    let s = std::fs::read_to_string("scenes/C-4.toml").unwrap();
    let out = run_scene(&Scene::from_toml(&s).unwrap()).unwrap();
    let hops: Vec<_> = out.hops().collect();
    assert!(
        hops.iter().any(|h| h.relaunched),
        "C-4 has relaunches (near threshold)"
    );
    for h in &hops {
        assert_eq!(h.counted, h.hop >= 2 && !h.relaunched, "hop {:?}", h.hop);
        assert!(h.sh >= 0.0 && h.duration > 0.0 && h.sl.is_finite());
        assert!((h.sv - h.sl / h.duration).abs() < 1e-12);
    }
}

/// The geometric bed runs too: hops land on explicit bed grains. A rebound into the next bed
/// grain is a repeated impact, not a hop, so every hop takes off upward; SH can be slightly
/// negative for a hop that starts in the valley between two bed grains and never clears the
/// crests (a grain resting in the valley sits (D + D_bed)/2 (1 − cos 30°) = 0.134 D low).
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
            sh.is_finite() && sh > -0.14 && sh < 10.0,
            "hop {}: SH/D = {sh}",
            h.hop
        );
    }
}

/// A violent flow in shallow water sends grains to the surface: they are reflected, counted,
/// and the grain's top never passes the surface.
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

/// `saltation run` writes the documented files and keys.
#[test]
fn run_command_writes_summary_and_hops() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("c3");
    let o = saltation(&["run", "scenes/C-3.toml", "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("summary.json")).unwrap()).unwrap();
    for stat in ["sh_over_d", "sl_over_d", "sv_over_ustar"] {
        for key in ["mean", "std", "median", "n"] {
            assert!(v["stats"][stat][key].is_number(), "stats.{stat}.{key}: {v}");
        }
    }
    for key in [
        "hops",
        "relaunches",
        "surface_hits",
        "rhs_evals",
        "wall_seconds",
    ] {
        assert!(v["counters"][key].is_number(), "counters.{key}");
    }
    for key in [
        "d_star",
        "theta",
        "t_star",
        "settling_velocity",
        "critical_shear_velocity",
    ] {
        assert!(v["numbers"][key].is_number(), "numbers.{key}");
    }
    assert!((v["numbers"]["d_star"].as_f64().unwrap() - 55.344).abs() < 1e-3);
    assert_eq!(v["scene"]["flow"]["shear_velocity"].as_f64(), Some(0.0429));
    let hops = std::fs::read_to_string(out.join("hops.csv")).unwrap();
    let header = hops.lines().next().unwrap();
    for col in [
        "particle",
        "hop",
        "t_takeoff",
        "t_impact",
        "sl",
        "sh",
        "sv",
        "u_takeoff",
        "w_impact",
        "impact_angle_deg",
    ] {
        assert!(header.split(',').any(|c| c == col), "hops.csv lacks {col}");
    }
    assert_eq!(
        hops.lines().count() as u64,
        1 + v["counters"]["hops"].as_u64().unwrap()
    );
    assert!(!out.join("trajectories.csv").exists(), "not asked for");
    // No temporary files left behind.
    let names: Vec<_> = std::fs::read_dir(&out)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(names.len(), 2, "{names:?}");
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
