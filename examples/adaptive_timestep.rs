//! The seed's bouncing ring with a live plot of the adaptive time step:
//! the largest dt of each fixed tick (what the controller allowed; log
//! scale, dt_min to dt_max) and the largest contact force, over the last
//! seconds.
//!
//! `cargo run --release --example adaptive_timestep` (`--headless`,
//! `--scene FILE`, `--screenshot FILE.png --frames N`).

use bevy::prelude::*;
use bevy_softring::prelude::*;
use softring_examples::{Controls, Example, ExampleScene, Framing, run};
use std::collections::VecDeque;

fn main() -> std::process::ExitCode {
    run(Example {
        title: "adaptive time step",
        scene: "bouncing.ron",
        labels: &["seed ring"],
        follow: false,
        replay: true,
        setup: |app| {
            app.init_resource::<History>()
                .add_systems(Update, (record, plot).chain());
        },
    })
}

/// Seconds of history the plot shows.
const WINDOW: f64 = 2.5;

/// (time, largest dt, largest contact force) per fixed tick of ring 0.
#[derive(Resource, Default)]
struct History(VecDeque<(f64, f64, f64)>);

fn record(
    scene: Option<Res<ExampleScene>>,
    stats: Query<&RingStats>,
    mut history: ResMut<History>,
    mut controls: ResMut<Controls>,
) {
    let Some(s) = scene.and_then(|s| s.rings.first().and_then(|&e| stats.get(e).ok())) else {
        return;
    };
    if controls.help.is_empty() {
        controls.help =
            "plot: blue = time step per tick (log scale, dt_min to dt_max), red = largest contact force"
                .into();
    }
    let h = &mut history.0;
    if h.back().is_some_and(|&(t, ..)| s.time < t) {
        h.clear(); // the scene started over
    }
    if s.steps_accepted > 0 && h.back().is_none_or(|&(t, ..)| s.time > t) {
        h.push_back((s.time, s.last_dt_max, s.last_max_force));
    }
    while h.front().is_some_and(|&(t, ..)| t < s.time - WINDOW) {
        h.pop_front();
    }
}

fn plot(
    history: Res<History>,
    framing: Option<Res<Framing>>,
    scene: Option<Res<ExampleScene>>,
    mut gizmos: Gizmos,
) {
    let (Some(framing), Some(scene)) = (framing, scene) else {
        return;
    };
    // The panel: the upper part of the framed region.
    let size = Vec2::new(framing.size.x * 0.8, framing.size.y * 0.3);
    let center = framing.center + Vec2::new(0.0, framing.size.y * 0.5 - size.y * 0.5);
    let corner = center - 0.5 * size;
    gizmos.rect_2d(
        Isometry2d::from_translation(center),
        size,
        Color::srgb(0.3, 0.3, 0.3),
    );
    let Some(&(now, ..)) = history.0.back() else {
        return;
    };
    let solver = scene.scene.solver;
    let (lo, hi) = (solver.dt_min.log10(), solver.dt_max.log10());
    let peak = history.0.iter().map(|h| h.2).fold(1e-9, f64::max);
    let x = |t: f64| corner.x + size.x * (1.0 - ((now - t) / WINDOW) as f32);
    let dt_line = history.0.iter().map(|&(t, dt, _)| {
        let y = ((dt.max(solver.dt_min).log10() - lo) / (hi - lo)).clamp(0.0, 1.0) as f32;
        Vec2::new(x(t), corner.y + size.y * y)
    });
    gizmos.linestrip_2d(dt_line, Color::srgb(0.15, 0.4, 0.85));
    let force_line = history
        .0
        .iter()
        .map(|&(t, _, f)| Vec2::new(x(t), corner.y + size.y * (f / peak) as f32));
    gizmos.linestrip_2d(force_line, Color::srgb(0.85, 0.2, 0.2));
}
