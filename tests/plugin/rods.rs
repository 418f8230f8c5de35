//! Open rods as entities: `SoftRod`, clamps, `NodePins`, rods in scenes.

use super::{HZ, Log, app, run_ticks};
use bevy::prelude::*;
use bevy_softring::prelude::*;
use softring::Vec2 as SVec2;

/// The anchor a rope hangs from, moved by `carry` at this velocity.
#[derive(Resource, Default)]
struct Carry(Option<Entity>, Vec2);

fn carry(carry: Res<Carry>, mut poses: Query<&mut Transform>) {
    if let Some(anchor) = carry.0
        && let Ok(mut t) = poses.get_mut(anchor)
    {
        t.translation += (carry.1 / HZ as f32).extend(0.0);
    }
}

/// A 20-node rod of the seed's material clamped at one end by two nodes
/// pinned to a still entity hangs as a cantilever under its own weight,
/// `δ = qL⁴/(8EI)` (DESIGN §7, Euler–Bernoulli for δ/L ≈ 5 %; within 1 %, 0.3 % seen); the entity
/// moving carries the pinned nodes exactly and the rod with them.
#[test]
fn a_rod_pinned_to_an_entity_hangs_as_a_cantilever_and_follows_it() {
    const L: f64 = 0.1;
    const NODES: usize = 20;
    let mut app = app();
    app.init_resource::<Carry>()
        .add_systems(FixedUpdate, carry.in_set(SoftRingSystems::First));
    let anchor = app.world_mut().spawn(Transform::from_xyz(0.0, 1.0, 0.0)).id();
    // Nodes 0 and 1 at s = ∓l/2 centre the clamped edge on the root, so
    // that the beam runs from s = 0 to the tip at s = L (as the solver's
    // cantilever test).
    let l = L / (NODES as f64 - 1.5);
    let rod = SoftRod {
        points: (0..NODES)
            .map(|k| DVec2::new(-0.5 * l + k as f64 * l, 0.0))
            .collect(),
        clamped: Vec::new(),
    };
    let rope = app
        .world_mut()
        .spawn((
            rod,
            RingDamping(Damping::Absolute(20.0)),
            Transform::from_xyz(0.0, 1.0, 0.0),
            NodePins(vec![(0, anchor), (1, anchor)]),
        ))
        .id();
    run_ticks(&mut app, 3 * HZ as usize);
    let sim = app.world().get::<RingBody>(rope).unwrap().simulation().unwrap();
    let speed = sim.state.velocities.iter().map(|v| v.norm()).fold(0.0, f64::max);
    assert!(speed < 1e-6, "not at rest: {speed:e} m/s");
    let m = softring::Material::SEED;
    let q = m.linear_density() * 9.81;
    let expected = q * L.powi(4) / (8.0 * m.bend_stiffness());
    let drop = 1.0 - sim.state.positions[NODES - 1].y;
    let err = (drop - expected).abs() / expected;
    println!("tip drop {drop:e} m, qL⁴/(8EI) = {expected:e} m, error {err:.4}");
    assert!(
        err < 0.01,
        "tip drop {drop:e} m, qL⁴/(8EI) = {expected:e} m (error {err:.3})"
    );
    let pinned = [sim.state.positions[0], sim.state.positions[1]];
    // Carried at 0.5 m/s for one second.
    app.world_mut().resource_mut::<Carry>().0 = Some(anchor);
    app.world_mut().resource_mut::<Carry>().1 = Vec2::new(0.5, 0.0);
    run_ticks(&mut app, HZ as usize);
    let moved = app.world().get::<Transform>(anchor).unwrap().translation.x as f64;
    assert!((moved - 0.5).abs() < 1e-5, "anchor at {moved}");
    let sim = app.world().get::<RingBody>(rope).unwrap().simulation().unwrap();
    for (k, before) in pinned.iter().enumerate() {
        let off = sim.state.positions[k] - before - SVec2::new(moved, 0.0);
        assert!(off.norm() < 1e-9, "pinned node {k} off by {:e} m", off.norm());
    }
    let tip = sim.state.positions[NODES - 1].x - (L - 0.5 * l);
    println!("carried {moved} m: the tip moved {tip} m");
    assert!(
        (tip - moved).abs() < 0.01,
        "the tip follows: {tip} against {moved}"
    );
    // Unpinned, it falls.
    app.world_mut().entity_mut(rope).remove::<NodePins>();
    app.world_mut().resource_mut::<Carry>().0 = None;
    run_ticks(&mut app, 16);
    let sim = app.world().get::<RingBody>(rope).unwrap().simulation().unwrap();
    assert!(sim.center_of_mass().y < 0.9, "free rods fall");
    assert!(app.world().resource::<Log>().0.is_empty());
}

#[test]
fn a_scene_with_rods_spawns_them_and_they_step_as_in_the_solver() {
    let scene = softring::scene::Scene::from_ron(
        "Scene(duration: 1.0,
           surfaces: [HalfPlane(point: (0.0, 0.0), normal: (0.0, 1.0), static_friction: 0.5, dynamic_friction: 0.5)],
           rings: [Ring(center: (1.0, 0.5), radius: 0.15, nodes: 32, pressure: 10.0)],
           rods: [OpenRod(points: [(0.0, 0.5), (0.05, 0.5), (0.1, 0.5), (0.15, 0.5), (0.2, 0.5)],
                          clamped: [0, 1], loads: [(4, (0.0, -0.01))], damping: Absolute(5.0))])",
        "rods.ron",
    )
    .unwrap();
    let mut app = app();
    let mut commands = app.world_mut().commands();
    let bodies = bevy_softring::spawn_scene(&mut commands, &scene).unwrap();
    app.world_mut().flush();
    assert_eq!(bodies.len(), 2);
    assert!(app.world().get::<SoftRod>(bodies[1]).is_some());
    let mut sims = scene.build().unwrap();
    let mut worst: f64 = 0.0;
    for _ in 0..32 {
        run_ticks(&mut app, 1);
        for (sim, &e) in sims.iter_mut().zip(&bodies) {
            sim.advance(1.0 / HZ).unwrap();
            let ours = app.world().get::<RingBody>(e).unwrap().simulation().unwrap();
            for (a, b) in ours.state.positions.iter().zip(&sim.state.positions) {
                worst = worst.max((a - b).norm());
            }
        }
    }
    assert!(worst < 1e-9, "plugin and solver differ by {worst:e} m");
    let tip = sims[1].state.positions[4];
    assert!(tip.y < 0.5 - 1e-3, "the loaded tip bends down: {tip}");
}

/// A rod touches surfaces like a ring: dropped flat onto the ground it
/// lands (a contact message names it), rests on it and stays out of it.
#[test]
fn a_dropped_rod_lands_on_the_ground_and_rests_there() {
    let mut app = app();
    app.world_mut().spawn(SoftSurface::ground(0.0, 0.5));
    let rod = app
        .world_mut()
        .spawn((
            SoftRod::straight(DVec2::new(-0.2, 0.0), DVec2::new(0.2, 0.0), 12),
            RingDamping(Damping::Absolute(5.0)),
            Transform::from_xyz(0.0, 0.3, 0.0),
        ))
        .id();
    run_ticks(&mut app, 2 * HZ as usize);
    let sim = app.world().get::<RingBody>(rod).unwrap().simulation().unwrap();
    let lowest = sim
        .state
        .positions
        .iter()
        .map(|x| x.y)
        .fold(f64::INFINITY, f64::min);
    let highest = sim
        .state
        .positions
        .iter()
        .map(|x| x.y)
        .fold(f64::NEG_INFINITY, f64::max);
    assert!(lowest > -1e-9, "a node {lowest:e} m in the ground");
    assert!(highest < 1e-3, "lying on the ground: highest node at {highest} m");
    let speed = sim.state.velocities.iter().map(|v| v.norm()).fold(0.0, f64::max);
    assert!(speed < 1e-3, "at rest: {speed} m/s");
    let log = app.world().resource::<Log>();
    assert!(
        log.1.iter().any(|e| e.0 == rod && e.2),
        "a ContactStarted for the rod"
    );
    assert!(log.0.is_empty(), "{:?}", log.0);
}
