//! [`SoftRingDiagnosticsPlugin`]: the rings' step figures as Bevy
//! diagnostics (`bevy_diagnostic`), for a HUD, a log or a profiler.

#[cfg(doc)]
use crate::SoftRingPlugin;
use crate::SoftRingSystems;
use crate::body::RingStats;
use bevy::app::{App, FixedUpdate, Plugin};
use bevy::diagnostic::{Diagnostic, DiagnosticPath, Diagnostics, RegisterDiagnostic};
use bevy::ecs::intern::Interned;
use bevy::ecs::schedule::IntoScheduleConfigs;
use bevy::ecs::schedule::ScheduleLabel;
use bevy::prelude::{Query, Res, Resource};

/// Registers the diagnostics below and measures them every tick (in
/// [`SoftRingSystems::Last`], in `schedule`: the [`SoftRingPlugin`]'s,
/// default `FixedUpdate`). Read them from `DiagnosticsStore`, or log them
/// with Bevy's `LogDiagnosticsPlugin`.
#[derive(Debug, Clone, Copy)]
pub struct SoftRingDiagnosticsPlugin {
    /// The schedule the [`SoftRingPlugin`] runs in.
    pub schedule: Interned<dyn ScheduleLabel>,
}

impl Default for SoftRingDiagnosticsPlugin {
    fn default() -> Self {
        SoftRingDiagnosticsPlugin {
            schedule: FixedUpdate.intern(),
        }
    }
}

impl SoftRingDiagnosticsPlugin {
    /// Wall time of the `Step` set per tick, ms.
    pub const STEP_TIME: DiagnosticPath = DiagnosticPath::const_new("softring/step_time");
    /// Accepted substeps per ring per tick.
    pub const SUBSTEPS: DiagnosticPath = DiagnosticPath::const_new("softring/substeps");
    /// Rejected (and retried) substeps per tick, all rings.
    pub const REJECTIONS: DiagnosticPath = DiagnosticPath::const_new("softring/rejections");
    /// Newton iterations per solve (active-set round), all rings.
    pub const NEWTON_ITERATIONS: DiagnosticPath = DiagnosticPath::const_new("softring/newton_iterations");
    /// Rings and rods stepped.
    pub const BODIES: DiagnosticPath = DiagnosticPath::const_new("softring/bodies");
}

/// Wall time of this tick's `Step` set, s (written by the step system).
#[derive(Resource, Debug, Default, Clone, Copy)]
pub(crate) struct StepTime(pub(crate) f64);

impl Plugin for SoftRingDiagnosticsPlugin {
    fn build(&self, app: &mut App) {
        app.register_diagnostic(Diagnostic::new(Self::STEP_TIME).with_suffix(" ms"))
            .register_diagnostic(Diagnostic::new(Self::SUBSTEPS))
            .register_diagnostic(Diagnostic::new(Self::REJECTIONS))
            .register_diagnostic(Diagnostic::new(Self::NEWTON_ITERATIONS))
            .register_diagnostic(Diagnostic::new(Self::BODIES))
            .add_systems(self.schedule, measure.in_set(SoftRingSystems::Last));
    }
}

fn measure(step: Option<Res<StepTime>>, rings: Query<&RingStats>, mut diagnostics: Diagnostics) {
    let (mut bodies, mut accepted, mut rejected, mut iterations, mut solves) = (0, 0, 0, 0, 0);
    for s in &rings {
        bodies += 1;
        accepted += s.tick.accepted;
        rejected += s.tick.rejected;
        iterations += s.tick.newton_iterations;
        solves += s.tick.rounds;
    }
    let per = |a: usize, b: usize| if b > 0 { a as f64 / b as f64 } else { 0.0 };
    if let Some(step) = step {
        diagnostics.add_measurement(&SoftRingDiagnosticsPlugin::STEP_TIME, || 1e3 * step.0);
    }
    diagnostics.add_measurement(&SoftRingDiagnosticsPlugin::SUBSTEPS, || per(accepted, bodies));
    diagnostics.add_measurement(&SoftRingDiagnosticsPlugin::REJECTIONS, || rejected as f64);
    diagnostics.add_measurement(&SoftRingDiagnosticsPlugin::NEWTON_ITERATIONS, || {
        per(iterations, solves)
    });
    diagnostics.add_measurement(&SoftRingDiagnosticsPlugin::BODIES, || bodies as f64);
}
