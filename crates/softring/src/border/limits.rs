//! A body's contacts with what the rods' step does not move (its engine's
//! other bodies, static ground), which its motion over the step may not
//! close: `a · q ≤ b`, each with an impulse λ ≥ 0 that pushes the body
//! back (`+W a λ` in its equation), `λ (b − a · q) = 0`. They are
//! unknowns of the step with the bodies' velocities: each Newton (or
//! chord) update solves the linearised complementarity problem over the
//! Schur complement by projected Gauss–Seidel, `δq = δq₀ − Y Δλ`,
//! `Y = Σ⁻¹ W aᵀ`, and the residual measures `min(λ D, b − a · q)`.

use super::Unknown;
use crate::body::{BodyContact, MAX_BODY_CONTACTS, RigidBody};
use crate::linalg::woodbury::lu_solve;

/// Projected Gauss–Seidel sweeps per update, at most.
const SWEEPS: usize = 64;

/// One contact of a body and its impulse.
#[derive(Debug, Clone, Copy)]
pub(super) struct Limit {
    pub(super) body: usize,
    contact: BodyContact,
    /// `a · W a`: the body's own inverse mass along the contact.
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
}

impl Limits {
    /// The contacts of the bodies with a border column, at most
    /// [`MAX_BODY_CONTACTS`] each, their impulses zero.
    pub(super) fn begin(&mut self, contacts: &[BodyContact], bodies: &[RigidBody], unknowns: &[Unknown]) {
        self.list.clear();
        self.taken.clear();
        self.taken.resize(unknowns.len(), 0);
        for c in contacts {
            let Some(u) = unknowns.get(c.body) else {
                continue;
            };
            if u.column == super::NONE || self.taken[c.body] >= MAX_BODY_CONTACTS {
                continue;
            }
            let w = bodies[c.body].inverse();
            let mobility: f64 = (0..3).map(|k| c.a[k] * c.a[k] * w[k]).sum();
            if mobility > 0.0 && mobility.is_finite() {
                self.taken[c.body] += 1;
                self.list.push(Limit {
                    body: c.body,
                    contact: *c,
                    mobility,
                    lambda: 0.0,
                    base: 0.0,
                    delta: 0.0,
                });
            }
        }
    }

    /// `a · q − b` of limit `l` at its body's iterate.
    fn excess(l: &Limit, unknowns: &[Unknown]) -> f64 {
        let q = unknowns[l.body].q;
        (0..3).map(|k| l.contact.a[k] * q[k]).sum::<f64>() - l.contact.b
    }

    /// Adds each impulse to its body's residual, `W a λ`.
    pub(super) fn add_impulses(&self, bodies: &[RigidBody], unknowns: &mut [Unknown]) {
        for l in &self.list {
            let w = bodies[l.body].inverse();
            let r = &mut unknowns[l.body].residual;
            for k in 0..3 {
                r[k] += w[k] * l.contact.a[k] * l.lambda;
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
            let (w, first) = (bodies[l.body].inverse(), unknowns[l.body].column);
            self.column.clear();
            self.column.resize(columns, 0.0);
            for k in 0..3 {
                self.column[first + k] = w[k] * l.contact.a[k];
            }
            lu_solve(schur, pivots, columns, &mut self.column);
            self.y[c * columns..(c + 1) * columns].copy_from_slice(&self.column);
        }
        self.delassus.clear();
        self.delassus.resize(n * n, 0.0);
        for (r, l) in self.list.iter().enumerate() {
            let first = unknowns[l.body].column;
            for c in 0..n {
                let y = &self.y[c * columns + first..c * columns + first + 3];
                self.delassus[r * n + c] = (0..3).map(|k| l.contact.a[k] * y[k]).sum();
            }
        }
    }

    /// The impulses' update for the bodies' update `dq` without them (in
    /// border order, replaced by the update with them): projected
    /// Gauss–Seidel on the linearised complementarity problem.
    pub(super) fn solve(&mut self, dq: &mut [f64], unknowns: &[Unknown]) {
        let n = self.list.len();
        if n == 0 {
            return;
        }
        let columns = dq.len();
        self.gap.clear();
        self.next.clear();
        for l in &self.list {
            let first = unknowns[l.body].column;
            let moved: f64 = (0..3).map(|k| l.contact.a[k] * dq[first + k]).sum();
            self.gap.push(Limits::excess(l, unknowns) + moved);
            self.next.push(l.lambda);
        }
        for _ in 0..SWEEPS {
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
                break;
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
