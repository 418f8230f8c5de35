//! Stretching, per edge e = x_{i+1} − x_i: `E_s = ½ EA l̄ (|e|/l̄ − 1)²`;
//! at θ = ½ its force is the midpoint discrete gradient
//! ([`midpoint_gradient`]).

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

/// The midpoint rule's stretch gradient as a discrete gradient (Simo and
/// Tarnow's, used at θ = ½): for an edge that goes from `e0` at the start
/// of the step to `e1 = 2e − e0` at its end, `e` the edge at x_θ, the
/// gradient with respect to e is `2 D e` with
/// `D = (E(q₁) − E(q₀)) / (q₁ − q₀) = EA (s₀ + s₁) / (2 (l₀ + l₁))`
/// (q = |e|², l = |e|, s = l/l̄ − 1; the closed form has no cancellation
/// as l₁ → l₀, where D is dE/dq). Because `2e·(e1 − e0) = q₁ − q₀`, its
/// work over the step is exactly `E(e1) − E(e0)`; it stays along e, so
/// momentum and angular momentum are kept as by the midpoint rule itself.
/// The plain gradient at the midpoint instead sees the chord of a turning
/// edge, `|e| = |e0| cos(Δφ/2)`, as compressed: a ring spinning 0.33 rad
/// per step (20 rad/s at 1/60 s) would take a spurious 1.4 % strain.
pub fn midpoint_gradient(e0: Vec2, e: Vec2, inv_rest: f64, ea: f64) -> Vec2 {
    let (l0, l1) = (e0.norm(), (2.0 * e - e0).norm());
    2.0 * midpoint_quotient(l0, l1, inv_rest, ea) * e
}

/// The Jacobian of [`midpoint_gradient`] with respect to e (e0 held):
/// `2 D I + 8 (∂D/∂q₁) e e1ᵀ`, `∂D/∂q₁ = EA / (2 l₁ (l₀ + l₁)²)`. It is
/// not symmetric.
pub fn midpoint_jacobian(e0: Vec2, e: Vec2, inv_rest: f64, ea: f64) -> Mat2 {
    let e1 = 2.0 * e - e0;
    let (l0, l1) = (e0.norm(), e1.norm());
    let slope = ea / (2.0 * l1 * (l0 + l1) * (l0 + l1));
    2.0 * midpoint_quotient(l0, l1, inv_rest, ea) * Mat2::identity() + (8.0 * slope) * e * e1.transpose()
}

/// `D = EA (s₀ + s₁) / (2 (l₀ + l₁))` of [`midpoint_gradient`].
#[inline]
fn midpoint_quotient(l0: f64, l1: f64, inv_rest: f64, ea: f64) -> f64 {
    ea * (l0 * inv_rest + l1 * inv_rest - 2.0) / (2.0 * (l0 + l1))
}

/// At θ = ½, turns the stretch part of `forces` (and of the matrix, if
/// given), evaluated by the other passes at `x` (x_θ), into the discrete
/// gradient of [`midpoint_gradient`] from the start positions `start`: per
/// edge, the difference of the two gradients (and of their Jacobians) is
/// added. Positions may be relative to any origin (only edges are used).
pub fn midpoint_correction(
    rod: &Rod,
    start: &[Vec2],
    x: &[Vec2],
    forces: &mut [Vec2],
    mut hess: Option<&mut MatrixSink>,
) -> Result<(), StepError> {
    let ea = rod.stretch_stiffness();
    for (i, j, inv_rest) in edges(rod) {
        let (e0, e) = (start[j] - start[i], x[j] - x[i]);
        let (len, end) = (e.norm(), (2.0 * e - e0).norm());
        if !(len * inv_rest > 1e-12 && end * inv_rest > 1e-12) {
            return Err(StepError::CollapsedEdge { edge: i });
        }
        // Forces are the negated gradients: node i takes +g, node j −g.
        let change = midpoint_gradient(e0, e, inv_rest, ea) - edge_gradient(e, len, 1.0 / len, inv_rest, ea);
        forces[i] += change;
        forces[j] -= change;
        if let Some(h) = hess.as_deref_mut() {
            let k = midpoint_jacobian(e0, e, inv_rest, ea) - edge_hessian(e, 1.0 / len, inv_rest, ea);
            add_edge_block(h, i, j, k);
        }
    }
    Ok(())
}

/// Each edge as its two nodes i → j and `1/l̄`.
fn edges(rod: &Rod) -> impl Iterator<Item = (usize, usize, f64)> + '_ {
    let n = rod.nodes();
    let inverse = rod.inverse_rest_lengths().iter();
    inverse
        .enumerate()
        .map(move |(i, &inv_rest)| (i, next(i, n), inv_rest))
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
    let ea = rod.stretch_stiffness();
    for (i, j, inv_rest) in edges(rod) {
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
        add_edge_block(h, i, j, edge_hessian(e, inv_len, inv_rest, ea));
    }
    Ok(edge_gradient(e, len, inv_len, inv_rest, ea))
}

/// Adds `scale × k` of edge i → j (blocks [[K, −K], [−K, K]]) to `h`'s band.
#[inline(always)]
fn add_edge_block(h: &mut MatrixSink, i: usize, j: usize, k: Mat2) {
    let [ri, rj] = h
        .band
        .rows_mut()
        .get_disjoint_mut([i, j])
        .expect("an edge joins two nodes of the band");
    add_edge_rows(h.scale * k, ri, rj);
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
