//! Many grains at scale (issue 12): contacts located on the methods' own continuous output,
//! and outputs that do not depend on the thread count.

use saltation::scene::Scene;
use saltation::sim::simulate_scene;

fn scene(body: &str) -> Scene {
    Scene::from_toml(body).unwrap_or_else(|e| panic!("{e}\n{body}"))
}

/// Two grains thrown at each other in nearly still water (u* = 1e-6 m/s), B a little higher
/// than A so that they meet off-centre, mid-flight (t ≈ 0.039 s), long before either lands.
fn head_on(integrator: &str) -> String {
    format!(
        "duration = 0.06\n[flow]\nshear_velocity = 1e-6\n[grains]\ndiameter = 0.006\ndensity = 2650.0\n\
         [integrator]\n{integrator}\n[grains.release]\nschedule = \"list\"\n\
         [[grains.release.grain]]\nt = 0.0\nx = -0.02\nheight = 4.0\nu = 0.5\nw = 0.1\n\
         [[grains.release.grain]]\nt = 0.0\nx = 0.02\nheight = 4.6\nu = -0.5\n\
         [collision]\nmodel = \"geometric\"\nbeta = \"constant\"\nbeta_constant = 0.8\n"
    )
}

/// The time of the first (and only) contact of [`head_on`].
fn contact_time(integrator: &str) -> f64 {
    let out = simulate_scene(&scene(&head_on(integrator))).unwrap();
    assert_eq!(out.collisions.len(), 1, "{:?}", out.collisions);
    out.collisions[0].t
}

/// Least-squares slope of `ln y` against `ln x`.
fn log_slope(x: &[f64], y: &[f64]) -> f64 {
    let (lx, ly): (Vec<f64>, Vec<f64>) = x.iter().zip(y).map(|(a, b)| (a.ln(), b.ln())).unzip();
    let n = lx.len() as f64;
    let (mx, my) = (lx.iter().sum::<f64>() / n, ly.iter().sum::<f64>() / n);
    let sxy: f64 = lx.iter().zip(&ly).map(|(a, b)| (a - mx) * (b - my)).sum();
    let sxx: f64 = lx.iter().map(|a| (a - mx) * (a - mx)).sum();
    sxy / sxx
}

/// The reference contact time of [`head_on`]: DOP853 at rtol 1e-13 (its order-7 interpolant),
/// checked against an independent computation, RK4 at dt = 1.25e-4 s with its own cubic
/// Hermite (the two agree to 2e-14 s, measured).
fn reference() -> f64 {
    let tight = contact_time("method = \"dop853\"\nrtol = 1e-13");
    let rk4 = contact_time("method = \"rk4\"\ndt = 1.25e-4");
    assert!((tight - rk4).abs() < 1e-13, "{tight} vs {rk4}");
    tight
}

/// A contact time converges at the order of the method and its continuous output, now that
/// contacts are located on that output. Fixed-step methods, dt halved from 4 ms: RK4 (order 4,
/// cubic Hermite with local error O(h⁴)) measures slope 3.9, Störmer–Verlet (order 2) 2.0.
/// Adaptive methods, rtol from 1e-4 to 1e-9: errors follow the tolerance (measured slopes in
/// rtol: Dopri5 0.78, DOP853 0.72, Rodas 1.00) down to 2e-12 s at rtol 1e-9. On step-end
/// Hermite records (before this change) DOP853 was 7.6e-6 s off at rtol 1e-6 (now 3.7e-9) and
/// stalled at 3.8e-7 s at rtol 1e-9 (slope 0.31)
/// and Rodas at 4e-10 s: the records' O(h⁴) error, with the long steps of a high-order method.
#[test]
fn contact_time_converges_with_the_method_order() {
    let reference = reference();
    let dts = [4e-3, 2e-3, 1e-3, 5e-4, 2.5e-4];
    for (method, order) in [("rk4", 4.0), ("verlet", 2.0)] {
        let errs: Vec<f64> = dts
            .iter()
            .map(|dt| {
                (contact_time(&format!("method = \"{method}\"\ndt = {dt}")) - reference).abs()
            })
            .collect();
        let slope = log_slope(&dts, &errs);
        assert!(
            (slope - order).abs() < 0.3,
            "{method}: slope {slope}, errors {errs:?}"
        );
    }
    let rtols = [1e-4, 1e-5, 1e-6, 1e-7, 1e-8, 1e-9];
    for method in ["dopri5", "dop853", "rodas"] {
        let errs: Vec<f64> = rtols
            .iter()
            .map(|r| {
                (contact_time(&format!("method = \"{method}\"\nrtol = {r}")) - reference).abs()
            })
            .collect();
        let slope = log_slope(&rtols, &errs);
        assert!(
            slope > 0.6,
            "{method}: slope {slope} in rtol, errors {errs:?}"
        );
        assert!(errs[5] < 1e-11, "{method}: error {} at rtol 1e-9", errs[5]);
        assert!(errs[2] < 5e-9, "{method}: error {} at rtol 1e-6", errs[2]);
    }
}

/// The dense strip of `benches/world.rs` with `n` grains (3 D apart in x, bottoms at 0.5, 2
/// and 3.5 D; C-3 flow, paper response with β ≤ 1), simulated for `duration` s.
fn dense_strip(n: usize, duration: f64) -> Scene {
    use saltation::scene::{ReleaseEntry, SceneFile};
    let d = 0.006;
    let mut file = SceneFile::parse(&format!(
        "duration = {duration}\n[flow]\nshear_velocity = 0.0429\ndepth = 0.05\nslope = 0.005\n\
         critical_shear_velocity = 0.0168\n[grains]\ndiameter = 0.006\ndensity = 1080.0\n\
         [grains.release]\nschedule = \"list\"\n[collision]\nmodel = \"paper\"\nbeta_max = 1.0\n"
    ))
    .unwrap();
    let heights = [0.5, 2.0, 3.5];
    file.grains.release.grain = Some(
        (0..n)
            .map(|i| ReleaseEntry {
                t: 0.0,
                x: (i / 3) as f64 * 3.0 * d + (i % 3) as f64 * d,
                height: heights[i % 3],
                u: None,
                w: None,
                diameter: None,
                density: None,
            })
            .collect(),
    );
    file.validate().unwrap()
}

/// The bytes of a run's output files (wall time written as 0), held in memory and written
/// at the end (`write_run`); and the same run streamed into its files as it runs (`RunWriter`,
/// with a 1 kB budget, so that `hops.csv` goes through spill files and their merge), which
/// must be the same bytes.
fn output_bytes(scene: &Scene) -> Vec<(String, Vec<u8>)> {
    let out = simulate_scene(scene).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("run");
    saltation::io::write_run(&p, scene, &out, 0.0).unwrap();
    let held = read_all(&p);
    let q = dir.path().join("streamed");
    let set = saltation::io::OutputSet::replace(&q, saltation::io::RUN_FILES).unwrap();
    let mut w = saltation::io::RunWriter::new(&set, scene)
        .unwrap()
        .with_spill_budget(1024);
    let stats = saltation::sim::simulate_scene_into(scene, &Default::default(), &mut w).unwrap();
    // (A hop row is over 200 bytes: 20 rows pass the budget.)
    assert!(w.hop_rows() < 20 || w.hop_spills() > 0);
    w.finish(stats, 0.0).unwrap();
    set.commit().unwrap();
    let streamed = read_all(&q);
    for ((n, a), (m, b)) in held.iter().zip(&streamed) {
        assert_eq!(n, m);
        assert!(a == b, "{n}: streamed differs from held");
    }
    assert_eq!(held.len(), streamed.len());
    held
}

/// [`output_bytes`] in rayon pools of each of `threads` threads.
fn output_bytes_with_threads(scene: &Scene, threads: &[usize]) -> Vec<Vec<(String, Vec<u8>)>> {
    threads
        .iter()
        .map(|&k| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(k)
                .build()
                .unwrap()
                .install(|| output_bytes(scene))
        })
        .collect()
}

/// The files of an output directory, sorted by name.
fn read_all(p: &std::path::Path) -> Vec<(String, Vec<u8>)> {
    let mut files: Vec<(String, Vec<u8>)> = std::fs::read_dir(p)
        .unwrap()
        .map(|e| {
            let e = e.unwrap();
            (
                e.file_name().to_string_lossy().into_owned(),
                std::fs::read(e.path()).unwrap(),
            )
        })
        .collect();
    files.sort();
    files
}

/// Same scene and seed, same bytes, whatever the thread count: 3 000 grains of the dense strip
/// for 0.12 s (314 collisions: the grains are released at rest and first land after 0.1 s) in
/// rayon pools of 1, 2 and 4 threads give identical
/// `summary.json`, `hops.csv` and `collisions.csv`. Contacts are resolved in time order, ties
/// by pair; each collision's draws come from its own stream; parallel work is collected in
/// grain order.
#[test]
fn thread_count_does_not_change_the_bytes() {
    let scene = dense_strip(3000, 0.12);
    let runs = output_bytes_with_threads(&scene, &[1, 2, 4]);
    let names: Vec<&str> = runs[0].iter().map(|(n, _)| n.as_str()).collect();
    assert_eq!(names, ["collisions.csv", "hops.csv", "summary.json"]);
    let collisions = runs[0][0].1.iter().filter(|&&c| c == b'\n').count();
    // Rows after the header (checked, so that a file without one cannot wrap to a huge count,
    // as 0.03 s of this strip once did: no collision, an empty file, and a count of 2⁶⁴ − 1).
    let collisions = collisions.checked_sub(1).expect("a header row");
    assert!(collisions > 100, "{collisions} collisions");
    for (k, r) in [2, 4].iter().zip(&runs[1..]) {
        for ((name, a), (_, b)) in runs[0].iter().zip(r) {
            assert!(a == b, "{name} differs between 1 and {k} threads");
        }
    }
}

/// A grain far from all others is integrated exactly as alone: same RHS evaluations, same
/// steps, same hops to the bit. Grain 0 flies 10 m downstream of a dense cluster of 300 that
/// collide among themselves; its lone run is the same scene with grain 0 only (its random
/// stream is its index, 0 in both).
#[test]
fn a_grain_far_from_all_others_steps_as_alone() {
    use saltation::scene::ReleaseEntry;
    let build = |n: usize| {
        let mut file = saltation::scene::SceneFile::parse(
            "duration = 0.5\n[flow]\nshear_velocity = 0.0429\ndepth = 0.05\nslope = 0.005\n\
             critical_shear_velocity = 0.0168\n[grains]\ndiameter = 0.006\ndensity = 1080.0\n\
             [grains.release]\nschedule = \"list\"\n[collision]\nmodel = \"paper\"\nbeta_max = 1.0\n",
        )
        .unwrap();
        let d = 0.006;
        let mut grains = vec![ReleaseEntry {
            t: 0.0,
            x: -10.0,
            height: 2.0,
            u: None,
            w: None,
            diameter: None,
            density: None,
        }];
        grains.extend((0..n).map(|i| ReleaseEntry {
            t: 0.0,
            x: (i / 3) as f64 * 3.0 * d + (i % 3) as f64 * d,
            height: [0.5, 2.0, 3.5][i % 3],
            u: None,
            w: None,
            diameter: None,
            density: None,
        }));
        file.grains.release.grain = Some(grains);
        file.validate().unwrap()
    };
    let (cluster, alone) = (build(300), build(0));
    let world = simulate_scene(&cluster).unwrap();
    assert!(world.stats.count > 50, "{} collisions", world.stats.count);
    let lone = simulate_scene(&alone).unwrap();
    let (g, l) = (&world.run.grains[0], &lone.run.grains[0]);
    assert!(!g.hops.is_empty());
    assert_eq!(g.integrator.rhs_evals, l.integrator.rhs_evals);
    assert_eq!(g.integrator.steps_accepted, l.integrator.steps_accepted);
    assert_eq!(g.integrator.steps_rejected, l.integrator.steps_rejected);
    assert_eq!(g.hops, l.hops);
}

/// The same with trajectory samples (every grain committed every window, since later windows
/// commit samples of earlier steps): 300 grains of the dense strip for 0.3 s, sampled every
/// millisecond, give the same `trajectories.csv` (and the rest) with 1 and 2 threads, held and
/// streamed, and each grain's samples are every `dt_out` from its release.
#[test]
fn thread_count_does_not_change_the_trajectories() {
    let mut scene = dense_strip(300, 0.3);
    scene.trajectories_dt = Some(1e-3);
    let runs = output_bytes_with_threads(&scene, &[1, 2]);
    let names: Vec<&str> = runs[0].iter().map(|(n, _)| n.as_str()).collect();
    assert_eq!(
        names,
        [
            "collisions.csv",
            "hops.csv",
            "summary.json",
            "trajectories.csv"
        ]
    );
    for ((name, a), (_, b)) in runs[0].iter().zip(&runs[1]) {
        assert!(a == b, "{name} differs between 1 and 2 threads");
    }
    let collisions = runs[0][0].1.iter().filter(|&&c| c == b'\n').count();
    // Rows after the header (checked, so that a file without one cannot wrap to a huge count,
    // as 0.03 s of this strip once did: no collision, an empty file, and a count of 2⁶⁴ − 1).
    let collisions = collisions.checked_sub(1).expect("a header row");
    assert!(collisions > 10, "{collisions} collisions");
    // 301 samples (t = 0, 1 ms, …, 0.3 s) for each of the 300 grains.
    let traj = String::from_utf8(runs[0][3].1.clone()).unwrap();
    let rows = traj.lines().count().checked_sub(1).expect("a header row");
    assert_eq!(rows, 300 * 301, "trajectory rows");
}
