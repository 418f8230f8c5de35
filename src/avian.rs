//! avian2d's colliders as surfaces rings touch (feature `avian`, DESIGN
//! §12): every avian [`Collider`], whatever parry shape it holds, posed by
//! its `Position` and `Rotation`, with the [`Friction`] of the collider (or
//! avian's [`DefaultFriction`]), touched by the rings whose layers
//! ([`RingCollision`](crate::RingCollision)) interact with its
//! [`CollisionLayers`]. A collider of a `Static` body (or of none) is a
//! still surface; one of a `Kinematic` body moves with the body's
//! `LinearVelocity` and `AngularVelocity` (about its centre of mass) during
//! the rings' step, as a [`ColliderVelocity`](crate::ColliderVelocity)
//! collider does, and avian moves it after. A `Dynamic` body's collider is
//! met the same way, moving at the body's velocity at the start of the
//! tick, and the rings' contact reactions over the tick are applied to the
//! body, equal and opposite, as a linear and an angular impulse about its
//! centre of mass before avian steps it (`Writeback`): momentum is
//! exchanged exactly, but the body's response is explicit (it reaches the
//! ring's step one tick late), which a light body resting on a ring does
//! not tolerate; the implicit coupling of DESIGN §12 is to come.
//!
//! Shapes: balls, cuboids, capsules, segments, triangles, convex polygons,
//! polylines and heightfields (thin chains), half-spaces, and compounds of
//! these (one surface per part). Rounded shapes, triangle meshes and
//! voxels are not supported: such a collider is reported once and left
//! out.

use crate::body::RingBody;
use crate::systems::ExternalSurfaces;
use avian2d::parry::shape::{SharedShape, TypedShape};
use avian2d::prelude::{
    AngularVelocity, Collider, ColliderOf, CollisionLayers, ComputedCenterOfMass, DefaultFriction, Forces,
    Friction, LinearVelocity, Position, RigidBody, Rotation, WriteRigidBodyForces,
};
use bevy::ecs::entity::{Entity, EntityHashMap};
use bevy::log::error;
use bevy::prelude::{DetectChanges, Local, Query, Ref, Res, ResMut};
use softring::collider::{Pose, Shape};
use softring::{Surface, Vec2};

/// Adds [`gather`] to `schedule`'s `Contacts` set, and orders the
/// plugin's sets before avian's (a ring steps first; avian then moves its
/// bodies over the same tick) when both run in one schedule.
pub(crate) fn build(
    app: &mut bevy::prelude::App,
    schedule: bevy::ecs::intern::Interned<dyn bevy::ecs::schedule::ScheduleLabel>,
) {
    use bevy::prelude::IntoScheduleConfigs;
    app.init_resource::<ExternalSurfaces>()
        .init_resource::<DynamicBodies>()
        .add_systems(
            schedule,
            gather
                .in_set(crate::SoftRingSystems::Contacts)
                .before(crate::systems::contacts),
        )
        .add_systems(schedule, push_bodies.in_set(crate::SoftRingSystems::Writeback))
        .configure_sets(
            schedule,
            crate::SoftRingSystems::Last.before(avian2d::prelude::PhysicsSystems::First),
        );
}

/// The dynamic bodies of the colliders rings may touch this tick: collider
/// entity to body entity.
#[derive(bevy::prelude::Resource, Default)]
pub(crate) struct DynamicBodies(EntityHashMap<Entity>);

/// What [`gather`] reads of a collider.
type ColliderParts = (
    Entity,
    Ref<'static, Collider>,
    &'static Position,
    &'static Rotation,
    Option<&'static Friction>,
    &'static CollisionLayers,
    Option<&'static ColliderOf>,
);

/// What [`gather`] reads of a collider's rigid body.
type BodyParts = (
    &'static RigidBody,
    &'static Position,
    &'static Rotation,
    Option<&'static LinearVelocity>,
    Option<&'static AngularVelocity>,
    Option<&'static ComputedCenterOfMass>,
);

/// `Contacts`, first: avian's colliders into the [`ExternalSurfaces`] (each
/// collider's shape converted once, again when its `Collider` changes).
pub(crate) fn gather(
    colliders: Query<ColliderParts>,
    bodies: Query<BodyParts>,
    default_friction: Option<Res<DefaultFriction>>,
    mut out: ResMut<ExternalSurfaces>,
    mut dynamic: ResMut<DynamicBodies>,
    mut parts: Local<EntityHashMap<Vec<(Pose, Shape)>>>,
) {
    let fallback = default_friction.map_or_else(Friction::default, |f| f.0);
    out.0.clear();
    dynamic.0.clear();
    for (entity, collider, position, rotation, friction, layers, of) in &colliders {
        if collider.is_changed() || !parts.contains_key(&entity) {
            let mut list = Vec::new();
            if let Err(e) = convert(collider.shape_scaled(), Pose::default(), &mut list) {
                error!("avian collider {entity}: {e}; rings do not touch it");
                list.clear();
            }
            parts.insert(entity, list);
        }
        let friction = friction.copied().unwrap_or(fallback);
        let (mu_s, mu_k) = (
            friction.static_coefficient as f64,
            friction.dynamic_coefficient as f64,
        );
        let pose = Pose {
            position: Vec2::new(position.0.x as f64, position.0.y as f64),
            angle: rotation.as_radians() as f64,
        };
        // The body's motion: velocity at its centre of mass, and its turn.
        let body = of.map(|of| of.body);
        let motion = body
            .and_then(|b| bodies.get(b).ok().map(|parts| (b, parts)))
            .and_then(|(b, (kind, at, turn, v, w, com))| {
                if kind.is_static() {
                    return None;
                }
                if kind.is_dynamic() {
                    dynamic.0.insert(entity, b);
                }
                let local = com.map_or(bevy::math::Vec2::ZERO, |c| c.0);
                let c = at.0 + *turn * local;
                let v = v.map_or(bevy::math::Vec2::ZERO, |v| v.0);
                let w = w.map_or(0.0, |w| w.0);
                Some((
                    Vec2::new(c.x as f64, c.y as f64),
                    Vec2::new(v.x as f64, v.y as f64),
                    w as f64,
                ))
            });
        let layers = softring::CollisionLayers {
            memberships: layers.memberships.0,
            filters: layers.filters.0,
        };
        for (local, shape) in &parts[&entity] {
            let placed = compose(pose, *local);
            let surface = Surface::new(shape.clone(), placed, mu_s, mu_k).and_then(|s| match motion {
                // The body's velocity field at the part's origin.
                Some((c, v, w)) => {
                    let r = placed.position - c;
                    s.moving(v + Vec2::new(-w * r.y, w * r.x), w, 0.0)
                }
                None => Ok(s),
            });
            match surface {
                Ok(s) => out.0.push((entity, s, layers)),
                Err(e) => error!("avian collider {entity}: {e}"),
            }
        }
    }
    parts.retain(|e, _| colliders.contains(*e));
}

/// `Writeback`: the rings' contact reactions of this tick on the colliders
/// of dynamic bodies, applied to the bodies equal and opposite (a linear
/// impulse, and an angular one about the body's centre of mass).
pub(crate) fn push_bodies(
    mut rings: Query<&mut RingBody>,
    dynamic: Res<DynamicBodies>,
    mut bodies: Query<Forces>,
    poses: Query<(&Position, &Rotation, &ComputedCenterOfMass)>,
) {
    if dynamic.0.is_empty() {
        return;
    }
    for mut ring in &mut rings {
        let ring = &mut *ring;
        for (k, impulse) in ring.tick_impulse.iter_mut().enumerate() {
            if impulse.linear == Vec2::zeros() && impulse.moment == 0.0 {
                continue;
            }
            let (j, m) = (-impulse.linear, -impulse.moment);
            impulse.linear = Vec2::zeros();
            impulse.moment = 0.0;
            let Some(body) = ring.surfaces.get(k).and_then(|c| dynamic.0.get(c)) else {
                continue;
            };
            let (Ok(mut forces), Ok((at, turn, com))) = (bodies.get_mut(*body), poses.get(*body)) else {
                continue;
            };
            let c = at.0 + *turn * com.0;
            let (cx, cy) = (c.x as f64, c.y as f64);
            forces.apply_linear_impulse(bevy::math::Vec2::new(j.x as f32, j.y as f32));
            forces.apply_angular_impulse((m - (cx * j.y - cy * j.x)) as f32);
        }
    }
}

/// `outer` then `inner`: the pose of a part placed by `inner` in a frame
/// placed by `outer`.
fn compose(outer: Pose, inner: Pose) -> Pose {
    let (s, c) = outer.angle.sin_cos();
    let p = inner.position;
    Pose {
        position: outer.position + Vec2::new(c * p.x - s * p.y, s * p.x + c * p.y),
        angle: outer.angle + inner.angle,
    }
}

/// The parts of `shape` placed by `pose`, pushed onto `out`.
fn convert(shape: &SharedShape, pose: Pose, out: &mut Vec<(Pose, Shape)>) -> Result<(), String> {
    let v = |p: bevy::math::Vec2| Vec2::new(p.x as f64, p.y as f64);
    let built = |r: Result<Shape, softring::BuildError>| r.map_err(|e| e.to_string());
    match shape.as_typed_shape() {
        TypedShape::Ball(b) => out.push((pose, built(Shape::circle(b.radius as f64))?)),
        TypedShape::Cuboid(c) => out.push((pose, built(Shape::cuboid(v(c.half_extents)))?)),
        TypedShape::Capsule(c) => out.push((
            pose,
            built(Shape::capsule(v(c.segment.a), v(c.segment.b), c.radius as f64))?,
        )),
        TypedShape::Segment(s) => out.push((pose, built(Shape::segment(v(s.a), v(s.b)))?)),
        TypedShape::Triangle(t) => out.push((pose, built(Shape::convex_polygon(&[v(t.a), v(t.b), v(t.c)]))?)),
        TypedShape::ConvexPolygon(p) => {
            let points: Vec<Vec2> = p.points().iter().map(|&q| v(q)).collect();
            out.push((pose, built(Shape::convex_polygon(&points))?));
        }
        TypedShape::HalfSpace(h) => {
            let plane =
                Surface::half_plane(Vec2::zeros(), v(h.normal), 0.0, 0.0).map_err(|e| e.to_string())?;
            out.push((pose, plane.shape));
        }
        TypedShape::Polyline(p) => {
            // Thin chains: consecutive segments sharing an end are one
            // open chain (a loop repeats its first point).
            let (points, indices) = (p.vertices(), p.indices());
            let mut chain: Vec<Vec2> = Vec::new();
            for (k, &[a, b]) in indices.iter().enumerate() {
                if k > 0 && indices[k - 1][1] != a {
                    out.push((pose, built(Shape::polyline(&chain, false))?));
                    chain.clear();
                }
                if chain.is_empty() {
                    chain.push(v(points[a as usize]));
                }
                chain.push(v(points[b as usize]));
            }
            if chain.len() > 1 {
                out.push((pose, built(Shape::polyline(&chain, false))?));
            }
        }
        TypedShape::HeightField(h) => {
            let mut chain: Vec<Vec2> = Vec::new();
            for s in h.segments() {
                if chain.last().is_none_or(|&l| (l - v(s.a)).norm() > 0.0) {
                    if chain.len() > 1 {
                        out.push((pose, built(Shape::polyline(&chain, false))?));
                    }
                    chain.clear();
                    chain.push(v(s.a));
                }
                chain.push(v(s.b));
            }
            if chain.len() > 1 {
                out.push((pose, built(Shape::polyline(&chain, false))?));
            }
        }
        TypedShape::Compound(c) => {
            for (iso, part) in c.shapes() {
                let inner = Pose {
                    position: v(iso.translation),
                    angle: iso.rotation.angle() as f64,
                };
                convert(part, compose(pose, inner), out)?;
            }
        }
        _ => {
            return Err(
                "a shape rings cannot touch (rounded shapes, meshes and voxels are not supported)".into(),
            );
        }
    }
    Ok(())
}
