//! What the solver benchmarks share: the seed's ring rolling on the ground.

use softring::{Environment, Material, Pressure, Rod, RodState, Simulation, SolverSettings, Surface, Vec2};
use std::f64::consts::PI;

/// The seed's ring radius, m.
pub const R: f64 = 0.15;

/// The seed's ring (32 nodes, ideal gas 10 N/m) resting on ground at y = 0
/// (a flat side down) and rolling at 1 m/s, among `surfaces`.
pub fn rolling_ring(surfaces: Vec<Surface>, settings: SolverSettings) -> Simulation {
    let nodes = 32;
    let center = Vec2::new(0.0, R * (PI / nodes as f64).cos());
    let points: Vec<Vec2> = (0..nodes)
        .map(|i| {
            let a = 2.0 * PI * (i as f64 + 0.5) / nodes as f64;
            center + R * Vec2::new(a.cos(), a.sin())
        })
        .collect();
    let rod = Rod::ring(&points, Material::SEED)
        .unwrap()
        .with_pressure(Pressure::IdealGas(10.0))
        .unwrap();
    let mut state = RodState::at_rest(&rod);
    for (u, x) in state.velocities.iter_mut().zip(&state.positions) {
        // Rolling at 1 m/s: v + ω × (x − c), ω = −v/R.
        let r = x - center;
        *u = Vec2::new(1.0, 0.0) + (-1.0 / R) * Vec2::new(-r.y, r.x);
    }
    Simulation::new(rod, state, Environment::with_surfaces(surfaces), settings).unwrap()
}
