//! The `Contacts` set, the plugin's broad phase against colliders: every
//! surface and collider of the tick in one list ([`Colliders`]), the
//! finite ones in a box tree over their boxes swept across the tick, and
//! each ring given only those within reach of its predicted sweep (and
//! the unbounded ones, half-planes). A ring's step then works on a few
//! surfaces whatever the level holds. After the step, a ring whose actual
//! sweep reached a collider it was not given (knocked further than its
//! prediction by another ring, say) is stepped again over the tick with
//! every collider ([`Colliders::escapes`], in `islands::step`).

use crate::body::RingBody;
use crate::colliders::{BuiltCollider, ColliderFriction, ColliderVelocity, SoftCollider};
use crate::components::{RingSurfaces, SoftSurface};
use bevy::ecs::entity::Entity;
use bevy::log::error;
use bevy::prelude::{DetectChanges, Query, Ref, Res, ResMut, Resource, Time, Transform};
use softring::collider::{Aabb, BoxTree};
use softring::{Contact, Simulation, Vec2};

/// What the `Contacts` system reads of a collider entity.
type ColliderParts = (
    Entity,
    Ref<'static, SoftCollider>,
    &'static mut BuiltCollider,
    Ref<'static, Transform>,
    Ref<'static, ColliderFriction>,
    Option<Ref<'static, ColliderVelocity>>,
);

/// Surfaces from outside the plugin's components (avian's colliders, with
/// the `avian` feature), each with the layers a ring's must interact with
/// to touch it; filled before `Contacts` every tick.
#[derive(Resource, Default)]
pub(crate) struct ExternalSurfaces(pub(crate) Vec<(Entity, softring::Surface, softring::CollisionLayers)>);

/// How far beyond its predicted sweep over a tick a ring is given the
/// colliders, m, besides a quarter of the sweep's diagonal.
pub(crate) const REGION_MARGIN: f64 = 0.25;

/// Every surface and collider of this tick and the index over them, kept
/// from tick to tick (buffers reused).
#[derive(Resource, Default)]
pub(crate) struct Colliders {
    /// Every surface this tick, by entity (a compound's parts in order).
    all: Vec<(Entity, softring::Surface)>,
    /// The list the index was built over, and its generation.
    current: Vec<(Entity, softring::Surface)>,
    generation: u64,
    /// The tick the index's swept boxes are for, s.
    dt: f64,
    /// How many surface and collider entities `all` was gathered from.
    entities: usize,
    /// The surfaces that not every ring touches, with their layers.
    layered: Vec<(Entity, softring::CollisionLayers)>,
    /// Per entry of `current`, the entries of its entity.
    spans: Vec<(usize, usize)>,
    /// The entries of `current` with finite boxes (the tree's items), their
    /// boxes over the tick, and the tree.
    finite: Vec<usize>,
    boxes: Vec<Aabb>,
    tree: BoxTree,
    /// The entries with unbounded boxes (half-planes): every ring gets them.
    unbounded: Vec<usize>,
    /// One ring's selection (entries of `current`) and its surfaces.
    picked: Vec<usize>,
    selected: Vec<(Entity, softring::Surface)>,
}

impl Colliders {
    /// The index rebuilt over `all` (if `rebuilt`) for a tick of `dt` if
    /// either changed.
    fn update(&mut self, rebuilt: bool, dt: f64) {
        let changed = rebuilt && self.all != self.current;
        if !changed && self.dt == dt && self.generation > 0 {
            return;
        }
        if changed {
            std::mem::swap(&mut self.current, &mut self.all);
        }
        self.generation += 1;
        self.dt = dt;
        self.spans.clear();
        let mut first = 0;
        while first < self.current.len() {
            let entity = self.current[first].0;
            let end = first
                + self.current[first..]
                    .iter()
                    .take_while(|(e, _)| *e == entity)
                    .count();
            self.spans.extend(std::iter::repeat_n((first, end), end - first));
            first = end;
        }
        self.finite.clear();
        self.boxes.clear();
        self.unbounded.clear();
        for (k, (_, s)) in self.current.iter().enumerate() {
            let (start, end) = (s.placement(s.epoch), s.placement(s.epoch + dt));
            let b = s.swept_bounds(&start, &end, 0.0);
            if b.min.x.is_finite() && b.max.x.is_finite() && b.min.y.is_finite() && b.max.y.is_finite() {
                self.finite.push(k);
                self.boxes.push(b);
            } else {
                self.unbounded.push(k);
            }
        }
        self.tree.rebuild(&self.boxes);
    }

    /// How many surfaces there are this tick.
    pub(crate) fn count(&self) -> usize {
        self.current.len()
    }

    /// Whether a ring with `layers` (and the list `only`, if it has one)
    /// touches the surface of `entity`.
    fn admits(&self, entity: Entity, layers: &softring::CollisionLayers, only: Option<&[Entity]>) -> bool {
        only.is_none_or(|keep| keep.contains(&entity))
            && self
                .layered
                .binary_search_by_key(&entity, |(e, _)| *e)
                .map_or(true, |k| self.layered[k].1.interacts_with(layers))
    }

    /// The entries (sorted, every part of a compound) a ring with `layers`
    /// and `only` touches whose boxes meet `region`, into `self.picked`.
    fn select(&mut self, region: &Aabb, layers: &softring::CollisionLayers, only: Option<&[Entity]>) {
        let mut picked = std::mem::take(&mut self.picked);
        picked.clear();
        picked.extend_from_slice(&self.unbounded);
        self.tree
            .overlapping(&self.boxes, region, |i| picked.push(self.finite[i]));
        // Every part of a picked compound, once: its first part first.
        for k in &mut picked {
            *k = self.spans[*k].0;
        }
        picked.sort_unstable();
        picked.dedup();
        picked.retain(|&k| self.admits(self.current[k].0, layers, only));
        let count = picked.len();
        for j in 0..count {
            let (first, end) = self.spans[picked[j]];
            picked.extend(first + 1..end);
        }
        picked.sort_unstable();
        self.picked = picked;
    }

    /// Whether `body`'s sweep over its tick's accepted steps (its rod's
    /// radius around its nodes) reaches a surface it was not given that
    /// it touches (`only` its [`RingSurfaces`]).
    pub(crate) fn escapes(&self, body: &RingBody, only: Option<&RingSurfaces>) -> bool {
        let (Some(sim), Some(region)) = (body.sim.as_deref(), body.region) else {
            return false;
        };
        let [x0, x1, y0, y1] = body.sweep;
        if !(x0 <= x1 && y0 <= y1) {
            return false;
        }
        let sweep = Aabb {
            min: Vec2::new(x0, y0),
            max: Vec2::new(x1, y1),
        }
        .inflated(sim.rod.material().rod_radius);
        if region.contains(&sweep) {
            return false;
        }
        let (layers, only) = (sim.rod.layers(), only.map(|o| &o.0[..]));
        let mut reached = false;
        self.tree.overlapping(&self.boxes, &sweep, |i| {
            let entity = self.current[self.finite[i]].0;
            reached |= !body.surfaces.contains(&entity) && self.admits(entity, &layers, only);
        });
        reached
    }

    /// Gives `body` the surfaces within `region` it touches (`only` its
    /// [`RingSurfaces`]; `None` for `region`: every one), if they are not
    /// the ones it has: each node's contact state is carried over to the
    /// new list (contacts with a surface left out end), and a kinematic
    /// collider's copy starts at the ring's clock.
    pub(crate) fn give(&mut self, body: &mut RingBody, region: Option<Aabb>, only: Option<&RingSurfaces>) {
        let Some(layers) = body.sim.as_deref().map(|s| s.rod.layers()) else {
            return;
        };
        body.region = region;
        self.select(
            &region.unwrap_or_else(Aabb::everything),
            &layers,
            only.map(|o| &o.0[..]),
        );
        let same = body.synced == Some(self.generation)
            && body.surfaces.len() == self.picked.len()
            && self
                .picked
                .iter()
                .zip(&body.surfaces)
                .all(|(&k, e)| self.current[k].0 == *e);
        if same {
            return;
        }
        let Some(sim) = body.sim.as_deref_mut() else {
            return;
        };
        let list = &mut self.selected;
        list.clear();
        list.extend(self.picked.iter().map(|&k| self.current[k].clone()));
        for contact in &mut sim.state.contacts {
            let Some(k) = contact.surface() else { continue };
            // A collider of several parts (an avian compound) has as many
            // surfaces, in order: the contact stays with the same part.
            let moved = body.surfaces.get(k).and_then(|e| {
                let part = body.surfaces[..k].iter().rev().take_while(|f| *f == e).count();
                let j = list.partition_point(|(f, _)| f < e) + part;
                (list.get(j).is_some_and(|(f, _)| f == e)).then_some(j)
            });
            *contact = match (moved, *contact) {
                (Some(j), Contact::Sliding(_)) => Contact::Sliding(j),
                (Some(j), Contact::Sticking(_)) => Contact::Sticking(j),
                _ => Contact::Free,
            };
        }
        // Surfaces that changed (moved, edited, added or gone) wake a
        // sleeping ring; the same ones (the list regathered) do not.
        if sim.env.surfaces.len() != list.len()
            || !sim
                .env
                .surfaces
                .iter()
                .zip(list.iter())
                .all(|(a, (_, b))| a.same_but_epoch(b))
        {
            sim.wake();
        }
        body.surfaces.clear();
        body.surfaces.extend(list.iter().map(|(e, _)| *e));
        sim.env.surfaces.clear();
        let time = sim.state.time;
        sim.env
            .surfaces
            .extend(list.iter().map(|(_, s)| softring::Surface {
                epoch: time,
                ..s.clone()
            }));
        body.tick_impulse.clear();
        body.tick_impulse.resize(list.len(), Default::default());
        body.synced = Some(self.generation);
    }
}

/// The region whose colliders a ring is given for a tick of `dt`: its
/// nodes now and continued by velocity and gravity over the tick, grown
/// by [`REGION_MARGIN`], a quarter of that box's diagonal and its rod's
/// radius.
pub(crate) fn predicted_region(sim: &Simulation, dt: f64) -> Aabb {
    let g = sim.env.gravity;
    let mut b = Aabb::point(sim.state.positions[0]);
    for (x, v) in sim.state.positions.iter().zip(&sim.state.velocities) {
        b = b.with(*x).with(x + dt * v + 0.5 * dt * dt * g);
    }
    let size = (b.max - b.min).norm();
    b.inflated(REGION_MARGIN + 0.25 * size + sim.rod.material().rod_radius)
}

/// `Contacts`: every surface and collider this tick into [`Colliders`]
/// (by entity; rebuilt only when one was added, changed, moved or
/// removed), and each ring given those within reach of its predicted
/// sweep over the tick that its layers and its [`RingSurfaces`] let it
/// touch (see [`Colliders::give`]). A ring's surfaces are handed over
/// again only when they changed (a surface spawned, despawned, edited or
/// moved, or come within reach or gone out of it).
pub(crate) fn contacts(
    time: Res<Time>,
    surfaces: Query<(Entity, Ref<SoftSurface>)>,
    mut colliders: Query<ColliderParts>,
    external: Option<Res<ExternalSurfaces>>,
    mut rings: Query<(&mut RingBody, Option<&RingSurfaces>)>,
    mut index: ResMut<Colliders>,
) {
    let index = &mut *index;
    // A removed surface or collider shows in the count (one added in its
    // place as changed); the external surfaces are gathered anew every
    // tick.
    let entities =
        surfaces.iter().len() + colliders.iter().len() + external.as_ref().map_or(0, |e| e.0.len());
    let dirty = index.generation == 0
        || entities != index.entities
        || external.as_ref().is_some_and(|e| !e.0.is_empty())
        || surfaces.iter().any(|(_, s)| s.is_changed())
        || colliders.iter().any(|(_, c, _, t, f, v)| {
            c.is_changed() || t.is_changed() || f.is_changed() || v.is_some_and(|v| v.is_changed())
        });
    if dirty {
        gather(&surfaces, &mut colliders, external.as_deref(), index);
        index.entities = entities;
    }
    let dt = time.delta_secs_f64();
    index.update(dirty, if dt.is_finite() && dt > 0.0 { dt } else { 0.0 });
    for (mut body, only) in &mut rings {
        let Some(region) = body.sim.as_deref().map(|s| predicted_region(s, index.dt)) else {
            continue;
        };
        index.give(&mut body, Some(region), only);
    }
}

/// Every surface and collider into `index.all`, by entity, with the
/// layers of those not every ring touches.
fn gather(
    surfaces: &Query<(Entity, Ref<SoftSurface>)>,
    colliders: &mut Query<ColliderParts>,
    external: Option<&ExternalSurfaces>,
    index: &mut Colliders,
) {
    let (list, layered) = (&mut index.all, &mut index.layered);
    list.clear();
    layered.clear();
    if let Some(external) = external {
        for (entity, surface, layers) in &external.0 {
            list.push((*entity, surface.clone()));
            if *layers != softring::CollisionLayers::ALL {
                layered.push((*entity, *layers));
            }
        }
    }
    layered.sort_by_key(|(e, _)| *e);
    layered.dedup_by_key(|(e, _)| *e);
    for (entity, surface) in surfaces {
        match surface.to_solver() {
            Ok(s) => list.push((entity, s)),
            Err(e) => error!("surface {entity}: SoftSurface.{e}"),
        }
    }
    for (entity, collider, mut built, transform, friction, velocity) in colliders {
        if built.0.is_none() || collider.is_changed() {
            let shape = collider.shape();
            if let Err(e) = &shape {
                error!("collider {entity}: SoftCollider.{e}");
            }
            built.0 = Some(shape);
        }
        let Some(Ok(shape)) = &built.0 else { continue };
        match crate::colliders::surface(shape.clone(), &transform, &friction, velocity.as_deref()) {
            Ok(s) => list.push((entity, s)),
            Err(e) => error!("collider {entity}: {e}"),
        }
    }
    // Stable: a compound's parts stay in order.
    list.sort_by_key(|(e, _)| *e);
}
