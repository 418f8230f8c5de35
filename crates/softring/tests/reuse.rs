//! Chord iterations (`SolverSettings::jacobian_reuse`) and the impulse
//! prediction of the step: both save work without changing what a step
//! computes beyond the Newton tolerance.

use softring::{
    Contact, Damping, Environment, Material, Pressure, Rod, RodState, Simulation, SolverSettings, StepError,
    Surface, Vec2,
};

mod common;
use common::thrown_ring;

/// The thrown, squashed seed ring of the conservation tests through free
/// flight for 1 s.
fn flight(jacobian_reuse: bool) -> (Simulation, softring::AdvanceStats) {
    let (rod, state) = thrown_ring(Pressure::IdealGas(10.0), Damping::CenterOfMass(1.0));
    let settings = SolverSettings {
        jacobian_reuse,
        ..Default::default()
    };
    let mut sim = Simulation::new(rod, state, Environment::default(), settings).unwrap();
    let stats = sim.advance(1.0).unwrap();
    (sim, stats)
}

/// The seed ring (32 nodes) moving at `velocity` with its lowest node on
/// ground of friction 0.5 (sticking there if `stuck`), a 1 mN·s impulse
/// limit and dt_min = 10 µs; and that node's index.
fn on_lowest_node(pressure: Pressure, velocity: Vec2, stuck: bool) -> (Simulation, usize) {
    let rod = Rod::circle(Vec2::new(0.0, 0.15), 0.15, 32, Material::SEED)
        .unwrap()
        .with_pressure(pressure)
        .unwrap();
    let mut state = RodState::at_rest(&rod)
        .with_rigid_velocity(&rod, velocity, 0.0)
        .unwrap();
    let bottom = (0..32)
        .min_by(|&a, &b| state.positions[a].y.total_cmp(&state.positions[b].y))
        .unwrap();
    let lift = -state.positions[bottom].y;
    for x in &mut state.positions {
        x.y += lift;
    }
    if stuck {
        state.contacts[bottom] = Contact::Sticking(0);
    }
    let ground = Surface::ground(Vec2::zeros(), 0.0, 0.5, 0.5).unwrap();
    let settings = SolverSettings {
        dt_min: 1e-5,
        impulse_limit: Some(1e-3),
        ..Default::default()
    };
    let sim = Simulation::new(rod, state, Environment::with_surfaces(vec![ground]), settings).unwrap();
    (sim, bottom)
}

/// A step just rejected must have run no Newton solve and left the state
/// at `before`.
fn assert_rejected_unsolved(sim: &Simulation, before: &RodState) {
    assert!(
        sim.workspace().residual_history().is_empty(),
        "a Newton solve ran: {:?}",
        sim.workspace().residual_history()
    );
    assert_eq!(
        sim.state.positions, before.positions,
        "a rejected step changed the state"
    );
}

#[test]
fn chord_iterations_follow_newton_to_its_tolerance_with_fewer_factorizations() {
    let (newton, plain) = flight(false);
    let (chord, reused) = flight(true);
    assert_eq!(plain.accepted, reused.accepted);
    // Each step's solution may differ by the tolerance: a force residual of
    // tol · M g₀ per node moves a node by at most that × dt²/m per step, and
    // the difference of the velocities carries over, so after K steps by
    // K²/2 times it.
    let m = newton.rod.masses()[0];
    let force = 1e-7 * newton.rod.total_mass() * softring::settings::STANDARD_GRAVITY;
    let k = plain.accepted as f64;
    let bound = 0.5 * k * k * force * 5e-3 * 5e-3 / m;
    let worst = newton
        .state
        .positions
        .iter()
        .zip(&chord.state.positions)
        .map(|(a, b)| (a - b).norm())
        .fold(0.0, f64::max);
    println!(
        "{} steps: Newton {} factorisations, chord {} of {} iterations; node positions agree to {worst:.1e} m (bound {bound:.1e})",
        plain.accepted, plain.factorizations, reused.factorizations, reused.newton_iterations
    );
    assert!(
        worst < bound,
        "positions differ by {worst:e} m, more than {bound:e}"
    );
    assert_eq!(plain.factorizations, plain.newton_iterations);
    assert!(
        (reused.factorizations as f64) < 0.8 * plain.factorizations as f64,
        "chord iterations saved little: {} against {} factorisations",
        reused.factorizations,
        plain.factorizations
    );
    assert!(
        reused.mean_iterations() <= 4.0,
        "{} linear solves per step",
        reused.mean_iterations()
    );
}

#[test]
fn a_node_landing_faster_than_the_limit_allows_is_rejected_before_any_solve() {
    // Node 0 on the ground (sticking) while the ring falls at 5 m/s: it must
    // stop, an impulse of m·5 m/s, over the 1 mN·s limit at any dt.
    let (mut sim, bottom) = on_lowest_node(Pressure::Constant(10.0), Vec2::new(0.0, -5.0), true);
    let state = sim.state.clone();
    let m = sim.rod.masses()[bottom];
    assert!(m * 5.0 > 1e-3, "the test needs m·v = {} above the limit", m * 5.0);
    match sim.step(1e-3) {
        Err(StepError::ImpulseTooLarge { impulse, limit }) => {
            assert_eq!(limit, 1e-3);
            // m·v plus the weight and stretch forces over 1 ms at most.
            assert!(
                (impulse - m * 5.0).abs() < 0.05 * m * 5.0,
                "predicted {impulse:e} N·s, m·v = {:e}",
                m * 5.0
            );
        }
        other => panic!("expected a rejection, got {other:?}"),
    }
    assert_rejected_unsolved(&sim, &state);
    // At dt_min the step is taken, and the solve finds about the same impulse.
    let report = sim.step(1e-5).unwrap();
    assert!(
        (report.max_contact_impulse - m * 5.0).abs() < 0.05 * m * 5.0,
        "solved impulse {:e} N·s, m·v = {:e}",
        report.max_contact_impulse,
        m * 5.0
    );
}

#[test]
fn a_normal_force_growing_past_the_limit_is_rejected_before_the_solve() {
    // A ring settled on the ground, then a load on its lowest node growing
    // at 50 N/s: after 10 steps of 1 ms, a step sized so that the last
    // normal force alone would stay at 98 % of the limit takes more, as
    // the load grows on; the prediction carries the growth and rejects it
    // unsolved.
    let (mut sim, bottom) = on_lowest_node(Pressure::IdealGas(10.0), Vec2::zeros(), false);
    sim.advance(0.5).unwrap();
    let (rate, start) = (50.0, sim.state.time);
    let load = |t: f64| Vec2::new(0.0, -rate * (t - start));
    for _ in 0..10 {
        sim.state.external_forces[bottom] = load(sim.state.time + 1e-3);
        sim.step(1e-3).unwrap();
    }
    let lambda = sim.state.normal_forces[bottom];
    let dt = 0.98e-3 / lambda;
    sim.state.external_forces[bottom] = load(sim.state.time + dt);
    // What the step really takes, solved without a limit.
    let mut unlimited = Simulation::new(
        sim.rod.clone(),
        sim.state.clone(),
        sim.env.clone(),
        SolverSettings {
            impulse_limit: None,
            ..*sim.settings()
        },
    )
    .unwrap();
    let solved = unlimited.step(dt).unwrap().max_contact_impulse;
    assert!(solved > 1e-3, "the step takes only {solved:e} N·s");
    let before = sim.state.clone();
    match sim.step(dt) {
        Err(StepError::ImpulseTooLarge { impulse, .. }) => assert!(
            (impulse - solved).abs() < 0.01 * solved,
            "predicted {impulse:e} N·s, solved {solved:e} N·s"
        ),
        other => panic!("expected a rejection, got {other:?}"),
    }
    assert_rejected_unsolved(&sim, &before);
}
