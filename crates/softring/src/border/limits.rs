//! A body's contacts with what the rods' step does not move (its engine's
//! other bodies, static ground), which its motion over the step may not
//! close: `a · q ≤ b`, each with an impulse λ ≥ 0 that pushes the body
//! back (`+W a λ` in its equation), `λ (b − a · q) = 0`; a contact of two
//! of the step's bodies is one such constraint on both, `a · q + a₂ · q₂
//! ≤ b`, its impulse on each (`+W₂ a₂ λ` on the second). They are
//! unknowns of the step with the bodies' velocities: each Newton (or
//! chord) update solves the linearised complementarity problem over the
//! Schur complement, `δq = δq₀ − Y Δλ`, `Y = Σ⁻¹ W aᵀ`, exactly by
//! Lemke's pivoting (a body held by more contacts than it has degrees of
//! freedom, as a box in a corner, makes its Delassus matrix `D`
//! singular, where projected Gauss–Seidel, kept as the fallback, stalls),
//! and the residual measures `min(λ D, b − a · q)`.

use super::Unknown;
use crate::body::{BodyContact, MAX_BODY_CONTACTS, RigidBody};
use crate::linalg::lcp::Lemke;
use crate::linalg::woodbury::lu_solve;

/// Projected Gauss–Seidel sweeps per update, at most, before Lemke's
/// pivoting.
const FEW_SWEEPS: usize = 8;

/// Projected Gauss–Seidel sweeps, at most, where Lemke's pivoting finds
/// no solution.
const SWEEPS: usize = 64;

/// One contact of a body (or of two) and its impulse.
#[derive(Debug, Clone, Copy)]
pub(super) struct Limit {
    /// The bodies (the first `count`) and their rows `a`.
    sides: [(usize, [f64; 3]); 2],
    count: usize,
    /// The right-hand side, the motion of a side the step does not move
    /// taken in.
    b: f64,
    /// `Σ a · W a`: the bodies' own inverse mass along the contact.
    mobility: f64,
    lambda: f64,
    base: f64,
    delta: f64,
}

/// The contacts of the step's bodies and the buffers of their solve.
#[derive(Debug, Default)]
pub(super) struct Limits {
    pub(super) list: Vec<Limit>,
    /// Per limit, `Y_c = Σ⁻¹ W a_c` over the border's rows.
    y: Vec<f64>,
    /// `D = A Y`, row-major.
    delassus: Vec<f64>,
    gap: Vec<f64>,
    next: Vec<f64>,
    column: Vec<f64>,
    /// Per body, its contacts taken so far (while beginning).
    taken: Vec<usize>,
    /// The complementarity problem's constant term and its solver.
    q: Vec<f64>,
    lemke: Lemke,
}

impl Limits {
    /// The contacts of the bodies with a border column, at most
    /// [`MAX_BODY_CONTACTS`] each, their impulses zero; a side without
    /// a column moves at its present velocity.
    pub(super) fn begin(&mut self, contacts: &[BodyContact], bodies: &[RigidBody], unknowns: &[Unknown]) {
        self.list.clear();
        self.taken.clear();
        self.taken.resize(unknowns.len(), 0);
        for c in contacts {
            let mut l = Limit {
                sides: [(0, [0.0; 3]); 2],
                count: 0,
                b: c.b,
                mobility: 0.0,
                lambda: 0.0,
                base: 0.0,
                delta: 0.0,
            };
            let mut known = true;
            for (body, a) in std::iter::once((c.body, c.a)).chain(c.other) {
                let Some(u) = unknowns.get(body) else {
                    known = false;
                    break;
                };
                if u.column == super::NONE {
                    l.b -= dot(&a, &u.q);
                } else {
                    let w = bodies[body].inverse();
                    l.mobility += (0..3).map(|k| a[k] * a[k] * w[k]).sum::<f64>();
                    l.sides[l.count] = (body, a);
                    l.count += 1;
                }
            }
            let full = l.sides[..l.count]
                .iter()
                .any(|&(body, _)| self.taken[body] >= MAX_BODY_CONTACTS);
            if known && !full && l.count > 0 && l.mobility > 0.0 && l.mobility.is_finite() && l.b.is_finite()
            {
                for &(body, _) in &l.sides[..l.count] {
                    self.taken[body] += 1;
                }
                self.list.push(l);
            }
        }
    }

    /// `Σ a · q − b` of limit `l` at its bodies' iterate.
    fn excess(l: &Limit, unknowns: &[Unknown]) -> f64 {
        l.sides[..l.count]
            .iter()
            .map(|(body, a)| dot(a, &unknowns[*body].q))
            .sum::<f64>()
            - l.b
    }

    /// Adds each impulse to its bodies' residuals, `W a λ`.
    pub(super) fn add_impulses(&self, bodies: &[RigidBody], unknowns: &mut [Unknown]) {
        for l in &self.list {
            for &(body, a) in &l.sides[..l.count] {
                let w = bodies[body].inverse();
                let r = &mut unknowns[body].residual;
                for k in 0..3 {
                    r[k] += w[k] * a[k] * l.lambda;
                }
            }
        }
    }

    /// The complementarity residuals `min(λ D, b − a · q)` as forces
    /// (over `D dt`): the largest and the sum of squares.
    pub(super) fn residual(&self, unknowns: &[Unknown], dt: f64) -> (f64, f64) {
        let (mut max, mut merit): (f64, f64) = (0.0, 0.0);
        for l in &self.list {
            let phi = (l.lambda * l.mobility).min(-Limits::excess(l, unknowns));
            let f = phi / (l.mobility * dt);
            max = max.max(f.abs());
            merit += f * f;
        }
        (max, merit)
    }

    /// `Y` and `D` from the factored Schur complement.
    pub(super) fn factor(
        &mut self,
        schur: &[f64],
        pivots: &[usize],
        columns: usize,
        bodies: &[RigidBody],
        unknowns: &[Unknown],
    ) {
        let n = self.list.len();
        self.y.clear();
        self.y.resize(n * columns, 0.0);
        for (c, l) in self.list.iter().enumerate() {
            self.column.clear();
            self.column.resize(columns, 0.0);
            for &(body, a) in &l.sides[..l.count] {
                let (w, first) = (bodies[body].inverse(), unknowns[body].column);
                for k in 0..3 {
                    self.column[first + k] += w[k] * a[k];
                }
            }
            lu_solve(schur, pivots, columns, &mut self.column);
            self.y[c * columns..(c + 1) * columns].copy_from_slice(&self.column);
        }
        self.delassus.clear();
        self.delassus.resize(n * n, 0.0);
        for (r, l) in self.list.iter().enumerate() {
            for c in 0..n {
                let y = &self.y[c * columns..(c + 1) * columns];
                self.delassus[r * n + c] = Limits::along(l, unknowns, y);
            }
        }
    }

    /// The impulses' update for the bodies' update `dq` without them (in
    /// border order, replaced by the update with them): the linearised
    /// complementarity problem solved.
    pub(super) fn solve(&mut self, dq: &mut [f64], unknowns: &[Unknown]) {
        let n = self.list.len();
        if n == 0 {
            return;
        }
        let columns = dq.len();
        self.gap.clear();
        self.next.clear();
        for l in &self.list {
            let moved = Limits::along(l, unknowns, dq);
            self.gap.push(Limits::excess(l, unknowns) + moved);
            self.next.push(l.lambda);
        }
        // Projected Gauss–Seidel from the present impulses, which in a
        // resting contact converges in a few sweeps; if it does not,
        // exactly by complementary pivoting, `w = D λ' − D λ − gap`, and
        // where that fails, on by Gauss–Seidel.
        if !self.sweep(FEW_SWEEPS) {
            self.q.clear();
            for c in 0..n {
                let row = &self.delassus[c * n..(c + 1) * n];
                let pushed = row.iter().zip(&self.list).map(|(d, l)| d * l.lambda).sum::<f64>();
                self.q.push(-self.gap[c] - pushed);
            }
            if !self.lemke.solve(&self.delassus, &self.q, &mut self.next) {
                for (next, l) in self.next.iter_mut().zip(&self.list) {
                    *next = l.lambda;
                }
                self.sweep(SWEEPS);
            }
        }
        for (c, l) in self.list.iter_mut().enumerate() {
            l.delta = self.next[c] - l.lambda;
            let y = &self.y[c * columns..(c + 1) * columns];
            for (d, yk) in dq.iter_mut().zip(y) {
                *d -= yk * l.delta;
            }
        }
    }

    /// Projected Gauss–Seidel on the linearised problem from the impulses
    /// in `next`, `sweeps` at most: whether it converged.
    fn sweep(&mut self, sweeps: usize) -> bool {
        let n = self.list.len();
        for _ in 0..sweeps {
            let mut change: f64 = 0.0;
            for c in 0..n {
                let d = self.delassus[c * n + c];
                if !(d > 0.0) {
                    continue;
                }
                let row = &self.delassus[c * n..(c + 1) * n];
                let g = self.gap[c]
                    - row
                        .iter()
                        .zip(self.next.iter().zip(&self.list))
                        .map(|(dcd, (next, l))| dcd * (next - l.lambda))
                        .sum::<f64>();
                let value = (self.next[c] + g / d).max(0.0);
                change = change.max((value - self.next[c]).abs() * self.list[c].mobility);
                self.next[c] = value;
            }
            if change <= 1e-12 {
                return true;
            }
        }
        false
    }

    /// `Σ a · v` of limit `l` for `v` over the border's columns.
    fn along(l: &Limit, unknowns: &[Unknown], v: &[f64]) -> f64 {
        let mut sum = 0.0;
        for &(body, a) in &l.sides[..l.count] {
            let first = unknowns[body].column;
            sum += (0..3).map(|k| a[k] * v[first + k]).sum::<f64>();
        }
        sum
    }

    /// Takes the impulses' update.
    pub(super) fn apply(&mut self) {
        for l in &mut self.list {
            l.base = l.lambda;
            l.lambda += l.delta;
        }
    }

    /// The line search's impulses, `base + α δ`.
    pub(super) fn line_point(&mut self, alpha: f64) {
        for l in &mut self.list {
            l.lambda = l.base + alpha * l.delta;
        }
    }

    /// Back to the impulses before the last update.
    pub(super) fn restore(&mut self) {
        for l in &mut self.list {
            l.lambda = l.base;
        }
    }
}

fn dot(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
