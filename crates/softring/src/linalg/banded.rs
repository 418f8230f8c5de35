//! Band LU with partial pivoting for the block-banded Newton matrix.
//!
//! A ring couples node i to i±1, i±2 cyclically. Renumbering the nodes in
//! the zig-zag order 0, N−1, 1, N−2, 2, … puts every coupled pair at most
//! 4 positions apart, so the cyclic block band becomes a plain band of 2×2
//! blocks with half-width 4: kl = ku = 9 scalar diagonals (an open rod keeps
//! its natural order: half-width 2, kl = ku = 5). The factorisation is the
//! textbook band elimination, O(N·kl·ku) work, no allocation after
//! construction. It first keeps the diagonal pivots (threshold pivoting:
//! each must be at least 0.1 of its column's largest entry, which the
//! diagonally heavy Newton matrix I − W A nearly always passes), so the band
//! does not grow; if one fails it starts over with partial pivoting, whose
//! interchanges widen the upper band to kl + ku.

use super::{BlockBand, FactorError, HALF_BAND, SparseSolver};

/// A band LU factorisation, sized for one rod.
#[derive(Debug, Clone)]
pub struct BandedLu {
    n: usize,
    kl: usize,
    ku: usize,
    ldab: usize,
    /// Column-major band storage: entry (r, c) at `ab[kl + ku + r − c + c·ldab]`.
    ab: Vec<f64>,
    ipiv: Vec<usize>,
    /// Band position of each node.
    pos: Vec<usize>,
    scratch: Vec<f64>,
    /// Upper bandwidth of the factor U: ku, or kl + ku after interchanges.
    upper: usize,
}

impl BandedLu {
    /// Allocates for a rod of `nodes` nodes.
    pub fn new(nodes: usize, closed: bool) -> BandedLu {
        let pos: Vec<usize> = if closed {
            let mut pos = vec![0; nodes];
            for k in 0..nodes {
                let node = if k % 2 == 0 {
                    k / 2
                } else {
                    nodes - 1 - (k - 1) / 2
                };
                pos[node] = k;
            }
            pos
        } else {
            (0..nodes).collect()
        };
        // Block half-width: the largest position gap between coupled nodes.
        let probe = BlockBand::new(nodes, closed);
        let mut width = 0;
        for i in 0..nodes {
            for d in -(HALF_BAND as isize)..=HALF_BAND as isize {
                if let Some(j) = probe.column(i, d) {
                    width = width.max(pos[i].abs_diff(pos[j]));
                }
            }
        }
        let n = 2 * nodes;
        let kl = (2 * width + 1).min(n - 1);
        let ku = kl;
        let ldab = 2 * kl + ku + 1;
        BandedLu {
            n,
            kl,
            ku,
            ldab,
            ab: vec![0.0; ldab * n],
            ipiv: vec![0; n],
            pos,
            scratch: vec![0.0; n],
            upper: kl + ku,
        }
    }

    /// Sub- and super-diagonal counts (kl, ku) of the reordered matrix.
    pub fn bandwidth(&self) -> (usize, usize) {
        (self.kl, self.ku)
    }

    #[inline]
    fn idx(&self, r: usize, c: usize) -> usize {
        self.kl + self.ku + r - c + c * self.ldab
    }
}

/// A diagonal pivot at least this fraction of its column's largest entry is
/// kept without a row interchange (threshold pivoting).
const PIVOT_THRESHOLD: f64 = 0.1;

impl BandedLu {
    fn fill(&mut self, a: &BlockBand) {
        self.ab.fill(0.0);
        a.for_each(|i, j, b| {
            let (pi, pj) = (2 * self.pos[i], 2 * self.pos[j]);
            for r in 0..2 {
                for c in 0..2 {
                    let k = self.idx(pi + r, pj + c);
                    self.ab[k] += b[(r, c)];
                }
            }
        });
    }

    /// Band elimination. Without `pivoting` it keeps every diagonal pivot
    /// that passes the threshold test, so the upper band does not grow, and
    /// returns `Ok(false)` at the first one that fails (the caller refills
    /// and pivots). With `pivoting`, partial pivoting.
    fn eliminate(&mut self, pivoting: bool) -> Result<bool, FactorError> {
        let (n, kl, ku) = (self.n, self.kl, self.ku);
        let kv = kl + ku;
        let ldab = self.ldab;
        let ab = &mut self.ab;
        let mut ju = 0;
        for j in 0..n {
            let km = kl.min(n - 1 - j);
            let col = kv + j * ldab;
            let mut t = 0;
            let mut best = 0.0f64;
            for s in 1..=km {
                let v = ab[col + s].abs();
                if v > best {
                    best = v;
                    t = s;
                }
            }
            if ab[col].abs() >= best * if pivoting { 1.0 } else { PIVOT_THRESHOLD } {
                t = 0;
            } else if !pivoting {
                return Ok(false);
            }
            self.ipiv[j] = j + t;
            let piv = ab[col + t];
            if piv == 0.0 || !piv.is_finite() {
                return Err(FactorError::Singular);
            }
            ju = ju.max((j + ku + t).min(n - 1));
            if t != 0 {
                for c in j..=ju {
                    let base = kv + c * ldab - c;
                    ab.swap(base + j, base + j + t);
                }
            }
            let inv = 1.0 / piv;
            for s in 1..=km {
                ab[col + s] *= inv;
            }
            for c in j + 1..=ju {
                let base = kv + c * ldab - c;
                let f = ab[base + j];
                if f != 0.0 {
                    for s in 1..=km {
                        ab[base + j + s] -= ab[col + s] * f;
                    }
                }
            }
        }
        self.upper = if pivoting { kv } else { ku };
        Ok(true)
    }

    /// Whether the last factorisation needed row interchanges.
    pub fn pivoted(&self) -> bool {
        self.upper > self.ku
    }
}

impl SparseSolver for BandedLu {
    fn factor(&mut self, a: &BlockBand) -> Result<(), FactorError> {
        self.fill(a);
        if !self.eliminate(false)? {
            self.fill(a);
            self.eliminate(true)?;
        }
        Ok(())
    }

    fn solve_in_place(&mut self, b: &mut [f64]) {
        let (n, kl, kv, ldab) = (self.n, self.kl, self.kl + self.ku, self.ldab);
        let x = &mut self.scratch;
        for (node, &p) in self.pos.iter().enumerate() {
            x[2 * p] = b[2 * node];
            x[2 * p + 1] = b[2 * node + 1];
        }
        for j in 0..n {
            let p = self.ipiv[j];
            if p != j {
                x.swap(j, p);
            }
            let xj = x[j];
            if xj != 0.0 {
                let col = kv + j * ldab;
                for s in 1..=kl.min(n - 1 - j) {
                    x[j + s] -= self.ab[col + s] * xj;
                }
            }
        }
        for j in (0..n).rev() {
            let col = kv + j * ldab;
            x[j] /= self.ab[col];
            let xj = x[j];
            for i in j.saturating_sub(self.upper)..j {
                x[i] -= self.ab[col + i - j] * xj;
            }
        }
        for (node, &p) in self.pos.iter().enumerate() {
            b[2 * node] = x[2 * p];
            b[2 * node + 1] = x[2 * p + 1];
        }
    }

    fn heap_bytes(&self) -> usize {
        (self.ab.capacity() + self.scratch.capacity()) * 8
            + (self.ipiv.capacity() + self.pos.capacity()) * std::mem::size_of::<usize>()
    }
}
