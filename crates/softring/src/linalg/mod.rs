//! Linear algebra for the Newton matrix (DESIGN §4): a block-banded sparse
//! part ([`BlockBand`], cyclic for rings), dense low-rank corrections
//! ([`LowRank`]) added by Sherman–Morrison–Woodbury, and the candidate
//! solvers for the sparse part.

pub mod banded;
pub mod block_ldlt;
pub mod capacitance;
pub mod dense;
pub mod lcp;
pub mod sparse;
pub mod woodbury;

use crate::math::Mat2;

/// Neighbour offsets a node couples to: stretch i↔i±1, bending i↔i±2.
pub const HALF_BAND: usize = 2;
pub(crate) const SLOTS: usize = 2 * HALF_BAND + 1;

/// A square matrix of 2×2 blocks in which node i couples only to nodes
/// i−2..=i+2 (indices mod N for a closed ring). Slot `(i, d)` holds the block
/// of row node i and column node i+d; for very small rings two slots may
/// name the same column, and their blocks add.
#[derive(Debug, Clone, PartialEq)]
pub struct BlockBand {
    nodes: usize,
    closed: bool,
    blocks: Vec<Mat2>,
}

impl BlockBand {
    /// A zero matrix for `nodes` nodes.
    pub fn new(nodes: usize, closed: bool) -> BlockBand {
        BlockBand {
            nodes,
            closed,
            blocks: vec![Mat2::zeros(); nodes * SLOTS],
        }
    }

    /// Number of nodes (the matrix is 2N × 2N).
    pub fn nodes(&self) -> usize {
        self.nodes
    }

    /// Whether node indices wrap around.
    pub fn is_closed(&self) -> bool {
        self.closed
    }

    /// Sets every block to zero.
    pub fn clear(&mut self) {
        self.blocks.fill(Mat2::zeros());
    }

    /// The column node of slot `(i, d)`, or `None` past the end of an open rod.
    #[inline]
    pub fn column(&self, i: usize, d: isize) -> Option<usize> {
        let j = i as isize + d;
        if self.closed {
            Some(j.rem_euclid(self.nodes as isize) as usize)
        } else if j >= 0 && (j as usize) < self.nodes {
            Some(j as usize)
        } else {
            None
        }
    }

    /// Adds `block` at row node `i`, column node `i + d`, |d| ≤ 2.
    #[inline]
    pub fn add(&mut self, i: usize, d: isize, block: Mat2) {
        debug_assert!(d.unsigned_abs() <= HALF_BAND);
        self.blocks[i * SLOTS + (d + HALF_BAND as isize) as usize] += block;
    }

    /// The block in slot `(i, d)`.
    #[inline]
    pub fn get(&self, i: usize, d: isize) -> Mat2 {
        self.blocks[i * SLOTS + (d + HALF_BAND as isize) as usize]
    }

    /// Every row node's blocks, slots d = −2..=2, in node order.
    #[inline]
    pub fn rows_mut(&mut self) -> &mut [[Mat2; SLOTS]] {
        self.blocks.as_chunks_mut::<SLOTS>().0
    }

    /// Mutable access to the blocks of row node `i`, slots d = −2..=2.
    #[inline]
    pub fn row_mut(&mut self, i: usize) -> &mut [Mat2] {
        &mut self.blocks[i * SLOTS..(i + 1) * SLOTS]
    }

    /// Calls `f(i, j, block)` for every slot that names a column.
    pub fn for_each(&self, mut f: impl FnMut(usize, usize, &Mat2)) {
        for i in 0..self.nodes {
            for (s, block) in self.blocks[i * SLOTS..(i + 1) * SLOTS].iter().enumerate() {
                if let Some(j) = self.column(i, s as isize - HALF_BAND as isize) {
                    f(i, j, block);
                }
            }
        }
    }

    /// `y = A x` for node-major vectors of length 2N.
    pub fn mul_vec(&self, x: &[f64], y: &mut [f64]) {
        y.fill(0.0);
        self.for_each(|i, j, b| {
            y[2 * i] += b[(0, 0)] * x[2 * j] + b[(0, 1)] * x[2 * j + 1];
            y[2 * i + 1] += b[(1, 0)] * x[2 * j] + b[(1, 1)] * x[2 * j + 1];
        });
    }

    /// The dense 2N × 2N matrix (for tests and the dense oracle).
    pub fn to_dense(&self) -> nalgebra::DMatrix<f64> {
        let mut m = nalgebra::DMatrix::zeros(2 * self.nodes, 2 * self.nodes);
        self.for_each(|i, j, b| {
            let mut view = m.fixed_view_mut::<2, 2>(2 * i, 2 * j);
            view += b;
        });
        m
    }

    /// Heap bytes held.
    pub fn heap_bytes(&self) -> usize {
        self.blocks.capacity() * std::mem::size_of::<Mat2>()
    }
}

/// Rank-1 terms the fused solves take at once, and the low-rank part's
/// usual size: ideal gas (1) + Deformation damping (3). Contact pairs
/// (DESIGN §11) add more; past this many the Woodbury correction solves
/// them in batches of this size.
pub const MAX_RANK: usize = 4;

/// A sum of symmetric rank-1 terms `Σ c_k u_k u_kᵀ` over node-major vectors
/// of length 2N. Its buffers grow to the most terms it has held and are
/// then reused (no allocation in a steady state).
#[derive(Debug, Clone, PartialEq)]
pub struct LowRank {
    vectors: Vec<Vec<f64>>,
    coeffs: Vec<f64>,
    len: usize,
    size: usize,
}

impl LowRank {
    /// An empty sum for `nodes` nodes.
    pub fn new(nodes: usize) -> LowRank {
        LowRank {
            vectors: (0..MAX_RANK).map(|_| vec![0.0; 2 * nodes]).collect(),
            coeffs: vec![0.0; MAX_RANK],
            len: 0,
            size: 2 * nodes,
        }
    }

    /// Removes every term.
    pub fn clear(&mut self) {
        self.len = 0;
    }

    /// Number of terms.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether there are no terms.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Appends a term with coefficient `coeff`, returning its vector (zeroed)
    /// to fill in.
    pub fn push(&mut self, coeff: f64) -> &mut [f64] {
        let k = self.len;
        if k == self.vectors.len() {
            self.vectors.push(vec![0.0; self.size]);
            self.coeffs.push(0.0);
        }
        self.len += 1;
        self.coeffs[k] = coeff;
        self.vectors[k].fill(0.0);
        &mut self.vectors[k]
    }

    /// Every term's vector, in order (`len()` of them).
    pub fn vectors(&self) -> &[Vec<f64>] {
        &self.vectors[..self.len]
    }

    /// Term k: its coefficient and vector.
    pub fn term(&self, k: usize) -> (f64, &[f64]) {
        (self.coeffs[k], &self.vectors[k])
    }

    /// Mutable access to term k.
    pub fn term_mut(&mut self, k: usize) -> (&mut f64, &mut [f64]) {
        (&mut self.coeffs[k], &mut self.vectors[k])
    }

    /// Adds the dense matrix of the sum to `m`.
    pub fn add_to_dense(&self, m: &mut nalgebra::DMatrix<f64>) {
        for k in 0..self.len {
            let u = nalgebra::DVector::from_column_slice(&self.vectors[k]);
            *m += self.coeffs[k] * &u * u.transpose();
        }
    }

    /// Heap bytes held.
    pub fn heap_bytes(&self) -> usize {
        self.vectors.iter().map(|v| v.capacity() * 8).sum()
    }
}

/// Where an energy term adds `scale ×` its Hessian (or a damping term
/// `scale ×` its velocity Jacobian): the banded part and the low-rank part.
#[derive(Debug)]
pub struct MatrixSink<'a> {
    /// The banded part.
    pub band: &'a mut BlockBand,
    /// The dense low-rank part.
    pub low_rank: &'a mut LowRank,
    /// Factor applied to every contribution.
    pub scale: f64,
}

/// Why a factorisation failed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FactorError {
    /// A zero (or non-finite) pivot.
    Singular,
}

/// Which solver factors the sparse part of the Newton matrix.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Hash)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "bevy_reflect", derive(bevy_reflect::Reflect))]
pub enum LinearSolverKind {
    /// Band LDLᵀ of the symmetric Newton matrix after the zig-zag
    /// reordering of the ring (0, N−1, 1, N−2, …), which turns the cyclic
    /// band into a plain one, falling back to band LU with partial pivoting
    /// when the matrix is not positive definite. O(N) per factorisation;
    /// allocation-free. The default (see docs/PERFORMANCE.md).
    #[default]
    Banded,
    /// The same band storage and ordering, always factored by LU (the
    /// comparison for the symmetric path).
    BandedLu,
    /// faer's sparse LU, symbolic analysis done once per ring.
    FaerSparse,
    /// Dense LU (nalgebra), O(N³): a test oracle, for small rings only.
    Dense,
}

/// A factorisation of the sparse part, reused for several right-hand sides.
pub trait SparseSolver {
    /// Factors `a` (replacing any previous factorisation).
    fn factor(&mut self, a: &BlockBand) -> Result<(), FactorError>;
    /// Factors a symmetric `a`; solvers that can exploit the symmetry (the
    /// band LDLᵀ) do, the others factor it as any matrix.
    fn factor_symmetric(&mut self, a: &BlockBand) -> Result<(), FactorError> {
        self.factor(a)
    }
    /// Overwrites `b` (node-major, length 2N) with `A⁻¹ b`.
    fn solve_in_place(&mut self, b: &mut [f64]);
    /// Overwrites `b` and every vector in `more` with A⁻¹ times itself
    /// (`more` holds at most [`MAX_RANK`] vectors).
    fn solve_many_in_place(&mut self, b: &mut [f64], more: &mut [Vec<f64>]) {
        self.solve_in_place(b);
        for v in more {
            self.solve_in_place(v);
        }
    }
    /// Heap bytes held.
    fn heap_bytes(&self) -> usize;
}

/// One of the [`LinearSolverKind`] solvers, sized for one rod.
#[derive(Debug)]
// The band solver is the default and the hot path: kept inline, not boxed.
#[allow(clippy::large_enum_variant)]
pub enum AnySolver {
    /// See [`LinearSolverKind::Banded`].
    Banded(banded::BandedLu),
    /// See [`LinearSolverKind::FaerSparse`].
    FaerSparse(Box<sparse::FaerSparseLu>),
    /// See [`LinearSolverKind::Dense`].
    Dense(dense::DenseLu),
}

impl AnySolver {
    /// A solver of `kind` for the pattern of `band`.
    pub fn new(kind: LinearSolverKind, band: &BlockBand) -> AnySolver {
        match kind {
            LinearSolverKind::Banded => {
                AnySolver::Banded(banded::BandedLu::new(band.nodes(), band.is_closed()))
            }
            LinearSolverKind::BandedLu => {
                AnySolver::Banded(banded::BandedLu::general(band.nodes(), band.is_closed()))
            }
            LinearSolverKind::FaerSparse => AnySolver::FaerSparse(Box::new(sparse::FaerSparseLu::new(band))),
            LinearSolverKind::Dense => AnySolver::Dense(dense::DenseLu::new(band.nodes())),
        }
    }

    /// The kind of this solver.
    pub fn kind(&self) -> LinearSolverKind {
        match self {
            AnySolver::Banded(s) if s.exploits_symmetry() => LinearSolverKind::Banded,
            AnySolver::Banded(_) => LinearSolverKind::BandedLu,
            AnySolver::FaerSparse(_) => LinearSolverKind::FaerSparse,
            AnySolver::Dense(_) => LinearSolverKind::Dense,
        }
    }

    fn inner(&mut self) -> &mut dyn SparseSolver {
        match self {
            AnySolver::Banded(s) => s,
            AnySolver::FaerSparse(s) => s.as_mut(),
            AnySolver::Dense(s) => s,
        }
    }
}

impl SparseSolver for AnySolver {
    fn factor(&mut self, a: &BlockBand) -> Result<(), FactorError> {
        self.inner().factor(a)
    }
    fn factor_symmetric(&mut self, a: &BlockBand) -> Result<(), FactorError> {
        self.inner().factor_symmetric(a)
    }
    fn solve_in_place(&mut self, b: &mut [f64]) {
        self.inner().solve_in_place(b)
    }
    fn solve_many_in_place(&mut self, b: &mut [f64], more: &mut [Vec<f64>]) {
        self.inner().solve_many_in_place(b, more)
    }
    fn heap_bytes(&self) -> usize {
        match self {
            AnySolver::Banded(s) => s.heap_bytes(),
            AnySolver::FaerSparse(s) => s.heap_bytes(),
            AnySolver::Dense(s) => s.heap_bytes(),
        }
    }
}
