//! Scene files: the bundled scenes build, run and never let a node sink
//! into a surface; parse errors carry line and column; invalid values name
//! their field path.

use softring::scene::{Scene, SceneError};
use std::path::{Path, PathBuf};

mod common;

fn bundled() -> Vec<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/scenes");
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "ron"))
        .collect();
    v.sort();
    v
}

/// Every bundled scene, run as the command runs it (its rings in one
/// world, touching each other): no node sinks into a surface by more than
/// 1e-6 m, no two rings' edges ever cross, and their centre lines stay two
/// rod radii apart (the summary's smallest ring gap is never negative).
#[test]
fn bundled_scenes_never_sink_a_node_into_a_surface_or_cross_two_rings() {
    for path in bundled() {
        let scene = Scene::load(&path).unwrap();
        let mut world = scene.build_world().unwrap();
        let surfaces: Vec<_> = world.sims.iter().map(|s| s.env.surfaces.clone()).collect();
        let mut deepest: f64 = 0.0;
        let stats = world
            .advance(scene.duration, |i, _, state, _| {
                for s in &surfaces[i] {
                    let at = s.placement(state.time);
                    for x in &state.positions {
                        deepest = deepest.max(-s.probe(&at, *x, 0.0).distance);
                    }
                }
            })
            .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        assert!(
            deepest <= 1e-6,
            "{}: a node went {deepest:e} m deep",
            path.display()
        );
        assert!(
            stats.min_ring_gap >= 0.0,
            "{}: two rings' gap reached {:e} m",
            path.display(),
            stats.min_ring_gap
        );
        let sims = &world.sims;
        for a in 0..sims.len() {
            for b in a + 1..sims.len() {
                let ra = sims[a].rod.material().rod_radius + sims[b].rod.material().rod_radius;
                let (closest, crossed) =
                    common::ring_clearance(&sims[a].state.positions, &sims[b].state.positions);
                assert!(!crossed, "{}: rings {a} and {b} cross", path.display());
                assert!(
                    closest >= ra - 1e-6,
                    "{}: rings {a} and {b} came within {closest:e} m",
                    path.display()
                );
            }
        }
    }
}

#[test]
fn the_sloped_scene_climbs_about_three_metres_and_rolls_back() {
    let path = bundled().into_iter().find(|p| p.ends_with("sloped.ron")).unwrap();
    let scene = Scene::load(&path).unwrap();
    let mut sim = scene.build().unwrap().remove(0);
    let uphill = softring::Vec2::new(-(5f64.to_radians().cos()), 5f64.to_radians().sin());
    let start = sim.center_of_mass();
    let (mut furthest, mut t_furthest) = (0.0f64, 0.0);
    while sim.state.time < scene.duration - 1e-9 {
        sim.advance(0.05).unwrap();
        let up = (sim.center_of_mass() - start).dot(&uphill);
        if up > furthest {
            (furthest, t_furthest) = (up, sim.state.time);
        }
    }
    let end = (sim.center_of_mass() - start).dot(&uphill);
    println!("sloped: furthest {furthest:.2} m up the slope at t = {t_furthest:.2} s, {end:.2} m at the end");
    assert!(furthest > 2.0 && furthest < 4.5, "climbed {furthest} m");
    assert!(end < furthest - 0.5, "did not roll back: {end} m vs {furthest} m");
}

#[test]
fn parse_errors_name_line_and_column() {
    let err = Scene::from_ron("Scene(\n  duration: 1.0,\n  bogus: 3,\n)", "test.ron").unwrap_err();
    match &err {
        SceneError::Parse {
            file, line, column, ..
        } => {
            assert_eq!((file.as_str(), *line), ("test.ron", 3), "{err}");
            assert!(*column >= 1);
        }
        other => panic!("expected a parse error, got {other}"),
    }
    let err = Scene::from_ron("Scene(duration: )", "x.ron").unwrap_err();
    assert!(err.to_string().starts_with("x.ron:1:"), "{err}");
}

#[test]
fn invalid_values_name_their_field_path() {
    let cases = [
        (
            "rings: [Ring(center: (0.0, 1.0), radius: 0.15, nodes: 32, youngs_modulus: -1.0)]",
            "rings[0].youngs_modulus must be > 0",
        ),
        (
            "rings: [Ring(center: (0.0, 1.0), radius: 0.15, nodes: 2)]",
            "rings[0].nodes must be at least 3",
        ),
        (
            "rings: [Ring(center: (0.0, 1.0), radius: -0.15, nodes: 8)]",
            "rings[0].radius must be > 0",
        ),
        (
            "rings: [Ring(center: (0.0, 1.0), radius: 0.15, nodes: 8, density: 0.0)]",
            "rings[0].density must be > 0",
        ),
        (
            "rings: [Ring(center: (0.0, 1.0), radius: 0.15, nodes: 8, damping: Absolute(-1.0))]",
            "rings[0].damping must be >= 0",
        ),
        (
            "rings: [Ring(center: (0.0, 1.0), radius: 0.15, nodes: 8, pressure: -2.0)]",
            "rings[0].pressure must be",
        ),
        (
            "surfaces: [HalfPlane(point: (0.0, 0.0), normal: (0.0, 1.0), static_friction: -0.1)]",
            "surfaces[0].static_friction must be >= 0",
        ),
        (
            "surfaces: [HalfPlane(point: (0.0, 0.0), normal: (0.0, 0.0))]",
            "surfaces[0].normal must be > 0",
        ),
        ("solver: (dt_max: 1e-3, dt_min: 1e-2)", "solver.dt_min"),
        ("solver: (theta: 0.2)", "solver.theta must lie in [0.5, 1]"),
        (
            "rods: [OpenRod(points: [(0.0, 0.0), (0.1, 0.0), (0.2, 0.0)], clamped: [7])]",
            "rods[0] names node 7",
        ),
    ];
    for (body, expected) in cases {
        let scene = Scene::from_ron(&format!("Scene(duration: 1.0, {body})"), "t.ron").unwrap();
        let err = scene.build().unwrap_err().to_string();
        assert!(
            err.contains(expected),
            "{body}: got «{err}», expected «{expected}»"
        );
    }
    let scene = Scene::from_ron("Scene(duration: -1.0)", "t.ron").unwrap();
    assert!(
        scene
            .build()
            .unwrap_err()
            .to_string()
            .contains("duration must be > 0")
    );
}

#[test]
fn scenes_round_trip_through_ron() {
    for path in bundled() {
        let scene = Scene::load(&path).unwrap();
        let again = Scene::from_ron(&scene.to_ron(), "round-trip").unwrap();
        assert_eq!(scene, again, "{}", path.display());
    }
}
