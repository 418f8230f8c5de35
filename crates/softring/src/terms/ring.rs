//! A closed ring's stretch, bend and pressure in one pass over its nodes.
//!
//! The same energy, gradient and Hessian as [`stretch::accumulate`],
//! [`bend::accumulate`] and [`pressure::accumulate`] together, from their
//! element functions: at node i, edge i's stretch, hinge i's bend (edges
//! i−1 and i) and node i's share of the pressure force. Each edge vector
//! and length is worked out once (the terms on their own do it once per
//! term, and the bend takes a square root per hinge): this is the force
//! evaluation of every Newton iteration on a ring.

use super::{bend, pressure, stretch};
use crate::error::StepError;
use crate::linalg::{MatrixSink, SLOTS};
use crate::math::{Mat2, Vec2, next, prev};
use crate::rod::Rod;
use crate::state::Gas;

/// Adds the gradient of stretch + bend + pressure to `grad` and, if given,
/// `scale ×` its Hessian. Returns the pressure at `x`. `rod` must be closed.
pub fn accumulate(
    rod: &Rod,
    gas: &Gas,
    x: &[Vec2],
    grad: &mut [Vec2],
    hess: Option<&mut MatrixSink>,
) -> Result<f64, StepError> {
    debug_assert!(rod.is_closed(), "ring::accumulate needs a closed rod");
    let (area, p) = match gas {
        Gas::None => (0.0, 0.0),
        _ => pressure::area_and_pressure(gas, x)?,
    };
    match hess {
        Some(h) => {
            // Pressure's Hessian joins the pass, node by node.
            let gas_hessian = (*gas != Gas::None).then(|| pressure::NodeHessian::start(gas, p, area, h));
            pass::<true>(rod, p, x, grad, Some(h), gas_hessian)?;
        }
        None => pass::<false>(rod, p, x, grad, None, None)?,
    }
    Ok(p)
}

/// The pass over the nodes, with the Hessian or without (a constant, so
/// that each variant compiles to its own loop).
#[inline(always)]
fn pass<const HESSIAN: bool>(
    rod: &Rod,
    p: f64,
    x: &[Vec2],
    grad: &mut [Vec2],
    mut hess: Option<&mut MatrixSink>,
    gas_hessian: Option<pressure::NodeHessian>,
) -> Result<(), StepError> {
    let n = x.len();
    let ea = rod.stretch_stiffness();
    let (inv_rest, kappa, bend) = (
        &rod.inverse_rest_lengths()[..n],
        &rod.rest_curvatures()[..n],
        &rod.bend_coefficients()[..n],
    );
    let grad = &mut grad[..n];
    // Edge n−1 (x_{n−1} → x_0) closes the ring: hinge 0's incoming edge.
    let last = n - 1;
    let closing = Edge::new(x[0] - x[last]);
    let g = stretch::edge_term(last, 0, closing.e, closing.lengths(), inv_rest[last], ea, None)?;
    grad[last] -= g;
    grad[0] += g;
    // The gradient and (with the Hessian) the band rows of nodes i − 1 and
    // i gathered so far (node i + 1's are begun in iteration i): node i − 1
    // has all of its own after iteration i, which writes it in one go (its
    // band row whole: the pass sets every row, the band need not be
    // cleared first). Node n − 1's row is begun before the loop and in
    // iteration 0 (`closing_row`), node 0's finished after it.
    let (mut g_prev, mut g_cur) = (Vec2::zeros(), Vec2::zeros());
    let zero_row = [Mat2::zeros(); SLOTS];
    let (mut r_prev, mut r_cur, mut closing_row) = (zero_row, zero_row, zero_row);
    let scale = hess.as_deref().map_or(0.0, |h| h.scale);
    if HESSIAN {
        let k = scale * stretch::edge_hessian(closing.e, closing.inverse, inv_rest[last], ea);
        stretch::add_edge_rows(k, &mut closing_row, &mut r_cur);
    }
    let mut a = closing;
    for i in 0..n {
        let j = next(i, n);
        let (mut g_next, mut r_next) = (Vec2::zeros(), zero_row);
        let b = if j == 0 {
            closing
        } else {
            let b = Edge::new(x[j] - x[i]);
            let g = stretch::edge_term(i, j, b.e, b.lengths(), inv_rest[i], ea, None)?;
            g_cur -= g;
            g_next += g;
            if HESSIAN {
                let k = scale * stretch::edge_hessian(b.e, b.inverse, inv_rest[i], ea);
                stretch::add_edge_rows(k, &mut r_cur, &mut r_next);
            }
            b
        };
        let edges = bend::Edges {
            a: a.e,
            b: b.e,
            ab: a.length * b.length,
            inv_la: a.inverse * a.inverse,
            inv_lb: b.inverse * b.inverse,
        };
        let hinge =
            bend::hinge_of(edges, kappa[i], bend[i], HESSIAN).ok_or(StepError::FoldedHinge { node: i })?;
        let [h_prev, h_cur, h_next] = hinge.gradient;
        let area_gradient = pressure::area_gradient_of(a.e, b.e);
        g_prev += h_prev;
        g_cur += h_cur - p * area_gradient;
        g_next += h_next;
        let before = prev(i, n);
        grad[before] += g_prev;
        (g_prev, g_cur) = (g_cur, g_next);
        if HESSIAN && let Some(h) = hess.as_deref_mut() {
            // Row r of the hinge's blocks (node before, i, j) couples to
            // node s at offset s − r.
            let blocks = hinge.hessian_blocks(scale);
            bend::add_hinge_rows(&blocks, &mut r_prev, &mut r_cur, &mut r_next);
            if let Some(gas) = &gas_hessian {
                gas.add_blocks(&mut r_cur);
                gas.set_vector(h, i, area_gradient);
            }
            if i == 0 {
                add_rows(&mut closing_row, &r_prev);
            } else {
                h.band.rows_mut()[before] = r_prev;
            }
            (r_prev, r_cur) = (r_cur, r_next);
        }
        a = b;
    }
    grad[last] += g_prev;
    grad[0] += g_cur;
    if HESSIAN && let Some(h) = hess {
        add_rows(&mut r_prev, &closing_row);
        h.band.rows_mut()[last] = r_prev;
        add_rows(&mut h.band.rows_mut()[0], &r_cur);
    }
    Ok(())
}

/// `row += more`, slot by slot.
#[inline(always)]
fn add_rows(row: &mut [Mat2; SLOTS], more: &[Mat2; SLOTS]) {
    for (a, b) in row.iter_mut().zip(more) {
        *a += *b;
    }
}

/// An edge vector with its length and inverse length (one square root and
/// one division, shared by the stretch of the edge and the two hinges it
/// belongs to).
#[derive(Clone, Copy)]
struct Edge {
    e: Vec2,
    length: f64,
    inverse: f64,
}

impl Edge {
    #[inline(always)]
    fn new(e: Vec2) -> Edge {
        let length = e.norm();
        Edge {
            e,
            length,
            inverse: 1.0 / length,
        }
    }

    #[inline(always)]
    fn lengths(&self) -> (f64, f64) {
        (self.length, self.inverse)
    }
}
