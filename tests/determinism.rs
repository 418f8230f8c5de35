//! Must show 3: 64 rings, one app whose compute pool has a single thread
//! and one with four, give bit-identical node positions after 2 s; with
//! the `avian` feature, 32 rings and 32 dynamic avian boxes on one thread
//! and on two (issue 16, Must show 4). Bevy's task pools are process-wide
//! (set once, by the first app), so each run is a child process of this
//! test binary with its own pools.

use bevy::app::{TaskPoolOptions, TaskPoolPlugin, TaskPoolThreadAssignmentPolicy};
use bevy::prelude::*;
use bevy::tasks::ComputeTaskPool;
use bevy::time::TimeUpdateStrategy;
use bevy_softring::prelude::*;
use std::process::Command;
use std::time::Duration;

#[cfg(feature = "avian")]
#[path = "common/pile.rs"]
mod pile;

const HZ: f64 = 64.0;
const THREADS_VAR: &str = "SOFTRING_TEST_COMPUTE_THREADS";
/// FNV-1a over the bits of `values`, from `hash`.
fn fnv(mut hash: u64, values: impl IntoIterator<Item = u64>) -> u64 {
    for bits in values {
        hash = (hash ^ bits).wrapping_mul(0x0100_0000_01b3);
    }
    hash
}

/// The bits of every node coordinate of `sim`.
fn node_bits(sim: &softring::Simulation) -> impl Iterator<Item = u64> + '_ {
    sim.state
        .positions
        .iter()
        .flat_map(|p| [p.x.to_bits(), p.y.to_bits()])
}

/// The FNV-1a start.
const FNV_START: u64 = 0xcbf2_9ce4_8422_2325;

/// An app with the plugin on a compute pool of `threads` threads, at a
/// fixed 64 Hz tick.
fn app_on(threads: usize) -> App {
    let pools = TaskPoolOptions {
        compute: TaskPoolThreadAssignmentPolicy {
            min_threads: threads,
            max_threads: threads,
            percent: 1.0,
            on_thread_spawn: None,
            on_thread_destroy: None,
        },
        ..Default::default()
    };
    let mut app = App::new();
    app.add_plugins((
        MinimalPlugins.set(TaskPoolPlugin {
            task_pool_options: pools,
        }),
        SoftRingPlugin::default(),
    ))
    .insert_resource(Time::<Fixed>::from_hz(HZ))
    .insert_resource(TimeUpdateStrategy::ManualDuration(Duration::from_secs_f64(
        1.0 / HZ,
    )));
    app
}

/// Runs the 64 rings for 2 s on a compute pool of `threads` threads;
/// returns the pool's actual thread count and a hash of every node
/// position's bits.
fn run(threads: usize) -> (usize, u64) {
    let mut app = app_on(threads);
    app.world_mut().spawn(SoftSurface::ground(0.0, 0.3));
    let rings: Vec<Entity> = (0..64)
        .map(|k| {
            // Thirty-two pairs, one above the other: each pair lands as a
            // stack (rings touching rings, stepped together).
            let x = 0.4 * (k % 32) as f32;
            let y = 0.3 + 0.35 * (k / 32) as f32 + 0.01 * (k % 5) as f32;
            let spin = (k % 7) as f64 - 3.0;
            app.world_mut()
                .spawn((
                    SoftRing::circle(0.15, 32),
                    RingGas::ideal(10.0),
                    RingVelocity {
                        linear: DVec2::ZERO,
                        angular: spin,
                    },
                    Transform::from_xyz(x, y, 0.0),
                ))
                .id()
        })
        .collect();
    while app.world().resource::<Time<Fixed>>().elapsed_secs_f64() < 2.0 - 1e-9 {
        app.update();
    }
    // FNV-1a over the bits of every coordinate, ring by ring.
    let mut hash = FNV_START;
    for &e in &rings {
        let sim = app.world().get::<RingBody>(e).unwrap().simulation().unwrap();
        assert!(
            (sim.state.time - 2.0).abs() < 1e-9,
            "ring at t = {}",
            sim.state.time
        );
        hash = fnv(hash, node_bits(sim));
    }
    (ComputeTaskPool::get().thread_num(), hash)
}

/// 32 rings and 32 dynamic avian boxes of about a ring's mass, dropped
/// into an avian arena in a checkerboard, run for 0.5 s (the pile
/// forming) on `threads` threads; returns the pool's thread count and a
/// hash of every ring node's and box pose's bits.
#[cfg(feature = "avian")]
fn run_with_avian(threads: usize) -> (usize, u64) {
    use bevy_softring::avian2d::prelude::*;
    let mut app = app_on(threads);
    app.add_plugins((TransformPlugin, PhysicsPlugins::default()));
    app.finish();
    app.cleanup();
    let (rings, boxes) = pile::spawn_rings_and_boxes(app.world_mut(), 32, 8, RigidBody::Dynamic);
    while app.world().resource::<Time<Fixed>>().elapsed_secs_f64() < 0.5 - 1e-9 {
        app.update();
    }
    let mut hash = FNV_START;
    for &e in &rings {
        let sim = app.world().get::<RingBody>(e).unwrap().simulation().unwrap();
        hash = fnv(hash, node_bits(sim));
    }
    for &e in &boxes {
        let (at, turn) = (
            app.world().get::<Position>(e).unwrap(),
            app.world().get::<Rotation>(e).unwrap(),
        );
        hash = fnv(
            hash,
            [at.0.x, at.0.y, turn.as_radians()].map(|v| v.to_bits() as u64),
        );
    }
    (ComputeTaskPool::get().thread_num(), hash)
}

/// Runs test `test` in a child process with `threads` compute threads
/// (the child's `run` prints its figures); returns them.
fn child(test: &str, threads: usize) -> (usize, String) {
    let out = Command::new(std::env::current_exe().unwrap())
        .args(["--exact", test, "--nocapture", "--test-threads=1"])
        .env(THREADS_VAR, threads.to_string())
        .output()
        .expect("run the test binary");
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "child with {threads} threads failed:\n{stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let line = stdout
        .lines()
        .find_map(|l| l.split_once("RESULT ").map(|(_, r)| r))
        .unwrap_or_else(|| panic!("no result from the child:\n{stdout}"))
        .to_string();
    let (pool, hash) = line.split_once(' ').unwrap();
    (pool.parse::<usize>().unwrap(), hash.to_string())
}

/// In a child (the thread count in [`THREADS_VAR`]): runs `run` and prints
/// its figures, returning true. In the parent: false.
fn as_child(run: impl Fn(usize) -> (usize, u64)) -> bool {
    let Ok(threads) = std::env::var(THREADS_VAR) else {
        return false;
    };
    let (pool, hash) = run(threads.parse().unwrap());
    println!("RESULT {pool} {hash:016x}");
    true
}

/// The same figures from a child on one thread and one on `many`.
fn compare(test: &str, many: usize) {
    let (one_pool, one) = child(test, 1);
    let (many_pool, more) = child(test, many);
    assert_eq!(
        one_pool, 1,
        "the single-thread run had {one_pool} compute threads"
    );
    assert_eq!(
        many_pool, many,
        "the many-thread run had {many_pool} compute threads"
    );
    assert_eq!(one, more, "thread count changed the result");
}

#[test]
fn sixty_four_rings_are_bit_identical_on_one_thread_and_on_many() {
    if !as_child(run) {
        compare("sixty_four_rings_are_bit_identical_on_one_thread_and_on_many", 4);
    }
}

#[cfg(feature = "avian")]
#[test]
fn rings_and_avian_boxes_are_bit_identical_on_one_thread_and_on_two() {
    if !as_child(run_with_avian) {
        compare(
            "rings_and_avian_boxes_are_bit_identical_on_one_thread_and_on_two",
            2,
        );
    }
}
