//! Velocity damping (DESIGN §2), rate γ, evaluated at the step's velocity:
//! - `Absolute`: `F_i = −γ m_i v_i`; Jacobian `−γM`.
//! - `CenterOfMass`: `F_i = −γ m_i (v_i − v_cm)`; Jacobian
//!   `−γM + (γ/M_tot)(u_x u_xᵀ + u_y u_yᵀ)`, `u_x = (m_i e_x)_i` (rank 2).
//! - `Deformation`: `F_i = −γ m_i (v_i − v_cm − ω J r_i)`, `r_i = x_i − x_cm`,
//!   `ω = L/I`, `L = Σ m_j r_j × v_j`, `I = Σ m_j |r_j|²`; Jacobian
//!   (positions held fixed) adds `(γ/I) w wᵀ`, `w_i = m_i J r_i` (rank 3).
//!   Its forces sum to zero and have zero torque about x_cm.

use crate::linalg::MatrixSink;
use crate::math::{Mat2, Vec2, cross, perp, weighted_mean};
use crate::rod::{Damping, Rod};

/// Adds the damping force at (x, v) to `forces` and, if given, `scale ×`
/// its velocity Jacobian ∂F/∂v to `jac`.
pub fn accumulate(rod: &Rod, x: &[Vec2], v: &[Vec2], forces: &mut [Vec2], jac: Option<&mut MatrixSink>) {
    let mass = rod.masses();
    let gamma = rod.damping().rate();
    if gamma == 0.0 {
        return;
    }
    let total = rod.total_mass();
    let (v_ref, spin) = match rod.damping() {
        Damping::None => return,
        Damping::Absolute(_) => (Vec2::zeros(), None),
        Damping::CenterOfMass(_) => (weighted_mean(mass, v), None),
        Damping::Deformation(_) => {
            let x_cm = weighted_mean(mass, x);
            let v_cm = weighted_mean(mass, v);
            let (mut l, mut inertia) = (0.0, 0.0);
            for ((m, xi), vi) in mass.iter().zip(x).zip(v) {
                let r = xi - x_cm;
                l += m * cross(r, vi - v_cm);
                inertia += m * r.norm_squared();
            }
            (v_cm, Some((x_cm, l / inertia, inertia)))
        }
    };
    for (i, f) in forces.iter_mut().enumerate() {
        let mut rel = v[i] - v_ref;
        if let Some((x_cm, omega, _)) = spin {
            rel -= omega * perp(x[i] - x_cm);
        }
        *f -= gamma * mass[i] * rel;
    }
    let Some(h) = jac else { return };
    for (i, m) in mass.iter().enumerate() {
        h.band.add(i, 0, -h.scale * gamma * m * Mat2::identity());
    }
    if matches!(rod.damping(), Damping::Absolute(_)) {
        return;
    }
    for axis in 0..2 {
        let u = h.low_rank.push(h.scale * gamma / total);
        for (i, m) in mass.iter().enumerate() {
            u[2 * i + axis] = *m;
        }
    }
    if let Some((x_cm, _, inertia)) = spin {
        let w = h.low_rank.push(h.scale * gamma / inertia);
        for (i, m) in mass.iter().enumerate() {
            let jr = perp(x[i] - x_cm);
            w[2 * i] = m * jr.x;
            w[2 * i + 1] = m * jr.y;
        }
    }
}
