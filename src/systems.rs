//! The systems of the `Contacts`, `Step` and `Writeback` sets of
//! [`SoftRingSystems`](crate::SoftRingSystems) (`Prepare` and `Pressure`
//! are in `prepare.rs`).

use crate::body::{ContactEvent, RingBody, RingNodes, RingStats, Staged, Written};
use crate::components::RingVelocity;
use crate::diagnostics::StepTime;
use crate::islands::{RingContacts, RingParts};
use crate::messages::{ContactEnded, ContactStarted, RingRecovered, StepFailed};
use bevy::ecs::batching::BatchingStrategy;
use bevy::ecs::entity::Entity;
use bevy::log::{error, warn};
use bevy::math::{DVec2, Quat, Vec3};
use bevy::prelude::{MessageWriter, Query, Res, ResMut, Time, Transform};
use softring::Simulation;

/// `Step`: advances every ring by the schedule's delta (the fixed timestep
/// in `FixedUpdate`) with adaptive substeps. Rings alone over the tick
/// (see [`crate::islands`]) are stepped in parallel on the task pool; the
/// rings of each island that may touch are stepped together after them.
/// Each ring's (or island's) result depends on its own data only, so the
/// thread count never changes it.
pub(crate) fn step(
    time: Res<Time>,
    mut rings: Query<RingParts>,
    mut contacts: ResMut<RingContacts>,
    mut wall: ResMut<StepTime>,
    bodies: Res<crate::coupling::DynamicBodies>,
    (mut colliders, only): (
        ResMut<crate::nearby::Colliders>,
        Query<&'static crate::components::RingSurfaces>,
    ),
) {
    let dt = time.delta_secs_f64();
    if dt.is_nan() || dt <= 0.0 {
        return;
    }
    let started = std::time::Instant::now();
    crate::islands::plan(&mut contacts, &mut rings, &bodies, &colliders, dt);
    // Many small batches: rings cost from one to several Newton solves a
    // substep (flight, landing, rolling), and with one batch per thread the
    // thread with the harder half keeps the others waiting (512 rings on 2
    // threads: 93 % of the threads' time busy in the step, 97–98 % with 32
    // batches per thread).
    let batches = BatchingStrategy::new().batches_per_thread(32);
    rings
        .par_iter_mut()
        .batching_strategy(batches.clone())
        .for_each(|(_, mut body, mut stats, nodes)| {
            let body = &mut *body;
            if body.failed || body.in_island || body.sim.is_none() {
                return;
            }
            body.tick_result = Some(if body.coupling.has_links() {
                crate::coupling::tick(body, &mut stats, nodes, dt, &bodies, advance_ring)
            } else {
                advance_ring(body, &mut stats, nodes, dt)
            });
        });
    let mut reach = crate::islands::Reach {
        colliders: &mut colliders,
        only: &only,
        bodies: &bodies,
    };
    crate::islands::step(&mut contacts, &mut rings, dt, &mut reach);
    rings
        .par_iter_mut()
        .batching_strategy(batches)
        .for_each(|(_, mut body, mut stats, _)| {
            if let Some((totals, force)) = body.tick_result.take() {
                finish(&mut body, &mut stats, totals, force, true);
            }
        });
    wall.0 = started.elapsed().as_secs_f64();
}

/// The staged pose written to the ring's components: `Transform` at the
/// centre of mass with the best-fit rotation, [`RingVelocity`], and the
/// node positions (the current ones become the previous ones if
/// `advance`, else they are replaced).
fn write_pose(
    body: &mut RingBody,
    nodes: &mut RingNodes,
    transform: &mut Transform,
    velocity: &mut RingVelocity,
    advance: bool,
) {
    let staged = &mut body.staged;
    staged.revision = None;
    let c = staged.center;
    transform.translation = Vec3::new(c.x as f32, c.y as f32, transform.translation.z);
    transform.rotation = Quat::from_rotation_z(staged.angle as f32);
    *velocity = staged.velocity;
    if advance {
        // The staged positions become the current ones; the buffer of the
        // previous ones is staged into next time.
        std::mem::swap(&mut nodes.previous, &mut nodes.current);
        std::mem::swap(&mut nodes.current, &mut staged.positions);
        nodes.previous_center = nodes.current_center;
    } else {
        nodes.current.clone_from(&staged.positions);
    }
    nodes.current_center = c;
    if nodes.previous.len() != nodes.current.len() {
        nodes.previous.clone_from(&nodes.current);
        nodes.previous_center = nodes.current_center;
    }
    body.written = Some(Written {
        translation: transform.translation.truncate(),
        rotation: transform.rotation,
        velocity: *velocity,
    });
}

/// After the dynamic bodies' engine has stepped (feature `avian`, in its
/// schedule): a ring with a node inside a dynamic body's collider where
/// the engine put the body (which it moved otherwise than the ring's step
/// assumed, by its contacts with other bodies, say) is stepped again over
/// the tick, alone or with its island, with the bodies' colliders moving
/// as they actually did, and its pose written again. So no node ends a
/// tick inside a collider, whatever the engine did with the body; the
/// push the body got stays the first step's.
#[cfg(feature = "avian")]
pub(crate) fn correct(
    time: Res<Time>,
    mut rings: bevy::prelude::ParamSet<(Query<RingParts>, Query<RingPose>)>,
    mut contacts: ResMut<RingContacts>,
    bodies: Res<crate::coupling::DynamicBodies>,
    mut marked: bevy::prelude::Local<Vec<Entity>>,
) {
    let dt = time.delta_secs_f64();
    if bodies.bodies.is_empty() || dt.is_nan() || dt <= 0.0 {
        return;
    }
    marked.clear();
    {
        let mut parts = rings.p0();
        for (entity, body, _, _) in parts.iter() {
            if !body.failed
                && body.coupling.has_links()
                && crate::coupling::needs_correction(body, &bodies, dt)
            {
                marked.push(entity);
            }
        }
        if marked.is_empty() {
            return;
        }
        for &entity in marked.iter() {
            let Ok((_, mut body, mut stats, nodes)) = parts.get_mut(entity) else {
                continue;
            };
            let (body, stats) = (&mut *body, &mut *stats);
            let Some(kept) = body
                .sim
                .as_deref()
                .filter(|_| !body.in_island)
                .map(softring::Checkpoint::of)
            else {
                continue;
            };
            let summary = stats.summary;
            if !crate::coupling::follow_actual(body, stats, &bodies, dt) {
                continue;
            }
            let (totals, force) = advance_ring(body, stats, nodes, dt);
            if body.recovered.is_some() {
                keep_first_step(body, stats, &kept, &summary, entity);
            }
            finish(body, stats, totals, force, false);
        }
        crate::islands::step_again(&mut contacts, &mut parts, dt, &mut marked, |body, stats| {
            crate::coupling::follow_actual(body, stats, &bodies, dt)
        });
    }
    let mut poses = rings.p1();
    for &entity in marked.iter() {
        if let Ok((mut body, mut nodes, mut transform, mut velocity)) = poses.get_mut(entity)
            && body.staged.revision.is_some()
        {
            write_pose(&mut body, &mut nodes, &mut transform, &mut velocity, false);
        }
    }
}

/// What [`correct`] writes of a ring.
#[cfg(feature = "avian")]
type RingPose = (
    &'static mut RingBody,
    &'static mut RingNodes,
    &'static mut Transform,
    &'static mut RingVelocity,
);

/// A ring whose step again with the bodies' actual motion (see
/// `correct`) failed keeps its first step (`kept`, `summary`): a body
/// the engine pushed into it stays there for a tick, reported.
#[cfg(feature = "avian")]
pub(crate) fn keep_first_step(
    body: &mut RingBody,
    stats: &mut RingStats,
    kept: &softring::Checkpoint,
    summary: &softring::summary::RingSummary,
    entity: Entity,
) {
    if let Some((time, reason)) = body.recovered.take() {
        warn!(
            "ring {entity}: cannot follow a dynamic body's actual motion at t = {time} s ({reason}); a node stays inside it"
        );
    }
    body.failure = None;
    if let Some(sim) = body.sim.as_deref_mut() {
        sim.restore(kept);
    }
    stats.summary = *summary;
}

/// A lone ring's tick of `dt`: adaptive substeps, a failure retried below
/// `dt_min` and, if the retry fails too, the ring recovered. Returns the
/// tick's statistics and largest contact force.
pub(crate) fn advance_ring(
    body: &mut RingBody,
    stats: &mut RingStats,
    nodes: &RingNodes,
    dt: f64,
) -> (softring::AdvanceStats, f64) {
    let Some(sim) = body.sim.as_deref_mut() else {
        return (softring::AdvanceStats::new(), 0.0);
    };
    let impulses = &mut body.tick_impulse;
    let sweep = &mut body.sweep;
    let summary = &mut stats.summary;
    let mut force: f64 = 0.0;
    let mut observer = |rod: &softring::Rod, state: &softring::RodState, report: &softring::StepReport| {
        force = force.max(report.max_contact_impulse / report.dt);
        crate::body::add_impulses(impulses, state, report.dt);
        *sweep = softring::islands::grow(*sweep, &state.positions);
        summary.observe(rod, state, report);
    };
    let start = sim.state.time;
    let mut totals = softring::AdvanceStats::new();
    let result = match sim.advance_observing(dt, &mut observer) {
        Ok(s) => Ok(s),
        Err(first) => {
            // Retried below dt_min, down to the hard floor; the retry's
            // step budget bounds its cost.
            totals.merge(&first.stats);
            body.failure = Some((first.time, first.source.to_string()));
            let remaining = start + dt - sim.state.time;
            retry_below_floor(sim, remaining, &mut observer)
        }
    };
    match result {
        Ok(s) => totals.merge(&s),
        Err(retry) => {
            totals.merge(&retry.stats);
            body.recover(nodes, start + dt, retry.time, retry.source.to_string());
        }
    }
    (totals, force)
}

/// A stepped ring's tick: its statistics taken in, and Writeback's figures
/// worked out while its data is in this thread's cache (Writeback itself
/// then only copies them).
pub(crate) fn finish(
    body: &mut RingBody,
    stats: &mut RingStats,
    totals: softring::AdvanceStats,
    force: f64,
    events: bool,
) {
    let Some(sim) = body.sim.as_deref() else { return };
    stats.steps_accepted += totals.accepted;
    stats.steps_rejected += totals.rejected;
    stats.newton_iterations += totals.newton_iterations;
    stats.factorizations += totals.factorizations;
    stats.rounds += totals.rounds;
    stats.tick = totals;
    stats.last_dt_min = totals.dt_smallest;
    stats.last_dt_max = totals.dt_largest;
    stats.last_max_impulse = totals.max_impulse;
    stats.last_max_force = force;
    stats.time = sim.state.time;
    stats.sleeping = sim.is_sleeping();
    stats.pressure = sim.state.pressure();
    stats.area_ratio = if sim.rod.is_closed() {
        sim.state.area() / sim.rod.rest_area()
    } else {
        1.0
    };
    if events {
        work_out_figures(body);
    } else if let Some(sim) = body.sim.as_deref() {
        stage(&mut body.staged, sim);
    }
    body.staged.revision = Some(body.revision);
}

/// How far below its `dt_min` a ring whose advance failed is retried.
const RETRY_FLOOR_FACTOR: f64 = 1.0 / 64.0;

/// The smallest step a retry takes, s.
const HARD_FLOOR: f64 = 1e-9;

/// `settings` with `dt_min` lowered to [`RETRY_FLOOR_FACTOR`] of itself
/// (not below [`HARD_FLOOR`]), for a retry.
pub(crate) fn below_floor(settings: softring::SolverSettings) -> softring::SolverSettings {
    softring::SolverSettings {
        dt_min: (settings.dt_min * RETRY_FLOOR_FACTOR)
            .max(HARD_FLOOR)
            .min(settings.dt_min),
        ..settings
    }
}

/// Advances `sim` by `remaining` seconds with `dt_min` lowered to
/// [`RETRY_FLOOR_FACTOR`] of itself (not below [`HARD_FLOOR`]), the
/// settings restored afterwards.
fn retry_below_floor(
    sim: &mut Simulation,
    remaining: f64,
    observer: &mut impl FnMut(&softring::Rod, &softring::RodState, &softring::StepReport),
) -> Result<softring::AdvanceStats, softring::AdvanceError> {
    let settings = *sim.settings();
    let result = match sim.set_settings(below_floor(settings)) {
        Ok(()) if remaining > 0.0 => sim.advance_observing(remaining, &mut *observer),
        _ => Ok(softring::AdvanceStats::new()),
    };
    // The settings were valid before, so restoring them cannot fail.
    let _ = sim.set_settings(settings);
    result
}

/// `Writeback`: Transform at the centre of mass with the best-fit rotation
/// from the rest shape; node positions for interpolation; contact and
/// failure messages. The step leaves the figures of each ring it stepped
/// (see [`stage`], [`contact_events`]); a ring not stepped in this tick, or
/// changed through its `RingBody` since, has them worked out here.
pub(crate) fn writeback(
    mut rings: Query<(
        Entity,
        &mut RingBody,
        &mut RingNodes,
        &mut Transform,
        &mut RingVelocity,
    )>,
    mut started: MessageWriter<ContactStarted>,
    mut ended: MessageWriter<ContactEnded>,
    mut failed: MessageWriter<StepFailed>,
    mut recovered: MessageWriter<RingRecovered>,
) {
    for (entity, mut body, mut nodes, mut transform, mut velocity) in &mut rings {
        let body = &mut *body;
        if let Some((time, reason)) = body.failure.take() {
            warn!("ring {entity}: step failed at t = {time} s, retried below dt_min: {reason}");
            failed.write(StepFailed {
                ring: entity,
                time,
                reason,
            });
        }
        if let Some((time, reason)) = body.recovered.take() {
            error!("ring {entity}: recovered at t = {time} s (rest shape, momentum kept): {reason}");
            recovered.write(RingRecovered {
                ring: entity,
                time,
                reason,
            });
        }
        if body.sim.is_none() {
            continue;
        }
        if body.staged.revision != Some(body.revision) {
            work_out_figures(body);
        }
        // A sleeping ring whose pose is written already is left alone:
        // its components do not show as changed while it sleeps.
        let unmoved = body.sim.as_deref().is_some_and(|s| s.is_sleeping())
            && body.written.is_some()
            && nodes.previous == nodes.current
            && body.staged.positions == nodes.current;
        if !unmoved {
            write_pose(body, &mut nodes, &mut transform, &mut velocity, true);
        }
        for event in body.events.drain(..) {
            match event {
                ContactEvent::Started(surface, impulse) => {
                    started.write(ContactStarted {
                        ring: entity,
                        surface,
                        impulse,
                    });
                }
                ContactEvent::Ended(surface, impulse) => {
                    ended.write(ContactEnded {
                        ring: entity,
                        surface,
                        impulse,
                    });
                }
            }
        }
    }
}

/// A built ring's Writeback figures from its simulation: the pose and node
/// positions staged, the contact events found.
fn work_out_figures(body: &mut RingBody) {
    let Some(sim) = body.sim.as_deref() else { return };
    stage(&mut body.staged, sim);
    contact_events(
        sim,
        &body.surfaces,
        &mut body.touching,
        &mut body.tick_impulse,
        &mut body.events,
    );
}

/// The ring's centre of mass, rotation and node positions into `staged`.
fn stage(staged: &mut Staged, sim: &Simulation) {
    let c = sim.center_of_mass();
    staged.center = DVec2::new(c.x, c.y);
    staged.angle = sim.rod.rotation_of(&sim.state.positions, c);
    let (linear, angular) = sim.state.rigid_velocity(&sim.rod);
    staged.velocity = RingVelocity {
        linear: DVec2::new(linear.x, linear.y),
        angular,
    };
    staged.positions.clear();
    staged
        .positions
        .extend(sim.state.positions.iter().map(|p| DVec2::new(p.x, p.y)));
}

/// Which surfaces are touched now, against the last tick: a contact that
/// ended or started becomes an event; the tick's impulses (taken out of
/// `tick_impulse`) add to the contacts, the last tick's too (a contact
/// that ends this tick pushed during it), and a surface pushed within the
/// tick but no longer touched at its end starts and ends in it.
fn contact_events(
    sim: &Simulation,
    surfaces: &[Entity],
    touching: &mut Vec<(Entity, f64)>,
    tick_impulse: &mut [crate::body::SurfaceImpulse],
    events: &mut Vec<ContactEvent>,
) {
    let touches = |k: usize| sim.state.contacts.iter().any(|c| c.surface() == Some(k));
    for (k, &surface) in surfaces.iter().enumerate() {
        let impulse = tick_impulse
            .get_mut(k)
            .map_or(0.0, |i| std::mem::take(&mut i.normal));
        if let Some(entry) = touching.iter_mut().find(|(e, _)| *e == surface) {
            entry.1 += impulse;
        } else if touches(k) || impulse > 0.0 {
            events.push(ContactEvent::Started(surface, impulse));
            touching.push((surface, impulse));
        }
    }
    touching.retain(|&(surface, total)| {
        // (A collider of several parts is touched if any part is.)
        let still = surfaces
            .iter()
            .enumerate()
            .any(|(k, e)| *e == surface && touches(k));
        if !still {
            events.push(ContactEvent::Ended(surface, total));
        }
        still
    });
}
