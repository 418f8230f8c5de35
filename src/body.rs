//! The components the plugin keeps for each ring (required by
//! [`SoftRing`](crate::SoftRing)): its solver data, the node positions
//! for rendering and the step statistics.

use crate::components::RingVelocity;
use bevy::ecs::entity::Entity;
use bevy::math::{DVec2, Quat, Vec2 as FVec2};
use bevy::prelude::{Component, Reflect, ReflectComponent, ReflectDefault};
use softring::Simulation;

/// The solver data of a ring (built in
/// [`SoftRingSystems::Prepare`](crate::SoftRingSystems::Prepare)).
#[derive(Component, Reflect, Debug, Default)]
#[reflect(Component, Default)]
pub struct RingBody {
    /// Whether the last build failed (the ring is then not stepped until
    /// one of its components changes). A failed step never sets it: the
    /// ring is retried below `dt_min` and, if that fails too, recovered.
    pub failed: bool,
    #[reflect(ignore)]
    pub(crate) sim: Option<Box<Simulation>>,
    /// The shape the simulation was built from.
    #[reflect(ignore)]
    pub(crate) shape: Option<crate::components::BuiltShape>,
    /// The pinned nodes: node, entity, offset in the entity's frame.
    #[reflect(ignore)]
    pub(crate) pins: Vec<(usize, Entity, DVec2)>,
    /// The spawn pose (position, angle) and motion, for [`RingBody::reset`].
    #[reflect(ignore)]
    pub(crate) spawn: Option<(DVec2, f64, RingVelocity)>,
    /// What Writeback last wrote to `Transform` and [`RingVelocity`]: a
    /// value that differs at the next Prepare was written by the user.
    #[reflect(ignore)]
    pub(crate) written: Option<Written>,
    /// Whether the external forces came from force components.
    #[reflect(ignore)]
    pub(crate) forced: bool,
    /// Rebuilt in this tick's Prepare.
    #[reflect(ignore)]
    pub(crate) rebuilt: bool,
    /// Surface entity of each index of the simulation's surfaces.
    #[reflect(ignore)]
    pub(crate) surfaces: Vec<Entity>,
    /// Surfaces touched at the end of the last tick, with the impulse
    /// gathered since the contact started.
    #[reflect(ignore)]
    pub(crate) touching: Vec<(Entity, f64)>,
    /// The contact impulses per surface index in this tick.
    #[reflect(ignore)]
    pub(crate) tick_impulse: Vec<SurfaceImpulse>,
    /// A step failure of this tick (time, reason), retried below dt_min.
    #[reflect(ignore)]
    pub(crate) failure: Option<(f64, String)>,
    /// A recovery of this tick (time, reason): the retry failed too.
    #[reflect(ignore)]
    pub(crate) recovered: Option<(f64, String)>,
    /// The last tick's node positions, for a recovery from a state with
    /// non-finite ones.
    #[reflect(ignore)]
    pub(crate) fallback: Vec<softring::Vec2>,
    #[reflect(ignore)]
    pub(crate) reset_requested: bool,
    /// The generation of the plugin's surface list the simulation's
    /// surfaces were taken from (`None`: not yet).
    #[reflect(ignore)]
    pub(crate) synced: Option<u64>,
    /// The region whose surfaces the ring was given this tick (`None`:
    /// every surface), see `crate::nearby`.
    #[reflect(ignore)]
    pub(crate) region: Option<softring::collider::Aabb>,
    /// Contact messages of this tick, found by the step (rings in
    /// parallel) and written in order by Writeback.
    #[reflect(ignore)]
    pub(crate) events: Vec<ContactEvent>,
    /// Counts the changes made through [`RingBody::simulation_mut`]: a pose
    /// the step staged is used by Writeback only if none came after it.
    #[reflect(ignore)]
    pub(crate) revision: u64,
    /// The revision the `Step` set last saw: a newer one (an edit since)
    /// wakes the ring (see `softring::sleep`).
    #[reflect(ignore)]
    pub(crate) seen_revision: u64,
    /// The pose and node positions the step left for Writeback.
    #[reflect(ignore)]
    pub(crate) staged: Staged,
    /// Stepped in this tick with other rings it may touch (see
    /// `crate::islands`), not alone.
    #[reflect(ignore)]
    pub(crate) in_island: bool,
    /// This tick's step statistics and largest contact force, until
    /// `finish` takes them in (`None`: not stepped yet).
    #[reflect(ignore)]
    pub(crate) tick_result: Option<(softring::AdvanceStats, f64)>,
    /// The box `[min x, max x, min y, max y]` of the ring's nodes over
    /// this tick's accepted steps.
    #[reflect(ignore)]
    pub(crate) sweep: [f64; 4],
    /// The coupling with the dynamic bodies it touches (see
    /// `crate::coupling`).
    #[reflect(ignore)]
    pub(crate) coupling: crate::coupling::RingCoupling,
}

/// What a ring's contacts with one surface gave it over a tick.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub(crate) struct SurfaceImpulse {
    /// The normal impulse, N·s (taken by the contact messages).
    pub(crate) normal: f64,
    /// The reaction impulse on the ring, N·s (taken by a dynamic body the
    /// surface belongs to, with the `avian` feature).
    pub(crate) linear: softring::Vec2,
    /// Its moment about the world origin, N·m·s.
    pub(crate) moment: f64,
}

/// Adds one accepted step's contact impulses (`state` after the step,
/// whose reactions and normal forces are the step's) to `impulses`, per
/// surface index.
pub(crate) fn add_impulses(impulses: &mut [SurfaceImpulse], state: &softring::RodState, dt: f64) {
    for (i, c) in state.contacts.iter().enumerate() {
        let Some(k) = c.surface() else { continue };
        let Some(s) = impulses.get_mut(k) else { continue };
        let j = (state.reactions[i] + state.friction_forces[i]) * dt;
        s.normal += state.normal_forces[i] * dt;
        s.linear += j;
        s.moment += state.positions[i].perp(&j);
    }
}

/// The pose and motion Writeback last wrote.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Written {
    pub(crate) translation: FVec2,
    pub(crate) rotation: Quat,
    pub(crate) velocity: RingVelocity,
}

/// A ring's pose at the end of its step, worked out while its data is
/// still in the stepping thread's cache.
#[derive(Debug, Clone, Default)]
pub(crate) struct Staged {
    /// The [`RingBody::revision`] it was made at (`None`: nothing staged).
    pub(crate) revision: Option<u64>,
    /// Centre of mass, m.
    pub(crate) center: DVec2,
    /// Best-fit rotation from the rest shape, rad.
    pub(crate) angle: f64,
    /// Rigid motion.
    pub(crate) velocity: RingVelocity,
    /// Node positions, m.
    pub(crate) positions: Vec<DVec2>,
}

/// A contact message waiting to be written.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum ContactEvent {
    /// Started touching the surface, with this tick's impulse.
    Started(Entity, f64),
    /// Stopped touching the surface, with the impulse over the contact.
    Ended(Entity, f64),
}

impl RingBody {
    /// The ring's simulation (rod, state, settings), once built.
    pub fn simulation(&self) -> Option<&Simulation> {
        self.sim.as_deref()
    }

    /// Puts the ring back at its spawn pose and motion, at rest shape, in
    /// the next `Prepare`.
    pub fn reset(&mut self) {
        self.revision += 1;
        self.reset_requested = true;
    }

    /// Puts a ring whose step failed at `time` back on its feet (see
    /// [`Simulation::recover`]; non-finite positions fall back on the last
    /// tick's `nodes`), its clock at `end`, its sweep grown to hold it, and
    /// the recovery noted for Writeback to report.
    pub(crate) fn recover(&mut self, nodes: &RingNodes, end: f64, time: f64, reason: String) {
        let Some(sim) = self.sim.as_deref_mut() else {
            return;
        };
        let fallback = (nodes.current.len() == sim.rod.nodes()).then(|| {
            self.fallback.clear();
            self.fallback
                .extend(nodes.current.iter().map(|p| softring::Vec2::new(p.x, p.y)));
            self.fallback.as_slice()
        });
        sim.recover(fallback);
        sim.state.time = end;
        self.sweep = softring::islands::grow(self.sweep, &sim.state.positions);
        self.recovered = Some((time, reason));
    }

    /// Puts the ring back at the start of the tick (`checkpoint`,
    /// `summary`) to be stepped again: this tick's impulses, failures and
    /// statistics forgotten.
    pub(crate) fn restart(
        &mut self,
        stats: &mut RingStats,
        checkpoint: &softring::Checkpoint,
        summary: &softring::summary::RingSummary,
    ) {
        let Some(sim) = self.sim.as_deref_mut() else {
            return;
        };
        sim.restore(checkpoint);
        self.sweep = softring::islands::bounds(&sim.state.positions);
        self.tick_impulse.fill(Default::default());
        self.failure = None;
        self.recovered = None;
        self.tick_result = None;
        stats.summary = *summary;
    }

    /// Ring steps taken in the last tick beyond the first to agree with
    /// the dynamic bodies it pushes (see the `avian` feature).
    pub fn coupling_iterations(&self) -> usize {
        self.coupling.iterations
    }

    /// Mutable access to the simulation, for what the components do not
    /// offer (node constraints, say). Values written here are not
    /// checked: a non-finite one fails the next step, and the ring is
    /// recovered (see [`RingRecovered`](crate::RingRecovered)). The
    /// external forces are [`RingForce`](crate::RingForce)'s and
    /// [`NodeForces`](crate::NodeForces)' while the ring has either.
    pub fn simulation_mut(&mut self) -> Option<&mut Simulation> {
        self.revision += 1;
        self.sim.as_deref_mut()
    }

    /// Wakes the ring if it sleeps (see [`softring::sleep`]); it may fall
    /// asleep again once it has been still for the settings' time.
    pub fn wake(&mut self) {
        if let Some(sim) = self.sim.as_deref_mut() {
            sim.wake();
        }
    }
}

/// Node positions of the last two ticks, for interpolated rendering, m.
#[derive(Component, Reflect, Debug, Default, Clone)]
#[reflect(Component, Default)]
pub struct RingNodes {
    /// At the previous tick.
    pub previous: Vec<DVec2>,
    /// At this tick.
    pub current: Vec<DVec2>,
    /// Centre of mass at the previous tick.
    pub previous_center: DVec2,
    /// Centre of mass at this tick.
    pub current_center: DVec2,
}

impl RingNodes {
    /// Node `i` at the fraction `alpha` of the way from the previous tick
    /// to this one (0 = previous, 1 = current), for rendering between ticks.
    pub fn interpolated(&self, i: usize, alpha: f64) -> DVec2 {
        self.previous[i].lerp(self.current[i], alpha)
    }

    /// The centre of mass at the fraction `alpha` between the two ticks.
    pub fn center(&self, alpha: f64) -> DVec2 {
        self.previous_center.lerp(self.current_center, alpha)
    }
}

/// Step statistics of a ring, cumulative since it was built.
#[derive(Component, Reflect, Debug, Default, Clone, Copy, PartialEq)]
#[reflect(Component, Default)]
pub struct RingStats {
    /// Simulated time, s.
    pub time: f64,
    /// Steps accepted.
    pub steps_accepted: usize,
    /// Steps rejected and retried.
    pub steps_rejected: usize,
    /// Newton iterations.
    pub newton_iterations: usize,
    /// Of those, the ones that factored a new Newton matrix (the others
    /// were chord iterations).
    pub factorizations: usize,
    /// Smallest dt of the last tick, s (its last substep may be clipped to
    /// land on the tick).
    pub last_dt_min: f64,
    /// Largest dt of the last tick, s: what the controller allowed.
    pub last_dt_max: f64,
    /// Largest contact impulse of the last tick, N·s.
    pub last_max_impulse: f64,
    /// Largest contact force of the last tick (a node's reaction impulse
    /// over its step), N.
    pub last_max_force: f64,
    /// Gas pressure, N/m.
    pub pressure: f64,
    /// Enclosed area over rest area.
    pub area_ratio: f64,
    /// Active-set rounds (Newton solves) over all accepted steps.
    pub rounds: usize,
    /// Whether the ring sleeps after the last tick (see
    /// [`softring::sleep`]; only with [`SolverSettings::sleeping`] set):
    /// it is not stepped until something disturbs it.
    ///
    /// [`SolverSettings::sleeping`]: softring::SolverSettings::sleeping
    pub sleeping: bool,
    /// The last tick's step statistics alone.
    #[reflect(ignore)]
    pub tick: softring::AdvanceStats,
    /// The run's figures as the `softring` command reports them (first
    /// contact, highest centre of mass after it, smallest area ratio,
    /// largest impulse), over every accepted step.
    #[reflect(ignore)]
    pub summary: softring::summary::RingSummary,
}
