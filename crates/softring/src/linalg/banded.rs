//! Band LU with partial pivoting for the block-banded Newton matrix.
//!
//! A ring couples node i to i±1, i±2 cyclically. Renumbering the nodes in
//! the zig-zag order 0, N−1, 1, N−2, 2, … puts every coupled pair at most
//! 4 positions apart, so the cyclic block band becomes a plain band of 2×2
//! blocks with half-width 4: kl = ku = 9 scalar diagonals (an open rod keeps
//! its natural order: half-width 2, kl = ku = 5). The factorisation is the
//! textbook band elimination, O(N·kl·ku) work, no allocation after
//! construction. It first keeps the diagonal pivots, so the band does not
//! grow: the Newton matrix I − W A is M⁻¹(M − A) on free nodes, a row
//! scaling of a symmetric matrix that is positive definite unless the step
//! is long and the ring strongly compressed, and elimination without
//! interchanges is stable for it. If a pivot comes out non-positive or tiny,
//! it starts over with partial pivoting, whose interchanges widen the upper
//! band to kl + ku. Symmetric matrices (`factor_symmetric`) first try the
//! block LDLᵀ of [`block_ldlt`](super::block_ldlt) in the same order.

use super::block_ldlt::BlockLdlt;
use super::{BlockBand, FactorError, HALF_BAND, MAX_RANK, SparseSolver};

/// Views a slice of `M·k` values as `k` rows of `M`.
fn bytemuck_rows<const M: usize>(v: &mut [f64]) -> &mut [[f64; M]] {
    let (rows, rest) = v.as_chunks_mut::<M>();
    debug_assert!(rest.is_empty());
    rows
}

/// Right-hand sides one fused solve takes: the residual and the low-rank
/// columns.
const MAX_RHS: usize = MAX_RANK + 1;

/// A band LU factorisation, sized for one rod.
#[derive(Debug, Clone)]
pub struct BandedLu {
    n: usize,
    kl: usize,
    ku: usize,
    /// Leading dimension of the current layout, `kl + upper + 1`.
    ldab: usize,
    /// Column-major band storage: entry (r, c) at `ab[upper + r − c + c·ldab]`.
    ab: Vec<f64>,
    ipiv: Vec<usize>,
    /// Band position of each node.
    pos: Vec<usize>,
    scratch: Vec<f64>,
    /// Interleaved right-hand sides of `solve_many_in_place`.
    multi: Vec<f64>,
    /// |original diagonal| of the last matrix filled in.
    diag: Vec<f64>,
    /// Upper bandwidth of the factor U and of the layout: ku without row
    /// interchanges (a compact layout), kl + ku with them (room for fill-in).
    upper: usize,
    /// Whether `factor_symmetric` may use LDLᵀ (else it is plain `factor`).
    exploit_symmetry: bool,
    /// Whether the current factors are the block LDLᵀ in `block`.
    ldlt: bool,
    /// The symmetric fast path.
    block: BlockLdlt,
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
        let ldab = 2 * kl + ku + 1; // the widest layout
        let block = BlockLdlt::new(width, pos.clone());
        BandedLu {
            n,
            kl,
            ku,
            ldab,
            ab: vec![0.0; ldab * n],
            ipiv: vec![0; n],
            pos,
            scratch: vec![0.0; n],
            diag: vec![0.0; n],
            multi: vec![0.0; n * MAX_RHS],
            upper: kl + ku,
            exploit_symmetry: true,
            ldlt: false,
            block,
        }
    }

    /// The same solver with the block LDLᵀ on its portable path (no AVX2
    /// kernel even where the CPU has one), for comparing the two.
    pub fn without_simd(mut self) -> BandedLu {
        self.block = self.block.without_simd();
        self
    }

    /// The same solver, but `factor_symmetric` does a plain LU (the
    /// benchmark's "BandedLu" candidate).
    pub fn general(nodes: usize, closed: bool) -> BandedLu {
        BandedLu {
            exploit_symmetry: false,
            ..BandedLu::new(nodes, closed)
        }
    }

    /// Whether `factor_symmetric` uses LDLᵀ.
    pub fn exploits_symmetry(&self) -> bool {
        self.exploit_symmetry
    }

    /// Whether the last factorisation was LDLᵀ.
    pub fn was_ldlt(&self) -> bool {
        self.ldlt
    }

    /// Sub- and super-diagonal counts (kl, ku) of the reordered matrix.
    pub fn bandwidth(&self) -> (usize, usize) {
        (self.kl, self.ku)
    }

    #[inline]
    fn idx(&self, r: usize, c: usize) -> usize {
        self.upper + r - c + c * self.ldab
    }
}

/// Without interchanges, a pivot must stay above this fraction of its
/// original diagonal entry.
const PIVOT_FLOOR: f64 = 1e-10;

impl BandedLu {
    /// Copies `a` into the band storage: a compact layout, or with `fill_in`
    /// one with kl more rows above the band for the fill of row interchanges.
    fn fill(&mut self, a: &BlockBand, fill_in: bool) {
        self.upper = if fill_in { self.kl + self.ku } else { self.ku };
        self.ldab = self.kl + self.upper + 1;
        self.ab[..self.ldab * self.n].fill(0.0);
        a.for_each(|i, j, b| {
            let (pi, pj) = (2 * self.pos[i], 2 * self.pos[j]);
            for r in 0..2 {
                for c in 0..2 {
                    let k = self.idx(pi + r, pj + c);
                    self.ab[k] += b[(r, c)];
                }
            }
        });
        for (j, d) in self.diag.iter_mut().enumerate() {
            *d = self.ab[self.upper + j * self.ldab].abs();
        }
    }

    /// Band elimination. Without `pivoting` it keeps the diagonal pivots, so
    /// the upper band does not grow, and returns `Ok(false)` at the first
    /// pivot that is not positive and above [`PIVOT_FLOOR`] times its original
    /// diagonal (the caller refills and pivots). With `pivoting`, partial
    /// pivoting.
    fn eliminate(&mut self, pivoting: bool) -> Result<bool, FactorError> {
        let (n, kl, ku) = (self.n, self.kl, self.ku);
        let kv = self.upper;
        let ldab = self.ldab;
        let ab = &mut self.ab;
        let mut ju = 0;
        for j in 0..n {
            let km = kl.min(n - 1 - j);
            let col = kv + j * ldab;
            let mut t = 0;
            if pivoting {
                let mut best = ab[col].abs();
                for s in 1..=km {
                    let v = ab[col + s].abs();
                    if v > best {
                        best = v;
                        t = s;
                    }
                }
            } else if !(ab[col] > PIVOT_FLOOR * self.diag[j]) {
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
            // Columns right of j live past (j + 1)·ldab: split to update them
            // against the multipliers of column j without index checks.
            let (left, right) = ab.split_at_mut((j + 1) * ldab);
            let multipliers = &left[col + 1..=col + km];
            for c in j + 1..=ju {
                let at = (c - j - 1) * ldab + kv + j - c;
                let f = right[at];
                if f != 0.0 {
                    for (t, l) in right[at + 1..=at + km].iter_mut().zip(multipliers) {
                        *t -= l * f;
                    }
                }
            }
        }
        Ok(true)
    }

    /// Forward and back substitution for `M` right-hand sides at once
    /// (`b` and `more`, M = 1 + more.len()), interleaved in `multi`.
    fn solve_fused<const M: usize>(&mut self, b: &mut [f64], more: &mut [Vec<f64>]) {
        let (n, kl, kv, ldab) = (self.n, self.kl, self.upper, self.ldab);
        let x: &mut [[f64; M]] = bytemuck_rows(&mut self.multi[..n * M]);
        for (node, &p) in self.pos.iter().enumerate() {
            for r in 0..2 {
                let (row, dof) = (2 * p + r, 2 * node + r);
                x[row][0] = b[dof];
                for (c, v) in more.iter().enumerate() {
                    x[row][1 + c] = v[dof];
                }
            }
        }
        for j in 0..n {
            let p = self.ipiv[j];
            if p != j {
                x.swap(j, p);
            }
            let col = kv + j * ldab;
            let xj = x[j];
            for s in 1..=kl.min(n - 1 - j) {
                let l = self.ab[col + s];
                let row = &mut x[j + s];
                for c in 0..M {
                    row[c] -= l * xj[c];
                }
            }
        }
        for j in (0..n).rev() {
            let col = kv + j * ldab;
            let inv = 1.0 / self.ab[col];
            for c in 0..M {
                x[j][c] *= inv;
            }
            let xj = x[j];
            for i in j.saturating_sub(kv)..j {
                let u = self.ab[col + i - j];
                let row = &mut x[i];
                for c in 0..M {
                    row[c] -= u * xj[c];
                }
            }
        }
        for (node, &p) in self.pos.iter().enumerate() {
            for r in 0..2 {
                let (row, dof) = (2 * p + r, 2 * node + r);
                b[dof] = x[row][0];
                for (c, v) in more.iter_mut().enumerate() {
                    v[dof] = x[row][1 + c];
                }
            }
        }
    }

    /// Whether the last factorisation needed row interchanges.
    pub fn pivoted(&self) -> bool {
        self.upper > self.ku
    }
}

impl SparseSolver for BandedLu {
    fn factor(&mut self, a: &BlockBand) -> Result<(), FactorError> {
        self.ldlt = false;
        self.fill(a, false);
        if !self.eliminate(false)? {
            self.fill(a, true);
            self.eliminate(true)?;
        }
        Ok(())
    }

    fn factor_symmetric(&mut self, a: &BlockBand) -> Result<(), FactorError> {
        if !self.exploit_symmetry {
            return self.factor(a);
        }
        if self.block.factor(a, PIVOT_FLOOR) {
            self.ldlt = true;
            return Ok(());
        }
        self.factor(a)
    }

    fn solve_in_place(&mut self, b: &mut [f64]) {
        if self.ldlt {
            return self.block.solve_in_place(b);
        }
        let (n, kl, kv, ldab) = (self.n, self.kl, self.upper, self.ldab);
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
            for i in j.saturating_sub(kv)..j {
                x[i] -= self.ab[col + i - j] * xj;
            }
        }
        for (node, &p) in self.pos.iter().enumerate() {
            b[2 * node] = x[2 * p];
            b[2 * node + 1] = x[2 * p + 1];
        }
    }

    /// One pass over the factors for all right-hand sides (the Woodbury
    /// solves): the factors are streamed from memory once, not k + 1 times.
    fn solve_many_in_place(&mut self, b: &mut [f64], more: &mut [Vec<f64>]) {
        if self.ldlt {
            return self.block.solve_many_in_place(b, more);
        }
        match more.len() {
            0 => self.solve_in_place(b),
            1 => self.solve_fused::<2>(b, more),
            2 => self.solve_fused::<3>(b, more),
            3 => self.solve_fused::<4>(b, more),
            4 => self.solve_fused::<5>(b, more),
            k => panic!("at most {MAX_RANK} extra right-hand sides, got {k}"),
        }
    }

    fn heap_bytes(&self) -> usize {
        (self.ab.capacity() + self.scratch.capacity() + self.diag.capacity() + self.multi.capacity()) * 8
            + (self.ipiv.capacity() + self.pos.capacity()) * std::mem::size_of::<usize>()
            + self.block.heap_bytes()
    }
}
