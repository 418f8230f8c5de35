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
use crate::linalg::{HALF_BAND, MatrixSink};
use crate::math::{Mat2, Vec2, next, perp, polygon_area, prev, rot90};
use crate::state::Gas;

/// `∇_i A`.
#[inline]
pub fn area_gradient(x: &[Vec2], i: usize) -> Vec2 {
    let n = x.len();
    -0.5 * perp(x[next(i, n)] - x[prev(i, n)])
}

/// `∇_i A` from node i's incoming edge `a = x_i − x_{i−1}` and outgoing
/// edge `b = x_{i+1} − x_i`.
#[inline]
pub fn area_gradient_of(a: Vec2, b: Vec2) -> Vec2 {
    -0.5 * perp(a + b)
}

/// The enclosed area and the gas pressure at `x` (an ideal gas needs a
/// positive area).
pub fn area_and_pressure(gas: &Gas, x: &[Vec2]) -> Result<(f64, f64), StepError> {
    let area = polygon_area(x);
    if matches!(gas, Gas::IdealGas { .. }) && !(area > 0.0) {
        return Err(StepError::InvertedArea { area });
    }
    Ok((area, gas.pressure_at(area)))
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
    let (area, p) = area_and_pressure(gas, x)?;
    for (i, g) in grad.iter_mut().enumerate() {
        *g -= p * area_gradient(x, i);
    }
    if let Some(h) = hess {
        add_hessian(gas, p, area, x, h);
    }
    Ok(p)
}

/// Adds `scale ×` the Hessian of the potential at pressure `p` and `area`:
/// the banded `−p∇²A` and, for an ideal gas, the rank-1 `(p/A)∇A∇Aᵀ`.
pub fn add_hessian(gas: &Gas, p: f64, area: f64, x: &[Vec2], h: &mut MatrixSink) {
    let hessian = NodeHessian::start(gas, p, area, h);
    for i in 0..x.len() {
        hessian.add(h, i, area_gradient(x, i));
    }
}

/// Node by node, `scale ×` the Hessian of the potential (for a pass over
/// the nodes that works out `∇_i A` anyway): the constant blocks of
/// `−p∇²A` towards node i+1 and i−1, and which low-rank term holds the
/// ideal gas's vector ∇A.
#[derive(Debug, Clone, Copy)]
pub(crate) struct NodeHessian {
    upper: Mat2,
    lower: Mat2,
    rank_one: Option<usize>,
}

impl NodeHessian {
    /// The blocks for pressure `p` and `area`; an ideal gas's rank-1 term
    /// `(p/A)∇A∇Aᵀ` is pushed onto `h`'s low-rank part, its vector left for
    /// [`add`](Self::add) to fill.
    pub(crate) fn start(gas: &Gas, p: f64, area: f64, h: &mut MatrixSink) -> NodeHessian {
        let (upper, lower) = constant_blocks(p, h.scale);
        let rank_one = rank_one_coefficient(gas, p, area, h.scale).map(|c| {
            h.low_rank.push(c);
            h.low_rank.len() - 1
        });
        NodeHessian {
            upper,
            lower,
            rank_one,
        }
    }

    /// Adds node i's blocks and, for an ideal gas, its entries `∇_i A` of
    /// the rank-1 vector.
    #[inline(always)]
    pub(crate) fn add(&self, h: &mut MatrixSink, i: usize, area_gradient: Vec2) {
        self.add_blocks(h.band.row_mut(i));
        self.set_vector(h, i, area_gradient);
    }

    /// Node i's blocks into its band row (slots d = −2..=2).
    #[inline(always)]
    pub(crate) fn add_blocks(&self, row: &mut [Mat2]) {
        row[HALF_BAND + 1] += self.upper;
        row[HALF_BAND - 1] += self.lower;
    }

    /// For an ideal gas, node i's entries `∇_i A` of the rank-1 vector.
    #[inline(always)]
    pub(crate) fn set_vector(&self, h: &mut MatrixSink, i: usize, area_gradient: Vec2) {
        if let Some(k) = self.rank_one {
            let (_, u) = h.low_rank.term_mut(k);
            (u[2 * i], u[2 * i + 1]) = (area_gradient.x, area_gradient.y);
        }
    }
}

/// `scale ×` the blocks of `−p∇²A` that every node i has towards node i+1
/// and towards node i−1.
#[inline]
fn constant_blocks(p: f64, scale: f64) -> (Mat2, Mat2) {
    let j = rot90();
    (-scale * p * 0.5 * j.transpose(), -scale * p * 0.5 * j)
}

/// `scale × p/A`, the coefficient of the ideal gas's rank-1 term
/// `(p/A)∇A∇Aᵀ` (none for a constant pressure).
#[inline]
fn rank_one_coefficient(gas: &Gas, p: f64, area: f64, scale: f64) -> Option<f64> {
    matches!(gas, Gas::IdealGas { .. }).then(|| scale * p / area)
}
