//! `--headless`: the scene through the plugin in a windowless app, for the
//! scene's duration, then the `softring` command's summary.

use bevy::prelude::*;
use bevy::time::TimeUpdateStrategy;
use bevy_softring::prelude::*;
use softring::AdvanceStats;
use softring::scene::Scene;
use softring::summary::{Failure, Summary};
use std::process::ExitCode;
use std::time::{Duration, Instant};

/// Fixed ticks per second (near 64 Hz, so that the ticks end exactly on
/// the scene's duration).
const HZ: f64 = 64.0;

/// Runs `scene` and prints its summary (as JSON with `json`).
pub fn run(scene: &Scene, json: bool) -> ExitCode {
    let (summary, failure) = match simulate(scene) {
        Ok(done) => done,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::FAILURE;
        }
    };
    if json {
        match serde_json::to_string(&summary) {
            Ok(text) => println!("{text}"),
            Err(e) => eprintln!("error: {e}"),
        }
    } else {
        print!("{summary}");
    }
    match failure {
        Some(f) => {
            eprintln!(
                "error: ring {} failed at t = {:.6} s: {}",
                f.ring, f.time, f.reason
            );
            ExitCode::FAILURE
        }
        None => ExitCode::SUCCESS,
    }
}

/// Runs `scene` for its duration through [`SoftRingPlugin`] in a
/// windowless app (fixed ticks near 64 Hz that end exactly on the
/// duration) and returns the summary the `softring` command prints, with
/// the first failed step if a ring's step failed (the run stops there).
pub fn simulate(scene: &Scene) -> Result<(Summary, Option<Failure>), softring::scene::SceneError> {
    let ticks = (scene.duration * HZ).ceil().max(1.0) as u32;
    let tick = Duration::from_secs_f64(scene.duration / ticks as f64);
    let mut app = App::new();
    app.add_plugins((MinimalPlugins, SoftRingPlugin::default()))
        .insert_resource(Time::<Fixed>::from_duration(tick))
        .insert_resource(TimeUpdateStrategy::ManualDuration(tick));
    let rings = {
        let world = app.world_mut();
        let mut commands = world.commands();
        let rings = bevy_softring::spawn_scene(&mut commands, scene);
        world.flush();
        rings?
    };
    let wall = Instant::now();
    let mut failure = None;
    // The first update only starts the clock; every later one is one tick.
    app.update();
    for _ in 0..ticks {
        app.update();
        let failed = app
            .world_mut()
            .resource_mut::<Messages<RingRecovered>>()
            .drain()
            .next();
        if let Some(f) = failed {
            failure = Some(Failure {
                ring: rings.iter().position(|&e| e == f.ring).unwrap_or(0),
                time: f.time,
                reason: f.reason,
            });
            break;
        }
    }
    let wall = wall.elapsed().as_secs_f64();
    let world = app.world();
    let mut stats = AdvanceStats::new();
    let mut per_ring = Vec::with_capacity(rings.len());
    let mut simulated: f64 = 0.0;
    for &ring in &rings {
        let Some(s) = world.get::<RingStats>(ring) else {
            continue;
        };
        stats.accepted += s.steps_accepted;
        stats.rejected += s.steps_rejected;
        stats.newton_iterations += s.newton_iterations;
        stats.factorizations += s.factorizations;
        stats.rounds += s.rounds;
        simulated = simulated.max(s.time);
        per_ring.push(s.summary);
    }
    Ok((Summary::new(simulated, wall, &stats, per_ring), failure))
}
