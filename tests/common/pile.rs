//! The scene of rings and avian boxes that the plugin's avian tests, the
//! determinism test and the `avian` benchmark share: an avian arena (a
//! floor and two walls, static) and, in a checkerboard of `columns`
//! columns 0.4 m apart from 0.25 m up, `count` seed rings (10 N/m) and
//! `count` boxes of 0.2 m × 0.2 m (density 0.8: 0.032 kg, about a ring's
//! mass), each box turned by 0.1 rad × its place.

use bevy::prelude::*;
use bevy_softring::avian2d::prelude::*;
use bevy_softring::prelude::*;

/// Spawns the arena, the rings and the boxes (of `kind`); returns the
/// rings and the boxes.
pub fn spawn_rings_and_boxes(
    world: &mut World,
    count: usize,
    columns: usize,
    kind: RigidBody,
) -> (Vec<Entity>, Vec<Entity>) {
    let width = 0.4 * columns as f32;
    let height = 0.4 * (2 * count).div_ceil(columns) as f32 + 1.0;
    for (w, h, x, y) in [
        (width + 0.4, 0.2, 0.0, -0.1),
        (0.2, height, -0.5 * width - 0.1, 0.5 * height),
        (0.2, height, 0.5 * width + 0.1, 0.5 * height),
    ] {
        world.spawn((
            RigidBody::Static,
            Collider::rectangle(w, h),
            Friction::new(0.5),
            Transform::from_xyz(x, y, 0.0),
        ));
    }
    let (mut rings, mut boxes) = (Vec::new(), Vec::new());
    for k in 0..2 * count {
        let (col, row) = (k % columns, k / columns);
        let at = Transform::from_xyz(
            -0.5 * width + 0.2 + 0.4 * col as f32,
            0.25 + 0.4 * row as f32,
            0.0,
        );
        if (col + row) % 2 == 0 {
            rings.push(
                world
                    .spawn((SoftRing::circle(0.15, 32), RingGas::ideal(10.0), at))
                    .id(),
            );
        } else {
            boxes.push(
                world
                    .spawn((
                        kind,
                        Collider::rectangle(0.2, 0.2),
                        ColliderDensity(0.8),
                        Friction::new(0.5),
                        at.with_rotation(Quat::from_rotation_z(0.1 * k as f32)),
                    ))
                    .id(),
            );
        }
    }
    (rings, boxes)
}
