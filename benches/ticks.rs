//! Rings of 32 nodes bouncing in a headless app at 64 Hz: milliseconds per
//! fixed tick for 1 … 1024 rings, on the default task pool (all cores).
//! Run with `cargo bench -p bevy_softring --bench ticks`; prints a Markdown
//! table. Each ring is the seed's (ideal gas 10 N/m), dropped from 0.3–1 m
//! with a sideways throw onto ground with friction 0.3; ticks 33–96 of the
//! run are timed (impacts included), median and mean reported; with the
//! default impulse limit (1 mN·s) and with the limit off.
//!
//! Second table: one such ring dropped onto a box among 1 to 10 000 other
//! boxes scattered over a field 2 km wide (the plugin's broad phase).
//!
//! Third table (alone with `-- --bench resting`): rings at rest on the
//! ground (settled for 2 s), awake and with `SolverSettings::sleeping` at
//! its defaults (asleep by then).

use bevy::app::{TaskPoolOptions, TaskPoolPlugin};
use bevy::prelude::*;
use bevy::time::TimeUpdateStrategy;
use bevy_softring::prelude::*;
use std::time::{Duration, Instant};

const HZ: f64 = 64.0;

fn app(rings: usize, impulse_limit: f64) -> App {
    let mut app = App::new();
    // Bevy's default pools leave compute one thread on a 2-core machine
    // (one each goes to IO and async compute); a physics-heavy app gives
    // compute every core.
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let mut pools = TaskPoolOptions::default();
    pools.compute.min_threads = cores;
    app.add_plugins((
        MinimalPlugins.set(TaskPoolPlugin {
            task_pool_options: pools,
        }),
        SoftRingPlugin::default(),
    ))
    .insert_resource(SoftRingSolver(SolverSettings {
        impulse_limit: (impulse_limit > 0.0).then_some(impulse_limit),
        ..Default::default()
    }))
    .insert_resource(Time::<Fixed>::from_hz(HZ))
    .insert_resource(TimeUpdateStrategy::ManualDuration(Duration::from_secs_f64(
        1.0 / HZ,
    )));
    app.world_mut().spawn(SoftSurface::ground(0.0, 0.3));
    for k in 0..rings {
        let x = 0.4 * (k % 32) as f64;
        let y = 0.3 + 0.7 * ((k * 7919) % 97) as f64 / 97.0;
        app.world_mut().spawn((
            SoftRing::circle(0.15, 32),
            RingGas::ideal(10.0),
            RingVelocity::linear(DVec2::new(0.5 - ((k * 31) % 11) as f64 / 10.0, -1.0)),
            Transform::from_xyz(x as f32, y as f32, 0.0),
            // The rings of a column overlap: this benchmark measures rings
            // stepped alone (as before ring–ring contact), so they do not
            // touch each other.
            RingCollision::GHOST,
        ));
    }
    app
}

fn main() {
    let quick = !std::env::args().any(|a| a == "--bench");
    // `-- --bench resting`: the third table alone.
    if std::env::args().any(|a| a == "resting") {
        return resting_table(quick);
    }
    let counts: &[usize] = if quick {
        &[1, 16]
    } else {
        &[1, 16, 64, 256, 512, 1024]
    };
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
    println!(
        "| rings | impulse limit (N·s) | ms per tick (median) | ms per tick (mean) | real-time factor ({threads} threads) | substeps accepted / rejected per ring and tick | Newton its (factorisations) per substep |"
    );
    println!("|---:|---:|---:|---:|---:|---:|---:|");
    for (&rings, limit) in counts.iter().flat_map(|r| [(r, 1e-3), (r, 0.0)]) {
        let mut app = app(rings, limit);
        for _ in 0..32 {
            fixed_tick(&mut app);
        }
        let before = totals(&mut app);
        let mut times = Vec::new();
        for _ in 0..64 {
            let t = Instant::now();
            fixed_tick(&mut app);
            times.push(t.elapsed().as_secs_f64() * 1e3);
        }
        let after = totals(&mut app);
        let ring_ticks = (rings * times.len()) as f64;
        let accepted = (after[0] - before[0]) as f64;
        let per_tick = |k: usize| (after[k] - before[k]) as f64 / ring_ticks;
        let mean = times.iter().sum::<f64>() / times.len() as f64;
        times.sort_by(f64::total_cmp);
        let median = times[times.len() / 2];
        let limit = if limit > 0.0 {
            format!("{limit:e}")
        } else {
            "off".to_string()
        };
        println!(
            "| {rings} | {limit} | {median:.2} | {mean:.2} | {:.2}× | {:.2} / {:.2} | {:.2} ({:.2}) |",
            1e3 / HZ / mean,
            per_tick(0),
            per_tick(1),
            (after[2] - before[2]) as f64 / accepted.max(1.0),
            (after[3] - before[3]) as f64 / accepted.max(1.0),
        );
    }
    println!();
    println!("| boxes | ms per tick (median) | vs one box |");
    println!("|---:|---:|---:|");
    let mut base = None;
    let sizes: &[usize] = &[1, 100, 10_000];
    for &boxes in sizes {
        let ms = among_boxes(boxes);
        let base = *base.get_or_insert(ms);
        println!("| {boxes} | {ms:.3} | {:.2} |", ms / base);
    }
    println!();
    resting_table(quick);
}

/// The third table: rings at rest, awake and asleep.
fn resting_table(quick: bool) {
    println!("| rings at rest | sleeping | ms per tick (median) | rings asleep |");
    println!("|---:|---|---:|---:|");
    for &rings in if quick { &[16][..] } else { &[64, 256, 1024][..] } {
        for sleeping in [false, true] {
            let (ms, asleep) = resting(rings, sleeping);
            let on = if sleeping { "on" } else { "off" };
            println!("| {rings} | {on} | {ms:.3} | {asleep} |");
        }
    }
}

/// `rings` seed rings (each alone) settled on the ground for 2 s, then
/// 64 ticks timed: the median ms per tick and the rings asleep at the end.
fn resting(rings: usize, sleeping: bool) -> (f64, usize) {
    let mut app = app(0, 1e-3);
    app.insert_resource(SoftRingSolver(SolverSettings {
        sleeping: sleeping.then(Sleeping::default),
        ..Default::default()
    }));
    for k in 0..rings {
        app.world_mut().spawn((
            SoftRing::circle(0.15, 32),
            RingGas::ideal(10.0),
            RingDamping(Damping::Deformation(20.0)),
            Transform::from_xyz(0.4 * k as f32, 0.152, 0.0),
        ));
    }
    for _ in 0..128 {
        fixed_tick(&mut app);
    }
    let mut times = Vec::new();
    for _ in 0..64 {
        let t = Instant::now();
        fixed_tick(&mut app);
        times.push(t.elapsed().as_secs_f64() * 1e3);
    }
    times.sort_by(f64::total_cmp);
    let mut query = app.world_mut().query::<&RingStats>();
    let asleep = query.iter(app.world()).filter(|s| s.sleeping).count();
    (times[times.len() / 2], asleep)
}

/// One ring dropped onto a box among `boxes` − 1 others scattered over a
/// field 2 km wide: ms per tick (median of ticks 33–96, landing included).
fn among_boxes(boxes: usize) -> f64 {
    let mut app = app(0, 1e-3);
    app.world_mut().spawn((
        SoftCollider::rectangle(0.6, 0.1),
        Transform::from_xyz(0.0, 0.05, 0.0),
    ));
    for k in 1..boxes {
        let x = 5.0 + 2000.0 * ((k as f32 * 0.618_034) % 1.0);
        let y = 20.0 * ((k as f32 * 0.414_214) % 1.0);
        app.world_mut()
            .spawn((SoftCollider::rectangle(0.4, 0.2), Transform::from_xyz(x, y, 0.0)));
    }
    app.world_mut().spawn((
        SoftRing::circle(0.15, 32),
        RingGas::ideal(10.0),
        RingVelocity::linear(DVec2::new(0.5, -1.0)),
        Transform::from_xyz(0.0, 0.9, 0.0),
    ));
    let mut times = Vec::new();
    for tick in 0..96 {
        let t = Instant::now();
        fixed_tick(&mut app);
        if tick >= 32 {
            times.push(t.elapsed().as_secs_f64() * 1e3);
        }
    }
    times.sort_by(f64::total_cmp);
    times[times.len() / 2]
}

/// Updates the app until one fixed tick has run.
fn fixed_tick(app: &mut App) {
    let before = app.world().resource::<Time<Fixed>>().elapsed_secs_f64();
    while app.world().resource::<Time<Fixed>>().elapsed_secs_f64() < before + 0.5 / HZ {
        app.update();
    }
}

/// Accepted substeps, rejected substeps, Newton iterations and
/// factorisations, summed over every ring.
fn totals(app: &mut App) -> [usize; 4] {
    let mut query = app.world_mut().query::<&RingStats>();
    query.iter(app.world()).fold([0; 4], |t, s| {
        [
            t[0] + s.steps_accepted,
            t[1] + s.steps_rejected,
            t[2] + s.newton_iterations,
            t[3] + s.factorizations,
        ]
    })
}
