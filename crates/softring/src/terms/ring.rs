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
use crate::linalg::MatrixSink;
use crate::math::{Vec2, next, prev};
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
            pass::<true>(rod, p, x, grad, Some(&mut *h))?;
            if *gas != Gas::None {
                pressure::add_hessian(gas, p, area, x, h);
            }
        }
        None => pass::<false>(rod, p, x, grad, None)?,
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
) -> Result<(), StepError> {
    let n = x.len();
    let (ea, ei) = (rod.stretch_stiffness(), rod.bend_stiffness());
    let (rest, kappa, voronoi) = (
        &rod.rest_lengths()[..n],
        &rod.rest_curvatures()[..n],
        &rod.voronoi_lengths()[..n],
    );
    let grad = &mut grad[..n];
    // The Hessian sink, in the variant that has one.
    macro_rules! sink {
        () => {
            if HESSIAN { hess.as_deref_mut() } else { None }
        };
    }
    // Edge n−1 (x_{n−1} → x_0) closes the ring: hinge 0's incoming edge.
    let last = n - 1;
    let closing = x[0] - x[last];
    let closing_length2 = closing.norm_squared();
    let closing_length = closing_length2.sqrt();
    stretch::add_edge(last, 0, closing, closing_length, rest[last], ea, grad, sink!())?;
    let (mut a, mut la, mut len_a) = (closing, closing_length2, closing_length);
    for i in 0..n {
        let j = next(i, n);
        let (b, lb, len_b) = if j == 0 {
            (closing, closing_length2, closing_length)
        } else {
            let b = x[j] - x[i];
            let lb = b.norm_squared();
            let len_b = lb.sqrt();
            stretch::add_edge(i, j, b, len_b, rest[i], ea, grad, sink!())?;
            (b, lb, len_b)
        };
        let edges = bend::Edges {
            a,
            b,
            la,
            lb,
            ab: len_a * len_b,
        };
        let hinge = bend::hinge_of(edges, kappa[i], ei / voronoi[i], HESSIAN)
            .ok_or(StepError::FoldedHinge { node: i })?;
        bend::add_hinge([prev(i, n), i, j], &hinge, grad, sink!());
        grad[i] -= p * pressure::area_gradient_of(a, b);
        (a, la, len_a) = (b, lb, len_b);
    }
    Ok(())
}
