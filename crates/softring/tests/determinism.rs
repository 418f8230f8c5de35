//! Same inputs give bit-identical results (DESIGN §10): two simulations of
//! the seed's friction scene, and a workspace rebuilt mid-run.

use softring::scene::Scene;
use std::path::Path;

#[test]
fn same_inputs_give_bit_identical_trajectories() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/scenes/bouncing_friction.ron");
    let scene = Scene::load(path).unwrap();
    let mut a = scene.build().unwrap().remove(0);
    let mut b = scene.build().unwrap().remove(0);
    for _ in 0..40 {
        a.advance(0.025).unwrap();
        b.advance(0.025).unwrap();
        assert_eq!(a.state, b.state, "diverged at t = {}", a.state.time);
    }
    // A fresh simulation from a copied state continues identically (the
    // workspace holds no state that changes the answer).
    let mut c =
        softring::Simulation::new(a.rod.clone(), a.state.clone(), a.env.clone(), *a.settings()).unwrap();
    let dt = a.controller().dt;
    for _ in 0..50 {
        a.step(dt.min(2e-3)).unwrap();
        c.step(dt.min(2e-3)).unwrap();
    }
    assert_eq!(a.state, c.state);
}
