//! The records a run produces, as the output files show them: per grain ([`GrainRun`]: hops,
//! trajectory samples, counters), per run ([`RunOutput`], [`RunCounters`]), and with
//! grain–grain collisions ([`CollisionRecord`], [`CollisionStats`], [`WorldOutput`]).

use super::grain::{GrainCounters, HopRecord};
use crate::integrators::Counters;

/// One sample of a trajectory, from the continuous output.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct TrajectorySample {
    /// Grain index.
    pub particle: usize,
    /// Time (s).
    pub t: f64,
    /// Position (m).
    pub x: f64,
    /// Height of the centre (m).
    pub z: f64,
    /// Velocity (m/s).
    pub u: f64,
    /// Velocity (m/s).
    pub w: f64,
}

/// What one grain produced.
#[derive(Debug, Clone, PartialEq)]
pub struct GrainRun {
    /// The grain's diameter D (m): its own for a `list` release, else the scene's.
    pub diameter: f64,
    /// Completed hops.
    pub hops: Vec<HopRecord>,
    /// Trajectory samples (empty unless requested).
    pub trajectory: Vec<TrajectorySample>,
    /// Grain counters.
    pub grain: GrainCounters,
    /// Integrator counters.
    pub integrator: Counters,
    /// Whether the grain came to rest.
    pub resting: bool,
}

/// Counters summed over the grains of a run.
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize)]
pub struct RunCounters {
    /// Completed hops (all, counted or not).
    pub hops: u64,
    /// Hops entering the statistics.
    pub hops_counted: u64,
    /// Bed impacts.
    pub bed_impacts: u64,
    /// Repeated impacts.
    pub repeated_impacts: u64,
    /// Stops.
    pub stops: u64,
    /// Relaunches.
    pub relaunches: u64,
    /// Surface reflections.
    pub surface_hits: u64,
    /// Grains at rest at the end.
    pub grains_resting: u64,
    /// RHS evaluations.
    pub rhs_evals: u64,
    /// Accepted steps.
    pub steps_accepted: u64,
    /// Rejected steps.
    pub steps_rejected: u64,
    /// Dopri5 stiffness flags.
    pub stiffness_flags: u64,
    /// Jacobians formed by the stiff method (Rodas, or `auto` while on Rodas).
    pub jacobian_evals: u64,
    /// Switches between Dopri5 and Rodas of `method = "auto"`.
    pub method_switches: u64,
}

/// The records of a run, in grain order.
#[derive(Debug, Clone, PartialEq)]
pub struct RunOutput {
    /// Per grain.
    pub grains: Vec<GrainRun>,
}

impl RunOutput {
    /// All hops, grain by grain.
    pub fn hops(&self) -> impl Iterator<Item = &HopRecord> {
        self.grains.iter().flat_map(|g| g.hops.iter())
    }

    /// SH/D and SV/u* of the counted hops, grain by grain (the samples every statistic of a
    /// run is computed from). Each hop is normalised by its own grain's diameter; u* is the
    /// scene's.
    pub fn counted_sh_sv(&self, ustar: f64) -> (Vec<f64>, Vec<f64>) {
        self.grains
            .iter()
            .flat_map(|g| g.hops.iter().map(move |h| (g.diameter, h)))
            .filter(|(_, h)| h.counted)
            .map(|(d, h)| (h.sh / d, h.sv / ustar))
            .unzip()
    }

    /// Summed counters.
    pub fn counters(&self) -> RunCounters {
        let mut c = RunCounters::default();
        for g in &self.grains {
            c.hops += g.hops.len() as u64;
            c.hops_counted += g.hops.iter().filter(|h| h.counted).count() as u64;
            c.bed_impacts += g.grain.bed_impacts;
            c.repeated_impacts += g.grain.repeated_impacts;
            c.stops += g.grain.stops;
            c.relaunches += g.grain.relaunches;
            c.surface_hits += g.grain.surface_hits;
            c.grains_resting += u64::from(g.resting);
            c.rhs_evals += g.integrator.rhs_evals;
            c.steps_accepted += g.integrator.steps_accepted;
            c.steps_rejected += g.integrator.steps_rejected;
            c.stiffness_flags += g.integrator.stiffness_flags;
            c.jacobian_evals += g.integrator.jacobian_evals;
            c.method_switches += g.integrator.method_switches;
        }
        c
    }
}

/// One grain–grain collision, as written to `collisions.csv` (SI).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct CollisionRecord {
    /// Time (s).
    pub t: f64,
    /// First grain (the lower index).
    pub a: usize,
    /// Second grain.
    pub b: usize,
    /// Masses ρs V (kg): the momentum balance uses the grain masses without added mass.
    pub m_a: f64,
    /// See `m_a`.
    pub m_b: f64,
    /// Velocities before (m/s).
    pub ua_before: f64,
    /// See `ua_before`.
    pub wa_before: f64,
    /// See `ua_before`.
    pub ub_before: f64,
    /// See `ua_before`.
    pub wb_before: f64,
    /// Velocities after (m/s).
    pub ua_after: f64,
    /// See `ua_after`.
    pub wa_after: f64,
    /// See `ua_after`.
    pub ub_after: f64,
    /// See `ua_after`.
    pub wb_after: f64,
    /// Angle of the collision normal (A → B) to the x axis (rad).
    pub phi: f64,
    /// Dimensionless angle Φ of Eq. 12 (NaN for the geometric response).
    #[serde(rename = "Phi")]
    pub big_phi: f64,
    /// β.
    pub beta: f64,
    /// Kinetic energy of the pair before and after (J).
    pub ke_before: f64,
    /// See `ke_before`.
    pub ke_after: f64,
}

/// Counters of grain–grain collisions in a run.
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize)]
pub struct CollisionStats {
    /// Collisions.
    pub count: u64,
    /// Collisions a grain takes part in per second of its life: `2 · count / Σ lifetimes`.
    pub per_grain_second: f64,
    /// Share of collisions with β > 1 (they add kinetic energy).
    pub beta_gt_1_fraction: f64,
    /// Net kinetic energy added by the collisions with β > 1 (J).
    pub energy_added: f64,
    /// Net change of kinetic energy over all collisions (J).
    pub energy_change: f64,
    /// Synchronisation windows used.
    pub windows: u64,
}

impl CollisionStats {
    /// Summarises collision records over the grains' total lifetime (s).
    pub fn of(records: &[CollisionRecord], lifetime: f64, windows: u64) -> Self {
        let n = records.len() as f64;
        let gt1: Vec<_> = records.iter().filter(|c| c.beta > 1.0).collect();
        Self {
            count: records.len() as u64,
            per_grain_second: if lifetime > 0.0 {
                2.0 * n / lifetime
            } else {
                0.0
            },
            beta_gt_1_fraction: if n > 0.0 { gt1.len() as f64 / n } else { 0.0 },
            energy_added: gt1.iter().map(|c| c.ke_after - c.ke_before).sum(),
            energy_change: records.iter().map(|c| c.ke_after - c.ke_before).sum(),
            windows,
        }
    }
}

/// What a run with grain–grain collisions produced.
#[derive(Debug, Clone, PartialEq)]
pub struct WorldOutput {
    /// Per-grain records, as for a run without collisions.
    pub run: RunOutput,
    /// Every collision, in the order resolved (time order).
    pub collisions: Vec<CollisionRecord>,
    /// Summary.
    pub stats: CollisionStats,
}
