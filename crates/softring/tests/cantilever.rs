//! Must show 5: a cantilever with a clamped root under a tip load, small
//! (Euler–Bernoulli) and large (elastica) deflection, DESIGN §7.4.
//!
//! The root is clamped by fixing nodes 0 and 1, placed at s = ∓l/2 so that
//! the clamped edge is centred on the root s = 0: hinge 1's Voronoi cell
//! [0, l] then starts exactly at the root, and the beam runs to the tip node
//! at s = L. The static shape is reached by backward Euler with steps far
//! longer than the beam's first period (≈ 11 s): each step is then nearly a
//! static Newton solve, and the inertia left over dies out in a few steps.

use softring::{Environment, Material, Rod, RodState, Simulation, SolverSettings, Vec2};

const L: f64 = 1.0;
const SEGMENTS: usize = 120;

/// Tip drop δ/L under tip load `alpha · EI/L²`.
fn tip_drop(alpha: f64) -> f64 {
    let l = L / (SEGMENTS as f64 - 0.5);
    let points: Vec<Vec2> = (0..=SEGMENTS)
        .map(|k| Vec2::new(-0.5 * l + k as f64 * l, 0.0))
        .collect();
    let rod = Rod::open(&points, Material::SEED).unwrap();
    let load = alpha * rod.bend_stiffness() / (L * L);
    let mut state = RodState::at_rest(&rod);
    state.clamp(0).unwrap();
    state.clamp(1).unwrap();
    let settings = SolverSettings {
        dt_max: 200.0,
        dt_min: 1e-3,
        newton_tol: 1e-12,
        newton_max_iter: 60,
        theta: 1.0,
        ..Default::default()
    };
    let mut sim = Simulation::new(rod, state, Environment::zero_gravity(), settings).unwrap();
    // Ramp the load in over a few steps, then hold it until at rest.
    for ramp in 1..=40 {
        let f = load * (ramp as f64 / 20.0).min(1.0);
        sim.state.external_forces[SEGMENTS] = Vec2::new(0.0, -f);
        sim.advance(200.0).unwrap();
    }
    let speed = sim.state.velocities.iter().map(|v| v.norm()).fold(0.0, f64::max);
    assert!(speed < 1e-9, "cantilever not at rest: {speed:e} m/s");
    -sim.state.positions[SEGMENTS].y / L
}

#[test]
fn small_tip_load_matches_euler_bernoulli() {
    let alpha = 0.01;
    let expected = alpha / 3.0; // δ = PL³/(3EI)
    let drop = tip_drop(alpha);
    let err = (drop - expected).abs() / expected;
    println!("small load: δ/L = {drop:.6e}, PL³/(3EI L) = {expected:.6e}, error {err:.2e}");
    assert!(
        err < 0.01,
        "δ/L = {drop:e}, expected {expected:e} (error {err:.2e})"
    );
}

#[test]
fn large_tip_load_matches_the_elastica() {
    for (alpha, expected) in [(1.0, 0.3017), (5.0, 0.7138), (10.0, 0.8106)] {
        let drop = tip_drop(alpha);
        let err = (drop - expected).abs() / expected;
        println!("PL²/EI = {alpha}: δ/L = {drop:.4}, elastica {expected}, error {err:.2e}");
        assert!(
            err < 0.01,
            "PL²/EI = {alpha}: δ/L = {drop:.4}, elastica {expected} (error {err:.2e})"
        );
    }
}
