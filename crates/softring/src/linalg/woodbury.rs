//! Sherman–Morrison–Woodbury: solve `(A + Σ_k ũ_k u_kᵀ) x = b` with k ≤ 4
//! extra solves against the factors of the sparse part A (DESIGN §4):
//! `x = y − Z (I + Uᵀ Z)⁻¹ Uᵀ y`, `y = A⁻¹ b`, `Z = A⁻¹ Ũ`.

use super::{FactorError, MAX_RANK, SparseSolver};
use nalgebra::linalg::LU;
use nalgebra::{Const, SMatrix, SVector};

type Capacitance = SMatrix<f64, MAX_RANK, MAX_RANK>;

/// Buffers for the low-rank correction, sized for one rod. After a
/// [`solve`](Self::solve) they hold `Z` and the factored capacitance, so
/// that [`solve_again`](Self::solve_again) reuses them with the same factors
/// of A for a new right-hand side.
#[derive(Debug, Clone)]
pub struct Woodbury {
    z: [Vec<f64>; MAX_RANK],
    rank: usize,
    capacitance: Option<LU<f64, Const<MAX_RANK>, Const<MAX_RANK>>>,
    /// For rank 1 (the ideal gas alone), the capacitance `1 + uᵀz` itself
    /// (Sherman–Morrison: the same numbers as the LU, without it).
    scalar: f64,
}

impl Woodbury {
    /// For vectors of length `n` (= 2N).
    pub fn new(n: usize) -> Woodbury {
        Woodbury {
            z: std::array::from_fn(|_| vec![0.0; n]),
            rank: 0,
            capacitance: None,
            scalar: 0.0,
        }
    }

    /// Solves in place: on entry `b` is the right-hand side, on exit the
    /// solution. `left[k]` = ũ_k, `right[k]` = u_k; the solver holds the
    /// factors of A.
    pub fn solve(
        &mut self,
        solver: &mut dyn SparseSolver,
        left: &[&[f64]],
        right: &[&[f64]],
        b: &mut [f64],
    ) -> Result<(), FactorError> {
        let k = left.len();
        self.rank = k;
        self.capacitance = None;
        for (z, u) in self.z.iter_mut().zip(left) {
            z.copy_from_slice(u);
        }
        solver.solve_many_in_place(b, &mut self.z[..k]);
        if k == 0 {
            return Ok(());
        }
        if k == 1 {
            self.scalar = 1.0 + dot(right[0], &self.z[0]);
            if self.scalar == 0.0 {
                return Err(FactorError::Singular);
            }
            return self.correct(right, b);
        }
        // Capacitance C = I + Uᵀ Z (padded with identity to MAX_RANK).
        let mut cap = Capacitance::identity();
        for r in 0..k {
            for c in 0..k {
                cap[(r, c)] += dot(right[r], &self.z[c]);
            }
        }
        let lu = cap.lu();
        if !lu.is_invertible() {
            return Err(FactorError::Singular);
        }
        self.capacitance = Some(lu);
        self.correct(right, b)
    }

    /// Solves in place for a new right-hand side with the factors of A and
    /// the `Z` of the last [`solve`](Self::solve); `right` must be the u_k
    /// that solve was given.
    pub fn solve_again(
        &mut self,
        solver: &mut dyn SparseSolver,
        right: &[&[f64]],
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
    fn correct(&self, right: &[&[f64]], b: &mut [f64]) -> Result<(), FactorError> {
        if self.rank == 1 {
            let t = dot(right[0], b) / self.scalar;
            for (bi, zi) in b.iter_mut().zip(&self.z[0]) {
                *bi -= t * zi;
            }
            return Ok(());
        }
        let cap = self.capacitance.as_ref().ok_or(FactorError::Singular)?;
        let mut rhs = SVector::<f64, MAX_RANK>::zeros();
        for (r, u) in right.iter().enumerate().take(self.rank) {
            rhs[r] = dot(u, b);
        }
        let t = cap.solve(&rhs).ok_or(FactorError::Singular)?;
        for (c, z) in self.z.iter().enumerate().take(self.rank) {
            let tc = t[c];
            for (bi, zi) in b.iter_mut().zip(z) {
                *bi -= tc * zi;
            }
        }
        Ok(())
    }

    /// Heap bytes held.
    pub fn heap_bytes(&self) -> usize {
        self.z.iter().map(|v| v.capacity() * 8).sum()
    }
}

#[inline]
fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}
