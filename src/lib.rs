//! `bevy_softring`: soft inflatable rings for Bevy, simulated by the
//! [`softring`] solver.
//!
//! Add [`SoftRingPlugin`], spawn a [`SoftRing`] and a [`SoftSurface`]:
//!
//! ```no_run
//! use bevy::prelude::*;
//! use bevy_softring::prelude::*;
//!
//! App::new()
//!     .add_plugins((MinimalPlugins, SoftRingPlugin::default()))
//!     .add_systems(Startup, |mut commands: Commands| {
//!         commands.spawn(SoftRing::circle(DVec2::new(0.0, 1.0), 0.15, 32).with_pressure(10.0));
//!         commands.spawn(SoftSurface::ground(0.0, 0.5));
//!     })
//!     .run();
//! ```
//!
//! Each fixed tick runs the ordered sets [`SoftRingSystems`]: `Prepare`
//! (build new or changed rings), `Pressure` (runtime pressure changes),
//! `Contacts` (the surfaces each ring can touch), `Step` (adaptive substeps
//! covering exactly the fixed delta, rings in parallel) and `Writeback`
//! (Transform at the centre of mass with the mean rotation, node positions
//! for rendering, messages).
//!
//! Rings are stepped in parallel on Bevy's `ComputeTaskPool`. Bevy's default
//! `TaskPoolOptions` give compute what IO and async compute leave over: one
//! thread on a 2-core machine. With many rings, set
//! `TaskPoolOptions::compute.min_threads` to the core count (the tick
//! benchmark does: 1.8× the rings per tick on 2 cores).

mod components;
mod messages;
#[cfg(feature = "render")]
pub mod render;
mod systems;

pub use components::{
    DampingModel, GasLaw, RingBody, RingNodes, RingStats, RingSurfaces, SoftRing, SoftSurface,
};
pub use messages::{ContactEnded, ContactStarted, RingInvalid, RingRecovered, StepFailed};
pub use softring;

use bevy::app::{App, FixedUpdate, Plugin};
use bevy::ecs::intern::Interned;
use bevy::ecs::schedule::{IntoScheduleConfigs, ScheduleLabel, SystemSet};
use bevy::prelude::{Reflect, ReflectResource, Resource};

/// The common imports.
pub mod prelude {
    #[cfg(feature = "render")]
    pub use crate::render::{CameraFollow, RingMesh, SoftRingRenderPlugin};
    pub use crate::{
        ContactEnded, ContactStarted, RingBody, RingInvalid, RingNodes, RingRecovered, RingStats,
        RingSurfaces, SoftRing, SoftRingGravity, SoftRingPlugin, SoftRingSolver, SoftRingSystems,
        SoftSurface, StepFailed,
    };
    pub use crate::{DampingModel, GasLaw};
    pub use bevy::math::DVec2;
}

/// The ordered system sets of the plugin, in its schedule.
#[derive(SystemSet, Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum SoftRingSystems {
    /// Build the solver data of new or changed rings; report invalid ones.
    Prepare,
    /// Apply runtime pressure changes to the gas.
    Pressure,
    /// Gather the surfaces each ring can touch (keeping contact states).
    Contacts,
    /// Advance every ring over the schedule's delta (rings in parallel).
    Step,
    /// Write Transform, node positions and messages. (The step works out
    /// each stepped ring's figures while its data is in cache; a ring
    /// changed through its [`RingBody`] after the step has them worked out
    /// again here.)
    Writeback,
}

/// Gravity for all rings, m/s² (default (0, −9.81)).
#[derive(Resource, Reflect, Debug, Clone, Copy, PartialEq)]
#[reflect(Resource)]
pub struct SoftRingGravity(pub bevy::math::DVec2);

impl Default for SoftRingGravity {
    fn default() -> Self {
        SoftRingGravity(bevy::math::DVec2::new(0.0, -9.81))
    }
}

/// Solver settings for all rings (see [`softring::SolverSettings`]).
#[derive(Resource, Reflect, Debug, Clone, Copy, PartialEq)]
#[reflect(Resource)]
pub struct SoftRingSolver {
    /// Largest step, s.
    pub dt_max: f64,
    /// Smallest step, s.
    pub dt_min: f64,
    /// Contact impulse limit per step, N·s (≤ 0 turns it off).
    pub impulse_limit: f64,
    /// Newton tolerance relative to the weight.
    pub newton_tol: f64,
    /// Newton iteration cap.
    pub newton_max_iter: usize,
    /// θ of the implicit scheme, in [½, 1].
    pub theta: f64,
    /// Chord iterations reusing a factorised Newton matrix while they
    /// converge fast (see `softring::SolverSettings::jacobian_reuse`).
    pub jacobian_reuse: bool,
}

impl Default for SoftRingSolver {
    fn default() -> Self {
        let s = softring::SolverSettings::default();
        SoftRingSolver {
            dt_max: s.dt_max,
            dt_min: 1e-5,
            impulse_limit: s.impulse_limit.unwrap_or(0.0),
            newton_tol: s.newton_tol,
            newton_max_iter: s.newton_max_iter,
            theta: s.theta,
            jacobian_reuse: s.jacobian_reuse,
        }
    }
}

impl SoftRingSolver {
    /// The solver's settings.
    pub fn settings(&self) -> softring::SolverSettings {
        softring::SolverSettings {
            dt_max: self.dt_max,
            dt_min: self.dt_min,
            impulse_limit: (self.impulse_limit > 0.0).then_some(self.impulse_limit),
            newton_tol: self.newton_tol,
            newton_max_iter: self.newton_max_iter,
            theta: self.theta,
            jacobian_reuse: self.jacobian_reuse,
            ..Default::default()
        }
    }
}

impl From<softring::scene::Solver> for SoftRingSolver {
    fn from(s: softring::scene::Solver) -> SoftRingSolver {
        SoftRingSolver {
            dt_max: s.dt_max,
            dt_min: s.dt_min,
            impulse_limit: s.impulse_limit.unwrap_or(0.0),
            newton_tol: s.newton_tol,
            newton_max_iter: s.newton_max_iter,
            theta: s.theta,
            jacobian_reuse: s.jacobian_reuse,
        }
    }
}

/// Spawns a scene file's surfaces and rings (and sets gravity and the
/// solver settings from it); returns the ring entities in scene order.
/// Open rods are not spawned by the plugin yet: a scene with rods is an
/// error here.
pub fn spawn_scene(
    commands: &mut bevy::prelude::Commands,
    scene: &softring::scene::Scene,
) -> Result<Vec<bevy::ecs::entity::Entity>, softring::scene::SceneError> {
    scene.build()?;
    if !scene.rods.is_empty() {
        return Err(softring::scene::SceneError::Invalid {
            path: "rods".into(),
            message: "are not supported by the Bevy plugin yet (rings only)".into(),
        });
    }
    commands.insert_resource(SoftRingGravity(bevy::math::DVec2::new(
        scene.gravity.0,
        scene.gravity.1,
    )));
    commands.insert_resource(SoftRingSolver::from(scene.solver));
    let mut surfaces = Vec::with_capacity(scene.surfaces.len());
    for s in &scene.surfaces {
        let softring::scene::SurfaceSpec::HalfPlane {
            point,
            normal,
            static_friction,
            dynamic_friction,
        } = *s;
        surfaces.push(
            commands
                .spawn(SoftSurface {
                    point: bevy::math::DVec2::new(point.0, point.1),
                    normal: bevy::math::DVec2::new(normal.0, normal.1),
                    static_friction,
                    dynamic_friction,
                })
                .id(),
        );
    }
    Ok(scene
        .rings
        .iter()
        .map(|r| {
            let mut ring = commands.spawn(SoftRing::from_scene(r));
            if let Some(touched) = &r.surfaces {
                ring.insert(RingSurfaces(touched.iter().map(|&k| surfaces[k]).collect()));
            }
            ring.id()
        })
        .collect())
}

/// The plugin. Its systems run in `schedule` (default [`FixedUpdate`]), in
/// the order of [`SoftRingSystems`].
pub struct SoftRingPlugin {
    /// The schedule the systems run in.
    pub schedule: Interned<dyn ScheduleLabel>,
}

impl Default for SoftRingPlugin {
    fn default() -> Self {
        SoftRingPlugin {
            schedule: FixedUpdate.intern(),
        }
    }
}

impl SoftRingPlugin {
    /// Runs the plugin's systems in `schedule`.
    pub fn in_schedule(schedule: impl ScheduleLabel) -> Self {
        SoftRingPlugin {
            schedule: schedule.intern(),
        }
    }
}

impl Plugin for SoftRingPlugin {
    fn build(&self, app: &mut App) {
        app.init_resource::<SoftRingGravity>()
            .init_resource::<SoftRingSolver>()
            .register_type::<SoftRingGravity>()
            .register_type::<SoftRingSolver>()
            .register_type::<SoftRing>()
            .register_type::<RingSurfaces>()
            .register_type::<SoftSurface>()
            .register_type::<RingBody>()
            .register_type::<RingNodes>()
            .register_type::<RingStats>()
            .add_message::<ContactStarted>()
            .add_message::<ContactEnded>()
            .add_message::<StepFailed>()
            .add_message::<RingRecovered>()
            .add_message::<RingInvalid>()
            .configure_sets(
                self.schedule,
                (
                    SoftRingSystems::Prepare,
                    SoftRingSystems::Pressure,
                    SoftRingSystems::Contacts,
                    SoftRingSystems::Step,
                    SoftRingSystems::Writeback,
                )
                    .chain(),
            )
            .add_systems(self.schedule, systems::prepare.in_set(SoftRingSystems::Prepare))
            .add_systems(self.schedule, systems::pressure.in_set(SoftRingSystems::Pressure))
            .add_systems(self.schedule, systems::contacts.in_set(SoftRingSystems::Contacts))
            .add_systems(self.schedule, systems::step.in_set(SoftRingSystems::Step))
            .add_systems(
                self.schedule,
                systems::writeback.in_set(SoftRingSystems::Writeback),
            );
    }
}
