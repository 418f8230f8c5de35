//! Helpers shared by the physics tests.
#![allow(dead_code)]

use softring::{
    Damping, Environment, Gas, Material, Pressure, Rod, RodState, Simulation, SolverSettings, Surface, Vec2,
};
use std::f64::consts::PI;

/// Equilibrium circumradius of a regular N-gon ring under gas `gas`
/// (DESIGN §7.2): `EA(R/R̄ − 1) = p(R) R cos(π/N)`, solved by bisection.
pub fn hoop_radius(rod: &Rod, gas: Gas, rest_radius: f64) -> f64 {
    let n = rod.nodes() as f64;
    let ea = rod.stretch_stiffness();
    let c = (PI / n).cos();
    let f = |r: f64| ea * (r / rest_radius - 1.0) - gas.pressure_at(ngon_area(n, r)) * r * c;
    let (mut lo, mut hi) = (0.5 * rest_radius, 10.0 * rest_radius);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if f(mid) > 0.0 { hi = mid } else { lo = mid }
    }
    0.5 * (lo + hi)
}

/// Area of a regular N-gon of circumradius r.
pub fn ngon_area(n: f64, r: f64) -> f64 {
    0.5 * n * r * r * (2.0 * PI / n).sin()
}

/// Steps `sim` with fixed `dt` for `duration` and returns the angular
/// frequency of `signal` (rad/s) from its mean-crossings, linearly
/// interpolated, over whole half-periods.
pub fn measure_frequency(
    sim: &mut Simulation,
    dt: f64,
    duration: f64,
    signal: impl Fn(&Simulation) -> f64,
) -> f64 {
    let steps = (duration / dt).round() as usize;
    let mut samples = Vec::with_capacity(steps + 1);
    samples.push(signal(sim));
    for _ in 0..steps {
        sim.step(dt).expect("step");
        samples.push(signal(sim));
    }
    let mean = samples.iter().sum::<f64>() / samples.len() as f64;
    let mut crossings = Vec::new();
    for k in 1..samples.len() {
        let (a, b) = (samples[k - 1] - mean, samples[k] - mean);
        if a == 0.0 || a * b < 0.0 {
            crossings.push(dt * ((k - 1) as f64 + a / (a - b)));
        }
    }
    assert!(crossings.len() >= 5, "too few crossings: {}", crossings.len());
    let half_periods = (crossings.len() - 1) as f64;
    let period = 2.0 * (crossings[crossings.len() - 1] - crossings[0]) / half_periods;
    2.0 * PI / period
}

/// A seed ring (R = 0.15 m, N = 32) squashed into an ellipse so that the
/// internal forces work hard, thrown and spinning.
pub fn thrown_ring(pressure: Pressure, damping: Damping) -> (Rod, RodState) {
    let rod = Rod::circle(Vec2::new(0.0, 1.0), 0.15, 32, Material::SEED)
        .unwrap()
        .with_pressure(pressure)
        .unwrap()
        .with_damping(damping)
        .unwrap();
    let mut state = RodState::at_rest(&rod)
        .with_rigid_velocity(&rod, Vec2::new(-2.5, 7.5), 6.0)
        .unwrap();
    for x in &mut state.positions {
        x.x *= 1.02;
        x.y = 1.0 + (x.y - 1.0) * 0.98;
    }
    (rod, state)
}

/// The self-contact case (issue 15, must show 6): a deflated, soft ring
/// (no gas, E = 1e6 Pa, 48 nodes, R = 0.15 m) at rest 1 cm above ground
/// with μ = 0.8, left to fold flat under its own weight.
pub fn deflated_ring(settings: SolverSettings) -> Simulation {
    let (radius, nodes) = (0.15, 48);
    let material = Material {
        youngs_modulus: 1e6,
        ..Material::SEED
    };
    let rod = Rod::circle(Vec2::new(0.0, radius + 0.01), radius, nodes, material)
        .unwrap()
        .with_damping(Damping::Deformation(8.0))
        .unwrap();
    let ground = Surface::ground(Vec2::zeros(), 0.0, 0.8, 0.8).unwrap();
    let state = RodState::at_rest(&rod);
    Simulation::new(rod, state, Environment::with_surfaces(vec![ground]), settings).unwrap()
}

/// The smallest centre-line distance from a node of either closed outline
/// to an edge of the other, and whether an edge of one crosses an edge of the other:
/// brute force, independent of the solver's sweep (between two polylines
/// that do not cross, the closest points include a node).
pub fn ring_clearance(x: &[Vec2], y: &[Vec2]) -> (f64, bool) {
    let point_segment = |p: Vec2, a: Vec2, b: Vec2| {
        let e = b - a;
        let t = ((p - a).dot(&e) / e.norm_squared()).clamp(0.0, 1.0);
        (p - a - t * e).norm()
    };
    let orient = |a: Vec2, b: Vec2, c: Vec2| (b - a).perp(&(c - a));
    let straddles = |p, q, r, s| orient(p, q, r) * orient(p, q, s) < 0.0;
    let (mut closest, mut crossed) = (f64::INFINITY, false);
    for (u, w) in [(x, y), (y, x)] {
        for e in 0..w.len() {
            let (a, b) = (w[e], w[(e + 1) % w.len()]);
            for &p in u {
                closest = closest.min(point_segment(p, a, b));
            }
            for f in 0..u.len() {
                let (c, d) = (u[f], u[(f + 1) % u.len()]);
                crossed |= straddles(a, b, c, d) && straddles(c, d, a, b);
            }
        }
    }
    (closest, crossed)
}
