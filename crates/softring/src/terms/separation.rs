//! Separation of two rods that start a step entangled: one's centre line
//! inside the other's, their surfaces overlapping, or their edges crossing
//! (a ring spawned or teleported into another). The barrier
//! ([`crate::terms::barrier`]) cannot act on such a pair: it keeps gaps
//! from closing, and so would keep crossed rods crossed. Instead each node
//! of one rod is pushed out of the other closed rod across its nearest
//! edge, until every gap is open again; from the next step on the barrier
//! takes over.
//!
//! With `s = (w × e)/|e|` the node's signed distance to the line of that
//! edge (`w = p − a`, `e = b − a`; positive outside: the edges of an
//! anticlockwise ring have the inside on their left, the orientation `o`
//! flips it for a clockwise one) and `δ = ξ + g − o s` how far the node is
//! from a gap of `g` (ξ the sum of the rods' radii), the energy is a
//! Huber penalty whose force fades deep inside: with `k` its stiffness,
//! - `½ k δ²` for `0 < δ ≤ g`,
//! - `k g (δ − g/2)` for `g < δ ≤ D`: the force is at most `k g`,
//! - then the force `k g (2 − δ/D)` falls to zero at `δ = 2D` (deep inside
//!   a ring the nearest edge is no guide out: at its centre every edge is);
//! - 0 for `δ ≤ 0`.
//!
//! The frame of each pair is taken at the step's start and held through
//! it: the nearest edge, and `s` continued linearly from there,
//! `s ≈ s₀ + ∇s₀·(x − x₀)`. Within a step the energy is then a smooth
//! function of one linear form, its Hessian the rank-one `E'' ∇δ ∇δᵀ`, and
//! Newton's method converges (the nearest edge changing within the step,
//! where two edges' normals differ, would make the force jump). A viscous
//! force `−c δ̇ ∇δ` on the rate of the depth (the dissipation `½ c δ̇²`)
//! keeps the separation slow: the rods part at about
//! [`Separation::speed`].
//!
//! Positions of one pair are ordered `(p, a, b)` as the barrier's.

use crate::math::{Vec2, cross};
use crate::terms::barrier::{CrossForms, Feature, PairMatrix, PairVector, closest_feature};

/// One pair's separation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Separation {
    /// ξ: the centre-line distance at which the rods' surfaces touch, m.
    pub thickness: f64,
    /// g: the gap the node is pushed to, m (the penalty's quadratic range).
    pub target: f64,
    /// k: the penalty's stiffness, N/m; its largest force is `k g`.
    pub stiffness: f64,
    /// c: the viscosity on the rate of the node's signed distance, N·s/m.
    pub viscosity: f64,
    /// D: the depth past which the push fades, m (at least `g`).
    pub fade: f64,
}

/// The signed distance `s = (w × e)/|e|` of `p` to the line through `a`
/// and `b` (`w = p − a`, `e = b − a`; positive on the right of `a → b`),
/// its gradient and its Hessian over `(p, a, b)`.
pub fn line_distance_derivatives(p: Vec2, a: Vec2, b: Vec2) -> (f64, PairVector, PairMatrix) {
    let x = PairVector::from_column_slice(&[p.x, p.y, a.x, a.y, b.x, b.y]);
    // s = c q^(−1/2) (see `CrossForms`).
    let CrossForms { c, gc, hc, q, gq, hq } = CrossForms::at(&x);
    let r = 1.0 / q.sqrt();
    let r3 = r * r * r;
    let value = c * r;
    let gradient = r * gc - 0.5 * c * r3 * gq;
    let hessian = r * hc - 0.5 * r3 * (gc * gq.transpose() + gq * gc.transpose()) - 0.5 * c * r3 * hq
        + 0.75 * c * r3 * r * r * gq * gq.transpose();
    (value, gradient, hessian)
}

impl Separation {
    /// The separation speed, m/s: a node pushed by the largest force moves
    /// at it against the viscosity alone.
    pub fn speed(&self) -> f64 {
        self.stiffness * self.target / self.viscosity
    }

    /// `E(δ)`, `E'(δ)`, `E''(δ)`.
    pub fn scalar(&self, delta: f64) -> (f64, f64, f64) {
        let (k, g, f) = (self.stiffness, self.target, self.fade.max(self.target));
        if !(delta > 0.0) {
            (0.0, 0.0, 0.0)
        } else if delta <= g {
            (0.5 * k * delta * delta, k * delta, k)
        } else if delta <= f {
            (k * g * (delta - 0.5 * g), k * g, 0.0)
        } else if delta <= 2.0 * f {
            let u = delta - f;
            (
                k * g * (f - 0.5 * g + u - 0.5 * u * u / f),
                k * g * (1.0 - u / f),
                -k * g / f,
            )
        } else {
            (k * g * (1.5 * f - 0.5 * g), 0.0, 0.0)
        }
    }

    /// δ for a node at signed line distance `s` from an edge of a ring of
    /// orientation `o` (+1 anticlockwise, −1 clockwise).
    pub fn depth(&self, s: f64, orientation: f64) -> f64 {
        self.thickness + self.target - orientation * s
    }

    /// The frame of node `p` against edge `a b` of a ring of orientation
    /// `o` at the step's start: δ₀ and `∇δ` over `(p, a, b)`. Where the
    /// closest point of the edge is an end (`p` in the wedge of a corner:
    /// outside a convex one, inside a reflex one), the distance is the
    /// end's, signed by `inside` (whether `p` lies inside the ring): it
    /// meets the line's where the wedge meets the edge, and two edges
    /// sharing that end give the same frame.
    pub fn frame(&self, p: Vec2, a: Vec2, b: Vec2, orientation: f64, inside: bool) -> (f64, [Vec2; 3]) {
        let corner = |v: Vec2, at_a: bool| {
            let (offset, sigma) = (p - v, if inside { -1.0 } else { 1.0 });
            let d = offset.norm();
            let n = offset / d;
            let g = [-sigma * n, sigma * n];
            let gradient = if at_a {
                [g[0], g[1], Vec2::zeros()]
            } else {
                [g[0], Vec2::zeros(), g[1]]
            };
            (self.thickness + self.target - sigma * d, gradient)
        };
        match closest_feature(p, a, b) {
            Feature::A => corner(a, true),
            Feature::B => corner(b, false),
            Feature::Interior => {
                let (s, gs, _) = line_distance_derivatives(p, a, b);
                let g = -orientation * gs;
                (
                    self.depth(s, orientation),
                    [0, 1, 2].map(|k| Vec2::new(g[2 * k], g[2 * k + 1])),
                )
            }
        }
    }
}

/// Whether segments `a b` and `c d` cross or touch, exactly up to the
/// rounding of the cross products.
pub fn segments_cross(a: Vec2, b: Vec2, c: Vec2, d: Vec2) -> bool {
    let side = |p: Vec2, q: Vec2, r: Vec2| cross(q - p, r - p);
    let (d1, d2) = (side(c, d, a), side(c, d, b));
    let (d3, d4) = (side(a, b, c), side(a, b, d));
    let opposite = |u: f64, v: f64| (u > 0.0 && v < 0.0) || (u < 0.0 && v > 0.0);
    if opposite(d1, d2) && opposite(d3, d4) {
        return true;
    }
    let on = |p: Vec2, q: Vec2, r: Vec2| {
        r.x >= p.x.min(q.x) && r.x <= p.x.max(q.x) && r.y >= p.y.min(q.y) && r.y <= p.y.max(q.y)
    };
    (d1 == 0.0 && on(c, d, a))
        || (d2 == 0.0 && on(c, d, b))
        || (d3 == 0.0 && on(a, b, c))
        || (d4 == 0.0 && on(a, b, d))
}

/// Whether `p` lies inside the closed polygon `polygon` (crossing number:
/// a point on an edge may count either way).
pub fn inside(p: Vec2, polygon: &[Vec2]) -> bool {
    let mut inside = false;
    let n = polygon.len();
    for i in 0..n {
        let (a, b) = (polygon[i], polygon[if i + 1 == n { 0 } else { i + 1 }]);
        if (a.y > p.y) != (b.y > p.y) && p.x < a.x + (p.y - a.y) * (b.x - a.x) / (b.y - a.y) {
            inside = !inside;
        }
    }
    inside
}
