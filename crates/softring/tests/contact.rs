//! Issue 3, must show 1–6: contact with flat and sloped ground, Coulomb
//! friction with real sticking, and the impulse-limited time step, against
//! the closed forms of DESIGN §7.5–7.7.

use softring::{
    AdvanceStats, Contact, Damping, Environment, Material, Pressure, Rod, RodState, Simulation,
    SolverSettings, Surface, Vec2,
};
use std::f64::consts::PI;

#[path = "contact/bodies.rs"]
mod bodies;
mod common;
#[path = "contact/rings.rs"]
mod rings;
#[path = "contact/self_contact.rs"]
mod self_contact;

const G: f64 = 9.81;
const R: f64 = 0.15;
/// Deepest allowed penetration after any accepted step, m.
const DEPTH_TOLERANCE: f64 = 1e-6;

/// An inflated ring at rest on ground through the origin that descends
/// towards +x at `beta` radians, node 0 touching it straight below the
/// centre (so the contact is symmetric about the centre of mass).
fn ring_on_slope(beta: f64, mu: f64, nodes: usize, pressure: f64, theta: f64) -> Simulation {
    let ground = Surface::ground(Vec2::zeros(), -beta, mu, mu).unwrap();
    let normal = Vec2::new(beta.sin(), beta.cos());
    let center = normal * R;
    let down = (-normal.y).atan2(-normal.x);
    let points: Vec<Vec2> = (0..nodes)
        .map(|i| {
            let a = down + 2.0 * PI * i as f64 / nodes as f64;
            center + R * Vec2::new(a.cos(), a.sin())
        })
        .collect();
    let rod = Rod::ring(&points, Material::SEED)
        .unwrap()
        .with_pressure(Pressure::IdealGas(pressure))
        .unwrap();
    let settings = SolverSettings {
        theta,
        dt_min: 1e-5,
        ..Default::default()
    };
    let state = RodState::at_rest(&rod);
    Simulation::new(rod, state, Environment::with_surfaces(vec![ground]), settings).unwrap()
}

/// Rotation of the ring about its centre of mass, unwrapped, rad: the
/// mass-weighted mean of every node's turn, so that shape changes average
/// out.
struct Turn {
    last: Vec<f64>,
    total: f64,
}

impl Turn {
    fn new(state: &RodState, rod: &Rod) -> Turn {
        Turn {
            last: Self::angles(state, rod),
            total: 0.0,
        }
    }
    fn angles(state: &RodState, rod: &Rod) -> Vec<f64> {
        let c = state.center_of_mass(rod);
        state
            .positions
            .iter()
            .map(|x| (x.y - c.y).atan2(x.x - c.x))
            .collect()
    }
    fn update(&mut self, state: &RodState, rod: &Rod) {
        let now = Self::angles(state, rod);
        let mut turn = 0.0;
        for ((a, b), m) in now.iter().zip(&self.last).zip(rod.masses()) {
            turn += m * ((a - b + PI).rem_euclid(2.0 * PI) - PI);
        }
        self.total += turn / rod.total_mass();
        self.last = now;
    }
}

/// Runs `duration` in chunks of 10 ms; returns the least-squares slope of
/// the centre-of-mass velocity along `dir` over t ≥ `skip` (the
/// acceleration), the turn, and the stats. Checks the penetration after
/// every accepted step.
fn slope_motion(sim: &mut Simulation, dir: Vec2, duration: f64, skip: f64) -> (f64, f64, AdvanceStats) {
    let rod = sim.rod.clone();
    let surfaces = sim.env.clone();
    let mut turn = Turn::new(&sim.state, &rod);
    let (mut samples, mut stats) = (Vec::new(), AdvanceStats::default());
    let mut deepest: f64 = 0.0;
    for _ in 0..(duration / 0.01).round() as usize {
        let chunk = sim
            .advance_with(0.01, |state, _| {
                let d = surfaces
                    .surfaces
                    .iter()
                    .flat_map(|s| state.positions.iter().map(move |x| -s.signed_distance(*x)));
                deepest = deepest.max(d.fold(0.0, f64::max));
            })
            .unwrap();
        stats.merge(&chunk);
        turn.update(&sim.state, &rod);
        if sim.state.time >= skip {
            samples.push((sim.state.time, sim.state.center_of_mass_velocity(&rod).dot(&dir)));
        }
    }
    assert!(deepest <= DEPTH_TOLERANCE, "a node went {deepest:e} m deep");
    let n = samples.len() as f64;
    let (st, sv) = samples.iter().fold((0.0, 0.0), |(a, b), (t, v)| (a + t, b + v));
    let (mt, mv) = (st / n, sv / n);
    let (num, den) = samples.iter().fold((0.0, 0.0), |(a, b), (t, v)| {
        (a + (t - mt) * (v - mv), b + (t - mt).powi(2))
    });
    (num / den, turn.total, stats)
}

#[test]
fn resting_ring_carries_its_weight_and_never_sinks() {
    // An edge at the bottom (nodes at half-segment angles), so the ring can
    // rest on two nodes instead of balancing on a vertex; Absolute damping
    // so that it comes to rest in a few seconds (CM damping leaves the
    // centre of mass's bounce alone, by design).
    let nodes = 32;
    let points: Vec<Vec2> = (0..nodes)
        .map(|i| {
            let a = 2.0 * PI * (i as f64 + 0.5) / nodes as f64;
            Vec2::new(0.0, 0.2) + R * Vec2::new(a.cos(), a.sin())
        })
        .collect();
    let ground = Surface::ground(Vec2::zeros(), 0.0, 0.5, 0.5).unwrap();
    let rod = Rod::ring(&points, Material::SEED)
        .unwrap()
        .with_pressure(Pressure::IdealGas(10.0))
        .unwrap()
        .with_damping(Damping::Absolute(5.0))
        .unwrap();
    let state = RodState::at_rest(&rod);
    let mut sim = Simulation::new(
        rod,
        state,
        Environment::with_surfaces(vec![ground]),
        SolverSettings::default(),
    )
    .unwrap();
    let mut deepest: f64 = 0.0;
    let probe = sim.env.surfaces[0].clone();
    sim.advance_with(3.0, |state, _| {
        deepest = deepest.max(
            state
                .positions
                .iter()
                .map(|x| -probe.signed_distance(*x))
                .fold(0.0, f64::max),
        );
    })
    .unwrap();
    let weight = sim.rod.total_mass() * G;
    let normal: f64 = sim.state.normal_forces.iter().sum();
    let speed = sim.state.velocities.iter().map(|v| v.norm()).fold(0.0, f64::max);
    let touching = sim.state.contacts.iter().filter(|c| **c != Contact::Free).count();
    assert!(deepest <= DEPTH_TOLERANCE, "a node went {deepest:e} m deep");
    println!(
        "resting: Σλ/W = {:.6}, {touching} nodes, speed {speed:.1e} m/s, deepest {deepest:.1e} m",
        normal / weight
    );
    assert!(
        ((normal - weight) / weight).abs() < 1e-3,
        "normal forces {normal} N, weight {weight} N"
    );
    assert!(speed < 1e-4, "not at rest: {speed} m/s");
    assert!(touching >= 2, "resting on {touching} nodes");
}

#[test]
fn frictionless_slope_accelerates_at_g_sin_beta_without_turning() {
    let beta = 20f64.to_radians();
    let mut sim = ring_on_slope(beta, 0.0, 64, 10.0, 1.0);
    let dir = Vec2::new(beta.cos(), -beta.sin());
    let (a, turn, _) = slope_motion(&mut sim, dir, 0.6, 0.1);
    let expected = G * beta.sin();
    println!("frictionless: a = {a:.4} (g sin β = {expected:.4}), turned {turn:.2e} rad");
    assert!(
        ((a - expected) / expected).abs() < 0.01,
        "a = {a}, g sin β = {expected}"
    );
    assert!(turn.abs() < 1e-3, "turned {turn} rad");
    assert!(
        sim.state
            .contacts
            .iter()
            .all(|c| !matches!(c, Contact::Sticking(_)))
    );
}

/// Rolls a ring down 10° with μ = 0.5 (tan 10° = 0.18 < 2 μs = 1: rolling,
/// a = g sin β / 2 for I = MR²) at `theta` for `duration` seconds and checks
/// the acceleration and that the contact does not slip. 128 nodes at
/// p = 5 N/m: a contact patch of about Mg/p ≈ 6 cm spans several edges, so
/// the ring rolls like a hoop, not a polygon.
fn assert_rolls(theta: f64, duration: f64) {
    let beta = 10f64.to_radians();
    let mut sim = ring_on_slope(beta, 0.5, 128, 5.0, theta);
    let dir = Vec2::new(beta.cos(), -beta.sin());
    let start = sim.center_of_mass();
    let (a, turn, stats) = slope_motion(&mut sim, dir, duration, 0.1);
    let expected = G * beta.sin() / 2.0;
    let ratio = (sim.center_of_mass() - start).dot(&dir) / (R * -turn);
    println!(
        "rolling θ={theta}: a = {a:.4} (g sin β/2 = {expected:.4}), no-slip ratio {ratio:.4}, {:.2} its/step",
        stats.mean_iterations()
    );
    assert!(
        ((a - expected) / expected).abs() < 0.03,
        "a = {a}, g sin β / 2 = {expected}"
    );
    assert!(
        ratio > 0.97 && ratio < 1.03,
        "distance rolled / (R × angle) = {ratio}"
    );
}

#[test]
fn ring_rolls_without_slipping_when_friction_allows() {
    assert_rolls(1.0, 1.0);
}

#[test]
fn ring_rolls_without_slipping_near_the_midpoint_rule() {
    // θ = 0.55: second-order-like accuracy, and the stiffest modes damped
    // (DESIGN §3). At θ = ½ exactly their undamped ringing in the contact
    // patch lets nodes break loose (no-slip ratio ≈ 1.05 measured).
    assert_rolls(0.55, 0.6);
}

#[test]
fn ring_slides_when_the_slope_is_too_steep_for_friction() {
    // tan 30° = 0.58 > 2 μs = 0.2: sliding, a = g (sin β − μk cos β).
    let (beta, mu) = (30f64.to_radians(), 0.1);
    let mut sim = ring_on_slope(beta, mu, 64, 10.0, 1.0);
    let dir = Vec2::new(beta.cos(), -beta.sin());
    let (a, turn, _) = slope_motion(&mut sim, dir, 0.6, 0.1);
    let expected = G * (beta.sin() - mu * beta.cos());
    println!("sliding: a = {a:.4} (g (sin β − μ cos β) = {expected:.4}), turned {turn:.3} rad");
    assert!(
        ((a - expected) / expected).abs() < 0.03,
        "a = {a}, g (sin β − μ cos β) = {expected}"
    );
    // Kinetic friction also spins it up: angular acceleration μk g cos β / R.
    assert!(
        turn < -0.1,
        "friction should spin the ring forwards, turned {turn} rad"
    );
}

/// A ring thrown sliding along frictional ground: over every accepted step
/// the contacts' whole force (each node's reaction plus its kinetic
/// friction, `RodState::friction_forces`) is the ring's change of momentum
/// less gravity's (to 1e-9 of the momentum), so a host can hand it on to
/// the body the ring touches.
#[test]
fn reaction_and_friction_forces_are_the_contact_impulse() {
    let ground = Surface::ground(Vec2::zeros(), 0.0, 0.3, 0.3).unwrap();
    let rod = Rod::circle(Vec2::new(0.0, R * (PI / 32.0).cos()), R, 32, Material::SEED)
        .unwrap()
        .with_pressure(Pressure::IdealGas(10.0))
        .unwrap();
    let state = RodState::at_rest(&rod)
        .with_rigid_velocity(&rod, Vec2::new(2.0, 0.0), 0.0)
        .unwrap();
    let env = Environment::with_surfaces(vec![ground]);
    let mut sim = Simulation::new(rod, state, env, SolverSettings::default()).unwrap();
    let mass = sim.rod.total_mass();
    let momentum = |s: &softring::RodState, rod: &Rod| s.center_of_mass_velocity(rod) * mass;
    let (mut before, mut worst, mut friction, mut steps) =
        (momentum(&sim.state, &sim.rod), 0.0f64, 0.0f64, 0);
    let g = sim.env.gravity;
    sim.advance_observing(0.1, |rod, state, report| {
        let contact: Vec2 = state
            .reactions
            .iter()
            .zip(&state.friction_forces)
            .map(|(r, f)| r + f)
            .sum::<Vec2>()
            * report.dt;
        friction += state.friction_forces.iter().map(|f| f.norm()).sum::<f64>() * report.dt;
        let after = momentum(state, rod);
        worst = worst.max((after - before - mass * g * report.dt - contact).norm());
        before = after;
        steps += 1;
    })
    .unwrap();
    println!("{steps} steps, friction impulse {friction:.3e} N·s, worst balance {worst:.2e} N·s");
    assert!(
        friction > 0.05 * 2.0 * mass,
        "the ring did not slide: friction impulse {friction}"
    );
    assert!(worst < 1e-9 * 2.0 * mass, "momentum balance off by {worst} N·s");
}

#[test]
fn ring_thrown_along_the_ground_starts_rolling_at_half_speed() {
    let (v0, mu) = (2.0, 0.3);
    let ground = Surface::ground(Vec2::zeros(), 0.0, mu, mu).unwrap();
    let nodes = 128;
    let center = Vec2::new(0.0, R * (PI / nodes as f64).cos());
    let rod = Rod::circle(center, R, nodes, Material::SEED)
        .unwrap()
        .with_pressure(Pressure::IdealGas(5.0))
        .unwrap();
    let state = RodState::at_rest(&rod)
        .with_rigid_velocity(&rod, Vec2::new(v0, 0.0), 0.0)
        .unwrap();
    let settings = SolverSettings {
        dt_min: 1e-5,
        ..Default::default()
    };
    let mut sim = Simulation::new(rod, state, Environment::with_surfaces(vec![ground]), settings).unwrap();
    let expected_time = v0 / (2.0 * mu * G);
    // Slip of the contact point, v_cm + ω R, with ω the best-fit rigid spin.
    let slip = |sim: &Simulation| {
        let (c, v) = (sim.center_of_mass(), sim.state.center_of_mass_velocity(&sim.rod));
        let (mut l, mut i) = (0.0, 0.0);
        for ((m, x), u) in sim
            .rod
            .masses()
            .iter()
            .zip(&sim.state.positions)
            .zip(&sim.state.velocities)
        {
            l += m * softring::math::cross(x - c, u - v);
            i += m * (x - c).norm_squared();
        }
        (v.x + l / i * R, v.x)
    };
    let mut rolling_from = None;
    let mut speed_then = 0.0;
    while sim.state.time < 2.0 * expected_time {
        sim.advance(1e-3).unwrap();
        let (s, v) = slip(&sim);
        if rolling_from.is_none() && s.abs() < 0.01 * v0 {
            rolling_from = Some(sim.state.time);
            speed_then = v;
        }
    }
    let t = rolling_from.expect("the ring never started rolling");
    println!(
        "thrown: rolls from t = {t:.4} s (v0/(2μg) = {expected_time:.4}) at {speed_then:.4} m/s (v0/2 = {})",
        v0 / 2.0
    );
    assert!(
        ((t - expected_time) / expected_time).abs() < 0.05,
        "rolls from t = {t}, expected {expected_time}"
    );
    assert!(
        ((speed_then - v0 / 2.0) / (v0 / 2.0)).abs() < 0.03,
        "rolling speed {speed_then}, expected {}",
        v0 / 2.0
    );
}

/// The seed's bouncing scene with friction 0.2 (thrown down at 7.5 m/s
/// from 1 m), the impulse limit at 1 mN·s, dt from 5 ms down to 10 µs;
/// the limit applies to the ground if `limited`.
fn seed_landing(limited: bool) -> Simulation {
    let mut ground = Surface::ground(Vec2::zeros(), 0.0, 0.2, 0.2).unwrap();
    ground.impulse_limited = limited;
    let rod = Rod::circle(Vec2::new(0.0, 1.0), R, 32, Material::SEED)
        .unwrap()
        .with_pressure(Pressure::Constant(10.0))
        .unwrap();
    let state = RodState::at_rest(&rod)
        .with_rigid_velocity(&rod, Vec2::new(-2.5, -7.5), 0.0)
        .unwrap();
    let settings = SolverSettings {
        dt_max: 5e-3,
        dt_min: 1e-5,
        impulse_limit: Some(1e-3),
        ..Default::default()
    };
    Simulation::new(rod, state, Environment::with_surfaces(vec![ground]), settings).unwrap()
}

#[test]
fn impulse_limit_holds_and_dt_shrinks_at_impact_and_grows_in_flight() {
    let mut sim = seed_landing(true);
    let mut log = Vec::new();
    let stats = sim
        .advance_with(1.5, |state, report| {
            log.push((
                state.time,
                report.dt,
                report.max_contact_impulse,
                report.contact_nodes,
            ));
        })
        .unwrap();
    for &(t, dt, impulse, _) in &log {
        assert!(
            impulse <= 1e-3 || dt <= 1e-5 * (1.0 + 1e-9),
            "t = {t}: impulse {impulse:e} N·s at dt = {dt:e} s"
        );
    }
    let first_contact = log
        .iter()
        .position(|e| e.3 > 0)
        .expect("the ring never touched the ground");
    let smallest_in_contact = log[first_contact..]
        .iter()
        .filter(|e| e.3 > 0)
        .map(|e| e.1)
        .fold(f64::INFINITY, f64::min);
    assert!(
        smallest_in_contact < 5e-4,
        "dt only shrank to {smallest_in_contact:e} at impact"
    );
    let back_in_flight = log[first_contact..]
        .iter()
        .skip_while(|e| e.3 > 0)
        .any(|e| e.3 == 0 && e.1 >= 5e-3 * (1.0 - 1e-9));
    assert!(back_in_flight, "dt never grew back to dt_max in flight");
    assert!(stats.rejected > 0, "impacts should have forced retries");
    println!(
        "impulse: {} steps, {} rejected, dt in contact down to {smallest_in_contact:.1e} s, largest impulse {:.2e} N·s",
        stats.accepted, stats.rejected, stats.max_impulse
    );
}

/// A surface the impulse limit does not apply to (the surface of a body
/// whose motion over a game tick is solved with the ring's): the same
/// landing takes the impulses above the limit at full steps, and reports
/// them, while the limit still holds where it applies.
#[test]
fn impulse_limit_leaves_out_the_surfaces_it_does_not_apply_to() {
    let run = |limited: bool| {
        let mut sim = seed_landing(limited);
        let mut smallest: f64 = f64::INFINITY;
        let (mut contact, mut limited_impulse): (f64, f64) = (0.0, 0.0);
        let stats = sim
            .advance_with(0.3, |state, report| {
                // The last step of the advance is clipped to land on 0.3 s.
                if state.time < 0.3 - 1e-9 {
                    smallest = smallest.min(report.dt);
                }
                contact = contact.max(report.max_contact_impulse);
                limited_impulse = limited_impulse.max(report.max_limited_impulse);
            })
            .unwrap();
        (stats, smallest, contact, limited_impulse)
    };
    let (free, smallest, contact, limited) = run(false);
    assert!(
        contact > 1e-2,
        "the landing's impulse {contact:e} N·s, expected far above the limit"
    );
    assert_eq!(limited, 0.0, "no node touched a limited surface");
    // (A Newton solve the landing's first full step fails is retried at
    // half the step, as any failed step is.)
    assert!(
        free.rejected <= 2 && smallest >= 2.5e-3 * (1.0 - 1e-9),
        "{} steps retried, dt down to {smallest:e} s without a limit",
        free.rejected
    );
    let (held, smallest_held, _, limited) = run(true);
    assert!(
        held.rejected >= 5 * free.rejected.max(1) && smallest_held < 5e-4,
        "the limit did not act: {} retried, dt down to {smallest_held:e} s",
        held.rejected
    );
    assert!(limited > 0.0, "the limited surface's impulses were not reported");
    println!(
        "without the limit: {} steps, {} retried, dt ≥ {smallest:.1e} s; with it: {} steps, {} retried, dt ≥ {smallest_held:.1e} s",
        free.accepted, free.rejected, held.accepted, held.rejected
    );
}

#[test]
fn a_landing_the_warm_start_foresees_settles_in_one_round() {
    // The resting ring lifted 5 mm and sinking at 0.2 m/s, stepped at 1 ms:
    // the step in which node 0 lands is one its last acceleration continued
    // foresees, so its first round already holds the node in contact
    // (DESIGN §3's rules would otherwise add it in a second round). Landing
    // straight down it sticks; thrown sideways at 1 m/s, faster than
    // μs = 0.5 of the 0.2 m/s landing can stop, it slides from the start.
    for (sideways, sticks) in [(0.0, true), (1.0, false)] {
        let mut sim = ring_on_slope(0.0, 0.5, 32, 10.0, 1.0);
        let lifted = RodState::at_rest(&sim.rod)
            .with_rigid_velocity(&sim.rod, Vec2::new(sideways, -0.2), 0.0)
            .unwrap();
        sim.state = lifted;
        for p in sim.state.positions.iter_mut() {
            p.y += 5e-3;
        }
        let landing = (0..100)
            .map(|_| sim.step(1e-3).unwrap())
            .find(|report| report.contact_nodes > 0)
            .expect("never landed");
        let node = (0..32).find(|&i| sim.state.contacts[i] != Contact::Free).unwrap();
        let expected = if sticks {
            Contact::Sticking(0)
        } else {
            Contact::Sliding(0)
        };
        assert_eq!(sim.state.contacts[node], expected, "thrown at {sideways} m/s");
        assert_eq!(
            landing.rounds, 1,
            "thrown at {sideways} m/s, the landing took {} rounds",
            landing.rounds
        );
    }
}

// ---- Self contact (DESIGN §11, issue 15) ----
