//! Kinetic (Coulomb) friction on sliding nodes: `F_i = −μk λ_i ŝ t`, with
//! t the surface tangent, s = t·v the slip speed and λ_i the node's normal
//! force lagged from the previous active-set round. The sign is smoothed
//! below the slip speed ε: `ŝ = s/√(s² + ε²)`, so the velocity Jacobian
//! `−μk λ ε²/(s² + ε²)^{3/2} t tᵀ` is symmetric and dissipative.

use crate::contact::{Contact, Surface, tangent};
use crate::linalg::MatrixSink;
use crate::math::Vec2;

/// Slip speed below which kinetic friction is smoothed, m/s.
pub const SLIP_SMOOTHING: f64 = 1e-3;

/// What the friction term needs to know of the contacts.
#[derive(Debug, Clone, Copy)]
pub struct KineticFriction<'a> {
    /// Contact state per node.
    pub contacts: &'a [Contact],
    /// The surfaces they refer to.
    pub surfaces: &'a [Surface],
    /// Lagged normal force per node, N.
    pub normal_forces: &'a [f64],
    /// World position of the coordinates' origin (x is relative to it).
    pub origin: Vec2,
}

/// The friction force of one sliding node at velocity `v`, and its
/// velocity Jacobian coefficient c (∂F/∂v = c t tᵀ).
#[inline]
pub fn node_force(mu: f64, normal_force: f64, t: Vec2, v: Vec2) -> (Vec2, f64) {
    let s = t.dot(&v);
    let root = (s * s + SLIP_SMOOTHING * SLIP_SMOOTHING).sqrt();
    let f = -mu * normal_force.max(0.0);
    (
        f * s / root * t,
        f * SLIP_SMOOTHING * SLIP_SMOOTHING / (root * root * root),
    )
}

/// Adds the friction forces at (x, v) to `forces` and, if given, `scale ×`
/// their velocity Jacobian.
pub fn accumulate(
    kf: &KineticFriction,
    x: &[Vec2],
    v: &[Vec2],
    forces: &mut [Vec2],
    mut jac: Option<&mut MatrixSink>,
) {
    for (i, contact) in kf.contacts.iter().enumerate() {
        let Contact::Sliding(k) = *contact else { continue };
        let surface = &kf.surfaces[k];
        if surface.dynamic_friction == 0.0 {
            continue;
        }
        let t = tangent(surface.normal(x[i] + kf.origin));
        let (f, c) = node_force(surface.dynamic_friction, kf.normal_forces[i], t, v[i]);
        forces[i] += f;
        if let Some(h) = jac.as_deref_mut() {
            h.band.add(i, 0, h.scale * c * t * t.transpose());
        }
    }
}
