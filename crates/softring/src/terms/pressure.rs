//! Inflation pressure of a closed ring (2D: force per unit length).
//!
//! Area by the shoelace formula `A = ½ Σ x_i × x_{i+1}`; its gradient
//! `∇_i A = ½ Jᵀ(x_{i+1} − x_{i−1})` (the outward normal for
//! counter-clockwise nodes); its Hessian is constant, with blocks
//! `∂²A/∂x_i∂x_{i+1} = ½Jᵀ` and `∂²A/∂x_i∂x_{i−1} = ½J`.
//! - Constant p: potential `−pA`, force `p∇A`, Hessian `−p∇²A`.
//! - Ideal gas `p = C/A`: potential `−C ln A`, force `p∇A`, Hessian
//!   `−p∇²A + (p/A)∇A∇Aᵀ` — the last term is dense rank 1 and is kept
//!   (Sherman–Morrison), so Newton stays quadratic.

use crate::error::StepError;
use crate::linalg::MatrixSink;
use crate::math::{Vec2, next, perp, polygon_area, prev, rot90};
use crate::state::Gas;

/// `∇_i A`.
#[inline]
pub fn area_gradient(x: &[Vec2], i: usize) -> Vec2 {
    let n = x.len();
    -0.5 * perp(x[next(i, n)] - x[prev(i, n)])
}

/// The pressure potential at `x`.
pub fn energy(gas: &Gas, x: &[Vec2]) -> Result<f64, StepError> {
    let area = polygon_area(x);
    match *gas {
        Gas::None => Ok(0.0),
        Gas::Constant { pressure } => Ok(-pressure * area),
        Gas::IdealGas { pv } if area > 0.0 => Ok(-pv * area.ln()),
        Gas::IdealGas { .. } => Err(StepError::InvertedArea { area }),
    }
}

/// Adds ∇ of the potential to `grad` and, if given, `scale ×` its Hessian.
/// Returns the pressure at `x`.
pub fn accumulate(
    gas: &Gas,
    x: &[Vec2],
    grad: &mut [Vec2],
    hess: Option<&mut MatrixSink>,
) -> Result<f64, StepError> {
    if *gas == Gas::None {
        return Ok(0.0);
    }
    let n = x.len();
    let area = polygon_area(x);
    if matches!(gas, Gas::IdealGas { .. }) && !(area > 0.0) {
        return Err(StepError::InvertedArea { area });
    }
    let p = gas.pressure_at(area);
    for (i, g) in grad.iter_mut().enumerate() {
        *g -= p * area_gradient(x, i);
    }
    if let Some(h) = hess {
        let j = rot90();
        let upper = -h.scale * p * 0.5 * j.transpose();
        let lower = -h.scale * p * 0.5 * j;
        for i in 0..n {
            h.band.add(i, 1, upper);
            h.band.add(i, -1, lower);
        }
        if let Gas::IdealGas { .. } = gas {
            let u = h.low_rank.push(h.scale * p / area);
            for i in 0..n {
                let g = area_gradient(x, i);
                u[2 * i] = g.x;
                u[2 * i + 1] = g.y;
            }
        }
    }
    Ok(p)
}
