//! Sherman–Morrison–Woodbury: solve `(A + Σ_k ũ_k u_kᵀ) x = b` with k ≤ 4
//! extra solves against the factors of the sparse part A (DESIGN §4):
//! `x = y − Z (I + Uᵀ Z)⁻¹ Uᵀ y`, `y = A⁻¹ b`, `Z = A⁻¹ Ũ`.

use super::{FactorError, MAX_RANK, SparseSolver};
use nalgebra::{SMatrix, SVector};

/// Buffers for the low-rank correction, sized for one rod.
#[derive(Debug, Clone)]
pub struct Woodbury {
    z: [Vec<f64>; MAX_RANK],
}

impl Woodbury {
    /// For vectors of length `n` (= 2N).
    pub fn new(n: usize) -> Woodbury {
        Woodbury {
            z: std::array::from_fn(|_| vec![0.0; n]),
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
        for (z, u) in self.z.iter_mut().zip(left) {
            z.copy_from_slice(u);
        }
        solver.solve_many_in_place(b, &mut self.z[..k]);
        if k == 0 {
            return Ok(());
        }
        // Capacitance C = I + Uᵀ Z (padded with identity to MAX_RANK).
        let mut cap = SMatrix::<f64, MAX_RANK, MAX_RANK>::identity();
        let mut rhs = SVector::<f64, MAX_RANK>::zeros();
        for r in 0..k {
            for c in 0..k {
                cap[(r, c)] += dot(right[r], &self.z[c]);
            }
            rhs[r] = dot(right[r], b);
        }
        let t = cap.lu().solve(&rhs).ok_or(FactorError::Singular)?;
        for (c, z) in self.z.iter().enumerate().take(k) {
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
