//! The active-set rules of contact with rigid surfaces (DESIGN §3): the
//! Baraff–Witkin filter a node's contact state sets, the prediction of the
//! states before a solve and their refinement after it (Coulomb friction).
//! The surfaces and states themselves are [`collider`](crate::collider)'s.

use crate::collider::{Aabb, Contact, Surface, Touch, tangent};
use crate::math::{Mat2, Vec2};
use crate::state::NodeConstraint;

/// The filter S and the prescribed velocity change z of one node
/// (DESIGN §3): `z = (I − S)(v* − v)`, where the normal part of v* puts the
/// node exactly on the surface at the end of the step,
/// `v*·n = u·n − d/dt` (exact for θ = 1) with u the surface's velocity at
/// the contact
/// (the relative part at most [`PUSH_OUT_SPEED`] for a node that starts
/// inside), and a sticking node moves with the surface, `v*·t = u·t`.
pub fn filter(constraint: NodeConstraint, contact: Contact, touch: &Touch, v: Vec2, dt: f64) -> (Mat2, Vec2) {
    if let NodeConstraint::Fixed(target) = constraint {
        return (Mat2::zeros(), target - v);
    }
    match contact {
        Contact::Free => (Mat2::identity(), Vec2::zeros()),
        Contact::Sliding(_) | Contact::Sticking(_) => {
            let (n, u) = (touch.normal, touch.velocity);
            // A node that starts inside (teleported, spawned or pushed
            // there) comes out at PUSH_OUT_SPEED at most, not in one step
            // at d/dt, which a short step would make a launch.
            let approach = (-touch.distance / dt).min(PUSH_OUT_SPEED);
            if let Contact::Sliding(_) = contact {
                (
                    Mat2::identity() - n * n.transpose(),
                    n * (u.dot(&n) + approach - n.dot(&v)),
                )
            } else {
                (Mat2::zeros(), u + approach * n - v)
            }
        }
    }
}

/// The contact frames (normal, surface velocity, distance) at the step's
/// start of every node the trial active set puts in contact (those
/// [`reproject`] moved keep theirs).
pub(crate) fn touches(
    state: &crate::state::RodState,
    ws: &mut crate::workspace::Workspace,
    surfaces: &[Surface],
) {
    let nodes = ws
        .touches
        .iter_mut()
        .zip(&ws.trial)
        .zip(&state.positions)
        .zip(&mut ws.reprojected);
    for (((touch, trial), &x), reprojected) in nodes {
        match trial.surface() {
            Some(k) if *reprojected != Some(k) => *touch = ws.nearby.touch(surfaces, k, x),
            Some(_) => {}
            None => *reprojected = None,
        }
    }
}

/// How deep a constrained node may end inside its surface before its
/// constraint is taken again at the end, m: its frame is the start's, and
/// on a curved, concave or turning surface the end can lie off that
/// frame's line.
const REPROJECT_DEPTH: f64 = 1e-9;

/// If node i, constrained on surface k, ends (at `x_end`) inside it by
/// more than [`REPROJECT_DEPTH`] beyond where its filter meant it to,
/// takes its constraint again from the closest point of its end position
/// (the surface at the step's end): the normal there and the start's
/// distance along it from that point (less the skin of a thin surface,
/// on the side it started on). The next round then ends it on that
/// feature's tangent line. Returns whether it did.
fn reproject(
    nearby: &crate::collider::Nearby,
    surfaces: &[Surface],
    (k, x, x_end): (usize, Vec2, Vec2),
    touch: &mut Touch,
    reprojected: &mut Option<usize>,
) -> bool {
    if matches!(surfaces[k].shape, crate::collider::Shape::HalfPlane { .. })
        && surfaces[k].angular_velocity == 0.0
    {
        // A flat surface that does not turn: the start's frame is the end's.
        return false;
    }
    let end = surfaces[k].probe(&nearby.end[k], x_end, nearby.skin);
    // Where the filter means it to end: on the surface, or (a node pushed
    // out at PUSH_OUT_SPEED) that much further out than it started.
    let meant = (touch.distance + nearby.dt * PUSH_OUT_SPEED).min(0.0);
    if end.distance >= meant - REPROJECT_DEPTH {
        return false;
    }
    let (mut n, u) = (end.normal, touch.velocity);
    let thin = surfaces[k].shape.is_thin();
    if thin && n.dot(&nearby.touch(surfaces, k, x).normal) < 0.0 {
        // A thin surface has two sides: the node stays on the one it
        // started on.
        n = -n;
    }
    let skin = if thin { nearby.skin } else { 0.0 };
    // The start's distance from the end's feature moved back by the
    // surface's motion over the step, so that the filter's `u·n − d/dt`
    // ends the node on that feature (and caps only the push-out relative
    // to the surface).
    *touch = Touch {
        normal: n,
        velocity: u,
        distance: n.dot(&(x - end.point)) - skin + nearby.dt * u.dot(&n),
    };
    *reprojected = Some(k);
    true
}

/// The broad phase of a step: places the surfaces over it and gathers
/// those the rod can reach, from its nodes' start and predicted end
/// positions.
pub(crate) fn gather(
    rod: &crate::rod::Rod,
    state: &crate::state::RodState,
    ws: &mut crate::workspace::Workspace,
    surfaces: &[Surface],
    dt: f64,
) {
    let region = swept_region(&state.positions, |i| {
        state.positions[i] + dt * (state.velocities[i] + dt * state.accelerations[i])
    });
    ws.nearby
        .prepare(surfaces, state.time, dt, rod.material().rod_radius, region);
}

/// The box holding every node's start position and its `end(i)`.
fn swept_region(start: &[Vec2], end: impl Fn(usize) -> Vec2) -> Aabb {
    start
        .iter()
        .enumerate()
        .fold(Aabb::point(start[0]), |b, (i, &x)| b.with(x).with(end(i)))
}

/// The fastest a node that starts a step inside a surface is moved out of
/// it, m/s: a ring teleported 10 cm into the ground comes out over 0.1 s.
/// (Without a bound the filter's `v*·n = −d/dt` moved it out in one step,
/// and at dt = 1 µs a 10 cm overlap launched the ring at 25 km/s.) Nodes
/// in contact in the usual way start the step on the surface to rounding,
/// far below this bound, so it changes nothing for them.
pub const PUSH_OUT_SPEED: f64 = 1.0;

/// How much an active-set round changed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub(crate) enum Change {
    /// Nothing: the step is settled.
    None,
    /// Only the lagged normal force of a sliding node moved noticeably:
    /// worth another round while rounds remain.
    Lag,
    /// A node changed state: the step must be solved again.
    States,
}

/// Relative change of a sliding node's normal force that asks for another
/// round (its kinetic friction uses the lagged value).
const LAG_TOLERANCE: f64 = 0.25;

/// A free node ending below a surface lands in this round only if it
/// reaches the surface within this fraction of the step after the first
/// node that does (by linear interpolation of its signed distance over the
/// step): the earliest impacts are constrained first, and the reactions
/// they take change where the rest of the ring goes (a fast ring hitting
/// the ground in one long step would otherwise be laid flat at once, every
/// node on the surface and the gas with no area left). The later ones land
/// in the next rounds if they still end below.
const LANDING_WINDOW: f64 = 0.5;

/// The contact a node takes on landing on surface k: sticking, or sliding
/// on a surface without static friction or after breaking loose earlier
/// in the step.
fn landing(surface: &Surface, k: usize, released: bool) -> Contact {
    if surface.static_friction > 0.0 && !released {
        Contact::Sticking(k)
    } else {
        Contact::Sliding(k)
    }
}

/// Whether a sliding node's slip (tangential velocity, old and new) stops
/// or reverses, so that it sticks again.
fn slip_stops(slip_old: f64, slip_new: f64) -> bool {
    slip_new * slip_old < 0.0 || slip_new.abs() < crate::terms::friction::SLIP_SMOOTHING
}

/// The tangential force (along `t`) a sliding node would need to have
/// stuck instead: the kinetic friction it took (`lagged` normal force, at
/// the velocity `slip_theta` relative to the surface) and the force that takes its remaining slip out,
/// `f_t − m s⁺/dt`.
fn sticking_force(
    s: &Surface,
    lagged: f64,
    t: Vec2,
    slip_theta: Vec2,
    slip_new: f64,
    m: f64,
    dt: f64,
) -> f64 {
    use crate::terms::friction::{node_force, smoothing_speed};
    let mu = s.dynamic_friction;
    let (f, _) = node_force(mu, lagged, t, slip_theta, smoothing_speed(mu, lagged, dt, m));
    f.dot(&t) - m * slip_new / dt
}

/// The slip speed u of a node that breaks loose, from its own tangential
/// balance with the rest of the rod held where the round left it: the
/// round's tangential reaction `r_t` (at slip `slip`, ≈ 0 while it stuck)
/// gives way to kinetic friction, `m (u − slip)/dt + μk λ ŝ(u) = −r_t`
/// (ŝ the smoothed sign of [`crate::terms::friction`]). Starting the next
/// round there, instead of at zero slip where the smoothed friction is
/// zero, spares its Newton solve the kink of the Coulomb law. The left side
/// grows with u, so bisection on the bracket
/// `slip − (r_t ± μk λ) dt/m` finds it.
fn breakaway_slip(s: &Surface, lambda: f64, r_t: f64, slip: f64, resistance: f64, m: f64, dt: f64) -> f64 {
    use crate::terms::friction::smoothing_speed;
    let (mu, lambda) = (s.dynamic_friction, lambda.max(0.0));
    let eps = smoothing_speed(mu, lambda, dt, m);
    let h = |u: f64| resistance * (u - slip) + mu * lambda * u / (u * u + eps * eps).sqrt() + r_t;
    let reach = mu * lambda / resistance;
    let centre = slip - r_t / resistance;
    let (mut lo, mut hi) = (centre - reach, centre + reach);
    for _ in 0..BREAKAWAY_BISECTIONS {
        let mid = 0.5 * (lo + hi);
        if h(mid) < 0.0 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// Bisections of [`breakaway_slip`]: the bracket, 2μk λ dt/m wide, shrinks
/// a millionfold (the Newton solve that follows takes it from there).
const BREAKAWAY_BISECTIONS: usize = 20;

/// The earliest impact fraction (see [`Surface::impact`]) of the free
/// nodes that touch a surface on their way to `end(i)`; ∞ if none does.
/// Each free node's first hit is kept in `ws.hits` for the round's rules.
fn first_impact(
    state: &crate::state::RodState,
    trial: &[Contact],
    nearby: &crate::collider::Nearby,
    hits: &mut [Option<(usize, f64)>],
    surfaces: &[Surface],
    end: impl Fn(usize) -> Vec2,
) -> f64 {
    let mut first = f64::INFINITY;
    for (i, (&contact, &constraint)) in trial.iter().zip(&state.constraints).enumerate() {
        hits[i] = None;
        if contact != Contact::Free || constraint != NodeConstraint::Free {
            continue;
        }
        hits[i] = nearby.first_hit(surfaces, state.positions[i], end(i));
        if let Some((_, t)) = hits[i] {
            first = first.min(t);
        }
    }
    first
}

/// The first round's active set: the contacts carried in `ws.trial`, with
/// the changes [`refine`] would make after a solve that ended where the
/// warm start (each node's last velocity change repeated) goes, so that a
/// smooth step settles in one round: a free node that would end below a
/// surface lands (sticking, or sliding if μs of its landing impulse cannot
/// stop its slip), and a sliding node whose slip would stop sticks. A
/// wrong guess costs the round that refine then spends undoing it.
pub(crate) fn predict(
    rod: &crate::rod::Rod,
    state: &crate::state::RodState,
    ws: &mut crate::workspace::Workspace,
    surfaces: &[Surface],
    dt: f64,
    theta: f64,
) {
    let mass = rod.masses();
    // The θ-scheme's end of a free node, x + dt (v + θ Δv), with Δv the
    // last step's.
    let end =
        |i: usize| state.positions[i] + dt * (state.velocities[i] + theta * dt * state.accelerations[i]);
    let window = first_impact(state, &ws.trial, &ws.nearby, &mut ws.hits, surfaces, end) + LANDING_WINDOW;
    for i in 0..state.positions.len() {
        if state.constraints[i] != NodeConstraint::Free {
            continue;
        }
        let (x, v) = (state.positions[i], state.velocities[i]);
        let v_end = v + dt * state.accelerations[i];
        match ws.trial[i] {
            Contact::Free => {
                if let Some((k, t)) = ws.hits[i]
                    && t <= window
                {
                    // It sticks if stopping its slip takes a tangential
                    // impulse within μs of the normal one that lands it;
                    // sliding, its friction starts from the normal force
                    // that landing takes against the last step's force.
                    let s = &surfaces[k];
                    let touch = ws.nearby.touch(surfaces, k, x);
                    let (n, u) = (touch.normal, touch.velocity);
                    let landing_dv = -touch.distance / dt - n.dot(&(v - u));
                    let slip = tangent(n).dot(&(v - u)).abs();
                    ws.trial[i] = if slip <= s.static_friction * landing_dv {
                        landing(s, k, false)
                    } else {
                        let force = state.last_force(i, mass[i]);
                        ws.lambda[i] = (mass[i] * landing_dv / dt - force.dot(&n)).max(0.0);
                        Contact::Sliding(k)
                    };
                }
            }
            Contact::Sliding(k) if surfaces[k].static_friction > 0.0 => {
                let touch = ws.nearby.touch(surfaces, k, x);
                let t = tangent(touch.normal);
                if slip_stops(t.dot(&(v - touch.velocity)), t.dot(&(v_end - touch.velocity))) {
                    ws.trial[i] = Contact::Sticking(k);
                }
            }
            _ => {}
        }
    }
}

/// Applies DESIGN §3's active-set rules to the solved iterate in `ws`:
/// a free node ending below a surface starts sticking (sliding when μs = 0);
/// a node the surface would pull (λ < 0) comes free; a sticking node whose
/// tangential reaction exceeds μs λ slides; a sliding node whose slip stops
/// or reverses sticks again if the force that takes (see [`sticking_force`])
/// is within μs λ, unless it broke loose in this step. A node
/// that came free and then sank again in the same step stays on the surface
/// for the rest of the step (its λ is then ≈ 0), so the rounds terminate.
/// Updates `ws.trial` and the lagged normal forces `ws.lambda`.
pub(crate) fn refine(
    rod: &crate::rod::Rod,
    state: &crate::state::RodState,
    ws: &mut crate::workspace::Workspace,
    surfaces: &[Surface],
    dt: f64,
    theta: f64,
) -> Change {
    let mass = rod.masses();
    let force_floor = 1e-9 * rod.total_mass() * crate::settings::STANDARD_GRAVITY;
    let mut change = Change::None;
    let end = |i: usize| state.positions[i] + dt * ws.v_theta[i];
    ws.nearby.cover(surfaces, swept_region(&state.positions, end));
    let window = first_impact(state, &ws.trial, &ws.nearby, &mut ws.hits, surfaces, end) + LANDING_WINDOW;
    for i in 0..rod.nodes() {
        if state.constraints[i] != NodeConstraint::Free {
            ws.trial[i] = Contact::Free;
            ws.lambda[i] = 0.0;
            continue;
        }
        // The reaction of a node in contact, `m Δv/dt − F`.
        let reaction = || mass[i] * ws.dv[i] / dt - ws.forces[i];
        if let Some(k) = ws.trial[i].surface()
            && reproject(
                &ws.nearby,
                surfaces,
                (k, state.positions[i], end(i)),
                &mut ws.touches[i],
                &mut ws.reprojected[i],
            )
        {
            change = Change::States;
            continue;
        }
        let (n, u) = (ws.touches[i].normal, ws.touches[i].velocity);
        match ws.trial[i] {
            Contact::Free => {
                if let Some((k, t)) = ws.hits[i]
                    && t <= window
                {
                    ws.trial[i] = landing(&surfaces[k], k, ws.released[i]);
                    // Came free earlier in this step and sank again: it
                    // belongs on the surface with λ ≈ 0; keep it there for
                    // the rest of the step, so the rounds cannot cycle.
                    ws.pinned[i] = ws.detached[i];
                    change = Change::States;
                }
            }
            Contact::Sticking(k) => {
                let reaction = reaction();
                let lambda = reaction.dot(&n);
                let tangential = (reaction - lambda * n).norm();
                if lambda < 0.0 && !ws.pinned[i] {
                    (ws.trial[i], ws.lambda[i]) = (Contact::Free, 0.0);
                    ws.detached[i] = true;
                    change = Change::States;
                } else if tangential > surfaces[k].static_friction * lambda.max(0.0) {
                    (ws.trial[i], ws.lambda[i]) = (Contact::Sliding(k), lambda);
                    ws.released[i] = true;
                    // The next round starts from this one's solution: the
                    // node then slips at the speed its own balance gives.
                    let t = tangent(n);
                    let slip = t.dot(&(state.velocities[i] + ws.dv[i] - u));
                    let stiffness = t.dot(&(crate::terms::stretch::node_stiffness(rod, &ws.x_theta, i) * t));
                    let resistance = mass[i] / dt + theta * theta * dt * stiffness.max(0.0);
                    let slip_speed = breakaway_slip(
                        &surfaces[k],
                        lambda,
                        reaction.dot(&t),
                        slip,
                        resistance,
                        mass[i],
                        dt,
                    );
                    ws.dv[i] += (slip_speed - slip) * t;
                    change = Change::States;
                } else {
                    ws.lambda[i] = lambda;
                }
            }
            Contact::Sliding(k) => {
                let s = &surfaces[k];
                let lambda = reaction().dot(&n);
                let t = tangent(n);
                let (slip_new, slip_old) = (
                    t.dot(&(state.velocities[i] + ws.dv[i] - u)),
                    t.dot(&(state.velocities[i] - u)),
                );
                if lambda < 0.0 && !ws.pinned[i] {
                    (ws.trial[i], ws.lambda[i]) = (Contact::Free, 0.0);
                    ws.detached[i] = true;
                    change = Change::States;
                } else if s.static_friction > 0.0
                    && !ws.released[i]
                    && slip_stops(slip_old, slip_new)
                    && sticking_force(s, ws.lambda[i], t, ws.v_theta[i] - u, slip_new, mass[i], dt).abs()
                        <= s.static_friction * lambda
                {
                    (ws.trial[i], ws.lambda[i]) = (Contact::Sticking(k), lambda);
                    change = Change::States;
                } else {
                    let lambda = lambda.max(0.0);
                    let moved = (lambda - ws.lambda[i]).abs();
                    if s.dynamic_friction > 0.0
                        && moved > LAG_TOLERANCE * lambda.max(ws.lambda[i]) + force_floor
                    {
                        change = change.max(Change::Lag);
                    }
                    ws.lambda[i] = lambda;
                }
            }
        }
    }
    change
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::linalg::LinearSolverKind;
    use crate::rod::{Material, Rod};
    use crate::state::RodState;
    use crate::workspace::Workspace;

    /// A node that breaks loose starts the next round at the root of its
    /// own tangential balance `a (u − slip) + μk λ ŝ(u) + r_t = 0`: past
    /// the kink (|r_t| well above μk λ) it slips against r_t at about
    /// (|r_t| − μk λ)/a; a reaction within μk λ leaves it inside the
    /// smoothing band.
    #[test]
    fn a_node_breaking_loose_starts_at_its_own_balance() {
        use crate::terms::friction::smoothing_speed;
        let ground = Surface::ground(Vec2::zeros(), 0.0, 0.3, 0.25).unwrap();
        let (lambda, m, dt, a) = (0.02, 1e-3, 2e-3, 20.0);
        let eps = smoothing_speed(0.25, lambda, dt, m);
        for (r_t, slip) in [(0.03, 0.0), (-0.03, 1e-5), (0.004, 0.0), (-0.2, 0.0)] {
            let u = breakaway_slip(&ground, lambda, r_t, slip, a, m, dt);
            let balance = a * (u - slip) + 0.25 * lambda * u / (u * u + eps * eps).sqrt() + r_t;
            assert!(
                balance.abs() < 1e-5 * r_t.abs(),
                "r_t {r_t}: u = {u}, balance {balance:e}"
            );
            assert!(u * r_t < 0.0, "slips against the reaction: r_t {r_t}, u {u}");
            if r_t.abs() > 2.0 * 0.25 * lambda {
                let past_kink = (r_t.abs() - 0.25 * lambda) / a;
                assert!((u.abs() - past_kink).abs() < 0.1 * past_kink, "r_t {r_t}: u {u}");
            } else {
                assert!(u.abs() < eps, "r_t {r_t}: u {u} beyond ε = {eps}");
            }
        }
    }

    /// Node 0 of a ring slides on the ground (μs = μk = 0.3) at 10 mm/s
    /// and the solve reverses its slip to −5 mm/s, under a normal force of
    /// 1 N now but a lagged 3 N in its friction: it would take about
    /// μk·3 N of tangential force to hold, over μs·1 N, so it slides on
    /// (DESIGN §3: the slip reverses *and* the needed force is within the
    /// cone); with the lagged force at 1 N it sticks.
    #[test]
    fn a_reversing_slip_sticks_only_within_the_friction_cone() {
        let rod = Rod::circle(Vec2::new(0.0, 0.15), 0.15, 8, Material::SEED).unwrap();
        let ground = [Surface::ground(Vec2::zeros(), 0.0, 0.3, 0.3).unwrap()];
        let dt = 1e-3;
        for (lagged, sticks) in [(3.0, false), (1.0, true)] {
            let mut state = RodState::at_rest(&rod);
            let mut ws = Workspace::new(&rod, LinearSolverKind::Banded);
            let m = rod.masses()[0];
            state.positions[0].y = 0.0;
            state.velocities[0] = Vec2::new(0.01, 0.0);
            ws.trial[0] = Contact::Sliding(0);
            ws.lambda[0] = lagged;
            ws.dv[0] = Vec2::new(-0.015, 0.0);
            ws.v_theta[0] = state.velocities[0] + ws.dv[0];
            // Reaction (m Δv/dt − F)·n = 1 N.
            ws.forces[0] = Vec2::new(m * ws.dv[0].x / dt, -1.0);
            gather(&rod, &state, &mut ws, &ground, dt);
            touches(&state, &mut ws, &ground);
            refine(&rod, &state, &mut ws, &ground, dt, 1.0);
            let expected = if sticks {
                Contact::Sticking(0)
            } else {
                Contact::Sliding(0)
            };
            assert_eq!(ws.trial[0], expected, "lagged normal force {lagged} N");
        }
    }
}
