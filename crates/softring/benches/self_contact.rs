//! Self-contact benchmark: what the sweep costs a ring that never touches
//! itself (the seed's ring rolling at 1 m/s, self contact on and off, in
//! one run), and what a ring resting folded flat on itself costs per step
//! (a deflated, soft ring of 48 nodes, E = 1 MPa, its top layer on its
//! bottom one). Run with `cargo bench -p softring --bench self_contact`;
//! prints a Markdown table for docs/PERFORMANCE.md (medians of
//! individually timed steps, the two settings alternating).

mod common;
#[path = "../tests/common/mod.rs"]
mod physics;

use softring::{Simulation, SolverSettings, Surface, Vec2};
use std::time::Instant;

const DT: f64 = 2e-3;

fn settings(self_contact: bool) -> SolverSettings {
    SolverSettings {
        self_contact,
        ..Default::default()
    }
}

fn rolling(self_contact: bool) -> Simulation {
    let ground = Surface::ground(Vec2::zeros(), 0.0, 0.5, 0.5).unwrap();
    common::rolling_ring(vec![ground], settings(self_contact))
}

/// The deflated ring dropped and left to fold flat (3 s), then stepped:
/// with its layers' friction (the rod's default μ) and without.
fn folded() -> (Simulation, Simulation) {
    let mut sim = physics::deflated_ring(settings(true));
    sim.advance(3.0).unwrap();
    let rod = sim.rod.clone().with_friction(0.0).unwrap();
    let frictionless = Simulation::new(rod, sim.state.clone(), sim.env.clone(), settings(true)).unwrap();
    (sim, frictionless)
}

fn time_step(sim: &mut Simulation) -> (f64, usize, usize) {
    let t = Instant::now();
    let report = sim.step(DT).unwrap();
    (
        t.elapsed().as_secs_f64() * 1e6,
        report.iterations,
        report.self_contacts,
    )
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() {
    let quick = !std::env::args().any(|a| a == "--bench");
    let samples = if quick { 5 } else { 2000 };
    let (mut on, mut off) = (rolling(true), rolling(false));
    for _ in 0..20 {
        on.step(DT).unwrap();
        off.step(DT).unwrap();
    }
    let (mut t_on, mut t_off) = (Vec::new(), Vec::new());
    for _ in 0..samples {
        t_on.push(time_step(&mut on).0);
        t_off.push(time_step(&mut off).0);
    }
    let (m_on, m_off) = (median(t_on), median(t_off));
    let (mut flat, mut slippery) = folded();
    let (mut t_flat, mut t_slippery, mut iterations, mut pairs) = (Vec::new(), Vec::new(), [0, 0], 0);
    for _ in 0..samples {
        let (t, it, p) = time_step(&mut flat);
        t_flat.push(t);
        iterations[0] += it;
        pairs = pairs.max(p);
        let (t, it, _) = time_step(&mut slippery);
        t_slippery.push(t);
        iterations[1] += it;
    }
    println!("| case | step (µs, median) | vs off | Newton iterations per step | pairs in reach |");
    println!("|---|---:|---:|---:|---:|");
    println!("| rolling seed ring, self contact off | {m_off:.2} | 1.00 | | 0 |");
    println!(
        "| rolling seed ring, self contact on | {m_on:.2} | {:.3} | | 0 |",
        m_on / m_off
    );
    for (name, times, its) in [
        ("", t_flat, iterations[0]),
        (", its layers frictionless", t_slippery, iterations[1]),
    ] {
        println!(
            "| deflated ring folded flat, 48 nodes{name} | {:.2} | | {:.2} | {pairs} |",
            median(times),
            its as f64 / samples as f64
        );
    }
}
