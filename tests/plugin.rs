//! Headless app tests: MinimalPlugins + SoftRingPlugin, time advanced by
//! hand at 64 Hz, no window, no GPU.

use bevy::prelude::*;
use bevy::time::TimeUpdateStrategy;
use bevy_softring::prelude::*;
use softring::Vec2 as SVec2;
use std::time::Duration;

#[cfg(feature = "avian")]
#[path = "plugin/avian.rs"]
mod avian;
#[path = "plugin/colliders.rs"]
mod colliders;
#[path = "plugin/components.rs"]
mod components;
#[path = "plugin/rods.rs"]
mod rods;

const HZ: f64 = 64.0;

#[derive(Resource, Default)]
struct Log(Vec<String>, Vec<(Entity, f64, bool)>);

fn record(
    mut log: ResMut<Log>,
    mut started: MessageReader<ContactStarted>,
    mut ended: MessageReader<ContactEnded>,
    mut invalid: MessageReader<RingInvalid>,
    mut failed: MessageReader<StepFailed>,
    mut recovered: MessageReader<RingRecovered>,
) {
    for m in started.read() {
        log.1.push((m.ring, m.impulse, true));
    }
    for m in ended.read() {
        log.1.push((m.ring, m.impulse, false));
    }
    for m in invalid.read() {
        log.0.push(format!("invalid {}: {}", m.ring, m.reason));
    }
    for m in failed.read() {
        log.0.push(format!("failed {}: {}", m.ring, m.reason));
    }
    for m in recovered.read() {
        log.0.push(format!("recovered {}: {}", m.ring, m.reason));
    }
}

fn app() -> App {
    let mut app = App::new();
    app.add_plugins((MinimalPlugins, SoftRingPlugin::default()))
        .insert_resource(Time::<Fixed>::from_hz(HZ))
        .insert_resource(TimeUpdateStrategy::ManualDuration(Duration::from_secs_f64(
            1.0 / HZ,
        )))
        .init_resource::<Log>()
        .add_systems(FixedUpdate, record.after(SoftRingSystems::Writeback));
    app
}

/// Runs until `ticks` fixed ticks have passed.
fn run_ticks(app: &mut App, ticks: usize) {
    let target = app.world().resource::<Time<Fixed>>().elapsed_secs_f64() + ticks as f64 / HZ;
    while app.world().resource::<Time<Fixed>>().elapsed_secs_f64() < target - 1e-9 {
        app.update();
    }
}

/// The seed's ring inflated to 10 N/m, centred at (x, y).
fn seed_ring_at(x: f32, y: f32) -> impl Bundle {
    (
        SoftRing::circle(0.15, 32),
        RingGas::ideal(10.0),
        Transform::from_xyz(x, y, 0.0),
    )
}

/// The seed ring with deformation damping 20/s, turned by half an edge (an
/// edge at the bottom, not a node), 0.1 mm above the surface y = 0 at `x`.
fn ring_on_edge_at(x: f32) -> impl Bundle {
    let turn = std::f32::consts::PI / 32.0;
    (
        SoftRing::circle(0.15, 32),
        RingGas::ideal(10.0),
        RingDamping(Damping::Deformation(20.0)),
        Transform::from_xyz(x, 0.15 * turn.cos() + 1e-4, 0.0).with_rotation(Quat::from_rotation_z(turn)),
    )
}

/// The ring's lowest node's y and fastest node's speed.
fn lowest_and_speed(app: &App, ring: Entity) -> (f64, f64) {
    let sim = app.world().get::<RingBody>(ring).unwrap().simulation().unwrap();
    let lowest = sim
        .state
        .positions
        .iter()
        .map(|p| p.y)
        .fold(f64::INFINITY, f64::min);
    let speed = sim.state.velocities.iter().map(|v| v.norm()).fold(0.0, f64::max);
    (lowest, speed)
}

fn seed_ring() -> impl Bundle {
    seed_ring_at(0.0, 0.5)
}

#[test]
fn a_ring_falls_bounces_and_comes_to_rest_with_ordered_contact_messages() {
    let mut app = app();
    let ring = app
        .world_mut()
        .spawn((seed_ring(), RingDamping(Damping::Absolute(3.0))))
        .id();
    app.world_mut().spawn(SoftSurface::ground(0.0, 0.5));
    let mut peak_after_bounce: f32 = 0.0;
    let mut touched = false;
    for _ in 0..(6.0 * HZ) as usize {
        run_ticks(&mut app, 1);
        let y = app.world().get::<Transform>(ring).unwrap().translation.y;
        let log = &app.world().resource::<Log>().1;
        touched |= !log.is_empty();
        if touched {
            peak_after_bounce = peak_after_bounce.max(y);
        }
    }
    let world = app.world();
    let log = &world.resource::<Log>();
    assert!(log.0.is_empty(), "{:?}", log.0);
    let events = &log.1;
    assert!(events.len() >= 3, "expected a bounce: {events:?}");
    assert!(events[0].2 && !events[1].2, "started, then ended: {events:?}");
    for pair in events.windows(2) {
        assert_ne!(pair[0].2, pair[1].2, "alternating started/ended: {events:?}");
    }
    assert!(
        events.iter().all(|e| e.0 == ring && e.1 > 0.0),
        "positive impulses: {events:?}"
    );
    assert!(
        peak_after_bounce > 0.16,
        "it should bounce off the ground, peak {peak_after_bounce}"
    );
    let body = world.get::<RingBody>(ring).unwrap().simulation().unwrap();
    let speed = body.state.velocities.iter().map(|v| v.norm()).fold(0.0, f64::max);
    assert!(speed < 1e-3, "not at rest: {speed} m/s");
    let stats = world.get::<RingStats>(ring).unwrap();
    assert!((stats.time - 6.0).abs() < 1e-9, "simulated {}", stats.time);
}

/// A contact's messages carry its whole normal impulse: from the tick
/// before `ContactStarted` to the tick of `ContactEnded`, the ring's
/// vertical momentum changes by the reported impulse less its weight's
/// over those ticks (within 0.1 %; the tick a contact ends in pushes too,
/// and was once left out of the total: 4.4 % of this bounce's).
#[test]
fn a_bounces_reported_impulse_is_its_momentum_change() {
    let mut app = app();
    let ring = app.world_mut().spawn(seed_ring()).id();
    app.world_mut().spawn(SoftSurface::ground(0.0, 0.5));
    let momentum = |app: &App| {
        let sim = app.world().get::<RingBody>(ring).unwrap().simulation().unwrap();
        sim.state.center_of_mass_velocity(&sim.rod).y * sim.rod.total_mass()
    };
    run_ticks(&mut app, 1);
    let mass = {
        let sim = app.world().get::<RingBody>(ring).unwrap().simulation().unwrap();
        sim.rod.total_mass()
    };
    let (mut before, mut start, mut ended) = (momentum(&app), None, None);
    for t in 0..(2.0 * HZ) as usize {
        let last = momentum(&app);
        run_ticks(&mut app, 1);
        let events = &app.world().resource::<Log>().1;
        if start.is_none() && !events.is_empty() {
            (start, before) = (Some(t), last);
        }
        if events.len() >= 2 {
            ended = Some((t, momentum(&app)));
            break;
        }
    }
    let (Some(first), Some((last, after))) = (start, ended) else {
        panic!("no bounce: {:?}", app.world().resource::<Log>().1);
    };
    let events = &app.world().resource::<Log>().1;
    assert!(events[0].2 && !events[1].2, "started, then ended: {events:?}");
    let weight = mass * 9.81 * (last - first + 1) as f64 / HZ;
    let change = after - before + weight;
    let j = events[1].1;
    assert!(
        (j - change).abs() < 1e-3 * change,
        "reported {j} N·s, momentum change plus weight {change} N·s over ticks {first}..={last}"
    );
}

#[test]
fn plugin_and_solver_give_the_same_trajectory() {
    let mut app = app();
    let ring = app
        .world_mut()
        .spawn((seed_ring(), RingVelocity::linear(DVec2::new(-2.5, -7.5))))
        .id();
    app.world_mut().spawn(SoftSurface::ground(0.0, 0.2));
    let rod = softring::Rod::circle(SVec2::new(0.0, 0.5), 0.15, 32, softring::Material::SEED)
        .unwrap()
        .with_pressure(softring::Pressure::IdealGas(10.0))
        .unwrap();
    let state = softring::RodState::at_rest(&rod)
        .with_rigid_velocity(&rod, SVec2::new(-2.5, -7.5), 0.0)
        .unwrap();
    let ground = softring::Surface::ground(SVec2::zeros(), 0.0, 0.2, 0.2).unwrap();
    let settings = SolverSettings::default();
    let mut sim = softring::Simulation::new(
        rod,
        state,
        softring::Environment::with_surfaces(vec![ground]),
        settings,
    )
    .unwrap();
    let mut worst: f64 = 0.0;
    for _ in 0..(2.0 * HZ) as usize {
        run_ticks(&mut app, 1);
        sim.advance(1.0 / HZ).unwrap();
        let plugin = app
            .world()
            .get::<RingBody>(ring)
            .unwrap()
            .simulation()
            .unwrap()
            .center_of_mass();
        worst = worst.max((plugin - sim.center_of_mass()).norm());
    }
    assert!(worst < 1e-9, "plugin and solver differ by {worst:e} m");
}

#[test]
fn an_invalid_ring_is_reported_and_the_others_keep_stepping() {
    let mut app = app();
    let bad = app
        .world_mut()
        .spawn((
            seed_ring(),
            RingMaterial(Material {
                youngs_modulus: -1.0,
                ..Material::SEED
            }),
        ))
        .id();
    let good = app.world_mut().spawn(seed_ring()).id();
    run_ticks(&mut app, 10);
    let log = &app.world().resource::<Log>().0;
    assert_eq!(log.len(), 1, "{log:?}");
    assert!(
        log[0].contains(&format!("{bad}")) && log[0].contains("RingMaterial.youngs_modulus must be > 0"),
        "{log:?}"
    );
    assert!(app.world().get::<RingBody>(bad).unwrap().simulation().is_none());
    let y = app.world().get::<Transform>(good).unwrap().translation.y;
    assert!(y < 0.5 - 0.01, "the good ring should be falling, y = {y}");
}

#[test]
fn a_user_system_after_the_step_set_sees_this_ticks_state() {
    #[derive(Resource, Default)]
    struct Seen(Vec<(f64, f64)>);
    let mut app = app();
    app.init_resource::<Seen>().add_systems(
        FixedUpdate,
        (|rings: Query<&RingBody>, time: Res<Time<Fixed>>, mut seen: ResMut<Seen>| {
            for body in &rings {
                if let Some(sim) = body.simulation() {
                    seen.0.push((sim.state.time, time.elapsed_secs_f64()));
                }
            }
        })
        .after(SoftRingSystems::Step),
    );
    app.world_mut().spawn(seed_ring());
    run_ticks(&mut app, 5);
    let seen = &app.world().resource::<Seen>().0;
    assert!(seen.len() >= 4, "{seen:?}");
    for &(sim_time, fixed_time) in seen {
        assert!(
            (sim_time - fixed_time).abs() < 1e-9,
            "solver at {sim_time}, tick at {fixed_time}"
        );
    }
}

/// A user system between the step and writeback sets that moves a ring
/// has the move show in this tick's Transform and interpolation nodes
/// (writeback does not take the pose the step left for it then).
#[test]
fn a_ring_moved_between_step_and_writeback_is_written_where_it_was_moved() {
    let mut app = app();
    app.add_systems(
        FixedUpdate,
        (|mut rings: Query<&mut RingBody>, mut runs: Local<usize>| {
            *runs += 1;
            if *runs == 3 {
                for mut body in &mut rings {
                    let sim = body.simulation_mut().unwrap();
                    let rod = sim.rod.clone();
                    sim.state.move_rigidly(&rod, SVec2::new(10.0, 0.0), 0.0).unwrap();
                }
            }
        })
        .after(SoftRingSystems::Step)
        .before(SoftRingSystems::Writeback),
    );
    let ring = app.world_mut().spawn(seed_ring()).id();
    run_ticks(&mut app, 2);
    let x = |app: &App| app.world().get::<Transform>(ring).unwrap().translation.x;
    assert!(x(&app).abs() < 1e-6, "x = {}", x(&app));
    run_ticks(&mut app, 1);
    assert!(
        (x(&app) - 10.0).abs() < 1e-5,
        "moved in this tick: x = {}",
        x(&app)
    );
    let nodes = app.world().get::<RingNodes>(ring).unwrap();
    assert!((nodes.current_center.x - 10.0).abs() < 1e-9 && nodes.previous_center.x.abs() < 1e-9);
    let moved = nodes.current[0] - nodes.previous[0];
    assert!((moved.x - 10.0).abs() < 1e-5, "node 0 moved by {moved}");
}

#[test]
fn despawning_a_ring_or_its_surface_mid_run_is_safe() {
    let mut app = app();
    let a = app.world_mut().spawn(seed_ring()).id();
    let b = app.world_mut().spawn(seed_ring_at(1.0, 0.5)).id();
    let ground = app.world_mut().spawn(SoftSurface::ground(0.0, 0.3)).id();
    run_ticks(&mut app, 40); // both rings land
    app.world_mut().despawn(a);
    run_ticks(&mut app, 10);
    let count = |app: &App, start: bool| {
        app.world()
            .resource::<Log>()
            .1
            .iter()
            .filter(|e| e.0 == b && e.2 == start)
            .count()
    };
    let touching = count(&app, true) - count(&app, false);
    let ended_before = count(&app, false);
    app.world_mut().despawn(ground);
    run_ticks(&mut app, 20);
    let body = app.world().get::<RingBody>(b).unwrap();
    assert!(!body.failed);
    let sim = body.simulation().unwrap();
    assert!(
        sim.state.contacts.iter().all(|c| *c == softring::Contact::Free),
        "contacts with a despawned surface end"
    );
    assert!(sim.center_of_mass().y < 0.1, "falls on once the ground is gone");
    assert_eq!(
        count(&app, false) - ended_before,
        touching,
        "a contact with the despawned ground ends once"
    );
    assert_eq!(
        count(&app, true),
        count(&app, false),
        "every contact that started has ended"
    );
}

#[test]
fn changing_the_pressure_at_runtime_moves_the_ring_to_the_new_hoop_radius() {
    let mut app = app();
    app.insert_resource(SoftRingGravity(DVec2::ZERO));
    let soft = (
        SoftRing::circle(0.15, 48),
        RingMaterial(Material {
            youngs_modulus: 2e6,
            ..Material::SEED
        }),
        RingGas::constant(5.0),
        RingDamping(Damping::Deformation(40.0)),
    );
    let ring = app.world_mut().spawn(soft).id();
    run_ticks(&mut app, 64);
    *app.world_mut().get_mut::<RingGas>(ring).unwrap() = RingGas::constant(20.0);
    run_ticks(&mut app, 192);
    let sim = app.world().get::<RingBody>(ring).unwrap().simulation().unwrap();
    assert!(
        sim.state.time > 3.9,
        "the ring must not have been rebuilt: t = {}",
        sim.state.time
    );
    let ea = sim.rod.stretch_stiffness();
    let n = sim.rod.nodes() as f64;
    let expected = ea / (ea / 0.15 - 20.0 * (std::f64::consts::PI / n).cos());
    let c = sim.center_of_mass();
    let mean = sim.state.positions.iter().map(|x| (x - c).norm()).sum::<f64>() / n;
    assert!(
        ((mean - expected) / expected).abs() < 5e-3,
        "radius {mean}, DESIGN §7.2 gives {expected}"
    );
}

#[test]
fn runtime_changes_keep_the_ring_moving_and_reset_brings_it_back() {
    let mut app = app();
    app.insert_resource(SoftRingGravity(DVec2::ZERO));
    let ring = app.world_mut().spawn(seed_ring()).id();
    run_ticks(&mut app, 4);
    // An impulse of M·(1 m/s) along +x on the whole ring.
    let mass = app
        .world()
        .get::<RingBody>(ring)
        .unwrap()
        .simulation()
        .unwrap()
        .rod
        .total_mass();
    app.world_mut()
        .entity_mut(ring)
        .insert(RingImpulse::linear(DVec2::new(mass, 0.0)));
    run_ticks(&mut app, 32);
    let x = app.world().get::<Transform>(ring).unwrap().translation.x;
    assert!((x - 0.5).abs() < 1e-3, "1 m/s for 0.5 s: x = {x}");
    // A stiffer material keeps the motion (no rebuild from the spawn state).
    app.world_mut()
        .get_mut::<RingMaterial>(ring)
        .unwrap()
        .youngs_modulus = 2e7;
    run_ticks(&mut app, 32);
    let body = app.world().get::<RingBody>(ring).unwrap().simulation().unwrap();
    assert!((body.rod.material().youngs_modulus - 2e7).abs() < 1.0);
    let x = body.center_of_mass().x;
    assert!((x - 1.0).abs() < 2e-3, "still moving at 1 m/s: x = {x}");
    // Teleport by writing the Transform; a node out of range is refused
    // and reported without a panic.
    app.world_mut().get_mut::<Transform>(ring).unwrap().translation.x -= 10.0;
    app.world_mut().entity_mut(ring).insert((
        NodeImpulses(vec![(999, DVec2::X)]),
        NodeForces(vec![(999, DVec2::X)]),
    ));
    run_ticks(&mut app, 1);
    let x = app.world().get::<Transform>(ring).unwrap().translation.x;
    assert!((x + 9.0).abs() < 0.05, "teleported: x = {x}");
    let v = app.world().get::<RingVelocity>(ring).unwrap().linear;
    assert!((v.x - 1.0).abs() < 1e-9, "a teleport keeps the velocity: {v}");
    let log = &app.world().resource::<Log>().0;
    assert!(
        log.iter().filter(|m| m.contains("node 999 out of range")).count() == 2,
        "{log:?}"
    );
    // Reset: back at the spawn state.
    app.world_mut().get_mut::<RingBody>(ring).unwrap().reset();
    run_ticks(&mut app, 1);
    let sim = app.world().get::<RingBody>(ring).unwrap().simulation().unwrap();
    assert!(
        sim.state.time < 0.02 && sim.center_of_mass().x.abs() < 1e-6,
        "reset to the spawn state"
    );
}

#[test]
fn pausing_virtual_time_stops_the_rings() {
    let mut app = app();
    let ring = app.world_mut().spawn(seed_ring()).id();
    run_ticks(&mut app, 8);
    let before = app.world().get::<RingStats>(ring).unwrap().time;
    app.world_mut().resource_mut::<Time<Virtual>>().pause();
    for _ in 0..20 {
        app.update();
    }
    assert_eq!(app.world().get::<RingStats>(ring).unwrap().time, before);
}

#[test]
fn a_scene_file_spawns_into_the_world_and_runs() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/assets/scenes/bouncing_friction.ron");
    let scene = softring::scene::Scene::load(path).unwrap();
    let mut app = app();
    let mut commands = app.world_mut().commands();
    let rings = bevy_softring::spawn_scene(&mut commands, &scene).unwrap();
    app.world_mut().flush();
    assert_eq!(rings.len(), 1);
    assert_eq!(
        app.world_mut().query::<&SoftSurface>().iter(app.world()).count(),
        1
    );
    assert_eq!(app.world().resource::<SoftRingSolver>().impulse_limit, Some(1e-3));
    run_ticks(&mut app, 32);
    let touched = app
        .world()
        .resource::<Log>()
        .1
        .iter()
        .any(|e| e.0 == rings[0] && e.2);
    assert!(touched, "the thrown ring reaches the ground within 0.5 s");
    let bad = softring::scene::Scene::from_ron(
        "Scene(duration: 1.0, rings: [Ring(center: (0.0, 1.0), radius: 0.15, nodes: 32, density: -1.0)])",
        "bad.ron",
    )
    .unwrap();
    let mut commands = app.world_mut().commands();
    let err = bevy_softring::spawn_scene(&mut commands, &bad).unwrap_err();
    assert!(err.to_string().contains("rings[0].density must be > 0"), "{err}");
}

#[derive(Resource)]
struct DespawnAt(Entity, usize);

/// Despawns the ring in the middle of the given tick (after its step,
/// before Writeback).
fn despawn_mid_tick(mut commands: Commands, mut at: ResMut<DespawnAt>) {
    if at.1 == 0
        && let Ok(mut e) = commands.get_entity(at.0)
    {
        e.despawn();
    }
    at.1 = at.1.wrapping_sub(1);
}

/// The plugin under faults: a NaN velocity written into the state, NaN
/// forces and impulses and a NaN pressure offered at runtime, a ring
/// teleported 10 cm into the ground, a surface moved up through a resting
/// ring, a ring despawned in the middle of a tick. Nothing panics, no
/// component holds a NaN, the broken ring is recovered (and goes on
/// stepping, not frozen) or the input refused and reported, and a ring
/// beside them steps bit-identically to one alone.
#[test]
fn faults_are_recovered_or_refused_and_the_other_rings_never_notice() {
    let reference = |app: &mut App| {
        let ground = app.world_mut().spawn(SoftSurface::ground(0.0, 0.5)).id();
        app.world_mut()
            .spawn((seed_ring(), RingSurfaces(vec![ground])))
            .id()
    };
    let mut alone = app();
    let a_alone = reference(&mut alone);
    let mut app = app();
    let a = reference(&mut app);
    let own_ground = |app: &mut App, x: f32| {
        let ground = app.world_mut().spawn(SoftSurface::ground(0.0, 0.5)).id();
        let ring = app
            .world_mut()
            .spawn((seed_ring_at(x, 0.151), RingSurfaces(vec![ground])))
            .id();
        (ring, ground)
    };
    let (nan_ring, _) = own_ground(&mut app, 2.0);
    let (refused, _) = own_ground(&mut app, 4.0);
    let (teleported, _) = own_ground(&mut app, 6.0);
    let (lifted, lifted_ground) = own_ground(&mut app, 8.0);
    let (doomed, _) = own_ground(&mut app, 10.0);
    app.insert_resource(DespawnAt(doomed, 20)).add_systems(
        FixedUpdate,
        despawn_mid_tick
            .after(SoftRingSystems::Step)
            .before(SoftRingSystems::Writeback),
    );
    run_ticks(&mut alone, 16);
    run_ticks(&mut app, 16);
    {
        let world = app.world_mut();
        let mut body = world.get_mut::<RingBody>(nan_ring).unwrap();
        body.simulation_mut().unwrap().state.velocities[3].x = f64::NAN;
        world.entity_mut(refused).insert((
            RingForce(DVec2::new(f64::NAN, 0.0)),
            NodeForces(vec![(2, DVec2::new(0.0, f64::INFINITY))]),
            RingImpulse::linear(DVec2::new(f64::NAN, 1.0)),
            NodeImpulses(vec![(1, DVec2::new(1.0, f64::NEG_INFINITY))]),
            RingGas::ideal(f64::NAN),
        ));
        world.get_mut::<RingVelocity>(refused).unwrap().angular = f64::INFINITY;
        world.get_mut::<Transform>(refused).unwrap().translation.x = f32::NAN;
        world.get_mut::<Transform>(teleported).unwrap().translation.y -= 0.1;
        world.get_mut::<SoftSurface>(lifted_ground).unwrap().point.y = 0.05;
    }
    run_ticks(&mut alone, 64);
    run_ticks(&mut app, 64);
    let log = app.world().resource::<Log>().0.clone();
    assert!(
        log.iter()
            .any(|m| m.starts_with(&format!("recovered {nan_ring}"))),
        "{log:?}"
    );
    assert!(
        log.iter().any(|m| m.starts_with(&format!("invalid {refused}"))),
        "{log:?}"
    );
    let world = app.world();
    let time = world.get::<RingStats>(a).unwrap().time;
    for ring in [nan_ring, refused, teleported, lifted] {
        let body = world.get::<RingBody>(ring).unwrap();
        assert!(!body.failed, "ring {ring} is not frozen");
        let sim = body.simulation().unwrap();
        assert!(
            (sim.state.time - time).abs() < 1e-9,
            "ring {ring} keeps stepping: t = {} against {time}",
            sim.state.time
        );
        let state = &sim.state;
        assert!(
            state
                .positions
                .iter()
                .chain(&state.velocities)
                .chain(&state.external_forces)
                .all(|p| p.x.is_finite() && p.y.is_finite())
                && state.pressure().is_finite(),
            "ring {ring} holds a non-finite value"
        );
        let floor = if ring == lifted { 0.05 } else { 0.0 };
        let deepest = state.positions.iter().map(|x| floor - x.y).fold(0.0, f64::max);
        assert!(
            deepest <= 1e-6,
            "ring {ring}: a node {deepest:e} m into the ground"
        );
        let speed = state.center_of_mass_velocity(&sim.rod).norm();
        assert!(
            speed < 2.0,
            "ring {ring} moves at {speed} m/s: pushed out, not launched"
        );
        let nodes = world.get::<RingNodes>(ring).unwrap();
        assert!(
            nodes.current.iter().all(|p| p.is_finite()),
            "ring {ring}: RingNodes"
        );
        assert!(world.get::<Transform>(ring).unwrap().translation.is_finite());
    }
    assert!(world.get_entity(doomed).is_err(), "the doomed ring is gone");
    let ours = world.get::<RingBody>(a).unwrap().simulation().unwrap();
    let theirs = alone
        .world()
        .get::<RingBody>(a_alone)
        .unwrap()
        .simulation()
        .unwrap();
    assert_eq!(ours.state.time, theirs.state.time);
    assert!(
        ours.state.positions == theirs.state.positions && ours.state.velocities == theirs.state.velocities,
        "the reference ring stepped bit-identically beside the faults"
    );
}
