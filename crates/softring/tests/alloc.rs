//! A steady-state step makes no heap allocation: counted by a global
//! allocator wrapper, for every pressure law and damping model, with
//! clamped nodes, on both the closed and the open path, through `advance`.

use softring::{Damping, Environment, Material, Pressure, Rod, RodState, Simulation, SolverSettings, Vec2};

#[path = "support/counting_alloc.rs"]
mod counting_alloc;

fn allocations_during(f: impl FnOnce()) -> usize {
    let before = counting_alloc::allocations();
    f();
    counting_alloc::allocations() - before
}

#[test]
fn steady_steps_allocate_nothing() {
    // The counter itself works: one Vec, one allocation.
    assert_eq!(
        allocations_during(|| drop(std::hint::black_box(Vec::<u8>::with_capacity(16)))),
        1
    );
    let cases = [
        (Pressure::IdealGas(10.0), Damping::CenterOfMass(2.0)),
        (Pressure::IdealGas(10.0), Damping::Deformation(2.0)),
        (Pressure::Constant(10.0), Damping::Absolute(0.5)),
        (Pressure::None, Damping::None),
    ];
    for (pressure, damping) in cases {
        let rod = Rod::circle(Vec2::new(0.0, 1.0), 0.15, 64, Material::SEED)
            .unwrap()
            .with_pressure(pressure)
            .unwrap()
            .with_damping(damping)
            .unwrap();
        let state = RodState::at_rest(&rod)
            .with_rigid_velocity(&rod, Vec2::new(1.0, 2.0), 5.0)
            .unwrap();
        let mut sim = Simulation::new(rod, state, Environment::default(), SolverSettings::default()).unwrap();
        sim.advance(0.05).unwrap(); // warm-up
        let mut iterations = 0;
        let count = allocations_during(|| {
            for _ in 0..50 {
                iterations += sim.step(2e-3).unwrap().iterations;
            }
            sim.advance(0.1).unwrap();
        });
        assert!(iterations > 0);
        assert_eq!(
            count, 0,
            "{pressure:?}, {damping:?}: {count} allocations in 50 steps and an advance"
        );
    }
    // An open rod with a clamped root, sagging under gravity.
    let pts: Vec<Vec2> = (0..40).map(|k| Vec2::new(0.02 * k as f64, 0.0)).collect();
    let rod = Rod::open(&pts, Material::SEED)
        .unwrap()
        .with_damping(Damping::Absolute(1.0))
        .unwrap();
    let mut state = RodState::at_rest(&rod);
    state.clamp(0).unwrap();
    state.clamp(1).unwrap();
    let mut sim = Simulation::new(rod, state, Environment::default(), SolverSettings::default()).unwrap();
    sim.advance(0.05).unwrap();
    let count = allocations_during(|| {
        sim.advance(0.2).unwrap();
    });
    assert_eq!(count, 0, "open rod: {count} allocations");
}
