//! Surfaces drawn as filled half-planes, colliders as filled shapes
//! (terrain filled below its line), and the camera framing of a scene.

use bevy::prelude::*;
use bevy_softring::prelude::*;
use softring::scene::Scene;

/// Draws every [`SoftSurface`], following changes (a tilted ground).
pub struct SceneryPlugin;

impl Plugin for SceneryPlugin {
    fn build(&self, app: &mut App) {
        app.add_systems(Update, (draw_new_surfaces, move_surfaces, draw_new_colliders));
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

/// Gives every new [`SoftCollider`] a mesh of its shape on its own entity,
/// so that it follows the collider's `Transform`.
fn draw_new_colliders(
    mut commands: Commands,
    colliders: Query<(Entity, &SoftCollider, &ColliderFriction), Added<SoftCollider>>,
    mut meshes: ResMut<Assets<Mesh>>,
    mut materials: ResMut<Assets<ColorMaterial>>,
) {
    for (entity, collider, friction) in &colliders {
        let mu = friction.static_friction.clamp(0.0, 1.0) as f32;
        let color = Color::srgb(0.55 - 0.12 * mu, 0.55 - 0.2 * mu, 0.6 - 0.3 * mu);
        commands.entity(entity).insert((
            Mesh2d(meshes.add(collider_mesh(collider))),
            MeshMaterial2d(materials.add(ColorMaterial::from_color(color))),
        ));
    }
}

fn p(v: DVec2) -> Vec2 {
    Vec2::new(v.x as f32, v.y as f32)
}

/// The shape's mesh in its own frame: solid shapes filled, thin chains
/// (terrain, segments) filled from the line down by a metre, a half-plane
/// as a large square.
fn collider_mesh(collider: &SoftCollider) -> Mesh {
    match collider {
        SoftCollider::HalfPlane { point, normal } => {
            let n = p(*normal).normalize_or(Vec2::Y);
            let centre = p(*point) - 0.5 * EXTENT * n;
            let t = Vec2::new(-n.y, n.x) * 0.5 * EXTENT;
            let d = n * 0.5 * EXTENT;
            triangles(
                &[centre - t - d, centre + t - d, centre + t + d, centre - t + d],
                &[[0, 1, 2], [0, 2, 3]],
            )
        }
        SoftCollider::Circle { radius } => Circle::new(*radius as f32).mesh().resolution(64).build(),
        SoftCollider::Box { half_extents } => {
            Rectangle::new(2.0 * half_extents.x as f32, 2.0 * half_extents.y as f32).into()
        }
        SoftCollider::Capsule { a, b, radius } => {
            let (a, b, r) = (p(*a), p(*b), *radius as f32);
            let axis = b - a;
            let mut outline = Vec::new();
            let angle = axis.to_angle();
            for k in 0..=16 {
                let t = angle - std::f32::consts::FRAC_PI_2 + std::f32::consts::PI * k as f32 / 16.0;
                outline.push(b + r * Vec2::from_angle(t));
            }
            for k in 0..=16 {
                let t = angle + std::f32::consts::FRAC_PI_2 + std::f32::consts::PI * k as f32 / 16.0;
                outline.push(a + r * Vec2::from_angle(t));
            }
            fan(&outline)
        }
        SoftCollider::ConvexPolygon { points } => fan(&points.iter().map(|&v| p(v)).collect::<Vec<_>>()),
        SoftCollider::Polyline { points, closed: true } => {
            let pts: Vec<Vec2> = points.iter().map(|&v| p(v)).collect();
            let order = ear_clip(&pts);
            triangles(&pts, &order)
        }
        SoftCollider::Polyline {
            points,
            closed: false,
        } => thin(&points.iter().map(|&v| p(v)).collect::<Vec<_>>()),
        SoftCollider::Segment { a, b } => thin(&[p(*a), p(*b)]),
    }
}

/// A mesh of the given triangles.
fn triangles(points: &[Vec2], tris: &[[u32; 3]]) -> Mesh {
    use bevy::asset::RenderAssetUsages;
    use bevy::mesh::{Indices, PrimitiveTopology};
    let positions: Vec<[f32; 3]> = points.iter().map(|v| [v.x, v.y, 0.0]).collect();
    let normals = vec![[0.0, 0.0, 1.0]; points.len()];
    let uvs = vec![[0.0, 0.0]; points.len()];
    Mesh::new(PrimitiveTopology::TriangleList, RenderAssetUsages::default())
        .with_inserted_attribute(Mesh::ATTRIBUTE_POSITION, positions)
        .with_inserted_attribute(Mesh::ATTRIBUTE_NORMAL, normals)
        .with_inserted_attribute(Mesh::ATTRIBUTE_UV_0, uvs)
        .with_inserted_indices(Indices::U32(tris.iter().flatten().copied().collect()))
}

/// A fan over a convex outline (either orientation).
fn fan(outline: &[Vec2]) -> Mesh {
    let tris: Vec<[u32; 3]> = (1..outline.len() as u32 - 1).map(|k| [0, k, k + 1]).collect();
    triangles(outline, &tris)
}

/// Terrain (a chain that never turns back in x): every segment filled down
/// to a metre below the lowest point, its walls as bands 1 cm wide; any
/// other chain (a loop, a bin) as bands 1 cm wide.
fn thin(points: &[Vec2]) -> Mesh {
    let base = points.iter().map(|v| v.y).fold(f32::INFINITY, f32::min) - 1.0;
    let terrain = points.windows(2).all(|w| w[1].x >= w[0].x) || points.windows(2).all(|w| w[1].x <= w[0].x);
    let mut pts = Vec::new();
    let mut tris = Vec::new();
    for w in points.windows(2) {
        let (a, b) = (w[0], w[1]);
        let k = pts.len() as u32;
        if terrain && (b.x - a.x).abs() > 1e-3 {
            // A trapezoid down to the base.
            pts.extend([a, b, Vec2::new(b.x, base), Vec2::new(a.x, base)]);
        } else {
            // A wall: a band 1 cm wide.
            let side = (b - a).normalize_or(Vec2::Y).perp() * 0.005;
            pts.extend([a - side, b - side, b + side, a + side]);
        }
        tris.extend([[k, k + 1, k + 2], [k, k + 2, k + 3]]);
    }
    triangles(&pts, &tris)
}

/// Triangles of a simple polygon by ear clipping (O(n²), once per shape).
fn ear_clip(points: &[Vec2]) -> Vec<[u32; 3]> {
    let area: f32 = (0..points.len())
        .map(|i| points[i].perp_dot(points[(i + 1) % points.len()]))
        .sum();
    let mut left: Vec<usize> = (0..points.len()).collect();
    if area < 0.0 {
        left.reverse();
    }
    let mut tris = Vec::new();
    let mut guard = 0;
    while left.len() > 3 && guard < 10 * points.len() {
        guard += 1;
        let n = left.len();
        let ear = (0..n).find(|&i| {
            let (a, b, c) = (
                points[left[(i + n - 1) % n]],
                points[left[i]],
                points[left[(i + 1) % n]],
            );
            (b - a).perp_dot(c - b) > 0.0
                && left.iter().all(|&j| {
                    let q = points[j];
                    q == a
                        || q == b
                        || q == c
                        || !((b - a).perp_dot(q - a) > 0.0
                            && (c - b).perp_dot(q - b) > 0.0
                            && (a - c).perp_dot(q - c) > 0.0)
                })
        });
        let Some(i) = ear else { break };
        tris.push([
            left[(i + n - 1) % n] as u32,
            left[i] as u32,
            left[(i + 1) % n] as u32,
        ]);
        left.remove(i);
    }
    if left.len() == 3 {
        tris.push([left[0] as u32, left[1] as u32, left[2] as u32]);
    }
    tris
}
