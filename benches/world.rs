//! Grain–grain collisions at scale: cost per grain per simulated second for N = 30, 300,
//! 3000 and 30 000 grains at a fixed density. The grains are released together over a bed
//! strip whose length grows with N (3 D apart in x, at bottom heights 0.5, 2 and 3.5 D),
//! C-3 flow, paper response with β ≤ 1. Each N is also run with collisions off (the ratio is
//! the cost of the contacts, PASS or FAIL against issue 12's goal of at most 3 at N = 30 000),
//! N = 3000 and 30 000 with 1 and 2 threads (the speed-up, against the goal of at least 1.6;
//! the outputs must be equal), and the slope of log(time) against log(N) over N = 300 … 30 000 is printed at the
//! end with PASS or FAIL against issue 12's goal of at most 1.05.
//!
//! At N = 30 000 the same grains spread 15 × farther apart (no contact in 0.2 s) are run with
//! collisions on and off too: the windows' bookkeeping alone.
//!
//! The peak resident memory of each N run as `saltation run` makes it (the scene's TOML parsed,
//! records streamed into the output files; a child process per run) is printed too, and at
//! N = 30 000 × 1 s against the goal of at most 100 MB (MB = 2²⁰ B here).
//!
//! `cargo bench --bench world` (about 1 minute).

use std::time::{Duration, Instant};

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use saltation::scene::{ReleaseEntry, Scene, SceneFile};
use saltation::sim::simulate_scene;

const SIMULATED: f64 = 0.2;

/// The dense scene with `n` grains.
fn dense_scene(n: usize) -> Scene {
    spaced_scene(n, 1.0)
}

/// The dense scene's grains with their x spacing multiplied by `spread` (`spread = 15`: no
/// two grains ever meet in 0.2 s, so a run with collisions on does only the windows'
/// bookkeeping: boxes, checkpoints, commits, the sort and sweep).
fn spaced_scene(n: usize, spread: f64) -> Scene {
    let d = 0.006;
    let mut file = SceneFile::parse(
        r#"duration = 0.2
[flow]
shear_velocity = 0.0429
depth = 0.05
slope = 0.005
critical_shear_velocity = 0.0168
[grains]
diameter = 0.006
density = 1080.0
[grains.release]
schedule = "list"
[collision]
model = "paper"
beta_max = 1.0
"#,
    )
    .unwrap();
    let heights = [0.5, 2.0, 3.5];
    file.grains.release.grain = Some(
        (0..n)
            .map(|i| ReleaseEntry {
                t: 0.0,
                x: ((i / 3) as f64 * 3.0 * d + (i % 3) as f64 * d) * spread,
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

/// Peak resident memory (kB) of `saltation run` on `s` (written out as its TOML file, the way a
/// user runs it: parse, world, records streamed into the output files), in a child process of
/// its own, so that what this bench process allocated before does not count: the child's
/// `VmHWM` (`/proc/PID/status`, the high-water mark of its own address space after `exec`),
/// read every 2 ms until it exits. (The bench's own high-water mark, reset before the run,
/// gave 166 MB at N = 30 000 × 0.2 s, where `saltation run` peaks at 80–90 MB: the earlier
/// runs' freed heap stayed resident; and `wait4`'s `ru_maxrss` counts the parent's memory,
/// which a child started by `vfork` shares until its `exec`.) `None` off Linux or when the
/// run fails.
fn child_peak_kb(s: &Scene) -> Option<u64> {
    let dir = tempfile::tempdir().ok()?;
    let scene = dir.path().join("scene.toml");
    std::fs::write(&scene, toml::to_string(&s.file).ok()?).ok()?;
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_saltation"))
        .arg("run")
        .arg(&scene)
        .arg("--out")
        .arg(dir.path().join("run"))
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .ok()?;
    let status = format!("/proc/{}/status", child.id());
    let mut peak = None;
    loop {
        // Read before asking whether it exited: a reaped child has no status file.
        let hwm = std::fs::read_to_string(&status).ok().and_then(|t| {
            t.lines()
                .find_map(|l| l.strip_prefix("VmHWM:"))
                .and_then(|v| v.trim().trim_end_matches("kB").trim().parse::<u64>().ok())
        });
        peak = peak.max(hwm);
        if let Some(done) = child.try_wait().ok()? {
            return done.success().then_some(peak).flatten();
        }
        std::thread::sleep(Duration::from_millis(2));
    }
}

/// Wall time of one run of `s` in a rayon pool of `threads` threads.
fn timed(s: &Scene, threads: usize) -> (f64, saltation::sim::WorldOutput) {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap()
        .install(|| {
            let start = Instant::now();
            let out = simulate_scene(s).unwrap();
            (start.elapsed().as_secs_f64(), out)
        })
}

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("world_dense");
    g.sample_size(10);
    g.warm_up_time(Duration::from_millis(200));
    g.measurement_time(Duration::from_secs(2));
    let mut points = Vec::new();
    let threads = rayon::current_num_threads();
    for n in [30usize, 300, 3000, 30_000] {
        let s = dense_scene(n);
        let (once, out) = timed(&s, threads);
        let mut off = s.clone();
        off.collision = None;
        let (once_off, _) = timed(&off, threads);
        let per = |t: f64| t / (n as f64 * SIMULATED) * 1e6;
        // Issue 12's goal: collisions on cost at most 3 × off at N = 30 000.
        let ratio = once / once_off;
        let verdict = match (n, ratio <= 3.0) {
            (30_000, true) => " PASS (goal <= 3 at N = 30000)",
            (30_000, false) => " FAIL (goal <= 3 at N = 30000)",
            _ => "",
        };
        eprintln!(
            "work N = {n}: {} collisions, {} windows, {threads} threads: {:.3} s on, {:.3} s off; \
             {:.2} / {:.2} µs per grain per simulated second, on/off = {ratio:.2}{verdict}",
            out.stats.count,
            out.stats.windows,
            once,
            once_off,
            per(once),
            per(once_off),
        );
        drop(out);
        if n == 30_000 {
            // What the windows cost with no contact at all: the same grains 15 × farther
            // apart (docs/model.md §5.2).
            let sparse = spaced_scene(n, 15.0);
            let (on, out) = timed(&sparse, threads);
            let mut free = sparse.clone();
            free.collision = None;
            let (off, _) = timed(&free, threads);
            eprintln!(
                "bookkeeping N = {n}, spread 15 x ({} collisions): {on:.3} s on, {off:.3} s off; \
                 on/off = {:.2}",
                out.stats.count,
                on / off
            );
        }
        // Issue 12's goal is at N = 30 000 × 1 s: that run too.
        let mut long = s.clone();
        long.file.duration = Some(1.0);
        let runs: &[(&Scene, f64)] = if n == 30_000 {
            &[(&s, SIMULATED), (&long, 1.0)]
        } else {
            &[(&s, SIMULATED)]
        };
        for &(sc, simulated) in runs {
            match child_peak_kb(sc) {
                Some(kb) => eprintln!(
                    "memory N = {n} x {simulated} s: peak RSS {:.1} MB ({kb} kB) as `saltation run` \
                     makes it ({:.2} kB per grain){}",
                    kb as f64 / 1024.0,
                    kb as f64 / n as f64,
                    match (n, simulated == 1.0, kb as f64 / 1024.0 <= 100.0) {
                        (30_000, true, true) => " PASS (goal <= 100 MB at N = 30000 x 1 s)",
                        (30_000, true, false) => " FAIL (goal <= 100 MB at N = 30000 x 1 s)",
                        _ => "",
                    }
                ),
                None => eprintln!("memory N = {n}: peak RSS not available"),
            }
        }
        if n >= 3000 {
            let (one, a) = timed(&s, 1);
            let (two, b) = timed(&s, 2);
            assert_eq!(a, b, "1 and 2 threads must agree");
            // Issue 12's goal: two threads at least 1.6 × faster than one.
            let speedup = one / two;
            let verdict = if speedup >= 1.6 { "PASS" } else { "FAIL" };
            eprintln!(
                "threads N = {n}: 1 thread {one:.3} s, 2 threads {two:.3} s: {speedup:.2}x {verdict} (goal >= 1.6)"
            );
        }
        if n <= 3000 {
            g.bench_with_input(BenchmarkId::from_parameter(n), &s, |b, s| {
                b.iter(|| simulate_scene(s).unwrap())
            });
        }
        if n >= 300 {
            points.push((n as f64, once));
        }
    }
    g.finish();
    let (xs, ys): (Vec<f64>, Vec<f64>) = points.iter().map(|(n, t)| (n.ln(), t.ln())).unzip();
    let (mx, my) = (
        xs.iter().sum::<f64>() / xs.len() as f64,
        ys.iter().sum::<f64>() / ys.len() as f64,
    );
    let slope = xs
        .iter()
        .zip(&ys)
        .map(|(x, y)| (x - mx) * (y - my))
        .sum::<f64>()
        / xs.iter().map(|x| (x - mx).powi(2)).sum::<f64>();
    // The goal of issue 12: cost per grain flat in N, a log-log slope of at most 1.05 over
    // N = 300 … 30 000 (issue 4 asked 1.15).
    const LIMIT: f64 = 1.05;
    let verdict = if slope <= LIMIT { "PASS" } else { "FAIL" };
    eprintln!("scaling slope d ln(time) / d ln(N) over N = 300..30000 = {slope:.3}: {verdict} (goal <= {LIMIT})");
}

criterion_group!(benches, bench);
criterion_main!(benches);
