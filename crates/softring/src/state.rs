//! The dynamic state of one rod: positions, velocities, node constraints,
//! external loads and the gas.

use crate::collider::Contact;
use crate::error::BuildError;
use crate::math::{Vec2, cross, perp, polygon_area, rotate, weighted_mean};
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
    /// The gas of `rod` under the pressure law `pressure` (ideal gas:
    /// `C = p0 · A_rest`), for changing a ring's gas at runtime. Errors as
    /// [`Rod::with_pressure`] does ([`Rod::check_pressure`]).
    pub fn of(rod: &Rod, pressure: Pressure) -> Result<Gas, BuildError> {
        rod.check_pressure(pressure)?;
        Ok(Gas::of_checked(rod, pressure))
    }

    /// [`Gas::of`] for a pressure the rod was built with (already checked).
    fn of_checked(rod: &Rod, pressure: Pressure) -> Gas {
        match pressure {
            Pressure::None => Gas::None,
            Pressure::Constant(p) => Gas::Constant { pressure: p },
            Pressure::IdealGas(p0) => Gas::IdealGas {
                pv: p0 * rod.rest_area(),
            },
        }
    }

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
#[derive(Debug, PartialEq)]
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
    /// Kinetic friction force per node of the last accepted step, N (zero
    /// but at sliding nodes; part of the total force, not of the reaction):
    /// a contact's whole force on its node is `reactions[i] +
    /// friction_forces[i]`.
    pub friction_forces: Vec<Vec2>,
}

impl Clone for RodState {
    fn clone(&self) -> RodState {
        RodState {
            time: self.time,
            positions: self.positions.clone(),
            velocities: self.velocities.clone(),
            constraints: self.constraints.clone(),
            external_forces: self.external_forces.clone(),
            gas: self.gas,
            accelerations: self.accelerations.clone(),
            reactions: self.reactions.clone(),
            contacts: self.contacts.clone(),
            normal_forces: self.normal_forces.clone(),
            friction_forces: self.friction_forces.clone(),
        }
    }

    /// Field by field, reusing the buffers (no allocation when the sizes
    /// match).
    fn clone_from(&mut self, source: &RodState) {
        self.time = source.time;
        self.positions.clone_from(&source.positions);
        self.velocities.clone_from(&source.velocities);
        self.constraints.clone_from(&source.constraints);
        self.external_forces.clone_from(&source.external_forces);
        self.gas = source.gas;
        self.accelerations.clone_from(&source.accelerations);
        self.reactions.clone_from(&source.reactions);
        self.contacts.clone_from(&source.contacts);
        self.normal_forces.clone_from(&source.normal_forces);
        self.friction_forces.clone_from(&source.friction_forces);
    }
}

impl RodState {
    /// The rod at rest in its rest shape, all nodes free, gas at the rod's
    /// pressure law (ideal gas: `C = p0 · A_rest`).
    pub fn at_rest(rod: &Rod) -> RodState {
        let n = rod.nodes();
        let gas = Gas::of_checked(rod, rod.pressure());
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
            friction_forces: vec![Vec2::zeros(); n],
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
        self.add_rigid_velocity(rod, velocity, angular_velocity)?;
        Ok(self)
    }

    /// Adds `velocity` + `angular_velocity` × (x − x_cm) to every node's
    /// velocity (the shape's own motion is kept). Errors, changing nothing,
    /// for a non-finite value.
    pub fn add_rigid_velocity(
        &mut self,
        rod: &Rod,
        velocity: Vec2,
        angular_velocity: f64,
    ) -> Result<(), BuildError> {
        finite("velocity.x", velocity.x)?;
        finite("velocity.y", velocity.y)?;
        finite("angular_velocity", angular_velocity)?;
        let c = weighted_mean(rod.masses(), &self.positions);
        for (v, x) in self.velocities.iter_mut().zip(&self.positions) {
            *v += velocity + angular_velocity * perp(x - c);
        }
        Ok(())
    }

    /// The rod's rigid motion: the centre-of-mass velocity (m/s) and the
    /// angular velocity `ω = L/I` (rad/s), with L and I the angular
    /// momentum and the moment of inertia about the centre of mass in the
    /// current shape (0 for a rod of no extent).
    pub fn rigid_velocity(&self, rod: &Rod) -> (Vec2, f64) {
        let masses = rod.masses();
        let c = weighted_mean(masses, &self.positions);
        let v = weighted_mean(masses, &self.velocities);
        let momentum: f64 = (masses.iter().zip(&self.positions).zip(&self.velocities))
            .map(|((m, x), u)| m * cross(x - c, u - v))
            .sum();
        let inertia = self.moment_of_inertia(rod);
        (v, if inertia > 0.0 { momentum / inertia } else { 0.0 })
    }

    /// The moment of inertia about the centre of mass in the current
    /// shape, `I = Σ m_i |x_i − x_cm|²`, kg·m².
    pub fn moment_of_inertia(&self, rod: &Rod) -> f64 {
        let masses = rod.masses();
        let c = weighted_mean(masses, &self.positions);
        (masses.iter().zip(&self.positions))
            .map(|(m, x)| m * (x - c).norm_squared())
            .sum()
    }

    /// Moves the rod rigidly: turns it by `angle` (rad, counter-clockwise)
    /// about its centre of mass and shifts it by `offset` (m). The
    /// centre-of-mass velocity is kept, the velocities relative to it turn
    /// with the shape; contacts end (the next step finds them again).
    /// Errors, changing nothing, for a non-finite value.
    pub fn move_rigidly(&mut self, rod: &Rod, offset: Vec2, angle: f64) -> Result<(), BuildError> {
        finite("offset.x", offset.x)?;
        finite("offset.y", offset.y)?;
        finite("angle", angle)?;
        let masses = rod.masses();
        let c = weighted_mean(masses, &self.positions);
        let v = weighted_mean(masses, &self.velocities);
        let (sin, cos) = angle.sin_cos();
        for (x, u) in self.positions.iter_mut().zip(&mut self.velocities) {
            *x = c + offset + rotate(*x - c, sin, cos);
            *u = v + rotate(*u - v, sin, cos);
        }
        self.contacts.fill(Contact::Free);
        self.normal_forces.fill(0.0);
        Ok(())
    }

    /// The rod at rest in its rest shape turned by `angle` (rad,
    /// counter-clockwise) about the origin of the rest shape's frame and
    /// then shifted by `position` (m): the pose of an entity whose local
    /// frame holds the rest shape.
    pub fn at_pose(rod: &Rod, position: Vec2, angle: f64) -> Result<RodState, BuildError> {
        finite("position.x", position.x)?;
        finite("position.y", position.y)?;
        finite("angle", angle)?;
        let mut state = RodState::at_rest(rod);
        let (sin, cos) = angle.sin_cos();
        for x in &mut state.positions {
            *x = position + rotate(*x, sin, cos);
        }
        Ok(state)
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
            + self.reactions.capacity()
            + self.friction_forces.capacity())
            * v
            + self.constraints.capacity() * std::mem::size_of::<NodeConstraint>()
            + self.contacts.capacity() * std::mem::size_of::<Contact>()
            + self.normal_forces.capacity() * 8
    }
}
