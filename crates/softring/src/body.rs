//! Rigid bodies whose motion a step solves for together with the rods
//! that touch them (DESIGN §12, docs/COUPLING.md): a dynamic body's three
//! velocities are unknowns of the rods' Newton system
//! (docs/COUPLING.md), so the body moves as the rods' contacts push it
//! and the rods' contacts move as the body does, in the same step.
//!
//! A body is a [`RigidBody`] of a [`World`](crate::World); a rod touches
//! it through surfaces of its environment that name it ([`BodyLink`]):
//! the world places them where the body is before every step.

use crate::collider::{Placement, Pose, Surface};
use crate::error::{BuildError, finite, non_negative};
use crate::math::{Vec2, perp, rotate};

/// A rigid body's state and inertia as a step sees it. Its velocity is
/// that of its centre of mass; a locked axis has a zero inverse mass (or
/// inverse inertia) and keeps its velocity.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RigidBody {
    /// Centre of mass, m.
    pub center: Vec2,
    /// Rotation, rad.
    pub angle: f64,
    /// Velocity of the centre of mass, m/s.
    pub velocity: Vec2,
    /// Angular velocity, rad/s.
    pub angular_velocity: f64,
    /// Inverse mass per axis, 1/kg (zero: the axis is locked).
    pub inverse_mass: Vec2,
    /// Inverse moment of inertia about the centre of mass, 1/(kg m²).
    pub inverse_inertia: f64,
    /// The acceleration its other forces give it (gravity), m/s².
    pub acceleration: Vec2,
    /// Linear damping rate c, 1/s: over a step of dt its velocity obeys
    /// `(1 + c dt) v⁺ = v + dt (a + W J/dt)` (backward Euler).
    pub linear_damping: f64,
    /// Angular damping rate, 1/s.
    pub angular_damping: f64,
}

impl RigidBody {
    /// A body of `mass` (kg) and moment of inertia `inertia` (kg m²) about
    /// its centre of mass at `center`, at rest, under no force.
    pub fn new(center: Vec2, mass: f64, inertia: f64) -> Result<RigidBody, BuildError> {
        finite("center.x", center.x)?;
        finite("center.y", center.y)?;
        crate::error::positive("mass", mass)?;
        crate::error::positive("inertia", inertia)?;
        Ok(RigidBody {
            center,
            angle: 0.0,
            velocity: Vec2::zeros(),
            angular_velocity: 0.0,
            inverse_mass: Vec2::repeat(1.0 / mass),
            inverse_inertia: 1.0 / inertia,
            acceleration: Vec2::zeros(),
            linear_damping: 0.0,
            angular_damping: 0.0,
        })
    }

    /// Checks every field finite and the inverse masses and damping
    /// rates non-negative.
    pub fn check(&self) -> Result<(), BuildError> {
        for (field, value) in [
            ("center.x", self.center.x),
            ("center.y", self.center.y),
            ("angle", self.angle),
            ("velocity.x", self.velocity.x),
            ("velocity.y", self.velocity.y),
            ("angular_velocity", self.angular_velocity),
            ("acceleration.x", self.acceleration.x),
            ("acceleration.y", self.acceleration.y),
        ] {
            finite(field, value)?;
        }
        for (field, value) in [
            ("inverse_mass.x", self.inverse_mass.x),
            ("inverse_mass.y", self.inverse_mass.y),
            ("inverse_inertia", self.inverse_inertia),
            ("linear_damping", self.linear_damping),
            ("angular_damping", self.angular_damping),
        ] {
            non_negative(field, value)?;
        }
        Ok(())
    }

    /// Per unknown (vx, vy, ω): the inverse mass or inertia.
    pub(crate) fn inverse(&self) -> [f64; 3] {
        [self.inverse_mass.x, self.inverse_mass.y, self.inverse_inertia]
    }

    /// Per unknown, `1 + c dt` (its damping over a step of `dt`).
    pub(crate) fn damping_factor(&self, dt: f64) -> [f64; 3] {
        let (l, a) = (1.0 + self.linear_damping * dt, 1.0 + self.angular_damping * dt);
        [l, l, a]
    }

    /// The velocities at the end of a step of `dt` that no rod touches.
    pub fn free_velocity(&self, dt: f64) -> [f64; 3] {
        let d = self.damping_factor(dt);
        [
            (self.velocity.x + dt * self.acceleration.x) / d[0],
            (self.velocity.y + dt * self.acceleration.y) / d[1],
            self.angular_velocity / d[2],
        ]
    }

    /// The body's radius of gyration, m (1 m if its inertia or mass is
    /// locked): the length that makes a torque residual a force.
    pub(crate) fn size(&self) -> f64 {
        let w = 0.5 * (self.inverse_mass.x + self.inverse_mass.y);
        if w > 0.0 && self.inverse_inertia > 0.0 {
            (w / self.inverse_inertia).sqrt()
        } else {
            1.0
        }
    }

    /// Ends a step of `dt` at velocities `q` (vx, vy, ω): backward Euler,
    /// the body moves by `dt q`.
    pub fn advance(&mut self, q: [f64; 3], dt: f64) {
        self.velocity = Vec2::new(q[0], q[1]);
        self.angular_velocity = q[2];
        self.center += dt * self.velocity;
        self.angle += dt * self.angular_velocity;
    }

    /// The velocity of the body's material point at world `x`.
    pub fn velocity_at(&self, x: Vec2) -> Vec2 {
        self.velocity + self.angular_velocity * perp(x - self.center)
    }

    /// Where a shape fixed to the body at `local` (its pose in the body's
    /// frame: from the centre of mass, turned with the body) is now.
    pub fn pose_of(&self, local: Pose) -> Pose {
        let (sin, cos) = self.angle.sin_cos();
        Pose {
            position: self.center + rotate(local.position, sin, cos),
            angle: self.angle + local.angle,
        }
    }

    /// The pose in the body's frame of a shape now at world `pose`.
    pub fn local_pose(&self, pose: Pose) -> Pose {
        let (sin, cos) = self.angle.sin_cos();
        Pose {
            position: rotate(pose.position - self.center, -sin, cos),
            angle: pose.angle - self.angle,
        }
    }

    /// Sets `surface` (fixed to the body at `local`) where the body is at
    /// simulation time `time`, moving with the body's present velocity.
    pub fn place(&self, surface: &mut Surface, local: Pose, time: f64) {
        let pose = self.pose_of(local);
        surface.pose = pose;
        surface.epoch = time;
        surface.velocity = self.velocity_at(pose.position);
        surface.angular_velocity = self.angular_velocity;
    }

    /// The placement at the end of a step of `dt` at velocities `q` of a
    /// shape fixed to the body at `local`.
    pub(crate) fn end_placement(&self, local: Pose, q: [f64; 3], dt: f64) -> Placement {
        let mut moved = *self;
        moved.advance(q, dt);
        let pose = moved.pose_of(local);
        let mut placement = Placement::at(pose);
        placement.velocity = moved.velocity_at(pose.position);
        placement.angular_velocity = q[2];
        placement
    }
}

/// A body's [`BodyContact`]s a step considers, at most (the first ones
/// given).
pub const MAX_BODY_CONTACTS: usize = 8;

/// A contact of a rigid body with something the rods' step does not move
/// (another body of its engine, the static world), which the body's
/// motion over the step may not close: `a · (vx, vy, ω) ≤ b`. Its impulse
/// pushes the body back along `−a`. A contact of two of the world's
/// bodies ([`BodyContact::between`]) is one constraint on both,
/// `a · q + a₂ · q₂ ≤ b`, its impulse equal and opposite on them; where
/// the step moves only one of the two, the other's present velocity is
/// taken as given.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BodyContact {
    /// The body's index.
    pub body: usize,
    /// The contact's normal n (towards the other side) and moment arm
    /// `r × n` about the body's centre of mass.
    pub a: [f64; 3],
    /// The other side's speed along n at the contact, plus the gap over
    /// the step (m/s); for a contact of two bodies, the gap over the step
    /// alone.
    pub b: f64,
    /// The other body of a contact of two (its index) and its row `a₂ =
    /// −(n, r₂ × n)`, `r₂` the contact's offset from its centre of mass;
    /// None where the other side is not one of the world's bodies.
    pub other: Option<(usize, [f64; 3])>,
}

impl BodyContact {
    /// The contact of body `body` at world point `point`, its normal `n`
    /// (unit, towards the other side) moving there at `other` (m/s), with
    /// `gap` (m, ≥ 0) still open, for steps of `dt`.
    pub fn at(
        body: usize,
        rigid: &RigidBody,
        point: Vec2,
        n: Vec2,
        other: Vec2,
        gap: f64,
        dt: f64,
    ) -> BodyContact {
        BodyContact {
            body,
            a: BodyContact::row(rigid, point, n),
            b: other.dot(&n) + gap.max(0.0) / dt,
            other: None,
        }
    }

    /// The contact of bodies `one` and `two` (indices and bodies) at world
    /// point `point`, its normal `n` (unit, from `one` towards `two`), with
    /// `gap` (m, ≥ 0) still open, for steps of `dt`.
    pub fn between(
        (one, first): (usize, &RigidBody),
        (two, second): (usize, &RigidBody),
        point: Vec2,
        n: Vec2,
        gap: f64,
        dt: f64,
    ) -> BodyContact {
        BodyContact {
            body: one,
            a: BodyContact::row(first, point, n),
            b: gap.max(0.0) / dt,
            other: Some((two, BodyContact::row(second, point, -n))),
        }
    }

    /// `(n, r × n)` of a contact at `point` along `n` of `rigid`.
    fn row(rigid: &RigidBody, point: Vec2, n: Vec2) -> [f64; 3] {
        let r = point - rigid.center;
        [n.x, n.y, r.x * n.y - r.y * n.x]
    }
}

/// A surface's tie to a rigid body: the body (its index in the world's
/// [`World::bodies`](crate::World::bodies)) and the shape's pose in the
/// body's frame (see [`RigidBody::pose_of`]). The surface's own pose and
/// motion are then set by the world before every step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BodyLink {
    /// The body's index.
    pub body: usize,
    /// The shape's pose in the body's frame.
    pub local: Pose,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_placed_shape_follows_the_body_and_its_end_placement_turns_about_the_centre() {
        let mut body = RigidBody::new(Vec2::new(1.0, 2.0), 2.0, 0.5).unwrap();
        body.angle = 0.3;
        let world = Pose {
            position: Vec2::new(1.5, 2.0),
            angle: 0.5,
        };
        let local = body.local_pose(world);
        let back = body.pose_of(local);
        assert!((back.position - world.position).norm() < 1e-14);
        assert!((back.angle - world.angle).abs() < 1e-14);
        let q = [0.2, -0.1, 2.0];
        let dt = 0.01;
        let end = body.end_placement(local, q, dt);
        let mut moved = body;
        moved.advance(q, dt);
        let expected = moved.pose_of(local);
        assert!((end.position - expected.position).norm() < 1e-14);
        let x_axis = end.to_world_vector(Vec2::x());
        assert!((x_axis.y.atan2(x_axis.x) - expected.angle).abs() < 1e-12);
        // The end placement moves with the body's velocity at its origin.
        let v = moved.velocity_at(expected.position);
        assert!((end.velocity - v).norm() < 1e-14);
    }

    #[test]
    fn a_body_without_rods_falls_freely_and_damping_slows_it_by_backward_euler() {
        let mut body = RigidBody::new(Vec2::zeros(), 1.0, 1.0).unwrap();
        body.acceleration = Vec2::new(0.0, -9.81);
        body.linear_damping = 2.0;
        body.velocity = Vec2::new(1.0, 0.0);
        let q = body.free_velocity(0.1);
        assert!((q[0] - 1.0 / 1.2).abs() < 1e-15);
        assert!((q[1] + 0.981 / 1.2).abs() < 1e-15);
        assert!(RigidBody::new(Vec2::zeros(), 0.0, 1.0).is_err());
    }
}
