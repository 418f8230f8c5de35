//! The ring–ring contact's pair terms at the border's contact nodes (see
//! [`super`]): a pair term `c u uᵀ` of the island's force Jacobian that
//! names a node in contact with a body couples the body's velocities to
//! every node of the term, in whichever member it lies: into `K_yq` (the
//! rods' rows), `K_qy` (the body's rows) and `K_qq` (two contact nodes of
//! one term, of one member or of two).

use super::{Border, Link, NONE};
use crate::island::CrossTerm;
use crate::math::{Mat2, Vec2};
use crate::step::Members;

/// The pair terms that name a link's node, as assembled (before the
/// filter applies to their vectors).
#[derive(Debug, Default)]
pub(super) struct Pairs {
    terms: Vec<CrossTerm>,
    /// Per term, the link at each of its nodes ([`NONE`] where none).
    links: Vec<[usize; 3]>,
    /// Per term, `(S u)ᵀ v` of the vector at hand.
    dots: Vec<f64>,
}

impl Pairs {
    /// The terms of `terms` that name a node of `links` (sorted by member
    /// and node, as [`Border::gather`] lists them).
    pub(super) fn capture(&mut self, links: &[Link], terms: &[CrossTerm]) {
        self.terms.clear();
        self.links.clear();
        if links.is_empty() {
            return;
        }
        for term in terms {
            let at = term.nodes.map(|(member, node)| {
                links
                    .binary_search_by(|l| (l.member, l.node).cmp(&(member, node)))
                    .unwrap_or(NONE)
            });
            if at != [NONE; 3] {
                self.terms.push(*term);
                self.links.push(at);
            }
        }
    }

    /// Adds to the members' `rhs` the pair terms' share of border column
    /// `(body, d)`: `A e` with `e = (I − S) G e_d / θ` at each of the
    /// body's contact nodes, negated (as the band's share is).
    pub(super) fn add_column(
        &self,
        links: &[Link],
        rings: &mut impl Members,
        body: usize,
        d: usize,
        theta: f64,
    ) {
        for (term, at) in self.terms.iter().zip(&self.links) {
            let mut t = 0.0;
            for (&e, u) in at.iter().zip(&term.entries) {
                if e != NONE && links[e].body == body {
                    let l = &links[e];
                    t -= term.coeff * u.dot(&(l.prescribed * l.g(d))) / theta;
                }
            }
            if t != 0.0 {
                for (&(member, node), u) in term.nodes.iter().zip(&term.entries) {
                    let ws = rings.get(member).2;
                    ws.rhs[2 * node] += t * u.x;
                    ws.rhs[2 * node + 1] += t * u.y;
                }
            }
        }
    }

    /// Per link, the pair terms' share of `A_{c, ·} v` for the vector `v`
    /// in the members' `rhs`, added to `out` (indexed by link).
    pub(super) fn add_rows(&mut self, rings: &mut impl Members, out: &mut [Vec2]) {
        self.dots.clear();
        for term in &self.terms {
            let mut dot = 0.0;
            for (&(member, node), u) in term.nodes.iter().zip(&term.entries) {
                let ws = rings.get(member).2;
                let v = Vec2::new(ws.rhs[2 * node], ws.rhs[2 * node + 1]);
                dot += (ws.filter[node] * u).dot(&v);
            }
            self.dots.push(dot);
        }
        for ((term, at), dot) in self.terms.iter().zip(&self.links).zip(&self.dots) {
            for (&e, u) in at.iter().zip(&term.entries) {
                if e != NONE {
                    out[e] += term.coeff * dot * u;
                }
            }
        }
    }

    /// Calls `add(e, f, A_{c_e, c_f})` for every two contact nodes (links
    /// `e`, `f`, one of them possibly both) a pair term names.
    pub(super) fn for_each_block(&self, mut add: impl FnMut(usize, usize, Mat2)) {
        for (term, at) in self.terms.iter().zip(&self.links) {
            for (&e, ue) in at.iter().zip(&term.entries) {
                for (&f, uf) in at.iter().zip(&term.entries) {
                    if e != NONE && f != NONE {
                        add(e, f, term.coeff * ue * uf.transpose());
                    }
                }
            }
        }
    }
}

impl Border {
    /// The island's pair terms as assembled, before the filter (see
    /// [`Pairs::capture`]); none for a lone rod.
    pub(crate) fn capture_pairs(&mut self, terms: &[CrossTerm]) {
        self.pairs.capture(&self.links, terms);
    }
}
