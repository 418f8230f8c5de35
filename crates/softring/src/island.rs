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

use crate::error::StepError;
use crate::linalg::woodbury::{lu_in_place, lu_solve};
use crate::math::{Mat2, Vec2};
use crate::newton::{
    Residual, System, Update, apply_update, chord_update, factor_and_solve, force_scale, iterate, line_point,
    residual_norms, set_starts, still_start,
};
use crate::ring_contact::RingContact;
use crate::settings::Environment;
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

/// Reusable buffers of ring–ring contact and the island's coupled solve.
#[derive(Debug, Default)]
pub struct Coupling {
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
    projected: Vec<f64>,
    scratch: Vec<f64>,
}

impl Coupling {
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
    }

    /// The converged iterate's ring–ring contact: its path checked once
    /// more, the gaps at the end per member.
    pub(crate) fn check_end(&mut self, rings: &mut impl Members, dt: f64) -> Result<(), StepError> {
        self.contact.check_end(rings, dt)
    }

    /// `b ← (D + Ũ Uᵀ)⁻¹ b` given `b ← D⁻¹ b` in every member's `rhs`
    /// (the members' factors held), for the terms assembled.
    fn correct(&mut self, rings: &mut impl Members) -> Result<(), StepError> {
        let k = self.terms.len();
        if k == 0 {
            return Ok(());
        }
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
                let (_, _, ws) = rings.get(member);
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
        // C = I + Uᵀ Z and Uᵀ y.
        self.capacitance.clear();
        self.capacitance.resize(k * k, 0.0);
        self.projected.clear();
        self.projected.resize(k, 0.0);
        for r in 0..k {
            let term = self.terms[r];
            for c in 0..k {
                let (first, second, split) = self.z_members[c];
                let z = &self.z[c];
                let mut sum = if r == c { 1.0 } else { 0.0 };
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
                self.capacitance[r * k + c] = sum;
            }
            let mut projected = 0.0;
            for (&(m, node), e) in term.nodes.iter().zip(&term.entries) {
                let (_, _, ws) = rings.get(m);
                projected += e.x * ws.rhs[2 * node] + e.y * ws.rhs[2 * node + 1];
            }
            self.projected[r] = projected;
        }
        self.pivots.resize(k, 0);
        lu_in_place(&mut self.capacitance, &mut self.pivots, k).map_err(|_| StepError::Singular)?;
        lu_solve(&self.capacitance, &self.pivots, k, &mut self.projected);
        if !self.projected.iter().all(|t| t.is_finite()) {
            return Err(StepError::Singular);
        }
        for c in 0..k {
            let t = self.projected[c];
            let (first, second, split) = self.z_members[c];
            let z = &self.z[c];
            let (_, _, ws) = rings.get(first);
            for (b, zi) in ws.rhs.iter_mut().zip(&z[..split]) {
                *b -= t * zi;
            }
            if second != first {
                let (_, _, ws) = rings.get(second);
                for (b, zi) in ws.rhs.iter_mut().zip(&z[split..]) {
                    *b -= t * zi;
                }
            }
        }
        Ok(())
    }

    /// Applies every member's filter to the assembled terms' vectors.
    fn filter_terms(&mut self, rings: &mut impl Members) {
        let identity = Mat2::identity();
        for term in &mut self.terms {
            for (&(m, node), e) in term.nodes.iter().zip(&mut term.entries) {
                let (_, _, ws) = rings.get(m);
                let s = ws.filter[node];
                if s != identity {
                    *e = s * *e;
                }
            }
        }
    }
}

/// The rods of a step as one Newton [`System`]: a lone rod (no coupling)
/// or an island's members coupled by ring–ring contact.
pub(crate) struct Island<'a, R: Members> {
    pub(crate) rings: &'a mut R,
    pub(crate) coupling: Option<&'a mut Coupling>,
    pub(crate) env: &'a Environment,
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
            let (rod, _, _) = self.rings.get(j);
            scale = scale.min(force_scale(rod, self.env));
        }
        scale
    }

    fn start(&mut self, first_round: bool) {
        for j in 0..self.rings.len() {
            let (_, state, ws) = self.rings.get(j);
            set_starts(state, ws, self.dt, first_round);
        }
    }

    fn clear_history(&mut self, capacity: usize) {
        for j in 0..self.rings.len() {
            let (_, _, ws) = self.rings.get(j);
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
        Some(floor)
    }

    fn invalidate_factors(&mut self) {
        for j in 0..self.rings.len() {
            self.rings.get(j).2.factored.valid = false;
        }
    }

    fn swap_iterates(&mut self) {
        for j in 0..self.rings.len() {
            crate::newton::swap_iterates(self.rings.get(j).2);
        }
    }

    fn still_start(&mut self) {
        for j in 0..self.rings.len() {
            let (_, state, ws) = self.rings.get(j);
            still_start(state, ws, self.theta);
        }
    }

    fn residual(&mut self, matrix: Option<(f64, f64)>) -> Result<Residual, StepError> {
        for j in 0..self.rings.len() {
            let (rod, state, ws) = self.rings.get(j);
            iterate(rod, state, ws, self.env, self.dt, self.theta, matrix)?;
        }
        self.couple(true, matrix)?;
        let mut total = Residual {
            max: 0.0,
            merit: 0.0,
            pressure: 0.0,
        };
        for j in 0..self.rings.len() {
            let (rod, _, ws) = self.rings.get(j);
            let r = residual_norms(rod, ws, self.dt)?;
            total.max = total.max.max(r.max);
            total.merit += r.merit;
            if j == 0 {
                total.pressure = r.pressure;
            }
        }
        Ok(total)
    }

    fn newton_update(&mut self, coefficients: (f64, f64, f64), assembled: bool) -> Result<Update, StepError> {
        if !assembled {
            self.couple(false, Some((coefficients.1, coefficients.2)))?;
        }
        let mut floor: f64 = 0.0;
        for j in 0..self.rings.len() {
            let (rod, state, ws) = self.rings.get(j);
            floor = floor.max(factor_and_solve(
                rod,
                state,
                ws,
                self.env,
                coefficients,
                self.dt,
                assembled,
            )?);
        }
        if let Some(coupling) = self.coupling.as_deref_mut() {
            coupling.filter_terms(self.rings);
            coupling.correct(self.rings)?;
        }
        let mut size: f64 = 0.0;
        for j in 0..self.rings.len() {
            let (rod, _, ws) = self.rings.get(j);
            size = size.max(apply_update(rod, ws, self.dt)?);
        }
        Ok(Update { size, floor })
    }

    fn chord_update(&mut self) -> Result<(), StepError> {
        for j in 0..self.rings.len() {
            let (rod, _, ws) = self.rings.get(j);
            chord_update(rod, ws, self.dt)?;
        }
        Ok(())
    }

    fn restore_base(&mut self) {
        for j in 0..self.rings.len() {
            let ws = self.rings.get(j).2;
            ws.dv.copy_from_slice(&ws.dv_base);
        }
    }

    fn line_point(&mut self, alpha: f64) {
        for j in 0..self.rings.len() {
            line_point(self.rings.get(j).2, alpha);
        }
    }
}
