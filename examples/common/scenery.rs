//! Surfaces drawn as filled half-planes, and the camera framing of a scene.

use bevy::prelude::*;
use bevy_softring::prelude::*;
use softring::scene::Scene;

/// Draws every [`SoftSurface`], following changes (a tilted ground).
pub struct SceneryPlugin;

impl Plugin for SceneryPlugin {
    fn build(&self, app: &mut App) {
        app.add_systems(Update, (draw_new_surfaces, move_surfaces));
    }
}

/// The region the camera shows at any window size (it may show more).
#[derive(Resource, Debug, Clone, Copy)]
pub struct Framing {
    /// Centre, m.
    pub center: Vec2,
    /// Width and height, m.
    pub size: Vec2,
}

/// Side of the square that stands for a half-plane, m.
const EXTENT: f32 = 2000.0;

/// Frames everything the rings of `scene` will visit: runs the scene with
/// the solver (a few milliseconds for the bundled ones) and takes the box
/// around every ring at every output frame, with a margin, and the ground
/// line below it.
pub fn frame_scene(scene: &Scene) -> Framing {
    let (mut lo, mut hi) = (Vec2::splat(f32::INFINITY), Vec2::splat(f32::NEG_INFINITY));
    let mut add = |p: softring::Vec2| {
        let p = Vec2::new(p.x as f32, p.y as f32);
        lo = lo.min(p);
        hi = hi.max(p);
    };
    if let Ok(mut sims) = scene.build() {
        let frames = (scene.duration / scene.output_interval).ceil().min(2000.0) as usize;
        for sim in &mut sims {
            sim.state.positions.iter().copied().for_each(&mut add);
            for _ in 0..frames {
                if sim.advance(scene.output_interval).is_err() {
                    break;
                }
                sim.state.positions.iter().copied().for_each(&mut add);
            }
        }
    }
    if !lo.is_finite() {
        return Framing {
            center: Vec2::new(0.0, 0.5),
            size: Vec2::new(3.0, 1.5),
        };
    }
    // Show a strip of the ground under the lowest point.
    let margin = 0.15 * (hi - lo).max_element().max(0.5);
    lo -= Vec2::splat(margin);
    hi += Vec2::splat(margin);
    Framing {
        center: 0.5 * (lo + hi),
        size: (hi - lo).max(Vec2::new(1.5, 0.8)),
    }
}

/// The drawing of one surface.
#[derive(Component)]
struct SurfaceDrawing(Entity);

fn placement(s: &SoftSurface) -> Transform {
    let n = Vec2::new(s.normal.x as f32, s.normal.y as f32).normalize_or(Vec2::Y);
    let p = Vec2::new(s.point.x as f32, s.point.y as f32);
    let center = p - 0.5 * EXTENT * n;
    Transform::from_translation(center.extend(-1.0))
        .with_rotation(Quat::from_rotation_z(n.to_angle() - std::f32::consts::FRAC_PI_2))
}

fn color(s: &SoftSurface) -> Color {
    // Grey for frictionless ground, browner the more friction.
    let mu = s.static_friction.clamp(0.0, 1.0) as f32;
    Color::srgb(0.62 - 0.12 * mu, 0.62 - 0.2 * mu, 0.62 - 0.3 * mu)
}

fn draw_new_surfaces(
    mut commands: Commands,
    surfaces: Query<(Entity, &SoftSurface), Added<SoftSurface>>,
    mut meshes: ResMut<Assets<Mesh>>,
    mut materials: ResMut<Assets<ColorMaterial>>,
) {
    for (entity, s) in &surfaces {
        commands.spawn((
            SurfaceDrawing(entity),
            Mesh2d(meshes.add(Rectangle::new(EXTENT, EXTENT))),
            MeshMaterial2d(materials.add(ColorMaterial::from_color(color(s)))),
            placement(s),
        ));
    }
}

fn move_surfaces(
    mut commands: Commands,
    surfaces: Query<&SoftSurface>,
    changed: Query<(), Changed<SoftSurface>>,
    mut drawings: Query<(
        Entity,
        &SurfaceDrawing,
        &mut Transform,
        &MeshMaterial2d<ColorMaterial>,
    )>,
    mut materials: ResMut<Assets<ColorMaterial>>,
) {
    for (drawing, of, mut transform, material) in &mut drawings {
        match surfaces.get(of.0) {
            Ok(s) if changed.contains(of.0) => {
                *transform = placement(s);
                if let Some(mut m) = materials.get_mut(&material.0) {
                    m.color = color(s);
                }
            }
            Ok(_) => {}
            Err(_) => commands.entity(drawing).despawn(),
        }
    }
}
