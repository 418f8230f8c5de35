//! The examples' `--headless` mode: each example's scene runs for its
//! duration through the plugin, and its summary agrees with the `softring`
//! command's on the same scene (the plugin's 64 Hz ticks clip substeps
//! differently, so the figures agree to the tolerances below, not bit for
//! bit).

use softring::scene::Scene;
use softring_examples::{scenes_dir, simulate_headless};

#[test]
fn every_example_scene_runs_headless_like_the_command() {
    for name in [
        "bouncing_pair.ron",
        "sloped.ron",
        "damping_side_by_side.ron",
        "pressure_side_by_side.ron",
        "bouncing.ron",
        "playground.ron",
    ] {
        let scene = Scene::load(scenes_dir().join(name)).unwrap();
        let (plugin, failure) = simulate_headless(&scene).unwrap();
        assert_eq!(failure, None, "{name}");
        assert!(
            (plugin.simulated_seconds - scene.duration).abs() < 1e-9,
            "{name}: simulated {} s of {}",
            plugin.simulated_seconds,
            scene.duration
        );
        let command = softring_cli::simulate(&scene, |_, _| {}).unwrap().summary;
        assert_eq!(plugin.rings.len(), command.rings.len(), "{name}");
        for (i, (p, c)) in plugin.rings.iter().zip(&command.rings).enumerate() {
            match (p.first_contact_time, c.first_contact_time) {
                (Some(a), Some(b)) => assert!((a - b).abs() < 2e-3, "{name} ring {i}: contact {a} vs {b}"),
                (a, b) => assert_eq!(
                    a.is_some(),
                    b.is_some(),
                    "{name} ring {i}: contact {a:?} vs {b:?}"
                ),
            }
            match (p.min_area_ratio, c.min_area_ratio) {
                (Some(a), Some(b)) => assert!((a - b).abs() < 0.02, "{name} ring {i}: min A/A0 {a} vs {b}"),
                // Open rods have no area.
                (a, b) => assert_eq!(a.is_some(), b.is_some(), "{name} body {i}"),
            }
            if let (Some(a), Some(b)) = (p.max_com_height_after_contact, c.max_com_height_after_contact) {
                assert!(
                    (a - b).abs() < 0.02 * b.abs().max(0.1),
                    "{name} ring {i}: max CoM y {a} vs {b}"
                );
            }
        }
        assert!(
            plugin.newton_iterations_mean < 4.0,
            "{name}: {}",
            plugin.newton_iterations_mean
        );
    }
}

/// One settings type: a scene that sets every solver field runs the same
/// through the `softring` command and through the plugin (its ticks at the
/// scene's output interval): the plugin holds exactly the scene's
/// settings, and both take the same steps to the same end state.
#[test]
fn a_scene_setting_every_solver_field_runs_identically_in_the_command_and_the_plugin() {
    let scene = Scene::from_ron(
        "Scene(duration: 0.5, output_interval: 0.015625,
           solver: (dt_max: 4e-3, dt_min: 2e-6, impulse_limit: 2e-3, newton_tol: 1e-8,
                    newton_max_iter: 30, theta: 0.75, linear_solver: BandedLu,
                    max_contact_rounds: 10, jacobian_reuse: false, self_contact: false),
           surfaces: [HalfPlane(point: (0.0, 0.0), normal: (0.0, 1.0),
                                static_friction: 0.5, dynamic_friction: 0.4)],
           rings: [Ring(center: (0.0, 0.5), radius: 0.15, nodes: 32, pressure: 10.0,
                        velocity: (-2.5, -7.5), angular_velocity: 1.0)])",
        "every_field.ron",
    )
    .unwrap();
    let settings = scene.settings().unwrap();
    assert_ne!(settings, softring::SolverSettings::default());
    let (plugin, failure) = simulate_headless(&scene).unwrap();
    assert_eq!(failure, None);
    let command = softring_cli::simulate(&scene, |_, _| {}).unwrap();
    assert_eq!(command.failure, None);
    let command = command.summary;
    assert_eq!(plugin.steps_accepted, command.steps_accepted);
    assert_eq!(plugin.steps_rejected, command.steps_rejected);
    assert_eq!(plugin.newton_iterations_mean, command.newton_iterations_mean);
    assert_eq!(plugin.factorizations_mean, command.factorizations_mean);
    // The same steps; the clocks differ in the last bits (the plugin's
    // ticks are whole nanoseconds summed, the command's frames multiples of
    // the interval).
    let (p, c) = (&plugin.rings[0], &command.rings[0]);
    let same = |a: Option<f64>, b: Option<f64>| (a.unwrap() - b.unwrap()).abs() < 1e-12;
    assert!(same(p.first_contact_time, c.first_contact_time), "{p:?} vs {c:?}");
    assert!(same(p.min_area_ratio, c.min_area_ratio), "{p:?} vs {c:?}");
    assert!(
        same(p.max_com_height_after_contact, c.max_com_height_after_contact),
        "{p:?} vs {c:?}"
    );
}
