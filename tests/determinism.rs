//! Must show 3: 64 rings, one app whose compute pool has a single thread
//! and one with four, give bit-identical node positions after 2 s. Bevy's
//! task pools are process-wide (set once, by the first app), so each run
//! is a child process of this test binary with its own pools.

use bevy::app::{TaskPoolOptions, TaskPoolPlugin, TaskPoolThreadAssignmentPolicy};
use bevy::prelude::*;
use bevy::tasks::ComputeTaskPool;
use bevy::time::TimeUpdateStrategy;
use bevy_softring::prelude::*;
use std::process::Command;
use std::time::Duration;

const HZ: f64 = 64.0;
const THREADS_VAR: &str = "SOFTRING_TEST_COMPUTE_THREADS";
const TEST: &str = "sixty_four_rings_are_bit_identical_on_one_thread_and_on_many";

/// Runs the 64 rings for 2 s on a compute pool of `threads` threads;
/// returns the pool's actual thread count and a hash of every node
/// position's bits.
fn run(threads: usize) -> (usize, u64) {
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
    let mut hash: u64 = 0xcbf2_9ce4_8422_2325;
    for &e in &rings {
        let sim = app.world().get::<RingBody>(e).unwrap().simulation().unwrap();
        assert!(
            (sim.state.time - 2.0).abs() < 1e-9,
            "ring at t = {}",
            sim.state.time
        );
        for p in &sim.state.positions {
            for bits in [p.x.to_bits(), p.y.to_bits()] {
                hash = (hash ^ bits).wrapping_mul(0x0100_0000_01b3);
            }
        }
    }
    (ComputeTaskPool::get().thread_num(), hash)
}

#[test]
fn sixty_four_rings_are_bit_identical_on_one_thread_and_on_many() {
    if let Ok(threads) = std::env::var(THREADS_VAR) {
        // The child: one run, its figures on stdout for the parent.
        let (pool, hash) = run(threads.parse().unwrap());
        println!("RESULT {pool} {hash:016x}");
        return;
    }
    let child = |threads: usize| {
        let out = Command::new(std::env::current_exe().unwrap())
            .args(["--exact", TEST, "--nocapture", "--test-threads=1"])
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
    };
    let (one_pool, one) = child(1);
    let (many_pool, many) = child(4);
    assert_eq!(
        one_pool, 1,
        "the single-thread run had {one_pool} compute threads"
    );
    assert_eq!(
        many_pool, 4,
        "the many-thread run had {many_pool} compute threads"
    );
    assert_eq!(one, many, "thread count changed the result");
}
