//! Rings touching rings in the `Step` set (DESIGN §11): before the rings
//! are stepped, their predicted sweeps over the tick group them into
//! islands ([`softring::islands::Islands`]). A ring alone is stepped on its
//! own, in parallel with the others (`systems::step`); the rings of an
//! island are moved into a [`softring::World`] and stepped together, one
//! island after another, and moved back. Then the rings' actual sweeps are
//! compared: islands whose rings came within reach of each other although
//! their predictions did not (a ring thrown up by the floor faster than
//! velocity and gravity foretold) are merged and stepped again from the
//! tick's start, so no contact is missed (each pass merges two islands or
//! ends: at most one pass per ring). After the tick the rings of each
//! island that touch (within the contact barrier's reach) are listed;
//! `Writeback` turns the changes into [`RingsTouched`] and
//! [`RingsSeparated`] messages.

use crate::body::{RingBody, RingNodes, RingStats};
use crate::components::RingSurfaces;
use crate::coupling::DynamicBodies;
use crate::messages::{RingsSeparated, RingsTouched};
use crate::nearby::Colliders;
use bevy::ecs::entity::Entity;
use bevy::prelude::{MessageWriter, Query, Res, Resource};
use softring::islands::{Islands, Touching, bounds, grow, pad_for_radius};
use softring::summary::RingSummary;
use softring::{AdvanceStats, Checkpoint, CollisionLayers, World};

/// The rings' islands of this tick and the ring pairs touching, kept from
/// tick to tick (all buffers reused).
#[derive(Resource, Default)]
pub struct RingContacts {
    /// Rings stepped this tick, by entity.
    order: Vec<Entity>,
    layers: Vec<CollisionLayers>,
    islands: Islands,
    /// The pad of the islands' boxes this tick, m.
    pad: f64,
    world: Option<World>,
    /// Per ring of `order`: its simulation and run summary at the tick's
    /// start, to step it again from there.
    saved: Vec<(Checkpoint, RingSummary)>,
    /// Per ring of `order`, whether its island is stepped in this pass.
    pending: Vec<bool>,
    /// The rings (indices of `order`) that reached past their colliders'
    /// region in this pass.
    escaped: Vec<usize>,
    /// Island roots before a join.
    before: Vec<usize>,
    /// Per island member: its tick statistics and largest contact force.
    totals: Vec<(AdvanceStats, f64)>,
    /// Ring pairs touching at the end of this tick and of the last one,
    /// `(a, b)` with `a < b`, sorted.
    touching: Vec<(Entity, Entity)>,
    touched_before: Vec<(Entity, Entity)>,
    /// The search for them, and the pairs it found (indices of `order`).
    finder: Touching,
    pairs: Vec<(usize, usize)>,
    /// Per island member, its clock at the start of the tick.
    starts: Vec<f64>,
}

impl RingContacts {
    /// The ring pairs touching at the end of the last tick (`a < b`,
    /// sorted): within the contact barrier's reach of each other.
    pub fn touching(&self) -> &[(Entity, Entity)] {
        &self.touching
    }
}

/// What islands' steps need of the colliders: the index, the rings'
/// [`RingSurfaces`] and the dynamic bodies.
pub(crate) struct Reach<'a, 'w, 's> {
    pub(crate) colliders: &'a mut Colliders,
    pub(crate) only: &'a Query<'w, 's, &'static RingSurfaces>,
    pub(crate) bodies: &'a DynamicBodies,
}

/// What the `Step` system reads of a ring.
pub(crate) type RingParts = (
    Entity,
    &'static mut RingBody,
    &'static mut RingStats,
    &'static RingNodes,
);

/// The query of [`RingParts`].
pub(crate) type Rings<'w, 's> = bevy::prelude::Query<'w, 's, RingParts>;

/// Groups the steppable rings into islands over a tick of `dt`, marking
/// each ring's body with whether it is in one with others, puts the
/// colliders of dynamic bodies at their poses of the tick's start (see
/// [`crate::coupling::prepare`]), and saves each ring's start of the tick
/// (when there are two or more, or a ring was not given every collider:
/// either may have to be stepped again).
pub(crate) fn plan(
    contacts: &mut RingContacts,
    rings: &mut Rings,
    bodies: &DynamicBodies,
    colliders: &Colliders,
    dt: f64,
) {
    std::mem::swap(&mut contacts.touching, &mut contacts.touched_before);
    contacts.touching.clear();
    // A ring gone (despawned, or no longer built) wakes those it touched:
    // a sleeping ring it carried must fall.
    for &(a, b) in &contacts.touched_before {
        let gone = |e: Entity| rings.get(e).map_or(true, |(_, body, _, _)| body.sim.is_none());
        let (a_gone, b_gone) = (gone(a), gone(b));
        for (ring, other_gone) in [(a, b_gone), (b, a_gone)] {
            if other_gone && let Ok((_, mut body, _, _)) = rings.get_mut(ring) {
                body.wake();
            }
        }
    }
    contacts.order.clear();
    for (entity, mut body, stats, _) in rings.iter_mut() {
        if body.in_island {
            body.in_island = false;
        }
        // The reaction impulses are the tick's (a dynamic body took the
        // last tick's in its Writeback).
        for i in &mut body.tick_impulse {
            i.linear = softring::Vec2::zeros();
            i.moment = 0.0;
        }
        if !body.failed && body.sim.is_some() {
            contacts.order.push(entity);
            let summary = stats.summary;
            crate::coupling::prepare(&mut body, summary, bodies, dt);
        }
    }
    contacts.order.sort_unstable();
    contacts.islands.clear();
    contacts.layers.clear();
    // Every ring's start is saved, to step it again from: after a merge,
    // or after it reached past the colliders it was given.
    let total = colliders.count();
    let save = contacts.order.len() > 1
        || contacts.order.iter().any(|&e| {
            let (_, body, _, _) = rings.get(e).expect("a listed ring");
            body.surfaces.len() < total
        });
    contacts
        .saved
        .truncate(if save { contacts.order.len() } else { 0 });
    let mut radius: f64 = 0.0;
    for (i, &entity) in contacts.order.iter().enumerate() {
        let (_, mut body, stats, _) = rings.get_mut(entity).expect("a listed ring");
        let body = &mut *body;
        // An edit since the last tick (a teleport, an impulse, a force,
        // `RingBody::simulation_mut`) wakes a sleeping ring.
        let sim = body.sim.as_deref_mut().expect("a built ring");
        if body.seen_revision != body.revision {
            sim.wake();
            body.seen_revision = body.revision;
        }
        let sim = &*sim;
        contacts.islands.push(sim, dt);
        contacts.layers.push(sim.rod.layers());
        radius = radius.max(sim.rod.material().rod_radius);
        body.sweep = bounds(&sim.state.positions);
        body.tick_result = None;
        if save {
            match contacts.saved.get_mut(i) {
                Some((checkpoint, summary)) => {
                    sim.save(checkpoint);
                    *summary = stats.summary;
                }
                None => contacts.saved.push((Checkpoint::of(sim), stats.summary)),
            }
        }
    }
    contacts.pad = pad_for_radius(radius);
    contacts.islands.join(&contacts.layers, contacts.pad);
    contacts.islands.group();
    for k in 0..contacts.islands.count() {
        let island = contacts.islands.island(k);
        if island.len() > 1 {
            for &i in island {
                rings
                    .get_mut(contacts.order[i])
                    .expect("a listed ring")
                    .1
                    .in_island = true;
            }
        }
    }
}

/// Steps every island of more than one ring by `dt`, then steps again the
/// islands that met (see the module docs) and the rings whose sweep
/// reached a collider they were not given (see [`crate::nearby`]), those
/// with every collider. Each stepped ring's body keeps its tick
/// statistics and largest contact force for `finish`, as `systems::step`
/// does for a ring alone. A failed island's members that did not reach
/// the end of the tick are recovered (see [`Simulation::recover`]) and
/// reported.
pub(crate) fn step(contacts: &mut RingContacts, rings: &mut Rings, dt: f64, reach: &mut Reach) {
    let count = contacts.order.len();
    for k in 0..contacts.islands.count() {
        if contacts.islands.island(k).len() > 1 {
            step_island(contacts, k, rings, dt);
        }
    }
    contacts.pending.clear();
    contacts.pending.resize(count, false);
    let can_restart = contacts.saved.len() == count;
    // Each pass merges two islands or gives the rings that escaped their
    // region every collider (once each): at most 2 × count passes.
    for _ in 0..2 * count {
        for (i, &entity) in contacts.order.iter().enumerate() {
            let (_, body, _, _) = rings.get(entity).expect("a listed ring");
            contacts.islands.set_box(i, body.sweep);
        }
        contacts.before.clear();
        contacts.before.extend_from_slice(contacts.islands.roots());
        let joined = count > 1 && contacts.islands.join(&contacts.layers, contacts.pad);
        let RingContacts {
            order,
            islands,
            pending,
            before,
            escaped,
            ..
        } = contacts;
        pending.fill(false);
        for (i, &old) in before.iter().enumerate() {
            let root = islands.find(i);
            if root != old {
                pending[root] = true;
            }
        }
        escaped.clear();
        if can_restart {
            for (i, &entity) in order.iter().enumerate() {
                let (_, body, _, _) = rings.get(entity).expect("a listed ring");
                if reach.colliders.escapes(body, reach.only.get(entity).ok()) {
                    escaped.push(i);
                    pending[islands.find(i)] = true;
                }
            }
        }
        if !joined && escaped.is_empty() {
            break;
        }
        for i in 0..count {
            let root = islands.find(i);
            pending[i] = pending[root];
        }
        for (i, &entity) in contacts.order.iter().enumerate() {
            if contacts.pending[i] {
                let (_, mut body, mut stats, _) = rings.get_mut(entity).expect("a listed ring");
                restart(&mut body, &mut stats, &contacts.saved[i]);
                if contacts.escaped.contains(&i) {
                    let body = &mut *body;
                    bevy::log::debug!(
                        "ring {entity} reached past its colliders' region: stepped again with every collider"
                    );
                    reach.colliders.give(body, None, reach.only.get(entity).ok());
                    crate::coupling::prepare(body, stats.summary, reach.bodies, dt);
                }
            }
        }
        contacts.islands.group();
        for k in 0..contacts.islands.count() {
            if contacts.pending[contacts.islands.island(k)[0]] {
                step_island(contacts, k, rings, dt);
            }
        }
    }
    // The rings touching each other now.
    let RingContacts {
        order,
        touching,
        finder,
        pairs,
        ..
    } = contacts;
    finder.pairs(
        order.len(),
        |i| {
            let (_, body, _, _) = rings.get(order[i]).expect("a listed ring");
            body.sim.as_deref().expect("a built ring")
        },
        pairs,
    );
    touching.clear();
    touching.extend(
        pairs
            .iter()
            .map(|&(i, j)| (order[i].min(order[j]), order[i].max(order[j]))),
    );
    touching.sort_unstable();
}

/// Steps again, from the tick's start, every island of more than one ring
/// holding a ring of `marked`, each member first put back by `prepare`
/// (or from its saved start if `prepare` has none), and adds the members
/// to `marked`; each member's tick is taken in as a step's
/// (`systems::finish`).
#[cfg(feature = "avian")]
pub(crate) fn step_again(
    contacts: &mut RingContacts,
    rings: &mut Rings,
    dt: f64,
    marked: &mut Vec<Entity>,
    prepare: impl Fn(&mut RingBody, &mut RingStats) -> bool,
) {
    if contacts.order.len() < 2 || contacts.saved.len() < contacts.order.len() {
        return;
    }
    let mut todo: Vec<usize> = Vec::new();
    for &entity in marked.iter() {
        let Ok(i) = contacts.order.binary_search(&entity) else {
            continue;
        };
        if let Some(k) = (0..contacts.islands.count())
            .find(|&k| contacts.islands.island(k).len() > 1 && contacts.islands.island(k).contains(&i))
        {
            todo.push(k);
        }
    }
    todo.sort_unstable();
    todo.dedup();
    // Each member's first step, kept in case the island fails again.
    let mut kept: Vec<(Checkpoint, RingSummary)> = Vec::new();
    for k in todo {
        kept.clear();
        for j in 0..contacts.islands.island(k).len() {
            let i = contacts.islands.island(k)[j];
            let (_, mut body, mut stats, _) = rings.get_mut(contacts.order[i]).expect("a listed ring");
            kept.push((
                Checkpoint::of(body.sim.as_deref().expect("a built ring")),
                stats.summary,
            ));
            if !prepare(&mut body, &mut stats) {
                restart(&mut body, &mut stats, &contacts.saved[i]);
            }
        }
        step_island(contacts, k, rings, dt);
        let failed = contacts.islands.island(k).iter().any(|&i| {
            let (_, body, _, _) = rings.get(contacts.order[i]).expect("a listed ring");
            body.recovered.is_some()
        });
        for (j, (checkpoint, summary)) in kept.iter().enumerate() {
            let entity = contacts.order[contacts.islands.island(k)[j]];
            let (_, mut body, mut stats, _) = rings.get_mut(entity).expect("a listed ring");
            if failed {
                crate::systems::keep_first_step(&mut body, &mut stats, checkpoint, summary, entity);
            }
            if let Some((totals, force)) = body.tick_result.take() {
                crate::systems::finish(&mut body, &mut stats, totals, force, false);
            }
            marked.push(entity);
        }
    }
    marked.sort_unstable();
    marked.dedup();
}

/// A ring put back at the start of the tick, to be stepped again.
fn restart(body: &mut RingBody, stats: &mut RingStats, (checkpoint, summary): &(Checkpoint, RingSummary)) {
    body.restart(stats, checkpoint, summary);
}

/// Steps island `k` of the last grouping by `dt` in the contacts' world.
fn step_island(contacts: &mut RingContacts, k: usize, rings: &mut Rings, dt: f64) {
    let RingContacts {
        order,
        islands,
        world,
        totals,
        starts,
        saved,
        ..
    } = contacts;
    let island = islands.island(k);
    let world = world.get_or_insert_with(|| World::from_boxed(Vec::new()));
    world.sims.clear();
    starts.clear();
    for &i in island {
        let (_, mut body, _, _) = rings.get_mut(order[i]).expect("a listed ring");
        let sim = body.sim.take().expect("a built ring");
        starts.push(sim.state.time);
        world.sims.push(sim);
    }
    totals.clear();
    totals.resize(island.len(), (AdvanceStats::new(), 0.0));
    let advance = |world: &mut World, totals: &mut Vec<(AdvanceStats, f64)>, rings: &mut Rings| {
        let result = world.advance(dt, |j, rod, state, report| {
            let (_, mut body, mut stats, _) = rings.get_mut(order[island[j]]).expect("a listed ring");
            let (tick, force) = &mut totals[j];
            tick.record(report);
            *force = force.max(report.max_contact_impulse / report.dt);
            crate::body::add_impulses(&mut body.tick_impulse, state, report.dt);
            body.sweep = grow(body.sweep, &state.positions);
            stats.summary.observe(rod, state, report);
        });
        if let Err(e) = &result {
            for (tick, _) in totals.iter_mut() {
                tick.rejected += e.stats.rejected;
            }
        }
        result
    };
    let mut result = advance(world, totals, rings);
    if result.is_err() && saved.len() == order.len() {
        // Retried from the tick's start below dt_min, as a lone ring is.
        let mut settings = Vec::with_capacity(island.len());
        for (j, sim) in world.sims.iter_mut().enumerate() {
            let (checkpoint, summary) = &saved[island[j]];
            sim.restore(checkpoint);
            settings.push(*sim.settings());
            let _ = sim.set_settings(crate::systems::below_floor(*sim.settings()));
            let (_, mut body, mut stats, _) = rings.get_mut(order[island[j]]).expect("a listed ring");
            body.tick_impulse.fill(Default::default());
            body.sweep = bounds(&sim.state.positions);
            stats.summary = *summary;
        }
        result = advance(world, totals, rings);
        for (sim, s) in world.sims.iter_mut().zip(settings) {
            // The settings were valid before, so restoring them cannot fail.
            let _ = sim.set_settings(s);
        }
    }
    for (j, sim) in world.sims.drain(..).enumerate() {
        let (_, mut body, _, nodes) = rings.get_mut(order[island[j]]).expect("a listed ring");
        let body = &mut *body;
        body.sim = Some(sim);
        if let Err(e) = &result {
            let (end, time) = (
                starts[j] + dt,
                body.sim.as_deref().expect("just put back").state.time,
            );
            if time < end {
                body.recover(nodes, end, time, e.source.source.to_string());
            }
        }
        body.tick_result = Some(totals[j]);
    }
}

/// `Writeback`: [`RingsTouched`] for each ring pair touching now and not at
/// the last tick, [`RingsSeparated`] for each one the other way round, in
/// entity order.
pub(crate) fn messages(
    contacts: Res<RingContacts>,
    mut touched: MessageWriter<RingsTouched>,
    mut separated: MessageWriter<RingsSeparated>,
) {
    let (now, before) = (&contacts.touching, &contacts.touched_before);
    for &(a, b) in now.iter().filter(|p| before.binary_search(p).is_err()) {
        touched.write(RingsTouched { a, b });
    }
    for &(a, b) in before.iter().filter(|p| now.binary_search(p).is_err()) {
        separated.write(RingsSeparated { a, b });
    }
}
