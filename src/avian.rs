//! avian2d's colliders as surfaces rings touch (feature `avian`, DESIGN
//! §12): every avian [`Collider`], whatever parry shape it holds, posed by
//! its `Position` and `Rotation`, with the [`Friction`] of the collider (or
//! avian's [`DefaultFriction`]), touched by the rings whose layers
//! ([`RingCollision`](crate::RingCollision)) interact with its
//! [`CollisionLayers`]. A collider of a `Static` body (or of none) is a
//! still surface; one of a `Kinematic` body moves with the body's
//! `LinearVelocity` and `AngularVelocity` (about its centre of mass) during
//! the rings' step, as a [`ColliderVelocity`](crate::ColliderVelocity)
//! collider does, and avian moves it after. A `Dynamic` body and the
//! rings it touches are solved together over the tick (see
//! [`crate::coupling`]): the ring's step sees the body's colliders moving
//! as the body will, and the body gets from the rings what their contacts
//! gave it, equal and opposite, as avian's forces and impulses
//! (`Writeback`, before avian steps it), so a light body resting on a ring
//! and a heavy one pressing it both come to rest. avian's `Gravity`,
//! `GravityScale`, `LinearDamping`, `AngularDamping`, `LockedAxes` and
//! `SubstepCount` enter the body's side of the tick as avian integrates
//! them.
//!
//! Shapes: balls, cuboids, capsules, segments, triangles, convex polygons,
//! polylines and heightfields (thin chains), half-spaces, and compounds of
//! these (one surface per part). Rounded shapes, triangle meshes and
//! voxels are not supported: such a collider is reported once and left
//! out.

use crate::body::RingBody;
use crate::coupling::{BodyContact, DynamicBodies, DynamicBody, damping_per_tick};
use crate::nearby::ExternalSurfaces;
use avian2d::parry::shape::{SharedShape, TypedShape};
use avian2d::prelude::{
    AngularDamping, AngularVelocity, Collider, ColliderOf, CollisionLayers, ComputedAngularInertia,
    ComputedCenterOfMass, ComputedMass, ContactGraph, DefaultFriction, Forces, Friction, Gravity,
    GravityScale, LinearDamping, LinearVelocity, LockedAxes, Position, RigidBody, Rotation, Sleeping,
    SubstepCount, WriteRigidBodyForces,
};
use bevy::ecs::entity::{Entity, EntityHashMap};
use bevy::log::error;
use bevy::prelude::{DetectChanges, Local, Query, Ref, Res, ResMut, Time};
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
        .add_systems(
            schedule,
            gather
                .in_set(crate::SoftRingSystems::Contacts)
                .before(crate::nearby::contacts),
        )
        .add_systems(schedule, push_bodies.in_set(crate::SoftRingSystems::Writeback))
        .add_systems(
            bevy::app::FixedPostUpdate,
            (observe, crate::systems::correct)
                .chain()
                .after(avian2d::prelude::PhysicsSystems::Last),
        )
        .configure_sets(
            schedule,
            crate::SoftRingSystems::Last.before(avian2d::prelude::PhysicsSystems::First),
        );
}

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
    Option<(&'static ComputedMass, &'static ComputedAngularInertia)>,
    Option<&'static GravityScale>,
    Option<&'static LockedAxes>,
    Option<(Option<&'static LinearDamping>, Option<&'static AngularDamping>)>,
    bevy::ecs::query::Has<Sleeping>,
);

/// What [`gather`] reads of avian's settings.
type AvianSettings<'w> = (
    Res<'w, Time>,
    Option<Res<'w, DefaultFriction>>,
    Option<Res<'w, Gravity>>,
    Option<Res<'w, SubstepCount>>,
);

/// [`gather`]'s buffers, kept from tick to tick: each collider's parts,
/// the index of each dynamic body in [`DynamicBodies`], the bodies'
/// contacts found, and the regions of the rings that are not quiet.
type GatherBuffers<'s> = (
    Local<'s, EntityHashMap<Vec<(Pose, Shape)>>>,
    Local<'s, EntityHashMap<usize>>,
    Local<'s, Vec<(usize, BodyContact)>>,
    Local<'s, Vec<softring::collider::Aabb>>,
);

/// `Contacts`, first: avian's colliders into the [`ExternalSurfaces`] (each
/// collider's shape converted once, again when its `Collider` changes).
pub(crate) fn gather(
    colliders: Query<ColliderParts>,
    bodies: Query<BodyParts>,
    (time, default_friction, gravity, substeps): AvianSettings,
    (collisions, rings): (Option<Res<ContactGraph>>, Query<(Entity, &RingBody)>),
    mut out: ResMut<ExternalSurfaces>,
    mut dynamic: ResMut<DynamicBodies>,
    (mut parts, mut index, mut found, mut active): GatherBuffers,
) {
    let fallback = default_friction.map_or_else(Friction::default, |f| f.0);
    let gravity = gravity.map_or(bevy::math::Vec2::ZERO, |g| g.0);
    let substeps = substeps.map_or(1, |n| n.0);
    let dt = time.delta_secs_f64();
    out.0.clear();
    let DynamicBodies {
        bodies: list,
        colliders: of_collider,
        poses,
        shares,
        contacts,
        loud,
    } = &mut *dynamic;
    list.clear();
    index.clear();
    contacts.clear();
    of_collider.clear();
    poses.clear();
    // A body avian has put to sleep is still to the rings, unless a ring
    // that is not quiet may reach it this tick (it is then woken by what
    // that ring gives it).
    active.clear();
    loud.clear();
    for (entity, ring) in &rings {
        if let Some(sim) = ring.simulation()
            && !crate::coupling::quiet(sim)
        {
            active.push(crate::nearby::predicted_region(sim, dt.max(0.0)));
            loud.insert(entity);
        }
    }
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
            .and_then(|(b, read)| {
                let (kind, at, turn, v, w, com, mass, scale, locked, damped, asleep) = read;
                let reached = || {
                    parts[&entity].iter().any(|(local, shape)| {
                        let placed = softring::collider::Placement::at(compose(pose, *local));
                        let bounds = shape.bounds_at(&placed);
                        active.iter().any(|region| region.overlaps(&bounds))
                    })
                };
                if kind.is_static() || (asleep && !reached()) {
                    return None;
                }
                let local = com.map_or(bevy::math::Vec2::ZERO, |c| c.0);
                let c = at.0 + *turn * local;
                // Asleep, it does not move (avian keeps the velocity it
                // had when it fell asleep, below its sleep threshold).
                let v = v.filter(|_| !asleep).map_or(bevy::math::Vec2::ZERO, |v| v.0);
                let w = w.filter(|_| !asleep).map_or(0.0, |w| w.0);
                let (c, v, w) = (
                    Vec2::new(c.x as f64, c.y as f64),
                    Vec2::new(v.x as f64, v.y as f64),
                    w as f64,
                );
                if let (true, Some((m, i))) = (kind.is_dynamic(), mass) {
                    let at_index = match index.get(&b) {
                        Some(&k) => k,
                        None => {
                            let locked = locked.copied().unwrap_or_default();
                            let free = |lock: bool, inverse: f32| if lock { 0.0 } else { inverse as f64 };
                            let g = gravity * scale.map_or(1.0, |s| s.0);
                            let damping = (
                                damped.and_then(|d| d.0).map_or(0.0, |d| d.0 as f64),
                                damped.and_then(|d| d.1).map_or(0.0, |d| d.0 as f64),
                            );
                            index.insert(b, list.len());
                            list.push(DynamicBody {
                                entity: b,
                                center: c,
                                velocity: v,
                                angular_velocity: w,
                                angle: turn.as_radians() as f64,
                                end: None,
                                inverse_mass: Vec2::new(
                                    free(locked.is_translation_x_locked(), m.inverse()),
                                    free(locked.is_translation_y_locked(), m.inverse()),
                                ),
                                inverse_inertia: free(locked.is_rotation_locked(), i.inverse()),
                                acceleration: Vec2::new(g.x as f64, g.y as f64),
                                linear_damping: damping_per_tick(damping.0, substeps, dt),
                                angular_damping: damping_per_tick(damping.1, substeps, dt),
                                size: if m.inverse() > 0.0 && i.inverse() > 0.0 {
                                    (m.inverse() as f64 / i.inverse() as f64).sqrt()
                                } else {
                                    0.1
                                },
                                share: shares.get(&b).copied().unwrap_or(0) as f64,
                                contacts: (0, 0),
                            });
                            list.len() - 1
                        }
                    };
                    of_collider.insert(entity, (at_index, poses.len()));
                }
                Some((c, v, w))
            });
        let layers = softring::CollisionLayers {
            memberships: layers.memberships.0,
            filters: layers.filters.0,
        };
        let dynamic_parts = of_collider.contains_key(&entity);
        for (local, shape) in &parts[&entity] {
            let placed = compose(pose, *local);
            if dynamic_parts {
                poses.push(placed);
            }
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
    if let Some(graph) = &collisions {
        gather_contacts(graph, &bodies, dt, &index, &mut found, list, contacts);
    }
}

/// Every touching avian contact of a dynamic body in `list` with another
/// body (or a collider without one), as a [`BodyContact`] of its motion,
/// the body's contacts contiguous in `out` (`index`: each body's place in
/// `list`; `found`: a buffer). The other body, if dynamic and awake,
/// gives way to the contact's impulse by its mass and inertia (its weight
/// reaches the body through avian's own contact): a box that lands on a
/// box resting on a ring is stopped by it, it does not drive it down at
/// its own speed.
fn gather_contacts(
    graph: &ContactGraph,
    bodies: &Query<BodyParts>,
    dt: f64,
    index: &EntityHashMap<usize>,
    found: &mut Vec<(usize, BodyContact)>,
    list: &mut [DynamicBody],
    out: &mut Vec<BodyContact>,
) {
    if list.is_empty() || dt.is_nan() || dt <= 0.0 {
        return;
    }
    found.clear();
    let v = |p: bevy::math::Vec2| Vec2::new(p.x as f64, p.y as f64);
    // Body `e`'s material at world `p` along `n`: its speed, and how much a
    // unit impulse along n changes it (0 for a still, kinematic or
    // sleeping body, or none).
    let other_at = |e: Option<Entity>, p: Vec2, n: Vec2| {
        let Some(Ok((kind, at, turn, lin, ang, com, mass, _, locked, _, false))) = e.map(|e| bodies.get(e))
        else {
            return (0.0, 0.0);
        };
        let c = v(at.0 + *turn * com.map_or(bevy::math::Vec2::ZERO, |c| c.0));
        let w = ang.map_or(0.0, |w| w.0 as f64);
        let r = p - c;
        let velocity = lin.map_or(Vec2::zeros(), |l| v(l.0)) + w * Vec2::new(-r.y, r.x);
        match (kind.is_dynamic(), mass) {
            (true, Some((m, i))) => {
                let locked = locked.copied().unwrap_or_default();
                let free = |lock: bool, inverse: f32| if lock { 0.0 } else { inverse as f64 };
                let arm = r.x * n.y - r.y * n.x;
                let inverse = free(locked.is_translation_x_locked(), m.inverse()) * n.x * n.x
                    + free(locked.is_translation_y_locked(), m.inverse()) * n.y * n.y
                    + free(locked.is_rotation_locked(), i.inverse()) * arm * arm;
                (velocity.dot(&n), inverse)
            }
            _ => (velocity.dot(&n), 0.0),
        }
    };
    for pair in graph.iter_active_touching().chain(graph.iter_sleeping_touching()) {
        for (ours, other, sign) in [(pair.body1, pair.body2, 1.0), (pair.body2, pair.body1, -1.0)] {
            let Some(&k) = ours.and_then(|b| index.get(&b)) else {
                continue;
            };
            for manifold in &pair.manifolds {
                let n = v(manifold.normal) * sign;
                for point in &manifold.points {
                    let p = v(point.point);
                    let r = p - list[k].center;
                    let gap = (-point.penetration as f64).max(0.0);
                    let (speed, other_inverse) = other_at(other, p, n);
                    found.push((
                        k,
                        BodyContact {
                            a: [n.x, n.y, r.x * n.y - r.y * n.x],
                            b: speed + gap / dt,
                            other_inverse,
                        },
                    ));
                }
            }
        }
    }
    // Stable: each body's contacts stay in the order found.
    found.sort_by_key(|(k, _)| *k);
    let base = out.len();
    out.extend(found.iter().map(|(_, c)| *c));
    let mut start = 0;
    for (k, d) in list.iter_mut().enumerate() {
        let end = start + found[start..].iter().take_while(|(j, _)| *j == k).count();
        d.contacts = (base + start, base + end);
        start = end;
    }
}

/// `Writeback`: what the rings give dynamic bodies this tick (see
/// [`crate::coupling`]), applied to the bodies before avian steps them: an
/// impulse at once, and a force and torque about the centre of mass over
/// the step; the rings that pushed each body are counted for the next
/// tick's sharing.
pub(crate) fn push_bodies(
    time: Res<Time>,
    mut rings: Query<(Entity, &mut RingBody)>,
    mut dynamic: ResMut<DynamicBodies>,
    mut bodies: Query<Forces>,
    mut pushes: Local<Vec<crate::coupling::Push>>,
    mut counts: Local<Vec<u32>>,
) {
    let dynamic = &mut *dynamic;
    if dynamic.bodies.is_empty() || time.delta_secs_f64().is_nan() || time.delta_secs_f64() <= 0.0 {
        dynamic.shares.clear();
        return;
    }
    counts.clear();
    counts.resize(dynamic.bodies.len(), 0);
    for (entity, mut ring) in &mut rings {
        crate::coupling::applied(&mut ring, dynamic, &mut pushes);
        for i in &mut ring.tick_impulse {
            i.linear = Vec2::zeros();
            i.moment = 0.0;
        }
        // The push of a ring quiet at the tick's start does not keep the
        // body from falling asleep in avian (a box resting on a ring
        // sleeps, and the ring with it).
        let quiet = !dynamic.loud.contains(&entity);
        for p in pushes.iter() {
            counts[p.body] += 1;
            let Ok(mut forces) = bodies.get_mut(dynamic.bodies[p.body].entity) else {
                continue;
            };
            if quiet {
                apply(&mut forces.non_waking(), p);
            } else {
                apply(&mut forces, p);
            }
        }
    }
    dynamic.shares.clear();
    for (d, &n) in dynamic.bodies.iter().zip(counts.iter()) {
        if n > 0 {
            dynamic.shares.insert(d.entity, n);
        }
    }
}

/// One ring's push on a body: the impulse at once, the force and torque
/// over avian's step.
fn apply(forces: &mut impl WriteRigidBodyForces, p: &crate::coupling::Push) {
    let f32s = |v: Vec2| bevy::math::Vec2::new(v.x as f32, v.y as f32);
    forces.apply_linear_impulse(f32s(p.impulse));
    forces.apply_angular_impulse(p.angular_impulse as f32);
    forces.apply_force(f32s(p.force));
    forces.apply_torque(p.torque as f32);
}

/// After avian's step: where avian put each dynamic body the rings may
/// have touched (for `systems::correct`).
pub(crate) fn observe(
    mut dynamic: ResMut<DynamicBodies>,
    poses: Query<(&Position, &Rotation, &ComputedCenterOfMass)>,
) {
    for d in &mut dynamic.bodies {
        d.end = poses.get(d.entity).ok().map(|(at, turn, com)| {
            let c = at.0 + *turn * com.0;
            (Vec2::new(c.x as f64, c.y as f64), turn.as_radians() as f64)
        });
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
