//! A sparse square matrix built column by column and solved by faer's
//! sparse LU, or its LDLᵀ when symmetric: the capacitance `I + Uᵀ D⁻¹ Ũ`
//! of an island with many pair terms (DESIGN §11; two terms couple only
//! where they touch a common ring, so it is as sparse as the contact
//! graph), and an island's whole matrix ([`crate::island_matrix`]).
//!
//! The symbolic analysis (column ordering, elimination structure) is kept
//! while the pattern is unchanged, as it is from one Newton iteration to
//! the next of a resting pile; only a new pattern allocates.

use super::FactorError;
use faer::dyn_stack::{MemBuffer, MemStack};
use faer::perm::PermRef;
use faer::sparse::linalg::SupernodalThreshold;
use faer::sparse::linalg::cholesky::{
    CholeskySymbolicParams, LdltRef, SymbolicCholesky, SymmetricOrdering, factorize_symbolic_cholesky,
};
use faer::sparse::linalg::lu::{LuRef, NumericLu, SymbolicLu, factorize_symbolic_lu};
use faer::sparse::{SparseColMatRef, SymbolicSparseColMat};
use faer::{Conj, MatMut, Par};

/// From this many unknowns on, the symmetric factorisation is faer's
/// supernodal LDLᵀ instead of its own choice (the simplicial one, for the
/// little fill of rings coupled by contact): in the 64-ring pile its
/// numeric factorisation took 9 % of the run against the simplicial's
/// 25 % (docs/PERFORMANCE.md).
const SUPERNODAL_FROM: usize = 512;

/// A sparse matrix assembled column by column, then factored and solved.
#[derive(Default)]
pub struct SparseCapacitance {
    n: usize,
    col_ptr: Vec<usize>,
    row_idx: Vec<usize>,
    values: Vec<f64>,
    /// The column being assembled: (row, value), rows unsorted and
    /// possibly repeated.
    column: Vec<(usize, f64)>,
    /// The symbolic analysis of the last pattern, with its scratch.
    analysed: Option<Analysis>,
    numeric: NumericLu<usize, f64>,
    /// The symbolic analysis of the last symmetric pattern, with its
    /// scratch and factor.
    analysed_symmetric: Option<SymmetricAnalysis>,
    /// The last AMD ordering of a symmetric pattern, kept for the next
    /// patterns of its size (see [`OrderingReuse`]).
    ordering: OrderingReuse,
    /// Which factorisation of the assembled matrix last succeeded (none
    /// since `begin` or a failed one).
    factored: Option<Factorisation>,
    /// The solves' scratch ([`solve_held_many`](SparseCapacitance::solve_held_many),
    /// [`solve_held`](SparseCapacitance::solve_held)) and its size in
    /// bytes (it only grows).
    many: Option<MemBuffer>,
    many_bytes: usize,
}

/// The two factorisations of [`SparseCapacitance`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Factorisation {
    Lu,
    Ldlt,
}

/// A symmetric pattern, its symbolic Cholesky (AMD ordering) and the
/// numeric LDLᵀ factor's values.
struct SymmetricAnalysis {
    pattern: SymbolicSparseColMat<usize>,
    symbolic: SymbolicCholesky<usize>,
    mem: MemBuffer,
    factor: Vec<f64>,
}

/// An AMD ordering kept for later symmetric patterns of the same size:
/// an island's pattern changes with its pairs in reach, mostly a few
/// entries at a time, and AMD was 8 % of the 64-ring pile's run. A kept
/// ordering serves `MAX_ORDERING_USES` patterns at most, and only while
/// its factor holds at most `MAX_ORDERING_FILL` × the entries of the one
/// AMD gave.
#[derive(Debug, Default)]
struct OrderingReuse {
    forward: Vec<usize>,
    inverse: Vec<usize>,
    /// Entries of the factor with the fresh ordering.
    fill: usize,
    uses: usize,
}

/// Patterns one AMD ordering serves at most.
const MAX_ORDERING_USES: usize = 32;

/// Growth of the factor's entries over the fresh ordering's that has a
/// kept ordering replaced.
const MAX_ORDERING_FILL: f64 = 1.2;

/// A pattern and its symbolic LU.
struct Analysis {
    pattern: SymbolicSparseColMat<usize>,
    symbolic: SymbolicLu<usize>,
    mem: MemBuffer,
}

impl std::fmt::Debug for SparseCapacitance {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SparseCapacitance")
            .field("n", &self.n)
            .field("nnz", &self.values.len())
            .finish()
    }
}

impl SparseCapacitance {
    /// Starts an `n × n` matrix with no columns yet.
    pub fn begin(&mut self, n: usize) {
        self.factored = None;
        self.n = n;
        self.col_ptr.clear();
        self.col_ptr.push(0);
        self.row_idx.clear();
        self.values.clear();
        self.column.clear();
    }

    /// Adds `value` at `row` of the column being assembled (repeated rows
    /// add).
    #[inline]
    pub fn add(&mut self, row: usize, value: f64) {
        self.column.push((row, value));
    }

    /// Closes the column being assembled.
    pub fn end_column(&mut self) {
        self.column.sort_unstable_by_key(|e| e.0);
        let mut last = usize::MAX;
        for &(row, value) in &self.column {
            if row == last {
                *self.values.last_mut().expect("a previous entry") += value;
            } else {
                self.row_idx.push(row);
                self.values.push(value);
                last = row;
            }
        }
        self.column.clear();
        self.col_ptr.push(self.row_idx.len());
    }

    /// Number of stored entries.
    pub fn nnz(&self) -> usize {
        self.values.len()
    }

    /// Factors the assembled matrix (all `n` columns closed) by LU and
    /// overwrites `b` with its solution.
    pub fn factor_and_solve(&mut self, b: &mut [f64]) -> Result<(), FactorError> {
        self.factored = None;
        self.check(b)?;
        if !self
            .analysed
            .as_ref()
            .is_some_and(|a| self.has_pattern(&a.pattern))
        {
            let pattern = self.pattern();
            let symbolic = factorize_symbolic_lu(pattern.as_ref(), Default::default())
                .map_err(|_| FactorError::Singular)?;
            // The solves have their own scratch (`many`).
            let req = symbolic.factorize_numeric_lu_scratch::<f64>(Par::Seq, Default::default());
            self.analysed = Some(Analysis {
                pattern,
                symbolic,
                mem: MemBuffer::new(req),
            });
            // faer's numeric LU keeps its factors' sizes: a new pattern
            // needs a new one.
            self.numeric = NumericLu::new();
        }
        let Analysis {
            pattern,
            symbolic,
            mem,
        } = self.analysed.as_mut().expect("analysed above");
        let mat = SparseColMatRef::new(pattern.as_ref(), &self.values);
        symbolic
            .factorize_numeric_lu(
                &mut self.numeric,
                mat,
                Par::Seq,
                MemStack::new(mem),
                Default::default(),
            )
            .map_err(|_| FactorError::Singular)?;
        self.factored = Some(Factorisation::Lu);
        self.solve_held(b)
    }

    /// Factors the assembled matrix, which must be symmetric (only its
    /// lower triangle is read; the upper may be left out), by LDLᵀ without
    /// pivoting in an AMD ordering, and overwrites `b` with its solution.
    /// Suits quasi-definite matrices (a definite block bordered by
    /// another); a zero pivot is an error. The analysis is kept while the
    /// pattern is unchanged, as for the LU.
    pub fn factor_and_solve_symmetric(&mut self, b: &mut [f64]) -> Result<(), FactorError> {
        self.factored = None;
        self.check(b)?;
        if !self
            .analysed_symmetric
            .as_ref()
            .is_some_and(|a| self.has_pattern(&a.pattern))
        {
            let pattern = self.pattern();
            let symbolic = self.symbolic_cholesky(&pattern)?;
            // The solves have their own scratch (`many`).
            let req = symbolic.factorize_numeric_ldlt_scratch::<f64>(Par::Seq, Default::default());
            let factor = vec![0.0; symbolic.len_val()];
            self.analysed_symmetric = Some(SymmetricAnalysis {
                pattern,
                symbolic,
                mem: MemBuffer::new(req),
                factor,
            });
        }
        let SymmetricAnalysis {
            pattern,
            symbolic,
            mem,
            factor,
        } = self.analysed_symmetric.as_mut().expect("analysed above");
        let mat = SparseColMatRef::new(pattern.as_ref(), &self.values);
        symbolic
            .factorize_numeric_ldlt(
                factor,
                mat,
                faer::Side::Lower,
                Default::default(),
                Par::Seq,
                MemStack::new(mem),
                Default::default(),
            )
            .map_err(|_| FactorError::Singular)?;
        self.factored = Some(Factorisation::Ldlt);
        self.solve_held(b)
    }

    /// Solves with the factors of the last successful factorisation (LU or
    /// LDLᵀ, since the last [`begin`](SparseCapacitance::begin)),
    /// overwriting `b`; an error if there are none or the solution is not
    /// finite.
    pub fn solve_held(&mut self, b: &mut [f64]) -> Result<(), FactorError> {
        self.solve_held_many(b, 1)
    }

    /// [`solve_held`](SparseCapacitance::solve_held) for `columns`
    /// right-hand sides at once, column-major in `b`: the factor is read
    /// once for all of them.
    pub fn solve_held_many(&mut self, b: &mut [f64], columns: usize) -> Result<(), FactorError> {
        let n = self.n;
        assert_eq!(b.len(), n * columns, "right-hand sides of the matrix's size");
        let req = match self.factored {
            None => return Err(FactorError::Singular),
            Some(Factorisation::Lu) => {
                let a = self.analysed.as_ref().expect("an LU made");
                a.symbolic.solve_in_place_scratch::<f64>(columns, Par::Seq)
            }
            Some(Factorisation::Ldlt) => {
                let a = self.analysed_symmetric.as_ref().expect("an LDLᵀ made");
                a.symbolic.solve_in_place_scratch::<f64>(columns, Par::Seq)
            }
        };
        if self.many.is_none() || req.unaligned_bytes_required() > self.many_bytes {
            self.many = Some(MemBuffer::new(req));
            self.many_bytes = req.unaligned_bytes_required();
        }
        let mem = self.many.as_mut().expect("scratch made");
        let rhs = MatMut::from_column_major_slice_mut(b, n, columns);
        match self.factored {
            None => return Err(FactorError::Singular),
            Some(Factorisation::Lu) => {
                let a = self.analysed.as_ref().expect("an LU made");
                LuRef::new_unchecked(&a.symbolic, &self.numeric).solve_in_place_with_conj(
                    Conj::No,
                    rhs,
                    Par::Seq,
                    MemStack::new(mem),
                );
            }
            Some(Factorisation::Ldlt) => {
                let a = self.analysed_symmetric.as_ref().expect("an LDLᵀ made");
                LdltRef::new(&a.symbolic, &a.factor).solve_in_place_with_conj(
                    Conj::No,
                    rhs,
                    Par::Seq,
                    MemStack::new(mem),
                );
            }
        }
        if b.iter().all(|t| t.is_finite()) {
            Ok(())
        } else {
            Err(FactorError::Singular)
        }
    }

    /// Every column closed, `b` of the matrix's size, the entries finite.
    fn check(&self, b: &[f64]) -> Result<(), FactorError> {
        assert_eq!(self.col_ptr.len(), self.n + 1, "every column closed");
        assert_eq!(b.len(), self.n, "right-hand side of the matrix's size");
        if self.values.iter().all(|v| v.is_finite()) {
            Ok(())
        } else {
            Err(FactorError::Singular)
        }
    }

    /// Whether the assembled matrix has `pattern`.
    fn has_pattern(&self, pattern: &SymbolicSparseColMat<usize>) -> bool {
        pattern.col_ptr() == self.col_ptr && pattern.row_idx() == self.row_idx
    }

    /// The symbolic Cholesky of a symmetric `pattern` (its lower triangle),
    /// in the kept ordering while that serves (see [`OrderingReuse`]), else
    /// in a new AMD ordering, which is then kept.
    fn symbolic_cholesky(
        &mut self,
        pattern: &SymbolicSparseColMat<usize>,
    ) -> Result<SymbolicCholesky<usize>, FactorError> {
        let params = CholeskySymbolicParams {
            supernodal_flop_ratio_threshold: if self.n >= SUPERNODAL_FROM {
                SupernodalThreshold::FORCE_SUPERNODAL
            } else {
                SupernodalThreshold::AUTO
            },
            ..Default::default()
        };
        let kept = &mut self.ordering;
        if kept.forward.len() == self.n && kept.uses < MAX_ORDERING_USES {
            let perm = PermRef::new_checked(&kept.forward, &kept.inverse, self.n);
            let symbolic = factorize_symbolic_cholesky(
                pattern.as_ref(),
                faer::Side::Lower,
                SymmetricOrdering::Custom(perm),
                params,
            )
            .map_err(|_| FactorError::Singular)?;
            if (symbolic.len_val() as f64) <= MAX_ORDERING_FILL * kept.fill as f64 {
                kept.uses += 1;
                return Ok(symbolic);
            }
        }
        let symbolic = factorize_symbolic_cholesky(
            pattern.as_ref(),
            faer::Side::Lower,
            SymmetricOrdering::Amd,
            params,
        )
        .map_err(|_| FactorError::Singular)?;
        if let Some(perm) = symbolic.perm() {
            let (forward, inverse) = perm.arrays();
            kept.forward.clear();
            kept.forward.extend_from_slice(forward);
            kept.inverse.clear();
            kept.inverse.extend_from_slice(inverse);
            (kept.fill, kept.uses) = (symbolic.len_val(), 0);
        }
        Ok(symbolic)
    }

    /// The assembled matrix's pattern.
    fn pattern(&self) -> SymbolicSparseColMat<usize> {
        SymbolicSparseColMat::new_checked(self.n, self.n, self.col_ptr.clone(), None, self.row_idx.clone())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A small nonsymmetric sparse system against its known solution,
    /// solved twice (the second time on the kept analysis).
    #[test]
    fn solves_a_sparse_system_and_reuses_its_analysis() {
        // A = [[4, 1, 0], [0, 3, 2], [1, 0, 5]] by columns, with a
        // repeated entry that must add.
        let mut m = SparseCapacitance::default();
        for scale in [1.0, 2.0] {
            m.begin(3);
            m.add(0, 4.0 * scale);
            m.add(2, 1.0 * scale);
            m.end_column();
            m.add(1, 2.0 * scale);
            m.add(0, 1.0 * scale);
            m.add(1, 1.0 * scale);
            m.end_column();
            m.add(2, 5.0 * scale);
            m.add(1, 2.0 * scale);
            m.end_column();
            assert_eq!(m.nnz(), 6);
            let x = [1.0, -2.0, 0.5];
            let mut b = [
                scale * (4.0 * x[0] + x[1]),
                scale * (3.0 * x[1] + 2.0 * x[2]),
                scale * (x[0] + 5.0 * x[2]),
            ];
            let rhs = b;
            m.factor_and_solve(&mut b).unwrap();
            for (bi, xi) in b.iter().zip(x) {
                assert!((bi - xi).abs() < 1e-14, "{b:?} vs {x:?}");
            }
            assert_solves_many(&mut m, &rhs, &x, 1e-14);
        }
    }

    /// Symmetric systems of one size whose patterns change (a chain with
    /// a few extra couplings that move, as an island's pairs do), large
    /// enough for the supernodal LDLᵀ: each solved to rounding, the later
    /// ones in the first one's kept AMD ordering.
    #[test]
    fn symmetric_systems_of_changing_pattern_reuse_the_ordering() {
        let n = SUPERNODAL_FROM + 88;
        let mut m = SparseCapacitance::default();
        for round in 0..4 {
            // Couplings (i, j), i > j, of −0.5 each, moving with the round.
            let extra: Vec<(usize, usize)> = (0..6)
                .map(|k| (n / 2 + 37 * k + round, 11 * k + 3 * round))
                .collect();
            let entry = |row: usize, col: usize| -> f64 {
                let chain = match row.abs_diff(col) {
                    0 => 4.0,
                    1 => -1.0,
                    _ => 0.0,
                };
                let coupled = extra.iter().any(|&(i, j)| (i, j) == (row.max(col), row.min(col)));
                chain + if coupled { -0.5 } else { 0.0 }
            };
            m.begin(n);
            for col in 0..n {
                m.add(col, entry(col, col));
                if col + 1 < n {
                    m.add(col + 1, entry(col + 1, col));
                }
                for &(i, j) in &extra {
                    if j == col {
                        m.add(i, -0.5);
                    }
                }
                m.end_column();
            }
            let x: Vec<f64> = (0..n).map(|i| (i as f64 * 0.37).sin()).collect();
            let mut b: Vec<f64> = (0..n)
                .map(|row| {
                    let near = row.saturating_sub(1)..(row + 2).min(n);
                    let chain: f64 = near.map(|col| entry(row, col) * x[col]).sum();
                    let coupled: f64 = extra
                        .iter()
                        .filter_map(|&(i, j)| match row {
                            r if r == i => Some(-0.5 * x[j]),
                            r if r == j => Some(-0.5 * x[i]),
                            _ => None,
                        })
                        .sum();
                    chain + coupled
                })
                .collect();
            let rhs = b.clone();
            m.factor_and_solve_symmetric(&mut b).unwrap();
            assert_solves_many(&mut m, &rhs, &x, 1e-13);
            let error = b.iter().zip(&x).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
            assert!(error < 1e-13, "round {round}: error {error:e}");
            assert_eq!(m.ordering.uses, round, "round {round}: the ordering was not kept");
        }
    }

    /// The held factors solve three right-hand sides at once (multiples
    /// of `rhs`, whose solution is `x`) as they solve one.
    fn assert_solves_many(m: &mut SparseCapacitance, rhs: &[f64], x: &[f64], tolerance: f64) {
        let scales = [1.0, -2.0, 0.5];
        let mut many: Vec<f64> = scales
            .iter()
            .flat_map(|s| rhs.iter().map(move |b| s * b))
            .collect();
        m.solve_held_many(&mut many, scales.len()).unwrap();
        for (column, s) in many.chunks_exact(rhs.len()).zip(scales) {
            let error = column
                .iter()
                .zip(x)
                .map(|(a, b)| (a - s * b).abs())
                .fold(0.0, f64::max);
            assert!(error < tolerance * s.abs(), "scale {s}: error {error:e}");
        }
    }

    #[test]
    fn a_singular_matrix_is_an_error() {
        let mut m = SparseCapacitance::default();
        m.begin(2);
        m.add(0, 1.0);
        m.add(1, 1.0);
        m.end_column();
        m.add(0, 1.0);
        m.add(1, 1.0);
        m.end_column();
        assert!(m.factor_and_solve(&mut [1.0, 2.0]).is_err());
    }
}
