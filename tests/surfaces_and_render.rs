//! Which surfaces a ring touches (`RingSurfaces`, a scene's
//! `rings[i].surfaces`) and, with the `render` feature, the ring mesh and
//! the following camera. Headless: MinimalPlugins, manual time.

use bevy::prelude::*;
use bevy::time::TimeUpdateStrategy;
use bevy_softring::prelude::*;
use std::time::Duration;

const HZ: f64 = 64.0;

fn app(step: f64) -> App {
    let mut app = App::new();
    app.add_plugins((MinimalPlugins, SoftRingPlugin::default()))
        .insert_resource(Time::<Fixed>::from_hz(HZ))
        .insert_resource(TimeUpdateStrategy::ManualDuration(Duration::from_secs_f64(step)));
    app
}

fn momentum_x(app: &App, ring: Entity) -> f64 {
    let sim = app.world().get::<RingBody>(ring).unwrap().simulation().unwrap();
    let m = sim.rod.masses();
    let p: f64 = m.iter().zip(&sim.state.velocities).map(|(m, v)| m * v.x).sum();
    p / sim.rod.total_mass()
}

/// The `bouncing` example's scene: two rings thrown alike, each on its own
/// coincident ground. The frictionless one keeps its horizontal velocity
/// exactly (no horizontal force acts on it); the one on μ = 0.2 is braked.
/// If either touched the other's ground, both would be braked.
#[test]
fn each_ring_touches_only_the_surfaces_it_lists() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/assets/scenes/bouncing_pair.ron");
    let scene = softring::scene::Scene::load(path).unwrap();
    let mut app = app(1.0 / HZ);
    let mut commands = app.world_mut().commands();
    let rings = bevy_softring::spawn_scene(&mut commands, &scene).unwrap();
    app.world_mut().flush();
    for _ in 0..97 {
        app.update();
    }
    let t = app.world().get::<RingStats>(rings[0]).unwrap().time;
    assert!(t > 1.4, "simulated {t} s");
    let (free, braked) = (momentum_x(&app, rings[0]), momentum_x(&app, rings[1]));
    assert!((free + 2.5).abs() < 1e-9, "frictionless ring: v_x = {free}");
    assert!(braked > -2.0, "ring on μ = 0.2: v_x = {braked}");
    let touched = app
        .world()
        .get::<RingStats>(rings[1])
        .unwrap()
        .summary
        .first_contact_time;
    assert!(touched.is_some_and(|t| (t - 0.1056).abs() < 1e-3), "{touched:?}");
    // A scene naming a surface it does not have is refused with the path.
    let bad = softring::scene::Scene::from_ron(
        "Scene(duration: 1.0, rings: [Ring(center: (0.0, 1.0), radius: 0.15, nodes: 32, surfaces: Some([1]))])",
        "bad.ron",
    )
    .unwrap();
    let err = bad.build().unwrap_err().to_string();
    assert!(
        err.contains("rings[0].surfaces[0]") && err.contains("no surface 1"),
        "{err}"
    );
}

/// Surfaces edited while the app runs reach the rings: a ring thrown
/// along frictionless ground keeps its horizontal velocity exactly; with
/// the ground's friction raised to 0.5 it is braked towards rolling at
/// half its speed (DESIGN §7.6); when its `RingSurfaces` is edited to name
/// no surface, it falls through the ground; with that ground despawned and
/// the filter removed, a new ground below catches it.
#[test]
fn surface_edits_and_filters_reach_the_rings_at_runtime() {
    let mut app = app(1.0 / HZ);
    let ground = app.world_mut().spawn(SoftSurface::ground(0.0, 0.0)).id();
    let ring = (
        SoftRing::circle(0.15, 32),
        RingGas::ideal(10.0),
        RingVelocity::linear(DVec2::new(2.0, 0.0)),
        Transform::from_xyz(0.0, 0.15, 0.0),
    );
    let ring = app.world_mut().spawn(ring).id();
    let run = |app: &mut App, ticks: usize| (0..ticks).for_each(|_| app.update());
    run(&mut app, 32);
    let v = momentum_x(&app, ring);
    assert!((v - 2.0).abs() < 1e-9, "frictionless: v_x = {v}");
    let mut surface = app.world_mut().get_mut::<SoftSurface>(ground).unwrap();
    surface.static_friction = 0.5;
    surface.dynamic_friction = 0.5;
    run(&mut app, 32);
    let v = momentum_x(&app, ring);
    assert!(v < 1.2 && v > 0.8, "braked towards rolling at 1 m/s: v_x = {v}");
    app.world_mut()
        .entity_mut(ring)
        .insert(RingSurfaces(vec![ground]));
    run(&mut app, 4);
    app.world_mut().get_mut::<RingSurfaces>(ring).unwrap().0.clear();
    run(&mut app, 16);
    let y = |app: &App| app.world().get::<Transform>(ring).unwrap().translation.y;
    assert!(
        y(&app) < -0.1,
        "fell through the ground it no longer lists: y = {}",
        y(&app)
    );
    app.world_mut().spawn(SoftSurface {
        point: DVec2::new(0.0, -3.0),
        ..SoftSurface::ground(0.0, 0.5)
    });
    app.world_mut().despawn(ground);
    app.world_mut().entity_mut(ring).remove::<RingSurfaces>();
    let (mut lowest, mut touched) = (f32::INFINITY, false);
    for _ in 0..96 {
        app.update();
        lowest = lowest.min(y(&app));
        touched |= app.world().get::<RingStats>(ring).unwrap().last_max_impulse > 0.0;
    }
    assert!(
        touched && lowest > -3.0,
        "caught by the new ground at y = −3 m: lowest centre {lowest}"
    );
}

/// The mesh holds the body (centre of mass, then the nodes) and the
/// outline band, at the nodes interpolated `overstep` of the way between
/// the last two ticks; a camera with an infinite rate sits on the ring.
#[cfg(feature = "render")]
#[test]
fn the_ring_mesh_and_the_camera_follow_the_interpolated_nodes() {
    use bevy::mesh::{Mesh2d, VertexAttributeValues};
    use bevy::sprite_render::ColorMaterial;
    // 1.37 ticks per update: the overstep fraction is rarely 0.
    let mut app = app(1.37 / HZ);
    app.add_plugins(bevy::asset::AssetPlugin::default())
        .init_asset::<Mesh>()
        .init_asset::<ColorMaterial>()
        .add_plugins(SoftRingRenderPlugin);
    let ring = app
        .world_mut()
        .spawn((
            SoftRing::circle(0.15, 32),
            RingGas::ideal(10.0),
            RingVelocity::linear(DVec2::new(1.0, 0.0)),
            Transform::from_xyz(0.0, 0.6, 0.0),
            RingMesh::default(),
        ))
        .id();
    app.world_mut().spawn(SoftSurface::ground(0.0, 0.5));
    // A rod hung from its first node, swinging: a band along its nodes.
    let rod = app
        .world_mut()
        .spawn((
            SoftRod::straight(DVec2::ZERO, DVec2::new(0.3, 0.0), 10).with_clamped([0]),
            Transform::from_xyz(1.0, 1.0, 0.0),
            RodMesh::default(),
        ))
        .id();
    let camera = app
        .world_mut()
        .spawn((
            Transform::default(),
            CameraFollow {
                rate: f32::INFINITY,
                ..CameraFollow::new(ring)
            },
        ))
        .id();
    for _ in 0..40 {
        app.update();
    }
    let world = app.world();
    let alpha = world.resource::<Time<Fixed>>().overstep_fraction_f64();
    assert!(alpha > 0.05 && alpha < 0.95, "overstep {alpha}");
    let nodes = world.get::<RingNodes>(ring).unwrap();
    assert!(nodes.previous != nodes.current, "the ring moves");
    let transform = *world.get::<Transform>(ring).unwrap();
    let handle = &world.get::<Mesh2d>(ring).expect("a mesh was attached").0;
    let mesh = world.resource::<Assets<Mesh>>().get(handle).unwrap();
    let Some(VertexAttributeValues::Float32x3(v)) = mesh.attribute(Mesh::ATTRIBUTE_POSITION) else {
        panic!("no positions");
    };
    let n = 32;
    assert_eq!(v.len(), 3 * n + 2 * n);
    assert_eq!(mesh.indices().unwrap().len(), 3 * n + 6 * n);
    let world_of = |p: [f32; 3]| transform.transform_point(Vec3::from_array(p)).truncate();
    let expect = |p: DVec2| Vec2::new(p.x as f32, p.y as f32);
    let Some(VertexAttributeValues::Float32x4(colors)) = mesh.attribute(Mesh::ATTRIBUTE_COLOR) else {
        panic!("no colours");
    };
    let style = RingMesh::default();
    let (fill, stripe) = (
        style.fill.to_linear().to_f32_array(),
        style.stripe.to_linear().to_f32_array(),
    );
    for i in 0..n {
        // Edge i's wedge: the centre and nodes i, i+1, in one colour that
        // alternates every n/8 edges (so the stripes turn with the nodes).
        assert!(world_of(v[3 * i]).distance(expect(nodes.center(alpha))) < 1e-5);
        let got = world_of(v[3 * i + 1]);
        let want = expect(nodes.interpolated(i, alpha));
        assert!(got.distance(want) < 1e-5, "node {i}: {got} vs {want}");
        let next = expect(nodes.interpolated((i + 1) % n, alpha));
        assert!(world_of(v[3 * i + 2]).distance(next) < 1e-5);
        let wanted = if (i / (n / 8)).is_multiple_of(2) {
            fill
        } else {
            stripe
        };
        assert!(colors[3 * i..3 * i + 3].iter().all(|c| *c == wanted), "wedge {i}");
        // The outline straddles the node, half its width to each side.
        let (inner, outer) = (world_of(v[3 * n + 2 * i]), world_of(v[3 * n + 1 + 2 * i]));
        assert!(((outer - inner).length() - 0.008).abs() < 1e-5);
        assert!(outer.distance(expect(nodes.center(alpha))) > inner.distance(expect(nodes.center(alpha))));
    }
    let cam = world.get::<Transform>(camera).unwrap().translation.truncate();
    assert!(
        cam.distance(expect(nodes.center(alpha))) < 1e-5,
        "camera at {cam}"
    );
    let rod_nodes = world.get::<RingNodes>(rod).unwrap();
    let rod_transform = *world.get::<Transform>(rod).unwrap();
    let handle = &world.get::<Mesh2d>(rod).expect("a rod mesh was attached").0;
    let mesh = world.resource::<Assets<Mesh>>().get(handle).unwrap();
    let Some(VertexAttributeValues::Float32x3(v)) = mesh.attribute(Mesh::ATTRIBUTE_POSITION) else {
        panic!("no positions");
    };
    assert_eq!(v.len(), 2 * 10);
    assert_eq!(mesh.indices().unwrap().len(), 6 * 9);
    let world_of = |p: [f32; 3]| rod_transform.transform_point(Vec3::from_array(p)).truncate();
    for i in 0..10 {
        let (a, b) = (world_of(v[2 * i]), world_of(v[2 * i + 1]));
        let node = expect(rod_nodes.interpolated(i, alpha));
        assert!(((a + b) / 2.0).distance(node) < 1e-5, "rod node {i}");
        assert!(((b - a).length() - 0.008).abs() < 1e-5, "band width at node {i}");
    }
}
