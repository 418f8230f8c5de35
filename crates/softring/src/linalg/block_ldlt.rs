//! Block LDLᵀ of the symmetric Newton matrix on its 2×2 node blocks.
//!
//! The same zig-zag band as [`BandedLu`](super::banded::BandedLu) (block
//! half-width 4 for a ring, 2 for an open rod), factored block column by
//! block column: `D_k` is the 2×2 pivot block, `L_{k+s,k} = A_{k+s,k} D_k⁻¹`,
//! and `A_{k+t,k+s} −= L_{k+t,k} A_{k+s,k}ᵀ` for s ≤ t. The flops equal the
//! scalar band LDLᵀ's; what it saves is the scalar band's bookkeeping: the
//! blocks are read straight from the [`BlockBand`] (lower half only, no
//! zeroed full-band copy), every inner loop has a fixed length, and the 2×2
//! products are unrolled. It succeeds exactly when the scalar LDLᵀ in the
//! same order would (each scalar pivot positive and above a floor times its
//! original diagonal); otherwise the caller falls back to band LU.

use super::{BlockBand, HALF_BAND, MAX_RANK, SLOTS};
use crate::math::{Mat2, Vec2};

/// Largest block half-width after the zig-zag reordering.
pub const MAX_WIDTH: usize = 2 * HALF_BAND;

/// Column `k` of the lower block band: slot `s` holds block `(k + s, k)`.
type Column = [Mat2; MAX_WIDTH + 1];

/// Block LDLᵀ factors, sized for one rod.
#[derive(Debug, Clone)]
pub struct BlockLdlt {
    /// Block half-width (≤ [`MAX_WIDTH`]).
    width: usize,
    /// Band position of each node.
    pos: Vec<usize>,
    /// Lower block band by column; after factoring, slot 0 holds `D_k⁻¹`
    /// and slots s ≥ 1 hold `L_{k+s,k}`.
    columns: Vec<Column>,
    /// |original diagonal| of the last matrix, per node.
    diag: Vec<Vec2>,
    /// Right-hand sides in band order, interleaved (up to `MAX_RANK + 1`).
    scratch: Vec<Vec2>,
    /// Where each lower-half block of the [`BlockBand`] goes: (its index
    /// in the band, its index in the flattened columns), made on the first
    /// factorisation for that band's shape.
    gather: Vec<(usize, usize)>,
    /// The (nodes, closed) shape `gather` was made for.
    gathered_for: Option<(usize, bool)>,
    /// Whether the CPU has AVX2 and FMA (the elimination then takes the
    /// four-lane kernel).
    avx2_fma: bool,
}

impl BlockLdlt {
    /// Allocates for a band of block half-width `width` with node positions
    /// `pos`.
    pub fn new(width: usize, pos: Vec<usize>) -> BlockLdlt {
        assert!(width <= MAX_WIDTH, "block half-width {width} > {MAX_WIDTH}");
        let n = pos.len();
        BlockLdlt {
            width,
            pos,
            columns: vec![[Mat2::zeros(); MAX_WIDTH + 1]; n],
            diag: vec![Vec2::zeros(); n],
            scratch: vec![Vec2::zeros(); n * (MAX_RANK + 1)],
            gather: Vec::new(),
            gathered_for: None,
            avx2_fma: avx2_fma(),
        }
    }

    /// The same factors, computed without the AVX2 kernel (for comparing
    /// the two).
    pub fn without_simd(mut self) -> BlockLdlt {
        self.avx2_fma = false;
        self
    }

    /// Factors the symmetric `a`. Returns `false` (factors unusable) at the
    /// first scalar pivot that is not finite, not positive, or not above
    /// `floor` times its original diagonal entry.
    pub fn factor(&mut self, a: &BlockBand, floor: f64) -> bool {
        for c in &mut self.columns {
            *c = [Mat2::zeros(); MAX_WIDTH + 1];
        }
        // The lower half in band order: block (i, j) with pos i ≥ pos j.
        let shape = (a.nodes(), a.is_closed());
        if self.gathered_for != Some(shape) {
            self.gather.clear();
            for i in 0..a.nodes() {
                for slot in 0..SLOTS {
                    let Some(j) = a.column(i, slot as isize - HALF_BAND as isize) else {
                        continue;
                    };
                    let (pi, pj) = (self.pos[i], self.pos[j]);
                    if pi >= pj {
                        self.gather
                            .push((i * SLOTS + slot, pj * (MAX_WIDTH + 1) + (pi - pj)));
                    }
                }
            }
            self.gathered_for = Some(shape);
        }
        let flat = self.columns.as_flattened_mut();
        for &(source, target) in &self.gather {
            flat[target] += a.blocks[source];
        }
        for (d, c) in self.diag.iter_mut().zip(&self.columns) {
            *d = Vec2::new(c[0][(0, 0)].abs(), c[0][(1, 1)].abs());
        }
        #[cfg(target_arch = "x86_64")]
        if self.avx2_fma {
            // SAFETY: the CPU has AVX2 and FMA (checked in `new`).
            return unsafe { self.eliminate_columns_avx2(floor) };
        }
        self.eliminate_columns(floor, |head, rest, inv, m| match m {
            4 => eliminate(head, rest, inv, 4),
            2 => eliminate(head, rest, inv, 2),
            _ => eliminate(head, rest, inv, m),
        })
    }

    /// [`eliminate_columns`](Self::eliminate_columns) with the AVX2 + FMA
    /// kernel of [`avx2::eliminate`] (the same operations, each 2×2 block
    /// product as two fused multiply-adds on four lanes).
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    fn eliminate_columns_avx2(&mut self, floor: f64) -> bool {
        self.eliminate_columns(floor, |head, rest, inv, m| match m {
            // SAFETY (all three): this function only runs with AVX2 + FMA.
            4 => unsafe { avx2::eliminate::<4>(head, rest, inv, 4) },
            2 => unsafe { avx2::eliminate::<2>(head, rest, inv, 2) },
            _ => unsafe { avx2::eliminate::<0>(head, rest, inv, m) },
        })
    }

    /// The block columns one after the other: pivot tests, `D_k⁻¹`, and
    /// `kernel` for the elimination step.
    #[inline(always)]
    fn eliminate_columns(
        &mut self,
        floor: f64,
        kernel: impl Fn(&mut Column, &mut [Column], Mat2, usize),
    ) -> bool {
        let n = self.pos.len();
        let w = self.width;
        for k in 0..n {
            let m = w.min(n - 1 - k);
            // Only the lower triangle counts (as in a scalar LDLᵀ): rounding
            // makes the updated block slightly unsymmetric, and using both
            // halves lets that asymmetry grow along the band.
            let mut d = self.columns[k][0];
            d[(0, 1)] = d[(1, 0)];
            // The scalar pivots of the 2×2 block: d00 and its Schur complement
            // p1 = det/d00 (tested as det > floor·|a11|·d00: one division per
            // column, the inverse determinant, on the factorisation's
            // sequential path).
            let p0 = d[(0, 0)];
            if !(p0 > floor * self.diag[k].x) || !p0.is_finite() {
                return false;
            }
            let det = p0 * d[(1, 1)] - d[(1, 0)] * d[(1, 0)];
            if !(det > floor * self.diag[k].y * p0) || !det.is_finite() {
                return false;
            }
            let inv = Mat2::new(d[(1, 1)], -d[(0, 1)], -d[(1, 0)], d[(0, 0)]) * det.recip();
            // The full-width columns (all but the last w) take a loop of
            // fixed length, unrolled.
            let (head, rest) = self.columns[k..].split_first_mut().expect("column k exists");
            kernel(head, rest, inv, m);
        }
        true
    }

    /// Overwrites `b` (node-major, length 2N) with `A⁻¹ b`.
    pub fn solve_in_place(&mut self, b: &mut [f64]) {
        self.solve_many_in_place(b, &mut []);
    }

    /// Overwrites `b` and every vector in `more` (at most [`MAX_RANK`]) with
    /// `A⁻¹` times itself, in one pass over the factors.
    pub fn solve_many_in_place(&mut self, b: &mut [f64], more: &mut [Vec<f64>]) {
        match more.len() {
            0 => self.solve_fused::<1>(b, more),
            1 => self.solve_fused::<2>(b, more),
            2 => self.solve_fused::<3>(b, more),
            3 => self.solve_fused::<4>(b, more),
            4 => self.solve_fused::<5>(b, more),
            k => panic!("at most {MAX_RANK} extra right-hand sides, got {k}"),
        }
    }

    /// Substitution for `M = 1 + more.len()` right-hand sides at once.
    fn solve_fused<const M: usize>(&mut self, b: &mut [f64], more: &mut [Vec<f64>]) {
        let n = self.pos.len();
        let w = self.width;
        let (x, _) = self.scratch[..n * M].as_chunks_mut::<M>();
        for (&[u, v], &p) in b.as_chunks::<2>().0.iter().zip(&self.pos) {
            x[p][0] = Vec2::new(u, v);
        }
        for (c, extra) in more.iter().enumerate() {
            for (&[u, v], &p) in extra.as_chunks::<2>().0.iter().zip(&self.pos) {
                x[p][1 + c] = Vec2::new(u, v);
            }
        }
        // Two right-hand sides fill a register per row; one does not (a
        // register of two rows would be read across two earlier stores,
        // which the store buffer cannot forward: slower than SSE2).
        #[cfg(target_arch = "x86_64")]
        if M == 2 && self.avx2_fma {
            let x = x.as_flattened_mut().as_chunks_mut::<2>().0;
            // SAFETY: the CPU has AVX2 and FMA (checked in `new`).
            unsafe { substitute_two_avx2(&self.columns, w, x) };
        } else {
            substitute(&self.columns, w, x);
        }
        #[cfg(not(target_arch = "x86_64"))]
        substitute(&self.columns, w, x);
        for (pair, &p) in b.as_chunks_mut::<2>().0.iter_mut().zip(&self.pos) {
            *pair = [x[p][0].x, x[p][0].y];
        }
        for (c, v) in more.iter_mut().enumerate() {
            for (pair, &p) in v.as_chunks_mut::<2>().0.iter_mut().zip(&self.pos) {
                *pair = [x[p][1 + c].x, x[p][1 + c].y];
            }
        }
    }

    /// Heap bytes held.
    pub fn heap_bytes(&self) -> usize {
        self.columns.capacity() * std::mem::size_of::<Column>()
            + (self.scratch.capacity() + self.diag.capacity()) * std::mem::size_of::<Vec2>()
            + self.pos.capacity() * std::mem::size_of::<usize>()
            + self.gather.capacity() * std::mem::size_of::<(usize, usize)>()
    }
}

/// Forward then backward substitution of the `M` right-hand sides in `x`
/// (band order) through the factors in `columns`, with the portable steps.
#[inline(always)]
fn substitute<const M: usize>(columns: &[Column], w: usize, x: &mut [[Vec2; M]]) {
    sweep(columns, w, x, forward::<M, MAX_WIDTH>, |col, xk, below| {
        *xk = backward::<M, MAX_WIDTH>(col, xk, below)
    });
}

/// [`substitute`] for two right-hand sides (a row's two pairs side by side
/// in one register), its full-width columns on four lanes
/// ([`avx2::forward_two`], [`avx2::backward_two`]).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn substitute_two_avx2(columns: &[Column], w: usize, x: &mut [[Vec2; 2]]) {
    sweep(
        columns,
        w,
        x,
        // SAFETY (both): this function only runs with AVX2 + FMA.
        |col, xk, below| unsafe { avx2::forward_two(col, xk, below) },
        |col, xk, below| unsafe { avx2::backward_two(col, xk, below) },
    );
}

/// The forward and backward sweeps over the columns: the full-width ones
/// (all but the last `w`) by `full_forward` and `full_backward` (row k in
/// place), the narrower ones by the portable steps.
#[inline(always)]
fn sweep<const M: usize>(
    columns: &[Column],
    w: usize,
    x: &mut [[Vec2; M]],
    full_forward: impl Fn(&Column, &[Vec2; M], &mut [[Vec2; M]]),
    full_backward: impl Fn(&Column, &mut [Vec2; M], &[[Vec2; M]]),
) {
    for (k, col) in columns.iter().enumerate() {
        let (xk, below) = x[k..].split_first_mut().expect("row k exists");
        match w.min(below.len()) {
            MAX_WIDTH => full_forward(col, xk, &mut below[..MAX_WIDTH]),
            m => forward::<M, 0>(col, xk, &mut below[..m]),
        }
    }
    for (k, col) in columns.iter().enumerate().rev() {
        let (xk, below) = x[k..].split_first_mut().expect("row k exists");
        match w.min(below.len()) {
            MAX_WIDTH => full_backward(col, xk, &below[..MAX_WIDTH]),
            m => *xk = backward::<M, 0>(col, xk, &below[..m]),
        }
    }
}

/// Forward substitution at column k: `x_{k+s} −= L_{k+s,k} x_k` for the
/// rows below (all of `below`, or its first `W` when `W` > 0: a constant
/// width unrolls the loop).
#[inline(always)]
fn forward<const M: usize, const W: usize>(col: &Column, xk: &[Vec2; M], below: &mut [[Vec2; M]]) {
    let m = if W > 0 { W } else { below.len() };
    for (s, xs) in below[..m].iter_mut().enumerate() {
        for c in 0..M {
            xs[c] -= col[s + 1] * xk[c];
        }
    }
}

/// Backward substitution at column k: `D_k⁻¹ x_k − Σ_s L_{k+s,k}ᵀ x_{k+s}`
/// (the rows below already solved; their count as in [`forward`]).
#[inline(always)]
fn backward<const M: usize, const W: usize>(col: &Column, xk: &[Vec2; M], below: &[[Vec2; M]]) -> [Vec2; M] {
    let m = if W > 0 { W } else { below.len() };
    let mut v = [Vec2::zeros(); M];
    for c in 0..M {
        v[c] = col[0] * xk[c];
    }
    for (s, xs) in below[..m].iter().enumerate() {
        for c in 0..M {
            v[c] -= col[s + 1].tr_mul(&xs[c]);
        }
    }
    v
}

/// One elimination step at a column of width `m` (the band's, or less in
/// the last columns): `L_{k+s,k} = A_{k+s,k} D⁻¹` and the Schur update of
/// the next `m` columns; column k then holds `D⁻¹` and the L blocks.
/// Always inlined, so that a call with a constant width unrolls its loops.
#[inline(always)]
fn eliminate(head: &mut Column, rest: &mut [Column], inv: Mat2, m: usize) {
    let col = *head;
    let mut l = [Mat2::zeros(); MAX_WIDTH];
    for s in 0..m {
        l[s] = col[s + 1] * inv;
    }
    for (s, target) in rest[..m].iter_mut().enumerate() {
        let y = col[s + 1].transpose();
        for t in s..m {
            target[t - s] -= l[t] * y;
        }
    }
    head[0] = inv;
    head[1..=m].copy_from_slice(&l[..m]);
}

/// Whether this CPU has AVX2 and FMA.
fn avx2_fma() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// The elimination step on four lanes: a 2×2 block (column-major, four
/// doubles) is one AVX register, and `C −= A B` is two fused
/// multiply-adds, `A`'s columns broadcast against `B`'s rows.
#[cfg(target_arch = "x86_64")]
mod avx2 {
    use super::{Column, MAX_WIDTH};
    use crate::math::{Mat2, Vec2};
    use std::arch::x86_64::*;

    /// A block as `[m00, m10, m01, m11]`.
    #[inline]
    #[target_feature(enable = "avx2,fma")]
    unsafe fn load(m: &Mat2) -> __m256d {
        // SAFETY: a Mat2 is four contiguous doubles.
        unsafe { _mm256_loadu_pd(m.as_ptr()) }
    }

    #[inline]
    #[target_feature(enable = "avx2,fma")]
    unsafe fn store(m: &mut Mat2, v: __m256d) {
        // SAFETY: a Mat2 is four contiguous doubles.
        unsafe { _mm256_storeu_pd(m.as_mut_ptr(), v) }
    }

    /// [`super::eliminate`], with the width `W` fixed when it is not 0.
    #[inline]
    #[target_feature(enable = "avx2,fma")]
    pub(super) unsafe fn eliminate<const W: usize>(
        head: &mut Column,
        rest: &mut [Column],
        inv: Mat2,
        m: usize,
    ) {
        let m = if W > 0 { W } else { m };
        // L_s = A_s D⁻¹: A's columns (lanes 0–1 and 2–3) against D⁻¹'s
        // rows, each broadcast within its half.
        let d = unsafe { load(&inv) };
        let (d0, d1) = (_mm256_permute_pd::<0b0000>(d), _mm256_permute_pd::<0b1111>(d));
        let zero = _mm256_setzero_pd();
        let (mut l, mut lo, mut hi) = ([zero; MAX_WIDTH], [zero; MAX_WIDTH], [zero; MAX_WIDTH]);
        for s in 0..m {
            let a = unsafe { load(&head[s + 1]) };
            let (a0, a1) = (
                _mm256_permute2f128_pd::<0x00>(a, a),
                _mm256_permute2f128_pd::<0x11>(a, a),
            );
            l[s] = _mm256_fmadd_pd(a1, d1, _mm256_mul_pd(a0, d0));
            lo[s] = _mm256_permute2f128_pd::<0x00>(l[s], l[s]);
            hi[s] = _mm256_permute2f128_pd::<0x11>(l[s], l[s]);
        }
        // target −= L_t A_sᵀ: the rows of A_sᵀ are A_s's columns.
        for (s, target) in rest[..m].iter_mut().enumerate() {
            let y = unsafe { load(&head[s + 1]) };
            let (b0, b1) = (
                _mm256_permute4x64_pd::<0b01_01_00_00>(y),
                _mm256_permute4x64_pd::<0b11_11_10_10>(y),
            );
            for t in s..m {
                let c = unsafe { load(&target[t - s]) };
                let c = _mm256_fnmadd_pd(hi[t], b1, _mm256_fnmadd_pd(lo[t], b0, c));
                unsafe { store(&mut target[t - s], c) };
            }
        }
        head[0] = inv;
        for s in 0..m {
            unsafe { store(&mut head[s + 1], l[s]) };
        }
    }

    /// `[x_a, x_b]` (two pairs) as one register.
    #[inline]
    #[target_feature(enable = "avx2,fma")]
    unsafe fn load_row(row: &[Vec2; 2]) -> __m256d {
        // SAFETY: two Vec2 are four contiguous doubles.
        unsafe { _mm256_loadu_pd(row.as_ptr() as *const f64) }
    }

    /// `L [x_a, x_b]` for the block `l` and a row of two pairs: `l`'s
    /// columns broadcast against each pair's entries.
    #[inline]
    #[target_feature(enable = "avx2,fma")]
    fn times_two(l: __m256d, x: __m256d) -> __m256d {
        let (first, second) = (
            _mm256_permute2f128_pd::<0x00>(l, l),
            _mm256_permute2f128_pd::<0x11>(l, l),
        );
        let (x0, x1) = (_mm256_permute_pd::<0b0000>(x), _mm256_permute_pd::<0b1111>(x));
        _mm256_fmadd_pd(second, x1, _mm256_mul_pd(first, x0))
    }

    /// [`super::forward`] at a full-width column for two right-hand sides.
    #[inline]
    #[target_feature(enable = "avx2,fma")]
    pub(super) unsafe fn forward_two(col: &Column, xk: &[Vec2; 2], below: &mut [[Vec2; 2]]) {
        assert_eq!(below.len(), MAX_WIDTH);
        let x = unsafe { load_row(xk) };
        for (s, row) in below.iter_mut().enumerate() {
            let l = unsafe { load(&col[s + 1]) };
            let t = _mm256_sub_pd(unsafe { load_row(row) }, times_two(l, x));
            // SAFETY: as in `load_row`.
            unsafe { _mm256_storeu_pd(row.as_mut_ptr() as *mut f64, t) };
        }
    }

    /// [`super::backward`] at a full-width column for two right-hand sides
    /// (`L_sᵀ` by a lane permutation of `L_s`), into row k in place (one
    /// store of the whole row, which the next column reads whole).
    #[inline]
    #[target_feature(enable = "avx2,fma")]
    pub(super) unsafe fn backward_two(col: &Column, xk: &mut [Vec2; 2], below: &[[Vec2; 2]]) {
        assert_eq!(below.len(), MAX_WIDTH);
        let mut sum = times_two(unsafe { load(&col[0]) }, unsafe { load_row(xk) });
        for (s, row) in below.iter().enumerate() {
            let lt = _mm256_permute4x64_pd::<0b11_01_10_00>(unsafe { load(&col[s + 1]) });
            sum = _mm256_sub_pd(sum, times_two(lt, unsafe { load_row(row) }));
        }
        // SAFETY: as in `load_row`.
        unsafe { _mm256_storeu_pd(xk.as_mut_ptr() as *mut f64, sum) };
    }
}
