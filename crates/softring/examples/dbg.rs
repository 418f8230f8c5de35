use softring::*;
fn main() {
    for theta in [1.0, 0.5] {
        let rod = Rod::circle(Vec2::new(0.0, 1.0), 0.15, 32, Material::SEED).unwrap()
            .with_pressure(Pressure::IdealGas(10.0)).unwrap().with_damping(Damping::CenterOfMass(5.0)).unwrap();
        let mut state = RodState::at_rest(&rod).with_rigid_velocity(&rod, Vec2::new(-2.5, 7.5), 6.0).unwrap();
        for x in &mut state.positions { x.x *= 1.08; x.y = 1.0 + (x.y - 1.0) * 0.93; }
        let s = SolverSettings { theta, newton_max_iter: 12, ..Default::default() };
        let mut sim = Simulation::new(rod, state, Environment::default(), s).unwrap();
        for k in 0..5 {
            let r = sim.step(5e-3);
            println!("θ={theta} step {k}: {:?} hist {:?}", r.map(|r| r.iterations), sim.workspace().residual_history());
        }
    }
}
