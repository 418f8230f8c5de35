//! Soft rings among avian rigid bodies (feature `avian`): the seed's ring
//! is thrown into a tower of boxes and knocks it over, a heavy board (10 ×
//! a ring's mass) dropped onto two resting rings squashes them and rests,
//! and three rings tumble in a turning kinematic drum. (A seesaw is not
//! here: avian's joints are not yet part of the coupling, which takes a
//! jointed body for a free one.) Press D for the debug drawing (the contact forces on
//! the rings).
//!
//! `cargo run --release --example avian` (`--headless` runs the rings
//! alone, `--screenshot FILE.png --frames N`).

use bevy::prelude::*;
use bevy_softring::avian2d::prelude::*;
use bevy_softring::prelude::*;
use softring_examples::{Example, Framing, run};

fn main() -> std::process::ExitCode {
    run(Example {
        title: "avian: rings among rigid bodies",
        scene: "avian.ron",
        labels: &["tower", "squash", "squash", "drum", "drum", "drum"],
        follow: false,
        replay: false,
        framing: Some(Framing {
            center: Vec2::new(-0.3, 0.85),
            size: Vec2::new(8.2, 1.9),
        }),
        setup: |app| {
            app.add_plugins(PhysicsPlugins::default())
                .insert_resource(Gravity(Vec2::new(0.0, -9.81)))
                .add_systems(Startup, build)
                .add_systems(FixedUpdate, drop_box.in_set(SoftRingSystems::First));
        },
    })
}

/// Colours of the rigid bodies.
const STATIC: Color = Color::srgb(0.45, 0.45, 0.42);
const WOOD: Color = Color::srgb(0.72, 0.55, 0.35);
const HEAVY: Color = Color::srgb(0.35, 0.35, 0.5);

/// A rectangle body of `kind` drawn in `color`.
fn rectangle(kind: RigidBody, size: Vec2, color: Color, at: Vec2) -> impl Bundle {
    (
        kind,
        Collider::rectangle(size.x, size.y),
        Friction::new(0.6),
        Sprite::from_color(color, size),
        Transform::from_xyz(at.x, at.y, 0.5),
    )
}

/// The board to drop onto the second and third rings, and when.
#[derive(Component)]
struct Dropped(f32);

/// The avian side of the scene.
fn build(mut commands: Commands) {
    // avian's ground for the bodies (the rings have the scene's own).
    commands.spawn((
        rectangle(
            RigidBody::Static,
            Vec2::new(9.0, 0.2),
            STATIC,
            Vec2::new(0.0, -0.1),
        ),
        CollisionLayers::new(LayerMask(2), LayerMask::ALL),
    ));
    // The tower: six boxes on top of each other.
    for k in 0..6 {
        commands.spawn((
            rectangle(
                RigidBody::Dynamic,
                Vec2::splat(0.16),
                WOOD,
                Vec2::new(-2.5, 0.08 + 0.161 * k as f32),
            ),
            ColliderDensity(1.0),
        ));
    }
    // The heavy board, held above two rings until `drop_box`.
    commands.spawn((
        rectangle(
            RigidBody::Static,
            Vec2::new(0.8, 0.06),
            HEAVY,
            Vec2::new(-1.1, 0.36),
        ),
        ColliderDensity(6.0),
        Dropped(0.5),
    ));
    // The drum: a kinematic ring of segments turning at 1 rad/s.
    let (center, radius, sides) = (Vec2::new(2.8, 0.95), 0.7, 40);
    let points: Vec<Vec2> = (0..=sides)
        .map(|k| Vec2::from_angle(std::f32::consts::TAU * k as f32 / sides as f32) * radius)
        .collect();
    commands
        .spawn((
            RigidBody::Kinematic,
            Collider::polyline(points.clone(), None),
            AngularVelocity(1.0),
            Transform::from_xyz(center.x, center.y, 0.5),
            Visibility::default(),
            Friction::new(0.8),
        ))
        .with_children(|drum| {
            for pair in points.windows(2) {
                let (a, b) = (pair[0], pair[1]);
                drum.spawn((
                    Sprite::from_color(STATIC, Vec2::new(a.distance(b) + 0.01, 0.03)),
                    Transform::from_xyz(0.5 * (a.x + b.x), 0.5 * (a.y + b.y), 0.0)
                        .with_rotation(Quat::from_rotation_z((b - a).to_angle())),
                ));
            }
        });
}

/// Lets the heavy board fall once its time has come.
fn drop_box(mut commands: Commands, time: Res<Time>, boxes: Query<(Entity, &Dropped)>) {
    for (entity, dropped) in &boxes {
        if time.elapsed_secs() >= dropped.0 {
            commands
                .entity(entity)
                .insert(RigidBody::Dynamic)
                .remove::<Dropped>();
        }
    }
}
