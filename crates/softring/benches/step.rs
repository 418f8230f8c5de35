//! Step benchmark: time per step and per Newton iteration for each linear
//! solver candidate and ring size, allocations per steady step, and memory
//! held per ring. Run with `cargo bench -p softring --bench step`; prints
//! Markdown tables for docs/PERFORMANCE.md. Medians over individually timed
//! steps (the machines are noisy).
//!
//! Scene: an ideal-gas ring (p0 = 10 N/m, seed material, R = 0.15 m) with
//! CenterOfMass damping, thrown and spinning in free flight, θ = 1,
//! fixed dt = 2 ms.

use softring::linalg::{AnySolver, BlockBand, LinearSolverKind, SparseSolver};
use softring::{Damping, Environment, Material, Pressure, Rod, RodState, Simulation, SolverSettings, Vec2};
use std::time::Instant;

#[path = "../tests/support/counting_alloc.rs"]
mod counting_alloc;

const SIZES: [usize; 5] = [32, 128, 512, 2048, 8192];
const DT: f64 = 2e-3;

fn simulation(nodes: usize, kind: LinearSolverKind) -> Simulation {
    let rod = Rod::circle(Vec2::new(0.0, 1.0), 0.15, nodes, Material::SEED)
        .unwrap()
        .with_pressure(Pressure::IdealGas(10.0))
        .unwrap()
        .with_damping(Damping::CenterOfMass(2.0))
        .unwrap();
    let state = RodState::at_rest(&rod)
        .with_rigid_velocity(&rod, Vec2::new(-2.5, 7.5), 6.0)
        .unwrap();
    let settings = SolverSettings {
        linear_solver: kind,
        ..Default::default()
    };
    Simulation::new(rod, state, Environment::default(), settings).unwrap()
}

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

struct Row {
    iteration_us: f64,
    step_us: f64,
    iterations: f64,
    factor_solve_us: f64,
    allocations_per_step: f64,
    bytes_per_node: f64,
}

fn measure(nodes: usize, kind: LinearSolverKind, samples: usize) -> Row {
    let mut sim = simulation(nodes, kind);
    for _ in 0..3.min(samples) {
        sim.step(DT).unwrap();
    }
    let mut times = Vec::with_capacity(samples);
    let mut iterations = 0;
    let allocs_before = counting_alloc::allocations();
    for _ in 0..samples {
        let t = Instant::now();
        let report = sim.step(DT).unwrap();
        times.push(t.elapsed().as_secs_f64() * 1e6);
        iterations += report.iterations;
    }
    let allocations = counting_alloc::allocations() - allocs_before;
    // One Newton iteration on its own: evaluate with Jacobian, assemble,
    // factor, Woodbury solve, update.
    let mut its = Vec::with_capacity(samples);
    for _ in 0..samples {
        let t = Instant::now();
        sim.newton_iteration(DT).unwrap();
        its.push(t.elapsed().as_secs_f64() * 1e6);
    }
    // Factor + one solve of a Newton matrix of this size alone.
    let mut band = BlockBand::new(nodes, true);
    for i in 0..nodes {
        for d in -2isize..=2 {
            let s = if d == 0 { 4.0 } else { -0.5 };
            band.add(i, d, softring::Mat2::new(s, 0.1, 0.1, s));
        }
    }
    let mut solver = AnySolver::new(kind, &band);
    let mut rhs = vec![1.0; 2 * nodes];
    let mut fs = Vec::with_capacity(samples);
    for _ in 0..samples {
        let t = Instant::now();
        solver.factor_symmetric(&band).unwrap();
        solver.solve_in_place(&mut rhs);
        fs.push(t.elapsed().as_secs_f64() * 1e6);
    }
    Row {
        iteration_us: median(&mut its),
        step_us: median(&mut times),
        iterations: iterations as f64 / samples as f64,
        factor_solve_us: median(&mut fs),
        allocations_per_step: allocations as f64 / samples as f64,
        bytes_per_node: sim.heap_bytes() as f64 / nodes as f64,
    }
}

fn main() {
    // `cargo test --benches` runs this binary with --bench absent: keep it quick.
    let quick = !std::env::args().any(|a| a == "--bench");
    println!(
        "| solver | N | step (µs, median) | Newton its/step | per iteration (µs) | factor+solve (µs) | allocs/step | heap bytes/node |"
    );
    println!("|---|---:|---:|---:|---:|---:|---:|---:|");
    let mut banded = Vec::new();
    for kind in [
        LinearSolverKind::Banded,
        LinearSolverKind::BandedLu,
        LinearSolverKind::FaerSparse,
        LinearSolverKind::Dense,
    ] {
        for &nodes in &SIZES {
            if kind == LinearSolverKind::Dense && nodes > 512 {
                println!("| {kind:?} | {nodes} | not run: O(N³), extrapolated from N = 512 | | | | | |");
                continue;
            }
            let samples = if quick {
                2
            } else {
                match (kind, nodes) {
                    (LinearSolverKind::Dense, n) if n >= 512 => 5,
                    (LinearSolverKind::Dense, _) => 50,
                    (_, n) if n >= 2048 => 40,
                    _ => 300,
                }
            };
            let r = measure(nodes, kind, samples);
            if kind == LinearSolverKind::Banded {
                banded.push((nodes, r.step_us, r.iteration_us));
            }
            println!(
                "| {kind:?} | {nodes} | {:.1} | {:.2} | {:.1} | {:.1} | {:.2} | {:.0} |",
                r.step_us,
                r.iterations,
                r.iteration_us,
                r.factor_solve_us,
                r.allocations_per_step,
                r.bytes_per_node
            );
        }
    }
    let t = |n: usize| banded.iter().find(|(m, ..)| *m == n).copied().unwrap();
    let (big, small) = (t(8192), t(512));
    println!(
        "\nBanded growth t(8192)/t(512): per Newton iteration {:.1}, per step {:.1} (linear cost: 16)",
        big.2 / small.2,
        big.1 / small.1
    );
}
