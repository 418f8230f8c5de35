//! Run summaries: what the `softring` command (and the examples' headless
//! mode) report per ring and overall. Serialisable with the `serde` feature;
//! the JSON keys are part of the command's interface.

use crate::advance::AdvanceStats;
use crate::rod::Rod;
use crate::state::RodState;
use crate::step::StepReport;

/// Per-ring figures, updated after every accepted step.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct RingSummary {
    /// Time of the first accepted step that ended with a node in contact, s.
    pub first_contact_time: Option<f64>,
    /// Highest centre-of-mass y after the first contact, m.
    pub max_com_height_after_contact: Option<f64>,
    /// Smallest enclosed area over rest area, A/A0 (closed rings).
    pub min_area_ratio: Option<f64>,
    /// Largest contact impulse of a step, `max_i |R_i| dt`, N·s.
    pub max_impulse: f64,
}

impl RingSummary {
    /// Takes in one accepted step's result (`state` after the step, and its
    /// report: the centre of mass and area come from the report).
    pub fn observe(&mut self, rod: &Rod, state: &RodState, report: &StepReport) {
        if self.first_contact_time.is_none() && report.contact_nodes > 0 {
            self.first_contact_time = Some(state.time);
        }
        if self.first_contact_time.is_some() {
            let y = report.center_of_mass.y;
            self.max_com_height_after_contact =
                Some(self.max_com_height_after_contact.map_or(y, |h| h.max(y)));
        }
        if rod.is_closed() {
            let ratio = report.area / rod.rest_area();
            self.min_area_ratio = Some(self.min_area_ratio.map_or(ratio, |r| r.min(ratio)));
        }
        self.max_impulse = self.max_impulse.max(report.max_contact_impulse);
    }
}

/// A body whose step failed, which stopped a run.
#[derive(Debug, Clone, PartialEq)]
pub struct Failure {
    /// Index of the body in scene order.
    pub ring: usize,
    /// Simulated time of its last good state, s.
    pub time: f64,
    /// Why it failed.
    pub reason: String,
}

/// The whole run.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct Summary {
    /// Simulated time, s.
    pub simulated_seconds: f64,
    /// Wall-clock time, s.
    pub wall_seconds: f64,
    /// Simulated seconds per wall second.
    pub realtime_factor: f64,
    /// Steps accepted, all rings.
    pub steps_accepted: usize,
    /// Steps rejected and retried, all rings.
    pub steps_rejected: usize,
    /// Accepted steps whose contact impulse exceeded the limit, taken at
    /// `dt_min` (every such step of a fixed-step run), all rings.
    pub steps_over_impulse_limit: usize,
    /// Smallest gap between a ring's surface and its own, over all rings
    /// and accepted steps, m (`None`: no part of a ring came within the
    /// self-contact barrier's reach of another).
    pub min_self_gap: Option<f64>,
    /// Smallest gap between two rings' surfaces (centre-line distance less
    /// both rod radii) over all accepted steps, m (`None`: no two rings came
    /// within the contact barrier's reach of each other).
    pub min_ring_gap: Option<f64>,
    /// Most ring pairs touching (within the barrier's reach) at once, at
    /// the end of an output frame.
    pub ring_contacts_max: usize,
    /// Rings (and rods) asleep at the end of the run (see
    /// [`crate::sleep`]; none unless the settings let them sleep).
    pub rings_asleep_at_end: usize,
    /// Mean Newton iterations (linear solves) per Newton solve (per
    /// active-set round).
    pub newton_iterations_mean: f64,
    /// Mean matrix factorisations per Newton solve (the other iterations
    /// reused a factorised matrix).
    pub factorizations_mean: f64,
    /// Mean active-set rounds (Newton solves) per accepted step.
    pub rounds_per_step: f64,
    /// Per ring (and rod), in scene order.
    pub rings: Vec<RingSummary>,
}

impl Summary {
    /// Assembles the summary from the per-ring figures and step statistics.
    pub fn new(
        simulated_seconds: f64,
        wall_seconds: f64,
        stats: &AdvanceStats,
        rings: Vec<RingSummary>,
    ) -> Summary {
        Summary {
            simulated_seconds,
            wall_seconds,
            realtime_factor: simulated_seconds / wall_seconds.max(1e-9),
            steps_accepted: stats.accepted,
            steps_rejected: stats.rejected,
            steps_over_impulse_limit: stats.over_impulse_limit,
            min_self_gap: stats.min_self_gap.is_finite().then_some(stats.min_self_gap),
            min_ring_gap: stats.min_ring_gap.is_finite().then_some(stats.min_ring_gap),
            ring_contacts_max: 0,
            rings_asleep_at_end: 0,
            newton_iterations_mean: stats.newton_iterations as f64 / stats.rounds.max(1) as f64,
            factorizations_mean: stats.factorizations as f64 / stats.rounds.max(1) as f64,
            rounds_per_step: stats.rounds as f64 / stats.accepted.max(1) as f64,
            rings,
        }
    }
}

/// The summary table the `softring` command prints: a row per ring, then
/// the overall line.
impl std::fmt::Display for Summary {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let opt = |v: Option<f64>| v.map_or("—".to_string(), |x| format!("{x:.4}"));
        writeln!(
            f,
            "{:>4}  {:>17}  {:>26}  {:>9}  {:>18}",
            "ring", "first contact (s)", "max CoM y after contact (m)", "min A/A0", "max impulse (mN·s)"
        )?;
        for (i, r) in self.rings.iter().enumerate() {
            writeln!(
                f,
                "{:>4}  {:>17}  {:>26}  {:>9}  {:>18.3}",
                i,
                opt(r.first_contact_time),
                opt(r.max_com_height_after_contact),
                opt(r.min_area_ratio),
                1e3 * r.max_impulse
            )?;
        }
        writeln!(
            f,
            "simulated {:.3} s in {:.3} s of wall time ({:.0}× real time); steps: {} accepted, {} rejected; {:.2} Newton iterations ({:.2} factorisations) per solve",
            self.simulated_seconds,
            self.wall_seconds,
            self.realtime_factor,
            self.steps_accepted,
            self.steps_rejected,
            self.newton_iterations_mean,
            self.factorizations_mean
        )?;
        if self.steps_over_impulse_limit > 0 {
            writeln!(
                f,
                "{} steps at dt_min took a contact impulse above the limit",
                self.steps_over_impulse_limit
            )?;
        }
        if let Some(gap) = self.min_self_gap {
            writeln!(f, "self contact: smallest gap {:.3e} m", gap)?;
        }
        if let Some(gap) = self.min_ring_gap {
            writeln!(
                f,
                "ring–ring contact: smallest gap {:.3e} m, at most {} pairs touching",
                gap, self.ring_contacts_max
            )?;
        }
        if self.rings_asleep_at_end > 0 {
            writeln!(f, "{} asleep at the end", self.rings_asleep_at_end)?;
        }
        Ok(())
    }
}
