//! The HUD (time, dt, Newton iterations, pressure and area ratio per ring)
//! and the keys every example has: pause, single step, reset, slow motion,
//! camera tracking, debug drawing.

use super::{ExampleScene, PALETTE};
use bevy::prelude::*;
use bevy_softring::prelude::*;

/// The keys, shown at the bottom of the window.
pub const KEYS: &str =
    "Space pause | . single step (paused) | R reset | S slow motion | T camera tracking | D debug drawing";

/// HUD, keys and their state.
pub struct HudPlugin;

impl Plugin for HudPlugin {
    fn build(&self, app: &mut App) {
        app.init_resource::<Controls>()
            .add_systems(Startup, spawn_hud)
            .add_systems(Update, (keys, update_hud, spawn_ring_lines));
    }
}

/// The example-wide switches the keys flip.
#[derive(Resource, Debug, Default, Clone)]
pub struct Controls {
    /// Slow motion (a quarter of real time).
    pub slow: bool,
    /// Extra help shown under the common keys (set by an example).
    pub help: String,
}

#[derive(Component)]
struct Header;

#[derive(Component)]
struct RingLine(usize);

#[derive(Component)]
struct Help;

fn spawn_hud(mut commands: Commands) {
    let font = TextFont::from_font_size(15.0);
    commands
        .spawn((
            Node {
                position_type: PositionType::Absolute,
                top: Val::Px(8.0),
                left: Val::Px(10.0),
                flex_direction: FlexDirection::Column,
                ..default()
            },
            HudRoot,
        ))
        .with_child((
            Header,
            Text::new(""),
            font.clone(),
            TextColor(Color::srgb(0.1, 0.1, 0.1)),
        ));
    commands.spawn((
        Help,
        Text::new(KEYS),
        font,
        TextColor(Color::srgb(0.25, 0.25, 0.25)),
        Node {
            position_type: PositionType::Absolute,
            bottom: Val::Px(8.0),
            left: Val::Px(10.0),
            ..default()
        },
    ));
}

#[derive(Component)]
struct HudRoot;

/// One HUD line per ring, once the scene is spawned.
fn spawn_ring_lines(
    mut commands: Commands,
    scene: Option<Res<ExampleScene>>,
    root: Query<Entity, With<HudRoot>>,
    mut done: Local<bool>,
) {
    let (Some(scene), Ok(root)) = (scene, root.single()) else {
        return;
    };
    if *done {
        return;
    }
    *done = true;
    for i in 0..scene.rings.len() {
        let line = commands
            .spawn((
                RingLine(i),
                Text::new(""),
                TextFont::from_font_size(15.0),
                TextColor(PALETTE[i % PALETTE.len()].darker(0.15)),
            ))
            .id();
        commands.entity(root).add_child(line);
    }
}

// The HUD's three kinds of text are one ParamSet.
#[allow(clippy::type_complexity)]
fn update_hud(
    time: Res<Time<Virtual>>,
    controls: Res<Controls>,
    scene: Option<Res<ExampleScene>>,
    rings: Query<(Option<&RingGas>, &RingStats, &RingNodes)>,
    diagnostics: Res<bevy::diagnostic::DiagnosticsStore>,
    mut texts: ParamSet<(
        Query<&mut Text, With<Header>>,
        Query<(&RingLine, &mut Text)>,
        Query<&mut Text, With<Help>>,
    )>,
) {
    let Some(scene) = scene else { return };
    let state = if time.is_paused() {
        "  paused"
    } else if controls.slow {
        "  slow motion x1/4"
    } else {
        ""
    };
    // The scene's clock: the first ring's time (it restarts with a reset).
    let t = scene
        .rings
        .first()
        .and_then(|&e| rings.get(e).ok())
        .map_or(0.0, |(_, s, _)| s.time);
    if let Ok(mut text) = texts.p0().single_mut() {
        let value = |path| diagnostics.get(&path).and_then(|d| d.smoothed()).unwrap_or(0.0);
        text.0 = format!(
            "t = {t:.3} s{state}   step {:.2} ms/tick, {:.1} substeps/ring, {:.0} rejected, {:.2} Newton its/solve",
            value(SoftRingDiagnosticsPlugin::STEP_TIME),
            value(SoftRingDiagnosticsPlugin::SUBSTEPS),
            value(SoftRingDiagnosticsPlugin::REJECTIONS),
            value(SoftRingDiagnosticsPlugin::NEWTON_ITERATIONS),
        );
    }
    for (line, mut text) in &mut texts.p1() {
        let Some(Ok((gas, stats, nodes))) = scene.rings.get(line.0).map(|&e| rings.get(e)) else {
            text.0 = format!("ring {}: removed", line.0);
            continue;
        };
        let label = scene.labels.get(line.0).copied().unwrap_or("ring");
        let steps = stats.steps_accepted.max(1) as f64;
        let solver = format!(
            "dt = {:.1e} s, {:.2} Newton its/step, {} nodes",
            stats.last_dt_max,
            stats.newton_iterations as f64 / steps,
            nodes.current.len(),
        );
        // Open rods have no gas and no area.
        text.0 = match gas {
            Some(gas) => format!(
                "{label}: p = {:.2} N/m ({}), A/A0 = {:.3}, {solver}",
                stats.pressure,
                match gas.0 {
                    Pressure::None => "no gas",
                    Pressure::Constant(_) => "constant",
                    Pressure::IdealGas(_) => "ideal gas",
                },
                stats.area_ratio,
            ),
            None => format!("{label}: open rod, {solver}"),
        };
    }
    if controls.is_changed()
        && let Ok(mut text) = texts.p2().single_mut()
    {
        text.0 = if controls.help.is_empty() {
            KEYS.to_string()
        } else {
            format!("{}\n{KEYS}", controls.help)
        };
    }
}

fn keys(
    input: Res<ButtonInput<KeyCode>>,
    mut time: ResMut<Time<Virtual>>,
    mut fixed: ResMut<Time<Fixed>>,
    mut controls: ResMut<Controls>,
    mut bodies: Query<&mut RingBody>,
    mut cameras: Query<&mut CameraFollow>,
    mut debug: ResMut<SoftRingDebugConfig>,
) {
    if input.just_pressed(KeyCode::Space) {
        if time.is_paused() {
            time.unpause();
        } else {
            time.pause();
        }
    }
    if input.just_pressed(KeyCode::Period) && time.is_paused() {
        // One fixed tick runs in the next frame although time stands still.
        let tick = fixed.timestep();
        fixed.accumulate_overstep(tick);
    }
    if input.just_pressed(KeyCode::KeyR) {
        bodies.iter_mut().for_each(|mut b| b.reset());
    }
    if input.just_pressed(KeyCode::KeyS) {
        controls.slow = !controls.slow;
        time.set_relative_speed(if controls.slow { 0.25 } else { 1.0 });
    }
    if input.just_pressed(KeyCode::KeyT) {
        cameras.iter_mut().for_each(|mut c| c.enabled = !c.enabled);
    }
    if input.just_pressed(KeyCode::KeyD) {
        debug.enabled = !debug.enabled;
    }
}
