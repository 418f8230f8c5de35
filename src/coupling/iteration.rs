//! The coupled iteration of a lone ring and the dynamic bodies it pushes
//! (see [`super`]): Newton's method on the bodies' end-of-tick motion,
//! one ring step from the tick's start per evaluation.

use super::{DynamicBodies, Push, RingCoupling, back_to_start, guess, impulses, place};
use crate::body::{RingBody, RingNodes, RingStats};
use softring::linalg::woodbury::{lu_in_place, lu_solve};
use softring::{AdvanceStats, Vec2};

/// The body motion's tolerance, m/s (and rad/s times its radius of
/// gyration):
/// over a 1/60 s tick the body and the ring's contacts then end within
/// 1e-7 m of each other.
const TOLERANCE: f64 = 1e-5;

/// The finite-difference step of the Jacobian, m/s (rad/s times the
/// radius of gyration).
const PROBE: f64 = 1e-3;

/// What the iteration of [`tick`] works with besides the ring.
struct Pass<'a, F> {
    stats: &'a mut RingStats,
    nodes: &'a RingNodes,
    dt: f64,
    bodies: &'a DynamicBodies,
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
        let dt = self.dt;
        back_to_start(body, self.stats, self.bodies, |s, t0, c, b, d, pose| {
            let (v, w) = match c.unknowns.binary_search(&b) {
                Ok(u) => (Vec2::new(c.q[3 * u], c.q[3 * u + 1]), c.q[3 * u + 2]),
                Err(_) => guess(d, &c.jacobian_of, dt),
            };
            place(s, pose, t0, d, v, w);
        });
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
    let (totals, force) = advance(body, stats, nodes, dt);
    let mut pass = Pass {
        stats,
        nodes,
        dt,
        bodies,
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
    let [mut base_q, mut base_g, mut best_q] = std::mem::take(&mut body.coupling.search);
    best_q.clone_from(&body.coupling.q);
    let mut best = norm(&body.coupling, bodies, g);
    let mut trial = std::mem::take(&mut body.coupling.trial);
    let mut failed = false;
    while best > TOLERANCE && pass.evaluations < MAX_EVALUATIONS {
        if fresh {
            if !difference_jacobian(body, pass, g) {
                failed = true;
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
    // Back to the best motion found, if the last step was not its (a
    // trial whose step failed is not the end: the best one's succeeded).
    if body.coupling.q != best_q || failed {
        body.coupling.q.clone_from(&best_q);
        pass.at(body, g);
    }
    body.coupling.trial = trial;
    body.coupling.search = [base_q, base_g, best_q];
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

/// `∂g/∂q` by forward differences about `q` (whose residual is `g`):
/// the bodies' blocks on the diagonal, every body probed at once along
/// the same axis (three ring steps in all, however many bodies; the
/// blocks between bodies, a push passed on through the ring, start at
/// zero and are left to Broyden's updates). The ring is left at `q`'s
/// step. Returns false if a step failed (the ring was recovered).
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
    for axis in 0..3 {
        for j in (axis..n).step_by(3) {
            body.coupling.q[j] += PROBE / weight(&body.coupling, pass.bodies, j);
        }
        ok = pass.at(body, &mut trial);
        let c = &mut body.coupling;
        for j in (axis..n).step_by(3) {
            let h = PROBE / weight(c, pass.bodies, j);
            c.q[j] -= h;
            let first = j - axis;
            for i in first..first + 3 {
                c.jacobian[i * n + j] = (trial[i] - g[i]) / h;
            }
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
