//! 64 rings and 64 dynamic avian boxes (about a ring's mass each) dropped
//! in a checkerboard into an avian arena, in a headless app at 64 Hz on
//! the default task pool (all cores): milliseconds per fixed tick for the
//! whole tick, for avian's step (`PhysicsSystems::First` to `Last`) and
//! for the rest (the rings' systems, with the coupling and the steps again
//! after avian's), over the first half second (landing and piling up); beside
//! it the same scene with the boxes static. Run with
//! `cargo bench -p bevy_softring --bench avian --features avian`; prints
//! a Markdown table.

use bevy::app::{TaskPoolOptions, TaskPoolPlugin};
use bevy::prelude::*;
use bevy::time::TimeUpdateStrategy;
use bevy_softring::avian2d::prelude::*;
use bevy_softring::prelude::*;
use std::time::{Duration, Instant};

#[path = "../tests/common/pile.rs"]
mod pile;

const HZ: f64 = 64.0;

/// When avian's step of this tick began and how long it took, s.
#[derive(Resource, Default)]
struct AvianTime(Option<Instant>, f64);

fn avian_started(mut t: ResMut<AvianTime>) {
    t.0 = Some(Instant::now());
}

fn avian_ended(mut t: ResMut<AvianTime>) {
    if let Some(start) = t.0.take() {
        t.1 += start.elapsed().as_secs_f64();
    }
}

fn app(count: usize, dynamic: bool) -> App {
    let mut app = App::new();
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let mut pools = TaskPoolOptions::default();
    pools.compute.min_threads = cores;
    app.add_plugins((
        MinimalPlugins.set(TaskPoolPlugin {
            task_pool_options: pools,
        }),
        TransformPlugin,
        PhysicsPlugins::default(),
        SoftRingPlugin::default(),
    ))
    .insert_resource(Time::<Fixed>::from_hz(HZ))
    .insert_resource(TimeUpdateStrategy::ManualDuration(Duration::from_secs_f64(
        1.0 / HZ,
    )))
    .init_resource::<AvianTime>()
    .add_systems(FixedPostUpdate, avian_started.before(PhysicsSystems::First))
    .add_systems(FixedPostUpdate, avian_ended.after(PhysicsSystems::Last));
    app.finish();
    app.cleanup();
    let kind = if dynamic {
        RigidBody::Dynamic
    } else {
        RigidBody::Static
    };
    pile::spawn_rings_and_boxes(app.world_mut(), count, 16, kind);
    app
}

fn main() {
    let quick = !std::env::args().any(|a| a == "--bench");
    let (count, ticks) = if quick { (8, 16) } else { (64, 32) };
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
    println!(
        "| scene ({threads} threads) | ms per tick (median) | ms per tick (mean) | avian's step (mean) | the rest (mean) | real-time factor |"
    );
    println!("|---|---:|---:|---:|---:|---:|");
    for dynamic in [true, false] {
        let mut app = app(count, dynamic);
        let mut times = Vec::new();
        let mut avian = 0.0;
        for _ in 0..ticks {
            app.world_mut().resource_mut::<AvianTime>().1 = 0.0;
            let before = app.world().resource::<Time<Fixed>>().elapsed_secs_f64();
            let t = Instant::now();
            while app.world().resource::<Time<Fixed>>().elapsed_secs_f64() < before + 0.5 / HZ {
                app.update();
            }
            times.push(t.elapsed().as_secs_f64() * 1e3);
            avian += app.world().resource::<AvianTime>().1 * 1e3;
        }
        let mean = times.iter().sum::<f64>() / times.len() as f64;
        let avian = avian / times.len() as f64;
        times.sort_by(f64::total_cmp);
        let median = times[times.len() / 2];
        let kind = if dynamic { "dynamic" } else { "static" };
        println!(
            "| {count} rings + {count} {kind} boxes | {median:.2} | {mean:.2} | {avian:.2} | {:.2} | {:.2}× |",
            mean - avian,
            1e3 / HZ / mean,
        );
    }
}
