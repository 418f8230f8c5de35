//! Gravity and constant external node loads: potential
//! `−Σ (m_i g + f_i)·x_i`, gradient `−(m_i g + f_i)`, Hessian zero.

use crate::math::Vec2;

/// The load potential at `x`.
pub fn energy(mass: &[f64], gravity: Vec2, loads: &[Vec2], x: &[Vec2]) -> f64 {
    mass.iter()
        .zip(loads)
        .zip(x)
        .map(|((m, f), xi)| -(*m * gravity + f).dot(xi))
        .sum()
}

/// Adds the gradient `−(m_i g + f_i)` to `grad`.
pub fn accumulate(mass: &[f64], gravity: Vec2, loads: &[Vec2], grad: &mut [Vec2]) {
    for ((g, m), f) in grad.iter_mut().zip(mass).zip(loads) {
        *g -= node_load(*m, gravity, *f);
    }
}

/// The load on one node, `m_i g + f_i` (the negated gradient).
#[inline]
pub fn node_load(mass: f64, gravity: Vec2, load: Vec2) -> Vec2 {
    mass * gravity + load
}
