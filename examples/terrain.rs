//! Rings in a world of colliders: the seed's ring rolls over hilly
//! polyline terrain, one rides an elevator (a kinematic box turned around
//! at the top and the bottom by this example), one is dropped into a bin
//! onto a turning paddle, and one runs round the inside of a loop.
//!
//! `cargo run --release --example terrain` (`--headless`, `--scene FILE`,
//! `--screenshot FILE.png --frames N`).

use bevy::prelude::*;
use bevy_softring::prelude::*;
use softring_examples::{Example, run};

fn main() -> std::process::ExitCode {
    run(Example {
        title: "terrain: hills, an elevator, a paddle and a loop",
        scene: "terrain.ron",
        labels: &["hills", "elevator", "paddle", "loop"],
        follow: false,
        replay: false,
        framing: None,
        setup: |app| {
            app.add_systems(Startup, spawn_elevator)
                .add_systems(FixedUpdate, elevator.in_set(SoftRingSystems::First));
        },
    })
}

/// The elevator's travel: it turns around below `BOTTOM` and above `TOP`, m.
const BOTTOM: f32 = 0.1;
/// See [`BOTTOM`].
const TOP: f32 = 1.1;

/// The elevator under the blue ring: a kinematic box going up at 0.35 m/s.
fn spawn_elevator(mut commands: Commands) {
    commands.spawn((
        SoftCollider::rectangle(0.7, 0.08),
        ColliderFriction::new(0.8),
        ColliderVelocity {
            linear: DVec2::new(0.0, 0.35),
            angular: 0.0,
        },
        Transform::from_xyz(0.4, 0.1, 0.0),
    ));
}

/// Turns every vertically moving kinematic collider around at the ends of
/// its travel.
fn elevator(mut lifts: Query<(&Transform, &mut ColliderVelocity)>) {
    for (transform, mut velocity) in &mut lifts {
        let y = transform.translation.y;
        if (y >= TOP && velocity.linear.y > 0.0) || (y <= BOTTOM && velocity.linear.y < 0.0) {
            velocity.linear.y = -velocity.linear.y;
        }
    }
}
