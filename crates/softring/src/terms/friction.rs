//! Kinetic (Coulomb) friction on sliding nodes: `F_i = −μk λ_i ŝ t`, with
//! t the surface tangent, s = t·v the slip speed and λ_i the node's normal
//! force lagged from the previous active-set round. The sign is smoothed
//! below the slip speed ε: `ŝ = s/√(s² + ε²)`, so the velocity Jacobian
//! `−μk λ ε²/(s² + ε²)^{3/2} t tᵀ` is symmetric and dissipative. ε is
//! 1 mm/s, or 5 % of the slip speed the friction can take out in one step
//! (`μk λ dt / m`) where that is more, as after an impact: the smoothed
//! force then adds at most 20 m/dt per unit slip speed to the Newton
//! matrix, which keeps Newton converging through the kink of the Coulomb
//! law.
//!
//! Between rods (self contact and ring–ring contact) the same law acts on
//! the slip of a node past the closest point of an edge, with the
//! barrier's normal force at the step's start ([`LaggedContact`]).

use crate::collider::{Contact, Surface, Touch, tangent};
use crate::linalg::MatrixSink;
use crate::math::Vec2;
use crate::terms::barrier::Barrier;

/// Slip speed below which kinetic friction is smoothed, m/s.
pub const SLIP_SMOOTHING: f64 = 1e-3;

/// The smoothing speed is at least this fraction of the slip speed that
/// friction can take out in one step, `μk λ dt / m`.
pub const STEP_SMOOTHING: f64 = 0.05;

/// What the friction term needs to know of the contacts.
#[derive(Debug, Clone, Copy)]
pub struct KineticFriction<'a> {
    /// Contact state per node.
    pub contacts: &'a [Contact],
    /// The surfaces they refer to.
    pub surfaces: &'a [Surface],
    /// Each contact's frame (normal, surface velocity) at the step's start.
    pub touches: &'a [Touch],
    /// Lagged normal force per node, N.
    pub normal_forces: &'a [f64],
    /// Node masses, kg.
    pub masses: &'a [f64],
    /// The time step, s.
    pub dt: f64,
}

/// The smoothing speed ε of a node of mass `m` under normal force `lambda`.
#[inline]
pub fn smoothing_speed(mu: f64, lambda: f64, dt: f64, m: f64) -> f64 {
    SLIP_SMOOTHING.max(STEP_SMOOTHING * mu * lambda.max(0.0) * dt / m)
}

/// The friction force of one sliding node at velocity `v` with smoothing
/// speed `eps`, and its velocity Jacobian coefficient c (∂F/∂v = c t tᵀ).
#[inline]
pub fn node_force(mu: f64, normal_force: f64, t: Vec2, v: Vec2, eps: f64) -> (Vec2, f64) {
    let s = t.dot(&v);
    let root = (s * s + eps * eps).sqrt();
    let f = -mu * normal_force.max(0.0);
    (f * s / root * t, f * eps * eps / (root * root * root))
}

/// Adds the friction forces at velocities v to `forces` and, if given, `scale ×`
/// their velocity Jacobian.
pub fn accumulate(kf: &KineticFriction, v: &[Vec2], forces: &mut [Vec2], mut jac: Option<&mut MatrixSink>) {
    for (i, contact) in kf.contacts.iter().enumerate() {
        let Contact::Sliding(k) = *contact else { continue };
        let surface = &kf.surfaces[k];
        if surface.dynamic_friction == 0.0 {
            continue;
        }
        let touch = &kf.touches[i];
        let t = tangent(touch.normal);
        let mu = surface.dynamic_friction;
        let lambda = kf.normal_forces[i].max(0.0);
        let eps = smoothing_speed(mu, lambda, kf.dt, kf.masses[i]);
        let (f, c) = node_force(mu, lambda, t, v[i] - touch.velocity, eps);
        forces[i] += f;
        if let Some(h) = jac.as_deref_mut() {
            h.band.add(i, 0, h.scale * c * t * t.transpose());
        }
    }
}

/// A node–edge pair's contact at the step's start, which its friction
/// lags (self contact and ring–ring contact alike): the smoothed Coulomb
/// law of kinetic friction ([`crate::terms::friction`]) on the slip of the
/// node past the closest point of the edge, with the barrier's normal
/// force, that point's place and the tangent at the step's start.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct LaggedContact {
    /// The barrier's normal force, N (0 beyond its reach, and then the
    /// tangent and place are 0 too).
    pub normal_force: f64,
    /// The contact's tangent.
    pub tangent: Vec2,
    /// The closest point's place on the edge (0 at its first node, 1 at
    /// the next).
    pub along: f64,
    /// The reduced mass of the node and the edge, kg.
    pub mass: f64,
}

impl LaggedContact {
    /// The contact of the pair at `points` (node, edge ends) under
    /// `barrier`; `mass` the pair's reduced mass.
    pub fn at(barrier: &Barrier, points: [Vec2; 3], mass: f64) -> LaggedContact {
        match barrier.normal_derivatives(points) {
            Some(n) => LaggedContact {
                normal_force: (-n.first).max(0.0),
                tangent: Vec2::new(-n.normal.y, n.normal.x),
                along: n.along,
                mass,
            },
            None => LaggedContact {
                mass,
                ..LaggedContact::default()
            },
        }
    }

    /// The weights `w = (1, α − 1, −α)` of the node and the edge's ends in
    /// the slip (and in the friction on them: `w_k f`).
    pub fn weights(&self) -> [f64; 3] {
        [1.0, self.along - 1.0, -self.along]
    }

    /// The friction at the three points' `velocities` with coefficient
    /// `mu`: the force `f` on the node (`w_k f` on each point), the
    /// coefficient `c` of its velocity Jacobian `c (w ⊗ t)(w ⊗ t)ᵀ` and
    /// that term's vector `w ⊗ t` over the points.
    pub fn friction(&self, mu: f64, velocities: [Vec2; 3], dt: f64) -> (Vec2, f64, [Vec2; 3]) {
        let weights = self.weights();
        let slip: Vec2 = velocities.iter().zip(weights).map(|(v, w)| w * v).sum();
        let eps = smoothing_speed(mu, self.normal_force, dt, self.mass);
        let (f, c) = node_force(mu, self.normal_force, self.tangent, slip, eps);
        (f, c, weights.map(|w| w * self.tangent))
    }
}

/// The reduced mass `m₁m₂/(m₁ + m₂)` of two bodies, kg.
pub fn reduced_mass(m1: f64, m2: f64) -> f64 {
    m1 * m2 / (m1 + m2)
}
