//! The colliders' vocabulary (DESIGN §3, §11): the surfaces a rod can
//! touch (shapes, their distance and normal queries) and the per-node
//! contact state that names them. It imports nothing of the solver: the
//! active-set rules that use it are in [`contact`](crate::contact), beside
//! the step.

use crate::error::{BuildError, finite, non_negative};
use crate::math::{Vec2, perp, rotate};

pub mod broad;
pub mod shape;
mod tree;

pub use broad::{Nearby, Touch};
pub use shape::{Aabb, Chain, Probe, Shape};
pub use tree::BoxTree;

/// Where a collider is: its origin and its rotation (radians,
/// counter-clockwise) from its own frame to the world's.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Pose {
    /// The shape's origin in the world, m.
    pub position: Vec2,
    /// The shape's rotation, rad.
    pub angle: f64,
}

/// A collider at one moment: its pose with the rotation's sine and cosine
/// worked out, and its rigid velocity (queries in the world frame).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Placement {
    /// The shape's origin, m.
    pub position: Vec2,
    sin: f64,
    cos: f64,
    /// Linear velocity of the origin, m/s.
    pub velocity: Vec2,
    /// Angular velocity, rad/s.
    pub angular_velocity: f64,
}

impl Default for Placement {
    fn default() -> Self {
        Placement {
            position: Vec2::zeros(),
            sin: 0.0,
            cos: 1.0,
            velocity: Vec2::zeros(),
            angular_velocity: 0.0,
        }
    }
}

impl Placement {
    /// A shape standing still at `pose`.
    pub fn at(pose: Pose) -> Placement {
        let angle = pose.angle;
        let (sin, cos) = if angle == 0.0 { (0.0, 1.0) } else { angle.sin_cos() };
        Placement {
            position: pose.position,
            sin,
            cos,
            velocity: Vec2::zeros(),
            angular_velocity: 0.0,
        }
    }

    /// World `x` in the shape's frame.
    #[inline]
    pub fn to_local(&self, x: Vec2) -> Vec2 {
        rotate(x - self.position, -self.sin, self.cos)
    }

    /// A local direction in the world.
    #[inline]
    pub fn to_world_vector(&self, v: Vec2) -> Vec2 {
        rotate(v, self.sin, self.cos)
    }

    /// The velocity of the collider's material point at world `x`.
    #[inline]
    pub fn velocity_at(&self, x: Vec2) -> Vec2 {
        self.velocity + self.angular_velocity * perp(x - self.position)
    }
}

/// A rigid surface a rod can touch: a shape, where it is, how it moves
/// (static, or kinematic with a constant linear and angular velocity) and
/// its friction.
#[derive(Debug, Clone, PartialEq)]
pub struct Surface {
    /// The shape, in its own frame.
    pub shape: Shape,
    /// The pose at time `epoch`.
    pub pose: Pose,
    /// Linear velocity of the shape's origin, m/s (kinematic if non-zero).
    pub velocity: Vec2,
    /// Angular velocity about the shape's origin, rad/s.
    pub angular_velocity: f64,
    /// The simulation time at which the surface is at `pose`, s: at time t
    /// it is at `pose` moved by `velocity (t − epoch)` and turned by
    /// `angular_velocity (t − epoch)`.
    pub epoch: f64,
    /// Static friction coefficient μs ≥ 0.
    pub static_friction: f64,
    /// Dynamic (kinetic) friction coefficient μk ≥ 0.
    pub dynamic_friction: f64,
    /// Whether the step controller's contact impulse limit (DESIGN §5)
    /// applies to nodes touching this surface (true unless cleared). Clear
    /// it for the surface of a body whose motion over a longer interval
    /// (a game tick) is solved together with the ring's (a dynamic rigid
    /// body): shorter substeps make no contact with it more accurate, only
    /// costlier.
    pub impulse_limited: bool,
    /// The rigid body the surface is part of, if its motion is solved with
    /// the rods' ([`crate::body`]): a [`World`](crate::World) then places
    /// it where the body is before every step.
    pub body: Option<crate::body::BodyLink>,
}

impl Surface {
    /// Whether `other` is this surface, but for the time its pose is
    /// given at (`epoch`): the same for a static surface.
    pub fn same_but_epoch(&self, other: &Surface) -> bool {
        let Surface {
            shape,
            pose,
            velocity,
            angular_velocity,
            epoch: _,
            static_friction,
            dynamic_friction,
            impulse_limited,
            body,
        } = self;
        *shape == other.shape
            && *pose == other.pose
            && *velocity == other.velocity
            && *angular_velocity == other.angular_velocity
            && *static_friction == other.static_friction
            && *dynamic_friction == other.dynamic_friction
            && *impulse_limited == other.impulse_limited
            && *body == other.body
    }

    /// A static collider of `shape` at `pose`, checked finite.
    pub fn new(
        shape: Shape,
        pose: Pose,
        static_friction: f64,
        dynamic_friction: f64,
    ) -> Result<Surface, BuildError> {
        finite("position.x", pose.position.x)?;
        finite("position.y", pose.position.y)?;
        finite("angle", pose.angle)?;
        non_negative("static_friction", static_friction)?;
        non_negative("dynamic_friction", dynamic_friction)?;
        Ok(Surface {
            shape,
            pose,
            velocity: Vec2::zeros(),
            angular_velocity: 0.0,
            epoch: 0.0,
            static_friction,
            dynamic_friction,
            impulse_limited: true,
            body: None,
        })
    }

    /// The same collider moving (kinematic) at `velocity` and turning at
    /// `angular_velocity` about its origin, at `pose` at time `epoch`.
    pub fn moving(
        mut self,
        velocity: Vec2,
        angular_velocity: f64,
        epoch: f64,
    ) -> Result<Surface, BuildError> {
        finite("velocity.x", velocity.x)?;
        finite("velocity.y", velocity.y)?;
        finite("angular_velocity", angular_velocity)?;
        finite("epoch", epoch)?;
        (self.velocity, self.angular_velocity, self.epoch) = (velocity, angular_velocity, epoch);
        Ok(self)
    }

    /// A half-plane through `point` whose solid side lies opposite `normal`
    /// (normalised here).
    pub fn half_plane(
        point: Vec2,
        normal: Vec2,
        static_friction: f64,
        dynamic_friction: f64,
    ) -> Result<Surface, BuildError> {
        finite("point.x", point.x)?;
        finite("point.y", point.y)?;
        finite("normal.x", normal.x)?;
        finite("normal.y", normal.y)?;
        let len = normal.norm();
        if !(len > 0.0) {
            return Err(BuildError::NotPositive {
                field: "normal",
                value: len,
            });
        }
        let shape = Shape::HalfPlane {
            point,
            normal: normal / len,
        };
        Surface::new(shape, Pose::default(), static_friction, dynamic_friction)
    }

    /// Flat ground through `point`, tilted by `angle` radians
    /// (counter-clockwise positive: a negative angle descends towards +x).
    pub fn ground(
        point: Vec2,
        angle: f64,
        static_friction: f64,
        dynamic_friction: f64,
    ) -> Result<Surface, BuildError> {
        finite("angle", angle)?;
        Surface::half_plane(
            point,
            Vec2::new(-angle.sin(), angle.cos()),
            static_friction,
            dynamic_friction,
        )
    }

    /// Whether the surface moves.
    pub fn is_kinematic(&self) -> bool {
        self.velocity != Vec2::zeros() || self.angular_velocity != 0.0
    }

    /// Where the surface is at simulation time `t`.
    pub fn placement(&self, t: f64) -> Placement {
        let pose = if self.is_kinematic() {
            let dt = t - self.epoch;
            Pose {
                position: self.pose.position + dt * self.velocity,
                angle: self.pose.angle + dt * self.angular_velocity,
            }
        } else {
            self.pose
        };
        Placement {
            velocity: self.velocity,
            angular_velocity: self.angular_velocity,
            ..Placement::at(pose)
        }
    }

    /// The point query at world `x` with the surface at `at`; `skin` (the
    /// rod's radius) thickens thin shapes. The normal and point are in the
    /// world frame.
    #[inline]
    pub fn probe(&self, at: &Placement, x: Vec2, skin: f64) -> Probe {
        let local = self.shape.probe(at.to_local(x), skin);
        Probe {
            distance: local.distance,
            normal: at.to_world_vector(local.normal),
            point: at.position + at.to_world_vector(local.point),
        }
    }

    /// The world box the surface covers from `start` to `end` (its two
    /// placements), grown by `margin`.
    pub fn swept_bounds(&self, start: &Placement, end: &Placement, margin: f64) -> Aabb {
        let local = self.shape.bounds();
        if local.min.x == f64::NEG_INFINITY {
            return Aabb::everything();
        }
        let world = |at: &Placement| {
            if start.angular_velocity == 0.0 {
                self.shape.bounds_at(at)
            } else {
                // Turning: the disc about the origin that holds the box.
                let r = local
                    .min
                    .norm()
                    .max(local.max.norm())
                    .max(Vec2::new(local.min.x, local.max.y).norm());
                let r = r.max(Vec2::new(local.max.x, local.min.y).norm());
                Aabb::point(at.position).inflated(r)
            }
        };
        world(start).union(world(end)).inflated(margin)
    }

    /// Signed distance of `x` from the surface at its `epoch` pose (negative
    /// inside; thin shapes without skin), m.
    pub fn signed_distance(&self, x: Vec2) -> f64 {
        self.probe(&self.placement(self.epoch), x, 0.0).distance
    }

    /// Outward unit normal at (the closest point to) `x`, at the `epoch` pose.
    pub fn normal(&self, x: Vec2) -> Vec2 {
        self.probe(&self.placement(self.epoch), x, 0.0).normal
    }

    /// Whether a node moving straight from `x0` (the surface at `start`)
    /// to `x1` (the surface at `end`) touches it, and the fraction of the
    /// step at which it first does: 0 if it starts inside and ends inside,
    /// `None` if it ends outside without having touched it on the way (it
    /// tunnelled through a thin wall otherwise). The path is taken in the
    /// surface's frame, so a moving surface sweeps over a still node.
    #[inline]
    pub fn impact(&self, start: &Placement, end: &Placement, x0: Vec2, x1: Vec2, skin: f64) -> Option<f64> {
        let p1 = end.to_local(x1);
        if let Shape::HalfPlane { point, normal } = self.shape {
            // Nothing tunnels a half-plane: only the end decides.
            let d1 = normal.dot(&(p1 - point));
            if d1 > 0.0 {
                return None;
            }
            let d0 = normal.dot(&(start.to_local(x0) - point));
            return Some(if d0 <= 0.0 { 0.0 } else { d0 / (d0 - d1) });
        }
        let p0 = start.to_local(x0);
        if !self.shape.may_reach(p0, p1, skin) {
            return None;
        }
        let d1 = self.shape.probe(p1, skin).distance;
        let d0 = self.shape.probe(p0, skin).distance;
        if d0 <= 0.0 {
            return (d1 <= 0.0).then_some(0.0);
        }
        let length = (p1 - p0).norm();
        let tolerance = IMPACT_TOLERANCE * length.max(d0);
        if d0 <= tolerance {
            // On the surface at the start (a node that just came free):
            // only its end decides.
            return (d1 <= 0.0).then_some(0.0);
        }
        if d1 > 0.0 && length <= d0 {
            return None;
        }
        // Conservative advancement along the path: the signed distance
        // bounds how far the path can go before it touches.
        let mut t = 0.0;
        let mut d = d0;
        for _ in 0..IMPACT_ITERATIONS {
            t += d / length;
            if t >= 1.0 {
                return (d1 <= 0.0).then_some(1.0);
            }
            d = self.shape.probe(p0 + t * (p1 - p0), skin).distance;
            if d <= tolerance {
                return Some(t);
            }
        }
        // A grazing path: it touched if it ends inside.
        (d1 <= 0.0).then_some(t)
    }
}

/// Steps of [`Surface::impact`]'s conservative advancement.
const IMPACT_ITERATIONS: usize = 64;

/// [`Surface::impact`] counts a path within this fraction of its length of
/// the surface as touching it.
const IMPACT_TOLERANCE: f64 = 1e-9;

/// A node's contact state: which surface constrains it, and how.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Contact {
    /// Not in contact.
    #[default]
    Free,
    /// On surface k, sliding: the normal velocity is prescribed, kinetic
    /// friction acts along the surface (filter `I − nnᵀ`).
    Sliding(usize),
    /// On surface k, stuck: both velocity components are prescribed
    /// (filter 0).
    Sticking(usize),
}

impl Contact {
    /// The surface index, if in contact.
    pub fn surface(&self) -> Option<usize> {
        match *self {
            Contact::Free => None,
            Contact::Sliding(k) | Contact::Sticking(k) => Some(k),
        }
    }
}

/// A unit tangent of surface normal `n` (n rotated by +90°).
#[inline]
pub fn tangent(n: Vec2) -> Vec2 {
    perp(n)
}
