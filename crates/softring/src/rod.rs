//! The rod model: rest geometry, material, pressure law and damping
//! (DESIGN §2). Built once, validated, immutable while stepping.

use crate::error::BuildError;
pub(crate) use crate::error::{finite, non_negative, positive};
use crate::math::{Vec2, cross, first_crossing, polygon_area};

/// Material of the rod's circular cross-section.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "bevy_reflect", derive(bevy_reflect::Reflect))]
pub struct Material {
    /// Young's modulus E, Pa.
    pub youngs_modulus: f64,
    /// Density ρ, kg/m³.
    pub density: f64,
    /// Cross-section radius r0, m.
    pub rod_radius: f64,
}

impl Material {
    /// The seed's ring material (E = 10 MPa, ρ = 1000 kg/m³, r0 = 3.25 mm).
    pub const SEED: Material = Material {
        youngs_modulus: 1e7,
        density: 1000.0,
        rod_radius: 3.25e-3,
    };

    /// A soft silicone rubber tube (E = 1 MPa, ρ = 1100 kg/m³, the seed's
    /// r0 = 3.25 mm): a tenth of the seed's stiffness, it dents visibly.
    pub const SILICONE: Material = Material {
        youngs_modulus: 1e6,
        density: 1100.0,
        rod_radius: 3.25e-3,
    };

    /// A very soft foam tube (E = 0.1 MPa, ρ = 300 kg/m³, r0 = 3.25 mm):
    /// it needs gas to keep its shape under its own weight.
    pub const FOAM: Material = Material {
        youngs_modulus: 1e5,
        density: 300.0,
        rod_radius: 3.25e-3,
    };

    /// Axial stiffness `EA = E π r0²`, N.
    pub fn stretch_stiffness(&self) -> f64 {
        self.youngs_modulus * std::f64::consts::PI * self.rod_radius.powi(2)
    }

    /// Bending stiffness `EI = E π r0⁴ / 4`, N·m².
    pub fn bend_stiffness(&self) -> f64 {
        self.youngs_modulus * std::f64::consts::PI * self.rod_radius.powi(4) / 4.0
    }

    /// Mass per unit rest length `ρ π r0²`, kg/m.
    pub fn linear_density(&self) -> f64 {
        self.density * std::f64::consts::PI * self.rod_radius.powi(2)
    }

    fn validate(&self) -> Result<(), BuildError> {
        positive("youngs_modulus", self.youngs_modulus)?;
        positive("density", self.density)?;
        positive("rod_radius", self.rod_radius)
    }
}

/// Inflation pressure of a closed ring (2D: force per unit length, N/m).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "bevy_reflect", derive(bevy_reflect::Reflect))]
pub enum Pressure {
    /// No gas.
    #[default]
    None,
    /// Constant pressure p ≥ 0: potential `−pA`.
    Constant(f64),
    /// Isothermal ideal gas with pressure `p0 > 0` at the rest area A0:
    /// `p = C/A`, `C = p0·A0`, potential `−C ln A`.
    IdealGas(f64),
}

/// The friction coefficient of a rod against other rods and itself unless
/// set ([`Rod::with_friction`]): 0.5, as avian's default `Friction`.
pub const DEFAULT_RING_FRICTION: f64 = 0.5;

/// Which rods touch which, as avian's `CollisionLayers`: two rods touch
/// if each one's `memberships` share a bit with the other's `filters`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "bevy_reflect", derive(bevy_reflect::Reflect))]
pub struct CollisionLayers {
    /// The groups the rod belongs to (bit mask).
    pub memberships: u32,
    /// The groups the rod touches (bit mask).
    pub filters: u32,
}

impl CollisionLayers {
    /// In every group, touching every group: the default.
    pub const ALL: CollisionLayers = CollisionLayers {
        memberships: u32::MAX,
        filters: u32::MAX,
    };
    /// In no group, touching none: the rod touches no other rod.
    pub const NONE: CollisionLayers = CollisionLayers {
        memberships: 0,
        filters: 0,
    };

    /// Whether rods with these layers and `other` touch.
    pub fn interacts_with(&self, other: &CollisionLayers) -> bool {
        self.memberships & other.filters != 0 && other.memberships & self.filters != 0
    }
}

impl Default for CollisionLayers {
    fn default() -> Self {
        CollisionLayers::ALL
    }
}

/// Velocity damping, rate γ in 1/s (DESIGN §2).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "bevy_reflect", derive(bevy_reflect::Reflect))]
pub enum Damping {
    /// No damping.
    #[default]
    None,
    /// `−γ m_i v_i`: brakes all motion, bulk flight included (the naive kind).
    Absolute(f64),
    /// `−γ m_i (v_i − v_cm)`: conserves linear momentum, brakes rigid spin.
    CenterOfMass(f64),
    /// `−γ m_i (v_i − v_cm − ω × (x_i − x_cm))`: damps only shape change;
    /// conserves linear and angular momentum.
    Deformation(f64),
}

impl Damping {
    /// The rate γ (0 for `None`).
    pub fn rate(&self) -> f64 {
        match *self {
            Damping::None => 0.0,
            Damping::Absolute(g) | Damping::CenterOfMass(g) | Damping::Deformation(g) => g,
        }
    }
}

/// A discrete elastic rod: a closed ring or an open rod, with its rest
/// shape, material, pressure and damping.
///
/// Closed rings are stored counter-clockwise: a clockwise input polyline is
/// reoriented by reversing the node order while keeping node 0
/// (new node k is input node (N − k) mod N).
#[derive(Debug, Clone, PartialEq)]
pub struct Rod {
    closed: bool,
    rest_positions: Vec<Vec2>,
    rest_length: Vec<f64>,
    /// `1/l̄` per edge (the force evaluation multiplies).
    inverse_rest_length: Vec<f64>,
    voronoi_length: Vec<f64>,
    /// `EI/Δl̄` per node (0 where an open rod has no hinge).
    bend_coefficient: Vec<f64>,
    rest_curvature: Vec<f64>,
    mass: Vec<f64>,
    inverse_mass: Vec<f64>,
    total_mass: f64,
    material: Material,
    stretch_stiffness: f64,
    bend_stiffness: f64,
    pressure: Pressure,
    damping: Damping,
    friction: f64,
    layers: CollisionLayers,
    rest_area: f64,
    reoriented: bool,
}

impl Rod {
    /// A closed ring through `points` (counter-clockwise or clockwise; see the
    /// type's note), at rest in that shape.
    pub fn ring(points: &[Vec2], material: Material) -> Result<Rod, BuildError> {
        let mut pts = points.to_vec();
        check_points(&pts)?;
        let area = polygon_area(&pts);
        let reoriented = area < 0.0;
        if reoriented {
            pts[1..].reverse();
        }
        Self::build(pts, true, material, reoriented)
    }

    /// A closed ring shaped as a regular polygon inscribed in a circle of
    /// `radius` about `center`, with `nodes` nodes, node 0 at angle 0.
    pub fn circle(center: Vec2, radius: f64, nodes: usize, material: Material) -> Result<Rod, BuildError> {
        positive("radius", radius)?;
        finite("center.x", center.x)?;
        finite("center.y", center.y)?;
        if nodes < 3 {
            return Err(BuildError::TooFewNodes { nodes });
        }
        let pts: Vec<Vec2> = (0..nodes)
            .map(|i| {
                let a = std::f64::consts::TAU * i as f64 / nodes as f64;
                center + radius * Vec2::new(a.cos(), a.sin())
            })
            .collect();
        Self::build(pts, true, material, false)
    }

    /// An open rod through `points`, at rest in that shape.
    pub fn open(points: &[Vec2], material: Material) -> Result<Rod, BuildError> {
        let pts = points.to_vec();
        check_points(&pts)?;
        Self::build(pts, false, material, false)
    }

    /// The same rod with a pressure law. Errors for open rods, a negative
    /// constant pressure or a non-positive ideal-gas `p0`.
    pub fn with_pressure(mut self, pressure: Pressure) -> Result<Rod, BuildError> {
        self.check_pressure(pressure)?;
        self.pressure = pressure;
        Ok(self)
    }

    /// Whether this rod can take `pressure`: errors for an open rod, a
    /// negative constant pressure, a non-positive ideal-gas `p0`, or a
    /// constant pressure the rod cannot hold
    /// ([`Rod::check_constant_pressure`]).
    pub fn check_pressure(&self, pressure: Pressure) -> Result<(), BuildError> {
        match pressure {
            Pressure::None => {}
            Pressure::Constant(p) => non_negative("pressure", p)?,
            Pressure::IdealGas(p) => positive("pressure", p)?,
        }
        if !self.closed && pressure != Pressure::None {
            return Err(BuildError::PressureOnOpenRod);
        }
        if let Pressure::Constant(p) = pressure {
            self.check_constant_pressure(p)?;
        }
        Ok(())
    }

    /// The largest constant pressure the ring can hold, N/m: an N-gon hoop
    /// of rest circumradius R̄ under pressure p is balanced by the tension
    /// `T = pR cos(π/N)` (DESIGN §7), which the stretch term gives as
    /// `EA(R/R̄ − 1)`; an equilibrium exists only while
    /// `p R̄ cos(π/N) < EA`. A rest shape that is not a regular polygon is
    /// taken as the regular N-gon of its rest perimeter (the shape pressure
    /// inflates it towards). ∞ for an open rod.
    pub fn constant_pressure_limit(&self) -> f64 {
        if !self.closed {
            return f64::INFINITY;
        }
        let n = self.nodes() as f64;
        let perimeter: f64 = self.rest_length.iter().sum();
        let (sin, cos) = (std::f64::consts::PI / n).sin_cos();
        let radius = perimeter / (2.0 * n * sin);
        self.stretch_stiffness / (radius * cos)
    }

    /// A constant pressure `p` the ring can hold, or
    /// [`BuildError::NoEquilibrium`] (see [`Rod::constant_pressure_limit`]).
    pub fn check_constant_pressure(&self, p: f64) -> Result<(), BuildError> {
        let limit = self.constant_pressure_limit();
        if p >= limit {
            return Err(BuildError::NoEquilibrium { pressure: p, limit });
        }
        Ok(())
    }

    /// The best-fit rotation angle, rad, that takes the rest shape to the
    /// node positions `x` about the centres of mass (`center`, that of `x`):
    /// `atan2(Σ m r̄ × r, Σ m r̄ · r)` with r̄, r the offsets from the rest and
    /// the current centre.
    pub fn rotation_of(&self, x: &[Vec2], center: Vec2) -> f64 {
        let rest_center = crate::math::weighted_mean(&self.mass, &self.rest_positions);
        let (mut s, mut k) = (0.0, 0.0);
        for ((m, r0), x) in self.mass.iter().zip(&self.rest_positions).zip(x) {
            let (a, b) = (r0 - rest_center, x - center);
            s += m * cross(a, b);
            k += m * a.dot(&b);
        }
        s.atan2(k)
    }

    /// The same rod with a damping model. Errors for a negative or
    /// non-finite rate.
    pub fn with_damping(mut self, damping: Damping) -> Result<Rod, BuildError> {
        non_negative("damping", damping.rate())?;
        self.damping = damping;
        Ok(self)
    }

    /// With the Coulomb friction coefficient μ of the rod's surface
    /// against other rods and itself (default
    /// [`DEFAULT_RING_FRICTION`]); two rods in contact use the smaller of
    /// their two.
    pub fn with_friction(mut self, friction: f64) -> Result<Rod, BuildError> {
        non_negative("friction", friction)?;
        self.friction = friction;
        Ok(self)
    }

    /// With the collision layers that decide which other rods this one
    /// touches (default [`CollisionLayers::ALL`]).
    pub fn with_layers(mut self, layers: CollisionLayers) -> Rod {
        self.layers = layers;
        self
    }

    fn build(pts: Vec<Vec2>, closed: bool, material: Material, reoriented: bool) -> Result<Rod, BuildError> {
        material.validate()?;
        let n = pts.len();
        let n_edges = if closed { n } else { n - 1 };
        let rest_length: Vec<f64> = (0..n_edges).map(|i| (pts[(i + 1) % n] - pts[i]).norm()).collect();
        let scale: f64 = rest_length.iter().sum();
        for (edge, &length) in rest_length.iter().enumerate() {
            if !(length > 1e-9 * scale) {
                return Err(BuildError::DegenerateEdge { edge, length });
            }
        }
        let voronoi_length: Vec<f64> = (0..n)
            .map(|i| {
                let prev = if closed || i > 0 {
                    rest_length[(i + n_edges - 1) % n_edges]
                } else {
                    0.0
                };
                let next = if closed || i < n_edges {
                    rest_length[i % n_edges]
                } else {
                    0.0
                };
                0.5 * (prev + next)
            })
            .collect();
        let mut rest_curvature = vec![0.0; n];
        for i in hinge_nodes(closed, n) {
            let a = pts[i] - pts[(i + n - 1) % n];
            let b = pts[(i + 1) % n] - pts[i];
            let denom = a.norm() * b.norm() + a.dot(&b);
            if !(denom > 1e-12 * a.norm() * b.norm()) {
                return Err(BuildError::FoldedHinge { node: i });
            }
            rest_curvature[i] = 2.0 * cross(a, b) / denom;
        }
        let mut rest_area = 0.0;
        if closed {
            if let Some((first, second)) = first_crossing(&pts, &mut Vec::new()) {
                return Err(BuildError::SelfCrossing { first, second });
            }
            rest_area = polygon_area(&pts);
            if !(rest_area > 0.0) {
                return Err(BuildError::ZeroArea);
            }
        }
        let lin = material.linear_density();
        let mass: Vec<f64> = voronoi_length.iter().map(|l| lin * l).collect();
        let total_mass = mass.iter().sum();
        let inverse_rest_length = rest_length.iter().map(|l| 1.0 / l).collect();
        let inverse_mass = mass.iter().map(|m| 1.0 / m).collect();
        let mut bend_coefficient = vec![0.0; n];
        for i in hinge_nodes(closed, n) {
            bend_coefficient[i] = material.bend_stiffness() / voronoi_length[i];
        }
        Ok(Rod {
            closed,
            rest_positions: pts,
            rest_length,
            inverse_rest_length,
            voronoi_length,
            bend_coefficient,
            rest_curvature,
            mass,
            inverse_mass,
            total_mass,
            material,
            stretch_stiffness: material.stretch_stiffness(),
            bend_stiffness: material.bend_stiffness(),
            pressure: Pressure::None,
            damping: Damping::None,
            friction: DEFAULT_RING_FRICTION,
            layers: CollisionLayers::ALL,
            rest_area,
            reoriented,
        })
    }

    /// Number of nodes N.
    pub fn nodes(&self) -> usize {
        self.rest_positions.len()
    }
    /// Number of edges: N for a ring, N − 1 for an open rod.
    pub fn edges(&self) -> usize {
        self.rest_length.len()
    }
    /// Whether this is a closed ring.
    pub fn is_closed(&self) -> bool {
        self.closed
    }
    /// Whether a clockwise input was reversed (see the type's note).
    pub fn was_reoriented(&self) -> bool {
        self.reoriented
    }
    /// The rest shape (node positions), m.
    pub fn rest_positions(&self) -> &[Vec2] {
        &self.rest_positions
    }
    /// Rest edge lengths `l̄_i`, m.
    pub fn rest_lengths(&self) -> &[f64] {
        &self.rest_length
    }
    /// Voronoi lengths `Δl̄_i`, m (half an edge at the ends of an open rod).
    pub fn voronoi_lengths(&self) -> &[f64] {
        &self.voronoi_length
    }
    /// `1/l̄` per edge, 1/m.
    pub fn inverse_rest_lengths(&self) -> &[f64] {
        &self.inverse_rest_length
    }
    /// `EI/Δl̄` per node (the bending energy's `½ c (κ − κ̄)²`), N·m; 0 at
    /// the ends of an open rod.
    pub fn bend_coefficients(&self) -> &[f64] {
        &self.bend_coefficient
    }
    /// Natural curvatures `κ̄_i = 2 tan(φ̄_i/2)` (0 at open ends).
    pub fn rest_curvatures(&self) -> &[f64] {
        &self.rest_curvature
    }
    /// Lumped node masses `m_i = ρ π r0² Δl̄_i`, kg.
    pub fn masses(&self) -> &[f64] {
        &self.mass
    }
    /// `1/m_i` per node, 1/kg.
    pub fn inverse_masses(&self) -> &[f64] {
        &self.inverse_mass
    }
    /// Total mass, kg.
    pub fn total_mass(&self) -> f64 {
        self.total_mass
    }
    /// The material.
    pub fn material(&self) -> &Material {
        &self.material
    }
    /// `EA`, N.
    pub fn stretch_stiffness(&self) -> f64 {
        self.stretch_stiffness
    }
    /// `EI`, N·m².
    pub fn bend_stiffness(&self) -> f64 {
        self.bend_stiffness
    }
    /// The pressure law.
    pub fn pressure(&self) -> Pressure {
        self.pressure
    }
    /// The damping model.
    pub fn damping(&self) -> Damping {
        self.damping
    }
    /// The friction coefficient against other rods (see
    /// [`Rod::with_friction`]).
    pub fn friction(&self) -> f64 {
        self.friction
    }
    /// The collision layers (see [`Rod::with_layers`]).
    pub fn layers(&self) -> CollisionLayers {
        self.layers
    }
    /// Area enclosed by the rest shape (0 for open rods), m².
    pub fn rest_area(&self) -> f64 {
        self.rest_area
    }
    /// The nodes that carry a bending hinge: all nodes of a ring, the
    /// interior nodes of an open rod.
    pub fn hinges(&self) -> std::ops::Range<usize> {
        hinge_nodes(self.closed, self.nodes())
    }
    /// Heap bytes held by this rod.
    pub fn heap_bytes(&self) -> usize {
        self.rest_positions.capacity() * std::mem::size_of::<Vec2>()
            + (self.rest_length.capacity()
                + self.inverse_rest_length.capacity()
                + self.voronoi_length.capacity()
                + self.bend_coefficient.capacity()
                + self.rest_curvature.capacity()
                + self.mass.capacity()
                + self.inverse_mass.capacity())
                * std::mem::size_of::<f64>()
    }
}

fn hinge_nodes(closed: bool, n: usize) -> std::ops::Range<usize> {
    if closed { 0..n } else { 1..n - 1 }
}

fn check_points(pts: &[Vec2]) -> Result<(), BuildError> {
    if pts.len() < 3 {
        return Err(BuildError::TooFewNodes { nodes: pts.len() });
    }
    match pts.iter().position(|p| !(p.x.is_finite() && p.y.is_finite())) {
        Some(node) => Err(BuildError::NonFinitePosition { node }),
        None => Ok(()),
    }
}
