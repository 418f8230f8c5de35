//! Rigid colliders as components (DESIGN §11): a [`SoftCollider`] shape on
//! its own entity, posed by its `Transform` (translation and rotation about
//! z), with [`ColliderFriction`]; static, or kinematic with a
//! [`ColliderVelocity`], which the plugin integrates into the `Transform`
//! every tick (so a ring rides a moving platform, is flung by a turning
//! paddle, is lifted by an elevator). Writing the `Transform` yourself
//! moves the collider at once: nodes it overlaps are pushed out at a
//! bounded speed, like a teleported ring.

use bevy::math::{DVec2, Quat};
use bevy::prelude::{Component, Reflect, ReflectComponent, ReflectDefault, Res, Time, Transform};
use softring::collider::{Pose, Shape};
use softring::{BuildError, Surface, Vec2};

/// A rigid collider's shape, in the entity's local frame (its `Transform`
/// places it; scale is ignored). Rings touch it with the friction of its
/// [`ColliderFriction`]. Segments and open polylines are thin: a ring keeps
/// its rod's radius from them; the other shapes are solid.
#[derive(Component, Reflect, Debug, Clone, PartialEq)]
#[reflect(Component)]
#[require(Transform, ColliderFriction, BuiltCollider)]
pub enum SoftCollider {
    /// The half-plane through `point`, solid opposite `normal` (both
    /// local).
    HalfPlane {
        /// A point on the boundary, m.
        point: DVec2,
        /// Outward normal (normalised when used).
        normal: DVec2,
    },
    /// A thin segment a–b.
    Segment {
        /// One end, m.
        a: DVec2,
        /// The other end, m.
        b: DVec2,
    },
    /// A chain of points: thin terrain when open, a solid polygon (convex
    /// or not, not crossing itself) when closed.
    Polyline {
        /// The points, m.
        points: Vec<DVec2>,
        /// Whether the last point joins the first.
        closed: bool,
    },
    /// A disc about the local origin.
    Circle {
        /// Radius, m.
        radius: f64,
    },
    /// The points within `radius` of the segment a–b.
    Capsule {
        /// One end of the core segment, m.
        a: DVec2,
        /// The other end, m.
        b: DVec2,
        /// Radius, m.
        radius: f64,
    },
    /// A rectangle centred on the local origin.
    Box {
        /// Half the width and half the height, m.
        half_extents: DVec2,
    },
    /// A solid convex polygon.
    ConvexPolygon {
        /// The corners (either orientation), m.
        points: Vec<DVec2>,
    },
}

impl SoftCollider {
    /// A rectangle `width` × `height` centred on the entity.
    pub fn rectangle(width: f64, height: f64) -> SoftCollider {
        SoftCollider::Box {
            half_extents: DVec2::new(0.5 * width, 0.5 * height),
        }
    }

    /// A disc of `radius` about the entity.
    pub fn circle(radius: f64) -> SoftCollider {
        SoftCollider::Circle { radius }
    }

    /// Open (thin) terrain through `points`.
    pub fn terrain(points: Vec<DVec2>) -> SoftCollider {
        SoftCollider::Polyline {
            points,
            closed: false,
        }
    }

    /// The solver's shape, checked.
    pub fn shape(&self) -> Result<Shape, BuildError> {
        let v = |p: DVec2| Vec2::new(p.x, p.y);
        let points = |p: &[DVec2]| p.iter().map(|&p| v(p)).collect::<Vec<_>>();
        match self {
            SoftCollider::HalfPlane { point, normal } => {
                Surface::half_plane(v(*point), v(*normal), 0.0, 0.0).map(|s| s.shape)
            }
            SoftCollider::Segment { a, b } => Shape::segment(v(*a), v(*b)),
            SoftCollider::Polyline { points: p, closed } => Shape::polyline(&points(p), *closed),
            SoftCollider::Circle { radius } => Shape::circle(*radius),
            SoftCollider::Capsule { a, b, radius } => Shape::capsule(v(*a), v(*b), *radius),
            SoftCollider::Box { half_extents } => Shape::cuboid(v(*half_extents)),
            SoftCollider::ConvexPolygon { points: p } => Shape::convex_polygon(&points(p)),
        }
    }
}

/// A collider's friction with rings (default μs = μk = 0.5).
#[derive(Component, Reflect, Debug, Clone, Copy, PartialEq)]
#[reflect(Component, Default)]
pub struct ColliderFriction {
    /// Static friction μs ≥ 0.
    pub static_friction: f64,
    /// Dynamic friction μk ≥ 0.
    pub dynamic_friction: f64,
}

impl Default for ColliderFriction {
    fn default() -> Self {
        ColliderFriction::new(0.5)
    }
}

impl ColliderFriction {
    /// μs = μk = `mu`.
    pub fn new(mu: f64) -> ColliderFriction {
        ColliderFriction {
            static_friction: mu,
            dynamic_friction: mu,
        }
    }
}

/// Makes a collider kinematic: it moves at `linear` (m/s) and turns at
/// `angular` (rad/s, counter-clockwise, about its origin). The plugin
/// moves its `Transform` by them every tick, after the rings' step, and
/// rings in contact move with it during the step.
#[derive(Component, Reflect, Debug, Clone, Copy, PartialEq, Default)]
#[reflect(Component, Default)]
pub struct ColliderVelocity {
    /// Linear velocity, m/s.
    pub linear: DVec2,
    /// Angular velocity, rad/s.
    pub angular: f64,
}

/// The shape last built from an entity's [`SoftCollider`] (built again only
/// when the component changes, so a still collider costs no allocation).
#[derive(Component, Debug, Clone, Default)]
pub(crate) struct BuiltCollider(pub(crate) Option<Result<Shape, BuildError>>);

/// The solver's surface for a collider at `transform`.
pub(crate) fn surface(
    shape: Shape,
    transform: &Transform,
    friction: &ColliderFriction,
    velocity: Option<&ColliderVelocity>,
) -> Result<Surface, BuildError> {
    let pose = Pose {
        position: Vec2::new(transform.translation.x as f64, transform.translation.y as f64),
        angle: crate::prepare::angle_of(transform.rotation),
    };
    let surface = Surface::new(shape, pose, friction.static_friction, friction.dynamic_friction)?;
    match velocity {
        Some(v) => surface.moving(Vec2::new(v.linear.x, v.linear.y), v.angular, 0.0),
        None => Ok(surface),
    }
}

/// What `spawn_scene` spawns for a scene's surface: a [`SoftSurface`] for
/// a still half-plane (as before colliders), a [`SoftCollider`] posed by
/// its `Transform` (with a [`ColliderVelocity`] if it moves) for the rest.
pub(crate) fn spawn_surface(commands: &mut bevy::prelude::Commands, s: Surface) -> bevy::ecs::entity::Entity {
    let d = |p: Vec2| DVec2::new(p.x, p.y);
    let friction = ColliderFriction {
        static_friction: s.static_friction,
        dynamic_friction: s.dynamic_friction,
    };
    let velocity = s.is_kinematic().then_some(ColliderVelocity {
        linear: d(s.velocity),
        angular: s.angular_velocity,
    });
    let collider = match &s.shape {
        Shape::HalfPlane { point, normal } if s.pose == Pose::default() && velocity.is_none() => {
            return commands
                .spawn(crate::SoftSurface {
                    point: d(*point),
                    normal: d(*normal),
                    static_friction: s.static_friction,
                    dynamic_friction: s.dynamic_friction,
                })
                .id();
        }
        Shape::HalfPlane { point, normal } => SoftCollider::HalfPlane {
            point: d(*point),
            normal: d(*normal),
        },
        Shape::Circle { radius } => SoftCollider::Circle { radius: *radius },
        Shape::Capsule { a, b, radius } => SoftCollider::Capsule {
            a: d(*a),
            b: d(*b),
            radius: *radius,
        },
        Shape::Box { half_extents } => SoftCollider::Box {
            half_extents: d(*half_extents),
        },
        Shape::Polyline(c) if c.points().len() == 2 && !c.is_closed() => SoftCollider::Segment {
            a: d(c.points()[0]),
            b: d(c.points()[1]),
        },
        Shape::Polyline(c) => SoftCollider::Polyline {
            points: c.points().iter().map(|&p| d(p)).collect(),
            closed: c.is_closed(),
        },
        Shape::ConvexPolygon(c) => SoftCollider::ConvexPolygon {
            points: c.points().iter().map(|&p| d(p)).collect(),
        },
    };
    let transform = Transform::from_xyz(s.pose.position.x as f32, s.pose.position.y as f32, 0.0)
        .with_rotation(Quat::from_rotation_z(s.pose.angle as f32));
    let mut entity = commands.spawn((collider, transform, friction));
    if let Some(v) = velocity {
        entity.insert(v);
    }
    entity.id()
}

/// `Writeback`: moves every kinematic collider by its velocity over the
/// tick (the rings' copies moved with it during their step).
pub(crate) fn move_kinematic(
    time: Res<Time>,
    mut colliders: bevy::prelude::Query<(&mut Transform, &ColliderVelocity)>,
) {
    let dt = time.delta_secs_f64();
    if dt.is_nan() || dt <= 0.0 {
        return;
    }
    for (mut transform, velocity) in &mut colliders {
        if velocity.linear == DVec2::ZERO && velocity.angular == 0.0 {
            continue;
        }
        let moved = velocity.linear * dt;
        transform.translation.x = (transform.translation.x as f64 + moved.x) as f32;
        transform.translation.y = (transform.translation.y as f64 + moved.y) as f32;
        if velocity.angular != 0.0 {
            let angle = crate::prepare::angle_of(transform.rotation) + velocity.angular * dt;
            transform.rotation = Quat::from_rotation_z(angle as f32);
        }
    }
}
