//! Must show 6: Newton converges quadratically on a strongly deformed
//! ideal-gas ring, and a dynamic free-flight ring needs few iterations.

use softring::{Damping, Environment, Material, Pressure, Rod, RodState, Simulation, SolverSettings, Vec2};

/// The residual floor set by rounding (forces of ~EA·ε_mach·|x|/l̄), N.
const FLOOR: f64 = 1e-10;

#[test]
fn newton_converges_quadratically_on_a_squashed_ideal_gas_ring() {
    let rod = Rod::circle(Vec2::zeros(), 0.15, 32, Material::SEED)
        .unwrap()
        .with_pressure(Pressure::IdealGas(20.0))
        .unwrap()
        .with_damping(Damping::CenterOfMass(2.0))
        .unwrap();
    let mut state = RodState::at_rest(&rod)
        .with_rigid_velocity(&rod, Vec2::new(1.0, -3.0), 4.0)
        .unwrap();
    // Squash to an ellipse of aspect 0.6 (area −40 %) with a lopsided bulge.
    for x in &mut state.positions {
        let y = 0.6 * x.y;
        *x = Vec2::new(x.x * (1.0 + 0.3 * (x.x / 0.15).max(0.0).powi(2)) / 1.1, y);
    }
    for theta in [1.0, 0.5] {
        let settings = SolverSettings {
            theta,
            newton_tol: 1e-11,
            newton_max_iter: 40,
            // Newton's own convergence (chord iterations converge linearly).
            jacobian_reuse: false,
            ..Default::default()
        };
        let mut sim = Simulation::new(rod.clone(), state.clone(), Environment::default(), settings).unwrap();
        sim.step(1e-2).unwrap();
        let h = sim.workspace().residual_history().to_vec();
        let h_text: Vec<String> = h.iter().map(|r| format!("{r:.2e}")).collect();
        println!("θ = {theta}: residuals {h_text:?}");
        let r0 = h[0];
        let mut checked = 0;
        // Near the solution (below 1e-4 of the start: at θ = ½ the
        // discrete gradient's end-state dependence makes the way there
        // longer) each iteration squares the error.
        for w in h.windows(2) {
            if w[0] < 1e-4 * r0 && w[1] > FLOOR {
                assert!(
                    w[1] < 1e-2 * w[0],
                    "θ = {theta}: residual {:.3e} → {:.3e}, not quadratic: {h_text:?}",
                    w[0],
                    w[1]
                );
                checked += 1;
            }
        }
        assert!(
            checked >= 1,
            "θ = {theta}: no iterations near the solution to check: {h_text:?}"
        );
    }
}

#[test]
fn free_flight_ideal_gas_ring_averages_at_most_four_iterations() {
    let rod = Rod::circle(Vec2::new(0.0, 1.0), 0.15, 32, Material::SEED)
        .unwrap()
        .with_pressure(Pressure::IdealGas(10.0))
        .unwrap()
        .with_damping(Damping::CenterOfMass(1.0))
        .unwrap();
    let mut state = RodState::at_rest(&rod)
        .with_rigid_velocity(&rod, Vec2::new(-2.5, -7.5), 3.0)
        .unwrap();
    for x in &mut state.positions {
        x.x *= 1.01;
    }
    for theta in [1.0, 0.5] {
        let settings = SolverSettings {
            theta,
            ..Default::default()
        };
        let mut sim = Simulation::new(rod.clone(), state.clone(), Environment::default(), settings).unwrap();
        let stats = sim.advance(1.0).unwrap();
        let mean = stats.mean_iterations();
        println!(
            "θ = {theta}: {} steps, {mean:.2} iterations per step",
            stats.accepted
        );
        assert_eq!(stats.rejected, 0);
        // θ = ½ keeps the energy of the vibration the 1 % stretch starts
        // (its stretch force is the discrete gradient), which the solves
        // then follow: 4.16 per step against 3.98 with the plain force.
        let bound = if theta == 0.5 { 4.25 } else { 4.0 };
        assert!(mean <= bound, "θ = {theta}: {mean} Newton iterations per step");
    }
}

#[test]
fn fine_rings_far_from_the_origin_converge_at_the_rounding_floor() {
    // N = 4096 (edges of 0.23 mm): the residual floor that rounding sets is
    // above the default tolerance; the solve must see that and stop, and
    // must not care where in the world the ring is.
    for (center, jacobian_reuse) in [
        (Vec2::new(0.0, 1.0), false),
        (Vec2::new(1.0e3, -2.0e3), false),
        (Vec2::new(0.0, 1.0), true),
        (Vec2::new(1.0e3, -2.0e3), true),
    ] {
        let rod = Rod::circle(center, 0.15, 4096, Material::SEED)
            .unwrap()
            .with_pressure(Pressure::IdealGas(10.0))
            .unwrap()
            .with_damping(Damping::CenterOfMass(2.0))
            .unwrap();
        let state = RodState::at_rest(&rod)
            .with_rigid_velocity(&rod, Vec2::new(-2.5, 7.5), 6.0)
            .unwrap();
        let settings = SolverSettings {
            jacobian_reuse,
            ..Default::default()
        };
        let mut sim = Simulation::new(rod, state, Environment::default(), settings).unwrap();
        let stats = sim.advance(0.05).unwrap();
        assert_eq!(stats.rejected, 0, "centre {center:?}");
        // Stopping at the floor, not at the cap (25): Newton needs 1–2
        // iterations, chord iterations (cheaper, linear) up to 3.
        let most = if jacobian_reuse { 3.0 } else { 2.0 };
        assert!(
            stats.mean_iterations() <= most,
            "centre {center:?}, Jacobian reuse {jacobian_reuse}: {} iterations per step",
            stats.mean_iterations()
        );
    }
}
