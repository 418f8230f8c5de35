//! Rings and dynamic rigid bodies in one tick (DESIGN §12): the body's
//! motion over the tick is the unknown of a small Newton iteration
//! around the ring's own step ([`iteration`]). For a body velocity
//! `q = (V, Ω)` at the tick's end the ring is stepped from the tick's
//! start with the body's colliders moving at `q`, and gives the body the
//! impulse `J(q)` (its contacts' reactions and friction, equal and
//! opposite, about the body's centre of mass); the body's own equation
//! over the tick is
//!
//! `g(q) = q − P((q₀ + dt a + s W J(q)) / (1 + k)) = 0`,
//!
//! `W` its inverse mass and inertia, `a` its gravity, k its engine's
//! damping over the tick, s the share (below) and P the projection that
//! keeps its contacts with the engine's other bodies from closing. `g` is
//! driven to zero, so the ring's step and the body's agree: the body
//! moves as the ring's contacts assumed, in the same tick, and a light
//! body resting on a ring or a heavy one pressing it is as stable as the
//! ring's implicit step itself. The body's engine then receives
//! `m (q − q₀)` as an impulse and a force cancelling its gravity and
//! damping over the tick, so it moves at `q` throughout, as the ring's
//! backward Euler step moved it. If the engine still moves the body
//! elsewhere (its contacts with other bodies), a ring that ends inside it
//! is stepped again after the engine's step ([`needs_correction`],
//! [`follow_actual`]).
//!
//! A body several rings push at once is shared (mass splitting): each
//! ring sees it with its mass and inertia divided by the number of rings
//! that pushed it in the last tick, and the pushes add. The step
//! controller's impulse limit leaves out contacts with a dynamic body's
//! surfaces: the body moves at one velocity over the tick, so shorter
//! substeps there would only cost more evaluations. Rings stepped
//! together in an island push bodies with the impulse of their step at
//! the guessed body motion (no iteration).

// Filled and read by the `avian` feature; without it nothing is coupled.
#![cfg_attr(not(feature = "avian"), allow(dead_code))]

mod iteration;

pub(crate) use iteration::tick;

use crate::body::{RingBody, RingStats};
use bevy::ecs::entity::{Entity, EntityHashMap};
use bevy::prelude::Resource;
use softring::collider::Pose;
use softring::{Checkpoint, Vec2};

/// Whether a ring is quiet: its settings let rings sleep and no node is
/// faster than their sleeping speed (a sleeping ring is quiet). A quiet
/// ring's push lets the body's engine put the body to sleep, and a body
/// asleep there is a still surface to it: a box resting on a ring falls
/// asleep in avian, and the ring then sleeps too. A ring that is not
/// quiet treats a sleeping body it may reach as awake, and wakes it by
/// what it gives it.
pub(crate) fn quiet(sim: &softring::Simulation) -> bool {
    sim.settings().sleeping.is_some_and(|s| {
        sim.state
            .velocities
            .iter()
            .all(|v| v.norm_squared() <= s.speed * s.speed)
    })
}

/// A dynamic rigid body at the start of a tick, as the rings see it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct DynamicBody {
    /// The body's entity.
    pub(crate) entity: Entity,
    /// Centre of mass, m.
    pub(crate) center: Vec2,
    /// Velocity of the centre of mass, m/s.
    pub(crate) velocity: Vec2,
    /// Angular velocity, rad/s.
    pub(crate) angular_velocity: f64,
    /// Its rotation at the tick's start, rad.
    pub(crate) angle: f64,
    /// Where its engine put it at the tick's end (centre of mass, angle),
    /// once known.
    pub(crate) end: Option<(Vec2, f64)>,
    /// Inverse mass per axis (zero on a locked axis), 1/kg.
    pub(crate) inverse_mass: Vec2,
    /// Inverse angular inertia about the centre of mass, 1/(kg m²).
    pub(crate) inverse_inertia: f64,
    /// The acceleration its engine gives it over the tick (gravity), m/s².
    pub(crate) acceleration: Vec2,
    /// The fraction of its linear velocity its engine's damping takes
    /// over a tick at constant velocity (0 undamped; about `c dt` for a
    /// damping rate c).
    pub(crate) linear_damping: f64,
    /// The same for its angular velocity.
    pub(crate) angular_damping: f64,
    /// Its radius of gyration, m: `|v|² + size² ω²` is its kinetic
    /// energy over half its mass (the metric of the iteration).
    pub(crate) size: f64,
    /// How many rings pushed it in the last tick (0: none).
    pub(crate) share: f64,
    /// Its contacts with its engine's other bodies: a range of
    /// `DynamicBodies::contacts`.
    pub(crate) contacts: (usize, usize),
}

/// A touching contact of a dynamic body with another body of its engine
/// (from the engine's last step), which the body's motion over the tick
/// may not close: `a · (v, ω) ≤ b + other_inverse λ` for the contact's
/// impulse λ ≥ 0 (the other body gives way to it).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct BodyContact {
    /// The outward normal n (towards the other body) and the moment arm
    /// `r × n` about the centre of mass.
    pub(crate) a: [f64; 3],
    /// The other body's speed along n at the point, plus the gap over dt.
    pub(crate) b: f64,
    /// How much a unit impulse along n moves the other body's point along
    /// n (its inverse mass and inertia there; 0 for a still or kinematic
    /// body, held at its motion).
    pub(crate) other_inverse: f64,
}

/// Projected Gauss–Seidel sweeps over a body's contacts, at most.
const CONTACT_SWEEPS: usize = 64;

/// The body's contacts considered, at most (the deepest first).
const MAX_CONTACTS: usize = 16;

impl DynamicBody {
    /// The motion nearest `q` (vx, vy, ω) in the body's mass metric that
    /// closes none of its contacts (projected Gauss–Seidel on the
    /// contacts' impulses; a dynamic other body gives way to each by its
    /// own inverse mass along it).
    fn project(&self, contacts: &[BodyContact], q: &mut [f64]) {
        let w = [self.inverse_mass.x, self.inverse_mass.y, self.inverse_inertia];
        let list = &contacts[self.contacts.0..self.contacts.1];
        let list = &list[..list.len().min(MAX_CONTACTS)];
        if list.is_empty() {
            return;
        }
        let mut lambda = [0.0; MAX_CONTACTS];
        for _ in 0..CONTACT_SWEEPS {
            let mut change: f64 = 0.0;
            for (c, l) in list.iter().zip(&mut lambda) {
                let effective: f64 = (0..3).map(|i| c.a[i] * c.a[i] * w[i]).sum::<f64>() + c.other_inverse;
                if effective <= 0.0 {
                    continue;
                }
                let excess: f64 = (0..3).map(|i| c.a[i] * q[i]).sum::<f64>() - c.b - c.other_inverse * *l;
                let next = (*l + excess / effective).max(0.0);
                let step = next - *l;
                *l = next;
                for i in 0..3 {
                    q[i] -= w[i] * c.a[i] * step;
                }
                change = change.max((step * effective).abs());
            }
            if change <= 1e-12 {
                break;
            }
        }
    }

    /// The body's motion at the end of the tick if no ring pushed it.
    fn free(&self, dt: f64) -> (Vec2, f64) {
        (
            (self.velocity + dt * self.acceleration) / (1.0 + self.linear_damping),
            self.angular_velocity / (1.0 + self.angular_damping),
        )
    }

    /// How a part at `pose` at the tick's start moved over the tick of
    /// `dt` as the body's engine moved the body: its origin's mean
    /// velocity and the turn rate (`None` before the engine has stepped).
    fn actual_motion(&self, pose: Pose, dt: f64) -> Option<(Vec2, f64)> {
        let (c1, a1) = self.end?;
        let turn =
            (a1 - self.angle + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU) - std::f64::consts::PI;
        let r = pose.position - self.center;
        let (s, c) = turn.sin_cos();
        let p1 = c1 + Vec2::new(c * r.x - s * r.y, s * r.x + c * r.y);
        Some(((p1 - pose.position) / dt, turn / dt))
    }
}

/// The fraction of a velocity taken over a tick at constant velocity by
/// a damping rate `rate` its engine applies in `substeps` substeps of a
/// tick of `dt` (per substep of h, `v ← v / (1 + h c)`).
pub(crate) fn damping_per_tick(rate: f64, substeps: u32, dt: f64) -> f64 {
    let n = substeps.max(1) as f64;
    let h = dt / n;
    let c = rate.max(0.0);
    n * (h * c) / (1.0 + h * c)
}

/// What a ring gives a dynamic body this tick, for its engine to apply
/// before it steps: an impulse at once and a force and torque over the
/// tick, about the centre of mass.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Push {
    /// The body (an index of `DynamicBodies::bodies`).
    pub(crate) body: usize,
    /// Linear impulse, N·s.
    pub(crate) impulse: Vec2,
    /// Angular impulse, N·m·s.
    pub(crate) angular_impulse: f64,
    /// Force over the tick, N.
    pub(crate) force: Vec2,
    /// Torque over the tick, N·m.
    pub(crate) torque: f64,
}

/// The dynamic bodies whose colliders rings may touch this tick (filled
/// by the physics engine's gather, empty without one).
#[derive(Resource, Default, Debug)]
pub(crate) struct DynamicBodies {
    /// The bodies.
    pub(crate) bodies: Vec<DynamicBody>,
    /// Collider entity to its body (an index of `bodies`) and its first
    /// part's pose in `poses` (one pose per part of a compound).
    pub(crate) colliders: EntityHashMap<(usize, usize)>,
    /// The colliders' parts' poses at the start of the tick.
    pub(crate) poses: Vec<Pose>,
    /// Per body entity, the rings that pushed it in the last tick.
    pub(crate) shares: EntityHashMap<u32>,
    /// The bodies' contacts with other bodies (see [`DynamicBody::contacts`]).
    pub(crate) contacts: Vec<BodyContact>,
    /// The rings that were not [`quiet`] at the tick's start: they treat
    /// sleeping bodies near them as awake, and their pushes wake bodies.
    pub(crate) loud: bevy::ecs::entity::EntityHashSet,
}

/// A ring's coupling with the dynamic bodies it may touch, kept from tick
/// to tick (buffers reused).
#[derive(Debug, Default)]
pub(crate) struct RingCoupling {
    /// This tick's surfaces of dynamic bodies: (surface index, body index,
    /// the part's pose at the tick's start).
    links: Vec<(usize, usize, Pose)>,
    /// The bodies of the unknowns (indices of `DynamicBodies::bodies`).
    unknowns: Vec<usize>,
    /// Unknown body motions, three per body: vx, vy, ω.
    q: Vec<f64>,
    /// The residual at `q`.
    g: Vec<f64>,
    /// The residual at a trial.
    trial: Vec<f64>,
    /// The step taken.
    delta: Vec<f64>,
    /// The line search's base motion and residual, and the best motion
    /// found.
    search: [Vec<f64>; 3],
    /// `∂g/∂q`, row-major, and the body entities it belongs to.
    jacobian: Vec<f64>,
    jacobian_of: Vec<Entity>,
    /// Its LU factors.
    factors: Vec<f64>,
    pivots: Vec<usize>,
    /// The ring's start of the tick, and its run summary then.
    checkpoint: Option<Checkpoint>,
    summary: softring::summary::RingSummary,
    /// Whether this tick's `applied` impulses come from the iteration.
    solved: bool,
    /// The contact impulses on the bodies at the last step: (body index,
    /// linear N·s, angular about the centre of mass N·m·s).
    pushed: Vec<(usize, Vec2, f64)>,
    /// What the bodies get this tick.
    pub(crate) applied: Vec<Push>,
    /// Outer iterations of the last tick (ring steps beyond the first).
    pub(crate) iterations: usize,
}

impl RingCoupling {
    /// Whether the ring's surfaces this tick include dynamic bodies'.
    pub(crate) fn has_links(&self) -> bool {
        !self.links.is_empty()
    }
}

/// Finds `body`'s surfaces of dynamic bodies and puts them, for the
/// tick's start, at their bodies' poses moving at the first guess of
/// their motion (see [`guess`]), the tick's start saved if there are any.
pub(crate) fn prepare(
    body: &mut RingBody,
    summary: softring::summary::RingSummary,
    bodies: &DynamicBodies,
    dt: f64,
) {
    let coupling = &mut body.coupling;
    coupling.links.clear();
    coupling.solved = false;
    coupling.iterations = 0;
    if bodies.bodies.is_empty() {
        return;
    }
    for (k, entity) in body.surfaces.iter().enumerate() {
        let Some(&(b, first)) = bodies.colliders.get(entity) else {
            continue;
        };
        let part = body.surfaces[..k]
            .iter()
            .rev()
            .take_while(|e| *e == entity)
            .count();
        if let Some(&pose) = bodies.poses.get(first + part) {
            coupling.links.push((k, b, pose));
        }
    }
    if coupling.links.is_empty() {
        return;
    }
    let Some(sim) = body.sim.as_deref_mut() else {
        return;
    };
    // The tick's start, to step again from (by the iteration, or after
    // the engine's step if it moved a body elsewhere; see `correct`).
    match &mut coupling.checkpoint {
        Some(c) => sim.save(c),
        None => coupling.checkpoint = Some(Checkpoint::of(sim)),
    }
    coupling.summary = summary;
    let t0 = sim.state.time;
    for &(k, b, pose) in &coupling.links {
        let d = &bodies.bodies[b];
        let (v, w) = guess(d, &coupling.jacobian_of, dt);
        place(&mut sim.env.surfaces[k], pose, t0, d, v, w);
    }
}

/// Puts surface `s` (a part of body `d` at `pose` at time `t0`) in motion
/// with the body's centre of mass moving at `v` and turning at `w` over
/// the tick.
fn place(s: &mut softring::Surface, pose: Pose, t0: f64, d: &DynamicBody, v: Vec2, w: f64) {
    let r = pose.position - d.center;
    s.pose = pose;
    s.epoch = t0;
    s.velocity = v + w * Vec2::new(-r.y, r.x);
    s.angular_velocity = w;
    // The body moves at one velocity over the whole tick: shorter ring
    // substeps at its contacts would not make them more accurate.
    s.impulse_limited = false;
}

/// How deep a node may end inside a dynamic body's collider before the
/// ring is stepped again, m: above the rounding of the engine's `f32`
/// poses a few metres from the origin (3e-7 m at 4 m).
const CORRECTION_DEPTH: f64 = 5e-7;

/// Whether a node of `body` ended the tick inside a dynamic body's
/// collider where the body's engine actually put it (it moved the body
/// otherwise than the ring's step assumed: the body's contacts with other
/// bodies, say), after a tick of `dt`.
pub(crate) fn needs_correction(body: &RingBody, bodies: &DynamicBodies, dt: f64) -> bool {
    let Some(sim) = body.sim.as_deref() else {
        return false;
    };
    body.coupling.links.iter().any(|&(k, b, pose)| {
        let Some((v, w)) = bodies.bodies[b].actual_motion(pose, dt) else {
            return false;
        };
        let end = softring::collider::Placement::at(Pose {
            position: pose.position + dt * v,
            angle: pose.angle + dt * w,
        });
        let surface = &sim.env.surfaces[k];
        sim.state
            .positions
            .iter()
            .any(|&x| surface.probe(&end, x, 0.0).distance < -CORRECTION_DEPTH)
    })
}

/// Puts `body` back at the tick's start saved by [`prepare`] (its
/// simulation and run summary), and each of its dynamic bodies'
/// colliders in motion from there by `set(surface, t0, the ring's
/// coupling, body index, body, pose at t0)`; false if there is no saved
/// start.
fn back_to_start(
    body: &mut RingBody,
    stats: &mut RingStats,
    bodies: &DynamicBodies,
    mut set: impl FnMut(&mut softring::Surface, f64, &RingCoupling, usize, &DynamicBody, Pose),
) -> bool {
    let Some(checkpoint) = body.coupling.checkpoint.take() else {
        return false;
    };
    let summary = body.coupling.summary;
    body.restart(stats, &checkpoint, &summary);
    body.coupling.checkpoint = Some(checkpoint);
    let Some(sim) = body.sim.as_deref_mut() else {
        return false;
    };
    let t0 = sim.state.time;
    let c = &body.coupling;
    for &(k, b, pose) in &c.links {
        set(&mut sim.env.surfaces[k], t0, c, b, &bodies.bodies[b], pose);
    }
    true
}

/// Puts `body` back at the tick's start with its dynamic bodies'
/// colliders moving as the bodies' engine actually moved them, to be
/// stepped again (see [`needs_correction`]); false if it has no saved
/// start.
pub(crate) fn follow_actual(
    body: &mut RingBody,
    stats: &mut RingStats,
    bodies: &DynamicBodies,
    dt: f64,
) -> bool {
    back_to_start(body, stats, bodies, |s, t0, _, _, d, pose| {
        if let Some((v, w)) = d.actual_motion(pose, dt) {
            (s.pose, s.epoch, s.velocity, s.angular_velocity) = (pose, t0, v, w);
        }
    })
}

/// The impulse this tick's contacts of `body` gave each dynamic body
/// (linear, and angular about its centre of mass), into `out` by body
/// index (cleared first).
fn impulses(body: &RingBody, bodies: &DynamicBodies, out: &mut Vec<(usize, Vec2, f64)>) {
    out.clear();
    for &(k, b, _) in &body.coupling.links {
        let Some(i) = body.tick_impulse.get(k) else {
            continue;
        };
        if i.linear == Vec2::zeros() && i.moment == 0.0 {
            continue;
        }
        let c = bodies.bodies[b].center;
        // On the ring: `linear`, its moment about the origin `moment`.
        let (j, m) = (-i.linear, -(i.moment - c.perp(&i.linear)));
        match out.iter_mut().find(|e| e.0 == b) {
            Some(e) => {
                e.1 += j;
                e.2 += m;
            }
            None => out.push((b, j, m)),
        }
    }
}

/// What `body` gives the dynamic bodies this tick, into `out` (cleared
/// first): the coupled iteration's pushes, or the step's own impulses.
pub(crate) fn applied(body: &mut RingBody, bodies: &DynamicBodies, out: &mut Vec<Push>) {
    if body.coupling.solved {
        out.clone_from(&body.coupling.applied);
        return;
    }
    let mut pushed = std::mem::take(&mut body.coupling.pushed);
    impulses(body, bodies, &mut pushed);
    out.clear();
    out.extend(pushed.iter().map(|&(b, j, m)| Push {
        body: b,
        impulse: j,
        angular_impulse: m,
        force: Vec2::zeros(),
        torque: 0.0,
    }));
    body.coupling.pushed = pushed;
}

/// The start of the iteration for body `d`: its motion continued if a
/// ring pushed it in the last tick (`coupled` lists the ones this ring
/// did), its free flight otherwise.
fn guess(d: &DynamicBody, coupled: &[Entity], dt: f64) -> (Vec2, f64) {
    if d.share > 0.0 || coupled.contains(&d.entity) {
        (d.velocity, d.angular_velocity)
    } else {
        d.free(dt)
    }
}
