//! Stretching, per edge e = x_{i+1} − x_i: `E_s = ½ EA l̄ (|e|/l̄ − 1)²`.

use crate::error::StepError;
use crate::linalg::{HALF_BAND, MatrixSink, SLOTS};
use crate::math::{Mat2, Vec2, next};
use crate::rod::Rod;

/// Energy of one edge.
pub fn edge_energy(e: Vec2, rest: f64, ea: f64) -> f64 {
    let strain = e.norm() / rest - 1.0;
    0.5 * ea * rest * strain * strain
}

/// Gradient of [`edge_energy`] with respect to e, `EA (|e|/l̄ − 1) ê`, for
/// `len = |e|`, `inv_len = 1/|e|` and `inv_rest = 1/l̄`.
#[inline]
pub fn edge_gradient(e: Vec2, len: f64, inv_len: f64, inv_rest: f64, ea: f64) -> Vec2 {
    (ea * (len * inv_rest - 1.0) * inv_len) * e
}

/// Hessian with respect to e, `EA[(1/l̄) êêᵀ + (1/l̄ − 1/|e|)(I − êêᵀ)]`,
/// for `inv_len = 1/|e|` and `inv_rest = 1/l̄`.
#[inline]
pub fn edge_hessian(e: Vec2, inv_len: f64, inv_rest: f64, ea: f64) -> Mat2 {
    let t = e * inv_len;
    let tt = t * t.transpose();
    ea * (tt * inv_rest + (inv_rest - inv_len) * (Mat2::identity() - tt))
}

/// Total stretching energy.
pub fn energy(rod: &Rod, x: &[Vec2]) -> f64 {
    let n = x.len();
    let ea = rod.stretch_stiffness();
    rod.rest_lengths()
        .iter()
        .enumerate()
        .map(|(i, &l)| edge_energy(x[next(i, n)] - x[i], l, ea))
        .sum()
}

/// Adds ∇E_s to `grad` and, if given, `scale · ∇²E_s` (blocks [[K, −K], [−K, K]]).
pub fn accumulate(
    rod: &Rod,
    x: &[Vec2],
    grad: &mut [Vec2],
    mut hess: Option<&mut MatrixSink>,
) -> Result<(), StepError> {
    let n = x.len();
    let ea = rod.stretch_stiffness();
    for (i, &inv_rest) in rod.inverse_rest_lengths().iter().enumerate() {
        let j = next(i, n);
        let e = x[j] - x[i];
        let len = e.norm();
        add_edge(i, j, e, (len, 1.0 / len), inv_rest, ea, grad, hess.as_deref_mut())?;
    }
    Ok(())
}

/// The diagonal Hessian block of node i, `∂²E_s/∂x_i²`: the sum of
/// [`edge_hessian`] over the (one or two) edges at the node.
pub fn node_stiffness(rod: &Rod, x: &[Vec2], i: usize) -> Mat2 {
    let n = x.len();
    let ea = rod.stretch_stiffness();
    let inv_rest = rod.inverse_rest_lengths();
    let mut k = Mat2::zeros();
    let incoming = if i > 0 {
        Some(i - 1)
    } else {
        rod.is_closed().then_some(n - 1)
    };
    for edge in incoming.into_iter().chain((i < rod.edges()).then_some(i)) {
        let e = x[next(edge, n)] - x[edge];
        k += edge_hessian(e, 1.0 / e.norm(), inv_rest[edge], ea);
    }
    k
}

/// Adds edge i → j's gradient (and Hessian) for `e = x_j − x_i` with
/// `(|e|, 1/|e|)` given, `inv_rest = 1/l̄`; a collapsed edge is an error.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub(crate) fn add_edge(
    i: usize,
    j: usize,
    e: Vec2,
    lengths: (f64, f64),
    inv_rest: f64,
    ea: f64,
    grad: &mut [Vec2],
    hess: Option<&mut MatrixSink>,
) -> Result<(), StepError> {
    let g = edge_term(i, j, e, lengths, inv_rest, ea, hess)?;
    grad[i] -= g;
    grad[j] += g;
    Ok(())
}

/// [`add_edge`]'s Hessian into `hess` (if given), its gradient with
/// respect to e returned (node i takes −g, node j +g).
#[inline(always)]
pub(crate) fn edge_term(
    i: usize,
    j: usize,
    e: Vec2,
    (len, inv_len): (f64, f64),
    inv_rest: f64,
    ea: f64,
    hess: Option<&mut MatrixSink>,
) -> Result<Vec2, StepError> {
    if !(len * inv_rest > 1e-12) {
        return Err(StepError::CollapsedEdge { edge: i });
    }
    if let Some(h) = hess {
        let k = h.scale * edge_hessian(e, inv_len, inv_rest, ea);
        let [ri, rj] = h
            .band
            .rows_mut()
            .get_disjoint_mut([i, j])
            .expect("an edge joins two nodes of the band");
        add_edge_rows(k, ri, rj);
    }
    Ok(edge_gradient(e, len, inv_len, inv_rest, ea))
}

/// Adds an edge i → j's Hessian block `k` (blocks [[K, −K], [−K, K]]) to
/// the band rows of its two nodes (slots d = −2..=2).
#[inline(always)]
pub(crate) fn add_edge_rows(k: Mat2, ri: &mut [Mat2; SLOTS], rj: &mut [Mat2; SLOTS]) {
    ri[HALF_BAND] += k;
    ri[HALF_BAND + 1] -= k;
    rj[HALF_BAND - 1] -= k;
    rj[HALF_BAND] += k;
}
