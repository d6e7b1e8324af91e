//! One grain of the many-grain world: its live solver, the checkpoints a collision rolls back
//! to, the step-end record its contacts are searched on, and its pending output.

use super::grain::{GrainSystem, HopRecord};
use super::records::TrajectorySample;
use crate::collision::broad::SweptBox;
use crate::collision::narrow::Track;
use crate::integrators::{
    hermite, hermite_derivative, IntegrationError, Integrator, ResetAction, Solver, StepOutcome,
};

#[derive(Debug, Clone, Copy)]
pub(super) struct RecPoint {
    pub(super) t: f64,
    pub(super) y: [f64; 4],
}

pub(super) struct Slot<I: Integrator<GrainSystem>> {
    pub(super) live: Solver<GrainSystem, I>,
    /// State at or before the current window's start: where a collision rolls back to.
    pub(super) cp_now: Solver<GrainSystem, I>,
    /// Taken before the step that crosses the current window's end: the next `cp_now`.
    pub(super) cp_next: Solver<GrainSystem, I>,
    /// Step-end states from `cp_now`'s time on.
    pub(super) record: Vec<RecPoint>,
    pub(super) t_release: f64,
    pub(super) t_end: f64,
    pub(super) diameter: f64,
    pub(super) mass: f64,
    pub(super) hops: Vec<HopRecord>,
    /// Grain index (for trajectory samples).
    pub(super) id: usize,
    /// `Some(dt_out)` when the scene asks for trajectories.
    pub(super) dt_out: Option<f64>,
    /// Committed trajectory samples (final).
    pub(super) trajectory: Vec<TrajectorySample>,
    /// Samples taken since the last commit, from the integrator's dense output as the grain
    /// steps; a rollback drops those after the checkpoint. Sample indices
    /// `committed_samples .. committed_samples + pending.len()`.
    pub(super) pending: Vec<TrajectorySample>,
    pub(super) committed_samples: u64,
    pub(super) finished_at: Option<f64>,
}

impl<I: Integrator<GrainSystem> + Clone> Slot<I> {
    pub(super) fn y(&self) -> [f64; 4] {
        let y = self.live.y();
        [y[0], y[1], y[2], y[3]]
    }

    pub(super) fn push_record(&mut self) {
        let (t, y) = (self.live.t(), self.y());
        match self.record.last() {
            Some(last) if last.t >= t => {}
            _ => self.record.push(RecPoint { t, y }),
        }
    }

    /// Records an event at `t` (before and after the reset), dropping any tentative record
    /// beyond it (an observed event earlier in the step had recorded the step end).
    pub(super) fn push_event(&mut self, t: f64, before: &[f64], after: &[f64]) {
        while self.record.last().is_some_and(|p| p.t > t) {
            self.record.pop();
        }
        let b = [before[0], before[1], before[2], before[3]];
        let a = [after[0], after[1], after[2], after[3]];
        self.record.push(RecPoint { t, y: b });
        self.record.push(RecPoint { t, y: a });
    }

    /// Trajectory samples `t_release + k·dt_out` that the last step (or its part up to an
    /// event) covers, from the integrator's continuous output, as a lone grain's run takes
    /// them.
    pub(super) fn sample_step(&mut self) {
        let Some(dt) = self.dt_out else {
            return;
        };
        let mut buf = [0.0; 4];
        loop {
            let k = self.committed_samples + self.pending.len() as u64;
            let ts = self.t_release + k as f64 * dt;
            if ts > self.live.t_final() {
                break;
            }
            self.live.interpolate(ts.max(self.live.t_prev()), &mut buf);
            self.pending.push(TrajectorySample {
                particle: self.id,
                t: ts,
                x: buf[0],
                z: buf[1],
                u: buf[2],
                w: buf[3],
            });
        }
    }

    /// Steps until the grain's trajectory is final past `target` (or it ended), recording as
    /// it goes; saves `cp_next` before the step that crosses `target`.
    ///
    /// "Final" is [`Solver::t_final`], not the step end: after an observed event (the apex)
    /// the rest of its step is still to be scanned, and a bed impact found there cuts the
    /// step back. Stopping at the step end once dropped that rest when a collision restarted
    /// the grain at `target`: events in it were lost, and so were its trajectory samples.
    pub(super) fn advance(&mut self, target: f64) -> Result<(), IntegrationError> {
        while self.finished_at.is_none() && self.live.t_final() < target {
            let scanned = self.live.t_final() == self.live.t();
            if scanned && self.live.t() + self.live.method().next_step_size() >= target {
                self.cp_next.clone_from(&self.live);
            }
            let outcome = self.live.step()?;
            self.sample_step();
            match outcome {
                StepOutcome::Advanced => self.push_record(),
                StepOutcome::Event => {
                    let ev = self.live.last_event();
                    if ev.action == Some(ResetAction::Restart) {
                        let (t, b, a) = (ev.t, four(&ev.y_before), four(&ev.y_after));
                        self.push_event(t, &b, &a);
                    } else {
                        self.push_record();
                    }
                }
                StepOutcome::Stopped => {
                    let ev = self.live.last_event();
                    let (t, b, a) = (ev.t, four(&ev.y_before), four(&ev.y_after));
                    self.push_event(t, &b, &a);
                    self.finished_at = Some(self.live.t());
                }
                StepOutcome::ReachedEnd => {
                    self.push_record();
                    if self.live.t() >= self.t_end {
                        self.finished_at = Some(self.t_end);
                    } else {
                        break;
                    }
                }
            }
        }
        Ok(())
    }

    /// Position and velocity at `t` from the record (cubic Hermite of position; velocity its
    /// derivative). `t` must lie within the record.
    pub(super) fn state_at(&self, t: f64) -> ([f64; 2], [f64; 2]) {
        let r = &self.record;
        // The segment [i, i+1] with r[i].t ≤ t ≤ r[i+1].t and r[i].t < r[i+1].t.
        let mut i = r.partition_point(|p| p.t <= t).saturating_sub(1);
        while i + 1 < r.len() && r[i + 1].t <= r[i].t {
            i += 1;
        }
        if i + 1 >= r.len() {
            let p = r[r.len() - 1].y;
            return ([p[0], p[1]], [p[2], p[3]]);
        }
        let (a, b) = (&r[i], &r[i + 1]);
        // Position is the cubic Hermite of the end positions with the end velocities as its
        // slopes; velocity is its derivative.
        let ends = [&a.y[0..2], &a.y[2..4], &b.y[0..2], &b.y[2..4]];
        let t = t.clamp(a.t, b.t);
        let mut p = [0.0; 2];
        let mut v = [0.0; 2];
        hermite(a.t, b.t - a.t, ends, t, &mut p);
        hermite_derivative(a.t, b.t - a.t, ends, t, &mut v);
        (p, v)
    }

    /// The part of `[lo, hi]` the grain is alive in.
    pub(super) fn alive(&self, lo: f64, hi: f64) -> Option<(f64, f64)> {
        let start = self.record.first()?.t.max(self.t_release).max(lo);
        let end = self
            .finished_at
            .unwrap_or(f64::INFINITY)
            .min(self.t_end)
            .min(hi);
        let end = end.min(self.record.last()?.t);
        (start < end).then_some((start, end))
    }

    pub(super) fn swept_box(&self, id: usize, lo: f64, hi: f64, margin: f64) -> Option<SweptBox> {
        let (a, b) = self.alive(lo, hi)?;
        let mut bx = SweptBox {
            id,
            x_min: f64::INFINITY,
            x_max: f64::NEG_INFINITY,
            z_min: f64::INFINITY,
            z_max: f64::NEG_INFINITY,
        };
        let mut add = |p: [f64; 2]| {
            bx.x_min = bx.x_min.min(p[0]);
            bx.x_max = bx.x_max.max(p[0]);
            bx.z_min = bx.z_min.min(p[1]);
            bx.z_max = bx.z_max.max(p[1]);
        };
        add(self.state_at(a).0);
        add(self.state_at(b).0);
        for p in self.record.iter().filter(|p| p.t > a && p.t < b) {
            add([p.y[0], p.y[1]]);
        }
        let m = 0.5 * self.diameter + margin;
        bx.x_min -= m;
        bx.x_max += m;
        bx.z_min -= m;
        bx.z_max += m;
        Some(bx)
    }
}

pub(super) fn four(y: &[f64]) -> [f64; 4] {
    [y[0], y[1], y[2], y[3]]
}

impl<I: Integrator<GrainSystem> + Clone> Track for Slot<I> {
    fn state_at(&self, t: f64) -> ([f64; 2], [f64; 2]) {
        Slot::state_at(self, t)
    }
    fn breakpoints(&self, t0: f64, t1: f64, out: &mut Vec<f64>) {
        out.extend(
            self.record
                .iter()
                .map(|p| p.t)
                .filter(|&t| t > t0 && t < t1),
        );
    }
}
