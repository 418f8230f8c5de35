//! Sherman–Morrison–Woodbury: solve `(A + Σ_k ũ_k u_kᵀ) x = b` with k
//! extra solves against the factors of the sparse part A (DESIGN §4):
//! `x = y − Z (I + Uᵀ Z)⁻¹ Uᵀ y`, `y = A⁻¹ b`, `Z = A⁻¹ Ũ`. The usual k
//! (gas and damping, at most [`MAX_RANK`]) takes one fused solve; contact
//! pairs add terms, solved in batches of [`MAX_RANK`] + 1.

use super::{FactorError, LowRank, MAX_RANK, SparseSolver};
use nalgebra::linalg::LU;
use nalgebra::{Const, SMatrix, SVector};

/// The usual capacitance, padded with the identity to [`MAX_RANK`].
type Small = SMatrix<f64, MAX_RANK, MAX_RANK>;

/// Buffers for the low-rank correction, sized for one rod. After a
/// [`solve`](Self::solve) they hold `Z` and the factored capacitance, so
/// that [`solve_again`](Self::solve_again) reuses them with the same factors
/// of A for a new right-hand side. They grow to the largest rank seen.
#[derive(Debug, Clone)]
pub struct Woodbury {
    z: Vec<Vec<f64>>,
    rank: usize,
    size: usize,
    /// For rank 1 (the ideal gas alone), the capacitance `1 + uᵀz` itself
    /// (Sherman–Morrison).
    scalar: f64,
    /// For ranks 2 to [`MAX_RANK`], the capacitance's LU on the stack.
    small: Option<LU<f64, Const<MAX_RANK>, Const<MAX_RANK>>>,
    /// For larger ranks (contact pairs), the capacitance `C = I + UᵀZ`,
    /// k × k row-major, LU-factored in place (unit lower triangle below
    /// the diagonal, U on and above it).
    capacitance: Vec<f64>,
    /// Row interchanges of the capacitance's LU.
    pivots: Vec<usize>,
    /// `Uᵀ b` and then `C⁻¹ Uᵀ b`.
    projected: Vec<f64>,
}

impl Woodbury {
    /// For vectors of length `n` (= 2N).
    pub fn new(n: usize) -> Woodbury {
        Woodbury {
            z: (0..MAX_RANK).map(|_| vec![0.0; n]).collect(),
            rank: 0,
            size: n,
            scalar: 0.0,
            small: None,
            capacitance: Vec::new(),
            pivots: Vec::new(),
            projected: Vec::new(),
        }
    }

    /// Solves in place: on entry `b` is the right-hand side, on exit the
    /// solution. `left[k]` = ũ_k and `right`'s vectors are the u_k; the
    /// solver holds the factors of A.
    pub fn solve(
        &mut self,
        solver: &mut dyn SparseSolver,
        left: &[Vec<f64>],
        right: &LowRank,
        b: &mut [f64],
    ) -> Result<(), FactorError> {
        let k = right.len();
        self.rank = k;
        while self.z.len() < k {
            self.z.push(vec![0.0; self.size]);
        }
        for (z, u) in self.z.iter_mut().zip(&left[..k]) {
            z.copy_from_slice(u);
        }
        // b with the first MAX_RANK vectors, then batches of MAX_RANK + 1.
        let first = k.min(MAX_RANK);
        solver.solve_many_in_place(b, &mut self.z[..first]);
        for batch in self.z[first..k].chunks_mut(MAX_RANK + 1) {
            let (head, rest) = batch.split_first_mut().expect("a non-empty batch");
            solver.solve_many_in_place(head, rest);
        }
        self.small = None;
        if k == 0 {
            return Ok(());
        }
        let u = right.vectors();
        if k == 1 {
            self.scalar = 1.0 + dot(&u[0], &self.z[0]);
            if self.scalar == 0.0 {
                return Err(FactorError::Singular);
            }
            return self.correct(right, b);
        }
        if k <= MAX_RANK {
            let mut cap = Small::identity();
            for r in 0..k {
                for c in 0..k {
                    cap[(r, c)] += dot(&u[r], &self.z[c]);
                }
            }
            let lu = cap.lu();
            if !lu.is_invertible() {
                return Err(FactorError::Singular);
            }
            self.small = Some(lu);
            return self.correct(right, b);
        }
        let cap = &mut self.capacitance;
        cap.clear();
        cap.resize(k * k, 0.0);
        for r in 0..k {
            for c in 0..k {
                cap[r * k + c] = dot(&u[r], &self.z[c]) + if r == c { 1.0 } else { 0.0 };
            }
        }
        self.pivots.resize(k, 0);
        self.projected.resize(k, 0.0);
        lu_in_place(cap, &mut self.pivots, k)?;
        self.correct(right, b)
    }

    /// Solves in place for a new right-hand side with the factors of A and
    /// the `Z` of the last [`solve`](Self::solve); `right` must hold the u_k
    /// that solve was given.
    pub fn solve_again(
        &mut self,
        solver: &mut dyn SparseSolver,
        right: &LowRank,
        b: &mut [f64],
    ) -> Result<(), FactorError> {
        debug_assert_eq!(right.len(), self.rank);
        solver.solve_in_place(b);
        if self.rank == 0 {
            return Ok(());
        }
        self.correct(right, b)
    }

    /// `b ← b − Z C⁻¹ Uᵀ b`.
    fn correct(&mut self, right: &LowRank, b: &mut [f64]) -> Result<(), FactorError> {
        let k = self.rank;
        let u = right.vectors();
        if k == 1 {
            let t = dot(&u[0], b) / self.scalar;
            for (bi, zi) in b.iter_mut().zip(&self.z[0]) {
                *bi -= t * zi;
            }
            return Ok(());
        }
        if k <= MAX_RANK {
            let lu = self.small.as_ref().ok_or(FactorError::Singular)?;
            let mut rhs = SVector::<f64, MAX_RANK>::zeros();
            for (r, u) in u.iter().enumerate() {
                rhs[r] = dot(u, b);
            }
            let t = lu.solve(&rhs).ok_or(FactorError::Singular)?;
            for (c, z) in self.z[..k].iter().enumerate() {
                let tc = t[c];
                for (bi, zi) in b.iter_mut().zip(z) {
                    *bi -= tc * zi;
                }
            }
            return Ok(());
        }
        for (t, u) in self.projected.iter_mut().zip(u) {
            *t = dot(u, b);
        }
        lu_solve(&self.capacitance, &self.pivots, k, &mut self.projected[..k]);
        if !self.projected[..k].iter().all(|t| t.is_finite()) {
            return Err(FactorError::Singular);
        }
        for (&t, z) in self.projected.iter().zip(&self.z[..k]) {
            for (bi, zi) in b.iter_mut().zip(z) {
                *bi -= t * zi;
            }
        }
        Ok(())
    }

    /// Heap bytes held.
    pub fn heap_bytes(&self) -> usize {
        self.z.iter().map(|v| v.capacity() * 8).sum::<usize>()
            + (self.capacitance.capacity() + self.projected.capacity()) * 8
            + self.pivots.capacity() * std::mem::size_of::<usize>()
    }
}

/// LU with partial pivoting of the k × k row-major `a`, in place
/// (`pivots` holds k entries).
///
/// # Errors
/// [`FactorError::Singular`] when a pivot is zero or not finite.
pub fn lu_in_place(a: &mut [f64], pivots: &mut [usize], k: usize) -> Result<(), FactorError> {
    for col in 0..k {
        let (mut best, mut size) = (col, a[col * k + col].abs());
        for r in col + 1..k {
            if a[r * k + col].abs() > size {
                (best, size) = (r, a[r * k + col].abs());
            }
        }
        if !(size > 0.0) || !size.is_finite() {
            return Err(FactorError::Singular);
        }
        pivots[col] = best;
        if best != col {
            for c in 0..k {
                a.swap(col * k + c, best * k + c);
            }
        }
        let inv = 1.0 / a[col * k + col];
        for r in col + 1..k {
            let factor = a[r * k + col] * inv;
            a[r * k + col] = factor;
            for c in col + 1..k {
                a[r * k + c] -= factor * a[col * k + c];
            }
        }
    }
    Ok(())
}

/// Solves `A x = b` in place with the factors of [`lu_in_place`].
pub fn lu_solve(a: &[f64], pivots: &[usize], k: usize, b: &mut [f64]) {
    for col in 0..k {
        b.swap(col, pivots[col]);
    }
    for r in 0..k {
        let mut s = b[r];
        for c in 0..r {
            s -= a[r * k + c] * b[c];
        }
        b[r] = s;
    }
    for r in (0..k).rev() {
        let mut s = b[r];
        for c in r + 1..k {
            s -= a[r * k + c] * b[c];
        }
        b[r] = s / a[r * k + r];
    }
}

#[inline]
fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}
