//! The components in avian's shape: the spawn pose from `Transform`,
//! `RingVelocity` read back and written, force and impulse components,
//! runtime solver settings.

use super::{Log, app, run_ticks};
use bevy::prelude::*;
use bevy_softring::prelude::*;
use softring::Vec2 as SVec2;

/// A node's position as a `DVec2`.
fn d(p: SVec2) -> DVec2 {
    DVec2::new(p.x, p.y)
}

/// A ring as the step is about to start (after Prepare took the
/// components over).
#[derive(Debug, Clone)]
struct Probe {
    ring: Entity,
    time: f64,
    nodes: Vec<DVec2>,
    center: DVec2,
    linear: DVec2,
    angular: f64,
    /// Node velocities less the rigid motion.
    deformation: Vec<DVec2>,
}

#[derive(Resource, Default)]
struct AtStep(Vec<Probe>);

fn probe(rings: Query<(Entity, &RingBody)>, mut at: ResMut<AtStep>) {
    for (ring, body) in &rings {
        let Some(sim) = body.simulation() else { continue };
        let c = sim.center_of_mass();
        let (v, w) = sim.state.rigid_velocity(&sim.rod);
        at.0.push(Probe {
            ring,
            time: sim.state.time,
            nodes: sim.state.positions.iter().map(|p| d(*p)).collect(),
            center: d(c),
            linear: d(v),
            angular: w,
            deformation: (sim.state.positions.iter().zip(&sim.state.velocities))
                .map(|(x, u)| d(u - v - w * softring::math::perp(x - c)))
                .collect(),
        });
    }
}

fn probed_app() -> App {
    let mut app = app();
    app.init_resource::<AtStep>().add_systems(
        FixedUpdate,
        probe
            .after(SoftRingSystems::Prepare)
            .before(SoftRingSystems::Pressure),
    );
    app
}

/// The f64 angle of a rotation about z.
fn angle(q: Quat) -> f64 {
    2.0 * (q.z as f64).atan2(q.w as f64)
}

#[test]
fn a_ring_spawns_at_its_transform_with_the_rest_shape_turned_by_its_angle() {
    let mut app = probed_app();
    app.insert_resource(SoftRingGravity(DVec2::ZERO));
    let pose = Transform::from_xyz(0.3, 1.2, 0.0).with_rotation(Quat::from_rotation_z(0.7));
    let circle = app.world_mut().spawn((SoftRing::circle(0.15, 32), pose)).id();
    // A kite: not symmetric, so a wrong rotation shows.
    let kite = [
        DVec2::new(0.2, 0.0),
        DVec2::new(0.0, 0.08),
        DVec2::new(-0.1, 0.0),
        DVec2::new(0.0, -0.08),
    ];
    let polyline = app
        .world_mut()
        .spawn((
            SoftRing::polyline(kite),
            RingGas::ideal(5.0),
            pose,
            // In the same place as the circle: it must not touch it.
            RingCollision::GHOST,
        ))
        .id();
    run_ticks(&mut app, 1);
    let (x0, y0, a) = (0.3f32 as f64, 1.2f32 as f64, angle(pose.rotation));
    let placed = |p: DVec2| DVec2::new(x0, y0) + DVec2::from_angle(a).rotate(p);
    let at = &app.world().resource::<AtStep>().0;
    for (ring, rest) in [
        (
            circle,
            (0..32)
                .map(|i| {
                    let t = std::f64::consts::TAU * i as f64 / 32.0;
                    0.15 * DVec2::new(t.cos(), t.sin())
                })
                .collect::<Vec<_>>(),
        ),
        (polyline, kite.to_vec()),
    ] {
        let probe = at.iter().find(|p| p.ring == ring).unwrap();
        assert_eq!(probe.time, 0.0);
        let worst = (probe.nodes.iter().zip(&rest))
            .map(|(x, p)| (*x - placed(*p)).length())
            .fold(0.0, f64::max);
        assert!(
            worst < 1e-12,
            "ring {ring}: a node {worst:e} m off its spawn place"
        );
    }
    // After the tick, the Transform is the centre of mass and the rotation.
    let t = app.world().get::<Transform>(circle).unwrap();
    assert!((t.translation.truncate() - Vec2::new(0.3, 1.2)).length() < 1e-6);
    assert!(
        (angle(t.rotation) - a).abs() < 1e-6,
        "rotation {}",
        angle(t.rotation)
    );
}

#[test]
fn writing_ring_velocity_mid_flight_sets_the_rigid_motion_and_keeps_the_deformation() {
    let mut app = probed_app();
    // Flying, spinning and wobbling: a squeeze along x on spawn.
    let ring = app
        .world_mut()
        .spawn((
            SoftRing::circle(0.15, 32),
            RingGas::ideal(10.0),
            RingMaterial::SILICONE,
            Transform::from_xyz(0.0, 2.0, 0.0),
            RingVelocity {
                linear: DVec2::new(1.0, 2.0),
                angular: 3.0,
            },
            NodeImpulses(vec![(0, DVec2::new(-1e-3, 0.0)), (16, DVec2::new(1e-3, 0.0))]),
        ))
        .id();
    run_ticks(&mut app, 5);
    let read = *app.world().get::<RingVelocity>(ring).unwrap();
    let g = -9.81;
    // Read back after every tick: the spin (ω = L/I of the wobbling
    // shape) and the flight.
    let sim = app.world().get::<RingBody>(ring).unwrap().simulation().unwrap();
    let (v, w) = sim.state.rigid_velocity(&sim.rod);
    assert!((read.linear - d(v)).length() < 1e-12 && (read.angular - w).abs() < 1e-12);
    assert!((read.angular - 3.0).abs() < 0.5, "ω = {}", read.angular);
    assert!(
        (read.linear.y - (2.0 + g * 5.0 / 64.0)).abs() < 1e-9,
        "v = {}",
        read.linear
    );
    let body = app.world().get::<RingBody>(ring).unwrap().simulation().unwrap();
    let (offsets, deformation): (Vec<DVec2>, Vec<DVec2>) = {
        let c = body.center_of_mass();
        let (v, w) = body.state.rigid_velocity(&body.rod);
        (body.state.positions.iter().zip(&body.state.velocities))
            .map(|(x, u)| (d(x - c), d(u - v - w * softring::math::perp(x - c))))
            .unzip()
    };
    let wobble = deformation.iter().map(|u| u.length()).fold(0.0, f64::max);
    assert!(wobble > 1e-3, "the ring should be wobbling: {wobble}");
    let written = RingVelocity {
        linear: DVec2::new(-4.0, 1.5),
        angular: -2.0,
    };
    *app.world_mut().get_mut::<RingVelocity>(ring).unwrap() = written;
    app.world_mut().resource_mut::<AtStep>().0.clear();
    run_ticks(&mut app, 1);
    let at = app.world().resource::<AtStep>().0[0].clone();
    assert!((at.linear - written.linear).length() < 1e-9, "{}", at.linear);
    assert!((at.angular - written.angular).abs() < 1e-9, "{}", at.angular);
    let moved = (at.nodes.iter().zip(&offsets))
        .map(|(x, r)| (*x - at.center - *r).length())
        .fold(0.0, f64::max);
    assert!(moved < 1e-12, "node offsets changed by {moved:e} m");
    let changed = (at.deformation.iter().zip(&deformation))
        .map(|(a, b)| (*a - *b).length())
        .fold(0.0, f64::max);
    assert!(
        changed < 1e-9,
        "deformation velocities changed by {changed:e} m/s"
    );
    // In the next tick's results: the written velocity plus a tick of gravity.
    let after = app.world().get::<RingVelocity>(ring).unwrap().linear;
    let expected = written.linear + DVec2::new(0.0, g / 64.0);
    assert!((after - expected).length() < 1e-9, "{after} against {expected}");
}

#[test]
fn a_persistent_force_accelerates_by_f_over_m_and_an_impulse_acts_once() {
    let mut app = app();
    let ring = app
        .world_mut()
        .spawn((
            SoftRing::circle(0.15, 32),
            RingGas::ideal(10.0),
            Transform::from_xyz(0.0, 5.0, 0.0),
            RingForce(DVec2::new(0.3, 0.1)),
        ))
        .id();
    run_ticks(&mut app, 2);
    let mass = (app.world().get::<RingBody>(ring).unwrap().simulation().unwrap())
        .rod
        .total_mass();
    let v0 = app.world().get::<RingVelocity>(ring).unwrap().linear;
    run_ticks(&mut app, 10);
    let v1 = app.world().get::<RingVelocity>(ring).unwrap().linear;
    let a = (v1 - v0) * 64.0 / 10.0;
    let expected = DVec2::new(0.3, 0.1) / mass + DVec2::new(0.0, -9.81);
    assert!((a - expected).length() < 1e-9, "a = {a}, F/M + g = {expected}");
    // A one-shot impulse: the momentum jumps by J in one tick, never again.
    let j = DVec2::new(-0.02, 0.05);
    let spin = 1e-4;
    let l0 = {
        let sim = app.world().get::<RingBody>(ring).unwrap().simulation().unwrap();
        sim.state.rigid_velocity(&sim.rod).1
    };
    app.world_mut().entity_mut(ring).insert(RingImpulse {
        linear: j,
        angular: spin,
    });
    run_ticks(&mut app, 1);
    let v2 = app.world().get::<RingVelocity>(ring).unwrap().linear;
    let kick = mass * (v2 - v1 - expected / 64.0);
    assert!((kick - j).length() < 1e-12, "momentum changed by {kick}, J = {j}");
    let sim = app.world().get::<RingBody>(ring).unwrap().simulation().unwrap();
    let inertia = sim.state.moment_of_inertia(&sim.rod);
    let w = sim.state.rigid_velocity(&sim.rod).1;
    assert!(
        ((w - l0) * inertia - spin).abs() < 1e-3 * spin,
        "angular momentum changed by {}, expected {spin}",
        (w - l0) * inertia
    );
    assert_eq!(
        *app.world().get::<RingImpulse>(ring).unwrap(),
        RingImpulse::default(),
        "the impulse is used up"
    );
    run_ticks(&mut app, 1);
    let v3 = app.world().get::<RingVelocity>(ring).unwrap().linear;
    assert!((v3 - v2 - expected / 64.0).length() < 1e-9, "no second kick");
    // Removing the force leaves gravity alone.
    app.world_mut().entity_mut(ring).remove::<RingForce>();
    run_ticks(&mut app, 1);
    let v4 = app.world().get::<RingVelocity>(ring).unwrap().linear;
    assert!((v4 - v3 - DVec2::new(0.0, -9.81 / 64.0)).length() < 1e-9, "{v4}");
    assert!(app.world().resource::<Log>().0.is_empty());
}

#[test]
fn editing_the_solver_settings_changes_the_next_ticks_steps() {
    let mut app = app();
    let ring = app
        .world_mut()
        .spawn((SoftRing::default(), Transform::from_xyz(0.0, 5.0, 0.0)))
        .id();
    run_ticks(&mut app, 2);
    assert_eq!(app.world().get::<RingStats>(ring).unwrap().last_dt_max, 5e-3);
    app.world_mut().resource_mut::<SoftRingSolver>().dt_max = 1e-3;
    app.world_mut().resource_mut::<SoftRingSolver>().theta = 0.75;
    run_ticks(&mut app, 1);
    let stats = app.world().get::<RingStats>(ring).unwrap();
    assert!(stats.last_dt_max <= 1e-3, "dt {}", stats.last_dt_max);
    let sim = app.world().get::<RingBody>(ring).unwrap().simulation().unwrap();
    assert_eq!(sim.settings().theta, 0.75);
    // An invalid edit is refused (and said so); the ring steps on.
    app.world_mut().resource_mut::<SoftRingSolver>().theta = 2.0;
    run_ticks(&mut app, 1);
    let sim = app.world().get::<RingBody>(ring).unwrap().simulation().unwrap();
    assert_eq!(sim.settings().theta, 0.75);
    assert!((sim.state.time - 4.0 / 64.0).abs() < 1e-12);
}

#[test]
fn a_rest_shape_edit_rebuilds_the_ring_at_its_pose_and_velocity() {
    let mut app = probed_app();
    app.insert_resource(SoftRingGravity(DVec2::ZERO));
    let motion = RingVelocity {
        linear: DVec2::new(1.0, -0.5),
        angular: 2.0,
    };
    let ring = app
        .world_mut()
        .spawn((
            SoftRing::circle(0.15, 32),
            RingGas::ideal(10.0),
            Transform::default(),
            motion,
        ))
        .id();
    run_ticks(&mut app, 8);
    let before = app.world().resource::<AtStep>().0.last().unwrap().clone();
    let sim = app.world().get::<RingBody>(ring).unwrap().simulation().unwrap();
    let (c, angle) = (
        sim.center_of_mass(),
        sim.rod.rotation_of(&sim.state.positions, sim.center_of_mass()),
    );
    let (v, w) = sim.state.rigid_velocity(&sim.rod);
    *app.world_mut().get_mut::<SoftRing>(ring).unwrap() = SoftRing::circle(0.2, 40);
    app.world_mut().resource_mut::<AtStep>().0.clear();
    run_ticks(&mut app, 1);
    let at = app.world().resource::<AtStep>().0[0].clone();
    assert_eq!(at.nodes.len(), 40);
    assert!(
        (at.center - d(c)).length() < 1e-12,
        "rebuilt at {} not {c}",
        at.center
    );
    assert!((at.linear - d(v)).length() < 1e-12 && (at.angular - w).abs() < 1e-12);
    assert!(at.time > before.time, "the clock goes on");
    let sim = app.world().get::<RingBody>(ring).unwrap().simulation().unwrap();
    // Rebuilt at the old rotation: node 0 of the new rest shape turned by it.
    let r0 = at.nodes[0] - at.center;
    assert!(
        (r0.to_angle() - angle).abs() < 1e-9,
        "{} vs {angle}",
        r0.to_angle()
    );
    assert_eq!(sim.rod.nodes(), 40);
    assert!(
        at.deformation.iter().all(|u| u.length() < 1e-12),
        "rebuilt undeformed"
    );
}

#[test]
fn the_diagnostics_plugin_measures_every_tick() {
    use bevy::diagnostic::DiagnosticsStore;
    let mut app = app();
    app.add_plugins(SoftRingDiagnosticsPlugin::default());
    let ring = app
        .world_mut()
        .spawn((
            SoftRing::default(),
            RingGas::ideal(10.0),
            Transform::from_xyz(0.0, 0.5, 0.0),
        ))
        .id();
    app.world_mut().spawn(SoftSurface::ground(0.0, 0.5));
    run_ticks(&mut app, 30);
    let stats = *app.world().get::<RingStats>(ring).unwrap();
    let store = app.world().resource::<DiagnosticsStore>();
    let last = |path| store.get(&path).and_then(|d| d.value()).unwrap();
    assert_eq!(last(SoftRingDiagnosticsPlugin::BODIES), 1.0);
    assert_eq!(
        last(SoftRingDiagnosticsPlugin::SUBSTEPS),
        stats.tick.accepted as f64
    );
    assert_eq!(
        last(SoftRingDiagnosticsPlugin::REJECTIONS),
        stats.tick.rejected as f64
    );
    let per_solve = stats.tick.newton_iterations as f64 / stats.tick.rounds as f64;
    assert_eq!(last(SoftRingDiagnosticsPlugin::NEWTON_ITERATIONS), per_solve);
    assert!(per_solve >= 1.0 && stats.tick.accepted >= 3, "{:?}", stats.tick);
    let ms = last(SoftRingDiagnosticsPlugin::STEP_TIME);
    assert!(ms > 0.0 && ms < 1e3, "step time {ms} ms");
    let history = store.get(&SoftRingDiagnosticsPlugin::SUBSTEPS).unwrap();
    assert!(history.history_len() >= 20, "one measurement a tick");
}

/// The ring's sleep flag, its accepted steps so far and its Transform.
fn sleep_of(app: &App, ring: Entity) -> (bool, usize, Vec3) {
    let stats = app.world().get::<RingStats>(ring).unwrap();
    let t = app.world().get::<Transform>(ring).unwrap().translation;
    (stats.sleeping, stats.steps_accepted, t)
}

/// The seed ring (ideal gas 10 N/m), damped 100/s, at `transform`.
fn damped_ring(transform: Transform) -> impl Bundle {
    (
        SoftRing::circle(0.15, 32),
        RingGas::ideal(10.0),
        RingDamping(Damping::Deformation(100.0)),
        transform,
    )
}

/// Runs until `ring` sleeps (at most `ticks`); whether it did.
fn run_until_asleep(app: &mut App, ring: Entity, ticks: usize) -> bool {
    for _ in 0..ticks {
        run_ticks(app, 1);
        if sleep_of(app, ring).0 {
            return true;
        }
    }
    false
}

/// With [`SolverSettings::sleeping`] set, a ring at rest on a plank falls
/// asleep ([`RingStats::sleeping`]) and, asleep, takes no step and keeps
/// its `Transform`; the plank despawned, it wakes, falls and sleeps on
/// the ground (its lowest node on it to 1e-6 m); a [`RingImpulse`] wakes
/// it and sends it rolling at half the impulse's speed; a ring dropped onto the
/// sleeping one wakes it (the plugin's islands) and rests on it.
/// [`RingBody::wake`] wakes it for a tick's steps at least; of two rings
/// asleep stacked in a shaft, the lower despawned, the upper wakes and
/// falls; a ring with
/// [`RingSleepingDisabled`] never sleeps.
#[test]
fn a_sleeping_ring_wakes_when_its_collider_goes_a_push_or_a_ring_lands() {
    let mut app = app();
    app.insert_resource(SoftRingSolver(SolverSettings {
        sleeping: Some(Sleeping {
            speed: 5e-3,
            time: 0.25,
        }),
        ..SolverSettings::default()
    }));
    app.world_mut().spawn(SoftSurface::ground(0.0, 0.6));
    let plank = app
        .world_mut()
        .spawn((
            SoftCollider::rectangle(1.0, 0.1),
            Transform::from_xyz(0.0, 0.5, 0.0),
        ))
        .id();
    let ring = app
        .world_mut()
        .spawn(damped_ring(Transform::from_xyz(0.0, 0.701, 0.0)))
        .id();
    // A stack of two in a shaft a little wider than a ring.
    for side in [-1.0, 1.0] {
        app.world_mut().spawn((
            SoftCollider::rectangle(0.1, 1.2),
            Transform::from_xyz(-2.0 + side * 0.205, 0.6, 0.0),
        ));
    }
    let at = |x, y| damped_ring(Transform::from_xyz(x, y, 0.0));
    let lower = app.world_mut().spawn(at(-2.0, 0.151)).id();
    let upper = app.world_mut().spawn(at(-2.0, 0.461)).id();
    let watched = app.world_mut().spawn((at(5.0, 0.151), RingSleepingDisabled)).id();
    assert!(
        run_until_asleep(&mut app, ring, 256),
        "never fell asleep on the plank"
    );
    // Woken by hand: steps again, sleeps again.
    let before = sleep_of(&app, ring).1;
    app.world_mut().get_mut::<RingBody>(ring).unwrap().wake();
    run_ticks(&mut app, 1);
    assert!(sleep_of(&app, ring).1 > before, "RingBody::wake took no step");
    assert!(
        run_until_asleep(&mut app, ring, 64),
        "never fell asleep after a wake"
    );
    run_ticks(&mut app, 2);
    let (_, steps, pose) = sleep_of(&app, ring);
    let written = |app: &App| {
        let e = app.world().entity(ring);
        (
            e.get_ref::<Transform>().unwrap().last_changed(),
            e.get_ref::<RingNodes>().unwrap().last_changed(),
        )
    };
    let when = written(&app);
    run_ticks(&mut app, 16);
    let (asleep, later, still) = sleep_of(&app, ring);
    assert!(asleep);
    assert_eq!(later, steps, "a sleeping ring took steps");
    assert_eq!(still, pose, "a sleeping ring moved");
    assert_eq!(written(&app), when, "a sleeping ring's components changed");
    // The plank goes: the ring wakes and falls onto the ground.
    app.world_mut().despawn(plank);
    run_ticks(&mut app, 2);
    assert!(!sleep_of(&app, ring).0, "asleep in the air");
    assert!(
        run_until_asleep(&mut app, ring, 512),
        "never fell asleep on the ground"
    );
    let (lowest, _) = super::lowest_and_speed(&app, ring);
    assert!(
        lowest.abs() < 1e-6,
        "asleep with its lowest node at y = {lowest:e}"
    );
    // A push: 0.3 m/s sideways.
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
        .insert(RingImpulse::linear(DVec2::new(0.3 * mass, 0.0)));
    let x0 = sleep_of(&app, ring).2.x;
    run_ticks(&mut app, 8);
    let (asleep, _, pushed) = sleep_of(&app, ring);
    assert!(!asleep, "asleep after a push");
    let moved = (pushed.x - x0) as f64;
    // Pushed at its centre, a hoop on frictional ground is braked to
    // rolling at half the speed (its angular momentum about the contact
    // point is kept): 8 ticks at 0.15 m/s, 18.75 mm (20 %: a flattened
    // ring is not quite a hoop).
    assert!(
        (moved - 0.01875).abs() < 0.00375,
        "moved {moved} m after the push"
    );
    // It rolls on for ever; stopped by hand, it sleeps again.
    *app.world_mut().get_mut::<RingVelocity>(ring).unwrap() = RingVelocity::default();
    assert!(
        run_until_asleep(&mut app, ring, 512),
        "never fell asleep after it was stopped"
    );
    // A ring dropped onto it.
    let x = sleep_of(&app, ring).2.x;
    let turn = Quat::from_rotation_z(std::f32::consts::PI / 32.0);
    let above = app
        .world_mut()
        .spawn(damped_ring(Transform::from_xyz(x, 0.6, 0.0).with_rotation(turn)))
        .id();
    let mut woke = false;
    for _ in 0..64 {
        run_ticks(&mut app, 1);
        woke |= !sleep_of(&app, ring).0;
    }
    assert!(woke, "the lower ring slept through the landing");
    let (y_below, y_above) = (sleep_of(&app, ring).2.y, sleep_of(&app, above).2.y);
    assert!(
        y_above > y_below + 0.2,
        "the upper ring at {y_above} m, the lower at {y_below} m"
    );
    // The lower ring of the stack despawned once both sleep: the upper
    // one wakes and falls.
    assert!(
        run_until_asleep(&mut app, upper, 512),
        "the stack never fell asleep"
    );
    assert!(sleep_of(&app, lower).0, "one of a touching pair asleep alone");
    let touching = app.world().resource::<RingContacts>().touching();
    assert!(
        touching.contains(&(lower.min(upper), lower.max(upper))),
        "{touching:?}"
    );
    app.world_mut().despawn(lower);
    run_ticks(&mut app, 32);
    let (asleep, _, fallen) = sleep_of(&app, upper);
    assert!(
        !asleep && fallen.y < 0.2,
        "the upper ring at {} m, asleep {asleep}",
        fallen.y
    );
    let (asleep, steps, _) = sleep_of(&app, watched);
    assert!(!asleep && steps > 0, "a ring with RingSleepingDisabled slept");
    let log = app.world().resource::<Log>();
    assert!(log.0.is_empty(), "{:?}", log.0);
}
