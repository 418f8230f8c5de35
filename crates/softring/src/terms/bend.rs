//! Bending, per hinge i with a = x_i − x_{i−1}, b = x_{i+1} − x_i:
//! `κ = 2 (a×b)/(|a||b| + a·b) = 2 tan(φ/2)`, `E_b = ½ EI (κ − κ̄)²/Δl̄`.
//!
//! Derivatives through the turning angle φ = arg(b) − arg(a):
//! ∂φ/∂a = −Ja/|a|², ∂φ/∂b = Jb/|b|², ∇²arg(a) = −(Ja aᵀ + a(Ja)ᵀ)/|a|⁴,
//! κ'(φ) = 1 + κ²/4, κ''(φ) = (κ/2)(1 + κ²/4), then the chain rule.

use crate::error::StepError;
use crate::linalg::{HALF_BAND, MatrixSink, SLOTS};
use crate::math::{Mat2, Vec2, cross, next, perp, prev};
use crate::rod::Rod;

/// Hinges closer to a fold-back than this (in `cos(φ/2)²`-like measure
/// `(|a||b| + a·b)/(|a||b|) = 2cos²(φ/2)`) are rejected: κ → ∞ there.
const FOLD_LIMIT: f64 = 1e-8;

/// Value, gradient (over x_{i−1}, x_i, x_{i+1}) and Hessian of one hinge.
///
/// The Hessian `e2 ∇φ∇φᵀ + e1 ∇²φ` (e1, e2 the first and second derivative
/// of the energy in φ) has only three distinct pieces: with ∇φ = [−g_a,
/// g_a − g_b, g_b] and `S(v) = (Jv vᵀ + v (Jv)ᵀ)/|v|⁴`, `P = e2 g_a g_aᵀ +
/// e1 S(a)`, `Q = e2 g_b g_bᵀ − e1 S(b)` and `C = e2 g_a g_bᵀ`, its blocks are
/// `[[P, C − P, −C], [Cᵀ − P, P + Q − C − Cᵀ, C − Q], [−Cᵀ, Cᵀ − Q, Q]]`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Hinge {
    /// Energy, J.
    pub energy: f64,
    /// Gradient blocks.
    pub gradient: [Vec2; 3],
    /// The pieces `[P, Q, C]` of the Hessian (zero unless requested).
    pub pieces: [Mat2; 3],
}

impl Hinge {
    /// `scale ×` the 3×3 blocks of the Hessian, `[row][col]` over
    /// (x_{i−1}, x_i, x_{i+1}), from the pieces (the layout above).
    #[inline]
    pub fn hessian_blocks(&self, scale: f64) -> [[Mat2; 3]; 3] {
        let [p, q, c] = self.pieces.map(|m| scale * m);
        let (ct, pc, qc) = (c.transpose(), c - p, c - q);
        [
            [p, pc, -c],
            [pc.transpose(), p + q - c - ct, qc],
            [-ct, qc.transpose(), q],
        ]
    }
}

/// The discrete curvature `κ = 2 tan(φ/2)` of edges a then b, or `None` at
/// a fold-back.
pub fn curvature(a: Vec2, b: Vec2) -> Option<f64> {
    let ab = a.norm() * b.norm();
    let denom = ab + a.dot(&b);
    (denom > FOLD_LIMIT * ab).then(|| 2.0 * cross(a, b) / denom)
}

/// One hinge's energy only.
pub fn hinge_energy(a: Vec2, b: Vec2, rest_curvature: f64, ei: f64, voronoi: f64) -> Option<f64> {
    curvature(a, b).map(|k| 0.5 * ei * (k - rest_curvature).powi(2) / voronoi)
}

/// A hinge's two edges a (in) and b (out) with the product of their
/// lengths and their inverse squared lengths, for [`hinge_of`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Edges {
    /// The incoming edge `x_i − x_{i−1}`.
    pub a: Vec2,
    /// The outgoing edge `x_{i+1} − x_i`.
    pub b: Vec2,
    /// `|a||b|`.
    pub ab: f64,
    /// `1/|a|²`.
    pub inv_la: f64,
    /// `1/|b|²`.
    pub inv_lb: f64,
}

impl Edges {
    /// The lengths of `a` and `b` worked out.
    #[inline]
    pub fn new(a: Vec2, b: Vec2) -> Edges {
        let (la, lb) = (a.norm_squared(), b.norm_squared());
        Edges {
            a,
            b,
            ab: (la * lb).sqrt(),
            inv_la: 1.0 / la,
            inv_lb: 1.0 / lb,
        }
    }
}

/// One hinge's energy, gradient and (if `with_hessian`) Hessian pieces,
/// with `c = EI/Δl̄` ([`Rod::bend_coefficients`]), or `None` at a fold-back.
#[inline(always)]
pub fn hinge_of(edges: Edges, rest_curvature: f64, c: f64, with_hessian: bool) -> Option<Hinge> {
    let Edges {
        a,
        b,
        ab,
        inv_la,
        inv_lb,
    } = edges;
    let denom = ab + a.dot(&b);
    if !(denom > FOLD_LIMIT * ab) {
        return None;
    }
    let k = 2.0 * cross(a, b) / denom;
    let dk = 1.0 + 0.25 * k * k;
    let ddk = 0.5 * k * dk;
    let diff = k - rest_curvature;
    let e1 = c * diff * dk; // dE/dφ
    let e2 = c * (dk * dk + diff * ddk); // d²E/dφ²
    let ga = -perp(a) * inv_la;
    let gb = perp(b) * inv_lb;
    let gradient = [-e1 * ga, e1 * (ga - gb), e1 * gb];
    let pieces = if with_hessian {
        // S(v) = (Jv vᵀ + v (Jv)ᵀ)/|v|⁴ = [[−2xy, x² − y²], [x² − y², 2xy]]/|v|⁴.
        let sym = |v: Vec2, inv_l2: f64, g: Vec2, sign: f64| {
            let w = sign * e1 * (inv_l2 * inv_l2);
            let (xx, xy, yy) = (
                -2.0 * v.x * v.y * w,
                (v.x * v.x - v.y * v.y) * w,
                2.0 * v.x * v.y * w,
            );
            Mat2::new(
                e2 * g.x * g.x + xx,
                e2 * g.x * g.y + xy,
                e2 * g.x * g.y + xy,
                e2 * g.y * g.y + yy,
            )
        };
        [
            sym(a, inv_la, ga, 1.0),
            sym(b, inv_lb, gb, -1.0),
            e2 * ga * gb.transpose(),
        ]
    } else {
        [Mat2::zeros(); 3]
    };
    Some(Hinge {
        energy: 0.5 * c * diff * diff,
        gradient,
        pieces,
    })
}

/// Total bending energy, or the first folded hinge.
pub fn energy(rod: &Rod, x: &[Vec2]) -> Result<f64, StepError> {
    let n = x.len();
    let mut total = 0.0;
    for i in rod.hinges() {
        let (a, b) = (x[i] - x[prev(i, n)], x[next(i, n)] - x[i]);
        total += hinge_energy(
            a,
            b,
            rod.rest_curvatures()[i],
            rod.bend_stiffness(),
            rod.voronoi_lengths()[i],
        )
        .ok_or(StepError::FoldedHinge { node: i })?;
    }
    Ok(total)
}

/// Adds ∇E_b to `grad` and, if given, `scale · ∇²E_b`.
pub fn accumulate(
    rod: &Rod,
    x: &[Vec2],
    grad: &mut [Vec2],
    mut hess: Option<&mut MatrixSink>,
) -> Result<(), StepError> {
    let n = x.len();
    for i in rod.hinges() {
        let nodes = [prev(i, n), i, next(i, n)];
        let (a, b) = (x[nodes[1]] - x[nodes[0]], x[nodes[2]] - x[nodes[1]]);
        let h = hinge_of(
            Edges::new(a, b),
            rod.rest_curvatures()[i],
            rod.bend_coefficients()[i],
            hess.is_some(),
        )
        .ok_or(StepError::FoldedHinge { node: i })?;
        add_hinge(nodes, &h, grad, hess.as_deref_mut());
    }
    Ok(())
}

/// Adds a hinge's gradient (and `scale ×` its Hessian) at its `nodes`
/// (x_{i−1}, x_i, x_{i+1}).
#[inline(always)]
pub(crate) fn add_hinge(nodes: [usize; 3], h: &Hinge, grad: &mut [Vec2], hess: Option<&mut MatrixSink>) {
    for (node, g) in nodes.iter().zip(h.gradient) {
        grad[*node] += g;
    }
    add_hinge_hessian(nodes, h, hess);
}

/// [`add_hinge`]'s Hessian part alone.
#[inline(always)]
pub(crate) fn add_hinge_hessian(nodes: [usize; 3], h: &Hinge, hess: Option<&mut MatrixSink>) {
    if let Some(sink) = hess {
        let blocks = h.hessian_blocks(sink.scale);
        let [r0, r1, r2] = sink
            .band
            .rows_mut()
            .get_disjoint_mut(nodes)
            .expect("a hinge joins three nodes of the band");
        add_hinge_rows(&blocks, r0, r1, r2);
    }
}

/// Adds a hinge's blocks (rows: nodes i − 1, i, i + 1; block s of row r
/// couples to node s, at slot offset s − r) to the three band rows.
#[inline(always)]
pub(crate) fn add_hinge_rows(
    blocks: &[[Mat2; 3]; 3],
    r0: &mut [Mat2; SLOTS],
    r1: &mut [Mat2; SLOTS],
    r2: &mut [Mat2; SLOTS],
) {
    for s in 0..3 {
        r0[HALF_BAND + s] += blocks[0][s];
        r1[HALF_BAND + s - 1] += blocks[1][s];
        r2[HALF_BAND + s - 2] += blocks[2][s];
    }
}
