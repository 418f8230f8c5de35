//! The `surfaces` of a scene file (DESIGN §8, §11): each shape in its own
//! frame, placed by `position` and `angle`, static unless it has a
//! `velocity` or an `angular_velocity` (about `position`), with its
//! friction. For example
//! `Box(half_extents: (1.0, 0.05), position: (0.0, 0.5), angle: 0.1,
//! velocity: (1.5, 0.0), static_friction: 0.6, dynamic_friction: 0.5)`.

use super::SceneError;
use crate::collider::{Pose, Shape, Surface};
use crate::error::BuildError;
use crate::math::Vec2;
use serde::{Deserialize, Serialize};

/// Declares [`SurfaceSpec`] with the placement, motion and friction fields
/// every shape shares appended to its own.
macro_rules! surface_specs {
    ($( $(#[$doc:meta])* $name:ident { $( $(#[$fdoc:meta])* $field:ident : $ty:ty ),* $(,)? } ),* $(,)?) => {
        /// A surface in a scene file.
        #[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
        #[serde(deny_unknown_fields)]
        pub enum SurfaceSpec {
            $(
                $(#[$doc])*
                $name {
                    $( $(#[$fdoc])* $field: $ty, )*
                    /// Where the shape's origin is, m (default (0, 0)).
                    #[serde(default)]
                    position: (f64, f64),
                    /// The shape's rotation, rad (default 0).
                    #[serde(default)]
                    angle: f64,
                    /// Linear velocity, m/s (default 0: static).
                    #[serde(default)]
                    velocity: (f64, f64),
                    /// Angular velocity about `position`, rad/s (default 0).
                    #[serde(default)]
                    angular_velocity: f64,
                    /// μs (default 0).
                    #[serde(default)]
                    static_friction: f64,
                    /// μk (default 0).
                    #[serde(default)]
                    dynamic_friction: f64,
                },
            )*
        }

        impl SurfaceSpec {
            /// The fields every shape shares: pose, velocity, angular
            /// velocity, μs and μk.
            fn common(&self) -> (Pose, Vec2, f64, f64, f64) {
                match self {
                    $(
                        SurfaceSpec::$name {
                            position, angle, velocity, angular_velocity,
                            static_friction, dynamic_friction, ..
                        } => (
                            Pose { position: v(*position), angle: *angle },
                            v(*velocity),
                            *angular_velocity,
                            *static_friction,
                            *dynamic_friction,
                        ),
                    )*
                }
            }
        }
    };
}

surface_specs! {
    /// A half-plane: solid on the side opposite `normal`.
    HalfPlane {
        /// A point on the boundary, m.
        point: (f64, f64),
        /// Outward normal (normalised on load).
        normal: (f64, f64),
    },
    /// A thin segment a–b (a ring keeps its rod's radius from it).
    Segment {
        /// One end, m.
        a: (f64, f64),
        /// The other end, m.
        b: (f64, f64),
    },
    /// A chain of segments: thin terrain when open, a solid polygon
    /// (convex or not, not crossing itself) when closed.
    Polyline {
        /// The points, m.
        points: Vec<(f64, f64)>,
        /// Whether the last point joins the first (default false).
        #[serde(default)]
        closed: bool,
    },
    /// A disc about `position`.
    Circle {
        /// Radius, m.
        radius: f64,
    },
    /// The points within `radius` of the segment a–b.
    Capsule {
        /// One end of the core segment, m.
        a: (f64, f64),
        /// The other end, m.
        b: (f64, f64),
        /// Radius, m.
        radius: f64,
    },
    /// A rectangle centred on `position`.
    Box {
        /// Half the width and half the height, m.
        half_extents: (f64, f64),
    },
    /// A solid convex polygon (either orientation).
    ConvexPolygon {
        /// The corners, m.
        points: Vec<(f64, f64)>,
    },
}

fn v(p: (f64, f64)) -> Vec2 {
    Vec2::new(p.0, p.1)
}

impl SurfaceSpec {
    /// The solver's surface, or the error with its field path under
    /// `prefix` (e.g. `surfaces[2]`).
    pub fn build(&self, prefix: &str) -> Result<Surface, SceneError> {
        let points = |p: &[(f64, f64)]| p.iter().map(|&p| v(p)).collect::<Vec<_>>();
        let shape = match self {
            SurfaceSpec::HalfPlane { point, normal, .. } => {
                Surface::half_plane(v(*point), v(*normal), 0.0, 0.0).map(|s| s.shape)
            }
            SurfaceSpec::Segment { a, b, .. } => Shape::segment(v(*a), v(*b)),
            SurfaceSpec::Polyline {
                points: p, closed, ..
            } => Shape::polyline(&points(p), *closed),
            SurfaceSpec::Circle { radius, .. } => Shape::circle(*radius),
            SurfaceSpec::Capsule { a, b, radius, .. } => Shape::capsule(v(*a), v(*b), *radius),
            SurfaceSpec::Box { half_extents, .. } => Shape::cuboid(v(*half_extents)),
            SurfaceSpec::ConvexPolygon { points: p, .. } => Shape::convex_polygon(&points(p)),
        }
        .map_err(|e| shape_error(prefix, self, e))?;
        let (pose, velocity, angular_velocity, mu_s, mu_k) = self.common();
        Surface::new(shape, pose, mu_s, mu_k)
            .and_then(|s| s.moving(velocity, angular_velocity, 0.0))
            .map_err(|e| SceneError::invalid(prefix, e))
    }
}

/// A shape's build error with the field it is about.
fn shape_error(prefix: &str, spec: &SurfaceSpec, e: BuildError) -> SceneError {
    let ends = matches!(spec, SurfaceSpec::Segment { .. });
    let (field, message) = match e {
        BuildError::DegenerateEdge { length, .. } if ends => (
            "b".to_string(),
            format!("is {length:e} m from a: a segment needs two distinct ends"),
        ),
        BuildError::DegenerateEdge { edge, length } => (
            format!("points[{edge}]"),
            format!("and the next point are {length:e} m apart: the edge between them is degenerate"),
        ),
        BuildError::SelfCrossing { first, second } => (
            "points".to_string(),
            format!("cross themselves: edge {first} meets edge {second} (a closed polyline must be simple)"),
        ),
        BuildError::NotConvex { vertex } => (
            format!("points[{vertex}]"),
            "turns the wrong way: the polygon is not convex".to_string(),
        ),
        BuildError::TooFewPoints { got, need } => (
            "points".to_string(),
            format!("has {got} points, needs at least {need}"),
        ),
        BuildError::NonFinitePosition { node } if !ends => {
            (format!("points[{node}]"), "must be finite".into())
        }
        other => return SceneError::invalid(prefix, other),
    };
    SceneError::Invalid {
        path: format!("{prefix}.{field}"),
        message,
    }
}
