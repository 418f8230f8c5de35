//! A tour of the solver that prints what it computes: an ideal-gas ring
//! thrown and spinning in free flight, a soft ring inflated to its hoop
//! equilibrium, a cantilever bent into the elastica, and the seed's
//! bouncing scene loaded from its scene file.
//!
//! `cargo run --release -p softring --example demo`

use softring::{Damping, Environment, Material, Pressure, Rod, RodState, Simulation, SolverSettings, Vec2};
use std::time::Instant;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    flight()?;
    inflation()?;
    cantilever()?;
    bouncing()?;
    Ok(())
}

/// The seed's ring (R = 0.15 m, 32 nodes, E = 10 MPa, ideal gas 10 N/m),
/// thrown up and spinning, squashed 2 % so that it wobbles.
fn flight() -> Result<(), Box<dyn std::error::Error>> {
    println!("== Free flight: ideal-gas ring thrown at (1, 4) m/s, spinning at 8 rad/s, midpoint rule");
    let rod = Rod::circle(Vec2::new(0.0, 1.0), 0.15, 32, Material::SEED)?
        .with_pressure(Pressure::IdealGas(10.0))?
        .with_damping(Damping::Deformation(2.0))?;
    let mut state = RodState::at_rest(&rod).with_rigid_velocity(&rod, Vec2::new(1.0, 4.0), 8.0)?;
    for x in &mut state.positions {
        x.y = 1.0 + 0.98 * (x.y - 1.0);
    }
    let settings = SolverSettings {
        theta: 0.5,
        ..SolverSettings::default()
    };
    let mut sim = Simulation::new(rod, state, Environment::default(), settings)?;
    let a0 = sim.rod.rest_area();
    let l0 = sim.state.angular_momentum(&sim.rod) - spin_free_part(&sim);
    println!(
        "{:>6} {:>9} {:>9} {:>8} {:>9} {:>12} {:>6}",
        "t (s)", "x_cm (m)", "y_cm (m)", "A/A0", "p (N/m)", "L_cm (mJ·s)", "iters"
    );
    let wall = Instant::now();
    let mut total = softring::AdvanceStats::default();
    for k in 0..=8 {
        if k > 0 {
            let stats = sim.advance(0.1)?;
            total.merge(&stats);
        }
        let c = sim.center_of_mass();
        let l_cm = sim.state.angular_momentum(&sim.rod) - spin_free_part(&sim);
        println!(
            "{:>6.2} {:>9.4} {:>9.4} {:>8.5} {:>9.4} {:>12.6} {:>6.2}",
            sim.state.time,
            c.x,
            c.y,
            sim.state.area() / a0,
            sim.state.pressure(),
            1e3 * l_cm,
            total.mean_iterations()
        );
    }
    println!(
        "angular momentum about the centre of mass kept to {:.1e} (relative); {} steps in {:.1} ms\n",
        ((spin_l(&sim) - l0) / l0).abs(),
        total.accepted,
        1e3 * wall.elapsed().as_secs_f64()
    );
    Ok(())
}

/// `M x_cm × v_cm`: the part of L that the centre of mass's flight carries.
fn spin_free_part(sim: &Simulation) -> f64 {
    let c = sim.center_of_mass();
    let v = sim.state.center_of_mass_velocity(&sim.rod);
    sim.rod.total_mass() * softring::math::cross(c, v)
}

fn spin_l(sim: &Simulation) -> f64 {
    sim.state.angular_momentum(&sim.rod) - spin_free_part(sim)
}

/// A soft ring inflated by constant pressure settles at the hoop balance
/// EA(R/R̄ − 1) = pR cos(π/N).
fn inflation() -> Result<(), Box<dyn std::error::Error>> {
    println!("== Inflation: soft ring (E = 2 MPa), constant p = 20 N/m, no gravity");
    let material = Material {
        youngs_modulus: 2e6,
        ..Material::SEED
    };
    let (r0, n, p) = (0.15, 48usize, 20.0);
    let rod = Rod::circle(Vec2::zeros(), r0, n, material)?
        .with_pressure(Pressure::Constant(p))?
        .with_damping(Damping::Deformation(40.0))?;
    let ea = rod.stretch_stiffness();
    let expected = ea / (ea / r0 - p * (std::f64::consts::PI / n as f64).cos());
    let mut sim = Simulation::new(
        rod,
        RodState::at_rest(&Rod::circle(Vec2::zeros(), r0, n, material)?),
        Environment::zero_gravity(),
        SolverSettings::default(),
    )?;
    sim.state.gas = softring::Gas::Constant { pressure: p };
    sim.advance(3.0)?;
    let radius = sim.state.positions.iter().map(|x| x.norm()).sum::<f64>() / n as f64;
    println!(
        "radius {radius:.6} m, hoop balance {expected:.6} m, rest {r0} m (strain {:.2} %)\n",
        100.0 * (radius / r0 - 1.0)
    );
    Ok(())
}

/// A 1 m cantilever, clamped at its root, under a tip load PL²/EI = 5
/// ramped in over 5 s, swinging down and settling under light damping.
fn cantilever() -> Result<(), Box<dyn std::error::Error>> {
    println!("== Cantilever: L = 1 m, clamped root, tip load PL²/EI = 5 (the elastica gives δ/L = 0.7138)");
    let segments = 100;
    let l = 1.0 / (segments as f64 - 0.5);
    let points: Vec<Vec2> = (0..=segments)
        .map(|k| Vec2::new(-0.5 * l + k as f64 * l, 0.0))
        .collect();
    let rod = Rod::open(&points, Material::SEED)?.with_damping(Damping::Absolute(1.0))?;
    let load = 5.0 * rod.bend_stiffness();
    let mut state = RodState::at_rest(&rod);
    state.clamp(0)?;
    state.clamp(1)?;
    let settings = SolverSettings {
        dt_max: 0.05,
        ..SolverSettings::default()
    };
    let mut sim = Simulation::new(rod, state, Environment::zero_gravity(), settings)?;
    println!("{:>6} {:>8}", "t (s)", "δ/L");
    for k in 1..=40 {
        sim.state.external_forces[segments] = Vec2::new(0.0, -load * (k as f64 / 10.0).min(1.0));
        sim.advance(0.5)?;
        if k % 5 == 0 {
            println!(
                "{:>6.1} {:>8.4}",
                sim.state.time, -sim.state.positions[segments].y
            );
        }
    }
    Ok(())
}

/// The seed's bouncing scene (`assets/scenes/bouncing.ron`): thrown down at
/// 7.9 m/s onto frictionless ground, squashing, bouncing and skidding away.
fn bouncing() -> Result<(), Box<dyn std::error::Error>> {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../assets/scenes/bouncing.ron");
    println!("\n== Bouncing: assets/scenes/bouncing.ron");
    let scene = softring::scene::Scene::load(path)?;
    let mut sim = scene.build()?.remove(0);
    let a0 = sim.rod.rest_area();
    println!(
        "{:>6} {:>9} {:>9} {:>8} {:>8} {:>12}",
        "t (s)", "x_cm (m)", "y_cm (m)", "A/A0", "contacts", "dt range (s)"
    );
    while sim.state.time < scene.duration - 1e-9 {
        let stats = sim.advance(0.125)?;
        let c = sim.center_of_mass();
        let touching = sim
            .state
            .contacts
            .iter()
            .filter(|c| **c != softring::Contact::Free)
            .count();
        println!(
            "{:>6.3} {:>9.4} {:>9.4} {:>8.4} {:>8} {:>5.0e}–{:.0e}",
            sim.state.time,
            c.x,
            c.y,
            sim.state.area() / a0,
            touching,
            stats.dt_smallest,
            stats.dt_largest
        );
    }
    Ok(())
}
