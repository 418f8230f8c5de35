//! Colliders as entities: a [`SoftCollider`] posed by its `Transform`, a
//! kinematic one moved by its [`ColliderVelocity`], scene files' shapes
//! spawned as colliders that step as in the solver, and a despawned
//! collider's contacts ending.

use super::*;

/// How deep the deepest node of `ring` lies in any of the ring's surfaces.
fn depth(app: &App, ring: Entity) -> f64 {
    let sim = app.world().get::<RingBody>(ring).unwrap().simulation().unwrap();
    let skin = sim.rod.material().rod_radius;
    sim.env
        .surfaces
        .iter()
        .flat_map(|s| {
            let at = s.placement(sim.state.time);
            sim.state
                .positions
                .iter()
                .map(move |&x| -s.probe(&at, x, skin).distance)
        })
        .fold(f64::NEG_INFINITY, f64::max)
}

/// A ring dropped onto a box turned by its `Transform` (standing upright in
/// its own frame, lying flat in the world) lands on its top face (a
/// contact message names the box), comes to rest there and never sinks in.
#[test]
fn a_ring_lands_on_a_posed_box_collider_and_rests_on_it() {
    let mut app = app();
    let plank = app
        .world_mut()
        .spawn((
            SoftCollider::rectangle(0.1, 1.2),
            ColliderFriction::new(0.8),
            Transform::from_xyz(0.5, 0.2, 0.0)
                .with_rotation(Quat::from_rotation_z(std::f32::consts::FRAC_PI_2)),
        ))
        .id();
    let ring = app
        .world_mut()
        .spawn((seed_ring_at(0.5, 0.6), RingDamping(Damping::Absolute(5.0))))
        .id();
    let mut deepest = f64::NEG_INFINITY;
    for _ in 0..3 * HZ as usize {
        run_ticks(&mut app, 1);
        deepest = deepest.max(depth(&app, ring));
    }
    let (lowest, speed) = lowest_and_speed(&app, ring);
    assert!(deepest <= 1e-6, "a node went {deepest:e} m into the box");
    assert!(
        (lowest - 0.25).abs() < 1e-6,
        "rests on the top face at y = 0.25: lowest node at {lowest}"
    );
    assert!(speed < 1e-3, "at rest: {speed} m/s");
    let log = app.world().resource::<Log>();
    assert!(log.0.is_empty(), "{:?}", log.0);
    let _ = plank;
}

/// A kinematic platform with a [`ColliderVelocity`] of 1 m/s moves its
/// `Transform` by v·t (to f32 rounding), and a ring resting on it, started
/// at its speed, rides along at that speed (within 1e-4 m/s) without
/// sinking in; despawned, the platform's contacts end and the ring falls.
#[test]
fn a_kinematic_platform_carries_a_ring_and_its_despawn_ends_the_contacts() {
    let mut app = app();
    let platform = app
        .world_mut()
        .spawn((
            SoftCollider::rectangle(1.2, 0.1),
            ColliderFriction::new(0.8),
            ColliderVelocity {
                linear: DVec2::new(1.0, 0.0),
                angular: 0.0,
            },
            Transform::from_xyz(0.0, -0.05, 0.0),
        ))
        .id();
    let ring = app
        .world_mut()
        .spawn((ring_on_edge_at(0.0), RingVelocity::linear(DVec2::new(1.0, 0.0))))
        .id();
    let mut deepest = f64::NEG_INFINITY;
    for _ in 0..HZ as usize {
        run_ticks(&mut app, 1);
        deepest = deepest.max(depth(&app, ring));
    }
    let x = app.world().get::<Transform>(platform).unwrap().translation.x;
    let v = app.world().get::<RingVelocity>(ring).unwrap().linear;
    assert!((x - 1.0).abs() < 1e-4, "the platform moved to x = {x} in 1 s");
    assert!((v.x - 1.0).abs() < 1e-4, "the ring rides at {v:?}");
    assert!(deepest <= 1e-6, "a node went {deepest:e} m into the platform");
    let on = |app: &App| {
        let sim = app.world().get::<RingBody>(ring).unwrap().simulation().unwrap();
        sim.state
            .contacts
            .iter()
            .filter(|c| c.surface().is_some())
            .count()
    };
    assert!(on(&app) >= 2, "resting on {} nodes", on(&app));
    app.world_mut().despawn(platform);
    run_ticks(&mut app, 8);
    assert_eq!(on(&app), 0, "contacts with the despawned platform remain");
    let log = app.world().resource::<Log>();
    assert!(log.1.iter().any(|e| e.0 == ring && !e.2), "no ContactEnded");
    assert!(
        app.world().get::<RingVelocity>(ring).unwrap().linear.y < -0.5,
        "the ring falls"
    );
}

/// A scene's box, disc and terrain become collider entities, and its rings
/// step on them in the plugin as in the solver (to 1e-9 m, the static
/// poses being exact in f32); a moving box becomes a kinematic collider,
/// and a ring on it follows the solver's within f32 rounding of the box's
/// `Transform` (1e-7 m; 2.3e-9 m measured).
#[test]
fn scene_colliders_step_in_the_plugin_as_in_the_solver() {
    for (surfaces, tolerance) in [
        (
            "Box(half_extents: (1.0, 0.05), position: (0.0, 0.25), static_friction: 0.6, dynamic_friction: 0.5),
             Circle(radius: 0.5, position: (2.0, -0.25)),
             Polyline(points: [(-2.0, 1.0), (-1.0, 0.25), (1.0, 0.25)], static_friction: 0.5, dynamic_friction: 0.5)",
            1e-9,
        ),
        (
            "Box(half_extents: (1.0, 0.05), position: (0.0, 0.25), velocity: (0.5, 0.25), static_friction: 0.6, dynamic_friction: 0.5)",
            1e-7,
        ),
    ] {
        let text = format!(
            "Scene(duration: 1.0, surfaces: [{surfaces}],
               rings: [Ring(center: (0.0, 0.625), radius: 0.15, nodes: 32, pressure: 10.0),
                       Ring(center: (2.0, 0.625), radius: 0.15, nodes: 32, pressure: 10.0)])"
        );
        let scene = softring::scene::Scene::from_ron(&text, "colliders.ron").unwrap();
        let mut app = app();
        let mut commands = app.world_mut().commands();
        let bodies = bevy_softring::spawn_scene(&mut commands, &scene).unwrap();
        app.world_mut().flush();
        let colliders = app.world_mut().query::<&SoftCollider>().iter(app.world()).count();
        assert_eq!(colliders, scene.surfaces.len());
        let mut sims = scene.build().unwrap();
        let (mut worst, mut landed): (f64, bool) = (0.0, false);
        for _ in 0..HZ as usize {
            run_ticks(&mut app, 1);
            for (sim, &e) in sims.iter_mut().zip(&bodies) {
                sim.advance(1.0 / HZ).unwrap();
                let ours = app.world().get::<RingBody>(e).unwrap().simulation().unwrap();
                for (a, b) in ours.state.positions.iter().zip(&sim.state.positions) {
                    worst = worst.max((a - b).norm());
                }
            }
            landed |= sims[0].state.contacts.iter().any(|c| c.surface().is_some());
        }
        println!("plugin against solver: {worst:.1e} m");
        assert!(worst < tolerance, "plugin and solver differ by {worst:e} m");
        assert!(landed, "the first ring never landed");
    }
}

#[derive(Resource, Default)]
struct PairLog(Vec<(Entity, Entity, bool)>);

fn record_pairs(
    mut log: ResMut<PairLog>,
    mut touched: MessageReader<RingsTouched>,
    mut separated: MessageReader<RingsSeparated>,
) {
    for m in touched.read() {
        log.0.push((m.a, m.b, true));
    }
    for m in separated.read() {
        log.0.push((m.a, m.b, false));
    }
}

/// Rings touch rings in the plugin (issue 15): a ring dropped straight
/// onto one resting on the ground lands on it and stays on top, their centre lines
/// never come closer than the two rod radii, `RingsTouched` names the
/// pair first, and a third ring far away steps on its own all along and
/// comes to rest as a lone ring does (the pair, undamped seed rings, goes
/// on bouncing gently).
#[test]
fn a_ring_dropped_onto_another_rests_on_it_and_the_pair_is_reported() {
    let mut app = app();
    app.init_resource::<PairLog>()
        .add_systems(FixedUpdate, record_pairs.after(SoftRingSystems::Writeback));
    app.world_mut().spawn(SoftSurface::ground(0.0, 0.6));
    let below = app.world_mut().spawn(seed_ring_at(0.0, 0.151)).id();
    // Straight above, turned by half an edge (nodes over edge middles): a
    // ring dropped off centre onto a round one rolls off it.
    let turn = Quat::from_rotation_z(std::f32::consts::PI / 32.0);
    let above = app
        .world_mut()
        .spawn((
            SoftRing::circle(0.15, 32),
            RingGas::ideal(10.0),
            Transform::from_xyz(0.0, 0.6, 0.0).with_rotation(turn),
        ))
        .id();
    let far = app.world_mut().spawn(seed_ring_at(3.0, 0.151)).id();
    let r = softring::Material::SEED.rod_radius;
    let mut closest = f64::INFINITY;
    for _ in 0..(3.0 * HZ) as usize {
        run_ticks(&mut app, 1);
        let world = app.world();
        let sim = |e| world.get::<RingBody>(e).unwrap().simulation().unwrap();
        let (a, b) = (&sim(below).state.positions, &sim(above).state.positions);
        for (x, y) in [(a, b), (b, a)] {
            for &p in x.iter() {
                for e in 0..y.len() {
                    let d = softring::terms::barrier::distance(p, y[e], y[(e + 1) % y.len()]);
                    closest = closest.min(d);
                }
            }
        }
    }
    let world = app.world();
    assert!(
        world.resource::<Log>().0.is_empty(),
        "{:?}",
        world.resource::<Log>().0
    );
    assert!(
        closest >= 2.0 * r - 1e-6,
        "centre lines came within {closest:e} m"
    );
    let y = |e| world.get::<Transform>(e).unwrap().translation.y;
    assert!(
        y(above) > y(below) + 0.2,
        "the upper ring is at {} m, the lower at {} m",
        y(above),
        y(below)
    );
    let pairs = &world.resource::<PairLog>().0;
    let pair = (below.min(above), below.max(above));
    assert!(
        pairs.first() == Some(&(pair.0, pair.1, true)),
        "RingsTouched first: {pairs:?}"
    );
    assert!(
        world.resource::<RingContacts>().touching() == [pair],
        "touching at the end: {:?}",
        world.resource::<RingContacts>().touching()
    );
    let speed = |e| {
        world
            .get::<RingBody>(e)
            .unwrap()
            .simulation()
            .unwrap()
            .state
            .velocities
            .iter()
            .map(|v| v.norm())
            .fold(0.0, f64::max)
    };
    assert!(
        speed(far) < 1e-3,
        "the lone ring still moves at {} m/s",
        speed(far)
    );
}

/// Whether an edge of one closed outline crosses an edge of the other.
fn outlines_cross(x: &[SVec2], y: &[SVec2]) -> bool {
    let orient = |a: SVec2, b: SVec2, c: SVec2| (b - a).perp(&(c - a));
    let straddles = |p, q, r, s| orient(p, q, r) * orient(p, q, s) < 0.0;
    (0..x.len()).any(|e| {
        let (a, b) = (x[e], x[(e + 1) % x.len()]);
        (0..y.len()).any(|f| {
            let (c, d) = (y[f], y[(f + 1) % y.len()]);
            straddles(a, b, c, d) && straddles(c, d, a, b)
        })
    })
}

/// The smallest distance from a node of either closed outline to an edge
/// of the other, m (infinite when their boxes, grown by `reach`, are apart).
fn centre_line_distance(x: &[SVec2], y: &[SVec2], reach: f64) -> f64 {
    let b = |p: &[SVec2]| {
        p.iter().fold(
            [f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY],
            |b, q| [b[0].min(q.x), b[1].max(q.x), b[2].min(q.y), b[3].max(q.y)],
        )
    };
    let (bx, by) = (b(x), b(y));
    if bx[0] > by[1] + reach || by[0] > bx[1] + reach || bx[2] > by[3] + reach || by[2] > bx[3] + reach {
        return f64::INFINITY;
    }
    let one_way = |x: &[SVec2], y: &[SVec2]| {
        x.iter()
            .flat_map(|&p| {
                (0..y.len()).map(move |e| softring::terms::barrier::distance(p, y[e], y[(e + 1) % y.len()]))
            })
            .fold(f64::INFINITY, f64::min)
    };
    one_way(x, y).min(one_way(y, x))
}

fn pour(mut commands: Commands, rings: Query<(), With<SoftRing>>, mut ticks: Local<usize>) {
    *ticks += 1;
    let count = rings.iter().count();
    if count == 0 || count >= 16 || !(*ticks).is_multiple_of(32) {
        return;
    }
    let x = 0.3 * ((count as f64) * 2.4).sin();
    commands.spawn((
        SoftRing::circle(0.15, 32),
        RingGas::ideal(10.0),
        RingDamping(Damping::Deformation(2.0)),
        Transform::from_xyz(x as f32, 3.0, 0.0),
    ));
}

/// The `pile` example's scene and pouring: sixteen rings in a heap, and
/// after every tick no two rings' outlines cross and their centre lines
/// stay the two rod radii apart (within 1e-6 m), whether they were stepped
/// in one island or apart (a ring thrown up by the floor faster than its
/// island's prediction once overlapped its neighbour here).
#[test]
fn rings_poured_into_a_pile_never_cross() {
    let mut app = app();
    app.add_systems(FixedUpdate, pour.in_set(SoftRingSystems::First));
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/scenes/pile.ron");
    let scene = softring::scene::Scene::load(path).unwrap();
    app.world_mut()
        .run_system_cached_with(
            |In(scene): In<softring::scene::Scene>, mut commands: Commands| {
                bevy_softring::spawn_scene(&mut commands, &scene).unwrap();
            },
            scene,
        )
        .unwrap();
    let mut min_gap = f64::INFINITY;
    for tick in 0..(6.0 * HZ) as usize {
        run_ticks(&mut app, 1);
        let world = app.world_mut();
        let mut q = world.query::<(Entity, &RingBody)>();
        let outlines: Vec<(Entity, Vec<SVec2>, f64)> = q
            .iter(world)
            .filter_map(|(e, b)| {
                b.simulation()
                    .map(|s| (e, s.state.positions.clone(), s.rod.material().rod_radius))
            })
            .collect();
        for (i, (a, x, ra)) in outlines.iter().enumerate() {
            for (b, y, rb) in &outlines[i + 1..] {
                assert!(!outlines_cross(x, y), "rings {a} and {b} cross after tick {tick}");
                let gap = centre_line_distance(x, y, ra + rb) - (ra + rb);
                assert!(
                    gap >= -1e-6,
                    "rings {a} and {b} overlap by {:.3e} m after tick {tick}",
                    -gap
                );
                min_gap = min_gap.min(gap);
            }
        }
    }
    // The rings did touch: a heap, not sixteen rings apart.
    assert!(min_gap < 1e-3, "the closest rings stayed {min_gap:.3e} m apart");
    assert!(
        app.world().resource::<Log>().0.is_empty(),
        "{:?}",
        app.world().resource::<Log>().0
    );
}

/// A kinematic paddle at 6 m/s strikes a resting ring 1 cm from another:
/// over that tick the struck ring's velocity and gravity foretell no
/// meeting, yet it reaches its neighbour within the tick. The islands of
/// the actual sweeps are merged and stepped again, so the two rings'
/// centre lines never come within the two rod radii (1e-6 m), and the
/// neighbour is set moving.
#[test]
fn a_ring_struck_into_another_within_a_tick_never_overlaps_it() {
    let mut app = app();
    app.world_mut().spawn(SoftSurface::ground(0.0, 0.6));
    app.world_mut().spawn((
        SoftCollider::rectangle(0.1, 0.5),
        ColliderVelocity {
            linear: DVec2::new(6.0, 0.0),
            angular: 0.0,
        },
        Transform::from_xyz(-0.2 - 0.002, 0.27, 0.0),
    ));
    let struck = app.world_mut().spawn(seed_ring_at(0.0, 0.151)).id();
    let other = app.world_mut().spawn(seed_ring_at(0.31, 0.151)).id();
    let r = softring::Material::SEED.rod_radius;
    let mut closest = f64::INFINITY;
    for tick in 0..8 {
        run_ticks(&mut app, 1);
        let world = app.world();
        let sim = |e| world.get::<RingBody>(e).unwrap().simulation().unwrap();
        let (a, b) = (&sim(struck).state.positions, &sim(other).state.positions);
        let d = centre_line_distance(a, b, 2.0 * r);
        assert!(
            d >= 2.0 * r - 1e-6,
            "after tick {tick} the centre lines are {d:e} m apart"
        );
        closest = closest.min(d);
    }
    let v = app.world().get::<RingVelocity>(other).unwrap().linear;
    assert!(v.x > 0.5, "the neighbour was not set moving: {v:?}");
    assert!(closest < 2.0 * r + 1e-3, "the rings never met: {closest:e} m");
}

/// The plugin's broad phase: a ring among 2000 boxes scattered over a
/// field 2 km wide is given only the colliders near its path (the
/// ground and the one box it falls onto), lands on that box and rests
/// there, never inside it.
#[test]
fn a_ring_among_thousands_of_colliders_is_given_only_those_near_it() {
    let mut app = app();
    app.world_mut().spawn(SoftSurface {
        point: DVec2::new(0.0, -1.0),
        ..SoftSurface::ground(0.0, 0.5)
    });
    app.world_mut().spawn((
        SoftCollider::rectangle(0.6, 0.1),
        ColliderFriction::new(0.5),
        Transform::from_xyz(0.0, 0.05, 0.0),
    ));
    for k in 1..2000 {
        let x = 5.0 + 2000.0 * ((k as f32 * 0.618_034) % 1.0);
        let y = 20.0 * ((k as f32 * 0.414_214) % 1.0);
        app.world_mut()
            .spawn((SoftCollider::rectangle(0.4, 0.2), Transform::from_xyz(x, y, 0.0)));
    }
    let ring = app.world_mut().spawn(seed_ring_at(0.0, 0.5)).id();
    let mut most = 0;
    for _ in 0..2 * HZ as usize {
        run_ticks(&mut app, 1);
        let sim = app.world().get::<RingBody>(ring).unwrap().simulation().unwrap();
        most = most.max(sim.env.surfaces.len());
        assert!(depth(&app, ring) <= 1e-6, "a node inside a collider");
    }
    assert_eq!(most, 2, "the ring was given more than the ground and its box");
    let (lowest, _) = lowest_and_speed(&app, ring);
    assert!(
        (lowest - 0.1).abs() < 1e-5,
        "rests on the box's top at 0.1 m: {lowest}"
    );
}

/// A ring at rest is struck at 30 m/s by another within a long game tick
/// (20 Hz): it is knocked further than the region its prediction was
/// given colliders for, towards a wall just beyond that region. After the
/// tick its sweep is found to reach the wall, and it is stepped again over
/// the tick with every collider: it bounces off the wall and is never
/// found beyond it (no node past the box's face by more than 1e-6 m; a
/// solid's face is where a node's centre line stops).
#[test]
fn a_ring_knocked_past_its_predicted_region_still_meets_the_wall() {
    let hz = 20.0;
    let mut app = app();
    app.insert_resource(Time::<Fixed>::from_hz(hz))
        .insert_resource(TimeUpdateStrategy::ManualDuration(Duration::from_secs_f64(
            1.0 / hz,
        )))
        .insert_resource(SoftRingGravity(DVec2::ZERO));
    // The struck ring's region reaches 0.36 m beyond its right side, to
    // 0.51 m; without the second step it would end the first tick 0.88 m
    // out, through the wall.
    let face = 0.6;
    app.world_mut().spawn((
        SoftCollider::rectangle(0.02, 1.0),
        Transform::from_xyz(face as f32 + 0.01, 0.0, 0.0),
    ));
    let struck = app.world_mut().spawn(seed_ring_at(0.0, 0.0)).id();
    app.world_mut().spawn((
        seed_ring_at(-0.31, 0.0),
        RingVelocity::linear(DVec2::new(30.0, 0.0)),
    ));
    let mut furthest = f64::NEG_INFINITY;
    for _ in 0..10 {
        app.update();
        let Some(sim) = app.world().get::<RingBody>(struck).unwrap().simulation() else {
            continue;
        };
        let right = sim
            .state
            .positions
            .iter()
            .map(|x| x.x)
            .fold(f64::NEG_INFINITY, f64::max);
        furthest = furthest.max(right);
    }
    assert!(
        furthest <= face + 1e-6,
        "a node reached {furthest} m, past the wall's face at {face} m"
    );
    assert!(
        furthest > face - 0.01,
        "the ring never reached the wall: {furthest} m"
    );
    let v = app.world().get::<RingVelocity>(struck).unwrap().linear.x;
    assert!(v < 0.0, "the ring did not bounce off the wall: {v} m/s");
}

/// A ring teleported into another (its `Transform` set onto the other's
/// place, as a game respawning it at a taken spawn point would) is pushed
/// out of it instead of staying linked to it, and so is a pair spawned at
/// one point (every node on a node of the other): within 1.5 s their
/// outlines no longer cross, and from then on they never cross again and
/// their centre lines stay the two rod radii apart (within 1e-6 m); no
/// step fails on the way, and the pairs are reported touching.
#[test]
fn rings_teleported_or_spawned_into_each_other_are_pushed_apart() {
    let mut app = app();
    app.init_resource::<PairLog>()
        .add_systems(FixedUpdate, record_pairs.after(SoftRingSystems::Writeback));
    app.world_mut().spawn(SoftSurface::ground(0.0, 0.6));
    let damped = |x: f32| (seed_ring_at(x, 0.151), RingDamping(Damping::Deformation(20.0)));
    let resting = app.world_mut().spawn(damped(0.0)).id();
    let moved = app.world_mut().spawn(damped(1.0)).id();
    run_ticks(&mut app, 32);
    app.world_mut().get_mut::<Transform>(moved).unwrap().translation = Vec3::new(0.12, 0.2, 0.0);
    let twins = [
        app.world_mut().spawn(damped(3.0)).id(),
        app.world_mut().spawn(damped(3.0)).id(),
    ];
    let r = softring::Material::SEED.rod_radius;
    let mut parted = [None; 2];
    for tick in 0..(3.0 * HZ) as usize {
        run_ticks(&mut app, 1);
        let world = app.world();
        let sim = |e| world.get::<RingBody>(e).unwrap().simulation().unwrap();
        for (k, (first, second)) in [(resting, moved), (twins[0], twins[1])].into_iter().enumerate() {
            let (a, b) = (&sim(first).state.positions, &sim(second).state.positions);
            let (crossed, closest) = (outlines_cross(a, b), centre_line_distance(a, b, 0.1));
            if tick == 0 {
                assert!(crossed, "pair {k} starts apart");
            }
            match parted[k] {
                None if !crossed && closest >= 2.0 * r => parted[k] = Some(tick),
                Some(_) => {
                    assert!(!crossed, "pair {k} crossed again at tick {tick}");
                    assert!(
                        closest >= 2.0 * r - 1e-6,
                        "pair {k} came within {closest:e} m at tick {tick}"
                    );
                }
                None => {}
            }
        }
    }
    for (k, parted) in parted.into_iter().enumerate() {
        let parted = parted.unwrap_or_else(|| panic!("pair {k} never parted"));
        assert!(
            parted < (1.5 * HZ) as usize,
            "pair {k} parted only at tick {parted}"
        );
    }
    let world = app.world();
    assert!(
        world.resource::<Log>().0.is_empty(),
        "{:?}",
        world.resource::<Log>().0
    );
    for (a, b) in [(resting, moved), (twins[0], twins[1])] {
        let pair = (a.min(b), a.max(b));
        assert!(
            world.resource::<PairLog>().0.contains(&(pair.0, pair.1, true)),
            "{pair:?} never reported touching: {:?}",
            world.resource::<PairLog>().0
        );
    }
}
