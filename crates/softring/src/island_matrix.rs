//! An island's whole Newton matrix in one sparse factorisation (DESIGN
//! §11): every member's band, its low-rank terms as extra unknowns, and
//! the pair terms between members, factored by faer's sparse LDLᵀ when
//! symmetric and LU otherwise
//! ([`IslandSolver::Direct`](crate::island::IslandSolver)).
//!
//! The members' own matrices are `D_j = B_j + Σ_k l_k u_kᵀ` (band and
//! low-rank terms), the island's `K = D + Σ_c ũ_c u_cᵀ`. With one unknown
//! `y_k = u_kᵀ x` per low-rank term the system `K x = b` becomes
//!
//! ```text
//! [ B + Σ_c ũ_c u_cᵀ   L ] [x]   [b]
//! [ Uᵀ                −I ] [y] = [0]
//! ```
//!
//! (symmetric, the row of `y_k` is scaled by `−c_k`, `l_k = −c_k u_k`, and
//! its diagonal is `c_k`), as sparse as the contact graph: a ring's dense
//! gas term is one row and
//! one column, not a dense block. The symbolic analysis is kept while the
//! pattern is unchanged (a resting pile's contacts), so a Newton iteration
//! then costs one numeric factorisation and one solve, where the
//! conjugate gradients took about a hundred of the members' own solves in
//! a 32-ring pile.

use crate::island::CrossTerm;
use crate::linalg::capacitance::SparseCapacitance;
use crate::linalg::{HALF_BAND, SLOTS};
use crate::step::Members;

/// Buffers of the island's sparse matrix.
#[derive(Debug, Default)]
pub(crate) struct IslandMatrix {
    matrix: SparseCapacitance,
    /// Per member, the first row of its nodes' unknowns and of its
    /// low-rank unknowns.
    offsets: Vec<(usize, usize)>,
    /// The pair terms' entries (row, value), column by column: column c's
    /// are `pairs[pair_start[c]..pair_start[c + 1]]`.
    pairs: Vec<(usize, f64)>,
    pair_start: Vec<usize>,
    /// The right-hand side and solution over every unknown.
    rhs: Vec<f64>,
    /// Whether the held factors are the members' current matrix (made by
    /// the last [`solve`](IslandMatrix::solve) of this step, for these
    /// members).
    held: bool,
}

impl IslandMatrix {
    /// Forgets the held factors (a new step, a new matrix, or other
    /// members).
    pub(crate) fn release(&mut self) {
        self.held = false;
    }

    /// Whether factors of the members' current matrix are held.
    pub(crate) fn holds(&self) -> bool {
        self.held
    }

    /// `b ← K⁻¹ b` with the held factors, `b` in the members' `rhs` (a
    /// chord iteration of the whole island).
    pub(crate) fn solve_again(&mut self, rings: &mut impl Members) -> Result<(), ()> {
        if !self.held {
            return Err(());
        }
        let mut rhs = std::mem::take(&mut self.rhs);
        self.gather(rings, &mut rhs);
        let solved = self.matrix.solve_held(&mut rhs).map_err(|_| ());
        self.rhs = rhs;
        solved?;
        self.scatter_from(rings, &self.rhs);
        Ok(())
    }

    /// The unknowns of the held matrix (the members' and their low-rank
    /// terms').
    pub(crate) fn size(&self) -> usize {
        self.rhs.len()
    }

    /// The members' `rhs` into `out` (of [`size`](IslandMatrix::size)),
    /// the low-rank unknowns' part zero: a right-hand side of the whole
    /// matrix (for [`solve_many`](IslandMatrix::solve_many) one column).
    pub(crate) fn gather(&self, rings: &mut impl Members, out: &mut [f64]) {
        out.fill(0.0);
        for j in 0..rings.len() {
            let ws = rings.get(j).2;
            let start = self.offsets[j].0;
            out[start..start + ws.rhs.len()].copy_from_slice(&ws.rhs);
        }
    }

    /// `b ← K⁻¹ b` with the held factors for `columns` right-hand sides
    /// made by [`gather`](IslandMatrix::gather), column-major in `b`.
    pub(crate) fn solve_many(&mut self, b: &mut [f64], columns: usize) -> Result<(), ()> {
        if !self.held {
            return Err(());
        }
        self.matrix.solve_held_many(b, columns).map_err(|_| ())
    }

    /// The members' parts of a solution `x` (of
    /// [`size`](IslandMatrix::size)) back into their `rhs`.
    pub(crate) fn scatter_from(&self, rings: &mut impl Members, x: &[f64]) {
        for j in 0..rings.len() {
            let ws = rings.get(j).2;
            let start = self.offsets[j].0;
            let n = ws.rhs.len();
            ws.rhs.copy_from_slice(&x[start..start + n]);
        }
    }

    /// `b ← K⁻¹ b` over the members' `rhs` (their matrices `D_j`
    /// projected; their own factors are not needed); the factors are held
    /// for [`solve_again`](IslandMatrix::solve_again). On failure `rhs` is
    /// left as it was.
    pub(crate) fn solve(
        &mut self,
        rings: &mut impl Members,
        terms: &[CrossTerm],
        symmetric: bool,
    ) -> Result<(), ()> {
        self.held = false;
        let count = rings.len();
        self.offsets.clear();
        let mut dofs = 0;
        for j in 0..count {
            let ws = rings.get(j).2;
            self.offsets.push((dofs, 0));
            dofs += ws.rhs.len();
        }
        let mut total = dofs;
        for j in 0..count {
            self.offsets[j].1 = total;
            total += rings.get(j).2.low_rank.len();
        }
        let mut rhs = std::mem::take(&mut self.rhs);
        rhs.resize(total, 0.0);
        self.gather(rings, &mut rhs);
        self.rhs = rhs;
        // The pair terms' entries bucketed by column (a counting sort);
        // symmetric, only the lower triangle is kept (faer reads no more).
        // A pair's consecutive terms (the barrier's normal and curvature
        // parts) share their nodes: summed into one 6×6 block first, so
        // each pair scatters its 36 entries once.
        let keep = |row: usize, col: usize| !symmetric || row >= col;
        let offsets = &self.offsets;
        let dof = |(m, n): (usize, usize), a: usize| offsets[m].0 + 2 * n + a;
        self.pair_start.clear();
        self.pair_start.resize(dofs + 2, 0);
        for group in terms.chunk_by(|x, y| x.nodes == y.nodes) {
            let nodes = group[0].nodes;
            for &a_node in &nodes {
                for &b_node in &nodes {
                    for a in 0..2 {
                        let col = dof(a_node, a);
                        for b in 0..2 {
                            if keep(dof(b_node, b), col) {
                                self.pair_start[col + 2] += 1;
                            }
                        }
                    }
                }
            }
        }
        for c in 2..self.pair_start.len() {
            self.pair_start[c] += self.pair_start[c - 1];
        }
        self.pairs.resize(self.pair_start[dofs + 1], (0, 0.0));
        for group in terms.chunk_by(|x, y| x.nodes == y.nodes) {
            let nodes = group[0].nodes;
            // ũ = −c u (the entries are S u already), summed over the group.
            let mut block = [[0.0; 6]; 6];
            for term in group {
                let [e0, e1, e2] = term.entries;
                let u = [e0.x, e0.y, e1.x, e1.y, e2.x, e2.y];
                for (row, &ur) in block.iter_mut().zip(&u) {
                    for (entry, &uc) in row.iter_mut().zip(&u) {
                        *entry -= term.coeff * ur * uc;
                    }
                }
            }
            for (ia, &a_node) in nodes.iter().enumerate() {
                for (ib, &b_node) in nodes.iter().enumerate() {
                    for a in 0..2 {
                        let col = dof(a_node, a);
                        for b in 0..2 {
                            let row = dof(b_node, b);
                            if keep(row, col) {
                                let slot = &mut self.pair_start[col + 1];
                                self.pairs[*slot] = (row, block[2 * ib + b][2 * ia + a]);
                                *slot += 1;
                            }
                        }
                    }
                }
            }
        }
        let m = &mut self.matrix;
        m.begin(total);
        for j in 0..count {
            let ws = rings.get(j).2;
            let (start, low) = self.offsets[j];
            let band = &ws.band;
            let nodes = band.nodes() as isize;
            for i in 0..band.nodes() {
                for a in 0..2 {
                    let col = start + 2 * i + a;
                    // Column node i sits in slot d of row node i − d.
                    for slot in 0..SLOTS {
                        let d = slot as isize - HALF_BAND as isize;
                        let row = i as isize - d;
                        let row = if band.is_closed() {
                            row.rem_euclid(nodes)
                        } else if (0..nodes).contains(&row) {
                            row
                        } else {
                            continue;
                        } as usize;
                        let block = band.get(row, d);
                        for b in 0..2 {
                            if keep(start + 2 * row + b, col) {
                                m.add(start + 2 * row + b, block[(b, a)]);
                            }
                        }
                    }
                    for k in 0..ws.low_rank.len() {
                        // Symmetric: the row y_k scaled by −c_k, so that
                        // its entries are the column's, l_k = −c_k S u_k.
                        let entry = if symmetric {
                            ws.left[k][2 * i + a]
                        } else {
                            ws.low_rank.term(k).1[2 * i + a]
                        };
                        m.add(low + k, entry);
                    }
                    for &(row, value) in &self.pairs[self.pair_start[col]..self.pair_start[col + 1]] {
                        m.add(row, value);
                    }
                    m.end_column();
                }
            }
        }
        for j in 0..count {
            let ws = rings.get(j).2;
            let (start, low) = self.offsets[j];
            for k in 0..ws.low_rank.len() {
                if !symmetric {
                    for (d, &l) in ws.left[k].iter().enumerate() {
                        m.add(start + d, l);
                    }
                }
                let c = ws.low_rank.term(k).0;
                m.add(
                    low + k,
                    if !symmetric {
                        -1.0
                    } else if c != 0.0 {
                        c
                    } else {
                        1.0
                    },
                );
                m.end_column();
            }
        }
        if symmetric {
            m.factor_and_solve_symmetric(&mut self.rhs).map_err(|_| ())?;
        } else {
            m.factor_and_solve(&mut self.rhs).map_err(|_| ())?;
        }
        self.scatter_from(rings, &self.rhs);
        self.held = true;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::linalg::LinearSolverKind;
    use crate::math::{Mat2, Vec2, noise};
    use crate::rod::{Material, Rod};
    use crate::settings::Environment;
    use crate::state::RodState;
    use crate::workspace::Workspace;
    use nalgebra::{DMatrix, DVector};

    /// Two members: a closed ring of 6 nodes and an open rod of 5.
    struct Two {
        rods: Vec<Rod>,
        states: Vec<RodState>,
        ws: Vec<Workspace>,
        env: Environment,
    }

    impl Members for Two {
        fn len(&self) -> usize {
            2
        }
        fn get(&mut self, j: usize) -> (&Rod, &RodState, &mut Workspace, &Environment) {
            (&self.rods[j], &self.states[j], &mut self.ws[j], &self.env)
        }
    }

    /// Members with random bands (diagonally dominant; symmetric if
    /// asked), low-rank terms `l_k u_kᵀ` (`l_k = −c_k u_k` if symmetric),
    /// three pair terms, one within a member, and their `rhs` set to
    /// `b = D y`; with the island's dense matrix `K` and `b`.
    fn island(symmetric: bool) -> (Two, Vec<CrossTerm>, DMatrix<f64>, DVector<f64>) {
        let rods = vec![
            Rod::circle(Vec2::zeros(), 1.0, 6, Material::SEED).unwrap(),
            Rod::open(
                &(0..5).map(|i| Vec2::new(i as f64, 3.0)).collect::<Vec<_>>(),
                Material::SEED,
            )
            .unwrap(),
        ];
        let states = rods.iter().map(RodState::at_rest).collect();
        let mut ws: Vec<Workspace> = rods
            .iter()
            .map(|r| Workspace::new(r, LinearSolverKind::Banded))
            .collect();
        let mut seed = 7u64;
        let offsets = [0, 12];
        let mut k_dense = DMatrix::zeros(22, 22);
        for (j, w) in ws.iter_mut().enumerate() {
            let n = w.band.nodes();
            for i in 0..n {
                for d in -2isize..=2 {
                    let Some(c) = w.band.column(i, d) else { continue };
                    if symmetric && (c < i || (c == i && d != 0)) {
                        continue;
                    }
                    let mut block = Mat2::new(
                        noise(&mut seed),
                        noise(&mut seed),
                        noise(&mut seed),
                        noise(&mut seed),
                    );
                    if d == 0 {
                        block += Mat2::identity() * 10.0;
                    }
                    if symmetric && d == 0 {
                        block = 0.5 * (block + block.transpose());
                    }
                    w.band.add(i, d, block);
                    if symmetric && c != i {
                        let back = (-2isize..=2)
                            .find(|&e| w.band.column(c, e) == Some(i))
                            .expect("a slot back");
                        w.band.add(c, back, block.transpose());
                    }
                }
            }
            w.band.for_each(|r, c, b| {
                let mut view = k_dense.fixed_view_mut::<2, 2>(offsets[j] + 2 * r, offsets[j] + 2 * c);
                view += b;
            });
            w.low_rank.clear();
            while w.left.len() < 2 {
                w.left.push(vec![0.0; 2 * n]);
            }
            for k in 0..2 {
                let c = 0.5 + noise(&mut seed);
                let u: Vec<f64> = (0..2 * n).map(|_| noise(&mut seed)).collect();
                w.low_rank.push(c).copy_from_slice(&u);
                for (l, &ui) in w.left[k].iter_mut().zip(&u) {
                    *l = if symmetric { -c * ui } else { noise(&mut seed) };
                }
                let (l, u) = (
                    DVector::from_column_slice(&w.left[k]),
                    DVector::from_column_slice(&u),
                );
                let mut view = k_dense.view_mut((offsets[j], offsets[j]), (2 * n, 2 * n));
                view += &l * u.transpose();
            }
        }
        let mut terms = Vec::new();
        // The first pair's three terms as a pair's barrier parts (two in
        // a row, summed into one block) and its friction (later).
        for nodes in [
            [(0, 1), (1, 0), (1, 1)],
            [(0, 1), (1, 0), (1, 1)],
            [(0, 4), (0, 5), (1, 3)],
            [(1, 2), (1, 3), (1, 4)],
            [(0, 1), (1, 0), (1, 1)],
        ] {
            let coeff = noise(&mut seed);
            let entries = [0; 3].map(|_| Vec2::new(noise(&mut seed), noise(&mut seed)));
            let mut u = DVector::zeros(22);
            for (&(m, node), e) in nodes.iter().zip(&entries) {
                u[offsets[m] + 2 * node] += e.x;
                u[offsets[m] + 2 * node + 1] += e.y;
            }
            k_dense -= coeff * &u * u.transpose();
            terms.push(CrossTerm {
                coeff,
                nodes,
                entries,
            });
        }
        let y: Vec<f64> = (0..22).map(|_| noise(&mut seed)).collect();
        let mut b = DVector::zeros(22);
        for (j, w) in ws.iter_mut().enumerate() {
            let len = w.rhs.len();
            crate::island::apply_own(
                w,
                &y[offsets[j]..offsets[j] + len],
                &mut b.as_mut_slice()[offsets[j]..offsets[j] + len],
            );
            w.rhs.copy_from_slice(&b.as_slice()[offsets[j]..offsets[j] + len]);
        }
        let two = Two {
            rods,
            states,
            ws,
            env: Environment::default(),
        };
        (two, terms, k_dense, b)
    }

    /// The sparse solve of the bordered system is `K⁻¹ b` of the island's
    /// dense matrix, by LU (any matrix) and by LDLᵀ (a symmetric one).
    #[test]
    fn solves_the_islands_dense_system() {
        for symmetric in [false, true] {
            let (mut two, terms, k_dense, b) = island(symmetric);
            if symmetric {
                assert!(
                    (&k_dense - k_dense.transpose()).amax() < 1e-12,
                    "the test matrix is symmetric"
                );
            }
            let expected = k_dense.clone().lu().solve(&b).expect("a regular matrix");
            let mut matrix = IslandMatrix::default();
            matrix.solve(&mut two, &terms, symmetric).unwrap();
            let x: Vec<f64> = two.ws.iter().flat_map(|w| w.rhs.clone()).collect();
            let x = DVector::from_vec(x);
            let error = (&x - &expected).amax() / expected.amax();
            assert!(error < 1e-10, "symmetric {symmetric}: relative error {error:e}");
            // Again on the kept analysis, with the same pattern.
            let (mut two, terms, _, b) = island(symmetric);
            matrix.solve(&mut two, &terms, symmetric).unwrap();
            let again: Vec<f64> = two.ws.iter().flat_map(|w| w.rhs.clone()).collect();
            assert!((DVector::from_vec(again) - &expected).amax() < 1e-10 * expected.amax());
            // And with the held factors, from b itself.
            for (j, w) in two.ws.iter_mut().enumerate() {
                let start = [0, 12][j];
                let len = w.rhs.len();
                w.rhs.copy_from_slice(&b.as_slice()[start..start + len]);
            }
            matrix.solve_again(&mut two).unwrap();
            let held: Vec<f64> = two.ws.iter().flat_map(|w| w.rhs.clone()).collect();
            assert!((DVector::from_vec(held) - &expected).amax() < 1e-10 * expected.amax());
            matrix.release();
            assert!(
                matrix.solve_again(&mut two).is_err(),
                "no factors held after release"
            );
        }
    }
}
