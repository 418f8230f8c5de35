//! The rigid bodies' unknowns in a step's Newton system (DESIGN §12; the
//! algebra is docs/COUPLING.md). A node in contact with a body's surface
//! has its constrained velocity components prescribed by the body's end
//! velocities `q = (V, Ω)`: `(I − S) Δv = (I − S)(G q + c)`,
//! `G = [I | perp(x − c_b)]` (x the node at the step's start, c_b the
//! body's centre of mass); the body's own equation over the step is
//!
//! `r_b = (1 + c dt) q − q₀ − dt a + W Σ Gᵀ h = 0`,
//!
//! `h = (I − S)(m Δv − dt F) + dt f` the surface's whole impulse on the
//! node (reaction and friction; the body gets −h), W its inverse mass
//! and inertia, c its damping rates, a its acceleration. The
//! Newton matrix gains a border of three columns per body, which is
//! eliminated by its Schur complement with the rods' own solve:
//! `Z = K_yy⁻¹ K_yq`, `(K_qq − K_qy Z) δq = −r_b − K_qy w`,
//! `δy = w − Z δq`, `w` the rods' Newton update without the bodies.
//! The border's blocks are the rods' force Jacobian at the contact nodes
//! (band and low-rank parts), the kinetic friction's derivative on the
//! slip past the body, and the ring–ring pair terms that name a contact
//! node. The bodies' contacts with what the step does not move are in
//! `limits`, the blocks in `blocks` and `pairs`.

mod blocks;
mod limits;
mod pairs;

use blocks::Blocks;

use crate::body::{BodyContact, RigidBody};
use crate::collider::Surface;
use crate::error::StepError;
use crate::island::{Coupling, solve_coupled};
use crate::linalg::woodbury::{lu_in_place, lu_solve};
use crate::math::{Mat2, Vec2, perp};
use crate::step::Members;

/// None: an empty slot of a captured band row, a body without a column.
const NONE: usize = usize::MAX;

/// A node in contact with a body's surface in this round.
#[derive(Debug, Clone, Copy)]
struct Link {
    member: usize,
    node: usize,
    body: usize,
    /// The node's offset from the body's centre of mass at the step's
    /// start, m: the impulse's lever. (The node, not the contact point a
    /// skin's depth away: with backward Euler moving both by the end
    /// velocities, the angular impulse about any point is then equal and
    /// opposite, so the bodies' and rods' angular momentum is exchanged
    /// exactly.)
    lever: Vec2,
    /// `I − S`: the components the body prescribes.
    prescribed: Mat2,
    /// The node's z and the surface's velocity at the contact with the
    /// body at the velocities `Unknown::at`.
    z0: Vec2,
    u0: Vec2,
}

impl Link {
    /// `G e_d`: the velocity at the contact of unit body velocity `d`.
    fn g(&self, d: usize) -> Vec2 {
        match d {
            0 => Vec2::x(),
            1 => Vec2::y(),
            _ => perp(self.lever),
        }
    }

    /// `G q`.
    fn g_times(&self, q: [f64; 3]) -> Vec2 {
        Vec2::new(q[0], q[1]) + q[2] * perp(self.lever)
    }
}

/// One body's unknowns.
#[derive(Debug, Clone, Copy, Default)]
struct Unknown {
    /// The iterate, the line search's base and the last update.
    q: [f64; 3],
    base: [f64; 3],
    delta: [f64; 3],
    /// The velocities the round's links were prescribed at.
    at: [f64; 3],
    /// The body's residual at the iterate (and at the spare iterate).
    residual: [f64; 3],
    spare: [f64; 3],
    /// Its first column in the border, or [`NONE`] without links.
    column: usize,
}

/// The captured force Jacobian around one link's node, before the
/// filter is applied: its band row `A_{c, j}` and column `A_{j, c}`
/// (node j, block), and per low-rank term `(c_k u_k[c], u_k[c])`.
/// The bodies of a step and their part of its Newton system. Its buffers
/// are reused from step to step.
#[derive(Debug, Default)]
pub struct Border {
    bodies: Vec<RigidBody>,
    unknowns: Vec<Unknown>,
    links: Vec<Link>,
    /// The bodies whose velocities are unknowns, in column order.
    active: Vec<usize>,
    /// Their contacts outside the step.
    limits: limits::Limits,
    blocks: Vec<Blocks>,
    /// The ring–ring pair terms at the contact nodes and their rows'
    /// share per link.
    pairs: pairs::Pairs,
    pair_rows: Vec<Vec2>,
    /// `K_qq`'s blocks between links, gathered before they are added.
    link_blocks: Vec<(usize, usize, Mat2)>,
    /// Per border column, per member: `Z = K_yy⁻¹ K_yq`.
    z: Vec<Vec<Vec<f64>>>,
    /// Per member: the rods' update `w`.
    w: Vec<Vec<f64>>,
    /// Every border column's right-hand side and solution over the
    /// island's whole matrix, column-major.
    batch: Vec<f64>,
    /// Every link's captured low-rank parts, `(c_k u_k[c], u_k[c])` per
    /// term of its member, each link's from its `Blocks::low_start` (all
    /// the member's terms: gas, damping and every self-contact pair).
    low: Vec<(Vec2, Vec2)>,
    /// Per member, per low-rank term: `(S u_k)ᵀ v` of the vector at hand,
    /// each member's from `dot_start`.
    dots: Vec<f64>,
    dot_start: Vec<usize>,
    /// The Schur complement's LU factors and pivots.
    schur: Vec<f64>,
    pivots: Vec<usize>,
    /// `K_qy v` (then the update δq), per border row.
    product: Vec<f64>,
    factored: bool,
    theta: f64,
    dt: f64,
}

impl Border {
    /// Empty buffers.
    pub fn new() -> Border {
        Border::default()
    }

    /// A step of `dt` at θ begins with `bodies`, the ones named in
    /// `linked` its unknowns (their velocities start at their present
    /// ones), under their `contacts`.
    pub(crate) fn begin(
        &mut self,
        bodies: &[RigidBody],
        contacts: &[BodyContact],
        linked: &[usize],
        theta: f64,
        dt: f64,
    ) -> Result<(), StepError> {
        self.bodies.clear();
        self.bodies.extend_from_slice(bodies);
        self.unknowns.clear();
        self.unknowns.extend(bodies.iter().map(|b| {
            // Its motion continued: at rest (a body carried), exact.
            let q = [b.velocity.x, b.velocity.y, b.angular_velocity];
            Unknown {
                q,
                base: q,
                at: q,
                column: NONE,
                ..Unknown::default()
            }
        }));
        self.active.clear();
        for &b in linked {
            let Some(u) = self.unknowns.get_mut(b) else {
                return Err(StepError::UnknownBody { body: b });
            };
            if u.column == NONE {
                u.column = 3 * self.active.len();
                self.active.push(b);
            }
        }
        self.limits.begin(contacts, &self.bodies, &self.unknowns);
        self.links.clear();
        self.factored = false;
        (self.theta, self.dt) = (theta, dt);
        Ok(())
    }

    /// The velocities (vx, vy, ω) of body `b` at the end of the solved step.
    pub(crate) fn velocity(&self, b: usize) -> [f64; 3] {
        self.unknowns[b].q
    }

    /// Whether no node touches a body in this round.
    pub(crate) fn is_idle(&self) -> bool {
        self.links.is_empty()
    }

    /// Whether the held border factors serve a chord iteration (none are
    /// needed without bodies).
    pub(crate) fn factors_held(&self) -> bool {
        self.active.is_empty() || self.factored
    }

    /// Marks the held border factors stale.
    pub(crate) fn invalidate(&mut self) {
        self.factored = false;
    }

    /// The body a trial contact's surface belongs to, if any.
    fn body_of(surfaces: &[Surface], contact: crate::collider::Contact) -> Option<usize> {
        contact
            .surface()
            .and_then(|k| surfaces.get(k)?.body)
            .map(|l| l.body)
    }

    /// Before a round's filters: every node touching a body's surface sees
    /// the surface move at the body's present iterate.
    pub(crate) fn set_touches(
        &self,
        state: &crate::state::RodState,
        ws: &mut crate::workspace::Workspace,
        surfaces: &[Surface],
    ) {
        let nodes = ws.touches.iter_mut().zip(&ws.trial).zip(&state.positions);
        for ((touch, &trial), &x) in nodes {
            if let Some(b) = Border::body_of(surfaces, trial)
                && let Some(body) = self.bodies.get(b)
            {
                let q = self.unknowns[b].q;
                let lever = x - body.center;
                touch.velocity = Vec2::new(q[0], q[1]) + q[2] * perp(lever);
            }
        }
    }

    /// Into `ws.inertia`, per node of a rod of `masses`: its own mass plus
    /// that of every body the rod touches in this round. A heavy body
    /// pressing a ring drives it through the rod's stiffness, so a node
    /// at a fold closes on the ring's other layer with the body's
    /// momentum behind it, not its own: the self-contact barrier must be
    /// stiff enough to absorb that, or it stops the body only at a
    /// vanishing gap where no step can move. A body locked on both axes
    /// adds nothing, as a kinematic collider would.
    pub(crate) fn set_inertia(
        &self,
        masses: &[f64],
        ws: &mut crate::workspace::Workspace,
        surfaces: &[Surface],
    ) {
        let mut pressing = 0.0;
        for (i, &trial) in ws.trial.iter().enumerate() {
            let Some(b) = Border::body_of(surfaces, trial) else {
                continue;
            };
            // Each body once, at its first node.
            let first = !ws.trial[..i]
                .iter()
                .any(|&t| Border::body_of(surfaces, t) == Some(b));
            if let Some(body) = self.bodies.get(b)
                && first
            {
                let w = body.inverse_mass.x.max(body.inverse_mass.y);
                if w > 0.0 {
                    pressing += 1.0 / w;
                }
            }
        }
        ws.inertia.clear();
        if pressing > 0.0 {
            ws.inertia.extend(masses.iter().map(|m| m + pressing));
        }
    }

    /// After a round's filters: the links of every member's nodes that
    /// touch a body, prescribed at the bodies' present iterate.
    pub(crate) fn gather(&mut self, rings: &mut impl Members) -> Result<(), StepError> {
        self.links.clear();
        self.factored = false;
        for u in &mut self.unknowns {
            u.at = u.q;
        }
        for j in 0..rings.len() {
            let (_, state, ws, env) = rings.get(j);
            for (i, &trial) in ws.trial.iter().enumerate() {
                let Some(b) = Border::body_of(&env.surfaces, trial) else {
                    continue;
                };
                // The world links every body its rods' surfaces name.
                if self.unknowns.get(b).is_none_or(|u| u.column == NONE) {
                    return Err(StepError::UnknownBody { body: b });
                }
                self.links.push(Link {
                    member: j,
                    node: i,
                    body: b,
                    lever: state.positions[i] - self.bodies[b].center,
                    prescribed: Mat2::identity() - ws.filter[i],
                    z0: ws.z[i],
                    u0: ws.touches[i].velocity,
                });
            }
        }
        Ok(())
    }

    /// Every link's z and surface velocity at the bodies' iterate.
    fn sync(&self, rings: &mut impl Members) {
        for l in &self.links {
            let u = &self.unknowns[l.body];
            let dq = [u.q[0] - u.at[0], u.q[1] - u.at[1], u.q[2] - u.at[2]];
            let moved = l.g_times(dq);
            let ws = rings.get(l.member).2;
            ws.z[l.node] = l.z0 + l.prescribed * moved;
            ws.touches[l.node].velocity = l.u0 + moved;
        }
    }

    /// The bodies' residuals at the iterate whose forces the members'
    /// workspaces hold: the largest force-scaled component and the sum of
    /// their squares (the merit's share), N and N².
    pub(crate) fn residual(&mut self, rings: &mut impl Members) -> (f64, f64) {
        let dt = self.dt;
        for &b in &self.active {
            let body = &self.bodies[b];
            let (d, u) = (body.damping_factor(dt), &mut self.unknowns[b]);
            let q0 = [body.velocity.x, body.velocity.y, body.angular_velocity];
            let a = [body.acceleration.x, body.acceleration.y, 0.0];
            for k in 0..3 {
                u.residual[k] = d[k] * u.q[k] - q0[k] - dt * a[k];
            }
        }
        for l in &self.links {
            let (rod, _, ws, _) = rings.get(l.member);
            let (i, m) = (l.node, rod.masses()[l.node]);
            let h = l.prescribed * (m * ws.dv[i] - dt * ws.forces[i]) + dt * ws.friction[i];
            let w = self.bodies[l.body].inverse();
            let r = &mut self.unknowns[l.body].residual;
            for (k, rk) in r.iter_mut().enumerate() {
                *rk += w[k] * l.g(k).dot(&h);
            }
        }
        self.limits.add_impulses(&self.bodies, &mut self.unknowns);
        let (mut max, mut merit) = self.limits.residual(&self.unknowns, dt);
        for &b in &self.active {
            let scale = self.force_scales(b);
            for (r, s) in self.unknowns[b].residual.iter().zip(scale) {
                let f = r * s;
                max = max.max(f.abs());
                merit += f * f;
            }
        }
        (max, merit)
    }

    /// Per unknown of body `b`, the factor that makes its residual a
    /// force: `1/(W dt)` (the rotation's over the body's size); zero on a
    /// locked axis, whose residual stays zero.
    fn force_scales(&self, b: usize) -> [f64; 3] {
        let body = &self.bodies[b];
        let (w, size) = (body.inverse(), body.size());
        let mut s = [0.0; 3];
        for k in 0..3 {
            if w[k] > 0.0 {
                s[k] = 1.0 / (w[k] * self.dt);
            }
        }
        s[2] /= size;
        s
    }

    /// Swaps the bodies' residual with the spare iterate's (see
    /// `System::swap_iterates`; the bodies' velocities are the same at
    /// both starts).
    pub(crate) fn swap(&mut self) {
        for u in &mut self.unknowns {
            std::mem::swap(&mut u.residual, &mut u.spare);
        }
    }

    /// The Newton update with the bodies: on entry the members' `rhs` hold
    /// the rods' update `w` (their matrices' solve of `−M S r`, with the
    /// island's `coupling` if any, its matrix `symmetric` or not, as
    /// [`solve_coupled`] solves it again for `Z`: every column in one
    /// solve where the island's whole matrix holds its factors); on exit
    /// `rhs` holds the rods' part of the update and the bodies' part is
    /// held for [`Border::apply`]. The Schur complement is factored and
    /// kept with `Z` for chord iterations.
    pub(crate) fn newton<R: Members>(
        &mut self,
        rings: &mut R,
        mut coupling: Option<&mut Coupling>,
        symmetric: bool,
    ) -> Result<(), StepError> {
        if self.active.is_empty() {
            return Ok(());
        }
        let count = rings.len();
        let columns = 3 * self.active.len();
        self.w.resize_with(count.max(self.w.len()), Vec::new);
        for j in 0..count {
            let ws = rings.get(j).2;
            self.w[j].clear();
            self.w[j].extend_from_slice(&ws.rhs);
        }
        while self.z.len() < columns {
            self.z.push(Vec::new());
        }
        // Z, a column at a time, and K_qy Z into the Schur complement
        // (row-major; rows and columns in border order).
        self.schur.clear();
        self.schur.resize(columns * columns, 0.0);
        if let Some(matrix) = coupling.as_deref_mut().and_then(Coupling::held_matrix) {
            // Every column's right-hand side, one solve, then each column.
            let size = matrix.size();
            let mut batch = std::mem::take(&mut self.batch);
            batch.clear();
            batch.resize(size * columns, 0.0);
            for (col, b) in batch.chunks_exact_mut(size).enumerate() {
                self.load_column(rings, col);
                matrix.gather(rings, b);
            }
            let solved = matrix.solve_many(&mut batch, columns);
            if solved.is_ok() {
                for (col, x) in batch.chunks_exact(size).enumerate() {
                    matrix.scatter_from(rings, x);
                    self.take_column(rings, col);
                }
            }
            self.batch = batch;
            solved.map_err(|()| StepError::Singular)?;
        } else {
            for col in 0..columns {
                // A body no node touches has no column in the rods' rows.
                let touched = self.links.iter().any(|l| l.body == self.active[col / 3]);
                self.load_column(rings, col);
                if touched {
                    solve_coupled(rings, coupling.as_deref_mut(), symmetric)?;
                }
                self.take_column(rings, col);
            }
        }
        self.add_kqq(rings);
        self.pivots.resize(columns, 0);
        lu_in_place(&mut self.schur, &mut self.pivots, columns).map_err(|_| StepError::Singular)?;
        self.limits
            .factor(&self.schur, &self.pivots, columns, &self.bodies, &self.unknowns);
        self.factored = true;
        for j in 0..count {
            let ws = rings.get(j).2;
            ws.rhs.copy_from_slice(&self.w[j]);
        }
        self.eliminate(rings);
        Ok(())
    }

    /// Border column `col` solved in the members' `rhs`: `−K_qy Z` into
    /// the Schur complement's column, and `Z`'s column kept.
    fn take_column(&mut self, rings: &mut impl Members, col: usize) {
        let (columns, count) = (3 * self.active.len(), rings.len());
        self.apply_rows(rings);
        for row in 0..columns {
            self.schur[row * columns + col] = -self.product[row];
        }
        let z = &mut self.z[col];
        z.resize_with(count.max(z.len()), Vec::new);
        for (j, zj) in z.iter_mut().enumerate().take(count) {
            let ws = rings.get(j).2;
            zj.clear();
            zj.extend_from_slice(&ws.rhs);
        }
    }

    /// A chord update with the bodies: `rhs` holds the rods' update `w`
    /// made with the held factors; the held Schur complement and `Z` give
    /// the bodies' part, as in [`Border::newton`].
    pub(crate) fn chord(&mut self, rings: &mut impl Members) {
        if !self.active.is_empty() {
            self.eliminate(rings);
        }
    }

    /// `δq = Σ⁻¹ (−r_b − K_qy w)`, `rhs ← w − Z δq`, with w in `rhs`.
    fn eliminate(&mut self, rings: &mut impl Members) {
        let columns = 3 * self.active.len();
        self.apply_rows(rings);
        for (row, p) in self.product.iter_mut().enumerate() {
            let u = &self.unknowns[self.active[row / 3]];
            *p = -u.residual[row % 3] - *p;
        }
        lu_solve(&self.schur, &self.pivots, columns, &mut self.product);
        self.limits.solve(&mut self.product, &self.unknowns);
        for (slot, &b) in self.active.iter().enumerate() {
            let u = &mut self.unknowns[b];
            u.delta.copy_from_slice(&self.product[3 * slot..3 * slot + 3]);
        }
        for j in 0..rings.len() {
            let ws = rings.get(j).2;
            for (col, &dq) in self.product.iter().enumerate() {
                for (r, z) in ws.rhs.iter_mut().zip(&self.z[col][j]) {
                    *r -= z * dq;
                }
            }
        }
    }

    /// Takes the bodies' part of the update: the constrained components of
    /// every link's node move with the bodies (into `dv` and `delta`, after
    /// [`apply_update`](crate::rod_newton::apply_update) took the rods'),
    /// the bodies' velocities by δq.
    pub(crate) fn apply(&mut self, rings: &mut impl Members) {
        if self.active.is_empty() {
            return;
        }
        self.limits.apply();
        for l in &self.links {
            let step = l.prescribed * l.g_times(self.unknowns[l.body].delta);
            let ws = rings.get(l.member).2;
            ws.dv[l.node] += step;
            ws.delta[l.node] += step;
        }
        for &b in &self.active {
            let u = &mut self.unknowns[b];
            u.base = u.q;
            for k in 0..3 {
                u.q[k] += u.delta[k];
            }
        }
        self.sync(rings);
    }

    /// The line search's iterate `q = base + α δq` (the nodes' part is in
    /// their `delta`).
    pub(crate) fn line_point(&mut self, rings: &mut impl Members, alpha: f64) {
        if self.active.is_empty() {
            return;
        }
        self.limits.line_point(alpha);
        for &b in &self.active {
            let u = &mut self.unknowns[b];
            for k in 0..3 {
                u.q[k] = u.base[k] + alpha * u.delta[k];
            }
        }
        self.sync(rings);
    }

    /// Back to the iterate before the last update.
    pub(crate) fn restore(&mut self, rings: &mut impl Members) {
        if self.active.is_empty() {
            return;
        }
        self.limits.restore();
        for &b in &self.active {
            let u = &mut self.unknowns[b];
            u.q = u.base;
        }
        self.sync(rings);
    }

    /// Every body-linked surface's end placement in the members' broad
    /// phases, at the bodies' solved velocities (for the end checks and
    /// the active set's refinement).
    pub(crate) fn end_placements(&self, rings: &mut impl Members) {
        for j in 0..rings.len() {
            let (_, _, ws, env) = rings.get(j);
            for (k, s) in env.surfaces.iter().enumerate() {
                if let Some(link) = s.body
                    && let (Some(body), Some(end)) = (self.bodies.get(link.body), ws.nearby.end.get_mut(k))
                {
                    *end = body.end_placement(link.local, self.unknowns[link.body].q, self.dt);
                }
            }
        }
    }
}
