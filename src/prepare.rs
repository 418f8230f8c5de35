//! The `Prepare` and `Pressure` sets: building rings, and taking what the
//! user wrote into their components (pose, velocity, forces, impulses,
//! gas) over into the simulations.

use crate::body::{RingBody, RingStats};
#[cfg(doc)]
use crate::components::SoftRing;
use crate::components::{
    BuiltShape, NodeForces, NodeImpulses, NodePins, RestShape, RingDamping, RingForce, RingGas, RingImpulse,
    RingMaterial, RingVelocity, component_of,
};
use crate::messages::RingInvalid;
use crate::{SoftRingGravity, SoftRingSolver};
use bevy::ecs::entity::Entity;
use bevy::log::error;
use bevy::math::{DVec2, Quat};
use bevy::prelude::{DetectChanges, MessageWriter, Mut, Query, Ref, Res, Time, Transform};
use softring::{BuildError, Environment, Gas, NodeConstraint, Pressure, RodState, Simulation, Vec2};

/// The angle about z of a rotation, rad: the twist about z of its
/// swing–twist decomposition, `2 atan2(q_z, q_w)`, in (−π, π]. Worked out
/// in f64 and independent of the quaternion's norm, so that a rotation
/// made from an f32 angle gives that angle to 1e-16.
pub(crate) fn angle_of(rotation: Quat) -> f64 {
    let a = 2.0 * (rotation.z as f64).atan2(rotation.w as f64);
    if a > std::f64::consts::PI {
        a - std::f64::consts::TAU
    } else if a <= -std::f64::consts::PI {
        a + std::f64::consts::TAU
    } else {
        a
    }
}

fn v(p: DVec2) -> Vec2 {
    Vec2::new(p.x, p.y)
}

/// Reports an invalid input of a ring.
fn report(invalid: &mut MessageWriter<RingInvalid>, ring: Entity, reason: String) {
    error!("ring {entity}: {reason}", entity = ring);
    invalid.write(RingInvalid { ring, reason });
}

/// The components a body is built from (rods have no gas).
type Spec<'a, S> = (
    Ref<'a, S>,
    Ref<'a, RingMaterial>,
    Ref<'a, RingDamping>,
    Option<Ref<'a, RingGas>>,
);

/// What a build writes.
type Built<'a> = (&'a mut RingVelocity, &'a mut RingBody, &'a mut RingStats);

/// How a ring is (re)built.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Build {
    /// At the spawn pose and motion.
    Spawn,
    /// A new shape at the old pose and rigid motion.
    Reshape,
    /// The same shape: the material or damping changed, the state is kept.
    Rematerial,
}

/// `Prepare` (first, once for rings and once for rods): builds new
/// bodies, rebuilds edited ones, passes changed gravity and solver
/// settings on.
///
/// - A new body (or one reset, or one whose build failed and whose
///   components changed since) starts at its `Transform`'s pose with its
///   [`RingVelocity`].
/// - A shape edit ([`SoftRing`], [`SoftRod`](crate::SoftRod)) rebuilds the
///   body at its current centre of mass, rotation and rigid motion.
/// - A [`RingMaterial`] or [`RingDamping`] edit keeps the body's state.
pub(crate) fn prepare<S: RestShape>(
    mut rings: Query<(Entity, Spec<S>, &Transform, Built)>,
    gravity: Res<SoftRingGravity>,
    solver: Res<SoftRingSolver>,
    mut invalid: MessageWriter<RingInvalid>,
) {
    let settings_changed = gravity.is_changed() || solver.is_changed();
    let settings = solver.0;
    let g = v(gravity.0);
    for (entity, (shape, material, damping, gas), transform, (mut velocity, mut body, mut stats)) in
        &mut rings
    {
        body.rebuilt = false;
        let edited = shape.is_changed() || material.is_changed() || damping.is_changed();
        let gas_changed = gas.as_ref().is_some_and(|g| g.is_changed());
        let fresh = body.reset_requested || (body.sim.is_none() && (!body.failed || edited || gas_changed));
        if !fresh && !edited {
            if settings_changed && let Some(sim) = body.sim.as_deref_mut() {
                sim.env.gravity = g;
                sim.wake();
                if let Err(e) = sim.set_settings(settings) {
                    error!("SoftRingSolver: {e}");
                }
            }
            continue;
        }
        let built_from: BuiltShape = S::clone(&shape).into();
        let mode = match () {
            _ if fresh => Build::Spawn,
            _ if body.shape.as_ref() != Some(&built_from) => Build::Reshape,
            _ => Build::Rematerial,
        };
        let gas = gas.map_or(Pressure::None, |g| g.0);
        let built = shape.build_rod(material.0, gas, damping.0).and_then(|rod| {
            let mut state = initial_state(mode, &rod, &mut body, transform, &mut velocity)?;
            if mode != Build::Rematerial {
                shape.constrain(&mut state)?;
            }
            let env = Environment {
                gravity: g,
                surfaces: Vec::new(),
            };
            Simulation::new(rod, state, env, settings)
        });
        body.reset_requested = false;
        match built {
            Ok(sim) => {
                if mode == Build::Spawn {
                    *stats = RingStats::default();
                    body.written = None;
                }
                body.sim = Some(Box::new(sim));
                body.failed = false;
            }
            Err(e) => {
                report(&mut invalid, entity, format!("{}.{e}", component_of(&e, S::NAME)));
                body.sim = None;
                body.failed = true;
            }
        }
        body.shape = Some(built_from);
        body.pins.clear();
        body.rebuilt = true;
        body.synced = None;
        body.revision += 1;
    }
}

/// The state a ring is built with (see [`Build`]).
fn initial_state(
    mode: Build,
    rod: &softring::Rod,
    body: &mut RingBody,
    transform: &Transform,
    velocity: &mut RingVelocity,
) -> Result<RodState, BuildError> {
    let old = body.sim.as_deref().filter(|_| mode != Build::Spawn);
    match old {
        Some(old) if mode == Build::Rematerial => Ok(RodState {
            gas: RodState::at_rest(rod).gas,
            ..old.state.clone()
        }),
        Some(old) => {
            let c = old.center_of_mass();
            let angle = old.rod.rotation_of(&old.state.positions, c);
            let (linear, angular) = old.state.rigid_velocity(&old.rod);
            let mut state = RodState::at_pose(rod, Vec2::zeros(), angle)?;
            let shift = c - state.center_of_mass(rod);
            state.move_rigidly(rod, shift, 0.0)?;
            state.add_rigid_velocity(rod, linear, angular)?;
            state.time = old.state.time;
            Ok(state)
        }
        None => {
            let (position, angle, motion) = match body.spawn {
                Some(spawn) if body.reset_requested => spawn,
                _ => {
                    let t = transform.translation;
                    let spawn = (
                        DVec2::new(t.x as f64, t.y as f64),
                        angle_of(transform.rotation),
                        *velocity,
                    );
                    body.spawn = Some(spawn);
                    spawn
                }
            };
            *velocity = motion;
            RodState::at_pose(rod, v(position), angle)?.with_rigid_velocity(
                rod,
                v(motion.linear),
                motion.angular,
            )
        }
    }
}

/// The force and impulse components of a ring.
type Pushes<'a> = (
    Option<Ref<'a, RingForce>>,
    Option<Ref<'a, NodeForces>>,
    Option<Mut<'a, RingImpulse>>,
    Option<Mut<'a, NodeImpulses>>,
    bevy::ecs::query::Has<crate::components::RingSleepingDisabled>,
);

/// `Prepare` (second): what the user wrote since the last tick, in this
/// order: a moved `Transform` moves the ring rigidly (a teleport: contacts
/// end, the velocity is kept); a written [`RingVelocity`] sets the rigid
/// motion (the deformation is kept); [`RingImpulse`] and [`NodeImpulses`]
/// are applied once and cleared; [`RingForce`] and [`NodeForces`] set the
/// external forces; [`RingSleepingDisabled`] keeps the ring awake.
///
/// [`RingSleepingDisabled`]: crate::RingSleepingDisabled A non-finite value is refused with a [`RingInvalid`]
/// and changes nothing.
pub(crate) fn motion(
    mut rings: Query<(Entity, &Transform, &mut RingVelocity, &mut RingBody, Pushes)>,
    mut invalid: MessageWriter<RingInvalid>,
) {
    for (entity, transform, mut velocity, mut body, (force, node_forces, impulse, node_impulses, awake)) in
        &mut rings
    {
        let body = &mut *body;
        let Some(sim) = body.sim.as_deref_mut() else {
            continue;
        };
        if awake {
            sim.wake();
        }
        let mut refuse = |reason: String| report(&mut invalid, entity, reason);
        if let Some(written) = body.written {
            let moved = transform.translation.truncate() - written.translation;
            if moved != bevy::math::Vec2::ZERO || transform.rotation != written.rotation {
                body.revision += 1;
                let offset = Vec2::new(moved.x as f64, moved.y as f64);
                let turn = angle_of(transform.rotation) - angle_of(written.rotation);
                if let Err(e) = sim.state.move_rigidly(&sim.rod, offset, turn) {
                    refuse(format!("Transform: {e}; the ring stays where it was"));
                }
            }
            if *velocity != written.velocity {
                body.revision += 1;
                let (linear, angular) = sim.state.rigid_velocity(&sim.rod);
                let change = sim.state.add_rigid_velocity(
                    &sim.rod,
                    v(velocity.linear) - linear,
                    velocity.angular - angular,
                );
                if let Err(e) = change {
                    refuse(format!("RingVelocity.{e}; the motion is unchanged"));
                    *velocity = written.velocity;
                }
            }
        }
        if let Some(mut impulse) = impulse.filter(|i| **i != RingImpulse::default()) {
            body.revision += 1;
            let mass = sim.rod.total_mass();
            let inertia = sim.state.moment_of_inertia(&sim.rod);
            let spin = if inertia > 0.0 {
                impulse.angular / inertia
            } else {
                0.0
            };
            if let Err(e) = sim
                .state
                .add_rigid_velocity(&sim.rod, v(impulse.linear) / mass, spin)
            {
                refuse(format!("RingImpulse.{e}; not applied"));
            }
            *impulse = RingImpulse::default();
        }
        if let Some(mut impulses) = node_impulses.filter(|i| !i.0.is_empty()) {
            body.revision += 1;
            for &(node, j) in &impulses.0 {
                match sim.rod.masses().get(node) {
                    Some(m) if j.is_finite() => sim.state.velocities[node] += v(j) / *m,
                    Some(_) => refuse(format!("NodeImpulses: node {node}: {j} is not finite; skipped")),
                    None => refuse(format!(
                        "NodeImpulses: node {node} out of range (the ring has {}); skipped",
                        sim.rod.nodes()
                    )),
                }
            }
            impulses.0.clear();
        }
        let wanted = force.is_some() || node_forces.is_some();
        let changed = force.as_ref().is_some_and(|f| f.is_changed())
            || node_forces.as_ref().is_some_and(|f| f.is_changed());
        if changed || (wanted && body.rebuilt) || (body.forced && !wanted) {
            body.revision += 1;
            body.forced = wanted;
            let total = force.map_or(DVec2::ZERO, |f| f.0);
            if !total.is_finite() {
                refuse(format!(
                    "RingForce: {total} is not finite; the forces are unchanged"
                ));
                continue;
            }
            let mass = sim.rod.total_mass();
            let forces = &mut sim.state.external_forces;
            for (f, m) in forces.iter_mut().zip(sim.rod.masses()) {
                *f = v(total) * (m / mass);
            }
            for &(node, f) in node_forces.as_ref().map_or(&[][..], |n| &n.0[..]) {
                match forces.get_mut(node) {
                    Some(slot) if f.is_finite() => *slot += v(f),
                    Some(_) => refuse(format!("NodeForces: node {node}: {f} is not finite; skipped")),
                    None => refuse(format!(
                        "NodeForces: node {node} out of range (the ring has {}); skipped",
                        forces.len()
                    )),
                }
            }
        }
    }
}

/// `Pressure`: a changed [`RingGas`] re-pressurises the ring in place
/// (ideal gas: the pressure at the rest area, `C = p·A0`). A pressure the
/// rod could not be built with (negative or not finite, constant beyond
/// what the rod holds, any on an open rod: `softring::Gas::of`) is
/// reported as [`RingInvalid`] and the gas stays as it was.
pub(crate) fn pressure(
    mut rings: Query<(Entity, Ref<RingGas>, &mut RingBody)>,
    mut invalid: MessageWriter<RingInvalid>,
) {
    for (entity, gas, mut body) in &mut rings {
        if !gas.is_changed() || body.rebuilt {
            continue;
        }
        let Some(sim) = body.sim.as_deref_mut() else {
            continue;
        };
        let checked = Gas::of(&sim.rod, gas.0);
        match checked {
            Ok(gas) => {
                sim.state.gas = gas;
                sim.wake();
            }
            Err(e) => report(&mut invalid, entity, format!("RingGas.{e}; the gas is unchanged")),
        }
    }
}

/// `Prepare` (last): [`NodePins`]. A pin seen for the first time keeps
/// its node's offset in the pinned entity's frame; every tick, the node
/// gets the velocity that takes it to that offset in the entity's pose at
/// the tick's end. Nodes no longer pinned are freed (a rod's clamped
/// nodes stay clamped).
/// A [`RingCollision`](crate::components::RingCollision) edit, or a
/// rebuild, sets the rod's friction and layers (a ring without one keeps
/// the defaults the rod was built with).
pub(crate) fn collision(
    mut rings: bevy::prelude::Query<(
        bevy::prelude::Ref<crate::components::RingCollision>,
        &mut RingBody,
    )>,
) {
    for (collision, mut body) in &mut rings {
        if !collision.is_changed() && !body.rebuilt {
            continue;
        }
        let Some(sim) = body.sim.as_deref_mut() else {
            continue;
        };
        sim.wake();
        let rod = &sim.rod;
        if rod.friction() == collision.friction && rod.layers() == collision.layers {
            continue;
        }
        match rod.clone().with_friction(collision.friction) {
            Ok(rod) => sim.rod = rod.with_layers(collision.layers),
            Err(e) => bevy::log::error!("RingCollision.{e}"),
        }
    }
}

pub(crate) fn pins(
    time: Res<Time>,
    mut bodies: Query<(Entity, &mut RingBody, Option<&NodePins>, Option<&crate::SoftRod>)>,
    poses: Query<&Transform>,
    mut invalid: MessageWriter<RingInvalid>,
) {
    let dt = time.delta_secs_f64();
    for (entity, mut body, pins, rod) in &mut bodies {
        let body = &mut *body;
        let wanted = pins.map_or(&[][..], |p| &p.0[..]);
        if body.pins.is_empty() && wanted.is_empty() {
            continue;
        }
        let Some(sim) = body.sim.as_deref_mut() else {
            continue;
        };
        let pose = |e: Entity| {
            poses.get(e).ok().map(|t| {
                let (sin, cos) = angle_of(t.rotation).sin_cos();
                (
                    Vec2::new(t.translation.x as f64, t.translation.y as f64),
                    sin,
                    cos,
                )
            })
        };
        // Pins that went away free their nodes.
        let clamped = |node: usize| rod.is_some_and(|r| r.clamped.contains(&node));
        body.pins.retain(|&(node, e, _)| {
            let keep = wanted.contains(&(node, e));
            if !keep && !clamped(node) && node < sim.state.nodes() {
                sim.state.constraints[node] = NodeConstraint::Free;
            }
            keep
        });
        for &(node, e) in wanted {
            if body.pins.iter().any(|p| p.0 == node && p.1 == e) {
                continue;
            }
            let Some(&x) = sim.state.positions.get(node) else {
                let nodes = sim.state.nodes();
                let reason = format!("NodePins: node {node} out of range (the body has {nodes}); skipped");
                report(&mut invalid, entity, reason);
                continue;
            };
            let Some((t, sin, cos)) = pose(e) else {
                let reason = format!("NodePins: node {node}: entity {e} has no Transform; skipped");
                report(&mut invalid, entity, reason);
                continue;
            };
            let local = softring::math::rotate(x - t, -sin, cos);
            body.pins.push((node, e, DVec2::new(local.x, local.y)));
        }
        body.revision += 1;
        for &(node, e, local) in &body.pins {
            let velocity = match pose(e) {
                Some((t, sin, cos)) if dt > 0.0 => {
                    let target = t + softring::math::rotate(v(local), sin, cos);
                    (target - sim.state.positions[node]) / dt
                }
                _ => Vec2::zeros(),
            };
            sim.state.constraints[node] = NodeConstraint::Fixed(velocity);
        }
    }
}
