//! Rods in contact stepped together (DESIGN §11): an island's Newton
//! system is every member's own (a block each, factored as a lone rod's
//! is) plus the ring–ring contact barrier's pair terms
//! ([`crate::ring_contact`]), which couple two members and enter by an
//! outer Sherman–Morrison–Woodbury correction over the members' solves:
//! `(D + Ũ Uᵀ)⁻¹ b = y − Z (I + Uᵀ Z)⁻¹ Uᵀ y`, `y = D⁻¹ b`, `Z = D⁻¹ Ũ`,
//! with `D` block-diagonal. Each pair term touches three nodes of two
//! members, so `Uᵀ y` and `Uᵀ Z` cost O(1) per entry.
//!
//! The forces of a pair are equal and opposite and evaluated at the same
//! x_θ for both members, so an island conserves linear momentum to the
//! Newton tolerance.

mod solve;

#[cfg(test)]
pub(crate) use solve::apply_own;
pub(crate) use solve::solve_coupled;

use crate::border::Border;
use crate::error::StepError;
use crate::linalg::capacitance::SparseCapacitance;
use crate::math::Vec2;
use crate::newton::{Residual, System, Update};
use crate::ring_contact::RingContact;
use crate::rod_newton::{
    apply_update, chord_rhs, factor_own, force_scale, forces, iterate, kinematics, line_point,
    project_system, residual_norms, set_starts, still_start,
};
use crate::step::Members;

/// One pair term of the island's Newton matrix, `c u uᵀ` in
/// `A = θ²dt² ∂F/∂x + θdt ∂F/∂v` over three nodes: `(member, node)` and
/// the vector's entries there.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct CrossTerm {
    pub(crate) coeff: f64,
    pub(crate) nodes: [(usize, usize); 3],
    pub(crate) entries: [Vec2; 3],
}

/// How an island's coupled linear system is solved (DESIGN §11): each
/// member's own factors, and the pair terms by an outer Woodbury
/// correction or by conjugate gradients preconditioned with the members'
/// factors. Every choice solves the same system; they differ in speed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Hash)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum IslandSolver {
    /// Woodbury with a dense capacitance up to [`DIRECT_TERMS`] pair
    /// terms; beyond, the island's direct solve ([`IslandSolver::Direct`]),
    /// and Woodbury with a sparse capacitance if that cannot factor.
    #[default]
    Auto,
    /// Woodbury, its capacitance (one row per pair term) dense.
    Dense,
    /// Woodbury, its capacitance sparse (faer's sparse LU): two terms
    /// couple only through a member both touch.
    Sparse,
    /// Conjugate gradients at any size; where they do not converge (or
    /// the matrix is not symmetric), Woodbury, its capacitance dense up to
    /// [`DIRECT_TERMS`] terms and sparse beyond.
    ConjugateGradients,
    /// The whole island's matrix (members' bands, their low-rank terms as
    /// extra unknowns, the pair terms) in one sparse LDLᵀ or LU, see
    /// `island_matrix`; its factors serve the island's chord iterations.
    /// Woodbury (sparse capacitance) if it cannot factor. The fastest for
    /// large islands at a game's steps (docs/PERFORMANCE.md).
    Direct,
}

/// Reusable buffers of ring–ring contact and the island's coupled solve.
#[derive(Debug, Default)]
pub struct Coupling {
    /// How the coupled system is solved.
    pub solver: IslandSolver,
    /// Pair candidates, their paths and forces.
    pub(crate) contact: RingContact,
    /// The pair terms of the matrix at the last assembly, filtered by S.
    pub(crate) terms: Vec<CrossTerm>,
    /// Per term, `Z_c = D⁻¹ Ũ_c` over the members it touches (both
    /// member segments back to back: the first member's, then the
    /// second's if it differs).
    z: Vec<Vec<f64>>,
    /// Per term, the members its `z` covers and where the second begins.
    z_members: Vec<(usize, usize, usize)>,
    capacitance: Vec<f64>,
    pivots: Vec<usize>,
    /// Whether `z` and the capacitance's factors (sparse or not) serve the
    /// terms as filtered and the members' factors held.
    prepared: Option<bool>,
    /// For a sparse capacitance: per member, the terms touching it, and
    /// the capacitance.
    member_terms: Vec<Vec<usize>>,
    sparse: SparseCapacitance,
    /// The whole island's matrix, for [`IslandSolver::Direct`] (and
    /// `Auto` beyond [`DIRECT_TERMS`] terms).
    matrix: crate::island_matrix::IslandMatrix,
    projected: Vec<f64>,
    scratch: Vec<f64>,
    /// Per member, the conjugate gradients' vectors: iterate, residual,
    /// preconditioned residual, direction and its image.
    cg: [Vec<Vec<f64>>; 5],
}

impl Coupling {
    /// The island's whole matrix, if it holds the factors of the members'
    /// current matrix.
    pub(crate) fn held_matrix(&mut self) -> Option<&mut crate::island_matrix::IslandMatrix> {
        self.matrix.holds().then_some(&mut self.matrix)
    }

    /// Empty buffers.
    pub fn new() -> Coupling {
        Coupling::default()
    }

    /// The smallest gap to another member and how many members are within
    /// reach of member `j`, at the end of the last step checked.
    pub(crate) fn member_contacts(&self, j: usize) -> (f64, usize) {
        self.contact.member_contacts(j)
    }

    /// The step's start: frames and per-member contact parameters.
    pub(crate) fn begin(&mut self, rings: &mut impl Members) {
        self.contact.begin(rings);
        self.terms.clear();
        self.prepared = None;
        self.matrix.release();
    }

    /// The converged iterate's ring–ring contact: its path checked once
    /// more, the gaps at the end per member.
    pub(crate) fn check_end(&mut self, rings: &mut impl Members, dt: f64) -> Result<(), StepError> {
        self.contact.check_end(rings, dt)
    }
}

/// Up to this many pair terms [`IslandSolver::Auto`] solves the island's
/// system by Woodbury (a dense capacitance of this size); beyond, by the
/// island's whole matrix in one sparse factorisation (as
/// [`IslandSolver::Direct`] does).
pub const DIRECT_TERMS: usize = 160;

/// The rods of a step as one Newton [`System`]: a lone rod (no coupling)
/// or an island's members coupled by ring–ring contact.
pub(crate) struct Island<'a, R: Members> {
    pub(crate) rings: &'a mut R,
    pub(crate) coupling: Option<&'a mut Coupling>,
    /// The rigid bodies whose velocities are unknowns of the step, if any.
    pub(crate) border: Option<&'a mut Border>,
    pub(crate) theta: f64,
    pub(crate) dt: f64,
}

impl<R: Members> Island<'_, R> {
    /// Adds the ring–ring forces at the members' x_θ (with `forces`) and,
    /// with `matrix = Some((sx, sv))`, records the pair terms of
    /// `sx ∂F/∂x + sv ∂F/∂v`.
    fn couple(&mut self, forces: bool, matrix: Option<(f64, f64)>) -> Result<(), StepError> {
        if let Some(coupling) = self.coupling.as_deref_mut() {
            if matrix.is_some() {
                coupling.terms.clear();
                coupling.prepared = None;
            }
            let terms = matrix.map(|(sx, sv)| (&mut coupling.terms, sx, sv));
            coupling.contact.accumulate(self.rings, self.dt, forces, terms)?;
        }
        Ok(())
    }
}

impl<R: Members> System for Island<'_, R> {
    fn theta_dt(&self) -> (f64, f64) {
        (self.theta, self.dt)
    }

    fn force_scale(&mut self) -> f64 {
        let mut scale = f64::INFINITY;
        for j in 0..self.rings.len() {
            let (rod, _, _, env) = self.rings.get(j);
            scale = scale.min(force_scale(rod, env));
        }
        scale
    }

    fn start(&mut self, first_round: bool) {
        for j in 0..self.rings.len() {
            let (_, state, ws, _) = self.rings.get(j);
            set_starts(state, ws, self.dt, first_round);
        }
    }

    fn clear_history(&mut self, capacity: usize) {
        for j in 0..self.rings.len() {
            let (_, _, ws, _) = self.rings.get(j);
            ws.residuals.clear();
            if ws.residuals.capacity() < capacity {
                ws.residuals.reserve(capacity);
            }
        }
    }

    fn record(&mut self, residual: f64) {
        for j in 0..self.rings.len() {
            self.rings.get(j).2.residuals.push(residual);
        }
    }

    fn reusable_factors(&mut self, sx: f64, sv: f64) -> Option<f64> {
        let mut floor: f64 = 0.0;
        for j in 0..self.rings.len() {
            let ws = self.rings.get(j).2;
            let f = &ws.factored;
            if !f.matches(sx, sv, &ws.filter) {
                return None;
            }
            floor = floor.max(f.floor);
        }
        if self.border.as_deref().is_some_and(|b| !b.factors_held()) {
            return None;
        }
        Some(floor)
    }

    fn invalidate_factors(&mut self) {
        for j in 0..self.rings.len() {
            self.rings.get(j).2.factored.valid = false;
        }
        if let Some(coupling) = self.coupling.as_deref_mut() {
            coupling.matrix.release();
            coupling.prepared = None;
        }
        if let Some(border) = self.border.as_deref_mut() {
            border.invalidate();
        }
    }

    fn swap_iterates(&mut self) {
        for j in 0..self.rings.len() {
            crate::rod_newton::swap_iterates(self.rings.get(j).2);
        }
        if let Some(border) = self.border.as_deref_mut() {
            border.swap();
        }
    }

    fn still_start(&mut self) {
        for j in 0..self.rings.len() {
            let (_, state, ws, _) = self.rings.get(j);
            still_start(state, ws, self.theta);
        }
    }

    fn residual(&mut self, matrix: Option<(f64, f64)>) -> Result<Residual, StepError> {
        // The members' paths against each other first: an iterate refused
        // there (the line search's usual cut in a pile) costs no forces.
        for j in 0..self.rings.len() {
            let (_, state, ws, _) = self.rings.get(j);
            kinematics(state, ws, self.dt, self.theta);
        }
        if let Some(coupling) = self.coupling.as_deref_mut() {
            coupling.contact.check(self.rings, self.dt)?;
        }
        for j in 0..self.rings.len() {
            let (rod, state, ws, env) = self.rings.get(j);
            forces(rod, state, ws, env, self.dt, self.theta, matrix)?;
        }
        self.couple(true, matrix)?;
        let mut total = Residual {
            max: 0.0,
            merit: 0.0,
            pressure: 0.0,
        };
        for j in 0..self.rings.len() {
            let (rod, _, ws, _) = self.rings.get(j);
            let r = residual_norms(rod, ws, self.dt)?;
            total.max = total.max.max(r.max);
            total.merit += r.merit;
            if j == 0 {
                total.pressure = r.pressure;
            }
        }
        if let Some(border) = self.border.as_deref_mut() {
            let (max, merit) = border.residual(self.rings);
            total.max = total.max.max(max);
            total.merit += merit;
        }
        Ok(total)
    }

    fn newton_update(&mut self, coefficients: (f64, f64, f64), assembled: bool) -> Result<Update, StepError> {
        if !assembled {
            self.couple(false, Some((coefficients.1, coefficients.2)))?;
        }
        // With bodies, the force Jacobian around their contact nodes is
        // taken before the filter applies to it.
        let mut assembled = assembled;
        if let Some(border) = self.border.as_deref_mut()
            && !border.is_idle()
        {
            if !assembled {
                let (_, sx, sv) = coefficients;
                for j in 0..self.rings.len() {
                    let (rod, state, ws, env) = self.rings.get(j);
                    iterate(rod, state, ws, env, self.dt, self.theta, Some((sx, sv)))?;
                }
                assembled = true;
            }
            border.capture(self.rings);
            border.capture_pairs(self.coupling.as_deref().map_or(&[], |c| &c.terms[..]));
        }
        let mut floor: f64 = 0.0;
        for j in 0..self.rings.len() {
            let (rod, state, ws, env) = self.rings.get(j);
            floor = floor.max(project_system(
                rod,
                state,
                ws,
                env,
                coefficients,
                self.dt,
                assembled,
            )?);
        }
        // The island's whole matrix where it applies (the members' own
        // factors are then not needed); else, or if it cannot factor, the
        // members' own factors, coupled by the pair terms as
        // `IslandSolver` says.
        let symmetric = self.theta != 0.5;
        let direct = self.coupling.as_deref_mut().is_some_and(|coupling| {
            coupling.filter_terms(self.rings);
            coupling.solve_direct(self.rings, symmetric)
        });
        if !direct {
            for j in 0..self.rings.len() {
                factor_own(self.rings.get(j).2, coefficients)?;
            }
            if let Some(coupling) = self.coupling.as_deref_mut() {
                coupling.solve(self.rings, symmetric)?;
            }
        }
        if let Some(border) = self.border.as_deref_mut() {
            // Z = K_yy⁻¹ K_yq with the pair terms in K_yy, as the rods'
            // update was solved.
            border.newton(self.rings, self.coupling.as_deref_mut(), symmetric)?;
        }
        let mut size: f64 = 0.0;
        for j in 0..self.rings.len() {
            let (rod, _, ws, _) = self.rings.get(j);
            size = size.max(apply_update(rod, ws, self.dt)?);
        }
        if let Some(border) = self.border.as_deref_mut() {
            border.apply(self.rings);
        }
        Ok(Update { size, floor })
    }

    fn chord_update(&mut self) -> Result<(), StepError> {
        // The held factors of the coupled matrix: the island's own (the
        // direct solve), or the members' with Woodbury's held correction.
        for j in 0..self.rings.len() {
            let (rod, _, ws, _) = self.rings.get(j);
            chord_rhs(rod, ws);
        }
        let symmetric = self.theta != 0.5;
        solve_coupled(self.rings, self.coupling.as_deref_mut(), symmetric)?;
        if let Some(border) = self.border.as_deref_mut() {
            border.chord(self.rings);
        }
        for j in 0..self.rings.len() {
            let (rod, _, ws, _) = self.rings.get(j);
            apply_update(rod, ws, self.dt)?;
        }
        if let Some(border) = self.border.as_deref_mut() {
            border.apply(self.rings);
        }
        Ok(())
    }

    fn restore_base(&mut self) {
        for j in 0..self.rings.len() {
            let ws = self.rings.get(j).2;
            ws.dv.copy_from_slice(&ws.dv_base);
        }
        if let Some(border) = self.border.as_deref_mut() {
            border.restore(self.rings);
        }
    }

    fn line_point(&mut self, alpha: f64) {
        for j in 0..self.rings.len() {
            line_point(self.rings.get(j).2, alpha);
        }
        if let Some(border) = self.border.as_deref_mut() {
            border.line_point(self.rings, alpha);
        }
    }
}
