//! The colliders' vocabulary (DESIGN §3, §11): the surfaces a rod can
//! touch (shapes, their distance and normal queries) and the per-node
//! contact state that names them. It imports nothing of the solver: the
//! active-set rules that use it are in [`contact`](crate::contact), beside
//! the step.

use crate::error::{BuildError, finite, non_negative};
use crate::math::{Vec2, perp};

/// A rigid, static surface a rod can touch.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Surface {
    /// The shape.
    pub shape: Shape,
    /// Static friction coefficient μs ≥ 0.
    pub static_friction: f64,
    /// Dynamic (kinetic) friction coefficient μk ≥ 0.
    pub dynamic_friction: f64,
}

/// The geometry of a [`Surface`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Shape {
    /// The half-plane `n·(x − point) ≤ 0` is solid; `normal` is unit length
    /// and points out of it.
    HalfPlane {
        /// A point on the boundary, m.
        point: Vec2,
        /// Outward unit normal.
        normal: Vec2,
    },
}

impl Surface {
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
        non_negative("static_friction", static_friction)?;
        non_negative("dynamic_friction", dynamic_friction)?;
        Ok(Surface {
            shape: Shape::HalfPlane {
                point,
                normal: normal / len,
            },
            static_friction,
            dynamic_friction,
        })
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

    /// Signed distance of `x` from the surface (negative inside), m.
    #[inline]
    pub fn signed_distance(&self, x: Vec2) -> f64 {
        match self.shape {
            Shape::HalfPlane { point, normal } => normal.dot(&(x - point)),
        }
    }

    /// Outward unit normal at (the closest point to) `x`.
    #[inline]
    pub fn normal(&self, _x: Vec2) -> Vec2 {
        match self.shape {
            Shape::HalfPlane { normal, .. } => normal,
        }
    }
}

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
