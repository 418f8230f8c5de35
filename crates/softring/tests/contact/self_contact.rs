//! Self contact (DESIGN §11, issue 15): a ring folded onto itself never
//! crosses, its contact forces are internal, and its layers rub with the
//! rod's own friction.

use super::{G, R, common};
use softring::{Environment, Material, Rod, RodState, Simulation, SolverSettings, Vec2};

/// The smallest centre-line distance between a node and an edge of the
/// same ring that share no node and whose nodes are at least two apart
/// along the ring, and whether any two edges that share no node cross:
/// brute force, independent of the solver's sweep.
fn self_clearance(x: &[Vec2]) -> (f64, bool) {
    let n = x.len();
    let apart = |i: usize, j: usize| {
        let d = i.abs_diff(j);
        d.min(n - d)
    };
    let point_segment = |p: Vec2, a: Vec2, b: Vec2| {
        let e = b - a;
        let t = ((p - a).dot(&e) / e.norm_squared()).clamp(0.0, 1.0);
        (p - a - t * e).norm()
    };
    let orient = |a: Vec2, b: Vec2, c: Vec2| (b - a).perp(&(c - a));
    let mut closest = f64::INFINITY;
    let mut crossed = false;
    for e in 0..n {
        let (a, b) = (x[e], x[(e + 1) % n]);
        for (i, &p) in x.iter().enumerate() {
            if apart(i, e) >= 2 && apart(i, (e + 1) % n) >= 2 {
                closest = closest.min(point_segment(p, a, b));
            }
        }
        for f in 0..n {
            if apart(e, f) >= 2 && apart(e, (f + 1) % n) >= 2 && apart((e + 1) % n, f) >= 2 {
                let (c, d) = (x[f], x[(f + 1) % n]);
                let straddles = |p, q, r, s| orient(p, q, r) * orient(p, q, s) < 0.0;
                crossed |= straddles(a, b, c, d) && straddles(c, d, a, b);
            }
        }
    }
    (closest, crossed)
}

/// A deflated, soft ring dropped on the ground folds flat under its own
/// weight (wR³/EI ≈ 12): its top layer comes down onto its bottom layer
/// and rests there, carried by self contact. After every accepted step no
/// two edges cross and no node comes closer to a non-adjacent edge than
/// the two rod radii (to 1e-6 m); at rest the ground carries the whole
/// weight (the barrier's forces are internal) to 0.1 %, and the top layer
/// lies on the bottom one: between 2r and 2r + d̂ above it.
#[test]
fn deflated_ring_folds_onto_itself_and_rests_without_crossing() {
    let mut sim = common::deflated_ring(SolverSettings::default());
    let r = sim.rod.material().rod_radius;
    let (mut closest, mut crossed, mut touching) = (f64::INFINITY, false, 0);
    let stats = sim
        .advance_observing(4.0, |_, state, report| {
            let (c, x) = self_clearance(&state.positions);
            closest = closest.min(c);
            crossed |= x;
            touching = touching.max(report.self_contacts);
        })
        .unwrap();
    assert!(!crossed, "two edges crossed");
    assert!(
        closest >= 2.0 * r - 1e-6,
        "centre lines came within {closest:e} m (the rods' surfaces touch at {:e} m)",
        2.0 * r
    );
    assert!(
        touching >= 4,
        "the ring never touched itself ({touching} pairs at most)"
    );
    assert!(stats.min_self_gap >= 0.0, "gap {:e}", stats.min_self_gap);
    // At rest, folded flat: the ground carries the weight.
    let weight = sim.rod.total_mass() * G;
    let speed = sim.state.velocities.iter().map(|v| v.norm()).fold(0.0, f64::max);
    assert!(speed < 1e-3, "still moving at {speed:e} m/s");
    let carried: f64 = sim.state.reactions.iter().map(|f| f.y).sum();
    assert!(
        (carried - weight).abs() < 1e-3 * weight,
        "ground carries {carried} N of {weight} N"
    );
    // The top layer above the middle of the bottom one (the ring rests as
    // a peanut: two lobes, its middle folded flat).
    let center = sim.center_of_mass();
    let middle: Vec<f64> = sim
        .state
        .positions
        .iter()
        .filter(|p| (p.x - center.x).abs() < 0.02)
        .map(|p| p.y)
        .collect();
    let top = middle.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let bottom = middle.iter().copied().fold(f64::INFINITY, f64::min);
    let reach = softring::pairs::REACH_PER_RADIUS * r;
    let layer = top - bottom;
    assert!(
        layer > 2.0 * r && layer < 2.0 * r + reach,
        "the top layer is {layer:e} m above the bottom one (2r = {:e}, reach {reach:e})",
        2.0 * r
    );
}

/// Self contact forces are internal and equal and opposite: a ring whose
/// two halves are thrown at each other in free space, drifting as a whole,
/// keeps its total linear momentum to 1e-10 (relative), and never crosses.
#[test]
fn self_contact_conserves_momentum_in_free_space() {
    let material = Material {
        youngs_modulus: 1e6,
        ..Material::SEED
    };
    let r = material.rod_radius;
    let rod = Rod::circle(Vec2::new(0.0, 0.0), R, 40, material).unwrap();
    let mut state = RodState::at_rest(&rod);
    let drift = Vec2::new(0.3, -0.1);
    for (v, x) in state.velocities.iter_mut().zip(&state.positions) {
        *v = drift + Vec2::new(0.0, -2.0 * x.y.signum());
    }
    let env = Environment {
        gravity: Vec2::zeros(),
        ..Environment::with_surfaces(vec![])
    };
    let momentum = |rod: &Rod, s: &RodState| -> Vec2 {
        rod.masses().iter().zip(&s.velocities).map(|(m, v)| *m * v).sum()
    };
    let p0 = momentum(&rod, &state);
    let mut sim = Simulation::new(rod, state, env, SolverSettings::default()).unwrap();
    let (mut worst, mut touching, mut closest, mut crossed) = (0.0_f64, 0, f64::INFINITY, false);
    sim.advance_observing(0.3, |rod, state, report| {
        worst = worst.max((momentum(rod, state) - p0).norm() / p0.norm());
        touching = touching.max(report.self_contacts);
        let (c, x) = self_clearance(&state.positions);
        closest = closest.min(c);
        crossed |= x;
    })
    .unwrap();
    assert!(touching >= 4, "the halves never met ({touching} pairs at most)");
    assert!(worst < 1e-10, "momentum drifted by {worst:e} (relative)");
    assert!(!crossed, "two edges crossed");
    assert!(
        closest >= 2.0 * r - 1e-6,
        "centre lines came within {closest:e} m"
    );
}

/// The deflated ring `folded` (of [`common::deflated_ring`], at rest,
/// folded flat in its middle) set tank-treading on frictionless ground:
/// every node moving at `speed` along the loop, the top layer one way and
/// the bottom layer the other, with self-contact friction `mu` (no
/// damping).
fn treading_ring(folded: &Simulation, mu: f64, speed: f64) -> Simulation {
    let material = *folded.rod.material();
    let rod = Rod::circle(Vec2::new(0.0, R + 0.01), R, folded.rod.nodes(), material)
        .unwrap()
        .with_friction(mu)
        .unwrap();
    let mut state = folded.state.clone();
    let tangents = loop_tangents(&state.positions);
    for (v, t) in state.velocities.iter_mut().zip(&tangents) {
        *v = speed * t;
    }
    let ground = softring::Surface::ground(Vec2::zeros(), 0.0, 0.0, 0.0).unwrap();
    Simulation::new(
        rod,
        state,
        Environment::with_surfaces(vec![ground]),
        SolverSettings::default(),
    )
    .unwrap()
}

/// The unit tangents of a closed outline, from each node's neighbours.
fn loop_tangents(x: &[Vec2]) -> Vec<Vec2> {
    let n = x.len();
    (0..n)
        .map(|i| (x[(i + 1) % n] - x[(i + n - 1) % n]).normalize())
        .collect()
}

/// The tread speed (mass-weighted mean velocity along the loop) and the
/// normal force between the layers (the barrier's, summed over the pairs
/// of self contact) of `sim`.
fn tread(sim: &Simulation) -> (f64, f64) {
    let (x, v, m) = (&sim.state.positions, &sim.state.velocities, sim.rod.masses());
    let tangents = loop_tangents(x);
    let speed = (0..x.len()).map(|i| m[i] * v[i].dot(&tangents[i])).sum::<f64>() / sim.rod.total_mass();
    let mut pairs = softring::pairs::SelfContact::new(&sim.rod);
    let barrier = pairs.barrier(&sim.rod, &sim.state.gas);
    pairs.check_path(&barrier, x, x, v, m).unwrap();
    let normal = pairs.candidates().iter().map(|p| p.lagged.normal_force).sum();
    (speed, normal)
}

/// Self-contact friction (DESIGN §11): a ring folded flat and set
/// tank-treading at u = 0.3 m/s on frictionless ground rubs its top layer
/// over its bottom one at 2u, so Coulomb friction takes the tread's kinetic
/// energy ½Mu² out at the power 2μNu (N the normal force between the
/// layers, here about a seventh of the weight): `du/dt = −2μN/M`. Over
/// 0.05 s with μ = 0.5 the tread slows by that, ∫2μN/M dt with the N
/// measured along the way (about a fifth of u), within 3 % once the slowing
/// of the same tread without friction is taken off; that is under 5 % of it.
#[test]
fn a_treading_folded_ring_slows_by_its_own_friction() {
    let (mu, speed, duration, chunks) = (0.5, 0.3, 0.05, 50);
    let mut folded = common::deflated_ring(SolverSettings::default());
    folded.advance(3.0).unwrap();
    // Per friction coefficient: the tread's loss of speed and ∫2μN/M dt.
    let mut slowed = [(0.0, 0.0); 2];
    for (k, mu) in [mu, 0.0].into_iter().enumerate() {
        let mut sim = treading_ring(&folded, mu, speed);
        let mass = sim.rod.total_mass();
        let (u0, mut normal) = tread(&sim);
        assert!(normal > 0.1 * mass * G, "the layers carry only {normal} N");
        let mut predicted = 0.0;
        let chunk = duration / chunks as f64;
        for _ in 0..chunks {
            sim.advance(chunk).unwrap();
            let (_, n) = tread(&sim);
            predicted += mu * (normal + n) / mass * chunk;
            normal = n;
        }
        slowed[k] = (u0 - tread(&sim).0, predicted);
    }
    let [(with, predicted), (without, _)] = slowed;
    assert!(
        (with - without - predicted).abs() < 0.03 * predicted,
        "the tread slowed by {with} m/s ({without} without friction), friction's share predicted {predicted}"
    );
    assert!(
        without.abs() < 0.05 * predicted,
        "without friction the tread slowed by {without} m/s"
    );
}
