//! Small 2D helpers shared by the energy terms.

use nalgebra::{Matrix2, Vector2};

/// A 2D vector (f64, SI units).
pub type Vec2 = Vector2<f64>;
/// A 2×2 matrix block.
pub type Mat2 = Matrix2<f64>;

/// The scalar cross product `a × b = a.x b.y − a.y b.x`.
#[inline]
pub fn cross(a: Vec2, b: Vec2) -> f64 {
    a.x * b.y - a.y * b.x
}

/// `J a`: `a` rotated by +90° (J is the DESIGN §2 rotation).
#[inline]
pub fn perp(a: Vec2) -> Vec2 {
    Vec2::new(-a.y, a.x)
}

/// The rotation by +90° as a matrix, `J = [[0, −1], [1, 0]]`.
#[inline]
pub fn rot90() -> Mat2 {
    Mat2::new(0.0, -1.0, 1.0, 0.0)
}

/// The node after `i` on a ring of `n` nodes.
#[inline]
pub fn next(i: usize, n: usize) -> usize {
    if i + 1 == n { 0 } else { i + 1 }
}

/// The node before `i` on a ring of `n` nodes.
#[inline]
pub fn prev(i: usize, n: usize) -> usize {
    if i == 0 { n - 1 } else { i - 1 }
}

/// Signed polygon area by the shoelace formula, `A = ½ Σ x_i × x_{i+1}`
/// (DESIGN §2): positive for counter-clockwise nodes.
pub fn polygon_area(x: &[Vec2]) -> f64 {
    let (Some(&first), Some(&last)) = (x.first(), x.last()) else {
        return 0.0;
    };
    // Edges in node order, the closing one last.
    let twice = x.windows(2).fold(0.0, |sum, w| sum + cross(w[0], w[1])) + cross(last, first);
    0.5 * twice
}

/// Whether every component of `v` is finite, by one sum (a NaN or an
/// infinity makes it non-finite) instead of a test per component; sums past
/// ±1.8e308 count as non-finite too.
#[inline]
pub fn all_finite(v: &[Vec2]) -> bool {
    v.iter().map(|v| v.x + v.y).sum::<f64>().is_finite()
}

/// [`all_finite`] for plain values.
#[inline]
pub fn all_finite_values(v: &[f64]) -> bool {
    v.iter().sum::<f64>().is_finite()
}

/// Mass-weighted mean of `values`.
pub fn weighted_mean(mass: &[f64], values: &[Vec2]) -> Vec2 {
    let mut sum = Vec2::zeros();
    let mut total = 0.0;
    for (m, v) in mass.iter().zip(values) {
        sum += *m * v;
        total += m;
    }
    sum / total
}
