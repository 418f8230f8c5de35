//! The rigid bodies' unknowns in a step's Newton system (DESIGN §12; the
//! algebra is docs/COUPLING.md). A node in contact with a body's surface
//! has its constrained velocity components prescribed by the body's end
//! velocities `q = (V, Ω)`: `(I − S) Δv = (I − S)(G q + c)`,
//! `G = [I | perp(p − c_b)]`; the body's own equation over the step is
//!
//! `r_b = (1 + k) q − q₀ − dt a + W Σ Gᵀ h = 0`,
//!
//! `h = (I − S)(m Δv − dt F) + dt f` the surface's whole impulse on the
//! node (reaction and friction; the body gets −h), W its inverse mass
//! and inertia, k its damping over the step, a its acceleration. The
//! Newton matrix gains a border of three columns per body, which is
//! eliminated by its Schur complement with the rods' own solve:
//! `Z = K_yy⁻¹ K_yq`, `(K_qq − K_qy Z) δq = −r_b − K_qy w`,
//! `δy = w − Z δq`, `w` the rods' Newton update without the bodies.
//! The border's blocks are the rods' force Jacobian at the contact nodes
//! (band and low-rank parts) and the kinetic friction's derivative on
//! the slip past the body; the pair terms of ring–ring contact at a
//! contact node are left out, which the residual, exact, corrects over
//! the iterations. The bodies' contacts with what
//! the step does not move are in `limits`.

mod limits;

use crate::body::{BodyContact, RigidBody};
use crate::collider::Surface;
use crate::error::StepError;
use crate::linalg::woodbury::{lu_in_place, lu_solve};
use crate::linalg::{HALF_BAND, MAX_RANK, SLOTS};
use crate::math::{Mat2, Vec2, perp};
use crate::step::Members;
use crate::terms::friction;

/// No node: an empty slot of a captured band row.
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
#[derive(Debug, Clone, Copy)]
struct Blocks {
    row: [(usize, Mat2); SLOTS],
    column: [(usize, Mat2); SLOTS],
    low: [(Vec2, Vec2); MAX_RANK],
    rank: usize,
    /// A sliding node's kinetic friction `∂f/∂v_rel = c t tᵀ`: (c, t).
    slip: (f64, Vec2),
}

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
    /// Per border column, per member: `Z = K_yy⁻¹ K_yq`.
    z: Vec<Vec<Vec<f64>>>,
    /// Per member: the rods' update `w`.
    w: Vec<Vec<f64>>,
    /// Per member, per low-rank term: `(S u_k)ᵀ v` of the vector at hand.
    dots: Vec<[f64; MAX_RANK]>,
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

    /// The force Jacobian around every link's node, from the members'
    /// band and low-rank parts before [`project_system`] filters them.
    ///
    /// [`project_system`]: crate::rod_newton::project_system
    pub(crate) fn capture(&mut self, rings: &mut impl Members) {
        self.blocks.clear();
        let h = HALF_BAND as isize;
        for l in &self.links {
            let (rod, _, ws, env) = rings.get(l.member);
            let mut b = Blocks {
                row: [(NONE, Mat2::zeros()); SLOTS],
                column: [(NONE, Mat2::zeros()); SLOTS],
                low: [(Vec2::zeros(), Vec2::zeros()); MAX_RANK],
                rank: ws.low_rank.len().min(MAX_RANK),
                slip: (0.0, Vec2::zeros()),
            };
            if let crate::collider::Contact::Sliding(k) = ws.trial[l.node]
                && let Some(surface) = env.surfaces.get(k)
                && surface.dynamic_friction > 0.0
            {
                let (i, touch) = (l.node, ws.touches[l.node]);
                let t = crate::collider::tangent(touch.normal);
                let (mu, lambda) = (surface.dynamic_friction, ws.lambda[i].max(0.0));
                let eps = friction::smoothing_speed(mu, lambda, self.dt, rod.masses()[i]);
                let (_, c) = friction::node_force(mu, lambda, t, ws.v_theta[i] - touch.velocity, eps);
                b.slip = (c, t);
            }
            for s in 0..SLOTS {
                let d = s as isize - h;
                if let Some(j) = ws.band.column(l.node, d) {
                    b.row[s] = (j, ws.band.get(l.node, d));
                    b.column[s] = (j, ws.band.get(j, -d));
                }
            }
            for k in 0..b.rank {
                let (c, u) = ws.low_rank.term(k);
                let uc = Vec2::new(u[2 * l.node], u[2 * l.node + 1]);
                b.low[k] = (c * uc, uc);
            }
            self.blocks.push(b);
        }
    }

    /// The border's rows applied to the free vectors in the members' `rhs`
    /// (`K_qy v` into `product`).
    fn apply_rows(&mut self, rings: &mut impl Members) {
        let columns = 3 * self.active.len();
        self.product.clear();
        self.product.resize(columns, 0.0);
        self.member_dots(rings);
        for (l, b) in self.links.iter().zip(&self.blocks) {
            let ws = rings.get(l.member).2;
            let v = |j: usize| Vec2::new(ws.rhs[2 * j], ws.rhs[2 * j + 1]);
            let mut av = Vec2::zeros();
            for &(j, block) in &b.row {
                if j != NONE {
                    av += block * v(j);
                }
            }
            for (k, &(cu, _)) in b.low[..b.rank].iter().enumerate() {
                av += cu * self.dots[l.member][k];
            }
            let (w, first) = (self.bodies[l.body].inverse(), self.unknowns[l.body].column);
            // Kinetic friction on the slip past the body: θ dt D v.
            let (c, t) = b.slip;
            let slip = self.theta * self.dt * c * t.dot(&v(l.node));
            for k in 0..3 {
                self.product[first + k] -= w[k] * (l.prescribed * l.g(k)).dot(&av);
                self.product[first + k] += w[k] * slip * t.dot(&l.g(k));
            }
        }
    }

    /// Per member, `(S u_k)ᵀ rhs` for its low-rank terms.
    fn member_dots(&mut self, rings: &mut impl Members) {
        self.dots.clear();
        for j in 0..rings.len() {
            let ws = rings.get(j).2;
            let mut d = [0.0; MAX_RANK];
            for (k, dk) in d.iter_mut().enumerate().take(ws.low_rank.len()) {
                *dk = ws
                    .low_rank
                    .term(k)
                    .1
                    .iter()
                    .zip(&ws.rhs)
                    .map(|(a, b)| a * b)
                    .sum();
            }
            self.dots.push(d);
        }
    }

    /// Border column `col` (`K_yq e_col`) into the members' `rhs`.
    fn load_column(&self, rings: &mut impl Members, col: usize) {
        let (b, d) = (self.active[col / 3], col % 3);
        for j in 0..rings.len() {
            rings.get(j).2.rhs.fill(0.0);
        }
        let inv_theta = 1.0 / self.theta;
        for (l, blocks) in self.links.iter().zip(&self.blocks) {
            if l.body != b {
                continue;
            }
            let pg = l.prescribed * l.g(d);
            let ws = rings.get(l.member).2;
            // Kinetic friction on the slip past the body: dt D G.
            let (c, t) = blocks.slip;
            let y = self.dt * c * t.dot(&l.g(d)) * t;
            ws.rhs[2 * l.node] += y.x;
            ws.rhs[2 * l.node + 1] += y.y;
            for &(j, block) in &blocks.column {
                if j != NONE {
                    let y = -inv_theta * (block * pg);
                    ws.rhs[2 * j] += y.x;
                    ws.rhs[2 * j + 1] += y.y;
                }
            }
            for (k, &(cu, _)) in blocks.low[..blocks.rank].iter().enumerate() {
                let t = -inv_theta * cu.dot(&pg);
                let (_, su) = ws.low_rank.term(k);
                for (r, s) in ws.rhs.iter_mut().zip(su) {
                    *r += t * s;
                }
            }
        }
        // Only the free components: the filter from the left.
        for j in 0..rings.len() {
            let ws = rings.get(j).2;
            let identity = Mat2::identity();
            for (r, s) in ws.rhs.as_chunks_mut::<2>().0.iter_mut().zip(&ws.filter) {
                if *s != identity {
                    let v = s * Vec2::new(r[0], r[1]);
                    *r = [v.x, v.y];
                }
            }
        }
    }

    /// The Newton update with the bodies: on entry the members' `rhs` hold
    /// the rods' update `w` (their matrices' solve of `−M S r`), `solve`
    /// solves the members' matrices again in place; on exit `rhs` holds
    /// the rods' part of the update and the bodies' part is held for
    /// [`Border::apply`]. The Schur complement is factored and kept with
    /// `Z` for chord iterations.
    pub(crate) fn newton<R: Members>(
        &mut self,
        rings: &mut R,
        mut solve: impl FnMut(&mut R) -> Result<(), StepError>,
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
        for col in 0..columns {
            // A body no node touches has no column in the rods' rows.
            let touched = self.links.iter().any(|l| l.body == self.active[col / 3]);
            self.load_column(rings, col);
            if touched {
                solve(rings)?;
            }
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

    /// `K_qq`, added to the Schur complement: the bodies' own mass (and
    /// damping), the contact nodes' masses moving with them, and the rods'
    /// stiffness between contact nodes of the same member.
    fn add_kqq(&mut self, rings: &mut impl Members) {
        let columns = 3 * self.active.len();
        let inv_theta = 1.0 / self.theta;
        for &b in &self.active {
            let (first, d) = (self.unknowns[b].column, self.bodies[b].damping_factor(self.dt));
            for k in 0..3 {
                self.schur[(first + k) * columns + first + k] += d[k];
            }
        }
        for (e, (l, blocks)) in self.links.iter().zip(&self.blocks).enumerate() {
            let m = rings.get(l.member).0.masses()[l.node];
            let (w, row0) = (self.bodies[l.body].inverse(), self.unknowns[l.body].column);
            for (f, l2) in self.links.iter().enumerate() {
                if l2.member != l.member {
                    continue;
                }
                // A_{c, c'} / θ: the band's blocks naming c', the low-rank terms.
                let mut a = Mat2::zeros();
                for &(j, block) in &blocks.row {
                    if j == l2.node {
                        a += block;
                    }
                }
                let other = &self.blocks[f];
                for k in 0..blocks.rank.min(other.rank) {
                    a += blocks.low[k].0 * other.low[k].1.transpose();
                }
                let mut coupling = -inv_theta * a;
                if e == f {
                    coupling += m * Mat2::identity();
                }
                let col0 = self.unknowns[l2.body].column;
                for r in 0..3 {
                    let left = l.prescribed * l.g(r);
                    for c in 0..3 {
                        let right = l2.prescribed * l2.g(c);
                        let mut k = left.dot(&(coupling * right));
                        if e == f {
                            // Kinetic friction on the slip past the body: −dt Gᵀ D G.
                            let (slope, t) = blocks.slip;
                            k -= self.dt * slope * t.dot(&l.g(r)) * t.dot(&l2.g(c));
                        }
                        self.schur[(row0 + r) * columns + col0 + c] += w[r] * k;
                    }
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
