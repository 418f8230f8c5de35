//! Must show 2 and 3: free flight follows the discrete ballistic recursion;
//! spin keeps angular momentum at θ = ½, and at a game's step its energy
//! and the spinning hoop's equilibrium; inflated rings reach the hoop
//! equilibrium of DESIGN §7.2; the ideal gas keeps p·A constant.

use softring::{
    Damping, Environment, Gas, LinearSolverKind, Material, Pressure, Rod, RodState, Simulation,
    SolverSettings, Vec2,
};
use std::f64::consts::PI;

mod common;
use common::thrown_ring;

fn settings(theta: f64) -> SolverSettings {
    SolverSettings {
        theta,
        ..SolverSettings::default()
    }
}

#[test]
fn free_flight_center_of_mass_follows_the_discrete_ballistic_recursion() {
    for theta in [1.0, 0.5] {
        let (rod, state) = thrown_ring(Pressure::IdealGas(10.0), Damping::CenterOfMass(5.0));
        let env = Environment::default();
        let mut sim = Simulation::new(rod, state, env.clone(), settings(theta)).unwrap();
        let (mut x, mut v) = (sim.center_of_mass(), sim.state.center_of_mass_velocity(&sim.rod));
        let dt = 5e-3;
        let mut worst: f64 = 0.0;
        for _ in 0..200 {
            let report = sim.step(dt).unwrap();
            // The report's centre of mass and area are the state's.
            let c = sim.center_of_mass();
            assert!(
                (report.center_of_mass - c).norm() <= 1e-15 * c.norm(),
                "{report:?}"
            );
            assert_eq!(report.area, sim.state.area());
            let v_new = v + env.gravity * dt;
            x += dt * ((1.0 - theta) * v + theta * v_new);
            v = v_new;
            worst = worst.max((sim.center_of_mass() - x).norm());
        }
        assert!(
            worst < 1e-9,
            "θ = {theta}: centre of mass off the recursion by {worst:e} m"
        );
        // The shape did work: the ring is not a rigid body here.
        let area_ratio = sim.state.area() / sim.rod.rest_area();
        assert!((area_ratio - 1.0).abs() > 1e-4, "area ratio {area_ratio}");
    }
}

const SPIN_STEPS: usize = 400;
const SPIN_DT: f64 = 5e-3;
const SPIN_TOL: f64 = 1e-10;

fn spin_loss(theta: f64, damping: Damping) -> f64 {
    spin_loss_with(theta, damping, false)
}

/// Relative angular momentum drift of a ring spinning at 20 rad/s without
/// gravity over 400 steps of 5 ms. Without Jacobian reuse every solve ends
/// on a Newton iteration, whose quadratic convergence lands far below the
/// tolerance; with it, the last (chord) iteration lands just below it.
fn spin_loss_with(theta: f64, damping: Damping, jacobian_reuse: bool) -> f64 {
    let rod = Rod::circle(Vec2::zeros(), 0.15, 32, Material::SEED)
        .unwrap()
        .with_pressure(Pressure::IdealGas(10.0))
        .unwrap()
        .with_damping(damping)
        .unwrap();
    let state = RodState::at_rest(&rod)
        .with_rigid_velocity(&rod, Vec2::zeros(), 20.0)
        .unwrap();
    let s = SolverSettings {
        newton_tol: SPIN_TOL,
        jacobian_reuse,
        ..settings(theta)
    };
    let mut sim = Simulation::new(rod, state, Environment::zero_gravity(), s).unwrap();
    let l0 = sim.state.angular_momentum(&sim.rod);
    let mut worst: f64 = 0.0;
    for _ in 0..SPIN_STEPS {
        sim.step(SPIN_DT).unwrap();
        worst = worst.max(((sim.state.angular_momentum(&sim.rod) - l0) / l0).abs());
    }
    worst
}

#[test]
fn spinning_ring_keeps_angular_momentum_at_midpoint() {
    let free = spin_loss(0.5, Damping::None);
    let deform = spin_loss(0.5, Damping::Deformation(10.0));
    assert!(free < 1e-9, "θ = ½, no damping: relative L drift {free:e}");
    // With chord iterations the drift is bounded by the tolerance itself:
    // each step's force residual (≤ tol · M g₀ per node) changes L by at
    // most N · R · tol · M g₀ · dt.
    let chord = spin_loss_with(0.5, Damping::None, true);
    let rod = Rod::circle(Vec2::zeros(), 0.15, 32, Material::SEED).unwrap();
    let l0 = rod.total_mass() * 0.15 * 0.15 * 20.0;
    let bound = SPIN_STEPS as f64
        * 32.0
        * 0.15
        * SPIN_TOL
        * rod.total_mass()
        * softring::settings::STANDARD_GRAVITY
        * SPIN_DT
        / l0;
    assert!(
        chord < bound,
        "θ = ½, chord iterations: relative L drift {chord:e} above the tolerance's bound {bound:e}"
    );
    assert!(
        deform < 1e-9,
        "θ = ½, Deformation damping: relative L drift {deform:e}"
    );
    // Backward Euler bleeds spin: record how much (printed with --nocapture).
    let euler = spin_loss(1.0, Damping::None);
    let com = spin_loss(0.5, Damping::CenterOfMass(10.0));
    println!("relative angular momentum loss over 2 s: θ=1 {euler:.3e}, θ=½ CM damping {com:.3e}");
    assert!(
        euler > 1e3 * free.max(1e-12),
        "backward Euler should lose spin, lost {euler:e}"
    );
    // CenterOfMass damping brakes rigid spin (the reason Deformation exists).
    assert!(
        com > 0.5,
        "CM damping γ = 10/s over 2 s should brake spin, lost {com}"
    );
}

/// Equilibrium circumradius of DESIGN §7.2, `EA(R/R̄ − 1) = p(R) R cos(π/N)`.
fn hoop_radius(rod: &Rod, gas: Gas, rest_radius: f64) -> f64 {
    let n = rod.nodes() as f64;
    let ea = rod.stretch_stiffness();
    let c = (PI / n).cos();
    let area = |r: f64| 0.5 * n * r * r * (2.0 * PI / n).sin();
    let f = |r: f64| ea * (r / rest_radius - 1.0) - gas.pressure_at(area(r)) * r * c;
    let (mut lo, mut hi) = (rest_radius, 10.0 * rest_radius);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if f(mid) > 0.0 { hi = mid } else { lo = mid }
    }
    0.5 * (lo + hi)
}

#[test]
fn inflated_ring_reaches_the_hoop_equilibrium_and_keeps_pa_constant() {
    // A soft ring (E = 0.2 MPa) so inflation strains it by several percent.
    let material = Material {
        youngs_modulus: 2e5,
        ..Material::SEED
    };
    let r0 = 0.15;
    for law in [Pressure::Constant(20.0), Pressure::IdealGas(20.0)] {
        let rod = Rod::circle(Vec2::zeros(), r0, 48, material)
            .unwrap()
            .with_pressure(law)
            .unwrap()
            .with_damping(Damping::Deformation(40.0))
            .unwrap();
        let state = RodState::at_rest(&rod);
        let gas = state.gas;
        let expected = hoop_radius(&rod, gas, r0);
        let pv = match gas {
            Gas::IdealGas { pv } => Some(pv),
            _ => None,
        };
        let s = SolverSettings {
            newton_tol: 1e-10,
            ..settings(1.0)
        };
        let mut sim = Simulation::new(rod, state, Environment::zero_gravity(), s).unwrap();
        for _ in 0..600 {
            let report = sim.step(5e-3).unwrap();
            if let Some(pv) = pv {
                let pa = report.pressure * sim.state.area();
                assert!(((pa - pv) / pv).abs() < 1e-9, "p·A = {pa}, p0·A0 = {pv}");
            }
        }
        let c = sim.center_of_mass();
        let radii: Vec<f64> = sim.state.positions.iter().map(|x| (x - c).norm()).collect();
        let mean = radii.iter().sum::<f64>() / radii.len() as f64;
        let err = (mean - expected).abs() / expected;
        let spread = radii.iter().map(|r| (r - mean).abs()).fold(0.0, f64::max) / mean;
        assert!(
            err < 1e-3,
            "{law:?}: R = {mean}, DESIGN §7.2 gives {expected} (error {err:e})"
        );
        assert!(spread < 1e-6, "{law:?}: not round, spread {spread:e}");
        assert!(
            expected / r0 - 1.0 > 0.02,
            "test must strain the ring: {}",
            expected / r0
        );
    }
}

#[test]
fn linear_solvers_agree_on_a_newton_step() {
    let mut results = Vec::new();
    for kind in [
        LinearSolverKind::Banded,
        LinearSolverKind::FaerSparse,
        LinearSolverKind::Dense,
    ] {
        let (rod, state) = thrown_ring(Pressure::IdealGas(10.0), Damping::Deformation(3.0));
        let s = SolverSettings {
            linear_solver: kind,
            newton_tol: 1e-10,
            ..settings(0.5)
        };
        let mut sim = Simulation::new(rod, state, Environment::default(), s).unwrap();
        for _ in 0..20 {
            sim.step(5e-3).unwrap();
        }
        results.push(sim.state.positions.clone());
    }
    for other in &results[1..] {
        let diff = results[0]
            .iter()
            .zip(other)
            .map(|(a, b)| (a - b).norm())
            .fold(0.0, f64::max);
        assert!(diff < 1e-12, "solvers disagree by {diff:e} m");
    }
}

/// θ = ½ with a game's step: a hoop spinning at 20 rad/s turns 0.33 rad
/// per step of 1/60 s. With the stretch force as the midpoint discrete
/// gradient, the energy is kept (the bend's angles and the lengths are
/// exact under rigid turning) and the hoop breathes about its spinning
/// equilibrium as the closed form says: an N-gon of node mass m turning at
/// ω needs the hoop tension `T = m ω² R / (2 sin(π/N)) = EA (R/R̄ − 1)`;
/// started at rest radius R̄ without radial speed, its radius swings
/// between R̄ and `2R − R̄`, at any step (energy conservation). (The plain
/// midpoint force sees each turning chord 1.4 % short: the same hoop swung
/// out 3 % and its Newton solves stalled.)
#[test]
fn midpoint_keeps_a_fast_spinning_hoop_at_its_equilibrium_and_its_energy() {
    use softring::terms::{bend, stretch};
    let (r0, nodes, omega, dt) = (0.15, 32, 20.0, 1.0 / 60.0);
    let rod = Rod::circle(Vec2::zeros(), r0, nodes, Material::SEED).unwrap();
    let state = RodState::at_rest(&rod)
        .with_rigid_velocity(&rod, Vec2::zeros(), omega)
        .unwrap();
    let tight = SolverSettings {
        newton_tol: SPIN_TOL,
        ..settings(0.5)
    };
    let mut sim = Simulation::new(rod, state, Environment::zero_gravity(), tight).unwrap();
    let energy = |sim: &Simulation| {
        let x = &sim.state.positions;
        sim.state.kinetic_energy(&sim.rod) + stretch::energy(&sim.rod, x) + bend::energy(&sim.rod, x).unwrap()
    };
    let (e0, l0) = (energy(&sim), sim.state.angular_momentum(&sim.rod));
    // The equilibrium radius: EA (R/R̄ − 1) = m ω² R / (2 sin(π/N)),
    // R̄ the rest circumradius.
    let m = sim.rod.masses()[0];
    let ea = sim.rod.stretch_stiffness();
    let c = m * omega * omega / (2.0 * (PI / nodes as f64).sin() * ea);
    let r_eq = r0 / (1.0 - c * r0);
    let (mut drift, mut smallest, mut largest): (f64, f64, f64) = (0.0, f64::INFINITY, 0.0);
    for _ in 0..120 {
        sim.step(dt).unwrap();
        drift = drift.max(((energy(&sim) - e0) / e0).abs());
        let radius = sim.state.positions.iter().map(|p| p.norm()).sum::<f64>() / nodes as f64;
        (smallest, largest) = (smallest.min(radius), largest.max(radius));
        let l = sim.state.angular_momentum(&sim.rod);
        assert!(((l - l0) / l0).abs() < 1e-9, "angular momentum {l} of {l0}");
    }
    println!(
        "energy drift {drift:e}; radius {smallest:.6}..{largest:.6}, swing to {:.6}",
        2.0 * r_eq - r0
    );
    assert!(drift < 1e-8, "relative energy drift {drift:e}");
    let swing = r_eq - r0;
    assert!(
        (smallest - r0).abs() < 0.01 * swing,
        "smallest radius {smallest}, rest {r0}"
    );
    assert!(
        (largest - (2.0 * r_eq - r0)).abs() < 0.01 * swing,
        "largest radius {largest}, the closed form's {}",
        2.0 * r_eq - r0
    );
}
