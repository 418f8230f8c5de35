//! A sandbox: the arrow keys roll the player's ball (ring 0, the camera
//! follows it; T toggles); click empty
//! space to spawn a ring; drag a ring with the mouse; + and − inflate and
//! deflate every ring; F changes the ground's friction; holding Q or E
//! tilts it.
//!
//! `cargo run --release --example playground` (`--headless`, `--scene
//! FILE`, `--screenshot FILE.png --frames N`).

use bevy::prelude::*;
use bevy::window::PrimaryWindow;
use bevy_softring::prelude::*;
use softring_examples::{Controls, Example, ExampleScene, PALETTE, run};

fn main() -> std::process::ExitCode {
    run(Example {
        title: "playground",
        scene: "playground.ron",
        labels: &["player", "ring", "rope"],
        follow: true,
        replay: false,
        framing: None,
        setup: |app| {
            app.init_resource::<Grab>()
                .add_systems(Update, (help, mouse, keys))
                .add_systems(FixedUpdate, (roll, drag).in_set(SoftRingSystems::First));
        },
    })
}

/// Torque the arrow keys put on the player's ball, N·m.
const TORQUE: f64 = 0.06;
/// Spring and damper of the mouse drag: N/m and N·s/m on the grabbed node.
const DRAG: (f64, f64) = (6.0, 0.3);
/// How fast Q and E tilt the ground, degrees per second (up to ±20°).
const TILT_RATE: f64 = 5.0;
/// The ground's friction settings, cycled by F.
const FRICTIONS: [f64; 4] = [0.0, 0.2, 0.6, 1.0];

/// The node the mouse holds, and where the cursor is.
#[derive(Resource, Default)]
struct Grab {
    held: Option<(Entity, usize)>,
    cursor: Option<Vec2>,
}

fn help(mut controls: ResMut<Controls>) {
    if controls.help.is_empty() {
        controls.help =
            "arrows roll the ball | click: new ring | drag a ring | + / - inflate, deflate | F friction | hold Q / E tilt".into();
    }
}

fn mouse(
    buttons: Res<ButtonInput<MouseButton>>,
    window: Query<&Window, With<PrimaryWindow>>,
    camera: Query<(&Camera, &GlobalTransform)>,
    rings: Query<(Entity, &RingNodes)>,
    mut grab: ResMut<Grab>,
    mut commands: Commands,
) {
    let (Ok(window), Ok((camera, at))) = (window.single(), camera.single()) else {
        return;
    };
    grab.cursor = window
        .cursor_position()
        .and_then(|p| camera.viewport_to_world_2d(at, p).ok());
    let Some(cursor) = grab.cursor else { return };
    if buttons.just_pressed(MouseButton::Left) {
        let p = DVec2::new(cursor.x as f64, cursor.y as f64);
        // The nearest node of a ring whose centre is within reach.
        let hit = rings
            .iter()
            .filter(|(_, n)| !n.current.is_empty())
            .filter_map(|(e, n)| {
                let reach = n
                    .current
                    .iter()
                    .map(|x| x.distance(n.current_center))
                    .fold(0.0, f64::max)
                    * 1.2;
                (n.current_center.distance(p) < reach).then(|| {
                    let (i, d) = n
                        .current
                        .iter()
                        .enumerate()
                        .map(|(i, x)| (i, x.distance(p)))
                        .fold((0, f64::INFINITY), |a, b| if b.1 < a.1 { b } else { a });
                    (e, i, d)
                })
            })
            .min_by(|a, b| a.2.total_cmp(&b.2));
        match hit {
            Some((e, i, _)) => grab.held = Some((e, i)),
            None => {
                let count = rings.iter().count();
                commands.spawn((
                    SoftRing::circle(0.12, 24),
                    RingGas::ideal(8.0),
                    RingDamping(Damping::Deformation(2.0)),
                    Transform::from_xyz(p.x as f32, p.y as f32, 0.0),
                    RingMesh::colored(PALETTE[count % PALETTE.len()]),
                ));
            }
        }
    }
    if buttons.just_released(MouseButton::Left) {
        grab.held = None;
    }
}

/// The grabbed node hangs on a damped spring to the cursor; every other
/// node of every ring is free of drag forces.
fn drag(
    mut commands: Commands,
    grab: Res<Grab>,
    bodies: Query<&RingBody>,
    mut last: Local<Option<(Entity, usize)>>,
) {
    if let Some((e, _)) = *last
        && grab.held.map(|h| h.0) != Some(e)
        && let Ok(mut ring) = commands.get_entity(e)
    {
        ring.remove::<NodeForces>();
    }
    *last = grab.held;
    let (Some((e, i)), Some(cursor)) = (grab.held, grab.cursor) else {
        return;
    };
    let Some(sim) = bodies.get(e).ok().and_then(RingBody::simulation) else {
        return;
    };
    let (Some(x), Some(v)) = (sim.state.positions.get(i), sim.state.velocities.get(i)) else {
        return;
    };
    let to = DVec2::new(cursor.x as f64 - x.x, cursor.y as f64 - x.y);
    let force = DRAG.0 * to - DRAG.1 * DVec2::new(v.x, v.y);
    commands.entity(e).insert(NodeForces(vec![(i, force)]));
}

/// Arrow keys: a torque on ring 0 as tangential forces on its nodes.
fn roll(
    input: Res<ButtonInput<KeyCode>>,
    scene: Option<Res<ExampleScene>>,
    grab: Res<Grab>,
    mut bodies: Query<&mut RingBody>,
) {
    let Some(&player) = scene.as_ref().and_then(|s| s.rings.first()) else {
        return;
    };
    if grab.held.is_some_and(|(e, _)| e == player) {
        return;
    }
    let Ok(mut body) = bodies.get_mut(player) else {
        return;
    };
    let turn = match (
        input.pressed(KeyCode::ArrowLeft),
        input.pressed(KeyCode::ArrowRight),
    ) {
        (true, false) => 1.0,
        (false, true) => -1.0,
        _ => 0.0,
    };
    let Some(sim) = body.simulation_mut() else { return };
    let c = sim.center_of_mass();
    let n = sim.rod.nodes() as f64;
    for (x, f) in sim.state.positions.iter().zip(&mut sim.state.external_forces) {
        let r = x - c;
        // τ = Σ r × f with f ⟂ r: |f| = τ / (N |r|).
        *f = turn * TORQUE / (n * r.norm_squared()) * softring::math::perp(r);
    }
}

fn keys(
    input: Res<ButtonInput<KeyCode>>,
    time: Res<Time>,
    mut rings: Query<&mut RingGas>,
    mut surfaces: Query<&mut SoftSurface>,
    mut friction: Local<usize>,
) {
    let inflate = if input.just_pressed(KeyCode::Equal) || input.just_pressed(KeyCode::NumpadAdd) {
        1.2
    } else if input.just_pressed(KeyCode::Minus) || input.just_pressed(KeyCode::NumpadSubtract) {
        1.0 / 1.2
    } else {
        1.0
    };
    if inflate != 1.0 {
        for mut gas in &mut rings {
            if let Pressure::IdealGas(p) | Pressure::Constant(p) = &mut gas.0 {
                *p = (*p * inflate).clamp(0.5, 200.0);
            }
        }
    }
    if input.just_pressed(KeyCode::KeyF) {
        *friction = (*friction + 1) % FRICTIONS.len();
        for mut s in &mut surfaces {
            s.static_friction = FRICTIONS[*friction];
            s.dynamic_friction = FRICTIONS[*friction];
        }
    }
    // The ground turns while the key is held, slowly: turning it at once
    // would put it centimetres deep into the rings away from its pivot.
    let rate = TILT_RATE.to_radians() * time.delta_secs_f64();
    let tilt = match (input.pressed(KeyCode::KeyQ), input.pressed(KeyCode::KeyE)) {
        (true, false) => rate,
        (false, true) => -rate,
        _ => 0.0,
    };
    if tilt != 0.0 {
        for mut s in &mut surfaces {
            let angle = (s.normal.to_angle() + tilt).clamp(70f64.to_radians(), 110f64.to_radians());
            s.normal = DVec2::from_angle(angle);
        }
    }
}
