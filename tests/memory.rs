//! Memory stays flat in the number of hops and collisions (issue 12): `saltation run`'s
//! writer ([`RunWriter`]) streams `collisions.csv` and spills `hops.csv` and
//! `trajectories.csv` through bounded buffers, and the summary's statistics are kept in
//! bounded memory past their exact limit. Measured with a counting global allocator (live
//! heap bytes and their peak), not with timings. The tests of this binary run one at a time
//! (a lock), so that the peak is one test's.

use std::alloc::{GlobalAlloc, Layout, System};
use std::io::BufRead;
use std::path::Path;
use std::sync::atomic::{AtomicUsize, Ordering::Relaxed};
use std::sync::Mutex;

use saltation::analysis::sketch::{exact_quantile, LOG_HISTOGRAM_ALPHA};
use saltation::integrators::{Dopri5, Dopri5Options, Solver, SolverOptions, StepOutcome};
use saltation::io::{OutputSet, RunWriter, RUN_FILES};
use saltation::scene::{ReleaseEntry, Scene, SceneFile};
use saltation::sim::{
    release_state, simulate_scene, simulate_scene_into, CollisionRecord, CollisionStats, GrainEnd,
    GrainSystem, HopRecord, Progress, RecordSink, TrajectorySample,
};

/// The system allocator, counting live bytes and their peak.
struct Counting;

static LIVE: AtomicUsize = AtomicUsize::new(0);
static PEAK: AtomicUsize = AtomicUsize::new(0);
static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

fn grew(n: usize) {
    ALLOCATIONS.fetch_add(1, Relaxed);
    let now = LIVE.fetch_add(n, Relaxed) + n;
    PEAK.fetch_max(now, Relaxed);
}

// SAFETY: every call is forwarded to `System` with the same arguments; the counters only
// observe sizes.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        let p = unsafe { System.alloc(l) };
        if !p.is_null() {
            grew(l.size());
        }
        p
    }
    unsafe fn alloc_zeroed(&self, l: Layout) -> *mut u8 {
        let p = unsafe { System.alloc_zeroed(l) };
        if !p.is_null() {
            grew(l.size());
        }
        p
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        unsafe { System.dealloc(p, l) };
        LIVE.fetch_sub(l.size(), Relaxed);
    }
    unsafe fn realloc(&self, p: *mut u8, l: Layout, new: usize) -> *mut u8 {
        let q = unsafe { System.realloc(p, l, new) };
        if !q.is_null() {
            LIVE.fetch_sub(l.size(), Relaxed);
            grew(new);
        }
        q
    }
}

#[global_allocator]
static ALLOC: Counting = Counting;

static SERIAL: Mutex<()> = Mutex::new(());

/// `f()` and the peak of live heap bytes above those at its start while it ran.
fn peak_during<R>(f: impl FnOnce() -> R) -> (R, usize) {
    let base = LIVE.load(Relaxed);
    PEAK.store(base, Relaxed);
    let r = f();
    (r, PEAK.load(Relaxed).saturating_sub(base))
}

fn paper_multi(extra: &str) -> Scene {
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/scenes/paper-multi.toml"
    ))
    .unwrap();
    Scene::from_toml(&format!("{text}\n{extra}")).unwrap()
}

/// Counts the lines of a file, checking that its first column (`particle`) never decreases
/// and its second (`hop`, when `hops`) increases within a grain.
fn check_grain_order(p: &Path, hops: bool) -> usize {
    let f = std::io::BufReader::new(std::fs::File::open(p).unwrap());
    let mut last: Option<(u64, u64)> = None;
    let mut n = 0;
    for (k, line) in f.lines().enumerate() {
        let line = line.unwrap();
        n += 1;
        if k == 0 {
            continue;
        }
        let mut it = line.split(',');
        let g: u64 = it.next().unwrap().parse().unwrap();
        let h: u64 = if hops {
            it.next().unwrap().parse().unwrap()
        } else {
            0
        };
        if let Some((lg, lh)) = last {
            assert!(g >= lg, "line {k}: grain {g} after {lg}");
            assert!(!hops || g > lg || h > lh, "line {k}: hop {h} after {lh}");
        }
        last = Some((g, h));
    }
    n
}

/// A synthetic hop `k` of grain `g` (its values spread over two decades).
fn hop(g: usize, k: u32) -> HopRecord {
    let x = 1.0 + ((k as f64 * 0.618_033_988_75 + g as f64 * 0.1).fract() * 99.0);
    HopRecord {
        particle: g,
        hop: k,
        t_takeoff: k as f64,
        t_impact: k as f64 + 0.1,
        duration: 0.001 * x,
        x_takeoff: 0.0,
        x_impact: 0.01 * x,
        sl: 0.01 * x,
        sh: 0.0001 * x * x,
        sv: 10.0 / x,
        u_takeoff: 0.1,
        w_takeoff: 0.1,
        u_impact: 0.1,
        w_impact: -0.1,
        takeoff_angle_deg: 45.0,
        impact_angle_deg: 45.0,
        relaunched: false,
        cut: false,
        pair_collisions: 0,
        surface_hits: 0,
        counted: true,
    }
}

fn collision(k: usize) -> CollisionRecord {
    let v = (k as f64 * 0.754_877_666).fract();
    CollisionRecord {
        t: k as f64 * 1e-6,
        a: k % 30,
        b: k % 30 + 1,
        m_a: 1e-7,
        m_b: 1e-7,
        ua_before: v,
        wa_before: -v,
        ub_before: 0.5 * v,
        wb_before: 0.1,
        ua_after: 0.4 * v,
        wa_after: 0.2,
        ub_after: v,
        wb_after: -0.3,
        phi: 1.0 + v,
        big_phi: 0.5,
        beta: 0.5 + v,
        ke_before: 1e-8,
        ke_after: 1e-8 * (0.5 + v),
    }
}

/// Streams `n` collisions and `n/3` hops (30 grains, interleaved as a world's windows
/// interleave them) through a `RunWriter` with a 1 MB budget and quantiles exact up to 10⁴ values; returns
/// the peak heap above the start, the summary and the output directory.
fn stream_synthetic(n: usize, dir: &Path) -> (usize, saltation::io::RunSummary) {
    let scene = paper_multi("");
    let out = dir.join(format!("n{n}"));
    let ((summary, spills), peak) = peak_during(|| {
        let set = OutputSet::replace(&out, RUN_FILES).unwrap();
        let mut w = RunWriter::new(&set, &scene)
            .unwrap()
            .with_spill_budget(1 << 20)
            .with_exact_limit(10_000);
        let mut batch = Vec::with_capacity(30);
        for k in 0..n / 90 {
            for g in 0..30 {
                batch.clear();
                batch.push(hop(g, k as u32));
                w.hops(g, 0.006, &batch);
            }
            for j in 0..90 {
                w.collision(&collision(90 * k + j));
            }
        }
        for g in 0..30 {
            w.grain_done(
                g,
                &GrainEnd {
                    diameter: 0.006,
                    grain: Default::default(),
                    integrator: Default::default(),
                    resting: false,
                },
            );
        }
        let spills = w.hop_spills();
        let s = w.finish(CollisionStats::default(), 0.0).unwrap();
        set.commit().unwrap();
        (s, spills)
    });
    assert!(spills > 0);
    (peak, summary)
}

/// 10⁶ collisions and 3.3·10⁵ hops stream through the writer in bounded memory, as 10⁵
/// collisions do: the peak heap stays under 8 MB for both (1 MB chunk budget and its
/// doubling, the merge's read buffers of 16 kB, 7 a level, the sketches) while the files hold
/// about 300 MB; `hops.csv` comes out whole and in grain order, and the summary's quantiles
/// are within the sketch's bound of the exact ones.
#[test]
fn a_million_collisions_and_hops_stream_in_flat_memory() {
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let dir = tempfile::tempdir().unwrap();
    let (small, _) = stream_synthetic(100_080, dir.path());
    let n = 1_000_080;
    let (large, summary) = stream_synthetic(n, dir.path());
    eprintln!("peak heap: {small} B for 1e5 collisions, {large} B for 1e6");
    assert!(small < 8 << 20 && large < 8 << 20, "{small} B, {large} B");
    let out = dir.path().join(format!("n{n}"));
    let hops = n / 3;
    assert_eq!(check_grain_order(&out.join("hops.csv"), true), hops + 1);
    let f = std::io::BufReader::new(std::fs::File::open(out.join("collisions.csv")).unwrap());
    assert_eq!(f.lines().count(), n + 1);
    // The summary against the exact statistics of the same values.
    let values: Vec<f64> = (0..n / 90)
        .flat_map(|k| (0..30).map(move |g| hop(g, k as u32).sh / 0.006))
        .collect();
    let s = summary.stats.sh_over_d;
    assert_eq!(s.n, hops);
    let mean = values.iter().sum::<f64>() / hops as f64;
    assert!(
        (s.mean - mean).abs() <= 1e-12 * mean,
        "{} vs {mean}",
        s.mean
    );
    let bound = LOG_HISTOGRAM_ALPHA * (1.0 + 1e-9);
    for (q, p) in [(s.median, 0.5), (s.p95, 0.95)] {
        let e = exact_quantile(&values, p);
        assert!((q - e).abs() <= bound * e, "p{p}: {q} vs {e}");
    }
    assert_eq!(
        s.max,
        values.iter().copied().fold(f64::NEG_INFINITY, f64::max)
    );
}

/// The bytes of the files of a directory, by name.
fn read_all(p: &Path) -> Vec<(String, Vec<u8>)> {
    let mut v: Vec<_> = std::fs::read_dir(p)
        .unwrap()
        .map(|e| {
            let e = e.unwrap();
            (
                e.file_name().to_string_lossy().into_owned(),
                std::fs::read(e.path()).unwrap(),
            )
        })
        .collect();
    v.sort();
    v
}

/// The paper's multi-grain scene with trajectories (3 s, 1 ms samples: 90 000 rows), streamed
/// through 64 kB buffers (over a hundred spill files, merged into one past 64 and then merged
/// again at the end), writes the same bytes as the run held in memory and written at once.
#[test]
fn streamed_through_spills_equals_held() {
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let scene = paper_multi("[output]\ntrajectories = true\ndt_out = 1e-3\n");
    let mut file = scene.file.clone();
    file.duration = Some(3.0);
    let scene = file.validate().unwrap();
    let dir = tempfile::tempdir().unwrap();
    let held = dir.path().join("held");
    saltation::io::write_run(&held, &scene, &simulate_scene(&scene).unwrap(), 0.0).unwrap();
    let streamed = dir.path().join("streamed");
    let set = OutputSet::replace(&streamed, RUN_FILES).unwrap();
    let mut w = RunWriter::new(&set, &scene)
        .unwrap()
        .with_spill_budget(64 << 10);
    let stats = simulate_scene_into(&scene, &Progress::new(), &mut w).unwrap();
    w.finish(stats, 0.0).unwrap();
    set.commit().unwrap();
    let (a, b) = (read_all(&held), read_all(&streamed));
    let names: Vec<_> = a.iter().map(|(n, _)| n.as_str()).collect();
    assert_eq!(
        names,
        [
            "collisions.csv",
            "hops.csv",
            "summary.json",
            "trajectories.csv"
        ]
    );
    for ((n, x), (m, y)) in a.iter().zip(&b) {
        assert_eq!(n, m);
        assert!(x == y, "{n} differs");
    }
    assert_eq!(a.len(), b.len());
    assert!(check_grain_order(&streamed.join("trajectories.csv"), false) > 90_000);
}

/// The dense strip of `benches/world.rs`, 300 grains.
fn dense_strip(n: usize, duration: f64) -> Scene {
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

/// A real run with collisions, streamed: the world hands hops, samples and collisions on as
/// they become final, so four times the simulated time (four times the hops and collisions)
/// raises the peak heap by less than half what the same runs held in memory add (64 kB
/// buffers, quantiles exact up to 100 values). What still grows is the world's per-pair
/// bookkeeping (each pair's collision count, which indexes its random stream, and the
/// exclusions): O(distinct pairs that collided), not O(collisions) — printed, not bounded
/// here.
#[test]
fn a_world_run_streamed_holds_no_records() {
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let dir = tempfile::tempdir().unwrap();
    let run = |duration: f64| {
        let scene = dense_strip(300, duration);
        let out = dir.path().join(format!("d{duration}"));
        let (c, peak) = peak_during(|| {
            let set = OutputSet::replace(&out, RUN_FILES).unwrap();
            let mut w = RunWriter::new(&set, &scene)
                .unwrap()
                .with_spill_budget(64 << 10)
                .with_exact_limit(100);
            let stats = simulate_scene_into(&scene, &Progress::new(), &mut w).unwrap();
            let s = w.finish(stats.clone(), 0.0).unwrap();
            set.commit().unwrap();
            (s.counters.run.hops, stats.count)
        });
        let (_, held) = peak_during(|| simulate_scene(&scene).unwrap());
        (c, peak, held)
    };
    let ((h1, c1), p1, held1) = run(0.5);
    let ((h4, c4), p4, held4) = run(2.0);
    eprintln!(
        "0.5 s: {h1} hops, {c1} collisions, peak {p1} B streamed, {held1} B held; \
         2 s: {h4} hops, {c4} collisions, peak {p4} B streamed, {held4} B held"
    );
    assert!(
        c4 > 3 * c1 && h4 > 3 * h1,
        "the longer run has more records"
    );
    assert!(held4 > p4, "{held4} vs {p4}");
    assert!(
        p4.saturating_sub(p1) < (held4 - held1) / 2,
        "streamed grew {} B, held {} B",
        p4.saturating_sub(p1),
        held4 - held1
    );
}

/// A sink that keeps nothing.
struct Discard;

impl RecordSink for Discard {
    fn hops(&mut self, _: usize, _: f64, _: &[HopRecord]) {}
    fn samples(&mut self, _: usize, _: &[TrajectorySample]) {}
    fn collision(&mut self, _: &CollisionRecord) {}
    fn grain_done(&mut self, _: usize, _: &GrainEnd) {}
}

/// Issue 12's "30 000 grains in 100 MB" is a budget per grain: the many-grain world keeps
/// every grain's live solver, its checkpoint (and the next one while it steps, from a pool of
/// boxes) and its recorded path. The peak heap of a 1 ms run of the 3 000-grain dense strip
/// (the world built and a few windows stepped, in which every grain steps; records discarded)
/// above what the scene holds, per grain, stays under 2.6 kB: measured 2.47 kB on 17 Dec
/// (06bde92), 2.71 kB on branch `memory2` (Dopri5), from 3.46 kB at 80cf5c3 (branch `memory`)
/// and 9.3 kB at d7d4133 (three full solver clones per grain).
#[test]
fn a_world_grain_costs_under_2_6_kb_of_heap() {
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let n = 3000;
    let scene = dense_strip(n, 0.001);
    let (_, peak) = peak_during(|| {
        simulate_scene_into(&scene, &Progress::new(), &mut Discard).unwrap();
    });
    let per_grain = peak as f64 / n as f64;
    eprintln!("peak heap {peak} B for {n} grains: {per_grain:.0} B per grain");
    assert!(per_grain < 2600.0, "{per_grain:.0} B per grain");
}

/// The same budget over a longer run, where the grains hop and collide (3 000-grain dense
/// strip, 0.2 s: 1 309 hops and 1 925 collisions; records discarded): hop buffers and
/// recorded paths sized to what they hold, event records and Zeno times held only around an
/// event, the scan's end-of-step guards only while a step is being scanned, and leaner
/// solvers (the next test), the next checkpoint held only by grains that step, the record
/// without the piece that ends at the checkpoint. Peak heap per grain above the scene's stays
/// under 2.75 kB: measured 2.59 kB on 17 Dec (06bde92), 3.03 kB on branch `memory2`, from
/// 3.85 kB at 80cf5c3.
#[test]
fn a_world_grain_costs_under_2_75_kb_of_heap_while_it_hops_and_collides() {
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let n = 3000;
    let scene = dense_strip(n, 0.2);
    let (_, peak) = peak_during(|| {
        simulate_scene_into(&scene, &Progress::new(), &mut Discard).unwrap();
    });
    let per_grain = peak as f64 / n as f64;
    eprintln!("peak heap {peak} B for {n} grains over 0.2 s: {per_grain:.0} B per grain");
    assert!(per_grain < 2750.0, "{per_grain:.0} B per grain");
}

/// What each of a grain's three solvers costs inline (the world's slots hold them by value,
/// 30 000 grains' slots in one 50 MB allocation): at most 464 B, measured 464 B on branch
/// `memory2` (GrainSystem 152 B, Dopri5 128 B), from 552 B at 80cf5c3 (160 B, 144 B): the
/// end-of-step guards moved to the scan scratch, the Zeno times boxed, the grain index, the
/// guard count and Dopri5's dimension `u32`s, Dopri5's tolerances behind a thin pointer.
#[test]
fn a_grain_solver_is_at_most_464_bytes_inline() {
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let size = std::mem::size_of::<Solver<GrainSystem, Dopri5>>();
    eprintln!(
        "Solver<GrainSystem, Dopri5>: {size} B (GrainSystem {} B, Dopri5 {} B)",
        std::mem::size_of::<GrainSystem>(),
        std::mem::size_of::<Dopri5>()
    );
    assert!(size <= 464, "{size} B");
}

/// A checkpoint holds only what continuing needs (`Solver`'s docs: no scratch, no last step
/// between steps, no stale Zeno times), and continues exactly as the original: a grain on the
/// stochastic bed (random draws at every impact, apex and bed events, resets) cloned, and
/// restored into a solver that had gone on, takes bit for bit the original's steps, events,
/// hops and counters to the end; so does a clone taken while a step is partly scanned (after
/// an apex). Restoring into a sized solver allocates nothing.
#[test]
fn a_checkpoint_continues_exactly_and_restores_without_allocating() {
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let scene = dense_strip(3, 0.5);
    let (t0, y0) = release_state(&scene, 1);
    let make = || {
        let sys = GrainSystem::new(&scene, 1, t0, &y0);
        let m = Dopri5::new(Dopri5Options::default());
        Solver::new(sys, m, t0, &y0, t0 + 4.0, SolverOptions::default()).unwrap()
    };
    let finish = |s: &mut Solver<GrainSystem, Dopri5>| {
        let mut events = Vec::new();
        loop {
            match s.step().unwrap() {
                StepOutcome::ReachedEnd => break,
                StepOutcome::Advanced => {}
                StepOutcome::Event | StepOutcome::Stopped => {
                    let e = s.last_event();
                    let y: Vec<u64> = e.y_after.iter().map(|v| v.to_bits()).collect();
                    events.push((e.t.to_bits(), y));
                }
            }
        }
        let y: Vec<u64> = s.y().iter().map(|v| v.to_bits()).collect();
        (y, s.counters(), s.system().hops.clone(), events)
    };
    let mut reference = make();
    let mut live = make();
    let mut partly_scanned = None;
    for _ in 0..150 {
        let outcome = live.step().unwrap();
        reference.step().unwrap();
        if outcome == StepOutcome::Event && live.t_final() < live.t() && partly_scanned.is_none() {
            partly_scanned = Some(live.clone());
        }
    }
    assert!(
        partly_scanned.is_some(),
        "no apex inside a step in the first steps"
    );
    // Between steps: the checkpoint the world takes.
    while live.t_final() < live.t() {
        live.step().unwrap();
        reference.step().unwrap();
    }
    let mut cp = live.clone();
    let mut cp2 = make();
    cp2.clone_from(&live);
    let expected = finish(&mut reference);
    assert!(expected.2.len() >= 5, "{} hops", expected.2.len());
    // The live solver goes on (to the end), then is restored and goes on again.
    assert_eq!(finish(&mut live), expected);
    let before = ALLOCATIONS.load(Relaxed);
    live.clone_from(&cp);
    let allocated = ALLOCATIONS.load(Relaxed) - before;
    assert_eq!(allocated, 0, "restoring a checkpoint allocated");
    assert_eq!(finish(&mut live), expected);
    assert_eq!(finish(&mut cp), expected);
    assert_eq!(finish(&mut cp2), expected);
    let mut p = partly_scanned.unwrap();
    let (mut q, mut r) = (p.clone(), make());
    r.clone_from(&p);
    let from_scan = finish(&mut p);
    assert_eq!(from_scan.0, expected.0);
    assert_eq!(from_scan.1, expected.1);
    assert_eq!(from_scan.2, expected.2);
    assert_eq!(finish(&mut q), from_scan);
    assert_eq!(finish(&mut r), from_scan);
}
