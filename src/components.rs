//! The components a user writes: a ring is an entity with a [`SoftRing`]
//! (its rest shape) and a `Transform` (its pose); the rest is required and
//! defaulted (the seed's material, no gas, no damping, at rest) and can be
//! given at spawn or written at any time. Surfaces are entities with
//! [`SoftSurface`].

use crate::body::{RingBody, RingNodes, RingStats};
use bevy::ecs::entity::Entity;
use bevy::math::DVec2;
use bevy::prelude::{Component, Deref, DerefMut, Reflect, ReflectComponent, ReflectDefault, Transform};
use softring::{BuildError, Damping, Material, Pressure, Rod, Vec2};

/// A soft ring's rest shape, in the entity's local frame: spawn this with a
/// `Transform` (translation and rotation about z give the spawn pose). The
/// ring's `Transform` then follows its centre of mass and its best-fit
/// rotation from the rest shape.
///
/// Editing the shape at runtime rebuilds the ring at its current pose and
/// velocity (its deformation is lost); editing [`RingMaterial`],
/// [`RingDamping`] or [`RingGas`] keeps its motion.
#[derive(Component, Reflect, Debug, Clone, PartialEq)]
#[reflect(Component, Default)]
#[require(
    RingMaterial,
    RingGas,
    RingDamping,
    RingVelocity,
    RingBody,
    RingNodes,
    RingStats,
    Transform
)]
pub enum SoftRing {
    /// A regular polygon of `nodes` nodes inscribed in a circle of
    /// `radius` (m) about the local origin, node 0 on the local +x axis.
    Circle {
        /// Radius, m.
        radius: f64,
        /// Node count (≥ 3).
        nodes: usize,
    },
    /// Any closed polyline through these local points, m (counter-clockwise
    /// or clockwise, not crossing itself). The `Transform` follows the
    /// centre of mass: give the points about it to keep the `Transform`
    /// where it was spawned.
    Polyline(Vec<DVec2>),
}

impl Default for SoftRing {
    /// The seed's ring: 32 nodes on a circle of 0.15 m.
    fn default() -> Self {
        SoftRing::Circle {
            radius: 0.15,
            nodes: 32,
        }
    }
}

impl SoftRing {
    /// A ring of `nodes` nodes on a circle of `radius` m.
    pub fn circle(radius: f64, nodes: usize) -> SoftRing {
        SoftRing::Circle { radius, nodes }
    }

    /// A ring through these local points, m.
    pub fn polyline(points: impl IntoIterator<Item = DVec2>) -> SoftRing {
        SoftRing::Polyline(points.into_iter().collect())
    }

    /// The validated rod of this shape in its local frame, with a material,
    /// gas and damping.
    pub fn rod(&self, material: Material, gas: Pressure, damping: Damping) -> Result<Rod, BuildError> {
        let rod = match self {
            SoftRing::Circle { radius, nodes } => Rod::circle(Vec2::zeros(), *radius, *nodes, material)?,
            SoftRing::Polyline(points) => {
                let points: Vec<Vec2> = points.iter().map(|p| Vec2::new(p.x, p.y)).collect();
                Rod::ring(&points, material)?
            }
        };
        rod.with_pressure(gas)?.with_damping(damping)
    }
}

/// An open rod (a rope, hair, an antenna): spawn this with a `Transform`
/// like a [`SoftRing`]. Its rest shape is any polyline in the entity's
/// local frame; `clamped` nodes stay where they spawn, and [`NodePins`]
/// carry nodes with other entities. It touches surfaces like a ring, has
/// no gas, and takes the same [`RingMaterial`], [`RingDamping`],
/// [`RingVelocity`], force and impulse components. (An entity is a ring or
/// a rod, not both.)
#[derive(Component, Reflect, Debug, Clone, PartialEq, Default)]
#[reflect(Component, Default)]
#[require(
    RingMaterial,
    RingDamping,
    RingVelocity,
    RingBody,
    RingNodes,
    RingStats,
    Transform
)]
pub struct SoftRod {
    /// Node positions of the rest shape in the local frame, m (≥ 3 nodes).
    pub points: Vec<DVec2>,
    /// Nodes fixed where they spawn (a clamped end fixes two).
    pub clamped: Vec<usize>,
}

impl SoftRod {
    /// A straight rod of `nodes` nodes from `from` to `to` (local frame).
    pub fn straight(from: DVec2, to: DVec2, nodes: usize) -> SoftRod {
        let step = (to - from) / (nodes.max(2) - 1) as f64;
        SoftRod {
            points: (0..nodes).map(|k| from + k as f64 * step).collect(),
            clamped: Vec::new(),
        }
    }

    /// With these nodes clamped.
    pub fn with_clamped(self, clamped: impl IntoIterator<Item = usize>) -> SoftRod {
        SoftRod {
            clamped: clamped.into_iter().collect(),
            ..self
        }
    }
}

/// Pins nodes of a rod or ring to other entities: `(node, entity)`. A
/// pinned node keeps the offset it has in the entity's frame (its
/// `Transform`: use it on top-level entities) when the pin is first seen,
/// and is carried with the entity: over each tick it moves at the velocity
/// that brings it to the entity's pose at the tick's end. Removing an
/// entry frees the node; a pin to a despawned entity holds the node still.
#[derive(Component, Reflect, Debug, Clone, PartialEq, Default)]
#[reflect(Component, Default)]
pub struct NodePins(pub Vec<(usize, Entity)>);

/// The rod's material (required by [`SoftRing`]; default
/// [`Material::SEED`]). Editing it keeps the ring's motion.
#[derive(Component, Reflect, Debug, Clone, Copy, PartialEq, Deref, DerefMut)]
#[reflect(Component, Default)]
pub struct RingMaterial(pub Material);

impl Default for RingMaterial {
    fn default() -> Self {
        RingMaterial::SEED
    }
}

impl RingMaterial {
    /// The seed's ring: E = 10 MPa, ρ = 1000 kg/m³, rod radius 3.25 mm.
    pub const SEED: RingMaterial = RingMaterial(Material::SEED);
    /// Soft silicone rubber: E = 1 MPa, ρ = 1100 kg/m³ (see [`Material::SILICONE`]).
    pub const SILICONE: RingMaterial = RingMaterial(Material::SILICONE);
    /// Very soft foam: E = 0.1 MPa, ρ = 300 kg/m³ (see [`Material::FOAM`]).
    pub const FOAM: RingMaterial = RingMaterial(Material::FOAM);
}

/// The gas inside the ring (required by [`SoftRing`]; default none), N/m.
/// Writable at runtime: the ring is re-pressurised in place (an ideal gas
/// takes `C = p0·A0`); a pressure that is negative, not finite, or constant
/// beyond what the rod holds is refused with a
/// [`RingInvalid`](crate::RingInvalid) and the gas stays as it was.
#[derive(Component, Reflect, Debug, Clone, Copy, PartialEq, Default, Deref, DerefMut)]
#[reflect(Component, Default)]
pub struct RingGas(pub Pressure);

impl RingGas {
    /// No gas.
    pub const NONE: RingGas = RingGas(Pressure::None);

    /// An isothermal ideal gas at `p0` N/m at the rest area.
    pub fn ideal(p0: f64) -> RingGas {
        RingGas(Pressure::IdealGas(p0))
    }

    /// A constant pressure, N/m.
    pub fn constant(pressure: f64) -> RingGas {
        RingGas(Pressure::Constant(pressure))
    }
}

/// Velocity damping (required by [`SoftRing`]; default none). Editing it
/// keeps the ring's motion.
#[derive(Component, Reflect, Debug, Clone, Copy, PartialEq, Default, Deref, DerefMut)]
#[reflect(Component, Default)]
pub struct RingDamping(pub Damping);

/// How a ring touches other rings (optional; without it, friction
/// [`softring::rod::DEFAULT_RING_FRICTION`] and every layer): its friction
/// coefficient against other rings (two rings use the smaller of theirs)
/// and its collision layers (as avian's `CollisionLayers`: two rings touch
/// if each one's memberships meet the other's filters).
#[derive(Component, Reflect, Debug, Clone, Copy, PartialEq)]
#[reflect(Component, Default)]
pub struct RingCollision {
    /// Coulomb friction coefficient against other rings.
    pub friction: f64,
    /// Memberships and filters.
    #[reflect(ignore)]
    pub layers: softring::CollisionLayers,
}

impl Default for RingCollision {
    fn default() -> Self {
        RingCollision {
            friction: softring::rod::DEFAULT_RING_FRICTION,
            layers: softring::CollisionLayers::ALL,
        }
    }
}

impl RingCollision {
    /// A ring that touches no other ring.
    pub const GHOST: RingCollision = RingCollision {
        friction: softring::rod::DEFAULT_RING_FRICTION,
        layers: softring::CollisionLayers::NONE,
    };
}

/// The ring's rigid motion: centre-of-mass velocity (m/s) and angular
/// velocity about the centre of mass (rad/s, counter-clockwise), `ω = L/I`.
///
/// At spawn it is the initial motion. After every tick it holds the ring's
/// motion; writing it changes the ring's rigid motion at the next tick and
/// keeps its deformation (the nodes' velocities relative to the rigid
/// motion).
#[derive(Component, Reflect, Debug, Clone, Copy, PartialEq, Default)]
#[reflect(Component, Default)]
pub struct RingVelocity {
    /// Centre-of-mass velocity, m/s.
    pub linear: DVec2,
    /// Angular velocity, rad/s.
    pub angular: f64,
}

impl RingVelocity {
    /// A translation at `linear` m/s, no spin.
    pub fn linear(linear: DVec2) -> RingVelocity {
        RingVelocity { linear, angular: 0.0 }
    }
}

/// A persistent force on the whole ring, N, spread over the nodes by mass
/// (like gravity: it accelerates the centre of mass by F/M and turns
/// nothing). Stays until changed or removed.
#[derive(Component, Reflect, Debug, Clone, Copy, PartialEq, Default)]
#[reflect(Component, Default)]
pub struct RingForce(pub DVec2);

/// Persistent forces on single nodes, N: `(node, force)`, added to
/// [`RingForce`]. Stay until changed or removed; an entry naming a node
/// the ring does not have is reported and skipped.
#[derive(Component, Reflect, Debug, Clone, PartialEq, Default)]
#[reflect(Component, Default)]
pub struct NodeForces(pub Vec<(usize, DVec2)>);

/// A one-shot impulse on the whole ring, applied at the start of the next
/// tick and then reset to zero: the momentum changes by `linear` (N·s) and
/// the angular momentum about the centre of mass by `angular` (N·m·s).
#[derive(Component, Reflect, Debug, Clone, Copy, PartialEq, Default)]
#[reflect(Component, Default)]
pub struct RingImpulse {
    /// Linear impulse, N·s.
    pub linear: DVec2,
    /// Angular impulse about the centre of mass, N·m·s.
    pub angular: f64,
}

impl RingImpulse {
    /// A linear impulse, N·s.
    pub fn linear(linear: DVec2) -> RingImpulse {
        RingImpulse { linear, angular: 0.0 }
    }
}

/// One-shot impulses on single nodes, N·s: `(node, impulse)`, applied at
/// the start of the next tick and then cleared.
#[derive(Component, Reflect, Debug, Clone, PartialEq, Default)]
#[reflect(Component, Default)]
pub struct NodeImpulses(pub Vec<(usize, DVec2)>);

/// Keeps a ring awake when [`SolverSettings::sleeping`] lets the others
/// sleep (avian's `SleepingDisabled`): a ring the game watches closely,
/// say. Removing it lets the ring fall asleep once still.
///
/// [`SolverSettings::sleeping`]: softring::SolverSettings::sleeping
#[derive(Component, Reflect, Debug, Clone, Copy, PartialEq, Default)]
#[reflect(Component, Default)]
pub struct RingSleepingDisabled;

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

/// The component a build error is about, for its message: the material's
/// fields belong to [`RingMaterial`], the pressure to [`RingGas`], the
/// damping rate to [`RingDamping`], the rest to the shape (`shape`).
pub(crate) fn component_of(e: &BuildError, shape: &'static str) -> &'static str {
    match e.field() {
        Some("youngs_modulus" | "density" | "rod_radius") => "RingMaterial",
        Some("pressure") => "RingGas",
        Some("damping") => "RingDamping",
        _ => shape,
    }
}

/// A rest shape the plugin builds a body from: [`SoftRing`] or [`SoftRod`].
pub(crate) trait RestShape: Component + Clone + PartialEq + Into<BuiltShape> {
    /// The component's name, for messages.
    const NAME: &'static str;

    /// The validated rod in the local frame.
    fn build_rod(&self, material: Material, gas: Pressure, damping: Damping) -> Result<Rod, BuildError>;

    /// Constrains a newly built state (clamps).
    fn constrain(&self, state: &mut softring::RodState) -> Result<(), BuildError>;
}

/// The shape a body was built from.
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum BuiltShape {
    Ring(SoftRing),
    Rod(SoftRod),
}

impl From<SoftRing> for BuiltShape {
    fn from(s: SoftRing) -> BuiltShape {
        BuiltShape::Ring(s)
    }
}

impl From<SoftRod> for BuiltShape {
    fn from(s: SoftRod) -> BuiltShape {
        BuiltShape::Rod(s)
    }
}

impl RestShape for SoftRing {
    const NAME: &'static str = "SoftRing";

    fn build_rod(&self, material: Material, gas: Pressure, damping: Damping) -> Result<Rod, BuildError> {
        self.rod(material, gas, damping)
    }

    fn constrain(&self, _: &mut softring::RodState) -> Result<(), BuildError> {
        Ok(())
    }
}

impl RestShape for SoftRod {
    const NAME: &'static str = "SoftRod";

    fn build_rod(&self, material: Material, gas: Pressure, damping: Damping) -> Result<Rod, BuildError> {
        let points: Vec<Vec2> = self.points.iter().map(|p| Vec2::new(p.x, p.y)).collect();
        Rod::open(&points, material)?
            .with_pressure(gas)?
            .with_damping(damping)
    }

    fn constrain(&self, state: &mut softring::RodState) -> Result<(), BuildError> {
        self.clamped.iter().try_for_each(|&node| state.clamp(node))
    }
}
