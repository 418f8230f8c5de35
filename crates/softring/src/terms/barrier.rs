//! Contact barrier between a node and an edge of a rod (DESIGN §11, after
//! IPC): `E = κ b(d)`, `b(d) = −(d − d̂)² ln(d/d̂)` for `0 < d < d̂` and 0
//! beyond, with `d = dist(x_p, segment x_a x_b) − ξ` the gap between the
//! two rods' surfaces (ξ the sum of their radii). The energy is C² in the
//! positions, grows without bound as the surfaces meet, and pushes the node
//! and the edge apart along the line between the node and its closest
//! point on the edge: equal and opposite forces.
//!
//! Positions of one pair are ordered `(p, a, b)`: gradients are 6-vectors
//! and Hessians 6×6 matrices in that order.

use crate::math::{Mat2, Vec2};
use nalgebra::{SMatrix, SVector};

/// A 6-vector over the pair's coordinates `(p, a, b)`.
pub type PairVector = SVector<f64, 6>;
/// A 6×6 matrix over the pair's coordinates `(p, a, b)`.
pub type PairMatrix = SMatrix<f64, 6, 6>;

/// The parameters of one pair's barrier.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Barrier {
    /// ξ: the centre-line distance at which the rods' surfaces touch, m.
    pub thickness: f64,
    /// d̂: the gap below which the barrier acts, m.
    pub reach: f64,
    /// κ: the barrier's stiffness, N/m (its force at `d = d̂/2` is about
    /// `1.19 κ d̂`).
    pub stiffness: f64,
}

/// The closest-point feature of a segment: an end or the interior.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Feature {
    /// The end a.
    A,
    /// The end b.
    B,
    /// The open segment between them.
    Interior,
}

/// Which feature of segment `a b` is closest to `p`.
pub fn closest_feature(p: Vec2, a: Vec2, b: Vec2) -> Feature {
    let e = b - a;
    let t = (p - a).dot(&e);
    if !(t > 0.0) {
        Feature::A
    } else if t >= e.norm_squared() {
        Feature::B
    } else {
        Feature::Interior
    }
}

/// The distance from `p` to segment `a b`.
pub fn distance(p: Vec2, a: Vec2, b: Vec2) -> f64 {
    squared_distance(p, a, b, closest_feature(p, a, b)).sqrt()
}

/// The squared distance from `p` to the segment's `feature` (the line
/// through a and b for the interior).
fn squared_distance(p: Vec2, a: Vec2, b: Vec2, feature: Feature) -> f64 {
    match feature {
        Feature::A => (p - a).norm_squared(),
        Feature::B => (p - b).norm_squared(),
        Feature::Interior => {
            let e = b - a;
            let c = crate::math::cross(e, p - a);
            c * c / e.norm_squared()
        }
    }
}

/// `B` with `B (p, a, b) = u − v` for the pair's coordinates, i.e. the
/// difference of two of the three points.
fn difference(u: usize, v: usize) -> SMatrix<f64, 2, 6> {
    let mut m = SMatrix::<f64, 2, 6>::zeros();
    m.fixed_view_mut::<2, 2>(0, 2 * u).copy_from(&Mat2::identity());
    m.fixed_view_mut::<2, 2>(0, 2 * v).copy_from(&(-Mat2::identity()));
    m
}

/// The pair's cross product `c = w × e` (`w = p − a`, `e = b − a`) and
/// `q = |e|²`, both quadratic forms of the pair's coordinates `x`: their
/// values, gradients and (constant) Hessians.
pub(crate) struct CrossForms {
    pub(crate) c: f64,
    pub(crate) gc: PairVector,
    pub(crate) hc: PairMatrix,
    pub(crate) q: f64,
    pub(crate) gq: PairVector,
    pub(crate) hq: PairMatrix,
}

impl CrossForms {
    /// The forms at `x = (p, a, b)`.
    pub(crate) fn at(x: &PairVector) -> CrossForms {
        // c = wᵀ J e (J the cross product's matrix), q = eᵀ e.
        let (bw, be) = (difference(0, 1), difference(2, 1));
        let j = Mat2::new(0.0, 1.0, -1.0, 0.0);
        let hc = bw.transpose() * j * be + be.transpose() * j.transpose() * bw;
        let hq = 2.0 * be.transpose() * be;
        let (c, q) = (0.5 * x.dot(&(hc * x)), 0.5 * x.dot(&(hq * x)));
        CrossForms {
            c,
            gc: hc * x,
            hc,
            q,
            gq: hq * x,
            hq,
        }
    }
}

/// The squared distance `D` from `p` to the segment, its gradient and its
/// Hessian over `(p, a, b)`, on the closest feature (each feature's formula
/// is a polynomial or rational function of the coordinates: an end's is
/// `|p − a|²`, the interior's `((b − a) × (p − a))² / |b − a|²`).
fn squared_distance_derivatives(p: Vec2, a: Vec2, b: Vec2) -> (f64, PairVector, PairMatrix) {
    let x = PairVector::from_column_slice(&[p.x, p.y, a.x, a.y, b.x, b.y]);
    let end = |m: SMatrix<f64, 2, 6>| {
        let r = m * x;
        let mtm = m.transpose() * m;
        (r.norm_squared(), 2.0 * mtm * x, 2.0 * mtm)
    };
    match closest_feature(p, a, b) {
        Feature::A => end(difference(0, 1)),
        Feature::B => end(difference(0, 2)),
        Feature::Interior => {
            // D = c²/q (see `CrossForms`).
            let CrossForms { c, gc, hc, q, gq, hq } = CrossForms::at(&x);
            let inv_q = 1.0 / q;
            let value = c * c * inv_q;
            let gradient = 2.0 * c * inv_q * gc - c * c * inv_q * inv_q * gq;
            let cross_terms = gc * gq.transpose() + gq * gc.transpose();
            let hessian = 2.0 * inv_q * (gc * gc.transpose() + c * hc)
                - 2.0 * c * inv_q * inv_q * cross_terms
                - c * c * inv_q * inv_q * hq
                + 2.0 * c * c * inv_q * inv_q * inv_q * gq * gq.transpose();
            (value, gradient, hessian)
        }
    }
}

/// The distance from `p` to segment `a b`, its gradient and its Hessian
/// over `(p, a, b)`: from `d = √D`, `∇d = ∇D/2d`,
/// `∇²d = ∇²D/2d − ∇D∇Dᵀ/4d³`.
pub fn distance_derivatives(p: Vec2, a: Vec2, b: Vec2) -> (f64, PairVector, PairMatrix) {
    let (big_d, g, h) = squared_distance_derivatives(p, a, b);
    let d = big_d.sqrt();
    let gradient = g / (2.0 * d);
    let hessian = h / (2.0 * d) - g * g.transpose() / (4.0 * d * d * d);
    (d, gradient, hessian)
}

/// `b(d)`, `b'(d)`, `b''(d)` of the scalar barrier with reach `d̂`
/// (all zero for `d ≥ d̂`; `d` must be positive).
pub fn scalar(d: f64, reach: f64) -> (f64, f64, f64) {
    if d >= reach {
        return (0.0, 0.0, 0.0);
    }
    let (s, l) = (d - reach, (d / reach).ln());
    let value = -s * s * l;
    let first = -2.0 * s * l - s * s / d;
    let second = -2.0 * l - 4.0 * s / d + s * s / (d * d);
    (value, first, second)
}

impl Barrier {
    /// The gap `d` of node `p` to edge `a b`: the surface distance.
    pub fn gap(&self, p: Vec2, a: Vec2, b: Vec2) -> f64 {
        distance(p, a, b) - self.thickness
    }

    /// The pair's energy (infinite at or below a zero gap).
    pub fn energy(&self, p: Vec2, a: Vec2, b: Vec2) -> f64 {
        let d = self.gap(p, a, b);
        if !(d > 0.0) {
            return f64::INFINITY;
        }
        self.stiffness * scalar(d, self.reach).0
    }

    /// The pair's gap, energy gradient and Hessian over `(p, a, b)`, or
    /// `None` when the gap is at least the reach (no force) or not positive
    /// (no finite energy).
    pub fn derivatives(&self, p: Vec2, a: Vec2, b: Vec2) -> Option<(f64, PairVector, PairMatrix)> {
        let gap = self.gap(p, a, b);
        if !(gap > 0.0) || gap >= self.reach {
            return None;
        }
        let (dist, gd, hd) = distance_derivatives(p, a, b);
        let (_, first, second) = scalar(dist - self.thickness, self.reach);
        let k = self.stiffness;
        let gradient = (k * first) * gd;
        let hessian = (k * second) * gd * gd.transpose() + (k * first) * hd;
        Some((gap, gradient, hessian))
    }
}

/// A pair's barrier along its normal: the energy's derivatives in the gap.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NormalDerivatives {
    /// The gap d, m.
    pub gap: f64,
    /// `κ b'(d)`, N (≤ 0: the barrier pushes the node away).
    pub first: f64,
    /// `κ b''(d)`, N/m (≥ 0).
    pub second: f64,
    /// The unit normal from the closest point on the edge to the node.
    pub normal: Vec2,
    /// The closest point's place on the edge (0 at a, 1 at b).
    pub along: f64,
    /// The centre-line distance from the node to the edge, m.
    pub distance: f64,
}

/// A rank-one part `λ v vᵀ` of a pair's Hessian: λ and `v` over the pair's
/// points `(p, a, b)`.
pub type RankOne = (f64, [Vec2; 3]);

impl NormalDerivatives {
    /// The curvature part `κ b'(d) ∇²d` of the pair's Hessian (the rest of
    /// it is the Gauss–Newton part `κ b''(d) (w ⊗ n)(w ⊗ n)ᵀ`), as at most
    /// two rank-one parts (the second's λ is 0 where there is one), exact;
    /// `edge` is `b − a`. Indefinite: pressed together, the pair resists
    /// the edge turning under the node but not the node rolling off an
    /// end. With the tangent t (from a towards b) and the slip
    /// `u = t·(δp − (1 − α)δa − αδb)` of the node past the closest point:
    /// - at an end (α = 0 or 1), `d = |p − c|`: `∇²d = (I − nnᵀ)/h` on the
    ///   slip, h the centre-line distance;
    /// - over the interior, with the edge's turn `φ = n·(δb − δa)/ℓ`, the
    ///   distance to the line is `d + n·δ(p − c) − φ u − (h/2) φ²` to
    ///   second order: `∇²d = −(U Φᵀ + Φ Uᵀ) − h Φ Φᵀ` (U, Φ the gradients
    ///   of u and φ), split by the eigenvectors of its 2×2 form in
    ///   `(U, ℓΦ)`.
    pub fn curvature_terms(&self, edge: Vec2) -> [RankOne; 2] {
        let (n, f) = (self.normal, self.first);
        let length = edge.norm();
        // Perpendicular to n, the way from a to b (at an end either way).
        let t = Vec2::new(-n.y, n.x);
        let t = if t.dot(&edge) < 0.0 { -t } else { t };
        let slip = [t, (self.along - 1.0) * t, -self.along * t];
        let none = (0.0, [Vec2::zeros(); 3]);
        if self.along <= 0.0 || self.along >= 1.0 {
            return [(f / self.distance, slip), none];
        }
        // The form f/ℓ [[0, −1], [−1, −β]] in (U, ℓΦ), β = h/ℓ: eigenvalues
        // μ = (−β ± √(β² + 4))/2, eigenvectors (1, −μ).
        let beta = self.distance / length;
        let root = (beta * beta + 4.0).sqrt();
        let turn = [Vec2::zeros(), -n, n];
        [0.5 * (root - beta), -0.5 * (root + beta)].map(|mu| {
            let norm = 1.0 / (1.0 + mu * mu).sqrt();
            let v = [0, 1, 2].map(|k| norm * (slip[k] - mu * turn[k]));
            (f / length * mu, v)
        })
    }
}

impl Barrier {
    /// The barrier of the pair `[p, a, b]` in its normal direction, or
    /// `None` outside `0 < d < d̂`. With `w = (1, t − 1, −t)` the weights of
    /// the closest point `c = a + t(b − a)`, the gradient is
    /// `∇E = κ b'(d) (w ⊗ n)` (exact, t clamped to the edge) and
    /// `κ b''(d) (w ⊗ n)(w ⊗ n)ᵀ` the Gauss–Newton part of the Hessian.
    pub fn normal_derivatives(&self, [p, a, b]: [Vec2; 3]) -> Option<NormalDerivatives> {
        let e = b - a;
        let along = ((p - a).dot(&e) / e.norm_squared()).clamp(0.0, 1.0);
        let offset = p - (a + along * e);
        let distance = offset.norm();
        let gap = distance - self.thickness;
        if !(gap > 0.0) || gap >= self.reach {
            return None;
        }
        let (_, first, second) = scalar(gap, self.reach);
        Some(NormalDerivatives {
            gap,
            first: self.stiffness * first,
            second: self.stiffness * second,
            normal: offset / distance,
            along,
            distance,
        })
    }
}

/// The positive part of a symmetric 6×6 matrix as eigenpairs `(λ, v)`,
/// `λ > 0` (a Newton matrix needs the barrier's Hessian positive
/// semi-definite, as IPC projects it). Eigenvalues below `1e-12 λ_max` are
/// dropped. Returns how many of `out` it filled.
pub fn positive_part(h: &PairMatrix, out: &mut [(f64, PairVector); 6]) -> usize {
    let eigen = nalgebra::SymmetricEigen::new(*h);
    let largest = eigen.eigenvalues.max();
    let mut count = 0;
    for k in 0..6 {
        let lambda = eigen.eigenvalues[k];
        if lambda > 1e-12 * largest && lambda > 0.0 {
            out[count] = (lambda, eigen.eigenvectors.column(k).into_owned());
            count += 1;
        }
    }
    count
}
