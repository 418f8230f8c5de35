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
            let (a, b) = (p.min_area_ratio.unwrap(), c.min_area_ratio.unwrap());
            assert!((a - b).abs() < 0.02, "{name} ring {i}: min A/A0 {a} vs {b}");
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
