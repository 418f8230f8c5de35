//! faer's sparse LU of the sparse part, with the symbolic analysis (column
//! ordering, elimination structure) done once per ring and only the numeric
//! factorisation per Newton iteration.

use super::{BlockBand, FactorError, HALF_BAND, SparseSolver};
use faer::dyn_stack::{MemBuffer, MemStack, StackReq};
use faer::sparse::linalg::lu::{LuRef, NumericLu, SymbolicLu, factorize_symbolic_lu};
use faer::sparse::{SparseColMatRef, SymbolicSparseColMat};
use faer::{Conj, MatMut, Par};

const SLOTS: usize = 2 * HALF_BAND + 1;

/// A faer sparse LU, sized for one rod's pattern.
pub struct FaerSparseLu {
    pattern: SymbolicSparseColMat<usize>,
    values: Vec<f64>,
    /// CSC value index of each band entry (slot-major, 4 per block), or
    /// `usize::MAX` for slots past the end of an open rod.
    map: Vec<usize>,
    symbolic: SymbolicLu<usize>,
    numeric: NumericLu<usize, f64>,
    mem: MemBuffer,
    factored: bool,
}

impl std::fmt::Debug for FaerSparseLu {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("FaerSparseLu")
            .field("nnz", &self.values.len())
            .field("factored", &self.factored)
            .finish()
    }
}

impl FaerSparseLu {
    /// Builds the pattern of `band` and its symbolic factorisation.
    pub fn new(band: &BlockBand) -> FaerSparseLu {
        let nodes = band.nodes();
        let n = 2 * nodes;
        // Row nodes of each column node (the pattern is symmetric).
        let mut col_ptr = vec![0usize; n + 1];
        let mut row_idx = Vec::new();
        let mut col_rows: Vec<Vec<usize>> = Vec::with_capacity(nodes);
        for j in 0..nodes {
            let mut rows: Vec<usize> = (-(HALF_BAND as isize)..=HALF_BAND as isize)
                .filter_map(|d| band.column(j, d))
                .collect();
            rows.sort_unstable();
            rows.dedup();
            col_rows.push(rows);
        }
        for j in 0..nodes {
            for c in 0..2 {
                for &i in &col_rows[j] {
                    row_idx.push(2 * i);
                    row_idx.push(2 * i + 1);
                }
                col_ptr[2 * j + c + 1] = row_idx.len();
            }
        }
        let mut map = vec![usize::MAX; nodes * SLOTS * 4];
        for i in 0..nodes {
            for s in 0..SLOTS {
                if let Some(j) = band.column(i, s as isize - HALF_BAND as isize) {
                    let k = col_rows[j].binary_search(&i).expect("symmetric pattern");
                    for r in 0..2 {
                        for c in 0..2 {
                            let col = 2 * j + c;
                            map[(i * SLOTS + s) * 4 + 2 * r + c] = col_ptr[col] + 2 * k + r;
                        }
                    }
                }
            }
        }
        let nnz = row_idx.len();
        let pattern = SymbolicSparseColMat::new_checked(n, n, col_ptr, None, row_idx);
        let symbolic = factorize_symbolic_lu(pattern.as_ref(), Default::default())
            .expect("symbolic LU of a valid pattern");
        let req = StackReq::any_of(&[
            symbolic.factorize_numeric_lu_scratch::<f64>(Par::Seq, Default::default()),
            symbolic.solve_in_place_scratch::<f64>(1, Par::Seq),
        ]);
        FaerSparseLu {
            pattern,
            values: vec![0.0; nnz],
            map,
            symbolic,
            numeric: NumericLu::new(),
            mem: MemBuffer::new(req),
            factored: false,
        }
    }
}

impl SparseSolver for FaerSparseLu {
    fn factor(&mut self, a: &BlockBand) -> Result<(), FactorError> {
        self.values.fill(0.0);
        for i in 0..a.nodes() {
            for s in 0..SLOTS {
                let slot = (i * SLOTS + s) * 4;
                if self.map[slot] == usize::MAX {
                    continue;
                }
                let b = a.get(i, s as isize - HALF_BAND as isize);
                for r in 0..2 {
                    for c in 0..2 {
                        self.values[self.map[slot + 2 * r + c]] += b[(r, c)];
                    }
                }
            }
        }
        let mat = SparseColMatRef::new(self.pattern.as_ref(), &self.values);
        let stack = MemStack::new(&mut self.mem);
        self.factored = false;
        self.symbolic
            .factorize_numeric_lu(&mut self.numeric, mat, Par::Seq, stack, Default::default())
            .map_err(|_| FactorError::Singular)?;
        self.factored = true;
        Ok(())
    }

    fn solve_in_place(&mut self, b: &mut [f64]) {
        assert!(self.factored, "factor before solve");
        let n = b.len();
        let lu = LuRef::new_unchecked(&self.symbolic, &self.numeric);
        let rhs = MatMut::from_column_major_slice_mut(b, n, 1);
        lu.solve_in_place_with_conj(Conj::No, rhs, Par::Seq, MemStack::new(&mut self.mem));
    }

    fn heap_bytes(&self) -> usize {
        // Pattern, values and map; faer's factors are not exposed, so this
        // is a lower bound.
        (self.values.capacity()
            + self.map.capacity()
            + self.pattern.row_idx().len()
            + self.pattern.col_ptr().len())
            * 8
    }
}
