//! Narrow phase: when, within a window, two grains first touch (Eq. 11: the gap
//! `|p_A − p_B| − (D_A + D_B)/2` goes from positive to zero), located on their trajectories.
//!
//! A trajectory is anything that gives position and velocity at a time and the times where
//! its pieces join ([`Track`]); the simulation's many-grain world passes its grains' records of
//! their integrators' own continuous output, step by step.

use super::pair::gap;
use crate::integrators::roots::anderson_bjorck;

/// A grain's path over a time interval, as the narrow phase reads it.
pub trait Track {
    /// Position `[x, z]` (m) and velocity `[u, w]` (m/s) at `t`.
    fn state_at(&self, t: f64) -> ([f64; 2], [f64; 2]);
    /// Appends the times strictly inside `(t0, t1)` where the path's pieces join (in
    /// increasing order).
    fn breakpoints(&self, t0: f64, t1: f64, out: &mut Vec<f64>);
}

/// The earliest time in `[t0, t1]` at which the gap of grains `a` (diameter `da`) and `b`
/// (`db`) goes from positive to zero, or `None`. `excluded`: the pair has just collided and
/// counts only once its gap has been positive again (it must separate first); with `hard`
/// (the geometric response: hard spheres, no overlap), an excluded pair still in contact
/// that turns to closing collides again ([`IN_CONTACT`]). `pts` is scratch space (reused
/// between calls).
///
/// The interval is cut at both tracks' breakpoints, and each piece into sub-intervals over
/// which the pair moves at most a quarter of the smaller diameter relative to each other; in
/// each the gap is sampled at its end and at the linearised closest approach, and the first positive-to-non-positive change
/// is located with the crate's root finder ([`anderson_bjorck`]) to `1e-13 (|t| + 1)` s; the
/// time returned is the bracket's contact side.
#[allow(clippy::too_many_arguments)]
pub fn earliest_contact(
    a: &impl Track,
    b: &impl Track,
    da: f64,
    db: f64,
    t0: f64,
    t1: f64,
    excluded: bool,
    hard: bool,
    pts: &mut Vec<f64>,
) -> Option<f64> {
    if t0 >= t1 {
        return None;
    }
    let gap_at = |t: f64| {
        let (pa, _) = a.state_at(t);
        let (pb, _) = b.state_at(t);
        gap(pa, pb, da, db)
    };
    // The time in `[lo, hi]` at which the gap falls below `below` (`glo`, `ghi`: the gap
    // minus `below` at the ends, > 0 and ≤ 0), the side past it: with `below = 0`, the
    // contact (`g − 0.0` is `g`, bit for bit).
    let gap_falls = |lo: f64, hi: f64, glo: f64, ghi: f64, below: f64| {
        let tol = 1e-13 * (hi.abs() + 1.0);
        anderson_bjorck(
            |t| gap_at(t) - below,
            lo,
            hi,
            glo,
            ghi,
            1.0,
            tol,
            MAX_ITERATIONS,
        )
        .1
    };
    // Both tracks' states at the times the scan reads, each time read once: the scan reads
    // the same time up to three times (a piece's ends for its speed bound, a sub-interval's
    // end for its gap and as the next one's start). `state_at` is a pure function of `t`,
    // so the values are the same bits as reading again.
    let mut memo = Memo::default();
    let mut states = |t: f64, pin: bool| memo.get(a, b, t, pin);
    // Breakpoints: both tracks' joins inside, plus the ends; between them also the
    // linearised closest approach.
    pts.clear();
    pts.push(t0);
    a.breakpoints(t0, t1, pts);
    b.breakpoints(t0, t1, pts);
    pts.push(t1);
    pts.sort_by(f64::total_cmp);
    pts.dedup();
    let mut separated = !excluded;
    let mut prev_t = pts[0];
    let mut prev_g = {
        let (pa, _, pb, _) = states(prev_t, false);
        gap(pa, pb, da, db)
    };
    // The rate at which the centres part, `Δp·Δv` (positive: separating), at a time.
    let parting = |st: PairState| {
        let (pa, va, pb, vb) = st;
        (pb[0] - pa[0]) * (vb[0] - va[0]) + (pb[1] - pa[1]) * (vb[1] - va[1])
    };
    let mut prev_c = parting(states(prev_t, false));
    // With `hard`: an excluded pair still in contact (overlapping by less than `IN_CONTACT` of
    // the smaller diameter; a collision leaves it at about `TOUCH`) when it turned from
    // parting to closing collides again once it has closed by a further `TOUCH`
    // (`closing_below`: the gap it must fall below), the approach then under way (trial 12:
    // an inelastic response leaves light grains parting at picometres per second, a gap no
    // sample resolves, and they passed through each other). Already so at the start: a
    // response that left the pair at rest relative to each other, or parting at a rate that
    // rounds to zero or below.
    let touch = TOUCH * da.min(db);
    let in_contact = IN_CONTACT * da.min(db);
    let mut closing_below =
        (hard && excluded && prev_g <= 0.0 && prev_g >= -in_contact && prev_c <= 0.0)
            .then_some(prev_g - touch);
    if prev_g > 0.0 {
        separated = true;
    } else if !excluded {
        // Touching (or overlapping) at the start and not excluded: a grain whose velocity a
        // third grain has just changed (the exclusion ended, `World::resolve`). If the pair
        // approaches along its line of centres, it collides now; the sign of a gap of zero
        // read from two solvers' outputs is rounding, not a separation.
        let (pa, va, pb, vb) = states(t0, false);
        let closing = (pb[0] - pa[0]) * (vb[0] - va[0]) + (pb[1] - pa[1]) * (vb[1] - va[1]);
        if closing < 0.0 {
            return Some(t0);
        }
    }
    // No sub-interval lets the pair move more than a quarter of the smaller diameter relative
    // to each other (its relative speed bounded by 1.25 times the larger of its values at the
    // piece's ends): a contact cannot hide between two samples. The world once imposed this
    // bound on every grain through the window length; per pair, only pairs that may meet pay.
    let reach = 0.25 * da.min(db);
    let rel_speed = |va: [f64; 2], vb: [f64; 2]| (vb[0] - va[0]).hypot(vb[1] - va[1]);
    for k in 0..pts.len() - 1 {
        let (p0, p1) = (pts[k], pts[k + 1]);
        let (_, va0, _, vb0) = states(p0, false);
        let (_, va1, _, vb1) = states(p1, true);
        let v_rel = 1.25 * rel_speed(va0, vb0).max(rel_speed(va1, vb1));
        let n_sub = if v_rel > 0.0 {
            ((p1 - p0) * v_rel / reach).ceil().clamp(1.0, 1e6) as usize
        } else {
            1
        };
        for j in 0..n_sub {
            let at = |j: usize| {
                if j == n_sub {
                    p1
                } else {
                    p0 + (p1 - p0) * j as f64 / n_sub as f64
                }
            };
            let (s0, s1) = (at(j), at(j + 1));
            let (pa, va, pb, vb) = states(s0, false);
            let (dx, dz) = (pb[0] - pa[0], pb[1] - pa[1]);
            let (dvx, dvz) = (vb[0] - va[0], vb[1] - va[1]);
            let dv2 = dvx * dvx + dvz * dvz;
            let mut samples = [s1, s1];
            let mut n_samples = 1;
            if dv2 > 0.0 {
                let tau = -(dx * dvx + dz * dvz) / dv2;
                if tau > 0.0 && s0 + tau < s1 {
                    samples = [s0 + tau, s1];
                    n_samples = 2;
                }
            }
            for &s in &samples[..n_samples] {
                let g = {
                    let (pa, _, pb, _) = states(s, false);
                    gap(pa, pb, da, db)
                };
                if !separated {
                    let c = parting(states(s, false));
                    if g > 0.0 {
                        separated = true;
                    } else if prev_c > 0.0 && c <= 0.0 {
                        // An excluded pair that stopped parting between two samples: the gap
                        // is largest where `Δp·Δv` = 0. Light grains that drag turns round
                        // within microseconds part by nanometres for as long, which the
                        // samples, spaced for a quarter diameter of relative motion, step
                        // over: the pair stayed excluded and passed through each other
                        // (trial 11). Read the gap at that time: apart there, the pair has
                        // separated, and its next contact is searched from there.
                        let parting_at = |t: f64| parting(states(t, false));
                        let tol = 1e-13 * (s.abs() + 1.0);
                        let (_, t_m) = anderson_bjorck(
                            parting_at,
                            prev_t,
                            s,
                            prev_c,
                            c,
                            1.0,
                            tol,
                            MAX_ITERATIONS,
                        );
                        let g_m = {
                            let (pa, _, pb, _) = states(t_m, false);
                            gap(pa, pb, da, db)
                        };
                        if g_m > 0.0 {
                            // Separated at the widest point: the contact, as the pair closes
                            // again (g ≤ 0 at `s`), lies between it and `s`.
                            return Some(gap_falls(t_m, s, g_m, g, 0.0));
                        } else if hard && g_m >= -in_contact {
                            // Still in contact where it turned: it collides again when it has
                            // closed by `TOUCH`. (A pair the paper's response left touching or
                            // overlapping stays excluded: applied there, this rule's extra
                            // collisions drew more β and `paper-multi.toml` ran away.)
                            let below = g_m - touch;
                            if g < below {
                                return Some(gap_falls(t_m, s, g_m - below, g - below, below));
                            }
                            closing_below = Some(below);
                        }
                    } else if let Some(below) = closing_below.filter(|&b| g < b) {
                        return Some(gap_falls(prev_t, s, prev_g - below, g - below, below));
                    }
                    prev_c = c;
                } else if prev_g > 0.0 && g <= 0.0 {
                    return Some(gap_falls(prev_t, s, prev_g, g, 0.0));
                }
                prev_t = s;
                prev_g = g;
            }
        }
    }
    None
}

/// Both tracks' states at one time: positions and velocities of `a`, then of `b`.
type PairState = ([f64; 2], [f64; 2], [f64; 2], [f64; 2]);

/// The last two times [`earliest_contact`] read, and one pinned (the current piece's end),
/// with both tracks' states there. Times compare by their bits.
#[derive(Default)]
struct Memo {
    recent: [Option<(u64, PairState)>; 2],
    pinned: Option<(u64, PairState)>,
}

impl Memo {
    fn get(&mut self, a: &impl Track, b: &impl Track, t: f64, pin: bool) -> PairState {
        let bits = t.to_bits();
        let hit = self
            .recent
            .iter()
            .chain(std::iter::once(&self.pinned))
            .flatten()
            .find(|(k, _)| *k == bits)
            .map(|&(_, st)| st);
        let st = hit.unwrap_or_else(|| {
            let (pa, va) = a.state_at(t);
            let (pb, vb) = b.state_at(t);
            (pa, va, pb, vb)
        });
        if pin {
            self.pinned = Some((bits, st));
        } else if hit.is_none() {
            self.recent[1] = self.recent[0];
            self.recent[0] = Some((bits, st));
        }
        st
    }
}

/// Evaluations of the gap allowed to locate one contact (the driver's event default).
const MAX_ITERATIONS: u32 = 100;

/// A gap within `TOUCH · min(D)` of zero is touching (rounding of two solvers' outputs), not
/// an overlap: the world's rule for exclusions with a third grain uses the same bound.
pub(crate) const TOUCH: f64 = 1e-9;

/// Under a hard response ([`earliest_contact`]'s `hard`), an excluded pair overlapping by
/// less than `IN_CONTACT · min(D)` is in contact: if it closes, it collides again. A chatter
/// of such collisions, each placing the pair about `TOUCH` deeper, stops being followed at
/// this depth.
pub const IN_CONTACT: f64 = 1e-3;

/// How grain–grain contacts are found (`collision.contact`, docs/model.md §5.4).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ContactRule {
    /// The contact located in time on the trajectories ([`earliest_contact`]): the default.
    Located,
    /// Overlap tested only at the check times `t_k = k · interval`, as an explicit
    /// fixed-step scheme would: a pair that overlaps (or touches) at a check time collides
    /// there, with its grains where they are (overlapping). A contact that begins and ends
    /// between two check times is missed. The paper does not say how its model detects
    /// contacts; this is the reading of a time-stepping code.
    FixedStep {
        /// Time between checks (s).
        interval: f64,
    },
}

/// The first check time `t_k = k · interval` in `[t0, t1]`, later than `after`, at which
/// grains `a` (diameter `da`) and `b` (`db`) overlap or touch (gap ≤ 0, Eq. 11), or `None`
/// ([`ContactRule::FixedStep`]). `excluded`: the pair has collided and must first be seen
/// apart (gap > 0 at a check time) before it counts again. Check times are `k as f64 ·
/// interval`, whatever the window, so the same times are checked in every run.
#[allow(clippy::too_many_arguments)]
pub fn first_overlap_on_grid(
    a: &impl Track,
    b: &impl Track,
    da: f64,
    db: f64,
    t0: f64,
    t1: f64,
    interval: f64,
    after: f64,
    excluded: bool,
) -> Option<f64> {
    if t0 > t1 || !(interval > 0.0) {
        return None;
    }
    let mut separated = !excluded;
    let mut k = (t0 / interval).floor().max(0.0) as u64;
    loop {
        let t = k as f64 * interval;
        if t > t1 {
            return None;
        }
        if t >= t0 && t > after {
            let (pa, _) = a.state_at(t);
            let (pb, _) = b.state_at(t);
            let g = gap(pa, pb, da, db);
            if g > 0.0 {
                separated = true;
            } else if separated {
                return Some(t);
            }
        }
        k += 1;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A grain in uniform motion: `p(t) = p0 + v t`.
    struct Line {
        p0: [f64; 2],
        v: [f64; 2],
    }

    impl Track for Line {
        fn state_at(&self, t: f64) -> ([f64; 2], [f64; 2]) {
            (
                [self.p0[0] + self.v[0] * t, self.p0[1] + self.v[1] * t],
                self.v,
            )
        }
        fn breakpoints(&self, _t0: f64, _t1: f64, _out: &mut Vec<f64>) {}
    }

    /// A grain that parts from its excluded partner by a nanometre and comes back:
    /// `x(t) = D + ε sin ωt`, ε = 1e-9 D, ω = 1.25π, beside a grain at rest, over [0, 1] s.
    /// The gap `ε sin ωt` is positive on (0, 0.8) and zero again at t = π/ω = 0.8 s
    /// (analytic). The samples (one sub-interval: the pair moves 4e-9 D) read the gap at 0
    /// (touching) and at 1 (overlapping) only, so without the parting test the pair never
    /// counted as separated and the contact at 0.8 s was missed (trial 11: light grains
    /// passed through each other). The parting rate `Δp·Δv` goes from positive to negative
    /// over the interval; at its root, 0.4 s, the gap is ε: separated, and the contact is
    /// located between there and the sample.
    #[test]
    fn an_excluded_pair_that_parts_between_samples_collides_when_it_closes_again() {
        struct Wobble {
            eps: f64,
            w: f64,
        }
        impl Track for Wobble {
            fn state_at(&self, t: f64) -> ([f64; 2], [f64; 2]) {
                (
                    [1.0 + self.eps * (self.w * t).sin(), 0.0],
                    [self.eps * self.w * (self.w * t).cos(), 0.0],
                )
            }
            fn breakpoints(&self, _t0: f64, _t1: f64, _out: &mut Vec<f64>) {}
        }
        let rest = Line {
            p0: [0.0, 0.0],
            v: [0.0, 0.0],
        };
        let w = Wobble {
            eps: 1e-9,
            w: 1.25 * std::f64::consts::PI,
        };
        let t = earliest_contact(&rest, &w, 1.0, 1.0, 0.0, 1.0, true, false, &mut Vec::new());
        // The gap's rounding (1e-16 m against a slope of εω = 4e-9 m/s) bounds the root's
        // accuracy at about 3e-8 s.
        assert!(t.is_some_and(|t| (t - 0.8).abs() < 1e-6), "{t:?}");
        // A pair that keeps parting (ω small enough that Δp·Δv stays positive) never
        // collides; one that never parts (already closing at the start) neither.
        let slow = Wobble { eps: 1e-9, w: 1.0 };
        assert_eq!(
            earliest_contact(
                &rest,
                &slow,
                1.0,
                1.0,
                0.0,
                1.0,
                true,
                false,
                &mut Vec::new()
            ),
            None
        );
        let closing = Line {
            p0: [1.0, 0.0],
            v: [-1e-9, 0.0],
        };
        assert_eq!(
            earliest_contact(
                &rest,
                &closing,
                1.0,
                1.0,
                0.0,
                1.0,
                true,
                false,
                &mut Vec::new()
            ),
            None
        );
    }

    /// Fixed-step checks: head-on at closing speed 2 m/s from a gap of 1 m touches at 0.5 s
    /// (analytic); with checks every 0.3 s the first check at which the pair overlaps is 0.6
    /// s; after a collision recorded at 0.6 s the next check, 0.9 s, still overlaps; excluded,
    /// it is never seen apart, so no contact.
    #[test]
    fn grid_checks_find_the_first_overlapping_check_time() {
        let a = Line {
            p0: [0.0, 0.0],
            v: [1.0, 0.0],
        };
        let b = Line {
            p0: [2.0, 0.0],
            v: [-1.0, 0.0],
        };
        let first =
            first_overlap_on_grid(&a, &b, 1.0, 1.0, 0.0, 1.0, 0.3, f64::NEG_INFINITY, false);
        assert!((first.unwrap() - 0.6).abs() < 1e-15, "{first:?}");
        let again = first_overlap_on_grid(&a, &b, 1.0, 1.0, 0.0, 1.0, 0.3, 0.6, false);
        assert!((again.unwrap() - 0.9).abs() < 1e-15, "{again:?}");
        assert_eq!(
            first_overlap_on_grid(&a, &b, 1.0, 1.0, 0.0, 1.0, 0.3, 0.6, true),
            None
        );
        // A grazing pass that begins and ends between two checks is missed: b passes a's
        // row within [0.43, 0.57] s only.
        let c = Line {
            p0: [-0.5, 0.99],
            v: [1.0, 0.0],
        };
        let d = Line {
            p0: [0.5, 0.0],
            v: [-1.0, 0.0],
        };
        assert!(
            earliest_contact(&c, &d, 1.0, 1.0, 0.0, 1.0, false, false, &mut Vec::new()).is_some()
        );
        assert_eq!(
            first_overlap_on_grid(&c, &d, 1.0, 1.0, 0.0, 1.0, 0.3, f64::NEG_INFINITY, false),
            None
        );
    }

    /// Head-on approach at closing speed 2 m/s from a gap of 1 m: contact at exactly 0.5 s
    /// (analytic), found within the bisection tolerance.
    #[test]
    fn head_on_contact_time_is_analytic() {
        let a = Line {
            p0: [0.0, 0.0],
            v: [1.0, 0.0],
        };
        let b = Line {
            p0: [2.0, 0.0],
            v: [-1.0, 0.0],
        };
        let t =
            earliest_contact(&a, &b, 1.0, 1.0, 0.0, 1.0, false, false, &mut Vec::new()).unwrap();
        assert!((t - 0.5).abs() <= 2e-13, "t = {t}");
    }

    /// Touching at the start (gap exactly zero, then overlapping): not excluded and closing, the
    /// pair collides at once; excluded, or opening, it does not (it is moving apart, or must
    /// first separate). Reference: the sign of `d gap/dt = (p_B − p_A)·(v_B − v_A)/|p_B − p_A|`.
    #[test]
    fn touching_at_the_start_collides_only_when_closing_and_not_excluded() {
        let a = Line {
            p0: [0.0, 0.0],
            v: [0.0, 0.0],
        };
        let closing = Line {
            p0: [1.0, 0.0],
            v: [-1.0, 0.0],
        };
        let opening = Line {
            p0: [1.0, 0.0],
            v: [1.0, 0.0],
        };
        let mut pts = Vec::new();
        assert_eq!(
            earliest_contact(&a, &closing, 1.0, 1.0, 0.0, 0.4, false, false, &mut pts),
            Some(0.0)
        );
        assert_eq!(
            earliest_contact(&a, &closing, 1.0, 1.0, 0.0, 0.4, true, false, &mut pts),
            None
        );
        assert_eq!(
            earliest_contact(&a, &opening, 1.0, 1.0, 0.0, 0.4, false, false, &mut pts),
            None
        );
    }

    /// A pass with closest approach wider than the contact distance never touches; a pair
    /// that starts overlapping and is excluded is not reported until it has separated.
    #[test]
    fn misses_and_exclusions() {
        let a = Line {
            p0: [0.0, 0.0],
            v: [1.0, 0.0],
        };
        let b = Line {
            p0: [2.0, 1.5],
            v: [-1.0, 0.0],
        };
        assert_eq!(
            earliest_contact(&a, &b, 1.0, 1.0, 0.0, 2.0, false, false, &mut Vec::new()),
            None
        );
        // Overlapping (gap −0.5) and closing: excluded, so no contact is reported.
        let c = Line {
            p0: [0.5, 0.0],
            v: [-1.0, 0.0],
        };
        assert_eq!(
            earliest_contact(&a, &c, 1.0, 1.0, 0.0, 0.2, true, false, &mut Vec::new()),
            None
        );
    }
}
