//! A catalogue of test problems with exact solutions, shared by the tests and the benches
//! (after russell_ode's `samples.rs`). Each states its exact solution and where it comes from.

use super::{Direction, FiredEvent, ResetAction, SecondOrder, System, ZenoAction};

/// `y' = −λ y`, exact `y(t) = y0 e^{−λ t}`.
#[derive(Debug, Clone, Copy)]
pub struct ExponentialDecay {
    /// Rate λ (1/s).
    pub lambda: f64,
}

impl ExponentialDecay {
    /// Exact solution from `y0` at `t = 0`.
    pub fn exact(&self, y0: f64, t: f64) -> f64 {
        y0 * (-self.lambda * t).exp()
    }
}

impl System for ExponentialDecay {
    fn dim(&self) -> usize {
        1
    }
    fn rhs(&self, _t: f64, y: &[f64], dydt: &mut [f64]) {
        dydt[0] = -self.lambda * y[0];
    }
}

/// Harmonic oscillator `q'' = −ω² q`, state `[q, v]`; exact `q = q0 cos ωt + (v0/ω) sin ωt`.
/// Energy `E = ½ v² + ½ ω² q²` is conserved.
#[derive(Debug, Clone, Copy)]
pub struct HarmonicOscillator {
    /// Angular frequency ω (rad/s).
    pub omega: f64,
}

impl HarmonicOscillator {
    /// Exact state at `t` from `[q0, v0]` at `t = 0`.
    pub fn exact(&self, y0: [f64; 2], t: f64) -> [f64; 2] {
        let (s, c) = (self.omega * t).sin_cos();
        let w = self.omega;
        [y0[0] * c + y0[1] / w * s, -y0[0] * w * s + y0[1] * c]
    }
    /// The conserved energy per unit mass.
    pub fn energy(&self, y: &[f64]) -> f64 {
        0.5 * y[1] * y[1] + 0.5 * self.omega * self.omega * y[0] * y[0]
    }
}

impl System for HarmonicOscillator {
    fn dim(&self) -> usize {
        2
    }
    fn rhs(&self, _t: f64, y: &[f64], dydt: &mut [f64]) {
        dydt[0] = y[1];
        dydt[1] = -self.omega * self.omega * y[0];
    }
}

impl SecondOrder for HarmonicOscillator {
    fn accel(&self, _t: f64, q: &[f64], _v: &[f64], a: &mut [f64]) {
        a[0] = -self.omega * self.omega * q[0];
    }
}

/// Projectile with linear drag in 2-D, `v' = −k v − g ẑ`, state `[x, z, u, w]`.
/// Exact (elementary integration): `u = u0 e^{−kt}`, `w = (w0 + g/k) e^{−kt} − g/k`,
/// `x = x0 + u0 (1 − e^{−kt})/k`, `z = z0 + (w0 + g/k)(1 − e^{−kt})/k − g t/k`.
#[derive(Debug, Clone, Copy)]
pub struct LinearDragProjectile {
    /// Gravity g (m/s²).
    pub g: f64,
    /// Drag rate k (1/s).
    pub k: f64,
}

impl LinearDragProjectile {
    /// Exact state at `t` from `y0` at `t = 0`.
    pub fn exact(&self, y0: [f64; 4], t: f64) -> [f64; 4] {
        let (g, k) = (self.g, self.k);
        let e = (-k * t).exp();
        let em1 = -(-k * t).exp_m1(); // 1 − e^{−kt}, accurate for small kt
        [
            y0[0] + y0[2] * em1 / k,
            y0[1] + (y0[3] + g / k) * em1 / k - g * t / k,
            y0[2] * e,
            (y0[3] + g / k) * e - g / k,
        ]
    }
}

impl System for LinearDragProjectile {
    fn dim(&self) -> usize {
        4
    }
    fn rhs(&self, _t: f64, y: &[f64], dydt: &mut [f64]) {
        dydt[0] = y[2];
        dydt[1] = y[3];
        dydt[2] = -self.k * y[2];
        dydt[3] = -self.k * y[3] - self.g;
    }
}

impl SecondOrder for LinearDragProjectile {
    fn accel(&self, _t: f64, _q: &[f64], v: &[f64], a: &mut [f64]) {
        a[0] = -self.k * v[0];
        a[1] = -self.k * v[1] - self.g;
    }
}

/// A ball under gravity, state `[z, w]`, bouncing on `z = 0` with restitution `e`
/// (`w → −e w` at each falling crossing). Guard 0: `z` (falling).
///
/// From rest at height `h`: first impact at `t1 = √(2h/g)` with speed `v1 = g t1`; the k-th
/// flight after it lasts `2 e^k v1 / g`, so impacts form a geometric series accumulating at
/// `t∞ = t1 + 2 e v1 / (g (1 − e))`. With `e = 0` it is a plain drop: the first impact stops it.
#[derive(Debug, Clone)]
pub struct BouncingBall {
    /// Gravity g (m/s²).
    pub g: f64,
    /// Restitution e ∈ [0, 1).
    pub e: f64,
    /// Impact times recorded by the reset map.
    pub impacts: Vec<f64>,
    /// What the Zeno guard does (the test uses `Stop`).
    pub zeno_action: ZenoAction,
}

impl BouncingBall {
    /// A ball with the given gravity and restitution, stopping on Zeno.
    pub fn new(g: f64, e: f64) -> Self {
        Self {
            g,
            e,
            impacts: Vec::new(),
            zeno_action: ZenoAction::Stop,
        }
    }
    /// First impact time from rest at height `h` (closed form).
    pub fn first_impact(&self, h: f64) -> f64 {
        (2.0 * h / self.g).sqrt()
    }
    /// The accumulation time `t∞` of the impacts from rest at height `h` (closed form).
    pub fn accumulation_time(&self, h: f64) -> f64 {
        let t1 = self.first_impact(h);
        t1 + 2.0 * self.e * self.g * t1 / (self.g * (1.0 - self.e))
    }
}

impl System for BouncingBall {
    fn dim(&self) -> usize {
        2
    }
    fn rhs(&self, _t: f64, y: &[f64], dydt: &mut [f64]) {
        dydt[0] = y[1];
        dydt[1] = -self.g;
    }
    fn n_events(&self) -> usize {
        1
    }
    fn event_direction(&self, _k: usize) -> Direction {
        Direction::Falling
    }
    fn guards(&self, _t: f64, y: &[f64], g: &mut [f64]) {
        g[0] = y[0];
    }
    fn reset(&mut self, t: f64, y: &mut [f64], _fired: &[FiredEvent]) -> ResetAction {
        self.impacts.push(t);
        if self.e == 0.0 {
            return ResetAction::Stop;
        }
        y[1] *= -self.e;
        ResetAction::Restart
    }
    fn on_zeno(&mut self, _t: f64, y: &mut [f64]) -> ZenoAction {
        if self.zeno_action == ZenoAction::SwitchMode {
            // Come to rest on the floor.
            y[0] = 0.0;
            y[1] = 0.0;
        }
        self.zeno_action
    }
}

impl SecondOrder for BouncingBall {
    fn accel(&self, _t: f64, _q: &[f64], _v: &[f64], a: &mut [f64]) {
        a[0] = -self.g;
    }
}
