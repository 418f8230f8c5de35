//! The island's coupled linear solve (see [`super`]): the members' own
//! factors and the ring–ring pair terms by the whole island's matrix, an
//! outer Woodbury correction (its `Z` and capacitance kept per assembly of
//! the terms) or conjugate gradients.

use super::{Coupling, CrossTerm, DIRECT_TERMS, IslandSolver};
use crate::error::StepError;
use crate::linalg::SparseSolver;
use crate::linalg::woodbury::{lu_in_place, lu_solve};
use crate::math::Mat2;
use crate::step::Members;

impl Coupling {
    /// `b ← (D + Ũ Uᵀ)⁻¹ b`, `b` in every member's `rhs` (the members'
    /// matrices projected, not factored), by the whole island's sparse
    /// factorisation if [`IslandSolver`] asks for it for the terms
    /// assembled. False (`rhs` untouched) if it does not, or the matrix
    /// cannot factor: the members' own factors then serve
    /// ([`Coupling::solve`]).
    pub(super) fn solve_direct(&mut self, rings: &mut impl Members, symmetric: bool) -> bool {
        let direct = match self.solver {
            IslandSolver::Auto => self.terms.len() > DIRECT_TERMS,
            IslandSolver::Direct => true,
            _ => false,
        };
        direct && !self.terms.is_empty() && self.matrix.solve(rings, &self.terms, symmetric).is_ok()
    }

    /// `b ← (D + Ũ Uᵀ)⁻¹ b` given `b ← D⁻¹ b` in every member's `rhs`
    /// (the members' factors held), for the terms assembled, as
    /// [`IslandSolver`] says where the island's whole matrix did not
    /// serve: by conjugate gradients preconditioned with the members' own
    /// factors where it applies (a symmetric matrix) and converges, or by
    /// Woodbury, its capacitance dense or sparse.
    pub(super) fn solve(&mut self, rings: &mut impl Members, symmetric: bool) -> Result<(), StepError> {
        if self.terms.is_empty() {
            return Ok(());
        }
        let many = self.terms.len() > DIRECT_TERMS;
        if symmetric && self.solver == IslandSolver::ConjugateGradients && self.conjugate_gradients(rings) {
            return Ok(());
        }
        let sparse = match self.solver {
            IslandSolver::Dense => false,
            IslandSolver::Sparse | IslandSolver::Direct => true,
            IslandSolver::Auto | IslandSolver::ConjugateGradients => many,
        };
        self.correct(rings, sparse)
    }

    /// `K x = b` by conjugate gradients, `K = D + Ũ Uᵀ` (symmetric positive
    /// definite), preconditioned by `D` (every member's own factors), from
    /// `x = D⁻¹ b` (in the members' `rhs` on entry; the solution there on
    /// success). Fails (leaving `rhs` as it was) if `K` turns out not to
    /// be positive definite or the iterations run out.
    fn conjugate_gradients(&mut self, rings: &mut impl Members) -> bool {
        let count = rings.len();
        for list in &mut self.cg {
            while list.len() < count {
                list.push(Vec::new());
            }
        }
        let [x, r, z, p, q] = &mut self.cg;
        // x = D⁻¹ b; b = D x (its norm the reference); r = b − K x = −Ũ Uᵀ x.
        let mut b_norm2 = 0.0;
        for j in 0..count {
            let ws = rings.get(j).2;
            let n2 = ws.rhs.len();
            for v in [&mut x[j], &mut r[j], &mut z[j], &mut p[j], &mut q[j]] {
                v.clear();
                v.resize(n2, 0.0);
            }
            x[j].copy_from_slice(&ws.rhs);
            apply_own(ws, &x[j], &mut q[j]);
            b_norm2 += dot(&q[j], &q[j]);
            r[j].fill(0.0);
        }
        add_coupling(&self.terms, x, r, -1.0);
        let tolerance2 = CG_TOLERANCE * CG_TOLERANCE * b_norm2;
        let mut rz = 0.0;
        for j in 0..count {
            if !precondition(rings.get(j).2, &r[j], &mut z[j]) {
                return false;
            }
            p[j].copy_from_slice(&z[j]);
            rz += dot(&r[j], &z[j]);
        }
        for _ in 0..CG_MAX_ITERATIONS {
            if residual_norm2(r) <= tolerance2 {
                for j in 0..count {
                    rings.get(j).2.rhs.copy_from_slice(&x[j]);
                }
                return true;
            }
            let mut pq = 0.0;
            for j in 0..count {
                apply_own(rings.get(j).2, &p[j], &mut q[j]);
            }
            add_coupling(&self.terms, p, q, 1.0);
            for j in 0..count {
                pq += dot(&p[j], &q[j]);
            }
            if !(pq > 0.0) {
                return false;
            }
            let alpha = rz / pq;
            let mut rz_next = 0.0;
            for j in 0..count {
                for ((xi, ri), (pi, qi)) in x[j].iter_mut().zip(&mut r[j]).zip(p[j].iter().zip(&q[j])) {
                    *xi += alpha * pi;
                    *ri -= alpha * qi;
                }
                if !precondition(rings.get(j).2, &r[j], &mut z[j]) {
                    return false;
                }
                rz_next += dot(&r[j], &z[j]);
            }
            let beta = rz_next / rz;
            rz = rz_next;
            for j in 0..count {
                for (pi, zi) in p[j].iter_mut().zip(&z[j]) {
                    *pi = zi + beta * *pi;
                }
            }
        }
        false
    }

    /// Woodbury's `Z = D⁻¹ Ũ` (a column per term) and its capacitance
    /// `C = I + Uᵀ Z` factored (dense or sparse), for the terms assembled
    /// and the members' factors held.
    fn prepare(&mut self, rings: &mut impl Members, sparse: bool) -> Result<(), StepError> {
        let k = self.terms.len();
        self.prepared = None;
        while self.z.len() < k {
            self.z.push(Vec::new());
        }
        self.z_members.resize(k, (0, 0, 0));
        for c in 0..k {
            let term = self.terms[c];
            let first = term.nodes[0].0;
            let second = term
                .nodes
                .iter()
                .map(|n| n.0)
                .find(|&m| m != first)
                .unwrap_or(first);
            let z = &mut self.z[c];
            z.clear();
            let mut split = 0;
            for (slot, member) in [first, second].into_iter().enumerate() {
                if slot == 1 && member == first {
                    break;
                }
                let (_, _, ws, _) = rings.get(member);
                let n2 = ws.rhs.len();
                self.scratch.clear();
                self.scratch.resize(n2, 0.0);
                for (&(m, node), e) in term.nodes.iter().zip(&term.entries) {
                    if m == member {
                        // ũ = −c S u (the vector's entries are S u already).
                        self.scratch[2 * node] -= term.coeff * e.x;
                        self.scratch[2 * node + 1] -= term.coeff * e.y;
                    }
                }
                ws.woodbury
                    .solve_again(&mut ws.solver, &ws.low_rank, &mut self.scratch)
                    .map_err(|_| StepError::Singular)?;
                if slot == 0 {
                    split = n2;
                }
                z.extend_from_slice(&self.scratch);
            }
            self.z_members[c] = (first, second, split);
        }
        if sparse {
            self.sparse_capacitance(rings.len());
            self.projected.clear();
            self.projected.resize(k, 0.0);
            self.sparse
                .factor_and_solve(&mut self.projected)
                .map_err(|_| StepError::Singular)?;
        } else {
            self.capacitance.clear();
            self.capacitance.resize(k * k, 0.0);
            for r in 0..k {
                let term = self.terms[r];
                for c in 0..k {
                    let (first, second, split) = self.z_members[c];
                    let start = if r == c { 1.0 } else { 0.0 };
                    self.capacitance[r * k + c] = term_dot(start, &term, first, second, split, &self.z[c]);
                }
            }
            self.pivots.resize(k, 0);
            lu_in_place(&mut self.capacitance, &mut self.pivots, k).map_err(|_| StepError::Singular)?;
        }
        self.prepared = Some(sparse);
        Ok(())
    }

    /// `b ← (D + Ũ Uᵀ)⁻¹ b` by Woodbury, given `b ← D⁻¹ b` in every
    /// member's `rhs`; `Z` and the capacitance's factors are made once per
    /// assembly of the terms (see [`Coupling::prepare`]) and serve every
    /// solve with the same factors (the bodies' border columns, chord
    /// iterations).
    fn correct(&mut self, rings: &mut impl Members, sparse: bool) -> Result<(), StepError> {
        let k = self.terms.len();
        if k == 0 {
            return Ok(());
        }
        if self.prepared != Some(sparse) {
            self.prepare(rings, sparse)?;
        }
        // Uᵀ y, then t = C⁻¹ Uᵀ y with C = I + Uᵀ Z.
        self.projected.clear();
        self.projected.resize(k, 0.0);
        for r in 0..k {
            let term = self.terms[r];
            let mut projected = 0.0;
            for (&(m, node), e) in term.nodes.iter().zip(&term.entries) {
                let (_, _, ws, _) = rings.get(m);
                projected += e.x * ws.rhs[2 * node] + e.y * ws.rhs[2 * node + 1];
            }
            self.projected[r] = projected;
        }
        if sparse {
            self.sparse
                .solve_held(&mut self.projected)
                .map_err(|_| StepError::Singular)?;
        } else {
            lu_solve(&self.capacitance, &self.pivots, k, &mut self.projected);
        }
        if !self.projected.iter().all(|t| t.is_finite()) {
            return Err(StepError::Singular);
        }
        for c in 0..k {
            let t = self.projected[c];
            let (first, second, split) = self.z_members[c];
            let z = &self.z[c];
            let (_, _, ws, _) = rings.get(first);
            for (b, zi) in ws.rhs.iter_mut().zip(&z[..split]) {
                *b -= t * zi;
            }
            if second != first {
                let (_, _, ws, _) = rings.get(second);
                for (b, zi) in ws.rhs.iter_mut().zip(&z[split..]) {
                    *b -= t * zi;
                }
            }
        }
        Ok(())
    }

    /// Assembles `C = I + Uᵀ Z` sparsely: term `r` meets column `c` only
    /// through a member both touch.
    fn sparse_capacitance(&mut self, members: usize) {
        let k = self.terms.len();
        while self.member_terms.len() < members {
            self.member_terms.push(Vec::new());
        }
        for list in &mut self.member_terms[..members] {
            list.clear();
        }
        for r in 0..self.terms.len() {
            let (first, second, _) = self.z_members[r];
            self.member_terms[first].push(r);
            if second != first {
                self.member_terms[second].push(r);
            }
        }
        self.sparse.begin(k);
        for c in 0..k {
            let (first, second, split) = self.z_members[c];
            self.sparse.add(c, 1.0);
            let covered = if second == first { 1 } else { 2 };
            for (member, base) in [(first, 0), (second, split)].into_iter().take(covered) {
                // The column's segment for this member alone.
                let z = &self.z[c][base..];
                for &r in &self.member_terms[member] {
                    self.sparse
                        .add(r, term_dot(0.0, &self.terms[r], member, usize::MAX, 0, z));
                }
            }
            self.sparse.end_column();
        }
    }

    /// Applies every member's filter to the assembled terms' vectors.
    pub(super) fn filter_terms(&mut self, rings: &mut impl Members) {
        self.prepared = None;
        let identity = Mat2::identity();
        for term in &mut self.terms {
            for (&(m, node), e) in term.nodes.iter().zip(&mut term.entries) {
                let (_, _, ws, _) = rings.get(m);
                let s = ws.filter[node];
                if s != identity {
                    *e = s * *e;
                }
            }
        }
    }
}

/// The conjugate gradients stop when the residual is this small relative
/// to the right-hand side.
const CG_TOLERANCE: f64 = 1e-6;

/// The conjugate gradients give up (and Woodbury solves) after this many
/// iterations.
const CG_MAX_ITERATIONS: usize = 400;

/// `start + u_rᵀ z` for a term's vector `u_r` and a column `z` covering
/// members `first` (from 0) and `second` (from `split`; `usize::MAX` for a
/// column of `first` alone), summed from `start` on.
fn term_dot(start: f64, term: &CrossTerm, first: usize, second: usize, split: usize, z: &[f64]) -> f64 {
    let mut sum = start;
    for (&(m, node), e) in term.nodes.iter().zip(&term.entries) {
        let base = if m == first {
            0
        } else if m == second {
            split
        } else {
            continue;
        };
        sum += e.x * z[base + 2 * node] + e.y * z[base + 2 * node + 1];
    }
    sum
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

fn residual_norm2(r: &[Vec<f64>]) -> f64 {
    r.iter().map(|v| dot(v, v)).sum()
}

/// `out = D v` for one member: its (projected) band and its own low-rank
/// terms (`left_k u_kᵀ`).
pub(crate) fn apply_own(ws: &crate::workspace::Workspace, v: &[f64], out: &mut [f64]) {
    ws.band.mul_vec(v, out);
    for k in 0..ws.low_rank.len() {
        let (_, u) = ws.low_rank.term(k);
        let t = dot(u, v);
        for (o, l) in out.iter_mut().zip(&ws.left[k]) {
            *o += t * l;
        }
    }
}

/// `z = D⁻¹ r` for one member, with its own factors (and Woodbury
/// correction); false if they cannot solve.
fn precondition(ws: &mut crate::workspace::Workspace, r: &[f64], z: &mut [f64]) -> bool {
    z.copy_from_slice(r);
    ws.woodbury.solve_again(&mut ws.solver, &ws.low_rank, z).is_ok()
}

/// `out += sign Σ_c ũ_c (u_cᵀ v)` over the members' vectors.
fn add_coupling(terms: &[CrossTerm], v: &[Vec<f64>], out: &mut [Vec<f64>], sign: f64) {
    for term in terms {
        let mut t = 0.0;
        for (&(m, node), e) in term.nodes.iter().zip(&term.entries) {
            t += e.x * v[m][2 * node] + e.y * v[m][2 * node + 1];
        }
        // ũ = −c u.
        let t = -sign * term.coeff * t;
        for (&(m, node), e) in term.nodes.iter().zip(&term.entries) {
            out[m][2 * node] += t * e.x;
            out[m][2 * node + 1] += t * e.y;
        }
    }
}

/// `rhs ← K⁻¹ rhs` in every member with the factors held, the pair terms
/// in `K`: by the island's whole matrix where it holds its factors, else
/// by each member's own and the coupled correction [`Coupling::solve`].
pub(crate) fn solve_coupled(
    rings: &mut impl Members,
    coupling: Option<&mut Coupling>,
    symmetric: bool,
) -> Result<(), StepError> {
    match coupling {
        Some(c) if !c.matrix.holds() && !c.terms.is_empty() => {
            solve_held(rings, None)?;
            c.solve(rings, symmetric)
        }
        c => solve_held(rings, c),
    }
}

/// `rhs ← K⁻¹ rhs` in every member with the factors held: the island's
/// whole matrix where it holds them, else each member's own (the pair
/// terms then left out; see [`solve_coupled`]).
pub(super) fn solve_held(rings: &mut impl Members, coupling: Option<&mut Coupling>) -> Result<(), StepError> {
    if let Some(coupling) = coupling
        && coupling.matrix.holds()
    {
        return coupling
            .matrix
            .solve_again(rings)
            .map_err(|()| StepError::Singular);
    }
    for j in 0..rings.len() {
        let ws = rings.get(j).2;
        // A member's zero part solves to zero (the bodies' border columns
        // name the few members a body touches).
        if ws.rhs.iter().all(|&b| b == 0.0) {
            continue;
        }
        ws.woodbury
            .solve_again(&mut ws.solver as &mut dyn SparseSolver, &ws.low_rank, &mut ws.rhs)
            .map_err(|_| StepError::Singular)?;
    }
    Ok(())
}
