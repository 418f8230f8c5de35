//! The plugin's components: a ring is one entity spawned from [`SoftRing`];
//! its solver data, node positions and statistics are required components.
//! Surfaces are entities with [`SoftSurface`].

use bevy::ecs::entity::Entity;
use bevy::math::DVec2;
use bevy::prelude::{Component, Reflect, ReflectComponent, ReflectDefault, Transform};
use softring::scene::{PressureLaw, Ring};
use softring::{BuildError, Damping, Simulation};

/// The pressure law of a ring's gas.
#[derive(Reflect, Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum GasLaw {
    /// Constant pressure.
    Constant,
    /// Isothermal ideal gas (`pressure` is p0 at the rest area).
    #[default]
    IdealGas,
}

/// Velocity damping, rate γ in 1/s (see [`softring::Damping`]).
#[derive(Reflect, Debug, Clone, Copy, PartialEq, Default)]
pub enum DampingModel {
    /// No damping.
    #[default]
    None,
    /// `−γ m v` (brakes flight too).
    Absolute(f64),
    /// `−γ m (v − v_cm)`.
    CenterOfMass(f64),
    /// Damps shape change only.
    Deformation(f64),
}

impl From<DampingModel> for Damping {
    fn from(d: DampingModel) -> Damping {
        match d {
            DampingModel::None => Damping::None,
            DampingModel::Absolute(g) => Damping::Absolute(g),
            DampingModel::CenterOfMass(g) => Damping::CenterOfMass(g),
            DampingModel::Deformation(g) => Damping::Deformation(g),
        }
    }
}

/// A soft ring: spawn this. SI units; defaults are the seed's ring
/// (32 nodes of a 0.15 m circle, rod radius 3.25 mm, E = 10 MPa,
/// ρ = 1000 kg/m³, no gas, no damping, at rest).
#[derive(Component, Reflect, Debug, Clone, PartialEq)]
#[reflect(Component, Default)]
#[require(RingBody, RingNodes, RingStats, Transform)]
pub struct SoftRing {
    /// Centre at spawn, m.
    pub center: DVec2,
    /// Radius, m.
    pub radius: f64,
    /// Node count.
    pub nodes: usize,
    /// Cross-section radius, m.
    pub rod_radius: f64,
    /// Young's modulus, Pa.
    pub youngs_modulus: f64,
    /// Density, kg/m³.
    pub density: f64,
    /// Pressure, N/m (0: no gas). Changing it at runtime re-pressurises the
    /// ring without resetting it.
    pub pressure: f64,
    /// The gas law.
    pub gas_law: GasLaw,
    /// Damping.
    pub damping: DampingModel,
    /// Initial velocity, m/s.
    pub velocity: DVec2,
    /// Initial spin, rad/s (counter-clockwise).
    pub angular_velocity: f64,
}

impl Default for SoftRing {
    fn default() -> Self {
        SoftRing {
            center: DVec2::ZERO,
            radius: 0.15,
            nodes: 32,
            rod_radius: 3.25e-3,
            youngs_modulus: 1e7,
            density: 1000.0,
            pressure: 0.0,
            gas_law: GasLaw::IdealGas,
            damping: DampingModel::None,
            velocity: DVec2::ZERO,
            angular_velocity: 0.0,
        }
    }
}

impl SoftRing {
    /// A ring of `nodes` nodes on a circle, otherwise the defaults.
    pub fn circle(center: DVec2, radius: f64, nodes: usize) -> SoftRing {
        SoftRing {
            center,
            radius,
            nodes,
            ..Default::default()
        }
    }

    /// With an ideal gas at `pressure` (N/m at the rest area).
    pub fn with_pressure(self, pressure: f64) -> SoftRing {
        SoftRing { pressure, ..self }
    }

    /// With this damping.
    pub fn with_damping(self, damping: DampingModel) -> SoftRing {
        SoftRing { damping, ..self }
    }

    /// With this initial velocity.
    pub fn with_velocity(self, velocity: DVec2) -> SoftRing {
        SoftRing { velocity, ..self }
    }

    /// The scene-file description of this ring.
    pub fn to_scene(&self) -> Ring {
        Ring {
            center: (self.center.x, self.center.y),
            radius: self.radius,
            nodes: self.nodes,
            rod_radius: self.rod_radius,
            youngs_modulus: self.youngs_modulus,
            density: self.density,
            pressure: self.pressure,
            pressure_law: match self.gas_law {
                GasLaw::Constant => PressureLaw::Constant,
                GasLaw::IdealGas => PressureLaw::IdealGas,
            },
            damping: self.damping.into(),
            velocity: (self.velocity.x, self.velocity.y),
            angular_velocity: self.angular_velocity,
            surfaces: None,
        }
    }

    /// Whether `other` differs in anything but the gas (which can change
    /// at runtime without rebuilding).
    pub(crate) fn same_body(&self, other: &SoftRing) -> bool {
        SoftRing {
            pressure: 0.0,
            gas_law: GasLaw::IdealGas,
            ..self.clone()
        } == SoftRing {
            pressure: 0.0,
            gas_law: GasLaw::IdealGas,
            ..other.clone()
        }
    }

    /// Whether `other` has the same rest shape (centre, radius, nodes), so
    /// that a material or damping change can keep the ring's motion.
    pub(crate) fn same_shape(&self, other: &SoftRing) -> bool {
        self.center == other.center && self.radius == other.radius && self.nodes == other.nodes
    }

    /// The ring a scene file describes.
    pub fn from_scene(r: &Ring) -> SoftRing {
        SoftRing {
            center: DVec2::new(r.center.0, r.center.1),
            radius: r.radius,
            nodes: r.nodes,
            rod_radius: r.rod_radius,
            youngs_modulus: r.youngs_modulus,
            density: r.density,
            pressure: r.pressure,
            gas_law: match r.pressure_law {
                PressureLaw::Constant => GasLaw::Constant,
                PressureLaw::IdealGas => GasLaw::IdealGas,
            },
            damping: match r.damping {
                Damping::None => DampingModel::None,
                Damping::Absolute(g) => DampingModel::Absolute(g),
                Damping::CenterOfMass(g) => DampingModel::CenterOfMass(g),
                Damping::Deformation(g) => DampingModel::Deformation(g),
            },
            velocity: DVec2::new(r.velocity.0, r.velocity.1),
            angular_velocity: r.angular_velocity,
        }
    }
}

/// Limits the surfaces a ring touches to these surface entities (without
/// it, a ring touches every [`SoftSurface`]). Changing it takes effect at
/// the next tick; contacts with surfaces no longer listed end.
#[derive(Component, Reflect, Debug, Default, Clone, PartialEq)]
#[reflect(Component, Default)]
pub struct RingSurfaces(pub Vec<Entity>);

/// A rigid surface: a half-plane, solid opposite `normal`.
#[derive(Component, Reflect, Debug, Clone, Copy, PartialEq)]
#[reflect(Component)]
pub struct SoftSurface {
    /// A point on the boundary, m.
    pub point: DVec2,
    /// Outward normal (normalised when used).
    pub normal: DVec2,
    /// Static friction μs.
    pub static_friction: f64,
    /// Dynamic friction μk.
    pub dynamic_friction: f64,
}

impl SoftSurface {
    /// Ground through the origin tilted by `angle` radians
    /// (counter-clockwise positive), with friction μ (static = dynamic).
    pub fn ground(angle: f64, mu: f64) -> SoftSurface {
        SoftSurface {
            point: DVec2::ZERO,
            normal: DVec2::new(-angle.sin(), angle.cos()),
            static_friction: mu,
            dynamic_friction: mu,
        }
    }

    pub(crate) fn to_solver(self) -> Result<softring::Surface, BuildError> {
        softring::Surface::half_plane(
            softring::Vec2::new(self.point.x, self.point.y),
            softring::Vec2::new(self.normal.x, self.normal.y),
            self.static_friction,
            self.dynamic_friction,
        )
    }
}

/// The solver data of a ring (required by [`SoftRing`]; built in
/// [`SoftRingSystems::Prepare`](crate::SoftRingSystems::Prepare)).
#[derive(Component, Reflect, Debug, Default)]
#[reflect(Component, Default)]
pub struct RingBody {
    /// Whether the last build failed (the ring is then not stepped until
    /// its `SoftRing` changes). A failed step never sets it: the ring is
    /// retried below `dt_min` and, if that fails too, recovered.
    pub failed: bool,
    #[reflect(ignore)]
    pub(crate) sim: Option<Box<Simulation>>,
    #[reflect(ignore)]
    pub(crate) built_from: Option<SoftRing>,
    /// Surface entity of each index of the simulation's surfaces.
    #[reflect(ignore)]
    pub(crate) surfaces: Vec<Entity>,
    /// Surfaces touched at the end of the last tick, with the impulse
    /// gathered since the contact started.
    #[reflect(ignore)]
    pub(crate) touching: Vec<(Entity, f64)>,
    /// Normal impulse per surface index in this tick.
    #[reflect(ignore)]
    pub(crate) tick_impulse: Vec<f64>,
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
    /// The surface list generation the simulation's surfaces were taken
    /// from, and whether through a [`RingSurfaces`] filter (`None`: not yet).
    #[reflect(ignore)]
    pub(crate) synced: Option<(u64, bool)>,
    /// Contact messages of this tick, found by the step (rings in
    /// parallel) and written in order by Writeback.
    #[reflect(ignore)]
    pub(crate) events: Vec<ContactEvent>,
    /// Counts the changes made through this component's methods: a pose
    /// the step staged is used by Writeback only if none came after it.
    #[reflect(ignore)]
    pub(crate) revision: u64,
    /// The pose and node positions the step left for Writeback.
    #[reflect(ignore)]
    pub(crate) staged: Staged,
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

    /// Adds `impulse` (N·s) to the whole ring: every node's velocity
    /// changes by impulse / M. False (and nothing changes) if the ring is
    /// not built or the impulse is not finite.
    pub fn apply_impulse(&mut self, impulse: DVec2) -> bool {
        if !impulse.is_finite() {
            return false;
        }
        self.revision += 1;
        let Some(sim) = self.sim.as_deref_mut() else {
            return false;
        };
        let dv = softring::Vec2::new(impulse.x, impulse.y) / sim.rod.total_mass();
        sim.state.velocities.iter_mut().for_each(|v| *v += dv);
        true
    }

    /// Adds `impulse` (N·s) to node `node`. False if not built, out of
    /// range or not finite.
    pub fn apply_node_impulse(&mut self, node: usize, impulse: DVec2) -> bool {
        if !impulse.is_finite() {
            return false;
        }
        self.revision += 1;
        let Some(sim) = self.sim.as_deref_mut() else {
            return false;
        };
        let Some(m) = sim.rod.masses().get(node).copied() else {
            return false;
        };
        sim.state.velocities[node] += softring::Vec2::new(impulse.x, impulse.y) / m;
        true
    }

    /// Sets a constant force (N) on node `node`, until changed. False if not
    /// built, out of range or not finite.
    pub fn set_node_force(&mut self, node: usize, force: DVec2) -> bool {
        if !force.is_finite() {
            return false;
        }
        self.revision += 1;
        let Some(sim) = self.sim.as_deref_mut() else {
            return false;
        };
        let Some(f) = sim.state.external_forces.get_mut(node) else {
            return false;
        };
        *f = softring::Vec2::new(force.x, force.y);
        true
    }

    /// Sets a constant total force (N) on the ring, spread over the nodes
    /// by mass (like gravity), until changed. False if not built or not
    /// finite.
    pub fn set_force(&mut self, force: DVec2) -> bool {
        if !force.is_finite() {
            return false;
        }
        self.revision += 1;
        let Some(sim) = self.sim.as_deref_mut() else {
            return false;
        };
        let total = sim.rod.total_mass();
        let f = softring::Vec2::new(force.x, force.y);
        for (ext, m) in sim.state.external_forces.iter_mut().zip(sim.rod.masses()) {
            *ext = f * (m / total);
        }
        true
    }

    /// Moves the whole ring by `offset` (m), keeping its shape and motion;
    /// its contacts end (they are found again in the next step). False if
    /// not built or not finite.
    pub fn translate(&mut self, offset: DVec2) -> bool {
        if !offset.is_finite() {
            return false;
        }
        self.revision += 1;
        let Some(sim) = self.sim.as_deref_mut() else {
            return false;
        };
        let d = softring::Vec2::new(offset.x, offset.y);
        sim.state.positions.iter_mut().for_each(|x| *x += d);
        sim.state.contacts.fill(softring::Contact::Free);
        sim.state.normal_forces.fill(0.0);
        true
    }

    /// Puts the ring back into its spawn state in the next `Prepare`.
    pub fn reset(&mut self) {
        self.revision += 1;
        self.built_from = None;
        self.reset_requested = true;
    }

    /// Mutable access, for runtime changes: external forces
    /// (`state.external_forces`), impulses (add to `state.velocities`),
    /// teleporting (shift `state.positions`), constraints. Values written
    /// here are not checked: a non-finite one fails the next step, and the
    /// ring is recovered (see [`RingRecovered`](crate::RingRecovered)).
    pub fn simulation_mut(&mut self) -> Option<&mut Simulation> {
        self.revision += 1;
        self.sim.as_deref_mut()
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
    /// The run's figures as the `softring` command reports them (first
    /// contact, highest centre of mass after it, smallest area ratio,
    /// largest impulse), over every accepted step.
    #[reflect(ignore)]
    pub summary: softring::summary::RingSummary,
}
