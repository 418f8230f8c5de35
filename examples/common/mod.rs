//! The code every example shares: command line, scene loading, the window
//! app (rendered rings and surfaces, a camera that frames the scene, HUD,
//! keys), the headless run and the screenshot mode.
//!
//! An example is a [`Example`] description plus, if it needs them, its own
//! systems; `main` is `softring_examples::run(EXAMPLE)`.

mod capture;
mod headless;
mod hud;
mod scenery;

pub use headless::simulate as simulate_headless;
pub use hud::Controls;
pub use scenery::{Framing, frame_scene};

use bevy::prelude::*;
use bevy::window::WindowResolution;
use bevy_softring::prelude::*;
use clap::Parser;
use softring::scene::Scene;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// The command line every example takes.
#[derive(Parser, Debug, Clone)]
#[command(about = "A softring example (see README.md for the controls)")]
pub struct Args {
    /// Run without a window: the scene for its duration through the plugin,
    /// then print the same summary as the `softring` command.
    #[arg(long)]
    pub headless: bool,
    /// With --headless: print the summary as one JSON object.
    #[arg(long, requires = "headless")]
    pub summary_json: bool,
    /// A scene file to run instead of the example's own.
    #[arg(long, value_name = "FILE")]
    pub scene: Option<PathBuf>,
    /// Render --frames frames in a window, save a PNG of the last one, exit.
    #[arg(long, value_name = "FILE.png", conflicts_with = "headless")]
    pub screenshot: Option<PathBuf>,
    /// Frames to render before the screenshot.
    #[arg(long, default_value_t = 300)]
    pub frames: u32,
    /// Start with the debug drawing on (nodes by contact state, contact
    /// normals and forces, centre of mass and velocity; D toggles it).
    #[arg(long, conflicts_with = "headless")]
    pub debug: bool,
}

/// What makes one example.
#[derive(Clone, Copy)]
pub struct Example {
    /// Window title.
    pub title: &'static str,
    /// Its scene, a file name in `assets/scenes/`.
    pub scene: &'static str,
    /// A label per ring, shown next to it and in the HUD.
    pub labels: &'static [&'static str],
    /// Whether the camera follows ring 0 (key T toggles it).
    pub follow: bool,
    /// The region the camera shows, if not the one the scene's rings visit.
    pub framing: Option<Framing>,
    /// Start the scene over one second after its duration (the examples
    /// that replay the seed's videos); interactive ones keep running.
    pub replay: bool,
    /// Extra setup of the window app (the example's own systems).
    pub setup: fn(&mut App),
}

/// The loaded scene and its rings, for the example's systems.
#[derive(Resource, Clone)]
pub struct ExampleScene {
    /// The scene as loaded.
    pub scene: Scene,
    /// Ring entities in scene order.
    pub rings: Vec<Entity>,
    /// The example's labels.
    pub labels: &'static [&'static str],
    /// Whether it starts over after its duration.
    pub replay: bool,
}

/// Colours of the rings, in scene order.
pub const PALETTE: [Color; 6] = [
    Color::srgb(0.93, 0.42, 0.18),
    Color::srgb(0.20, 0.55, 0.90),
    Color::srgb(0.35, 0.75, 0.30),
    Color::srgb(0.85, 0.25, 0.55),
    Color::srgb(0.95, 0.75, 0.15),
    Color::srgb(0.55, 0.40, 0.85),
];

/// The directory of the bundled scenes.
pub fn scenes_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../assets/scenes")
}

/// Parses the command line and runs `example`: headless, in a window, or
/// for a screenshot.
pub fn run(example: Example) -> ExitCode {
    let args = Args::parse();
    let path = args
        .scene
        .clone()
        .unwrap_or_else(|| scenes_dir().join(example.scene));
    let scene = match Scene::load(&path) {
        Ok(scene) => scene,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::FAILURE;
        }
    };
    if args.headless {
        return headless::run(&scene, args.summary_json);
    }
    if std::env::var_os("DISPLAY").is_none() && std::env::var_os("WAYLAND_DISPLAY").is_none() {
        eprintln!("error: no display to open a window on; run with --headless to simulate without one");
        return ExitCode::FAILURE;
    }
    windowed(example, scene, &args)
}

fn windowed(example: Example, scene: Scene, args: &Args) -> ExitCode {
    // A display that cannot be opened (DISPLAY set, no server) makes winit
    // panic while the app is built, and a machine without a Vulkan (or GL)
    // driver makes the renderer panic: one line each instead of a backtrace.
    let default_hook = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        let payload = info.payload();
        let message = payload
            .downcast_ref::<String>()
            .map(String::as_str)
            .or_else(|| payload.downcast_ref::<&str>().copied());
        if message.is_some_and(|m| m.contains("Failed to build event loop")) {
            eprintln!(
                "error: cannot open a window on this display; run with --headless to simulate without one"
            );
            std::process::exit(1);
        }
        if message.is_some_and(|m| m.contains("Unable to find a GPU")) {
            eprintln!(
                "error: no GPU driver found; install one (Debian: the mesa-vulkan-drivers package gives a software Vulkan driver) or run with --headless"
            );
            std::process::exit(1);
        }
        default_hook(info);
    }));
    let mut app = App::new();
    app.add_plugins(DefaultPlugins.set(WindowPlugin {
        primary_window: Some(Window {
            title: format!("softring: {}", example.title),
            resolution: WindowResolution::new(1280, 720),
            ..default()
        }),
        ..default()
    }))
    .add_plugins((
        SoftRingPlugin::default(),
        SoftRingRenderPlugin,
        SoftRingDiagnosticsPlugin::default(),
        SoftRingDebugPlugin,
    ))
    // Off until D is pressed (`--debug` starts with it on).
    .insert_resource(SoftRingDebugConfig {
        enabled: args.debug,
        ..default()
    })
    .insert_resource(ClearColor(Color::srgb(0.96, 0.96, 0.94)))
    .insert_resource(Time::<Fixed>::from_hz(64.0))
    .insert_resource(Pending(Some((scene, example))))
    .add_systems(Startup, spawn)
    .add_systems(Update, replay)
    .add_plugins((hud::HudPlugin, scenery::SceneryPlugin));
    if let Some(path) = &args.screenshot {
        // Time moves 1/60 s per frame, however slow the renderer: the
        // screenshot shows the same moment on every machine.
        app.insert_resource(bevy::time::TimeUpdateStrategy::ManualDuration(
            std::time::Duration::from_secs_f64(1.0 / 60.0),
        ))
        .add_plugins(capture::CapturePlugin {
            path: path.clone(),
            frames: args.frames,
        });
    }
    (example.setup)(&mut app);
    match app.run() {
        AppExit::Success => ExitCode::SUCCESS,
        AppExit::Error(code) => ExitCode::from(code.get()),
    }
}

/// The scene to spawn at startup.
#[derive(Resource)]
struct Pending(Option<(Scene, Example)>);

fn spawn(mut commands: Commands, mut pending: ResMut<Pending>) {
    let Some((scene, example)) = pending.0.take() else {
        return;
    };
    let rings = match bevy_softring::spawn_scene(&mut commands, &scene) {
        Ok(rings) => rings,
        Err(e) => {
            error!("{e}");
            commands.write_message(AppExit::error());
            return;
        }
    };
    // The bodies are the scene's rings, then its rods.
    for (i, &body) in rings.iter().enumerate() {
        let color = PALETTE[i % PALETTE.len()];
        if i < scene.rings.len() {
            commands.entity(body).insert(RingMesh::colored(color));
        } else {
            commands.entity(body).insert(RodMesh::colored(color.darker(0.2)));
        }
    }
    // A tracking camera shows the ring's neighbourhood, not its whole path
    // (which is then not simulated ahead for the framing).
    let framing = match (example.follow, scene.rings.first()) {
        _ if example.framing.is_some() => example.framing.expect("just checked"),
        (true, Some(r)) => Framing {
            center: Vec2::new(r.center.0 as f32, r.center.1 as f32),
            size: Vec2::new(3.2, 1.8),
        },
        _ => frame_scene(&scene),
    };
    let mut camera = commands.spawn((
        Camera2d,
        Projection::Orthographic(OrthographicProjection {
            scaling_mode: bevy::camera::ScalingMode::AutoMin {
                min_width: framing.size.x,
                min_height: framing.size.y,
            },
            ..OrthographicProjection::default_2d()
        }),
        Transform::from_translation(framing.center.extend(0.0)),
    ));
    if example.follow
        && let Some(&first) = rings.first()
    {
        camera.insert(CameraFollow {
            horizontal_only: false,
            ..CameraFollow::new(first)
        });
    }
    commands.insert_resource(framing);
    commands.insert_resource(ExampleScene {
        rings,
        labels: example.labels,
        replay: example.replay,
        scene,
    });
}

/// Pause after the scene's duration before it starts over, s.
const REPLAY_PAUSE: f64 = 1.0;

fn replay(scene: Option<Res<ExampleScene>>, mut bodies: Query<(&mut RingBody, &RingStats)>) {
    let Some(scene) = scene.filter(|s| s.replay) else {
        return;
    };
    let over = |stats: &RingStats| stats.time >= scene.scene.duration + REPLAY_PAUSE;
    if bodies.iter().next().is_some_and(|(_, s)| over(s)) {
        bodies.iter_mut().for_each(|(mut b, _)| b.reset());
    }
}
