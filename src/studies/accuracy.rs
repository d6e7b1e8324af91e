//! `saltation accuracy`: the speed/accuracy trade, measured (work–precision).
//!
//! For every integrator over its settings (RK4 and Verlet over dt, Dopri5 over rtol 1e-3..1e-12):
//! (a) the canonical "hop" problem: errors of the landing time, landing x and apex;
//! (b) a scene statistic: mean SH/D and SV/u* over ~500 hops of one grain (run C-3, one random
//!     stream), with the sampling error of those means beside the integration error;
//! (c) the paper's 30-grain scene: mean SH/D over all its hops, and how soon collision
//!     sequences computed at different tolerances part ways (chaotic divergence).
//! The reference is Dopri5 at rtol 1e-13, checked against rtol 1e-12 (and, for the hop
//! problem, against an independent SciPy solution).

use std::path::{Path, PathBuf};
use std::time::Instant;

use plotters::prelude::*;
use serde::Serialize;

use crate::analysis::figures::FigureError;
use crate::integrators::Method;
use crate::io::{to_csv, write_atomic, write_json_atomic, OutputError};
use crate::scene::{IntegratorSection, Scene, SceneFile};
use crate::sim::{simulate_scene, SimError};
use crate::studies::canonical::{self, Problem};

/// SciPy 1.17.1 DOP853 at rtol 1e-13 (`tools/reference_ref2002.py`): hop landing time (s).
pub const SCIPY_HOP_EVENT_TIME: f64 = 0.4555812097629946;
/// Same: apex height of the centre (m).
pub const SCIPY_HOP_APEX_Z: f64 = 0.01386429949882281;

/// Two collisions more than this apart in time (s) are different events. Contact times carry
/// the error of each method's dense output, which grows with the step size (at loose
/// tolerances up to about 1e-7 s, docs/model.md §5.2), so equal events at different tolerances
/// differ by that much; 0.1 ms is far above it and far below a hop.
const DEPART_DT: f64 = 1e-4;

/// Why `accuracy` failed.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum AccuracyError {
    /// A solve of the canonical hop problem failed.
    #[error(transparent)]
    Bench(#[from] canonical::BenchError),
    /// A scene simulation failed.
    #[error(transparent)]
    Sim(#[from] SimError),
    /// Writing failed.
    #[error(transparent)]
    Output(#[from] OutputError),
    /// Drawing `work_precision.png` failed.
    #[error(transparent)]
    Figure(#[from] FigureError),
}

/// One measured point.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Row {
    /// `hop`, `scene` or `multi`.
    pub case: &'static str,
    /// `rk4`, `dopri5`, `verlet`.
    pub integrator: &'static str,
    /// dt (s) or rtol.
    pub setting: f64,
    /// Relative error of the main quantity: landing time (hop), mean SH/D (scene, multi).
    pub error: f64,
    /// Relative error of the second quantity: landing x (hop), mean SV/u* (scene, multi).
    pub error_2: f64,
    /// Relative error of the apex (hop); NaN otherwise.
    pub error_3: f64,
    /// RHS evaluations per solve (hop) or per hop (scene, multi).
    pub rhs_evals: f64,
    /// Wall time per solve (hop) or per hop (scene, multi), seconds.
    pub seconds: f64,
}

fn settings() -> Vec<Method> {
    let mut v = Vec::new();
    for dt in [2e-3, 1e-3, 5e-4, 2e-4, 1e-4, 5e-5] {
        v.push(Method::Rk4 { dt });
        v.push(Method::Verlet { dt, newton: false });
    }
    for k in 3..=12 {
        let rtol = 10f64.powi(-k);
        let atol = rtol * crate::integrators::ATOL_PER_RTOL;
        v.push(Method::Dopri5 { rtol, atol });
        v.push(Method::Dop853 { rtol, atol });
        // Order 4: its tightest settings cost tens of thousands of steps and add nothing.
        if k <= 10 {
            v.push(Method::Rodas { rtol, atol });
        }
        v.push(Method::Auto { rtol, atol });
    }
    v
}

fn setting_of(m: &Method) -> f64 {
    m.fixed_step()
        .or(m.tolerances().map(|(rtol, _)| rtol))
        .expect("a method has a step or tolerances")
}

/// `base` with the integrator `m` (its whole `[integrator]` section replaced) and `duration`.
fn scene_with(base: &SceneFile, m: &Method, duration: f64) -> Scene {
    let integrator = IntegratorSection::from_method(m);
    base.clone()
        .with_integrator(integrator)
        .with_duration(duration)
        .validate()
        .expect("valid accuracy scene")
}

/// Mean SH/D, mean SV/u*, standard deviation of SH/D, counted hops, RHS evals, seconds.
fn scene_stats(scene: &Scene) -> Result<(f64, f64, f64, usize, u64, f64), AccuracyError> {
    let t = Instant::now();
    let out = simulate_scene(scene)?;
    let secs = t.elapsed().as_secs_f64();
    let (sh, sv) = out.run.counted_sh_sv(scene.flow.shear_velocity);
    let s = crate::analysis::Summary::of(&sh);
    Ok((
        s.mean,
        crate::analysis::Summary::of(&sv).mean,
        s.std,
        sh.len(),
        out.run.counters().rhs_evals,
        secs,
    ))
}

/// The whole study, returned and written into `out`.
#[derive(Debug, Clone, Serialize)]
pub struct Study {
    /// All measured points.
    pub rows: Vec<Row>,
    /// Reference check: relative differences between rtol 1e-12 and 1e-13 (hop: landing
    /// time; scene: mean SH/D) and between our 1e-13 landing time and SciPy's.
    pub reference_check: serde_json::Value,
    /// Relative sampling error of mean SH/D over the scene's counted hops.
    pub sampling_error: f64,
    /// Coefficient of variation of SH/D per hop (sampling error × √n).
    pub sh_cv: f64,
    /// Counted hops of the scene runs.
    pub scene_hops: usize,
    /// The loosest Dopri5 rtol whose integration error on mean SH/D is below the sampling
    /// error: tighter tolerances buy nothing for this many hops.
    pub crossover_rtol: Option<f64>,
    /// Multi-grain divergence: for each Dopri5 rtol, the time of the first collision that is
    /// not the reference's (another pair, or more than 0.1 ms off), `null` if none.
    pub multi_divergence: Vec<(f64, Option<f64>)>,
}

/// Runs the study. `quick` uses fewer settings and shorter runs (for the tests).
pub fn study(out_dir: &Path, quick: bool) -> Result<Study, AccuracyError> {
    std::fs::create_dir_all(out_dir).map_err(|source| OutputError::Io {
        path: out_dir.to_path_buf(),
        source,
    })?;
    let mut rows = Vec::new();
    let all = settings();
    let sweep: Vec<Method> = if quick {
        all.into_iter()
            .filter(|m| {
                m.tolerances().is_some_and(|(rtol, _)| rtol >= 1e-8)
                    || matches!(m, Method::Rk4 { dt } if *dt >= 5e-4)
            })
            .collect()
    } else {
        all
    };
    // (a) The hop problem.
    let r13 = canonical::solve(
        Problem::Hop,
        Method::Dopri5 {
            rtol: 1e-13,
            atol: 1e-16,
        },
    )?;
    let r12 = canonical::solve(
        Problem::Hop,
        Method::Dopri5 {
            rtol: 1e-12,
            atol: 1e-15,
        },
    )?;
    let (te, xe, ae) = (
        r13.event_time.unwrap_or(f64::NAN),
        r13.state[0],
        r13.apex_z.unwrap_or(f64::NAN),
    );
    let rel = |a: f64, b: f64| ((a - b) / b).abs();
    for m in &sweep {
        let repeat = if m.is_adaptive() { 200 } else { 3 };
        let o = canonical::solve_timed(Problem::Hop, *m, if quick { 1 } else { repeat })?;
        rows.push(Row {
            case: "hop",
            integrator: m.name(),
            setting: setting_of(m),
            error: rel(o.event_time.unwrap_or(f64::NAN), te),
            error_2: rel(o.state[0], xe),
            error_3: rel(o.apex_z.unwrap_or(f64::NAN), ae),
            rhs_evals: o.rhs_evals as f64,
            seconds: o.seconds_per_solve.unwrap_or(f64::NAN),
        });
    }
    // (b) One grain, ~500 hops.
    let duration = if quick { 40.0 } else { 235.0 };
    let base = SceneFile::template().with_duration(235.0);
    let reference = scene_stats(&scene_with(
        &base,
        &Method::Dopri5 {
            rtol: 1e-13,
            atol: 1e-16,
        },
        duration,
    ))?;
    let check12 = scene_stats(&scene_with(
        &base,
        &Method::Dopri5 {
            rtol: 1e-12,
            atol: 1e-15,
        },
        duration,
    ))?;
    let (sh_ref, sv_ref, sd, n_counted, _, _) = reference;
    // The standard error of the mean SH over the counted hops (the sample the mean is over).
    let sampling = sd / (n_counted.max(1) as f64).sqrt() / sh_ref;
    for m in &sweep {
        let (sh, sv, _, hops, rhs, secs) = scene_stats(&scene_with(&base, m, duration))?;
        rows.push(Row {
            case: "scene",
            integrator: m.name(),
            setting: setting_of(m),
            error: rel(sh, sh_ref),
            error_2: rel(sv, sv_ref),
            error_3: f64::NAN,
            rhs_evals: rhs as f64 / hops as f64,
            seconds: secs / hops as f64,
        });
    }
    let crossover_rtol = rows
        .iter()
        .filter(|r| r.case == "scene" && r.integrator == "dopri5" && r.error <= sampling)
        .map(|r| r.setting)
        .fold(None, |acc: Option<f64>, s| {
            Some(acc.map_or(s, |a| a.max(s)))
        });
    // (c) The 30-grain paper scene.
    // β capped at 1: this measures integration accuracy, and an uncapped draw can fling a grain
    // out of the water in one run and not in another (see `reproduce`).
    let mut multi_base =
        SceneFile::parse(crate::studies::reproduce::PAPER_SCENE).expect("the paper scene is valid");
    multi_base.collision.beta_max = Some(1.0);
    let multi_duration = if quick { 2.0 } else { 10.0 };
    let multi_ref_scene = scene_with(
        &multi_base,
        &Method::Dopri5 {
            rtol: 1e-13,
            atol: 1e-16,
        },
        multi_duration,
    );
    let multi_ref = simulate_scene(&multi_ref_scene)?;
    let mean_sh = |o: &crate::sim::WorldOutput| {
        let (v, _) = o.run.counted_sh_sv(1.0);
        v.iter().sum::<f64>() / v.len().max(1) as f64
    };
    let ref_sh = mean_sh(&multi_ref);
    let mut multi_divergence = Vec::new();
    for k in if quick { 3..=6 } else { 3..=12 } {
        let rtol = 10f64.powi(-k);
        let m = Method::Dopri5 {
            rtol,
            atol: rtol * 1e-3,
        };
        let s = scene_with(&multi_base, &m, multi_duration);
        let t = Instant::now();
        let o = simulate_scene(&s)?;
        let secs = t.elapsed().as_secs_f64();
        let hops = o.run.counters().hops.max(1) as f64;
        // The first collision of either run without a partner in the other (same pair within
        // DEPART_DT): near-simultaneous contacts may be listed in either order.
        let unmatched = |xs: &[crate::sim::CollisionRecord], ys: &[crate::sim::CollisionRecord]| {
            xs.iter()
                .find(|x| {
                    !ys.iter()
                        .any(|y| y.a == x.a && y.b == x.b && (y.t - x.t).abs() <= DEPART_DT)
                })
                .map(|x| x.t)
        };
        let diverge = match (
            unmatched(&multi_ref.collisions, &o.collisions),
            unmatched(&o.collisions, &multi_ref.collisions),
        ) {
            (Some(a), Some(b)) => Some(a.min(b)),
            (a, b) => a.or(b),
        };
        multi_divergence.push((rtol, diverge));
        rows.push(Row {
            case: "multi",
            integrator: "dopri5",
            setting: rtol,
            error: rel(mean_sh(&o), ref_sh),
            error_2: f64::NAN,
            error_3: f64::NAN,
            rhs_evals: o.run.counters().rhs_evals as f64 / hops,
            seconds: secs / hops,
        });
    }
    let study = Study {
        reference_check: serde_json::json!({
            "hop_event_time_rtol12_vs_13": rel(r12.event_time.unwrap_or(f64::NAN), te),
            "hop_event_time_vs_scipy_dop853": rel(te, SCIPY_HOP_EVENT_TIME),
            "hop_apex_vs_scipy_dop853": rel(ae, SCIPY_HOP_APEX_Z),
            "scene_mean_sh_rtol12_vs_13": rel(check12.0, sh_ref),
        }),
        sampling_error: sampling,
        sh_cv: sd / sh_ref,
        scene_hops: n_counted,
        crossover_rtol,
        multi_divergence,
        rows,
    };
    write(out_dir, &study)?;
    Ok(study)
}

fn write(dir: &Path, s: &Study) -> Result<(), AccuracyError> {
    let p = dir.join("work_precision.csv");
    write_atomic(&p, &to_csv(&p, s.rows.iter())?)?;
    write_atomic(&dir.join("accuracy.md"), markdown(s).as_bytes())?;
    write_json_atomic(&dir.join("accuracy.json"), s)?;
    figure(&dir.join("work_precision.png"), s)
}

/// Two wall times within this relative difference are a tie: above the run-to-run noise of a
/// timing on the shared 2-core machine (rounds of the same run differed by −9.7 % to +12.3 %
/// in the `step_controller` example of 13 Dec 2026, −4.1 % to +3.3 % on 14 Dec;
/// `figures/studies/step_controller.md`).
pub const TIME_NOISE: f64 = 0.15;

/// The cheapest setting whose scene error on mean SH/D is at most `target`, with its cost.
fn cheapest(s: &Study, target: f64) -> Option<&Row> {
    cheapest_of(
        s.rows
            .iter()
            .filter(|r| r.case == "scene" && r.error <= target),
    )
}

/// The cheapest of `rows`: among those whose time is within [`TIME_NOISE`] of the fastest
/// (a tie in time), the one with the fewest RHS evaluations (deterministic work, where the
/// time is not), then the faster.
fn cheapest_of<'a>(rows: impl Iterator<Item = &'a Row> + Clone) -> Option<&'a Row> {
    let fastest = rows.clone().map(|r| r.seconds).min_by(f64::total_cmp)?;
    rows.filter(|r| r.seconds <= fastest * (1.0 + TIME_NOISE))
        .min_by(|a, b| {
            a.rhs_evals
                .total_cmp(&b.rhs_evals)
                .then(a.seconds.total_cmp(&b.seconds))
        })
}

/// The cheapest `(setting, number of hops)` for a total error `target` on mean SH/D, with
/// integration and sampling errors added in quadrature: `n = cv² / (target² − e_int²)`. As
/// [`cheapest_of`]: among the pairs whose cost `n × seconds` is within [`TIME_NOISE`] of the
/// cheapest (a tie in time), the one with the fewest RHS evaluations in all (`n × rhs_evals`),
/// then the cheaper. (Until trial 10 the raw cost alone: `auto` and `dopri5`, identical on
/// this scene, were named at random.)
fn cheapest_pair(s: &Study, target: f64) -> Option<(&Row, f64, f64)> {
    let pairs: Vec<(&Row, f64, f64)> = s
        .rows
        .iter()
        .filter(|r| r.case == "scene" && r.error < target)
        .map(|r| {
            let n = (s.sh_cv * s.sh_cv / (target * target - r.error * r.error))
                .ceil()
                .max(1.0);
            (r, n, n * r.seconds)
        })
        .collect();
    let fastest = pairs.iter().map(|p| p.2).min_by(f64::total_cmp)?;
    pairs
        .into_iter()
        .filter(|p| p.2 <= fastest * (1.0 + TIME_NOISE))
        .min_by(|a, b| {
            (a.1 * a.0.rhs_evals)
                .total_cmp(&(b.1 * b.0.rhs_evals))
                .then(a.2.total_cmp(&b.2))
        })
}

fn label(r: &Row) -> String {
    match r.integrator {
        "dopri5" | "dop853" | "rodas" | "auto" => {
            format!("{}, rtol {:.0e}", r.integrator, r.setting)
        }
        other => format!("{other}, dt {:.0e} s", r.setting),
    }
}

fn markdown(s: &Study) -> String {
    use std::fmt::Write;
    let mut m = String::new();
    let _ = writeln!(m, "# Speed against accuracy (`saltation accuracy`)\n");
    let _ = writeln!(
        m,
        "Reference: Dopri5 at rtol 1e-13. Its convergence check: {}.\n",
        s.reference_check
    );
    let _ = writeln!(
        m,
        "## Which setting for which error on mean SH (one grain, run C-3)\n"
    );
    let _ = writeln!(
        m,
        "Integration error alone, from the sweep (the same random stream, {} hops):\n",
        s.scene_hops
    );
    let _ = writeln!(m, "| target error on mean SH/D | use | its error | cost per hop | RHS evaluations per hop |\n|---|---|---|---|---|");
    for t in [1e-2, 1e-3, 1e-4] {
        match cheapest(s, t) {
            Some(r) => {
                let _ = writeln!(
                    m,
                    "| {:.2} % | {} | {:.1e} | {:.1} µs | {:.0} |",
                    t * 100.0,
                    label(r),
                    r.error,
                    r.seconds * 1e6,
                    r.rhs_evals
                );
            }
            None => {
                let _ = writeln!(m, "| {:.2} % | none of the settings | | | |", t * 100.0);
            }
        }
    }
    let _ = writeln!(
        m,
        "\nBut integration error is half of a statistic's error. The other half is sampling: the \
         mean SH/D of {} hops has a relative standard error of {:.2} % (coefficient of variation \
         {:.2} per hop). **Crossover:** Dopri5 at rtol {} already integrates below that; a \
         tighter tolerance buys nothing for this many hops.\n",
        s.scene_hops,
        s.sampling_error * 100.0,
        s.sh_cv,
        s.crossover_rtol
            .map_or("(none)".into(), |r| format!("{r:.0e}"))
    );
    let _ = writeln!(m, "The cheapest (setting, number of hops) for a *total* error, with the two added in quadrature:\n");
    let _ = writeln!(
        m,
        "| total error on mean SH/D | setting | hops | cost |\n|---|---|---|---|"
    );
    for t in [1e-2, 1e-3, 1e-4] {
        if let Some((r, n, c)) = cheapest_pair(s, t) {
            let _ = writeln!(
                m,
                "| {:.2} % | {} | {:.0} | {:.3} s of one core |",
                t * 100.0,
                label(r),
                n,
                c
            );
        }
    }
    let _ = writeln!(m, "\n## The 30-grain paper scene (β capped at 1)\n");
    let _ = writeln!(m, "| rtol | error on mean SH/D | first collision not in the reference (other pair, or > 0.1 ms off) |\n|---|---|---|");
    for (r, dv) in &s.multi_divergence {
        let e = s
            .rows
            .iter()
            .find(|x| x.case == "multi" && x.setting == *r)
            .map_or(f64::NAN, |x| x.error);
        let _ = writeln!(
            m,
            "| {r:.0e} | {e:.1e} | {} |",
            dv.map_or("never (identical sequence)".into(), |t| format!(
                "t = {t:.3} s"
            ))
        );
    }
    // The loosest rtol from which every tighter one keeps the reference's whole sequence.
    let mut by_rtol: Vec<(f64, Option<f64>)> = s.multi_divergence.clone();
    by_rtol.sort_by(|a, b| b.0.total_cmp(&a.0));
    let converged_from = by_rtol
        .iter()
        .enumerate()
        .find(|(i, _)| by_rtol[*i..].iter().all(|(_, d)| d.is_none()))
        .map(|(_, (r, _))| *r);
    let _ = writeln!(
        m,
        "\nGrain–grain collisions amplify differences: a contact time shifted by the integration \
         error can change which grains meet next, and the random draws of each pair event then \
         go to other pairs. Beyond the departure time the runs are different realisations of \
         the same process, and their mean SH/D differs by about the sampling error. {}\n",
        match converged_from {
            Some(r) => format!(
                "Here the departure comes later as the tolerance falls, and from rtol {r:.0e} on \
                 the whole sequence is the reference's: a many-grain run converges, and a \
                 tighter tolerance buys its accuracy at the cost per hop above."
            ),
            None => "No tolerance here keeps the reference's whole sequence: for many grains, buy \
                     accuracy with more grains and longer runs, not with tighter tolerances."
                .to_string(),
        }
    );
    let _ = writeln!(
        m,
        "All points: `work_precision.csv`; figure: `work_precision.png`."
    );
    m
}

fn figure(path: &Path, s: &Study) -> Result<(), AccuracyError> {
    let tmp: PathBuf =
        path.with_file_name(format!(".work_precision.tmp{}.png", std::process::id()));
    crate::analysis::figures::ensure_font();
    let draw = |e| FigureError::draw(path, e);
    {
        let root = BitMapBackend::new(&tmp, (1600, 760)).into_drawing_area();
        root.fill(&WHITE).map_err(draw)?;
        let panels = root.split_evenly((1, 2));
        for (pi, (case, x_desc, y_desc)) in [
            (
                "hop",
                "RHS evaluations per solve",
                "relative error of the landing time",
            ),
            (
                "scene",
                "RHS evaluations per hop",
                "relative error of mean SH/D",
            ),
        ]
        .iter()
        .enumerate()
        {
            let pts: Vec<&Row> = s
                .rows
                .iter()
                .filter(|r| r.case == *case && r.error > 0.0 && r.error.is_finite())
                .collect();
            let (x0, x1) = pts.iter().fold((f64::INFINITY, 0.0f64), |(a, b), r| {
                (a.min(r.rhs_evals), b.max(r.rhs_evals))
            });
            let (y0, y1) = pts.iter().fold((f64::INFINITY, 0.0f64), |(a, b), r| {
                (a.min(r.error), b.max(r.error))
            });
            let (y0, y1) = if *case == "scene" {
                (y0.min(s.sampling_error), y1.max(s.sampling_error))
            } else {
                (y0, y1)
            };
            let mut chart = ChartBuilder::on(&panels[pi])
                .caption(
                    if *case == "hop" {
                        "(a) canonical hop problem"
                    } else {
                        "(b) mean SH/D over one grain's hops"
                    },
                    ("sans-serif", 26),
                )
                .margin(15)
                .x_label_area_size(55)
                .y_label_area_size(80)
                .build_cartesian_2d(
                    (x0 / 1.5..x1 * 1.5).log_scale(),
                    (y0 / 3.0..y1 * 3.0).log_scale(),
                )
                .map_err(draw)?;
            chart
                .configure_mesh()
                .x_desc(*x_desc)
                .y_desc(*y_desc)
                .y_label_formatter(&|v| format!("{v:.0e}"))
                .x_label_formatter(&|v| format!("{v:.0}"))
                .label_style(("sans-serif", 18))
                .axis_desc_style(("sans-serif", 20))
                .draw()
                .map_err(draw)?;
            for (k, integ) in ["rk4", "verlet", "dopri5", "dop853", "rodas", "auto"]
                .iter()
                .enumerate()
            {
                let c = [
                    RGBColor(0, 114, 178),
                    RGBColor(213, 94, 0),
                    RGBColor(0, 158, 115),
                    RGBColor(204, 121, 167),
                    RGBColor(86, 180, 233),
                    RGBColor(230, 159, 0),
                ][k];
                let mut line: Vec<(f64, f64)> = pts
                    .iter()
                    .filter(|r| r.integrator == *integ)
                    .map(|r| (r.rhs_evals, r.error))
                    .collect();
                line.sort_by(|a, b| a.0.total_cmp(&b.0));
                chart
                    .draw_series(LineSeries::new(line.clone(), c.stroke_width(2)))
                    .map_err(draw)?
                    .label(*integ)
                    .legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 30, y)], c.stroke_width(2))
                    });
                chart
                    .draw_series(line.iter().map(|p| Circle::new(*p, 4, c.filled())))
                    .map_err(draw)?;
            }
            if *case == "scene" {
                let se = s.sampling_error;
                chart
                    .draw_series(DashedLineSeries::new(
                        vec![(x0 / 1.5, se), (x1 * 1.5, se)],
                        10,
                        6,
                        BLACK.stroke_width(2),
                    ))
                    .map_err(draw)?
                    .label(format!("sampling error of the mean, {} hops", s.scene_hops))
                    .legend(|(x, y)| {
                        PathElement::new(vec![(x, y), (x + 30, y)], BLACK.stroke_width(2))
                    });
            }
            crate::analysis::figures::legend(&mut chart, 18, SeriesLabelPosition::UpperRight)
                .map_err(draw)?;
        }
        root.present().map_err(draw)?;
    }
    std::fs::rename(&tmp, path).map_err(|source| OutputError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(integrator: &'static str, setting: f64, rhs_evals: f64, seconds: f64) -> Row {
        Row {
            case: "scene",
            integrator,
            setting,
            error: 1e-4,
            error_2: 1e-4,
            error_3: 0.0,
            rhs_evals,
            seconds,
        }
    }

    /// A time tie (within [`TIME_NOISE`]) goes to the fewer RHS evaluations; a setting
    /// slower by more than the noise loses whatever its work; no candidate, no choice.
    #[test]
    fn cheapest_breaks_time_ties_by_rhs_count() {
        let a = row("dopri5", 1e-4, 84.0, 15.9e-6);
        let b = row("dop853", 1e-4, 70.0, 17.0e-6); // +6.9 %: a tie, fewer RHS
        let c = row("rodas", 1e-4, 40.0, 20.0e-6); // +26 %: slower than the noise
        let rows = [a.clone(), b.clone(), c];
        assert_eq!(cheapest_of(rows.iter()), Some(&b));
        let d = row("auto", 1e-4, 84.0, 15.0e-6); // equal RHS: the faster wins
        let rows = [a.clone(), d.clone()];
        assert_eq!(cheapest_of(rows.iter()), Some(&d));
        let rows = [a.clone(), row("dop853", 1e-4, 70.0, 15.9e-6 * 1.2)];
        assert_eq!(cheapest_of(rows.iter()), Some(&a));
        assert_eq!(cheapest_of([].iter()), None);
    }
}
