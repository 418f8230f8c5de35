//! The border's Newton blocks (see [`super`]): the rods' force Jacobian
//! around every contact node captured before the filter applies, and
//! from it `K_yq` (a column at a time, for the rods' solve), `K_qy v` and
//! `K_qq`, with the kinetic friction's derivative on the slip past the
//! body.

use super::{Border, NONE};
use crate::linalg::{HALF_BAND, SLOTS};
use crate::math::{Mat2, Vec2};
use crate::step::Members;
use crate::terms::friction;

#[derive(Debug, Clone, Copy)]
pub(super) struct Blocks {
    row: [(usize, Mat2); SLOTS],
    column: [(usize, Mat2); SLOTS],
    /// Where its low-rank parts begin in `Border::low`, and how many
    /// (its member's every term).
    low_start: usize,
    rank: usize,
    /// A sliding node's kinetic friction `∂f/∂v_rel = c t tᵀ`: (c, t).
    slip: (f64, Vec2),
}

impl Border {
    /// The force Jacobian around every link's node, from the members'
    /// band and low-rank parts before [`project_system`] filters them.
    ///
    /// [`project_system`]: crate::rod_newton::project_system
    pub(crate) fn capture(&mut self, rings: &mut impl Members) {
        self.blocks.clear();
        self.low.clear();
        let h = HALF_BAND as isize;
        for l in &self.links {
            let (rod, _, ws, env) = rings.get(l.member);
            let mut b = Blocks {
                row: [(NONE, Mat2::zeros()); SLOTS],
                column: [(NONE, Mat2::zeros()); SLOTS],
                low_start: self.low.len(),
                rank: ws.low_rank.len(),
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
                self.low.push((c * uc, uc));
            }
            self.blocks.push(b);
        }
    }

    /// The border's rows applied to the free vectors in the members' `rhs`
    /// (`K_qy v` into `product`).
    pub(super) fn apply_rows(&mut self, rings: &mut impl Members) {
        let columns = 3 * self.active.len();
        self.product.clear();
        self.product.resize(columns, 0.0);
        self.member_dots(rings);
        self.pair_rows.clear();
        self.pair_rows.resize(self.links.len(), Vec2::zeros());
        self.pairs.add_rows(rings, &mut self.pair_rows);
        for ((l, b), &pair) in self.links.iter().zip(&self.blocks).zip(&self.pair_rows) {
            let ws = rings.get(l.member).2;
            let v = |j: usize| Vec2::new(ws.rhs[2 * j], ws.rhs[2 * j + 1]);
            let mut av = pair;
            for &(j, block) in &b.row {
                if j != NONE {
                    av += block * v(j);
                }
            }
            let dots = &self.dots[self.dot_start[l.member]..];
            for (&(cu, _), &dot) in self.low[b.low_start..b.low_start + b.rank].iter().zip(dots) {
                av += cu * dot;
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

    /// Per member a body touches, `(S u_k)ᵀ rhs` for its low-rank terms
    /// (the links, in member order, name no other).
    fn member_dots(&mut self, rings: &mut impl Members) {
        self.dots.clear();
        self.dot_start.clear();
        let mut links = self.links.iter().map(|l| l.member).peekable();
        for j in 0..rings.len() {
            self.dot_start.push(self.dots.len());
            while links.next_if(|&m| m < j).is_some() {}
            if links.peek() != Some(&j) {
                continue;
            }
            let ws = rings.get(j).2;
            for u in ws.low_rank.vectors() {
                self.dots.push(u.iter().zip(&ws.rhs).map(|(a, b)| a * b).sum());
            }
        }
    }

    /// Border column `col` (`K_yq e_col`) into the members' `rhs`.
    pub(super) fn load_column(&self, rings: &mut impl Members, col: usize) {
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
            let low = &self.low[blocks.low_start..blocks.low_start + blocks.rank];
            for (k, &(cu, _)) in low.iter().enumerate() {
                let t = -inv_theta * cu.dot(&pg);
                let (_, su) = ws.low_rank.term(k);
                for (r, s) in ws.rhs.iter_mut().zip(su) {
                    *r += t * s;
                }
            }
        }
        self.pairs.add_column(&self.links, rings, b, d, self.theta);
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

    /// `K_qq`, added to the Schur complement: the bodies' own mass (and
    /// damping), the contact nodes' masses moving with them, and the rods'
    /// stiffness between contact nodes of the same member.
    pub(super) fn add_kqq(&mut self, rings: &mut impl Members) {
        let columns = 3 * self.active.len();
        let inv_theta = 1.0 / self.theta;
        for &b in &self.active {
            let (first, d) = (self.unknowns[b].column, self.bodies[b].damping_factor(self.dt));
            for k in 0..3 {
                self.schur[(first + k) * columns + first + k] += d[k];
            }
        }
        let mut coupled = std::mem::take(&mut self.link_blocks);
        coupled.clear();
        for (e, (l, blocks)) in self.links.iter().zip(&self.blocks).enumerate() {
            let m = rings.get(l.member).0.masses()[l.node];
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
                // One member's terms: the same count at both nodes.
                for k in 0..blocks.rank.min(other.rank) {
                    a += self.low[blocks.low_start + k].0 * self.low[other.low_start + k].1.transpose();
                }
                let mut coupling = -inv_theta * a;
                if e == f {
                    coupling += m * Mat2::identity();
                }
                coupled.push((e, f, coupling));
                if e == f {
                    // Kinetic friction on the slip past the body: −dt Gᵀ D G.
                    let (slope, t) = blocks.slip;
                    let (w, row0) = (self.bodies[l.body].inverse(), self.unknowns[l.body].column);
                    for r in 0..3 {
                        for c in 0..3 {
                            let k = self.dt * slope * t.dot(&l.g(r)) * t.dot(&l.g(c));
                            self.schur[(row0 + r) * columns + row0 + c] -= w[r] * k;
                        }
                    }
                }
            }
        }
        // The pair terms between contact nodes, of one member or two.
        self.pairs
            .for_each_block(|e, f, a| coupled.push((e, f, -inv_theta * a)));
        for &(e, f, coupling) in &coupled {
            self.add_link_block(e, f, coupling);
        }
        self.link_blocks = coupled;
    }

    /// Adds `W_e (P_e G_e)ᵀ coupling (P_f G_f)` to the Schur complement's
    /// block of links `e` (its body's rows) and `f` (its body's columns).
    fn add_link_block(&mut self, e: usize, f: usize, coupling: Mat2) {
        let columns = 3 * self.active.len();
        let (l, l2) = (&self.links[e], &self.links[f]);
        let (w, row0) = (self.bodies[l.body].inverse(), self.unknowns[l.body].column);
        let col0 = self.unknowns[l2.body].column;
        for r in 0..3 {
            let left = l.prescribed * l.g(r);
            for c in 0..3 {
                let right = l2.prescribed * l2.g(c);
                self.schur[(row0 + r) * columns + col0 + c] += w[r] * left.dot(&(coupling * right));
            }
        }
    }
}
