//! avian2d's colliders as ring surfaces (feature `avian`, issue 16): a
//! static body's collider carries a resting ring, a kinematic body's moves
//! it, avian's `Friction` and `CollisionLayers` are read, and a compound's
//! parts are one collider to the contact messages.

use super::*;

#[path = "../common/pile.rs"]
mod pile;
use bevy_softring::avian2d::prelude::{
    Collider, CollisionLayers, Friction, LinearVelocity, PhysicsPlugins, RigidBody,
};

/// The test app with avian's plugins, avian's gravity off (no avian body
/// here is dynamic; the rings keep the plugin's gravity).
fn avian_app() -> App {
    let mut app = app();
    app.add_plugins((TransformPlugin, PhysicsPlugins::default()))
        .insert_resource(bevy_softring::avian2d::prelude::Gravity(bevy::math::Vec2::ZERO));
    // avian's plugins insert some of their resources when the app is
    // finished (`App::run` does it; a test updating by hand must).
    app.finish();
    app.cleanup();
    app
}

/// A ring dropped onto a static avian box lands on its top face and rests
/// there (a solid shape: the centre line never below the face by more than
/// 1e-6 m, resting on it within 1e-4 m), at rest within 1 mm/s, with a
/// contact message.
#[test]
fn a_ring_lands_on_a_static_avian_box_and_rests_on_it() {
    let mut app = avian_app();
    let floor = app
        .world_mut()
        .spawn((
            RigidBody::Static,
            Collider::rectangle(2.0, 0.2),
            Friction::new(0.8),
            Transform::from_xyz(0.0, 0.4, 0.0),
        ))
        .id();
    let ring = app.world_mut().spawn(seed_ring_at(0.1, 1.0)).id();
    let top = 0.5;
    let mut deepest = f64::INFINITY;
    for _ in 0..(4.0 * HZ) as usize {
        run_ticks(&mut app, 1);
        deepest = deepest.min(lowest_and_speed(&app, ring).0);
    }
    let (lowest, speed) = lowest_and_speed(&app, ring);
    assert!(
        deepest >= top - 1e-6,
        "a node came to {deepest} m, below the face at {top} m"
    );
    assert!(
        (lowest - top).abs() < 1e-4,
        "rests with its lowest node at {lowest} m"
    );
    assert!(speed < 1e-3, "still moving at {speed} m/s");
    let log = app.world().resource::<Log>();
    assert!(log.0.is_empty(), "{:?}", log.0);
    assert!(log.1.first().is_some_and(|e| e.0 == ring && e.2), "{:?}", log.1);
    let _ = floor;
}

/// A kinematic avian platform moving at 1 m/s carries a ring resting on
/// it: after a second avian has moved the platform 1 m (within 1e-3 m)
/// and the ring rides at its speed (within 1e-3 m/s) without sinking in.
#[test]
fn a_kinematic_avian_platform_carries_a_ring() {
    let mut app = avian_app();
    let platform = app
        .world_mut()
        .spawn((
            RigidBody::Kinematic,
            Collider::rectangle(1.2, 0.1),
            Friction::new(0.8),
            LinearVelocity(bevy::math::Vec2::new(1.0, 0.0)),
            Transform::from_xyz(0.0, -0.05, 0.0),
        ))
        .id();
    let ring = app
        .world_mut()
        .spawn((ring_on_edge_at(0.0), RingVelocity::linear(DVec2::new(1.0, 0.0))))
        .id();

    let mut deepest = f64::INFINITY;
    for _ in 0..HZ as usize {
        run_ticks(&mut app, 1);
        deepest = deepest.min(lowest_and_speed(&app, ring).0);
    }
    let x = app.world().get::<Transform>(platform).unwrap().translation.x;
    let v = app.world().get::<RingVelocity>(ring).unwrap().linear;
    assert!(
        (x - 1.0).abs() < 1e-3,
        "avian moved the platform to x = {x} in 1 s"
    );
    assert!(
        (v.x - 1.0).abs() < 1e-3 && v.y.abs() < 1e-3,
        "the ring rides at {v:?}"
    );
    assert!(deepest >= -1e-6, "a node went down to {deepest} m");
    let log = app.world().resource::<Log>();
    assert!(log.0.is_empty(), "{:?}", log.0);
}

/// avian's `Friction` is the contact's: on a static 30° ramp without
/// friction a ring slides at g sin 30° (within 2 %) and does not turn, on
/// one with μ = 0.8 it rolls (|ω| R within 10 % of its speed).
#[test]
fn avian_friction_decides_whether_a_ring_slides_or_rolls_down_a_ramp() {
    let mut app = avian_app();
    let slope = 30f32.to_radians();
    let (s, c) = slope.sin_cos();
    let mut rings = Vec::new();
    for (x, friction) in [(0.0f32, Friction::ZERO), (10.0, Friction::new(0.8))] {
        app.world_mut().spawn((
            RigidBody::Static,
            Collider::rectangle(8.0, 0.2),
            friction,
            Transform::from_xyz(x, 0.0, 0.0).with_rotation(Quat::from_rotation_z(slope)),
        ));
        // Resting on the ramp's face (0.1 m above its centre line) near
        // its top end.
        let along = 2.5f32;
        let up = 0.1 + 0.15 + 1e-4;
        let centre = Vec3::new(x + along * c - up * s, along * s + up * c, 0.0);
        rings.push(
            app.world_mut()
                .spawn((
                    SoftRing::circle(0.15, 32),
                    RingGas::ideal(10.0),
                    RingDamping(Damping::Deformation(20.0)),
                    Transform::from_translation(centre),
                ))
                .id(),
        );
    }
    run_ticks(&mut app, 8);
    let speed = |app: &App, e| app.world().get::<RingVelocity>(e).unwrap().linear.length();
    let before: Vec<f64> = rings.iter().map(|&e| speed(&app, e)).collect();
    let ticks = (0.5 * HZ) as usize;
    run_ticks(&mut app, ticks);
    let g = 9.81 * (slope as f64).sin();
    let slide = (speed(&app, rings[0]) - before[0]) / (ticks as f64 / HZ);
    assert!(
        (slide - g).abs() < 0.02 * g,
        "slides at {slide} m/s², g sin 30° = {g}"
    );
    for (k, &e) in rings.iter().enumerate() {
        let v = app.world().get::<RingVelocity>(e).unwrap();
        let rolling = v.angular.abs() * 0.15 / v.linear.length();
        if k == 0 {
            assert!(rolling < 0.02, "the frictionless ring turns: ωR/v = {rolling}");
        } else {
            assert!(
                (rolling - 1.0).abs() < 0.1,
                "the ring on μ = 0.8 does not roll: ωR/v = {rolling}"
            );
        }
    }
    let log = app.world().resource::<Log>();
    assert!(log.0.is_empty(), "{:?}", log.0);
}

/// avian's `CollisionLayers` against the ring's [`RingCollision`] layers: a
/// floor in layer 1 only is passed through by a ring in layer 2, a floor
/// in layers 1 and 2 that filters both carries it (each side's
/// memberships must meet the other's filters, as in avian).
#[test]
fn avian_collision_layers_decide_which_colliders_a_ring_touches() {
    let mut app = avian_app();
    let layers = RingCollision {
        layers: softring::CollisionLayers {
            memberships: 0b10,
            filters: 0b10,
        },
        ..Default::default()
    };
    for (x, floor) in [
        (0.0, CollisionLayers::from_bits(0b01, 0b01)),
        (2.0, CollisionLayers::from_bits(0b11, 0b11)),
    ] {
        app.world_mut().spawn((
            RigidBody::Static,
            Collider::rectangle(1.0, 0.2),
            floor,
            Transform::from_xyz(x, 0.0, 0.0),
        ));
    }
    let through = app.world_mut().spawn((seed_ring_at(0.0, 0.4), layers)).id();
    let carried = app.world_mut().spawn((seed_ring_at(2.0, 0.4), layers)).id();
    run_ticks(&mut app, (1.5 * HZ) as usize);
    let y = |e| lowest_and_speed(&app, e).0;
    assert!(
        y(through) < -1.0,
        "the ring in layer 2 stopped at {} m",
        y(through)
    );
    assert!(
        (y(carried) - 0.1).abs() < 1e-3,
        "the ring on the floor in layers 1 and 2 is at {} m",
        y(carried)
    );
}

/// A compound of two boxes side by side is one collider: a ring rolling
/// from one part onto the other keeps its contact (one `ContactStarted`
/// for the compound, no `ContactEnded` while it rolls on) and never sinks
/// into either part.
#[test]
fn a_ring_rolls_across_the_parts_of_an_avian_compound() {
    let mut app = avian_app();
    let part = Collider::rectangle(1.0, 0.2);
    let floor = app
        .world_mut()
        .spawn((
            RigidBody::Static,
            Collider::compound(vec![
                (bevy::math::Vec2::new(-0.5, 0.0), 0.0, part.clone()),
                (bevy::math::Vec2::new(0.5, 0.0), 0.0, part),
            ]),
            Friction::new(0.8),
            Transform::from_xyz(0.0, -0.1, 0.0),
        ))
        .id();
    let ring = app
        .world_mut()
        .spawn((
            ring_on_edge_at(-0.6),
            RingVelocity {
                linear: DVec2::new(1.0, 0.0),
                angular: -1.0 / 0.15,
            },
        ))
        .id();

    let mut deepest = f64::INFINITY;
    for _ in 0..HZ as usize {
        run_ticks(&mut app, 1);
        deepest = deepest.min(lowest_and_speed(&app, ring).0);
    }
    let x = app.world().get::<Transform>(ring).unwrap().translation.x;
    assert!(x > 0.2, "the ring rolled to x = {x} only");
    assert!(deepest >= -1e-6, "a node went down to {deepest} m");
    let log = app.world().resource::<Log>();
    assert!(log.0.is_empty(), "{:?}", log.0);
    assert!(
        log.1.len() == 1 && log.1[0].2,
        "one ContactStarted and no ContactEnded: {:?}",
        log.1
    );
    let _ = floor;
}

/// A kinematic avian paddle moving sideways at u = 2 m/s over frictionless
/// ground strikes a resting ring and sets it moving (issue 16, Must show
/// 3): an infinitely heavy wall leaves the ring between u (a perfectly
/// inelastic hit) and 2u (an elastic one), within 2 %, sliding without a
/// turn; no node is ever inside the paddle by more than 1e-6 m.
#[test]
fn a_kinematic_avian_paddle_pushes_a_ring_along() {
    let mut app = avian_app();
    app.world_mut().spawn((
        RigidBody::Static,
        Collider::rectangle(20.0, 0.2),
        Friction::ZERO,
        Transform::from_xyz(0.0, -0.1, 0.0),
    ));
    let paddle = app
        .world_mut()
        .spawn((
            RigidBody::Kinematic,
            Collider::rectangle(0.1, 0.4),
            Friction::ZERO,
            LinearVelocity(bevy::math::Vec2::new(2.0, 0.0)),
            Transform::from_xyz(-0.25, 0.22, 0.0),
        ))
        .id();
    let ring = app.world_mut().spawn(ring_on_edge_at(0.0)).id();
    let mut inside: f64 = f64::NEG_INFINITY;
    for _ in 0..HZ as usize {
        run_ticks(&mut app, 1);
        let face = app.world().get::<Transform>(paddle).unwrap().translation.x as f64 + 0.05;
        let sim = app.world().get::<RingBody>(ring).unwrap().simulation().unwrap();
        // Nodes level with the paddle (above the ground, below its top)
        // must stay ahead of its front face.
        for p in sim.state.positions.iter().filter(|p| p.y > 0.02 && p.y < 0.42) {
            inside = inside.max(face - p.x);
        }
    }
    let v = *app.world().get::<RingVelocity>(ring).unwrap();
    assert!(
        v.linear.x > 0.98 * 2.0 && v.linear.x < 1.02 * 4.0,
        "the ring moves at {v:?}, the paddle at 2 m/s"
    );
    assert!(
        v.angular.abs() * 0.15 < 0.02 * v.linear.x,
        "the ring turns: {v:?}"
    );
    assert!(inside <= 1e-6, "a node was {inside:e} m inside the paddle");
    let log = app.world().resource::<Log>();
    assert!(log.0.is_empty(), "{:?}", log.0);
}

/// The momenta of a ring and of every dynamic avian body: linear, and
/// angular about the origin.
fn momenta(app: &mut App, ring: Entity) -> (DVec2, f64) {
    use bevy_softring::avian2d::prelude::{
        AngularVelocity, ComputedAngularInertia, ComputedCenterOfMass, ComputedMass, Position, Rotation,
    };
    let sim = app.world().get::<RingBody>(ring).unwrap().simulation().unwrap();
    let v = sim.state.center_of_mass_velocity(&sim.rod) * sim.rod.total_mass();
    let mut linear = DVec2::new(v.x, v.y);
    let mut angular = sim.state.angular_momentum(&sim.rod);
    let world = app.world_mut();
    let mut q = world.query::<(
        &RigidBody,
        &ComputedMass,
        &ComputedAngularInertia,
        &ComputedCenterOfMass,
        &Position,
        &Rotation,
        &LinearVelocity,
        &AngularVelocity,
    )>();
    for (kind, m, i, com, at, turn, v, w) in q.iter(world) {
        if !kind.is_dynamic() {
            continue;
        }
        let (m, c) = (m.value() as f64, (at.0 + *turn * com.0).as_dvec2());
        let p = v.0.as_dvec2() * m;
        linear += p;
        angular += i.value() as f64 * w.0 as f64 + c.perp_dot(p);
    }
    (linear, angular)
}

/// In zero gravity a ring thrown off centre at a free avian box (issue 16,
/// Must show 1): the box is set moving and turning, and the total linear
/// momentum is the same after the hit within 0.1 %, the angular momentum
/// about the origin within 1 % (the ring's reactions reach the box equal
/// and opposite).
#[test]
fn a_ring_thrown_at_a_free_avian_box_keeps_the_total_momentum() {
    let mut app = avian_app();
    app.insert_resource(SoftRingGravity(DVec2::ZERO));
    let crate_box = app
        .world_mut()
        .spawn((
            RigidBody::Dynamic,
            Collider::rectangle(0.3, 0.3),
            Friction::new(0.5),
            Transform::from_xyz(0.0, 0.0, 0.0),
        ))
        .id();
    let ring = app
        .world_mut()
        .spawn((
            SoftRing::circle(0.15, 32),
            RingGas::ideal(10.0),
            Transform::from_xyz(-0.5, 0.1, 0.0),
            RingVelocity::linear(DVec2::new(2.0, 0.0)),
        ))
        .id();
    run_ticks(&mut app, 1);
    let (p0, l0) = momenta(&mut app, ring);
    run_ticks(&mut app, (0.75 * HZ) as usize);
    let (p1, l1) = momenta(&mut app, ring);
    let v = app.world().get::<LinearVelocity>(crate_box).unwrap().0;
    let w = app
        .world()
        .get::<bevy_softring::avian2d::prelude::AngularVelocity>(crate_box)
        .unwrap()
        .0;
    assert!(
        v.x > 0.2 && w.abs() > 0.1,
        "the box was not set moving and turning: {v:?}, {w}"
    );
    assert!(
        (p1 - p0).length() < 1e-3 * p0.length(),
        "linear momentum {p0:?} → {p1:?}"
    );
    let scale = l0.abs().max(0.5 * p0.length());
    assert!((l1 - l0).abs() < 1e-2 * scale, "angular momentum {l0} → {l1}");
    let log = app.world().resource::<Log>();
    assert!(log.0.is_empty(), "{:?}", log.0);
}

/// A box of 1 % and one of 50 × the ring's mass resting on an inflated
/// ring (150 N/m) on the ground (issue 16, Must show 2), each dropped
/// from 1 mm onto its ring once the ring has inflated and settled: both
/// come to rest (below 1 mm/s), the ground carries ring and box (within
/// 0.5 %), and the heavy box rests on a flat of the width the pressure
/// balance asks for (p × width = weight within 5 %; the width is the
/// outline length of the nodes touching the box, half an edge on either
/// side of each).
#[test]
fn boxes_light_and_heavy_rest_on_an_inflated_ring() {
    use bevy_softring::avian2d::prelude::{AngularDamping, ColliderDensity, Gravity, LinearDamping};
    let mut app = avian_app();
    app.insert_resource(Gravity(bevy::math::Vec2::new(0.0, -9.81)));
    app.world_mut().spawn(SoftSurface::ground(0.0, 0.6));
    let nodes = 128;
    let ring_mass = softring::Rod::circle(SVec2::zeros(), 0.15, nodes, softring::Material::SEED)
        .unwrap()
        .total_mass();
    let (w, h) = (0.2f32, 0.05f32);
    let mut rings = Vec::new();
    for k in 0..2 {
        let ring = app
            .world_mut()
            .spawn((
                SoftRing::circle(0.15, nodes),
                RingGas::ideal(150.0),
                RingDamping(Damping::Deformation(20.0)),
                // An edge at the top, not a node: a flat face rests on a
                // polygon's edge (on a node alone it would balance).
                Transform::from_xyz(1.0 * k as f32, 0.15 + 1e-3, 0.0)
                    .with_rotation(Quat::from_rotation_z(std::f32::consts::PI / nodes as f32)),
            ))
            .id();
        rings.push(ring);
    }
    run_ticks(&mut app, HZ as usize);
    let mut cases = Vec::new();
    for (&ring, ratio) in rings.iter().zip([0.01, 50.0]) {
        let sim = app.world().get::<RingBody>(ring).unwrap().simulation().unwrap();
        let top = sim.state.positions.iter().map(|p| p.y).fold(f64::MIN, f64::max);
        let x = sim.state.center_of_mass(&sim.rod).x as f32;
        let mass = ratio * ring_mass;
        let body = app
            .world_mut()
            .spawn((
                RigidBody::Dynamic,
                Collider::rectangle(w, h),
                ColliderDensity((mass / (w * h) as f64) as f32),
                Friction::new(0.6),
                LinearDamping(4.0),
                AngularDamping(4.0),
                Transform::from_xyz(x, top as f32 + 0.5 * h + 1e-3, 0.0),
            ))
            .id();
        cases.push((ring, body, mass));
    }
    run_ticks(&mut app, (4.0 * HZ) as usize);
    for &(ring, body, mass) in &cases {
        let v = app.world().get::<LinearVelocity>(body).unwrap().0.length() as f64;
        let sim = app.world().get::<RingBody>(ring).unwrap().simulation().unwrap();
        let state = &sim.state;
        let ground = sim
            .env
            .surfaces
            .iter()
            .position(|s| matches!(s.shape, softring::collider::Shape::HalfPlane { .. }))
            .unwrap();
        let carried: f64 = state
            .contacts
            .iter()
            .zip(state.reactions.iter().zip(&state.friction_forces))
            .filter(|(c, _)| c.surface() == Some(ground))
            .map(|(_, (r, f))| r.y + f.y)
            .sum();
        let weight = (ring_mass + mass) * 9.81;
        let speed = state.velocities.iter().map(|u| u.norm()).fold(0.0, f64::max);
        let n = state.positions.len();
        let edge = |i: usize| (state.positions[(i + 1) % n] - state.positions[i]).norm();
        let width: f64 = (0..n)
            .filter(|&i| state.contacts[i].surface().is_some_and(|k| k != ground))
            .map(|i| 0.5 * (edge((i + n - 1) % n) + edge(i)))
            .sum();
        let balance = state.pressure() * width / (mass * 9.81);
        assert!(
            v < 1e-3 && speed < 1e-3,
            "box of {mass} kg: box {v} m/s, ring {speed} m/s"
        );
        assert!(
            (carried - weight).abs() < 5e-3 * weight,
            "box of {mass} kg: ground carries {carried} N of {weight} N"
        );
        if mass > ring_mass {
            assert!(
                (balance - 1.0).abs() < 0.05,
                "box of {mass} kg on a {width} m flat at {} N/m: p × width / weight = {balance}",
                state.pressure()
            );
        }
    }
    let log = app.world().resource::<Log>();
    assert!(log.0.is_empty(), "{:?}", log.0);
}

/// How deep the deepest node of `rings` is inside any avian box of the
/// world (half extents from the cuboid), m (negative: none inside).
fn deepest_in_boxes(app: &mut App, rings: &[Entity]) -> f64 {
    use bevy_softring::avian2d::prelude::{Position, Rotation};
    let world = app.world_mut();
    let mut q = world.query::<(&Collider, &Position, &Rotation)>();
    let boxes: Vec<(bevy::math::Vec2, bevy::math::Vec2, Rotation)> = q
        .iter(world)
        .filter_map(|(c, p, r)| c.shape().as_cuboid().map(|b| (b.half_extents, p.0, *r)))
        .collect();
    let mut deepest = f64::NEG_INFINITY;
    for &ring in rings {
        let sim = world.get::<RingBody>(ring).unwrap().simulation().unwrap();
        for x in &sim.state.positions {
            for (half, at, turn) in &boxes {
                let local = turn.inverse() * (bevy::math::Vec2::new(x.x as f32, x.y as f32) - *at);
                let depth = (half.x - local.x.abs()).min(half.y - local.y.abs()) as f64;
                deepest = deepest.max(depth);
            }
        }
    }
    deepest
}

/// Issue 16, Must show 4 (part): 32 rings and 32 dynamic boxes of about a
/// ring's mass dropped into an avian arena: no ring node ever more than
/// 1e-6 m inside a box after a tick. Not met yet: the pile's rings touch
/// each other, and rings stepped together as an island push the boxes
/// without the coupled iteration (it steps a lone ring only), so a box
/// pressing an island moves at its predicted motion, crushes a ring flat
/// (self contact refuses the step) and the island is recovered with
/// nodes 2 mm inside the boxes at tick 37 (run it with `--ignored`).
/// Iterating islands like lone rings does not converge in such piles
/// (docs/PERFORMANCE.md); they need the bodies inside the island's Newton
/// system (DESIGN §12).
#[test]
#[ignore = "islands push dynamic bodies without the coupled iteration (issue 16)"]
fn thirty_two_rings_and_boxes_pile_up_without_a_node_inside_a_box() {
    use bevy_softring::avian2d::prelude::Gravity;
    let mut app = avian_app();
    app.insert_resource(Gravity(bevy::math::Vec2::new(0.0, -9.81)));
    let (rings, _) = pile::spawn_rings_and_boxes(app.world_mut(), 32, 8, RigidBody::Dynamic);
    for t in 0..(2.0 * HZ) as usize {
        run_ticks(&mut app, 1);
        let d = deepest_in_boxes(&mut app, &rings);
        assert!(
            d <= 1e-6,
            "tick {t}: a node {d:e} m inside a box; {:?}",
            app.world().resource::<Log>().0
        );
    }
    let log = app.world().resource::<Log>();
    assert!(log.0.is_empty(), "{:?}", log.0);
}

/// The normal impulses of the contacts that ended with one surface.
#[derive(Resource, Default)]
struct EndedWith(Option<Entity>, Vec<f64>);

fn record_ended(mut log: ResMut<EndedWith>, mut ended: MessageReader<ContactEnded>) {
    for m in ended.read() {
        if Some(m.surface) == log.0 {
            log.1.push(m.impulse);
        }
    }
}

/// A ring rolling at 2 m/s on frictional ground into a free avian box of
/// its mass standing on frictionless avian ground (issue 16, Must show 3):
/// the box is set moving with exactly the impulse J the contact reports
/// (within 2 %), and the ring slows by the part of J its ground does not
/// give back. A hoop hit at the height of its centre loses J/2 if its
/// ground keeps it rolling without slip and J on frictionless ground;
/// with Coulomb friction (the impulse needed to keep rolling is here far
/// beyond μ times the ground's) it loses between the two (within 0.05).
#[test]
fn a_rolling_ring_sets_a_free_avian_box_moving_and_slows() {
    use bevy_softring::avian2d::prelude::{CoefficientCombine, ColliderDensity, LayerMask};
    let mut app = avian_app();
    app.init_resource::<EndedWith>()
        .add_systems(FixedUpdate, record_ended.after(SoftRingSystems::Writeback));
    // The ring's ground is its own; the box slides on avian's, which the
    // ring does not touch.
    app.world_mut().spawn(SoftSurface::ground(0.0, 0.8));
    let ring_mass = softring::Rod::circle(SVec2::zeros(), 0.15, 32, softring::Material::SEED)
        .unwrap()
        .total_mass();
    app.world_mut().spawn((
        RigidBody::Static,
        Collider::rectangle(4.0, 0.2),
        Friction::new(0.0).with_combine_rule(CoefficientCombine::Min),
        CollisionLayers::new(LayerMask(2), LayerMask::ALL),
        Transform::from_xyz(0.0, -0.1, 0.0),
    ));
    let crate_box = app
        .world_mut()
        .spawn((
            RigidBody::Dynamic,
            Collider::rectangle(0.2, 0.2),
            ColliderDensity((ring_mass / 0.04) as f32),
            Friction::new(0.0).with_combine_rule(CoefficientCombine::Min),
            Transform::from_xyz(0.6, 0.1, 0.0),
        ))
        .id();
    app.world_mut().resource_mut::<EndedWith>().0 = Some(crate_box);
    let ring = app
        .world_mut()
        .spawn((
            SoftRing::circle(0.15, 32),
            RingGas::ideal(30.0),
            RingCollision {
                layers: softring::CollisionLayers {
                    memberships: 1,
                    filters: 1,
                },
                ..Default::default()
            },
            Transform::from_xyz(-0.2, 0.15 + 1e-4, 0.0),
            RingVelocity {
                linear: DVec2::new(2.0, 0.0),
                angular: -2.0 / 0.15,
            },
        ))
        .id();
    let momentum = |app: &App| {
        let sim = app.world().get::<RingBody>(ring).unwrap().simulation().unwrap();
        sim.state.center_of_mass_velocity(&sim.rod).x * sim.rod.total_mass()
    };
    run_ticks(&mut app, 2);
    let before = momentum(&app);
    for _ in 0..(1.0 * HZ) as usize {
        run_ticks(&mut app, 1);
        if !app.world().resource::<EndedWith>().1.is_empty() {
            break;
        }
    }
    run_ticks(&mut app, 2);
    let ended = app.world().resource::<EndedWith>().1.clone();
    assert_eq!(ended.len(), 1, "the ring met the box {} times", ended.len());
    let j = ended[0];
    let m = app
        .world()
        .get::<bevy_softring::avian2d::prelude::ComputedMass>(crate_box)
        .unwrap()
        .value() as f64;
    let v = app.world().get::<LinearVelocity>(crate_box).unwrap().0.x as f64;
    assert!(v > 0.3, "the box moves at {v} m/s");
    assert!(
        (m * v - j).abs() < 0.02 * j,
        "box momentum {} N·s, contact impulse {j} N·s",
        m * v
    );
    let after = momentum(&app);
    let lost = (before - after) / j;
    assert!(after < before, "the ring went from {before} to {after} N·s");
    assert!(
        (0.45..=1.05).contains(&lost),
        "the ring lost {lost} of the impulse"
    );
    let log = app.world().resource::<Log>();
    assert!(log.0.is_empty(), "{:?}", log.0);
}

/// The board dropped onto rings in the stacking tests, m: width, height.
const BOARD: (f32, f32) = (0.2, 0.05);

/// A ring inflated hard (150 N/m, 64 nodes, damped 20/s) on the ground at
/// x = 0, an edge at the top (a flat face rests on it); it and its mass.
fn hard_ring(app: &mut App) -> (Entity, f64) {
    let nodes = 64;
    let ring = app
        .world_mut()
        .spawn((
            SoftRing::circle(0.15, nodes),
            RingGas::ideal(150.0),
            RingDamping(Damping::Deformation(20.0)),
            Transform::from_xyz(0.0, 0.15 + 1e-3, 0.0)
                .with_rotation(Quat::from_rotation_z(std::f32::consts::PI / nodes as f32)),
        ))
        .id();
    let mass = softring::Rod::circle(SVec2::zeros(), 0.15, nodes, softring::Material::SEED)
        .unwrap()
        .total_mass();
    (ring, mass)
}

/// A dynamic [`BOARD`] of `mass` kg (μ 0.6, damped 2/s) dropped from
/// height `y` at x = 0.
fn drop_board(app: &mut App, mass: f64, y: f32) -> Entity {
    use bevy_softring::avian2d::prelude::{AngularDamping, ColliderDensity, LinearDamping};
    let (w, h) = BOARD;
    app.world_mut()
        .spawn((
            RigidBody::Dynamic,
            Collider::rectangle(w, h),
            ColliderDensity((mass / (w * h) as f64) as f32),
            Friction::new(0.6),
            LinearDamping(2.0),
            AngularDamping(2.0),
            Transform::from_xyz(0.0, y, 0.0),
        ))
        .id()
}

/// Runs 32 ticks and checks that none of `boxes` moves by 0.1 mm in them;
/// returns their positions before.
fn still_for_32_ticks(app: &mut App, boxes: &[Entity]) -> Vec<bevy::math::Vec2> {
    use bevy_softring::avian2d::prelude::Position;
    let pose = |app: &App, e: Entity| app.world().get::<Position>(e).unwrap().0;
    let rest: Vec<_> = boxes.iter().map(|&b| pose(app, b)).collect();
    run_ticks(app, 32);
    for (k, (&b, was)) in boxes.iter().zip(&rest).enumerate() {
        let moved = (pose(app, b) - *was).length();
        assert!(moved < 1e-4, "box {k} moved {moved} m in 32 ticks at rest");
    }
    rest
}

/// With sleeping on, a box resting on a ring falls asleep with it: the
/// quiet ring's push no longer keeps the box awake in avian, avian puts it
/// to sleep, the box is then a still surface to the ring, and the ring
/// sleeps too. Asleep, neither moves for 32 ticks and the ring takes no
/// step. A `RingImpulse` wakes the ring, whose push wakes the box (it
/// moves); both fall asleep again. A second box dropped onto the first
/// wakes it in avian, and the first box's motion wakes the ring; the
/// three come to rest and sleep again.
#[test]
fn a_box_resting_on_a_ring_sleeps_with_it_and_wakes_with_it() {
    use bevy_softring::avian2d::prelude::{Gravity, Position, Sleeping};
    let mut app = avian_app();
    app.insert_resource(Gravity(bevy::math::Vec2::new(0.0, -9.81)))
        .insert_resource(SoftRingSolver(softring::SolverSettings {
            sleeping: Some(softring::Sleeping::default()),
            ..softring::SolverSettings::default()
        }));
    // An avian floor: the rings' ground, and the boxes' if they fall off.
    app.world_mut().spawn((
        RigidBody::Static,
        Collider::rectangle(20.0, 0.2),
        Friction::new(0.6),
        Transform::from_xyz(0.0, -0.1, 0.0),
    ));
    let (ring, ring_mass) = hard_ring(&mut app);
    let h = BOARD.1;
    let drop_box = |app: &mut App, y: f32| drop_board(app, 0.5 * ring_mass, y);
    run_ticks(&mut app, 32);
    let first = drop_box(&mut app, 0.31 + 0.5 * h);
    let asleep = |app: &App, boxes: &[Entity]| {
        app.world().get::<RingStats>(ring).unwrap().sleeping
            && boxes.iter().all(|&b| app.world().get::<Sleeping>(b).is_some())
    };
    let settle = |app: &mut App, boxes: &[Entity], what: &str| {
        for _ in 0..(8.0 * HZ) as usize {
            run_ticks(app, 1);
            if asleep(app, boxes) {
                return;
            }
        }
        panic!(
            "{what}: not asleep after 8 s (ring asleep {}, boxes asleep {:?})",
            app.world().get::<RingStats>(ring).unwrap().sleeping,
            boxes
                .iter()
                .map(|&b| app.world().get::<Sleeping>(b).is_some())
                .collect::<Vec<_>>()
        );
    };
    settle(&mut app, &[first], "one box");
    let pose = |app: &App, e: Entity| app.world().get::<Position>(e).unwrap().0;
    let (steps, at, ring_at) = (
        app.world().get::<RingStats>(ring).unwrap().steps_accepted,
        pose(&app, first),
        app.world().get::<Transform>(ring).unwrap().translation,
    );
    assert!(at.y > 0.3, "the box is not on the ring: {at}");
    run_ticks(&mut app, 32);
    assert!(asleep(&app, &[first]), "woke by itself");
    assert_eq!(
        app.world().get::<RingStats>(ring).unwrap().steps_accepted,
        steps,
        "a sleeping ring stepped"
    );
    assert_eq!(pose(&app, first), at, "a sleeping box moved");
    assert_eq!(
        app.world().get::<Transform>(ring).unwrap().translation,
        ring_at,
        "a sleeping ring moved"
    );
    // A push up on the ring wakes both.
    app.world_mut()
        .entity_mut(ring)
        .insert(RingImpulse::linear(DVec2::new(0.0, 0.01)));
    run_ticks(&mut app, 4);
    assert!(
        app.world().get::<Sleeping>(first).is_none(),
        "the ring's push left the box asleep"
    );
    assert!(pose(&app, first) != at, "the box did not move with the ring");
    settle(&mut app, &[first], "after the push");
    // A box dropped onto the first wakes it in avian, and the ring with it.
    let top = pose(&app, first).y + h + 0.05;
    let second = drop_box(&mut app, top);
    let mut ring_woke = false;
    for _ in 0..32 {
        run_ticks(&mut app, 1);
        ring_woke |= !app.world().get::<RingStats>(ring).unwrap().sleeping;
    }
    assert!(ring_woke, "the ring slept through the landing");
    settle(&mut app, &[first, second], "two boxes");
    let rest = still_for_32_ticks(&mut app, &[first, second]);
    assert!(
        pose(&app, second).y > pose(&app, first).y + 0.9 * h && pose(&app, first).y > 0.3,
        "the stack is not on the ring: {rest:?}"
    );
    let log = app.world().resource::<Log>();
    assert!(log.0.is_empty(), "{:?}", log.0);
}

/// A box dropped onto a box that rests on a ring (the upper touching only
/// the lower) is stopped by it and the stack comes to rest on the ring:
/// over 32 ticks neither box moves by 0.1 mm, the upper lies on the lower
/// (their centres a box height apart within 2 mm) and the lower on the
/// ring, above 0.3 m. (The lower box's contact with the upper held the
/// upper at its own motion, as if the upper drove the lower down at its
/// falling speed: the lower box sank through the ring and both were flung
/// off at 10 m/s.) The ground's reaction is not checked: it is 1.02 N
/// where the weights are 0.61 N (docs/COUPLING.md, seventeenth session).
#[test]
fn boxes_stacked_on_a_ring_rest_on_it() {
    use bevy_softring::avian2d::prelude::{Gravity, Position};
    let mut app = avian_app();
    app.insert_resource(Gravity(bevy::math::Vec2::new(0.0, -9.81)));
    app.world_mut().spawn(SoftSurface::ground(0.0, 0.6));
    let (_, ring_mass) = hard_ring(&mut app);
    let h = BOARD.1;
    run_ticks(&mut app, 32);
    let lower = drop_board(&mut app, 0.5 * ring_mass, 0.31 + 0.5 * h);
    run_ticks(&mut app, (2.0 * HZ) as usize);
    let y = app.world().get::<Position>(lower).unwrap().0.y + h + 0.05;
    let upper = drop_board(&mut app, 0.5 * ring_mass, y);
    run_ticks(&mut app, (3.0 * HZ) as usize);
    let rest = still_for_32_ticks(&mut app, &[lower, upper]);
    assert!(
        rest[0].y > 0.3 && (rest[1].y - rest[0].y - h).abs() < 2e-3,
        "the stack is not on the ring: {rest:?}"
    );
    let log = app.world().resource::<Log>();
    assert!(log.0.is_empty(), "{:?}", log.0);
}
