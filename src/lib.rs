//! `bevy_softring`: soft inflatable rings for Bevy, simulated by the
//! [`softring`] solver.
//!
//! Add [`SoftRingPlugin`], spawn a [`SoftRing`] (its rest shape) with a
//! `Transform` (its pose) and whatever else it needs ([`RingGas`],
//! [`RingMaterial`], [`RingVelocity`], …), and a [`SoftSurface`]:
//!
//! ```
//! use bevy::prelude::*;
//! use bevy_softring::prelude::*;
//!
//! let mut app = App::new();
//! app.add_plugins((MinimalPlugins, SoftRingPlugin::default()))
//!     .add_systems(Startup, |mut commands: Commands| {
//!         commands.spawn((
//!             SoftRing::circle(0.15, 32),
//!             RingGas::ideal(10.0),
//!             Transform::from_xyz(0.0, 1.0, 0.0),
//!         ));
//!         commands.spawn(SoftSurface::ground(0.0, 0.5));
//!     });
//! # app.insert_resource(Time::<Fixed>::from_hz(64.0));
//! # app.insert_resource(bevy::time::TimeUpdateStrategy::ManualDuration(
//! #     std::time::Duration::from_secs_f64(1.0 / 64.0)));
//! # for _ in 0..16 { app.update(); }
//! # let mut q = app.world_mut().query::<(&Transform, &RingVelocity)>();
//! # let (t, v) = q.single(app.world()).unwrap();
//! # assert!(t.translation.y < 0.95 && v.linear.y < -1.0, "{t:?} {v:?}");
//! ```
//!
//! Each fixed tick runs the ordered sets [`SoftRingSystems`]: `First`
//! (empty, for users), `Prepare` (build new or edited rings; take written
//! `Transform`s, velocities, forces and impulses over), `Pressure`
//! (runtime gas changes), `Contacts` (the surfaces each ring can touch),
//! `Step` (adaptive substeps covering exactly the fixed delta, rings in
//! parallel), `Writeback` (`Transform` at the centre of mass with the mean
//! rotation, [`RingVelocity`], node positions for rendering, messages) and
//! `Last` (empty, for users).
//!
//! Rings are stepped in parallel on Bevy's `ComputeTaskPool`. Bevy's default
//! `TaskPoolOptions` give compute what IO and async compute leave over: one
//! thread on a 2-core machine. With many rings, set
//! `TaskPoolOptions::compute.min_threads` to the core count (the tick
//! benchmark does: 1.8× the rings per tick on 2 cores).

#![warn(missing_docs)]

#[cfg(feature = "avian")]
mod avian;
/// The avian2d this plugin's `avian` feature builds on (its colliders are
/// surfaces rings touch; see the README).
#[cfg(feature = "avian")]
pub use avian2d;
mod body;
mod colliders;
mod components;
mod coupling;
#[cfg(feature = "render")]
pub mod debug;
mod diagnostics;
mod islands;
mod messages;
mod nearby;
mod prepare;
#[cfg(feature = "render")]
pub mod render;
mod systems;

pub use body::{RingBody, RingNodes, RingStats};
pub use colliders::{ColliderFriction, ColliderVelocity, SoftCollider};
pub use components::{
    NodeForces, NodeImpulses, NodePins, RingCollision, RingDamping, RingForce, RingGas, RingImpulse,
    RingMaterial, RingSleepingDisabled, RingSurfaces, RingVelocity, SoftRing, SoftRod, SoftSurface,
};
pub use diagnostics::SoftRingDiagnosticsPlugin;
pub use islands::RingContacts;
pub use messages::{
    ContactEnded, ContactStarted, RingInvalid, RingRecovered, RingsSeparated, RingsTouched, StepFailed,
};
pub use softring;

use bevy::app::{App, FixedUpdate, Plugin};
use bevy::ecs::intern::Interned;
use bevy::ecs::schedule::{IntoScheduleConfigs, ScheduleLabel, SystemSet};
use bevy::math::DVec2;
use bevy::prelude::{Deref, DerefMut, Reflect, ReflectDefault, ReflectResource, Resource, Transform};

// The README's Rust snippets are doc tests (the drawing one needs the
// `render` feature, which a workspace test run has).
#[cfg(all(doctest, feature = "render"))]
#[doc = include_str!("../README.md")]
struct ReadmeDoctests;

/// The common imports.
pub mod prelude {
    #[cfg(feature = "render")]
    pub use crate::debug::{SoftRingDebugConfig, SoftRingDebugPlugin};
    #[cfg(feature = "render")]
    pub use crate::render::{CameraFollow, RingMesh, RodMesh, SoftRingRenderPlugin};
    pub use crate::{
        ColliderFriction, ColliderVelocity, ContactEnded, ContactStarted, NodeForces, NodeImpulses, NodePins,
        RingBody, RingCollision, RingContacts, RingDamping, RingForce, RingGas, RingImpulse, RingInvalid,
        RingMaterial, RingNodes, RingRecovered, RingSleepingDisabled, RingStats, RingSurfaces, RingVelocity,
        RingsSeparated, RingsTouched, SoftCollider, SoftRing, SoftRingDiagnosticsPlugin, SoftRingGravity,
        SoftRingPlugin, SoftRingSolver, SoftRingSystems, SoftRod, SoftSurface, StepFailed,
    };
    pub use bevy::math::DVec2;
    pub use softring::{Damping, LinearSolverKind, Material, Pressure, Sleeping, SolverSettings};
}

/// The ordered system sets of the plugin, in its schedule.
#[derive(SystemSet, Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum SoftRingSystems {
    /// Empty: for user systems that run before the rings' (spawning,
    /// writing components).
    First,
    /// Build the solver data of new or edited rings (reporting invalid
    /// ones); take written `Transform`s, [`RingVelocity`], forces and
    /// impulses over.
    Prepare,
    /// Apply runtime [`RingGas`] changes to the gas.
    Pressure,
    /// Gather the surfaces each ring can touch (keeping contact states).
    Contacts,
    /// Advance every ring over the schedule's delta (rings in parallel).
    Step,
    /// Write `Transform`, [`RingVelocity`], node positions and messages.
    /// (The step works out each stepped ring's figures while its data is in
    /// cache; a ring changed through [`RingBody::simulation_mut`] after the
    /// step has them worked out again here.)
    Writeback,
    /// Empty: for user systems that read this tick's results.
    Last,
}

/// Gravity for all rings, m/s² (default (0, −9.81)).
#[derive(Resource, Reflect, Debug, Clone, Copy, PartialEq)]
#[reflect(Resource)]
pub struct SoftRingGravity(pub DVec2);

impl Default for SoftRingGravity {
    fn default() -> Self {
        SoftRingGravity(DVec2::new(0.0, -9.81))
    }
}

/// Solver settings for all rings: the solver's own [`SolverSettings`]
/// (the same type and defaults as the library and the scene files'
/// `solver` block). Edits take effect at the next tick.
///
/// [`SolverSettings`]: softring::SolverSettings
#[derive(Resource, Reflect, Debug, Clone, Copy, PartialEq, Default, Deref, DerefMut)]
#[reflect(Resource, Default)]
pub struct SoftRingSolver(pub softring::SolverSettings);

/// Spawns a scene file's surfaces, rings and rods (and sets gravity and
/// the solver settings from it); returns the body entities in the order of
/// [`Scene::build`](softring::scene::Scene::build): rings, then rods.
/// Each ring is a [`SoftRing`] with its [`RingMaterial`], [`RingGas`],
/// [`RingDamping`], [`RingVelocity`], [`RingCollision`] and a `Transform` at its centre
/// (`Transform` is f32: a centre that f32 does not hold exactly is rounded
/// to it); each rod a [`SoftRod`] through its points (identity
/// `Transform`) with its clamps, and its loads as [`NodeForces`].
pub fn spawn_scene(
    commands: &mut bevy::prelude::Commands,
    scene: &softring::scene::Scene,
) -> Result<Vec<bevy::ecs::entity::Entity>, softring::scene::SceneError> {
    scene.build()?;
    commands.insert_resource(SoftRingGravity(DVec2::new(scene.gravity.0, scene.gravity.1)));
    commands.insert_resource(SoftRingSolver(scene.solver));
    let surfaces: Vec<_> = scene
        .build_surfaces()?
        .into_iter()
        .map(|s| colliders::spawn_surface(commands, s))
        .collect();
    let touching = |touched: &Option<Vec<usize>>| {
        touched
            .as_ref()
            .map(|t| RingSurfaces(t.iter().map(|&k| surfaces[k]).collect()))
    };
    let rings = scene
        .rings
        .iter()
        .map(|r| {
            let mut ring = commands.spawn((
                SoftRing::circle(r.radius, r.nodes),
                RingMaterial(r.material()),
                RingGas(r.gas()),
                RingDamping(r.damping),
                RingVelocity {
                    linear: DVec2::new(r.velocity.0, r.velocity.1),
                    angular: r.angular_velocity,
                },
                Transform::from_xyz(r.center.0 as f32, r.center.1 as f32, 0.0),
                collision(r.friction, r.collision_groups, r.collides_with),
            ));
            if let Some(only) = touching(&r.surfaces) {
                ring.insert(only);
            }
            ring.id()
        })
        .collect::<Vec<_>>();
    let rods = scene.rods.iter().map(|r| {
        commands
            .spawn((
                SoftRod {
                    points: r.points.iter().map(|&(x, y)| DVec2::new(x, y)).collect(),
                    clamped: r.clamped.clone(),
                },
                RingMaterial(r.material()),
                RingDamping(r.damping),
                RingVelocity::linear(DVec2::new(r.velocity.0, r.velocity.1)),
                NodeForces(r.loads.iter().map(|&(k, (x, y))| (k, DVec2::new(x, y))).collect()),
                collision(r.friction, r.collision_groups, r.collides_with),
            ))
            .id()
    });
    Ok(rings.into_iter().chain(rods).collect())
}

/// A scene body's friction against other bodies and its layers.
fn collision(friction: f64, memberships: u32, filters: u32) -> RingCollision {
    RingCollision {
        friction,
        layers: softring::CollisionLayers { memberships, filters },
    }
}

/// The plugin. Its systems run in `schedule` (default [`FixedUpdate`]), in
/// the order of [`SoftRingSystems`].
#[derive(Debug, Clone, Copy)]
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
            .init_resource::<diagnostics::StepTime>()
            .init_resource::<SoftRingSolver>()
            .register_type::<SoftRingGravity>()
            .register_type::<SoftRingSolver>()
            .register_type::<SoftRing>()
            .register_type::<RingMaterial>()
            .register_type::<RingGas>()
            .register_type::<RingDamping>()
            .register_type::<RingCollision>()
            .register_type::<RingVelocity>()
            .register_type::<RingForce>()
            .register_type::<NodeForces>()
            .register_type::<RingImpulse>()
            .register_type::<NodeImpulses>()
            .register_type::<SoftRod>()
            .register_type::<NodePins>()
            .register_type::<RingSurfaces>()
            .register_type::<RingSleepingDisabled>()
            .register_type::<SoftSurface>()
            .register_type::<SoftCollider>()
            .register_type::<ColliderFriction>()
            .register_type::<ColliderVelocity>()
            .register_type::<RingBody>()
            .register_type::<RingNodes>()
            .register_type::<RingStats>()
            .add_message::<ContactStarted>()
            .add_message::<ContactEnded>()
            .add_message::<StepFailed>()
            .add_message::<RingRecovered>()
            .add_message::<RingInvalid>()
            .add_message::<RingsTouched>()
            .add_message::<RingsSeparated>()
            .init_resource::<RingContacts>()
            .init_resource::<nearby::Colliders>()
            .init_resource::<coupling::DynamicBodies>()
            .configure_sets(
                self.schedule,
                (
                    SoftRingSystems::First,
                    SoftRingSystems::Prepare,
                    SoftRingSystems::Pressure,
                    SoftRingSystems::Contacts,
                    SoftRingSystems::Step,
                    SoftRingSystems::Writeback,
                    SoftRingSystems::Last,
                )
                    .chain(),
            )
            .add_systems(
                self.schedule,
                (
                    prepare::prepare::<SoftRing>,
                    prepare::prepare::<SoftRod>,
                    prepare::motion,
                    prepare::pins,
                    prepare::collision,
                )
                    .chain()
                    .in_set(SoftRingSystems::Prepare),
            )
            .add_systems(self.schedule, prepare::pressure.in_set(SoftRingSystems::Pressure))
            .add_systems(self.schedule, nearby::contacts.in_set(SoftRingSystems::Contacts))
            .add_systems(self.schedule, systems::step.in_set(SoftRingSystems::Step))
            .add_systems(
                self.schedule,
                (systems::writeback, islands::messages, colliders::move_kinematic)
                    .in_set(SoftRingSystems::Writeback),
            );
        #[cfg(feature = "avian")]
        avian::build(app, self.schedule);
    }
}
