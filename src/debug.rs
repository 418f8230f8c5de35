//! [`SoftRingDebugPlugin`] (cargo feature `render`): gizmos over the rings
//! in the way of avian's `PhysicsDebugPlugin`: nodes coloured by contact
//! state, contact normals and reaction forces to scale (on a dynamic avian
//! body also the equal and opposite force the body gets), the centre of mass
//! and its velocity, and every [`SoftCollider`]'s outline. Needs an app that renders gizmos (`bevy_gizmos_render`).

use crate::body::RingBody;
use crate::colliders::SoftCollider;
use bevy::app::{App, Plugin, PostUpdate};
use bevy::color::Color;
use bevy::gizmos::gizmos::Gizmos;
use bevy::math::{Isometry2d, Vec2};
use bevy::prelude::{Query, Reflect, ReflectResource, Res, Resource, Transform};
use softring::Contact;

/// Draws [`SoftRingDebugConfig`]'s figures every frame while it is enabled.
#[derive(Debug, Default, Clone, Copy)]
pub struct SoftRingDebugPlugin;

/// What the debug drawing shows, and at what scale.
#[derive(Resource, Reflect, Debug, Clone, Copy, PartialEq)]
#[reflect(Resource)]
pub struct SoftRingDebugConfig {
    /// Draw at all (toggle it from a key).
    pub enabled: bool,
    /// Radius of the node markers, m.
    pub node_radius: f32,
    /// Length of the contact normals, m.
    pub normal_length: f32,
    /// Reaction force arrows, m per N.
    pub force_scale: f32,
    /// Centre-of-mass velocity arrow, m per m/s.
    pub velocity_scale: f32,
    /// A free node.
    pub free: Color,
    /// A node sliding on a surface.
    pub sliding: Color,
    /// A node sticking to a surface.
    pub sticking: Color,
    /// Contact normals.
    pub normal: Color,
    /// Reaction forces.
    pub force: Color,
    /// The forces on a dynamic body (with the `avian` feature): a ring
    /// contact's force (reaction and sliding friction), equal and
    /// opposite, drawn from the contact into the body.
    pub body_force: Color,
    /// The centre of mass and its velocity.
    pub center: Color,
    /// Collider outlines.
    pub collider: Color,
}

impl Default for SoftRingDebugConfig {
    fn default() -> Self {
        SoftRingDebugConfig {
            enabled: true,
            node_radius: 0.005,
            normal_length: 0.03,
            force_scale: 0.5,
            velocity_scale: 0.1,
            free: Color::srgb(0.35, 0.35, 0.4),
            sliding: Color::srgb(0.95, 0.7, 0.1),
            sticking: Color::srgb(0.1, 0.7, 0.25),
            normal: Color::srgb(0.2, 0.4, 0.95),
            force: Color::srgb(0.85, 0.1, 0.1),
            body_force: Color::srgb(0.55, 0.2, 0.85),
            center: Color::srgb(0.1, 0.1, 0.1),
            collider: Color::srgb(0.9, 0.3, 0.8),
        }
    }
}

impl Plugin for SoftRingDebugPlugin {
    fn build(&self, app: &mut App) {
        app.init_resource::<SoftRingDebugConfig>()
            .register_type::<SoftRingDebugConfig>()
            .add_systems(PostUpdate, (draw, draw_colliders));
    }
}

fn f(v: softring::Vec2) -> Vec2 {
    Vec2::new(v.x as f32, v.y as f32)
}

fn draw(
    config: Res<SoftRingDebugConfig>,
    bodies: Query<&RingBody>,
    dynamic: Option<Res<crate::coupling::DynamicBodies>>,
    mut gizmos: Gizmos,
) {
    if !config.enabled {
        return;
    }
    for body in &bodies {
        let Some(sim) = body.simulation() else { continue };
        let state = &sim.state;
        let nodes = state.positions.iter().zip(&state.contacts).zip(&state.reactions);
        for (i, ((x, contact), reaction)) in nodes.enumerate() {
            let p = f(*x);
            let color = match contact {
                Contact::Free => config.free,
                Contact::Sliding(_) => config.sliding,
                Contact::Sticking(_) => config.sticking,
            };
            gizmos.circle_2d(Isometry2d::from_translation(p), config.node_radius, color);
            let Some(surface) = contact.surface().and_then(|k| sim.env.surfaces.get(k)) else {
                continue;
            };
            let skin = sim.rod.material().rod_radius;
            let n = f(surface.probe(&surface.placement(state.time), *x, skin).normal);
            gizmos.line_2d(p, p + config.normal_length * n, config.normal);
            let r = config.force_scale * f(*reaction);
            if r.length() > config.node_radius {
                gizmos.arrow_2d(p, p + r, config.force);
            }
            // The other side, on a dynamic body.
            let on_body = contact
                .surface()
                .and_then(|k| body.surfaces.get(k))
                .is_some_and(|e| dynamic.as_ref().is_some_and(|d| d.colliders.contains_key(e)));
            let whole = config.force_scale * f(*reaction + state.friction_forces[i]);
            if on_body && whole.length() > config.node_radius {
                gizmos.arrow_2d(p, p - whole, config.body_force);
            }
        }
        let c = f(sim.center_of_mass());
        let v = config.velocity_scale * f(state.center_of_mass_velocity(&sim.rod));
        gizmos.circle_2d(
            Isometry2d::from_translation(c),
            2.0 * config.node_radius,
            config.center,
        );
        if v.length() > config.node_radius {
            gizmos.arrow_2d(c, c + v, config.center);
        }
    }
}

/// Each collider's outline, in its entity's frame.
fn draw_colliders(
    config: Res<SoftRingDebugConfig>,
    colliders: Query<(&SoftCollider, &Transform)>,
    mut gizmos: Gizmos,
) {
    if !config.enabled {
        return;
    }
    for (collider, transform) in &colliders {
        let at = |p: bevy::math::DVec2| {
            let local = bevy::math::Vec3::new(p.x as f32, p.y as f32, 0.0);
            (transform.translation + transform.rotation * local).truncate()
        };
        let color = config.collider;
        match collider {
            SoftCollider::HalfPlane { point, normal } => {
                let (p, n) = (
                    at(*point),
                    (transform.rotation * normal.as_vec2().extend(0.0))
                        .truncate()
                        .normalize_or_zero(),
                );
                let t = Vec2::new(-n.y, n.x) * 1000.0;
                gizmos.line_2d(p - t, p + t, color);
            }
            SoftCollider::Segment { a, b } => gizmos.line_2d(at(*a), at(*b), color),
            SoftCollider::Polyline { points, closed } => {
                let mut pts: Vec<Vec2> = points.iter().map(|&p| at(p)).collect();
                if *closed && let Some(&first) = pts.first() {
                    pts.push(first);
                }
                gizmos.linestrip_2d(pts, color);
            }
            SoftCollider::ConvexPolygon { points } => {
                let mut pts: Vec<Vec2> = points.iter().map(|&p| at(p)).collect();
                if let Some(&first) = pts.first() {
                    pts.push(first);
                }
                gizmos.linestrip_2d(pts, color);
            }
            SoftCollider::Circle { radius } => {
                gizmos.circle_2d(
                    Isometry2d::from_translation(at(bevy::math::DVec2::ZERO)),
                    *radius as f32,
                    color,
                );
            }
            SoftCollider::Capsule { a, b, radius } => {
                let (a, b, r) = (at(*a), at(*b), *radius as f32);
                let side = (b - a).normalize_or(Vec2::X).perp() * r;
                gizmos.line_2d(a + side, b + side, color);
                gizmos.line_2d(a - side, b - side, color);
                gizmos.circle_2d(Isometry2d::from_translation(a), r, color);
                gizmos.circle_2d(Isometry2d::from_translation(b), r, color);
            }
            SoftCollider::Box { half_extents: h } => {
                let corners = [(-h.x, -h.y), (h.x, -h.y), (h.x, h.y), (-h.x, h.y), (-h.x, -h.y)];
                gizmos.linestrip_2d(corners.map(|(x, y)| at(bevy::math::DVec2::new(x, y))), color);
            }
        }
    }
}
