//! Dense LU (nalgebra) of the sparse part: O(N³), the test oracle and the
//! baseline of the solver benchmark. It allocates on every factorisation.

use super::{BlockBand, FactorError, SparseSolver};
use nalgebra::{DMatrix, DVectorViewMut, Dyn, LU};

/// A dense LU factorisation.
#[derive(Debug, Clone)]
pub struct DenseLu {
    lu: Option<LU<f64, Dyn, Dyn>>,
    n: usize,
}

impl DenseLu {
    /// For a rod of `nodes` nodes.
    pub fn new(nodes: usize) -> DenseLu {
        DenseLu {
            lu: None,
            n: 2 * nodes,
        }
    }
}

impl SparseSolver for DenseLu {
    fn factor(&mut self, a: &BlockBand) -> Result<(), FactorError> {
        let m: DMatrix<f64> = a.to_dense();
        let lu = m.lu();
        if !lu.is_invertible() || lu.u().iter().any(|v| !v.is_finite()) {
            return Err(FactorError::Singular);
        }
        self.lu = Some(lu);
        Ok(())
    }

    fn solve_in_place(&mut self, b: &mut [f64]) {
        let lu = self.lu.as_ref().expect("factor before solve");
        let mut view = DVectorViewMut::from_slice(b, self.n);
        lu.solve_mut(&mut view);
    }

    fn heap_bytes(&self) -> usize {
        self.lu.as_ref().map_or(0, |_| self.n * self.n * 8 + self.n * 16)
    }
}
