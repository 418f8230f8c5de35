//! Rendering helpers (cargo feature `render`): a ring drawn as a filled
//! body with an outline, rebuilt every frame from its nodes interpolated
//! between fixed ticks, and a camera that follows a ring.
//!
//! Add [`SoftRingRenderPlugin`] next to [`SoftRingPlugin`](crate::SoftRingPlugin)
//! in an app with a renderer (`DefaultPlugins`), then put [`RingMesh`] on a
//! ring and [`CameraFollow`] on a camera:
//!
//! ```no_run
//! use bevy::prelude::*;
//! use bevy_softring::prelude::*;
//!
//! App::new()
//!     .add_plugins((DefaultPlugins, SoftRingPlugin::default(), SoftRingRenderPlugin))
//!     .add_systems(Startup, |mut commands: Commands| {
//!         let ring = commands
//!             .spawn((
//!                 SoftRing::circle(0.15, 32),
//!                 RingGas::ideal(10.0),
//!                 Transform::from_xyz(0.0, 1.0, 0.0),
//!                 RingMesh::default(),
//!             ))
//!             .id();
//!         commands.spawn(SoftSurface::ground(0.0, 0.5));
//!         commands.spawn((
//!             Camera2d,
//!             Projection::Orthographic(OrthographicProjection { scale: 0.004, ..OrthographicProjection::default_2d() }),
//!             CameraFollow::new(ring),
//!         ));
//!     })
//!     .run();
//! ```

use crate::body::RingNodes;
use bevy::app::{App, Plugin, PostUpdate};
use bevy::asset::{Assets, Handle, RenderAssetUsages};
use bevy::color::{Color, ColorToComponents, LinearRgba};
use bevy::ecs::entity::Entity;
use bevy::ecs::schedule::IntoScheduleConfigs;
use bevy::math::{DVec2, Quat, Vec2, Vec3};
use bevy::mesh::{Indices, Mesh, Mesh2d, PrimitiveTopology, VertexAttributeValues};
use bevy::prelude::{
    Commands, Component, Fixed, Query, Reflect, ReflectComponent, ReflectDefault, Res, ResMut, Resource,
    Time, Transform, With, Without,
};
use bevy::sprite_render::{ColorMaterial, MeshMaterial2d};
use bevy::transform::TransformSystems;

/// Registers the rendering components and the systems that update ring
/// meshes and following cameras (in `PostUpdate`, before transforms
/// propagate). Needs an app with assets and a 2D renderer.
#[derive(Debug, Default, Clone, Copy)]
pub struct SoftRingRenderPlugin;

/// The systems of [`SoftRingRenderPlugin`], in order.
#[derive(bevy::ecs::schedule::SystemSet, Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum SoftRingRenderSystems {
    /// Give new [`RingMesh`] rings and [`RodMesh`] rods their mesh and
    /// material.
    Attach,
    /// Rebuild their meshes from the interpolated nodes.
    Meshes,
    /// Move following cameras.
    Camera,
}

impl Plugin for SoftRingRenderPlugin {
    fn build(&self, app: &mut App) {
        app.register_type::<RingMesh>()
            .register_type::<RodMesh>()
            .register_type::<CameraFollow>()
            .configure_sets(
                PostUpdate,
                (
                    SoftRingRenderSystems::Attach,
                    SoftRingRenderSystems::Meshes,
                    SoftRingRenderSystems::Camera,
                )
                    .chain()
                    .before(TransformSystems::Propagate),
            )
            .add_systems(
                PostUpdate,
                (attach_meshes::<RingMesh>, attach_meshes::<RodMesh>).in_set(SoftRingRenderSystems::Attach),
            )
            .add_systems(
                PostUpdate,
                (update_meshes::<RingMesh>, update_meshes::<RodMesh>).in_set(SoftRingRenderSystems::Meshes),
            )
            .add_systems(PostUpdate, follow.in_set(SoftRingRenderSystems::Camera));
    }
}

/// Draws a ring: a filled body and an outline along its nodes, both from
/// the nodes interpolated between the last two fixed ticks (so motion is
/// smooth at any frame rate). The body is cut into wedges of the rod's arc
/// length, alternately `fill` and `stripe`: they are carried by the
/// material, so a rolling ring visibly turns and a sliding one does not.
/// Put it on a [`SoftRing`](crate::SoftRing) entity; the mesh and a
/// vertex-colour material are added for it.
#[derive(Component, Reflect, Debug, Clone, Copy, PartialEq)]
#[reflect(Component, Default)]
pub struct RingMesh {
    /// Colour of the body.
    pub fill: Color,
    /// Colour of every other wedge of the body.
    pub stripe: Color,
    /// Wedges of the body, each `1/wedges` of the rod's nodes (0 or 1: one
    /// plain body).
    pub wedges: u32,
    /// Colour of the outline.
    pub outline: Color,
    /// Outline width, m (0: none).
    pub outline_width: f32,
    /// Interpolate between fixed ticks (needs the plugin in a fixed
    /// schedule); if false, the nodes of the last tick are drawn.
    pub interpolate: bool,
}

impl Default for RingMesh {
    fn default() -> Self {
        RingMesh {
            fill: Color::srgb(0.95, 0.45, 0.2),
            stripe: Color::srgb(0.98, 0.68, 0.5),
            wedges: 8,
            outline: Color::srgb(0.35, 0.12, 0.05),
            outline_width: 0.008,
            interpolate: true,
        }
    }
}

impl RingMesh {
    /// A ring drawn in `fill`, with lighter wedges and a darker outline.
    pub fn colored(fill: Color) -> RingMesh {
        let l = fill.to_linear();
        let lighter = |c: f32| c + 0.45 * (1.0 - c);
        RingMesh {
            fill,
            stripe: Color::LinearRgba(LinearRgba::rgb(lighter(l.red), lighter(l.green), lighter(l.blue))),
            outline: Color::LinearRgba(LinearRgba::rgb(0.3 * l.red, 0.3 * l.green, 0.3 * l.blue)),
            ..Default::default()
        }
    }
}

/// Draws an open rod ([`SoftRod`](crate::SoftRod)): a band of `width`
/// along its nodes interpolated between the last two fixed ticks. Put it on
/// the rod's entity; the mesh and material are added for it.
#[derive(Component, Reflect, Debug, Clone, Copy, PartialEq)]
#[reflect(Component, Default)]
pub struct RodMesh {
    /// Colour of the band.
    pub color: Color,
    /// Width of the band, m (the rod's diameter looks right).
    pub width: f32,
    /// Interpolate between fixed ticks (see [`RingMesh::interpolate`]).
    pub interpolate: bool,
}

impl Default for RodMesh {
    fn default() -> Self {
        RodMesh {
            color: Color::srgb(0.35, 0.12, 0.05),
            width: 0.008,
            interpolate: true,
        }
    }
}

impl RodMesh {
    /// A rod drawn in `color`.
    pub fn colored(color: Color) -> RodMesh {
        RodMesh {
            color,
            ..Default::default()
        }
    }
}

/// A component that draws a body's nodes into a mesh.
trait Drawing: Component {
    /// Whether it interpolates between fixed ticks.
    fn interpolates(&self) -> bool;

    /// Writes the vertices, colours and (when the node count changed) the
    /// triangles; false if there is nothing to draw yet.
    fn fill(&self, mesh: &mut Mesh, nodes: &RingNodes, transform: &Transform, alpha: f64) -> bool;
}

impl Drawing for RingMesh {
    fn interpolates(&self) -> bool {
        self.interpolate
    }

    fn fill(&self, mesh: &mut Mesh, nodes: &RingNodes, transform: &Transform, alpha: f64) -> bool {
        fill_mesh(mesh, nodes, self, transform, alpha)
    }
}

impl Drawing for RodMesh {
    fn interpolates(&self) -> bool {
        self.interpolate
    }

    fn fill(&self, mesh: &mut Mesh, nodes: &RingNodes, transform: &Transform, alpha: f64) -> bool {
        fill_rod_mesh(mesh, nodes, self, transform, alpha)
    }
}

/// Moves its camera toward a ring's interpolated centre of mass.
#[derive(Component, Reflect, Debug, Clone, Copy, PartialEq)]
#[reflect(Component)]
pub struct CameraFollow {
    /// The ring to follow.
    pub target: Entity,
    /// Whether it follows now (a game can toggle it).
    pub enabled: bool,
    /// How fast the camera catches up, 1/s (infinite: locked to the ring).
    pub rate: f32,
    /// Offset of the camera from the ring, m.
    pub offset: Vec2,
    /// Follow only along x (the camera keeps its height).
    pub horizontal_only: bool,
}

impl CameraFollow {
    /// Follows `target` closely (rate 8/s), both axes.
    pub fn new(target: Entity) -> CameraFollow {
        CameraFollow {
            target,
            enabled: true,
            rate: 8.0,
            offset: Vec2::ZERO,
            horizontal_only: false,
        }
    }
}

/// The one vertex-colour material every ring and rod mesh uses.
#[derive(Resource)]
struct RingMaterial(Handle<ColorMaterial>);

fn attach_meshes<D: Drawing>(
    mut commands: Commands,
    time: Res<Time<Fixed>>,
    rings: Query<(Entity, &RingNodes, &D, &Transform), Without<Mesh2d>>,
    mut meshes: ResMut<Assets<Mesh>>,
    mut materials: ResMut<Assets<ColorMaterial>>,
    material: Option<Res<RingMaterial>>,
) {
    let mut material = material.map(|m| m.0.clone());
    for (entity, nodes, style, transform) in &rings {
        // The mesh is made once the ring has nodes (after its first tick).
        if !drawable(nodes) {
            continue;
        }
        let mut mesh = Mesh::new(PrimitiveTopology::TriangleList, RenderAssetUsages::default())
            .with_inserted_attribute(Mesh::ATTRIBUTE_POSITION, Vec::<[f32; 3]>::new())
            .with_inserted_attribute(Mesh::ATTRIBUTE_COLOR, Vec::<[f32; 4]>::new());
        if !style.fill(&mut mesh, nodes, transform, alpha(&time, style.interpolates())) {
            continue;
        }
        let material = material.get_or_insert_with(|| {
            let handle = materials.add(ColorMaterial::from_color(Color::WHITE));
            commands.insert_resource(RingMaterial(handle.clone()));
            handle
        });
        commands
            .entity(entity)
            .insert((Mesh2d(meshes.add(mesh)), MeshMaterial2d(material.clone())));
    }
}

/// Fraction of the way from the last fixed tick to the next.
fn alpha(time: &Time<Fixed>, interpolate: bool) -> f64 {
    if interpolate {
        time.overstep_fraction_f64().clamp(0.0, 1.0)
    } else {
        1.0
    }
}

fn update_meshes<D: Drawing>(
    time: Res<Time<Fixed>>,
    rings: Query<(&RingNodes, &D, &Transform, &Mesh2d)>,
    mut meshes: ResMut<Assets<Mesh>>,
) {
    for (nodes, style, transform, mesh) in &rings {
        if let Some(mut mesh) = meshes.get_mut(&mesh.0) {
            style.fill(&mut mesh, nodes, transform, alpha(&time, style.interpolates()));
        }
    }
}

/// Whether the ring has the nodes of two ticks to draw from.
fn drawable(nodes: &RingNodes) -> bool {
    nodes.current.len() >= 3 && nodes.previous.len() == nodes.current.len()
}

/// Writes the body (a fan around the centre of mass, one triangle of its
/// own per edge so that each wedge has one colour) and the outline (a band
/// along the nodes) into `mesh`, in the frame of `transform`, with the
/// nodes `alpha` of the way between the ticks. False if the ring has no
/// nodes yet. No allocation once the buffers have grown.
fn fill_mesh(mesh: &mut Mesh, nodes: &RingNodes, style: &RingMesh, transform: &Transform, a: f64) -> bool {
    if !drawable(nodes) {
        return false;
    }
    let n = nodes.current.len();
    let local = entity_frame(transform);
    let center = local(nodes.center(a), 0.0);
    let width = style.outline_width.max(0.0) as f64;
    let outlined = width > 0.0;
    let count = 3 * n + if outlined { 2 * n } else { 0 };
    if let Some(VertexAttributeValues::Float32x3(positions)) = mesh.attribute_mut(Mesh::ATTRIBUTE_POSITION) {
        positions.clear();
        for i in 0..n {
            let (p, q) = (nodes.interpolated(i, a), nodes.interpolated((i + 1) % n, a));
            positions.extend([center, local(p, 0.0), local(q, 0.0)]);
        }
        if outlined {
            for i in 0..n {
                let before = nodes.interpolated((i + n - 1) % n, a);
                let after = nodes.interpolated((i + 1) % n, a);
                // A counter-clockwise ring's outside is on the right.
                let [outer, inner] = band(before, nodes.interpolated(i, a), after, 0.5 * width);
                positions.extend([local(inner, 0.01), local(outer, 0.01)]);
            }
        }
    }
    let (fill, stripe, line) = (
        style.fill.to_linear().to_f32_array(),
        style.stripe.to_linear().to_f32_array(),
        style.outline.to_linear().to_f32_array(),
    );
    let wedges = style.wedges.max(1) as usize;
    if let Some(VertexAttributeValues::Float32x4(colors)) = mesh.attribute_mut(Mesh::ATTRIBUTE_COLOR) {
        colors.clear();
        for i in 0..n {
            let color = if (i * wedges / n).is_multiple_of(2) {
                fill
            } else {
                stripe
            };
            colors.extend([color; 3]);
        }
        colors.extend(std::iter::repeat_n(line, count - 3 * n));
    }
    // The triangles change only with the node count.
    let triangles = 3 * n + if outlined { 6 * n } else { 0 };
    if mesh.indices().is_none_or(|ix| ix.len() != triangles) {
        let mut ix = Vec::with_capacity(triangles);
        ix.extend(0..3 * n as u32);
        if outlined {
            let base = 3 * n as u32;
            for i in 0..n as u32 {
                let j = (i + 1) % n as u32;
                let (a0, a1, b0, b1) = (base + 2 * i, base + 2 * i + 1, base + 2 * j, base + 2 * j + 1);
                ix.extend([a0, a1, b1, a0, b1, b0]);
            }
        }
        mesh.insert_indices(Indices::U32(ix));
    }
    true
}

/// Maps a world point, lifted by `z`, into the frame of `transform` (the
/// entity's: its Transform is the last tick's), as a mesh vertex.
fn entity_frame(transform: &Transform) -> impl Fn(DVec2, f32) -> [f32; 3] {
    let inverse = transform.rotation.inverse();
    let origin = transform.translation;
    move |p, z| (inverse * (Vec3::new(p.x as f32, p.y as f32, origin.z) - origin) + z * Vec3::Z).to_array()
}

/// The two edges of a band of half-width `half` across a polyline at `p`,
/// its direction taken from the neighbours `before` and `after`: the point
/// on the right of the direction of travel, then the one on the left.
fn band(before: DVec2, p: DVec2, after: DVec2, half: f64) -> [DVec2; 2] {
    let t = (after - before).normalize_or_zero();
    let left = DVec2::new(-t.y, t.x);
    [p - half * left, p + half * left]
}

/// Writes a rod's band (two vertices per node, half the width to each side
/// of the polyline, the normal from the neighbouring nodes) into `mesh`, in
/// the frame of `transform`. False if the rod has no nodes yet. No
/// allocation once the buffers have grown.
fn fill_rod_mesh(mesh: &mut Mesh, nodes: &RingNodes, style: &RodMesh, transform: &Transform, a: f64) -> bool {
    if !drawable(nodes) {
        return false;
    }
    let n = nodes.current.len();
    let local = entity_frame(transform);
    let half = 0.5 * style.width.max(0.0) as f64;
    if let Some(VertexAttributeValues::Float32x3(positions)) = mesh.attribute_mut(Mesh::ATTRIBUTE_POSITION) {
        positions.clear();
        for i in 0..n {
            let before = nodes.interpolated(i.saturating_sub(1), a);
            let after = nodes.interpolated((i + 1).min(n - 1), a);
            let [right, left] = band(before, nodes.interpolated(i, a), after, half);
            positions.extend([local(right, 0.0), local(left, 0.0)]);
        }
    }
    let color = style.color.to_linear().to_f32_array();
    if let Some(VertexAttributeValues::Float32x4(colors)) = mesh.attribute_mut(Mesh::ATTRIBUTE_COLOR) {
        colors.clear();
        colors.extend(std::iter::repeat_n(color, 2 * n));
    }
    let triangles = 6 * (n - 1);
    if mesh.indices().is_none_or(|ix| ix.len() != triangles) {
        let mut ix = Vec::with_capacity(triangles);
        for i in 0..n as u32 - 1 {
            let (a0, a1, b0, b1) = (2 * i, 2 * i + 1, 2 * i + 2, 2 * i + 3);
            ix.extend([a0, b0, b1, a0, b1, a1]);
        }
        mesh.insert_indices(Indices::U32(ix));
    }
    true
}

fn follow(
    real: Res<Time>,
    time: Res<Time<Fixed>>,
    mut cameras: Query<(&CameraFollow, &mut Transform), Without<RingNodes>>,
    rings: Query<(&RingNodes, Option<&RingMesh>), With<crate::SoftRing>>,
) {
    for (follow, mut transform) in &mut cameras {
        if !follow.enabled {
            continue;
        }
        let Ok((nodes, style)) = rings.get(follow.target) else {
            continue;
        };
        if nodes.current.is_empty() {
            continue;
        }
        let c = nodes.center(alpha(&time, style.is_none_or(|s| s.interpolate)));
        let goal = Vec2::new(c.x as f32, c.y as f32) + follow.offset;
        let keep = if follow.rate.is_finite() {
            (-follow.rate * real.delta_secs()).exp()
        } else {
            0.0
        };
        let now = transform.translation.truncate();
        let mut next = goal + (now - goal) * keep;
        if follow.horizontal_only {
            next.y = now.y;
        }
        transform.translation = next.extend(transform.translation.z);
        transform.rotation = Quat::IDENTITY;
    }
}
