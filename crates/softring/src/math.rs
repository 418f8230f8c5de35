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

/// `a` rotated counter-clockwise by the angle whose sine and cosine are given.
#[inline]
pub fn rotate(a: Vec2, sin: f64, cos: f64) -> Vec2 {
    Vec2::new(cos * a.x - sin * a.y, sin * a.x + cos * a.y)
}

/// Whether `a` is within `limit` of `b` in each coordinate.
#[inline]
pub fn near(a: Vec2, b: Vec2, limit: f64) -> bool {
    (a.x - b.x).abs() <= limit && (a.y - b.y).abs() <= limit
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

/// The first pair of non-adjacent edges of the closed polygon `pts` that
/// touch or cross, if any: a sweep over the edges sorted by their smallest
/// x (in `order`, a buffer reused between calls; sorted in place, so no
/// allocation once it has the capacity).
pub fn first_crossing(pts: &[Vec2], order: &mut Vec<usize>) -> Option<(usize, usize)> {
    let n = pts.len();
    let seg = |i: usize| (pts[i], pts[(i + 1) % n]);
    let min_x = |i: usize| pts[i].x.min(pts[(i + 1) % n].x);
    order.clear();
    order.extend(0..n);
    order.sort_unstable_by(|&a, &b| min_x(a).total_cmp(&min_x(b)).then(a.cmp(&b)));
    for (k, &i) in order.iter().enumerate() {
        let (a, b) = seg(i);
        let max_x = a.x.max(b.x);
        for &j in &order[k + 1..] {
            if min_x(j) > max_x {
                break;
            }
            let adjacent = (i + 1) % n == j || (j + 1) % n == i;
            if !adjacent && segments_touch(a, b, seg(j).0, seg(j).1) {
                return Some((i.min(j), i.max(j)));
            }
        }
    }
    None
}

/// Whether the closed polygon `pts` is star-shaped about `c`, going round
/// it once counter-clockwise: every edge subtends a positive angle at `c`
/// and the outline crosses the ray from `c` along +x exactly once (each
/// edge then turns by less than π about c, so its upward crossings of that
/// horizontal lie on the ray and count the turns). Such a polygon is simple:
/// an O(N) certificate that spares the sweep of [`first_crossing`] for
/// the usual, round ring.
pub fn star_shaped_about(pts: &[Vec2], c: Vec2) -> bool {
    let Some(&last) = pts.last() else { return false };
    let mut previous = last - c;
    let mut turns = 0usize;
    for &p in pts {
        let r = p - c;
        if !(cross(previous, r) > 0.0) {
            return false;
        }
        if previous.y < 0.0 && r.y >= 0.0 {
            turns += 1;
        }
        previous = r;
    }
    turns == 1
}

/// Whether segments ab and cd touch or cross.
fn segments_touch(a: Vec2, b: Vec2, c: Vec2, d: Vec2) -> bool {
    let o1 = cross(b - a, c - a);
    let o2 = cross(b - a, d - a);
    let o3 = cross(d - c, a - c);
    let o4 = cross(d - c, b - c);
    let on = |p: Vec2, q: Vec2, r: Vec2| {
        r.x >= p.x.min(q.x) && r.x <= p.x.max(q.x) && r.y >= p.y.min(q.y) && r.y <= p.y.max(q.y)
    };
    if o1 * o2 < 0.0 && o3 * o4 < 0.0 {
        return true;
    }
    (o1 == 0.0 && on(a, b, c))
        || (o2 == 0.0 && on(a, b, d))
        || (o3 == 0.0 && on(c, d, a))
        || (o4 == 0.0 && on(c, d, b))
}

/// A deterministic pseudo-random number in [−1, 1) from the linear
/// congruential state `k` (advanced), for the unit tests' random cases.
#[cfg(test)]
pub(crate) fn noise(k: &mut u64) -> f64 {
    *k = k
        .wrapping_mul(6364136223846793005)
        .wrapping_add(1442695040888963407);
    (*k >> 11) as f64 / (1u64 << 52) as f64 - 1.0
}
