//! Rings and dynamic rigid bodies in one tick (DESIGN §12): the body's
//! motion over the tick is the unknown of a small Newton iteration
//! around the ring's own step. For a body velocity `q = (V, Ω)` the
//! ring is stepped from the tick's start with the body's colliders moving
//! at `q`, and gives the body the impulse `J(q)` (its contacts' reactions
//! and friction, equal and opposite, about the body's centre of mass);
//! the body's own equation over the tick is
//!
//! `g(q) = q − q₀ − dt a − W J(q) = 0`,
//!
//! `W` its inverse mass and inertia, `a` its gravity (with the body's
//! damping and substeps as its engine integrates them, [`Integration`]). `g` is driven to
//! zero (each evaluation a ring step from the saved start; the Jacobian
//! by finite differences, kept from tick to tick and updated by Broyden's
//! rule), so the ring's step and the body's agree: the body moves as the
//! ring's contacts assumed, in the same tick, and a light body resting on
//! a ring or a heavy one pressing it is as stable as the ring's implicit
//! step itself. The body's engine then receives `W⁻¹ (q − q₀ − dt a)`
//! (`J` at the solution) as a force constant over the tick, which it
//! integrates as it does gravity: a body the ring holds against gravity
//! stays exactly where the ring's step left it.
//!
//! A body several rings push at once is shared (mass splitting): each
//! ring sees it with its mass and inertia divided by the number of rings
//! that pushed it in the last tick, and the impulses add. Rings stepped
//! together in an island push bodies with the impulse of their step at
//! the predicted body motion (no iteration).

// Filled and read by the `avian` feature; without it nothing is coupled.
#![cfg_attr(not(feature = "avian"), allow(dead_code))]

use crate::body::{RingBody, RingNodes, RingStats};
use bevy::ecs::entity::{Entity, EntityHashMap};
use bevy::prelude::Resource;
use softring::collider::Pose;
use softring::linalg::woodbury::{lu_in_place, lu_solve};
use softring::{AdvanceStats, Checkpoint, Vec2};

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
/// may not close: `a · (v, ω) ≤ b`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct BodyContact {
    /// The outward normal n (towards the other body) and the moment arm
    /// `r × n` about the centre of mass.
    pub(crate) a: [f64; 3],
    /// The other body's speed along n at the point, plus the gap over dt.
    pub(crate) b: f64,
}

/// Projected Gauss–Seidel sweeps over a body's contacts, at most.
const CONTACT_SWEEPS: usize = 64;

/// The body's contacts considered, at most (the deepest first).
const MAX_CONTACTS: usize = 16;

impl DynamicBody {
    /// The motion nearest `q` (vx, vy, ω) in the body's mass metric that
    /// closes none of its contacts (projected Gauss–Seidel on the
    /// contacts' impulses; the other bodies held at their motion).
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
                let effective: f64 = (0..3).map(|i| c.a[i] * c.a[i] * w[i]).sum();
                if effective <= 0.0 {
                    continue;
                }
                let excess: f64 = (0..3).map(|i| c.a[i] * q[i]).sum::<f64>() - c.b;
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
}

impl DynamicBody {
    /// The body's motion at the end of the tick if no ring pushed it.
    fn free(&self, dt: f64) -> (Vec2, f64) {
        (
            (self.velocity + dt * self.acceleration) / (1.0 + self.linear_damping),
            self.angular_velocity / (1.0 + self.angular_damping),
        )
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

/// The body motion's tolerance, m/s (and rad/s times its radius of
/// gyration):
/// over a 1/60 s tick the body and the ring's contacts then end within
/// 1e-7 m of each other.
const TOLERANCE: f64 = 1e-5;

/// The finite-difference step of the Jacobian, m/s (rad/s times the
/// radius of gyration).
const PROBE: f64 = 1e-3;

/// Finds `body`'s surfaces of dynamic bodies and puts them, for the
/// tick's start, at their bodies' poses moving at the first guess of
/// their motion (see [`guess`]). Returns whether there are any.
pub(crate) fn prepare(
    body: &mut RingBody,
    summary: softring::summary::RingSummary,
    bodies: &DynamicBodies,
    dt: f64,
) -> bool {
    let coupling = &mut body.coupling;
    coupling.links.clear();
    coupling.solved = false;
    coupling.iterations = 0;
    if bodies.bodies.is_empty() {
        return false;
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
        return false;
    }
    let Some(sim) = body.sim.as_deref_mut() else {
        return false;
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
    true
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
}

impl DynamicBody {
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
        let mut end = sim.env.surfaces[k].clone();
        end.pose = Pose {
            position: pose.position + dt * v,
            angle: pose.angle + dt * w,
        };
        (end.velocity, end.angular_velocity, end.epoch) = (Vec2::zeros(), 0.0, 0.0);
        sim.state
            .positions
            .iter()
            .any(|&x| end.signed_distance(x) < -CORRECTION_DEPTH)
    })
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
    let Some(checkpoint) = body.coupling.checkpoint.take() else {
        return false;
    };
    let summary = body.coupling.summary;
    body.restart(stats, &checkpoint, &summary);
    body.coupling.checkpoint = Some(checkpoint);
    let c = &body.coupling;
    let Some(sim) = body.sim.as_deref_mut() else {
        return false;
    };
    let t0 = sim.state.time;
    for &(k, b, pose) in &c.links {
        if let Some((v, w)) = bodies.bodies[b].actual_motion(pose, dt) {
            let s = &mut sim.env.surfaces[k];
            (s.pose, s.epoch, s.velocity, s.angular_velocity) = (pose, t0, v, w);
        }
    }
    true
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
pub(crate) fn applied(body: &RingBody, bodies: &DynamicBodies, out: &mut Vec<Push>) {
    if body.coupling.solved {
        out.clone_from(&body.coupling.applied);
        return;
    }
    let mut pushed = Vec::new();
    impulses(body, bodies, &mut pushed);
    out.clear();
    out.extend(pushed.into_iter().map(|(b, j, m)| Push {
        body: b,
        impulse: j,
        angular_impulse: m,
        force: Vec2::zeros(),
        torque: 0.0,
    }));
}

/// What the iteration of [`tick`] works with besides the ring.
struct Pass<'a, F> {
    stats: &'a mut RingStats,
    nodes: &'a RingNodes,
    dt: f64,
    bodies: &'a DynamicBodies,
    /// The run summary at the tick's start.
    summary: softring::summary::RingSummary,
    advance: F,
    /// Every ring step's statistics, and the last one's largest force.
    totals: AdvanceStats,
    force: f64,
    /// Ring steps taken beyond the first.
    evaluations: usize,
}

impl<F: Fn(&mut RingBody, &mut RingStats, &RingNodes, f64) -> (AdvanceStats, f64)> Pass<'_, F> {
    /// The ring stepped again from the tick's start with the unknown
    /// bodies moving at `body.coupling.q` (the others as predicted), and
    /// the residual there into `out`. False if the ring's step failed (it
    /// was recovered; the iteration stops).
    fn at(&mut self, body: &mut RingBody, out: &mut Vec<f64>) -> bool {
        let checkpoint = body
            .coupling
            .checkpoint
            .take()
            .expect("saved at the tick's start");
        body.restart(self.stats, &checkpoint, &self.summary);
        body.coupling.checkpoint = Some(checkpoint);
        let c = &body.coupling;
        if let Some(sim) = body.sim.as_deref_mut() {
            let t0 = sim.state.time;
            for &(k, b, pose) in &c.links {
                let d = &self.bodies.bodies[b];
                let (v, w) = match c.unknowns.binary_search(&b) {
                    Ok(u) => (Vec2::new(c.q[3 * u], c.q[3 * u + 1]), c.q[3 * u + 2]),
                    Err(_) => guess(d, &c.jacobian_of, self.dt),
                };
                place(&mut sim.env.surfaces[k], pose, t0, d, v, w);
            }
        }
        let (t, f) = (self.advance)(body, self.stats, self.nodes, self.dt);
        self.totals.merge(&t);
        self.force = f;
        self.evaluations += 1;
        residual(body, self.bodies, self.dt, out);
        body.recovered.is_none()
    }
}

/// Ring steps per tick beyond the first, at most.
const MAX_EVALUATIONS: usize = 16;

/// Steps a lone ring over the tick together with the dynamic bodies it
/// pushes (see the module docs); `advance` is the ring's own tick.
/// Newton's method on `g`, its Jacobian by differences (kept from the
/// last tick and updated by Broyden's rule), each direction searched for
/// the root of `d · g(q + α d)` (nondecreasing in α: the ring only pushes
/// harder on a body moving into it) by the Illinois rule, since `g` has a
/// kink where contacts start and end. Returns the ring steps' statistics
/// (every evaluation's) and largest contact force (the last one's).
pub(crate) fn tick(
    body: &mut RingBody,
    stats: &mut RingStats,
    nodes: &RingNodes,
    dt: f64,
    bodies: &DynamicBodies,
    advance: impl Fn(&mut RingBody, &mut RingStats, &RingNodes, f64) -> (AdvanceStats, f64),
) -> (AdvanceStats, f64) {
    if body.sim.is_none() || body.coupling.checkpoint.is_none() {
        return advance(body, stats, nodes, dt);
    }
    let summary = body.coupling.summary;
    let (totals, force) = advance(body, stats, nodes, dt);
    let mut pass = Pass {
        stats,
        nodes,
        dt,
        bodies,
        summary,
        advance,
        totals,
        force,
        evaluations: 0,
    };
    if body.recovered.is_some() {
        return (pass.totals, pass.force);
    }
    // The bodies the ring pushed at the first guess are the unknowns.
    let mut pushed = std::mem::take(&mut body.coupling.pushed);
    impulses(body, bodies, &mut pushed);
    let c = &mut body.coupling;
    c.pushed = pushed;
    c.unknowns.clear();
    c.unknowns.extend(c.pushed.iter().map(|e| e.0));
    c.unknowns.sort_unstable();
    c.q.clear();
    for &b in &c.unknowns {
        let (v, w) = guess(&bodies.bodies[b], &c.jacobian_of, dt);
        c.q.extend([v.x, v.y, w]);
    }
    let same = c.jacobian_of.len() == c.unknowns.len()
        && c.unknowns
            .iter()
            .zip(&c.jacobian_of)
            .all(|(&b, &e)| bodies.bodies[b].entity == e);
    c.jacobian_of.clear();
    c.jacobian_of
        .extend(c.unknowns.iter().map(|&b| bodies.bodies[b].entity));
    if c.unknowns.is_empty() {
        return (pass.totals, pass.force);
    }
    let mut g = std::mem::take(&mut c.g);
    residual(body, bodies, dt, &mut g);
    solve(body, &mut pass, &mut g, !same);
    let c = &mut body.coupling;
    c.g = g;
    c.iterations = pass.evaluations;
    // What takes each body to the motion the ring assumed: the velocity
    // change at once, and over the tick a force that cancels its
    // gravity and damping (so it moves at q throughout, as the ring's
    // backward Euler step moved its surfaces). In all, the ring's impulse.
    c.applied.clear();
    for (u, &b) in c.unknowns.iter().enumerate() {
        let d = &bodies.bodies[b];
        let q = &c.q[3 * u..3 * u + 3];
        let mass = |inverse: f64| {
            if inverse > 0.0 {
                1.0 / (inverse * d.share.max(1.0))
            } else {
                0.0
            }
        };
        let (mx, my, inertia) = (
            mass(d.inverse_mass.x),
            mass(d.inverse_mass.y),
            mass(d.inverse_inertia),
        );
        let (v, w) = (Vec2::new(q[0], q[1]), q[2]);
        let dv = v - d.velocity;
        let f = (d.linear_damping / dt) * v - d.acceleration;
        c.applied.push(Push {
            body: b,
            impulse: Vec2::new(mx * dv.x, my * dv.y),
            angular_impulse: inertia * (w - d.angular_velocity),
            force: Vec2::new(mx * f.x, my * f.y),
            torque: inertia * (d.angular_damping / dt) * w,
        });
    }
    c.solved = true;
    (pass.totals, pass.force)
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

/// Drives `g` (the residual at `body.coupling.q`, whose step the ring
/// holds) towards zero within the evaluation budget; the ring is left at
/// the step of the best `q` found, `g` its residual.
///
/// `g` is strongly monotone in the bodies' mass metric M (the ring's
/// reaction never helps a body move into it): `(q₁ − q₂)ᵀ M (g(q₁) −
/// g(q₂)) ≥ |q₁ − q₂|²_M`, so the root lies within `|g(q)|_M` of any `q`
/// (no step is longer), and along a direction d, `dᵀ M g(q + α d)` grows
/// with α (the line search brackets its root).
fn solve<F: Fn(&mut RingBody, &mut RingStats, &RingNodes, f64) -> (AdvanceStats, f64)>(
    body: &mut RingBody,
    pass: &mut Pass<'_, F>,
    g: &mut Vec<f64>,
    mut fresh: bool,
) {
    let n = g.len();
    let bodies = pass.bodies;
    let mut base_q = Vec::with_capacity(n);
    let mut base_g = Vec::with_capacity(n);
    let mut best_q = body.coupling.q.clone();
    let mut best = norm(&body.coupling, bodies, g);
    let mut trial = std::mem::take(&mut body.coupling.trial);
    while best > TOLERANCE && pass.evaluations < MAX_EVALUATIONS {
        if fresh {
            if !difference_jacobian(body, pass, g) {
                break;
            }
            fresh = false;
        }
        let c = &mut body.coupling;
        c.factors.clone_from(&c.jacobian);
        c.pivots.resize(n, 0);
        c.delta.clear();
        c.delta.extend(g.iter().map(|x| -x));
        if lu_in_place(&mut c.factors, &mut c.pivots, n).is_ok() {
            lu_solve(&c.factors, &c.pivots, n, &mut c.delta);
        }
        let mut phi0 = metric_dot(c, bodies, &c.delta, g);
        if phi0.is_nan() || phi0 >= 0.0 || phi0.is_infinite() {
            // Not a descent direction: the residual's own (g is monotone).
            c.delta.clear();
            c.delta.extend(g.iter().map(|x| -x));
            phi0 = metric_dot(c, bodies, &c.delta, g);
            fresh = true;
        }
        let reach = metric_dot(c, bodies, g, g).sqrt();
        let length = metric_dot(c, bodies, &c.delta, &c.delta).sqrt();
        if length > reach {
            let scale = reach / length;
            c.delta.iter_mut().for_each(|d| *d *= scale);
            phi0 *= scale;
        }
        let most = reach / length.min(reach).max(f64::MIN_POSITIVE);
        base_q.clone_from(&c.q);
        base_g.clone_from(g);
        // Illinois on φ(α) = δᵀ M g(q + α δ), φ(0) < 0, α ≤ most.
        let (mut lo, mut phi_lo) = (0.0, phi0);
        let mut hi: Option<(f64, f64)> = None;
        let mut kept = 0i8;
        let (mut alpha, mut searched) = (1.0f64, 0);
        let mut failed = false;
        loop {
            let c = &mut body.coupling;
            for ((q, b), d) in c.q.iter_mut().zip(&base_q).zip(&c.delta) {
                *q = b + alpha * d;
            }
            searched += 1;
            if !pass.at(body, &mut trial) {
                failed = true;
                break;
            }
            let c = &body.coupling;
            let size = norm(c, bodies, &trial);
            if size < best {
                best = size;
                best_q.clone_from(&c.q);
            }
            let phi = metric_dot(c, bodies, &c.delta, &trial);
            if size <= TOLERANCE || phi.abs() <= 0.1 * phi0.abs() || pass.evaluations >= MAX_EVALUATIONS {
                break;
            }
            if phi < 0.0 {
                (lo, phi_lo) = (alpha, phi);
                if kept == -1
                    && let Some(h) = &mut hi
                {
                    h.1 *= 0.5;
                }
                kept = -1;
            } else {
                hi = Some((alpha, phi));
                if kept == 1 {
                    phi_lo *= 0.5;
                }
                kept = 1;
            }
            alpha = match hi {
                None if alpha >= most => break,
                None => (2.0 * alpha).min(most),
                Some((a, p)) => lo - phi_lo * (a - lo) / (p - phi_lo),
            };
        }
        std::mem::swap(g, &mut trial);
        if failed {
            break;
        }
        let c = &mut body.coupling;
        for ((d, q), b) in c.delta.iter_mut().zip(&c.q).zip(&base_q) {
            *d = q - b;
        }
        broyden(c, bodies, &base_g, g);
        // A search that took long: the linearisation is stale.
        fresh |= searched > 2;
    }
    // Back to the best motion found, if the last was not it.
    if body.coupling.q != best_q && body.recovered.is_none() {
        body.coupling.q.clone_from(&best_q);
        pass.at(body, g);
    }
    body.coupling.trial = trial;
}

/// `aᵀ M b` over the unknowns, M the bodies' mass metric over their mass
/// (1 for linear components, the radius of gyration squared for angular
/// ones).
fn metric_dot(c: &RingCoupling, bodies: &DynamicBodies, a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .enumerate()
        .map(|(i, (x, y))| x * y * weight(c, bodies, i).powi(2))
        .sum()
}

/// `g(q)` of the last evaluation, into `out`: per body `q − P(q̂)`, q̂ per
/// axis `(q₀ + dt a + s w J)/(1 + k)`, k the damping over the tick, s the
/// share, w the inverse mass or inertia (a locked axis keeps `q₀`), and P
/// the projection that keeps the body's other contacts from closing
/// ([`DynamicBody::project`]).
fn residual(body: &mut RingBody, bodies: &DynamicBodies, dt: f64, out: &mut Vec<f64>) {
    let mut pushed = std::mem::take(&mut body.coupling.pushed);
    impulses(body, bodies, &mut pushed);
    let c = &mut body.coupling;
    out.clear();
    for (u, &b) in c.unknowns.iter().enumerate() {
        let d = &bodies.bodies[b];
        let (j, m) = pushed
            .iter()
            .find(|e| e.0 == b)
            .map_or((Vec2::zeros(), 0.0), |e| (e.1, e.2));
        let axis = |k: f64, q0: f64, a: f64, w: f64, j: f64| {
            if w > 0.0 {
                (q0 + dt * a + d.share.max(1.0) * w * j) / (1.0 + k)
            } else {
                q0
            }
        };
        let (kl, ka) = (d.linear_damping, d.angular_damping);
        let mut target = [
            axis(kl, d.velocity.x, d.acceleration.x, d.inverse_mass.x, j.x),
            axis(kl, d.velocity.y, d.acceleration.y, d.inverse_mass.y, j.y),
            axis(ka, d.angular_velocity, 0.0, d.inverse_inertia, m),
        ];
        d.project(&bodies.contacts, &mut target);
        let q = &c.q[3 * u..3 * u + 3];
        out.extend([q[0] - target[0], q[1] - target[1], q[2] - target[2]]);
    }
    c.pushed = pushed;
}

/// Weight of unknown `i` in the norms: 1 for linear components, the
/// body's radius of gyration for angular ones.
fn weight(c: &RingCoupling, bodies: &DynamicBodies, i: usize) -> f64 {
    if i % 3 == 2 {
        bodies.bodies[c.unknowns[i / 3]].size
    } else {
        1.0
    }
}

/// The largest weighted entry of `g`.
fn norm(c: &RingCoupling, bodies: &DynamicBodies, g: &[f64]) -> f64 {
    g.iter()
        .enumerate()
        .map(|(i, x)| (x * weight(c, bodies, i)).abs())
        .fold(0.0, f64::max)
}

/// `∂g/∂q` by forward differences about `q` (whose residual is `g`), one
/// ring step per unknown; the ring is left at `q`'s step. Returns false
/// if a step failed (the ring was recovered).
fn difference_jacobian<F: Fn(&mut RingBody, &mut RingStats, &RingNodes, f64) -> (AdvanceStats, f64)>(
    body: &mut RingBody,
    pass: &mut Pass<'_, F>,
    g: &[f64],
) -> bool {
    let n = g.len();
    body.coupling.jacobian.clear();
    body.coupling.jacobian.resize(n * n, 0.0);
    let mut trial = std::mem::take(&mut body.coupling.trial);
    let mut ok = true;
    for j in 0..n {
        let h = PROBE / weight(&body.coupling, pass.bodies, j);
        body.coupling.q[j] += h;
        ok = pass.at(body, &mut trial);
        let c = &mut body.coupling;
        c.q[j] -= h;
        for i in 0..n {
            c.jacobian[i * n + j] = (trial[i] - g[i]) / h;
        }
        if !ok {
            break;
        }
    }
    // Back to q's step, which the iteration goes on from.
    ok = ok && pass.at(body, &mut trial);
    body.coupling.trial = trial;
    ok
}

/// Broyden's update of the Jacobian after the step `delta` changed the
/// residual from `g` to `trial` (in the weighted norm).
fn broyden(c: &mut RingCoupling, bodies: &DynamicBodies, g: &[f64], trial: &[f64]) {
    let n = g.len();
    let dd: f64 = (0..n).map(|j| (c.delta[j] * weight(c, bodies, j)).powi(2)).sum();
    if dd.is_nan() || dd <= 0.0 {
        return;
    }
    for i in 0..n {
        let predicted: f64 = (0..n).map(|j| c.jacobian[i * n + j] * c.delta[j]).sum();
        let miss = (trial[i] - g[i]) - predicted;
        for j in 0..n {
            let w = weight(c, bodies, j);
            c.jacobian[i * n + j] += miss * c.delta[j] * w * w / dd;
        }
    }
}
