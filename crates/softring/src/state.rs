//! The dynamic state of one rod: positions, velocities, node constraints,
//! external loads and the gas.

use crate::contact::Contact;
use crate::error::BuildError;
use crate::math::{Vec2, perp, polygon_area, weighted_mean};
use crate::rod::{Pressure, Rod, finite};

/// What constrains a node's velocity in the Baraff–Witkin filter (DESIGN §3).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum NodeConstraint {
    /// Free in both directions (filter S = I).
    #[default]
    Free,
    /// Both directions prescribed (filter S = 0): the node moves with the
    /// given velocity, m/s (zero for a clamp).
    Fixed(Vec2),
}

/// The gas inside a closed ring, as the step sees it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Gas {
    /// No pressure.
    None,
    /// Constant pressure, N/m.
    Constant {
        /// The pressure p.
        pressure: f64,
    },
    /// Isothermal ideal gas, `p = C/A`.
    IdealGas {
        /// The constant `C = p·A`, N·m (a larger C is more gas).
        pv: f64,
    },
}

impl Gas {
    /// The pressure at enclosed area `area`, N/m.
    pub fn pressure_at(&self, area: f64) -> f64 {
        match *self {
            Gas::None => 0.0,
            Gas::Constant { pressure } => pressure,
            Gas::IdealGas { pv } => pv / area,
        }
    }
}

/// Positions, velocities and loads of one rod. A step either replaces them
/// with the new values or leaves them untouched.
#[derive(Debug, Clone, PartialEq)]
pub struct RodState {
    /// Simulated time, s.
    pub time: f64,
    /// Node positions, m.
    pub positions: Vec<Vec2>,
    /// Node velocities, m/s.
    pub velocities: Vec<Vec2>,
    /// Per-node velocity constraints.
    pub constraints: Vec<NodeConstraint>,
    /// Constant external force per node, N (added to gravity).
    pub external_forces: Vec<Vec2>,
    /// The gas (closed rings).
    pub gas: Gas,
    /// Mean acceleration of the last accepted step, `Δv/dt`, m/s² (also the
    /// warm start of the next Newton solve).
    pub accelerations: Vec<Vec2>,
    /// Reaction force per node of the last accepted step,
    /// `R_i = m_i Δv_i/dt − F_i` (DESIGN §3), N: non-zero at constrained nodes.
    pub reactions: Vec<Vec2>,
    /// Contact state per node, carried into the next step (which refines it).
    pub contacts: Vec<Contact>,
    /// Normal contact force per node of the last accepted step, N (the
    /// lagged λ of kinetic friction).
    pub normal_forces: Vec<f64>,
}

impl RodState {
    /// The rod at rest in its rest shape, all nodes free, gas at the rod's
    /// pressure law (ideal gas: `C = p0 · A_rest`).
    pub fn at_rest(rod: &Rod) -> RodState {
        let n = rod.nodes();
        let gas = match rod.pressure() {
            Pressure::None => Gas::None,
            Pressure::Constant(p) => Gas::Constant { pressure: p },
            Pressure::IdealGas(p0) => Gas::IdealGas {
                pv: p0 * rod.rest_area(),
            },
        };
        RodState {
            time: 0.0,
            positions: rod.rest_positions().to_vec(),
            velocities: vec![Vec2::zeros(); n],
            constraints: vec![NodeConstraint::Free; n],
            external_forces: vec![Vec2::zeros(); n],
            gas,
            accelerations: vec![Vec2::zeros(); n],
            reactions: vec![Vec2::zeros(); n],
            contacts: vec![Contact::Free; n],
            normal_forces: vec![0.0; n],
        }
    }

    /// Adds a rigid motion to every node: translation velocity `velocity`
    /// (m/s) and spin `angular_velocity` (rad/s, counter-clockwise positive)
    /// about the centre of mass.
    pub fn with_rigid_velocity(
        mut self,
        rod: &Rod,
        velocity: Vec2,
        angular_velocity: f64,
    ) -> Result<RodState, BuildError> {
        finite("velocity.x", velocity.x)?;
        finite("velocity.y", velocity.y)?;
        finite("angular_velocity", angular_velocity)?;
        let c = weighted_mean(rod.masses(), &self.positions);
        for (v, x) in self.velocities.iter_mut().zip(&self.positions) {
            *v += velocity + angular_velocity * perp(x - c);
        }
        Ok(self)
    }

    /// Fixes node `node` in place (both directions): a clamp.
    pub fn clamp(&mut self, node: usize) -> Result<(), BuildError> {
        self.set_constraint(node, NodeConstraint::Fixed(Vec2::zeros()))
    }

    /// Sets node `node`'s constraint.
    pub fn set_constraint(&mut self, node: usize, constraint: NodeConstraint) -> Result<(), BuildError> {
        let nodes = self.positions.len();
        let slot = self
            .constraints
            .get_mut(node)
            .ok_or(BuildError::NodeOutOfRange { node, nodes })?;
        if let NodeConstraint::Fixed(v) = constraint {
            finite("constraint velocity", v.x)?;
            finite("constraint velocity", v.y)?;
        }
        *slot = constraint;
        Ok(())
    }

    /// Number of nodes.
    pub fn nodes(&self) -> usize {
        self.positions.len()
    }

    /// The total force on node `i` at the end of the last step (at its
    /// x_θ, v_θ), from that step's acceleration and reaction: `m a − R`, N.
    pub(crate) fn last_force(&self, i: usize, mass: f64) -> Vec2 {
        mass * self.accelerations[i] - self.reactions[i]
    }

    /// Centre of mass, m.
    pub fn center_of_mass(&self, rod: &Rod) -> Vec2 {
        weighted_mean(rod.masses(), &self.positions)
    }

    /// Centre-of-mass velocity, m/s.
    pub fn center_of_mass_velocity(&self, rod: &Rod) -> Vec2 {
        weighted_mean(rod.masses(), &self.velocities)
    }

    /// Angular momentum about the origin, `L = Σ m_i x_i × v_i`, kg·m²/s.
    pub fn angular_momentum(&self, rod: &Rod) -> f64 {
        rod.masses()
            .iter()
            .zip(self.positions.iter().zip(&self.velocities))
            .map(|(m, (x, v))| m * crate::math::cross(*x, *v))
            .sum()
    }

    /// Kinetic energy `½ Σ m_i |v_i|²`, J.
    pub fn kinetic_energy(&self, rod: &Rod) -> f64 {
        0.5 * rod
            .masses()
            .iter()
            .zip(&self.velocities)
            .map(|(m, v)| m * v.norm_squared())
            .sum::<f64>()
    }

    /// Enclosed area by the shoelace formula (closed rings), m².
    pub fn area(&self) -> f64 {
        polygon_area(&self.positions)
    }

    /// Current gas pressure, N/m.
    pub fn pressure(&self) -> f64 {
        self.gas.pressure_at(self.area())
    }

    /// Heap bytes held by this state.
    pub fn heap_bytes(&self) -> usize {
        let v = std::mem::size_of::<Vec2>();
        (self.positions.capacity()
            + self.velocities.capacity()
            + self.external_forces.capacity()
            + self.accelerations.capacity()
            + self.reactions.capacity())
            * v
            + self.constraints.capacity() * std::mem::size_of::<NodeConstraint>()
            + self.contacts.capacity() * std::mem::size_of::<Contact>()
            + self.normal_forces.capacity() * 8
    }
}
