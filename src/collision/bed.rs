//! The bed: a row of fixed grains of diameter `D_bed` touching each other, crests at height
//! `Δ` above the theoretical bed level, and the rebound of a grain off one of them.
//!
//! Contact frame: unit normal `n` from the bed grain's centre to the saltating grain's centre,
//! tangent `t = (n_z, −n_x)` (streamwise for a horizontal contact). Rebound (the project's
//! model specification, §2):
//! ```text
//! v_n' = −e v_n
//! v_t' = sign(v_t) · max(0, |v_t| − f (1 + e) |v_n|)     (Coulomb; never reverses v_t)
//! ```
//! with optional viscous damping by the collision Stokes number
//! `St = ρs |v_n| D/(9μ)`, `e_wet = e · exp(−35/St)` (Legendre et al. 2006).

use rand::RngExt;

/// Which bed model.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum BedModel {
    /// Impact when the grain's bottom reaches the crest level; the bed grain hit sits at a
    /// random horizontal offset `X ~ U(−D_bed/2, D_bed/2)` (the Lee-group and Niño–García
    /// models). The default.
    #[default]
    Stochastic,
    /// The row of bed grains is explicit and contact is `|p − c_k| = (D + D_bed)/2`.
    /// Deterministic given the state.
    Geometric,
}

/// Default crest level Δ in units of the bed grain diameter: Δ = 0.2 D_bed. The one home of
/// the scene's `bed.crest_level` default.
pub const DEFAULT_CREST_LEVEL_IN_D_BED: f64 = 0.2;

/// Default stop threshold: a rebound whose predicted apex is below 0.01 D means the grain
/// stopped. The one home of the scene's `bed.stop_apex_fraction` default.
pub const DEFAULT_STOP_APEX_FRACTION: f64 = 0.01;

/// Default contacts per impact, the first included (at most 9 repeated impacts follow the
/// first): contact draws on the stochastic bed; on the geometric bed the rebounds off bed
/// grains the grain already touches, applied at once (a valley). The one home of the scene's `bed.max_repeated_impacts`
/// default.
pub const DEFAULT_MAX_REPEATED_IMPACTS: u32 = 10;

/// What a grain that stopped does.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum OnStop {
    /// Relaunched with `(u, w) = (2u*, 2u*)` from the crest level (counted; van Rijn 1984).
    /// The default.
    #[default]
    Relaunch,
    /// Rests on the bed for the rest of the run.
    Rest,
}

/// The bed as validated (a scene's `[bed]`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BedConfig {
    /// Which model (default [`BedModel::Stochastic`]).
    pub model: BedModel,
    /// Geometry.
    pub geometry: BedGeometry,
    /// Rebound law (default [`ReboundLaw::default`]).
    pub rebound: ReboundLaw,
    /// Stop threshold on the predicted apex, in D (default [`DEFAULT_STOP_APEX_FRACTION`]).
    pub stop_apex_fraction: f64,
    /// Contacts per impact, the first included (default [`DEFAULT_MAX_REPEATED_IMPACTS`]):
    /// draws on the stochastic bed, bed grains touched at once on the geometric bed.
    pub max_repeated_impacts: u32,
    /// What a stopped grain does (default [`OnStop::Relaunch`]).
    pub on_stop: OnStop,
}

/// The geometry of the bed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BedGeometry {
    /// Diameter of the bed grains D_bed (m).
    pub diameter: f64,
    /// Crest level Δ above the theoretical bed level (m). A scene's default is
    /// [`DEFAULT_CREST_LEVEL_IN_D_BED`] · D_bed.
    pub crest_level: f64,
}

/// Sub-intervals of a step on which [`BedGeometry::hidden_dip`] reads the path (8: one extra
/// dense-output evaluation per sub-interval, on the steps of a geometric-bed grain within reach
/// of the bed grains only).
pub const DIP_SAMPLES: usize = 8;

impl BedGeometry {
    /// Height of a bed grain's centre (m).
    pub fn centre_height(&self) -> f64 {
        self.crest_level - 0.5 * self.diameter
    }

    /// Height of a grain centre of diameter `d` resting with its bottom on the crest level.
    pub fn takeoff_height(&self, d: f64) -> f64 {
        self.crest_level + 0.5 * d
    }

    /// Stochastic bed: the contact normal for a grain of diameter `d` arriving with velocity
    /// `v`. Draws `X ~ U(−D_bed/2, D_bed/2)`, `γ = asin(X/((d + D_bed)/2))`,
    /// `n = (−sin γ, cos γ)`; a contact facing away from the incoming velocity (`v·n ≥ 0`) is
    /// shadowed and drawn again (at most `max_draws` times; then the vertical normal).
    pub fn stochastic_normal<R: rand::Rng + ?Sized>(
        &self,
        d: f64,
        v: [f64; 2],
        rng: &mut R,
        max_draws: u32,
    ) -> [f64; 2] {
        let r_sum = 0.5 * (d + self.diameter);
        let half = 0.5 * self.diameter;
        for _ in 0..max_draws {
            let x: f64 = rng.random_range(-half..half);
            let sin_g = x / r_sum;
            let n = [-sin_g, (1.0 - sin_g * sin_g).sqrt()];
            if v[0] * n[0] + v[1] * n[1] < 0.0 {
                return n;
            }
        }
        [0.0, 1.0]
    }

    /// Geometric bed: centre `x` of bed grain `k` is `k · D_bed`.
    pub fn grain_centre(&self, k: i64) -> [f64; 2] {
        [k as f64 * self.diameter, self.centre_height()]
    }

    /// Geometric bed: the signed gap between a grain of diameter `d` at `(x, z)` and the
    /// nearest bed grain (negative = overlap), and that grain's index.
    #[inline]
    pub fn gap(&self, d: f64, x: f64, z: f64) -> (f64, i64) {
        let r_sum = 0.5 * (d + self.diameter);
        let k0 = (x / self.diameter).round() as i64;
        let zc = self.centre_height();
        let mut best = (f64::INFINITY, k0);
        for k in [k0 - 1, k0, k0 + 1] {
            let dx = x - k as f64 * self.diameter;
            let dist = (dx * dx + (z - zc) * (z - zc)).sqrt();
            if dist - r_sum < best.0 {
                best = (dist - r_sum, k);
            }
        }
        best
    }

    /// Geometric bed: among the bed grains that [`BedGeometry::gap`] looks at, other than
    /// `skip`, the nearest that a grain of diameter `d` at `(x, z)` touches (gap at most
    /// `touch`, m) while its velocity `v` points into it. A grain in the valley between two
    /// bed grains touches both: after its rebound off one it may be moving into the other at
    /// once, a contact already closed that no guard crossing would show.
    pub fn touched_into(
        &self,
        d: f64,
        x: f64,
        z: f64,
        v: [f64; 2],
        skip: i64,
        touch: f64,
    ) -> Option<i64> {
        let r_sum = 0.5 * (d + self.diameter);
        let k0 = (x / self.diameter).round() as i64;
        let zc = self.centre_height();
        let mut best: Option<(f64, i64)> = None;
        for k in [k0 - 1, k0, k0 + 1] {
            if k == skip {
                continue;
            }
            let (dx, dz) = (x - k as f64 * self.diameter, z - zc);
            let dist = (dx * dx + dz * dz).sqrt();
            let gap = dist - r_sum;
            if gap <= touch && v[0] * dx + v[1] * dz < 0.0 && best.is_none_or(|b| gap < b.0) {
                best = Some((gap, k));
            }
        }
        best.map(|b| b.1)
    }

    /// Geometric bed: the centre of a grain of diameter `d` at `(x, z)` moved out along the
    /// normals of the bed grains it overlaps or touches (gap below `clear`, m) until its gap
    /// to each is `clear` (two passes: a grain in a valley touches two). After a rebound the
    /// located contact lies a rounding error inside the bed grain (its gap about −1e-13 D);
    /// a rebound that leaves it tangentially (grazing, or a restitution damped to 0) then
    /// starts its next step still inside by the driver's settle time, the bed guard's sign
    /// there is negative, and the grain's entry into the next bed grain crosses no zero: it
    /// passed through (a 0.3 mm grain at 1.25 m/s over 0.15 mm bed grains, trial 4's random
    /// scene 1021).
    pub fn separate(&self, d: f64, x: f64, z: f64, clear: f64) -> (f64, f64) {
        let r_sum = 0.5 * (d + self.diameter);
        let zc = self.centre_height();
        let (mut x, mut z) = (x, z);
        for _ in 0..2 {
            let k0 = (x / self.diameter).round() as i64;
            for k in [k0 - 1, k0, k0 + 1] {
                let cx = k as f64 * self.diameter;
                let (dx, dz) = (x - cx, z - zc);
                let dist = (dx * dx + dz * dz).sqrt();
                if dist - r_sum < clear && dist > 0.0 {
                    let s = (r_sum + clear) / dist;
                    (x, z) = (cx + dx * s, zc + dz * s);
                }
            }
        }
        (x, z)
    }

    /// Geometric bed: a dip into a bed grain that the gap at the ends of `[t0, t1]` does not
    /// show, for a grain of diameter `d` whose state `[x, z, u, w]` on the interval is
    /// `path(t, y)` (a step's continuous output). A fast grain can cross the crest of a bed
    /// grain inside one step, clear of the bed at both ends (trial 4, `tests/trial4.rs`), and a
    /// grain that rebounds along a bed grain's flank with almost no normal velocity can be
    /// pressed back into it by the flow and leave again within one long step (trial 5,
    /// `tests/trial5.rs`: 2.9e-4 D deep over 2.4 ms, one Dopri5 step).
    ///
    /// The path is read at [`DIP_SAMPLES`] + 1 evenly spaced times. A sample inside a bed
    /// grain is a dip. Between two samples, for each bed grain `k` within reach (`x` within
    /// the samples' range widened by the contact distance `r = (d + D_bed)/2`), the distance
    /// to its centre `c_k` has a least value inside when the grain approaches `c_k` at the
    /// first and recedes at the second: the rate `(p − c_k)·v` goes from negative to positive.
    /// Its root (the closest approach, Anderson–Björck on the path) is then checked, and a
    /// gap `|p − c_k| − r < 0` there is a dip. The earliest dip is returned. Over one
    /// sub-interval the path is close to a parabola, whose distance to a point has one
    /// minimum, so a dip missed would need a sub-interval that curves back around a bed grain.
    pub fn hidden_dip(
        &self,
        d: f64,
        t0: f64,
        t1: f64,
        path: &mut dyn FnMut(f64, &mut [f64]),
    ) -> Option<f64> {
        let (mut y0, mut y1) = ([0.0; 4], [0.0; 4]);
        path(t0, &mut y0);
        path(t1, &mut y1);
        let r_sum = 0.5 * (d + self.diameter);
        let zc = self.centre_height();
        // The path's lowest point lies below its lower end by less than the step times its
        // vertical speed (twice that, for the speed's change inside the step); clear of the
        // bed grains' centres by more than that and `r`, there is nothing to find.
        let h = t1 - t0;
        let reach = r_sum + 2.0 * h * y0[3].abs().max(y1[3].abs());
        if y0[1].min(y1[1]) - zc > reach {
            return None;
        }
        const M: usize = DIP_SAMPLES;
        let mut ts = [0.0; M + 1];
        let mut ys = [[0.0; 4]; M + 1];
        for (i, (t, y)) in ts.iter_mut().zip(ys.iter_mut()).enumerate() {
            *t = if i == M {
                t1
            } else {
                t0 + h * i as f64 / M as f64
            };
            *y = match i {
                0 => y0,
                _ if i == M => y1,
                _ => {
                    let mut y = [0.0; 4];
                    path(*t, &mut y);
                    y
                }
            };
        }
        let mut earliest: Option<f64> = None;
        // A sample inside a bed grain.
        for i in 1..M {
            let (g, _) = self.gap(d, ys[i][0], ys[i][1]);
            if g < 0.0 {
                earliest = Some(ts[i]);
                break;
            }
        }
        let (xa, xb) = ys
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), y| {
                (a.min(y[0]), b.max(y[0]))
            });
        let k_lo = ((xa - r_sum) / self.diameter).floor();
        let k_hi = ((xb + r_sum) / self.diameter).ceil();
        if !(k_hi - k_lo < 1e6) {
            return earliest;
        }
        let rate = |y: &[f64; 4], cx: f64| (y[0] - cx) * y[2] + (y[1] - zc) * y[3];
        let mut y = [0.0; 4];
        let mut k = k_lo;
        while k <= k_hi {
            let cx = k * self.diameter;
            k += 1.0;
            for i in 0..M {
                if earliest.is_some_and(|e| e <= ts[i]) {
                    break;
                }
                let (r0, r1) = (rate(&ys[i], cx), rate(&ys[i + 1], cx));
                if !(r0 < 0.0 && r1 > 0.0) {
                    continue;
                }
                let (a, b) = crate::integrators::roots::anderson_bjorck(
                    |t| {
                        path(t, &mut y);
                        rate(&y, cx)
                    },
                    ts[i],
                    ts[i + 1],
                    r0,
                    r1,
                    -1.0,
                    1e-6 * h,
                    40,
                );
                let tm = 0.5 * (a + b);
                path(tm, &mut y);
                let gap = (y[0] - cx).hypot(y[1] - zc) - r_sum;
                if gap < 0.0 && tm > t0 && tm < t1 && earliest.is_none_or(|e| tm < e) {
                    earliest = Some(tm);
                    break;
                }
            }
        }
        earliest
    }

    /// Geometric bed: the contact normal with bed grain `k` for a grain centred at `(x, z)`.
    pub fn geometric_normal(&self, k: i64, x: f64, z: f64) -> [f64; 2] {
        let c = self.grain_centre(k);
        let (dx, dz) = (x - c[0], z - c[1]);
        let r = (dx * dx + dz * dz).sqrt();
        [dx / r, dz / r]
    }
}

/// The rebound law.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReboundLaw {
    /// Normal restitution e ∈ [0, 1]. Default 0.65 (best fit over water-saltation data,
    /// Moreno-Casas et al. 2020).
    pub restitution: f64,
    /// Coulomb friction f ≥ 0. Default 0.1 (ibid.).
    pub friction: f64,
    /// Viscous damping of e by the collision Stokes number (Legendre et al. 2006). Default off.
    pub stokes_damping: bool,
}

impl Default for ReboundLaw {
    /// e = 0.65, f = 0.1, no Stokes damping: the one home of the scene's `bed.restitution`,
    /// `bed.friction` and `bed.stokes_damping` defaults.
    fn default() -> Self {
        Self {
            restitution: 0.65,
            friction: 0.1,
            stokes_damping: false,
        }
    }
}

impl ReboundLaw {
    /// The restitution for an impact with normal speed `vn_abs` (m/s) of a grain of density
    /// `rho_s` and diameter `d` in a fluid of dynamic viscosity `mu`.
    pub fn effective_restitution(&self, vn_abs: f64, rho_s: f64, d: f64, mu: f64) -> f64 {
        if !self.stokes_damping {
            return self.restitution;
        }
        let st = rho_s * vn_abs * d / (9.0 * mu);
        if st > 0.0 {
            self.restitution * (-35.0 / st).exp()
        } else {
            0.0
        }
    }

    /// The velocity after a rebound off a contact with unit normal `n`, for restitution `e`.
    /// Returns `v` unchanged when it does not approach the contact (`v·n ≥ 0`).
    pub fn rebound(&self, v: [f64; 2], n: [f64; 2], e: f64) -> [f64; 2] {
        let t = [n[1], -n[0]];
        let vn = v[0] * n[0] + v[1] * n[1];
        if vn >= 0.0 {
            return v;
        }
        let vt = v[0] * t[0] + v[1] * t[1];
        let vn_out = -e * vn;
        let vt_out = vt.signum() * (vt.abs() - self.friction * (1.0 + e) * vn.abs()).max(0.0);
        [vn_out * n[0] + vt_out * t[0], vn_out * n[1] + vt_out * t[1]]
    }
}
