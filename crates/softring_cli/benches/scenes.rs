//! Every bundled scene through the command's own runner (`simulate`, the
//! code behind `softring run`): median wall time over repeated runs, real-
//! time factor, Newton iterations and factorisations per solve, each scene
//! with and without Jacobian reuse (chord iterations). Single thread. Run with
//! `cargo bench -p softring_cli --bench scenes`; prints a Markdown table.

use softring::scene::Scene;
use softring_cli::simulate;
use std::path::Path;

fn main() {
    let quick = !std::env::args().any(|a| a == "--bench");
    let runs = if quick { 1 } else { 7 };
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/scenes");
    let mut paths: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    paths.retain(|p| p.extension().is_some_and(|e| e == "ron"));
    paths.sort();
    println!(
        "| scene | simulated (s) | wall (ms, median of {runs}) | real-time factor | steps accepted / rejected | rounds/step | Newton its/solve | factorisations/solve |"
    );
    println!("|---|---:|---:|---:|---:|---:|---:|---:|");
    for (path, reuse) in paths.iter().flat_map(|p| [(p, true), (p, false)]) {
        let mut scene = Scene::load(path).unwrap();
        scene.solver.jacobian_reuse = reuse;
        let mut walls = Vec::new();
        let mut last = None;
        for _ in 0..runs {
            let run = simulate(&scene, |_, _| {}).unwrap();
            assert!(run.failure.is_none(), "{}: {:?}", path.display(), run.failure);
            walls.push(run.summary.wall_seconds);
            last = Some(run.summary);
        }
        walls.sort_by(f64::total_cmp);
        let wall = walls[walls.len() / 2];
        let s = last.unwrap();
        println!(
            "| {}{} | {:.1} | {:.1} | {:.0}× | {} / {} | {:.2} | {:.2} | {:.2} |",
            path.file_name().unwrap().to_string_lossy(),
            if reuse { "" } else { " (no reuse)" },
            s.simulated_seconds,
            1e3 * wall,
            s.simulated_seconds / wall,
            s.steps_accepted,
            s.steps_rejected,
            s.rounds_per_step,
            s.newton_iterations_mean,
            s.factorizations_mean
        );
    }
}
