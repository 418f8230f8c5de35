//! The seed's bouncing ring with a live plot of the adaptive time step:
//! the largest dt of each fixed tick (what the controller allowed; left
//! axis, s, log scale from dt_min to dt_max) and the largest contact force
//! (right axis, N), over the last seconds, with a legend.
//!
//! `cargo run --release --example adaptive_timestep` (`--headless`,
//! `--scene FILE`, `--screenshot FILE.png --frames N`).

use bevy::prelude::*;
use bevy::sprite::Anchor;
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
        framing: None,
        setup: |app| {
            app.init_resource::<History>()
                .init_resource::<Labels>()
                .add_systems(Update, (record, plot, label).chain());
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
            "plot: time step per tick (left axis, log scale) and largest contact force (right axis)".into();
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

/// Colours of the two curves.
const DT_COLOR: Color = Color::srgb(0.15, 0.4, 0.85);
const FORCE_COLOR: Color = Color::srgb(0.85, 0.2, 0.2);
const AXIS_COLOR: Color = Color::srgb(0.3, 0.3, 0.3);

/// The plot's panel, m, and its scales this frame.
struct Panel {
    corner: Vec2,
    size: Vec2,
    now: f64,
    /// log10 of dt_min and dt_max.
    lo: f64,
    hi: f64,
    /// The force at the top of the panel, N.
    peak: f64,
}

impl Panel {
    fn new(framing: &Framing, scene: &ExampleScene, history: &History) -> Option<Panel> {
        let size = Vec2::new(framing.size.x * 0.8, framing.size.y * 0.3);
        let center = framing.center + Vec2::new(0.0, framing.size.y * 0.5 - size.y * 0.5);
        let &(now, ..) = history.0.back()?;
        let solver = scene.scene.solver;
        // The force axis ends on a round number above the largest force.
        let largest = history.0.iter().map(|h| h.2).fold(1e-9, f64::max);
        let step = 10f64.powf(largest.log10().floor());
        let peak = (largest / step).ceil() * step;
        Some(Panel {
            corner: center - 0.5 * size,
            size,
            now,
            lo: solver.dt_min.log10(),
            hi: solver.dt_max.log10(),
            peak,
        })
    }

    fn x(&self, t: f64) -> f32 {
        self.corner.x + self.size.x * (1.0 - ((self.now - t) / WINDOW) as f32)
    }

    fn y_dt(&self, dt: f64) -> f32 {
        let f = ((dt.log10() - self.lo) / (self.hi - self.lo)).clamp(0.0, 1.0) as f32;
        self.corner.y + self.size.y * f
    }

    fn y_force(&self, f: f64) -> f32 {
        self.corner.y + self.size.y * (f / self.peak) as f32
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
    let Some(panel) = Panel::new(&framing, &scene, &history) else {
        return;
    };
    gizmos.rect_2d(
        Isometry2d::from_translation(panel.corner + 0.5 * panel.size),
        panel.size,
        AXIS_COLOR,
    );
    let tick = 0.015 * panel.size.y;
    for k in decades(panel.lo, panel.hi) {
        let y = panel.y_dt(10f64.powi(k));
        gizmos.line_2d(
            Vec2::new(panel.corner.x, y),
            Vec2::new(panel.corner.x + tick * 2.0, y),
            DT_COLOR,
        );
    }
    for f in [0.0, 0.5, 1.0] {
        let y = panel.y_force(f * panel.peak);
        let right = panel.corner.x + panel.size.x;
        gizmos.line_2d(Vec2::new(right - tick * 2.0, y), Vec2::new(right, y), FORCE_COLOR);
    }
    let dt_line = history
        .0
        .iter()
        .map(|&(t, dt, _)| Vec2::new(panel.x(t), panel.y_dt(dt)));
    gizmos.linestrip_2d(dt_line, DT_COLOR);
    let force_line = history
        .0
        .iter()
        .map(|&(t, _, f)| Vec2::new(panel.x(t), panel.y_force(f)));
    gizmos.linestrip_2d(force_line, FORCE_COLOR);
}

/// The whole decades between 10^lo and 10^hi.
fn decades(lo: f64, hi: f64) -> impl Iterator<Item = i32> {
    (lo.ceil() as i32)..=(hi.floor() as i32)
}

/// The plot's text: axis numbers and titles, the legend.
#[derive(Resource, Default)]
struct Labels(Vec<Entity>);

/// Writes the plot's labels (world-space text, spawned once and moved with
/// the panel).
fn label(
    mut commands: Commands,
    mut labels: ResMut<Labels>,
    history: Res<History>,
    framing: Option<Res<Framing>>,
    scene: Option<Res<ExampleScene>>,
    mut texts: Query<(
        &mut Text2d,
        &mut Transform,
        &mut TextColor,
        &mut Anchor,
        &mut Visibility,
    )>,
) {
    let (Some(framing), Some(scene)) = (framing, scene) else {
        return;
    };
    let Some(panel) = Panel::new(&framing, &scene, &history) else {
        return;
    };
    // The camera shows at least `framing.size` in a 1280 × 720 window:
    // text scaled to it is as large as on screen.
    let scale = (framing.size.x / 1280.0).max(framing.size.y / 720.0);
    let gap = 6.0 * scale;
    let (left, right) = (panel.corner.x, panel.corner.x + panel.size.x);
    let (bottom, top) = (panel.corner.y, panel.corner.y + panel.size.y);
    let mut wanted: Vec<(String, Vec2, Color, Anchor)> = Vec::new();
    for k in decades(panel.lo, panel.hi) {
        let at = Vec2::new(left - gap, panel.y_dt(10f64.powi(k)));
        wanted.push((format!("1e{k}"), at, DT_COLOR, Anchor::CENTER_RIGHT));
    }
    if panel.hi.fract() != 0.0 {
        // dt_max, when not a whole decade, at the top.
        let at = Vec2::new(left - gap, top);
        let text = format!("{:.0e}", 10f64.powf(panel.hi));
        wanted.push((text, at, DT_COLOR, Anchor::CENTER_RIGHT));
    }
    for f in [0.0, 0.5, 1.0] {
        let at = Vec2::new(right + gap, panel.y_force(f * panel.peak));
        let value = f * panel.peak;
        let text = if panel.peak >= 10.0 {
            format!("{value:.0}")
        } else {
            format!("{value:.2}")
        };
        wanted.push((text, at, FORCE_COLOR, Anchor::CENTER_LEFT));
    }
    for (t, text) in [
        (WINDOW, format!("-{WINDOW} s")),
        (0.5 * WINDOW, format!("-{} s", 0.5 * WINDOW)),
        (0.0, "now".into()),
    ] {
        let at = Vec2::new(panel.x(panel.now - t), bottom - gap);
        wanted.push((text, at, AXIS_COLOR, Anchor::TOP_CENTER));
    }
    wanted.push((
        "dt (s, log scale)".into(),
        Vec2::new(left, top + gap),
        DT_COLOR,
        Anchor::BOTTOM_LEFT,
    ));
    wanted.push((
        "largest contact force (N)".into(),
        Vec2::new(right, top + gap),
        FORCE_COLOR,
        Anchor::BOTTOM_RIGHT,
    ));
    while labels.0.len() < wanted.len() {
        labels.0.push(
            commands
                .spawn((Text2d::new(""), TextFont::from_font_size(14.0)))
                .id(),
        );
    }
    for (i, &e) in labels.0.iter().enumerate() {
        let Ok((mut text, mut transform, mut color, mut anchor, mut visible)) = texts.get_mut(e) else {
            continue;
        };
        match wanted.get(i) {
            Some((t, at, c, a)) => {
                text.0.clone_from(t);
                *transform = Transform::from_translation(at.extend(5.0)).with_scale(Vec3::splat(scale));
                color.0 = *c;
                *anchor = *a;
                *visible = Visibility::Inherited;
            }
            None => *visible = Visibility::Hidden,
        }
    }
}
