//! Rings touching rings in the `Step` set (DESIGN §11): before the rings
//! are stepped, their predicted sweeps over the tick group them into
//! islands ([`softring::islands::Islands`]). A ring alone is stepped on its
//! own, in parallel with the others (`systems::step`); the rings of an
//! island are moved into a [`softring::World`] and stepped together, one
//! island after another, and moved back. After the tick the rings of each
//! island that touch (within the contact barrier's reach) are listed;
//! `Writeback` turns the changes into [`RingsTouched`] and
//! [`RingsSeparated`] messages.

use crate::body::{RingBody, RingNodes, RingStats};
use crate::messages::{RingsSeparated, RingsTouched};
use bevy::ecs::entity::Entity;
use bevy::prelude::{MessageWriter, Res, Resource};
use softring::islands::{Islands, pad_for_radius};
use softring::{AdvanceStats, CollisionLayers, Simulation, World};

/// The rings' islands of this tick and the ring pairs touching, kept from
/// tick to tick (all buffers reused).
#[derive(Resource, Default)]
pub struct RingContacts {
    /// Rings stepped this tick, by entity.
    order: Vec<Entity>,
    layers: Vec<CollisionLayers>,
    islands: Islands,
    world: Option<World>,
    /// Per island member: its tick statistics and largest contact force.
    totals: Vec<(AdvanceStats, f64)>,
    /// Ring pairs touching at the end of this tick and of the last one,
    /// `(a, b)` with `a < b`, sorted.
    touching: Vec<(Entity, Entity)>,
    touched_before: Vec<(Entity, Entity)>,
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
/// each ring's body with whether it is in one with others.
pub(crate) fn plan(contacts: &mut RingContacts, rings: &mut Rings, dt: f64) {
    std::mem::swap(&mut contacts.touching, &mut contacts.touched_before);
    contacts.touching.clear();
    contacts.order.clear();
    for (entity, mut body, _, _) in rings.iter_mut() {
        if body.in_island {
            body.in_island = false;
        }
        if !body.failed && body.sim.is_some() {
            contacts.order.push(entity);
        }
    }
    contacts.order.sort_unstable();
    contacts.islands.clear();
    contacts.layers.clear();
    let mut radius: f64 = 0.0;
    for &entity in &contacts.order {
        let (_, body, _, _) = rings.get(entity).expect("a listed ring");
        let sim = body.sim.as_deref().expect("a built ring");
        contacts.islands.push(sim, dt);
        contacts.layers.push(sim.rod.layers());
        radius = radius.max(sim.rod.material().rod_radius);
    }
    contacts.islands.join(&contacts.layers, pad_for_radius(radius));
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

/// Steps every island of more than one ring by `dt` (see the module
/// docs); `finish` then takes each member's tick statistics and largest
/// contact force, as `systems::step` does for a ring alone. A failed
/// island's members that did not reach the end of the tick are recovered
/// (see [`Simulation::recover`]) and reported.
pub(crate) fn step(
    contacts: &mut RingContacts,
    rings: &mut Rings,
    dt: f64,
    finish: impl Fn(&mut RingBody, &mut RingStats, &RingNodes, AdvanceStats, f64),
) {
    let RingContacts {
        order,
        islands,
        world,
        totals,
        touching,
        starts,
        ..
    } = contacts;
    let world = world.get_or_insert_with(|| World::from_boxed(Vec::new()));
    for k in 0..islands.count() {
        let island = islands.island(k);
        if island.len() < 2 {
            continue;
        }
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
        let result = world.advance(dt, |j, rod, state, report| {
            let (_, mut body, mut stats, _) = rings.get_mut(order[island[j]]).expect("a listed ring");
            let (tick, force) = &mut totals[j];
            tick.record(report);
            *force = force.max(report.max_contact_impulse / report.dt);
            for (c, f) in state.contacts.iter().zip(&state.normal_forces) {
                if let Some(k) = c.surface() {
                    body.tick_impulse[k] += f * report.dt;
                }
            }
            stats.summary.observe(rod, state, report);
        });
        if let Err(e) = &result {
            for (tick, _) in totals.iter_mut() {
                tick.rejected += e.stats.rejected;
            }
        }
        for (j, sim) in world.sims.drain(..).enumerate() {
            let (_, mut body, mut stats, nodes) = rings.get_mut(order[island[j]]).expect("a listed ring");
            body.sim = Some(sim);
            if let Err(e) = &result {
                let end = starts[j] + dt;
                let body = &mut *body;
                let sim = body.sim.as_deref_mut().expect("just put back");
                if sim.state.time < end {
                    let fallback = (nodes.current.len() == sim.rod.nodes()).then(|| {
                        body.fallback.clear();
                        body.fallback
                            .extend(nodes.current.iter().map(|p| softring::Vec2::new(p.x, p.y)));
                        body.fallback.as_slice()
                    });
                    let time = sim.state.time;
                    sim.recover(fallback);
                    sim.state.time = end;
                    body.recovered = Some((time, e.source.source.to_string()));
                }
            }
            let (tick, force) = totals[j];
            finish(&mut body, &mut stats, nodes, tick, force);
        }
        // The members touching each other now.
        for (a, &i) in island.iter().enumerate() {
            for &j in &island[a + 1..] {
                let (ea, eb) = (order[i], order[j]);
                let [(_, ba, _, _), (_, bb, _, _)] = rings.get_many([ea, eb]).expect("listed rings");
                let (Some(sa), Some(sb)) = (ba.sim.as_deref(), bb.sim.as_deref()) else {
                    continue;
                };
                if touch(sa, sb) {
                    touching.push((ea.min(eb), ea.max(eb)));
                }
            }
        }
    }
    touching.sort_unstable();
}

/// Whether two rods are within the contact barrier's reach of each other
/// (a node of one within the sum of the rod radii plus the reach of an
/// edge of the other).
fn touch(a: &Simulation, b: &Simulation) -> bool {
    let (ra, rb) = (a.rod.material().rod_radius, b.rod.material().rod_radius);
    let range = ra + rb + softring::pairs::REACH_PER_RADIUS * ra.min(rb);
    let near = |x: &[softring::Vec2], y: &[softring::Vec2], closed: bool| {
        let edges = if closed { y.len() } else { y.len() - 1 };
        x.iter().any(|&p| {
            (0..edges).any(|e| {
                let (u, v) = (y[e], y[(e + 1) % y.len()]);
                softring::terms::barrier::distance(p, u, v) < range
            })
        })
    };
    let (xa, xb) = (&a.state.positions, &b.state.positions);
    near(xa, xb, b.rod.is_closed()) || near(xb, xa, a.rod.is_closed())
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
