//! Ring–ring contact (DESIGN §11): the nodes of each rod of an island
//! against the edges of every other, through the barrier of
//! [`crate::terms::barrier`], as self contact is
//! ([`crate::pairs`]). The rods' surfaces touch at a centre-line distance
//! of the sum of their radii; the barrier reaches
//! [`REACH_PER_RADIUS`] × the smaller
//! radius beyond, with the stiffer of the two rods' self-contact
//! stiffness (or more, to absorb a pair's approach).
//!
//! Per Newton iterate every node's straight path over the step is swept:
//! a sort-and-sweep over the edges' path boxes (all members together)
//! finds the node–edge pairs of different members that can come within
//! reach, and conservative advancement proves each pair's gap stays
//! positive on the path. An iterate whose path would close a gap is
//! refused ([`StepError::RingContactReached`]) and the line search
//! shortens the update: no accepted step lets two rods cross.
//!
//! Two rods that start a step already entangled (spawned or teleported
//! into each other) are left out of the barrier and pushed apart instead
//! ([`crate::terms::separation`]), until a step starts with every gap
//! between them open.
//!
//! Positions are taken in one frame for the island, relative to its first
//! member's node 0 at the step's start.

use crate::error::StepError;
use crate::island::CrossTerm;
use crate::math::Vec2;
use crate::pairs::{
    LaggedContact, Path, REACH_PER_RADIUS, advance, impact_stiffness, node_load, reduced_mass, stiffness_for,
};
use crate::step::Members;
use crate::terms::barrier::Barrier;

mod entangled;

/// How the friction coefficients of two rods in contact combine (as
/// avian's `CoefficientCombine`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "bevy_reflect", derive(bevy_reflect::Reflect))]
pub enum FrictionCombine {
    /// The smaller of the two (the default: the slipperier surface wins).
    #[default]
    Min,
    /// The larger of the two.
    Max,
    /// Their mean.
    Mean,
    /// Their product.
    Product,
}

impl FrictionCombine {
    /// The combined coefficient of `a` and `b`.
    pub fn combine(self, a: f64, b: f64) -> f64 {
        match self {
            FrictionCombine::Min => a.min(b),
            FrictionCombine::Max => a.max(b),
            FrictionCombine::Mean => 0.5 * (a + b),
            FrictionCombine::Product => a * b,
        }
    }
}

/// One member's contact parameters for the step.
#[derive(Debug, Clone, Copy, Default)]
struct Member {
    radius: f64,
    load: f64,
    /// Its mean edge length, m.
    edge: f64,
    /// +1 for an anticlockwise closed rod at the step's start, −1 for a
    /// clockwise one.
    orientation: f64,
    /// Its node 0's start position relative to the island's frame.
    offset: Vec2,
    closed: bool,
    nodes: usize,
    friction: f64,
    layers: crate::rod::CollisionLayers,
}

/// A node of one member against an edge of another.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RingPair {
    /// The node's member (index in the island).
    pub node_member: usize,
    /// The node.
    pub node: usize,
    /// The edge's member.
    pub edge_member: usize,
    /// The edge, from node `edge` to the next.
    pub edge: usize,
    /// The barrier's stiffness for this pair in this step, N/m.
    pub stiffness: f64,
    /// Whether the gap was closed at the step's start (the barrier cannot
    /// act on the pair then).
    pub closed: bool,
    /// The contact at the step's start, which its friction lags.
    pub lagged: LaggedContact,
}

/// An edge's path box: `[min x, max x, min y, max y]`, its member, edge.
#[derive(Debug, Clone, Copy)]
struct EdgeBox {
    bounds: [f64; 4],
    member: usize,
    edge: usize,
}

/// Buffers of ring–ring contact, reused from step to step.
#[derive(Debug, Default)]
pub struct RingContact {
    /// How two rods' friction coefficients combine.
    pub combine: FrictionCombine,
    members: Vec<Member>,
    /// Per member, its nodes' start positions in the island's frame.
    start: Vec<Vec<Vec2>>,
    /// Per member, the current iterate's path ends in the island's frame.
    end: Vec<Vec<Vec2>>,
    /// Per member, the current iterate's x_θ in the island's frame.
    x_theta: Vec<Vec<Vec2>>,
    boxes: Vec<EdgeBox>,
    candidates: Vec<RingPair>,
    /// Whether the candidates were found in this step, for path ends
    /// within `margin` of `swept_end` (per member, in the island's frame).
    swept: bool,
    swept_end: Vec<Vec<Vec2>>,
    margin: f64,
    /// Per member, the smallest gap to another member at the end of the
    /// last step checked and how many members are within reach.
    results: Vec<(f64, usize)>,
    partners: Vec<usize>,
    /// The member pairs entangled at the step's start, `(a, b)` with
    /// `a < b`, sorted (see [`entangled`]).
    entangled: Vec<(usize, usize)>,
    /// Whether the first sweep's candidates have been searched for them.
    entangled_known: bool,
    /// Per member, the bounds of its start positions.
    start_bounds: Vec<[f64; 4]>,
    /// The entangled pairs' separation frames for the step.
    frames: Vec<entangled::Frame>,
    /// The near-concentric entangled pairs' rigid pushes for the step.
    motors: Vec<entangled::Motor>,
    /// Whether [`RingContact::check`] passed the current iterate's paths
    /// (the next `accumulate` then takes them as checked).
    checked: bool,
}

/// The nodes of edge `e` of a rod of `nodes` nodes.
fn edge_nodes(m: &Member, e: usize) -> (usize, usize) {
    (e, if e + 1 == m.nodes { 0 } else { e + 1 })
}

impl RingContact {
    /// The barrier between members `a` and `b`.
    fn barrier(&self, a: usize, b: usize) -> Barrier {
        let (a, b) = (&self.members[a], &self.members[b]);
        let reach = REACH_PER_RADIUS * a.radius.min(b.radius);
        Barrier {
            thickness: a.radius + b.radius,
            reach,
            stiffness: stiffness_for(a.load.max(b.load), reach),
        }
    }

    /// The pairs the last path check found.
    pub fn candidates(&self) -> &[RingPair] {
        &self.candidates
    }

    /// The smallest gap to another member (∞ if none within reach) and how
    /// many members are within reach of member `j` at the end of the last
    /// step checked.
    pub(crate) fn member_contacts(&self, j: usize) -> (f64, usize) {
        self.results.get(j).copied().unwrap_or((f64::INFINITY, 0))
    }

    /// The step's start: every member's parameters and start positions.
    pub(crate) fn begin(&mut self, rings: &mut impl Members) {
        let count = rings.len();
        self.members.resize(count, Member::default());
        for list in [
            &mut self.start,
            &mut self.end,
            &mut self.x_theta,
            &mut self.swept_end,
        ] {
            while list.len() < count {
                list.push(Vec::new());
            }
        }
        let origin = rings.get(0).1.positions[0];
        for j in 0..count {
            let (rod, state, _, _) = rings.get(j);
            self.members[j] = Member {
                radius: rod.material().rod_radius,
                load: node_load(rod, &state.gas),
                edge: rod.rest_lengths().iter().sum::<f64>() / rod.rest_lengths().len().max(1) as f64,
                orientation: if state.area() < 0.0 { -1.0 } else { 1.0 },
                offset: state.positions[0] - origin,
                closed: rod.is_closed(),
                nodes: rod.nodes(),
                friction: rod.friction(),
                layers: rod.layers(),
            };
            let start = &mut self.start[j];
            start.clear();
            start.extend(state.positions.iter().map(|x| x - origin));
        }
        self.candidates.clear();
        self.swept = false;
        self.checked = false;
        self.results.clear();
        self.results.resize(count, (f64::INFINITY, 0));
        self.find_nested();
    }

    /// The current iterate's paths and x_θ in the island's frame.
    fn paths(&mut self, rings: &mut impl Members, dt: f64) {
        for j in 0..self.members.len() {
            let (_, _, ws, _) = rings.get(j);
            let offset = self.members[j].offset;
            let (start, end, x_theta) = (&self.start[j], &mut self.end[j], &mut self.x_theta[j]);
            end.clear();
            end.extend(start.iter().zip(&ws.v_theta).map(|(x, v)| x + dt * v));
            x_theta.clear();
            x_theta.extend(ws.x_theta.iter().map(|x| x + offset));
        }
    }

    /// Finds the node–edge pairs of different members whose paths can come
    /// within reach: a sort-and-sweep over the edges' path boxes, each
    /// inflated by half the largest contact range and by a margin of the
    /// range besides, so that the pairs found serve every later iterate of
    /// the step whose path ends stay within the margin of this one's (a
    /// path box then stays inside the inflated one): Newton's updates after
    /// the first are far smaller.
    fn sweep(&mut self) {
        let mut range: f64 = 0.0;
        for m in &self.members {
            range = range.max(2.0 * m.radius + REACH_PER_RADIUS * m.radius);
        }
        self.margin = range;
        let pad = 0.5 * range + self.margin;
        for (swept, end) in self.swept_end.iter_mut().zip(&self.end[..self.members.len()]) {
            swept.clear();
            swept.extend_from_slice(end);
        }
        self.swept = true;
        self.boxes.clear();
        for (j, m) in self.members.iter().enumerate() {
            let edges = if m.closed { m.nodes } else { m.nodes - 1 };
            let (start, end) = (&self.start[j], &self.end[j]);
            for e in 0..edges {
                let (a, b) = edge_nodes(m, e);
                let (p, q, r, s) = (start[a], start[b], end[a], end[b]);
                self.boxes.push(EdgeBox {
                    bounds: [
                        p.x.min(q.x).min(r.x.min(s.x)) - pad,
                        p.x.max(q.x).max(r.x.max(s.x)) + pad,
                        p.y.min(q.y).min(r.y.min(s.y)) - pad,
                        p.y.max(q.y).max(r.y.max(s.y)) + pad,
                    ],
                    member: j,
                    edge: e,
                });
            }
        }
        self.boxes
            .sort_unstable_by(|a, b| a.bounds[0].total_cmp(&b.bounds[0]));
        self.candidates.clear();
        for k in 0..self.boxes.len() {
            let b1 = self.boxes[k];
            for b2 in &self.boxes[k + 1..] {
                if b2.bounds[0] > b1.bounds[1] {
                    break;
                }
                if b2.member == b1.member || b2.bounds[2] > b1.bounds[3] || b1.bounds[2] > b2.bounds[3] {
                    continue;
                }
                let layers = self.members[b1.member].layers;
                if !layers.interacts_with(&self.members[b2.member].layers) {
                    continue;
                }
                for (mine, other) in [(&b1, b2), (b2, &b1)] {
                    let m = &self.members[mine.member];
                    let (a, b) = edge_nodes(m, mine.edge);
                    // Each node is paired through the edge it begins (an open
                    // rod's last node through its last edge).
                    let last = !m.closed && b == m.nodes - 1;
                    for node in [a, b] {
                        if node == a || last {
                            self.candidates.push(RingPair {
                                node_member: mine.member,
                                node,
                                edge_member: other.member,
                                edge: other.edge,
                                stiffness: 0.0,
                                closed: false,
                                lagged: LaggedContact::default(),
                            });
                        }
                    }
                }
            }
        }
    }

    /// Whether the candidates found for an earlier iterate of this step
    /// hold every pair this iterate's paths can bring within reach: every
    /// path end within the sweep's margin of that iterate's (see
    /// [`RingContact::sweep`]).
    fn covered(&self) -> bool {
        let count = self.members.len();
        self.swept
            && self.end[..count].iter().zip(&self.swept_end).all(|(end, swept)| {
                end.iter()
                    .zip(swept)
                    .all(|(e, s)| crate::math::near(*e, *s, self.margin))
            })
    }

    /// The step's start values of each candidate pair: whether its gap is
    /// closed, its stiffness (raised to absorb its approach) and its lagged
    /// contact.
    fn prepare_candidates(&mut self, rings: &mut impl Members) {
        for k in 0..self.candidates.len() {
            let pair = self.candidates[k];
            let barrier = self.barrier(pair.node_member, pair.edge_member);
            let points = self.points(&pair, &self.start);
            let closed = !(barrier.gap(points[0], points[1], points[2]) > 0.0);
            let (stiffness, mass) = if closed {
                (0.0, 0.0)
            } else {
                let (a, b) = edge_nodes(&self.members[pair.edge_member], pair.edge);
                let (rod_p, state_p, _, _) = rings.get(pair.node_member);
                let (vp, mp) = (state_p.velocities[pair.node], rod_p.masses()[pair.node]);
                let (rod_e, state_e, _, _) = rings.get(pair.edge_member);
                let (va, vb) = (state_e.velocities[a], state_e.velocities[b]);
                let me = 0.5 * (rod_e.masses()[a] + rod_e.masses()[b]);
                let mass = reduced_mass(mp, me);
                let stiffness = barrier
                    .stiffness
                    .max(impact_stiffness(&barrier, points, [vp, va, vb], mass));
                (stiffness, mass)
            };
            let pair = &mut self.candidates[k];
            (pair.closed, pair.stiffness) = (closed, stiffness);
            pair.lagged = LaggedContact::at(&Barrier { stiffness, ..barrier }, points, mass);
        }
        self.mark_entangled(rings);
    }

    /// The three points of a pair (node, edge ends) in `positions`.
    fn points(&self, pair: &RingPair, positions: &[Vec<Vec2>]) -> [Vec2; 3] {
        let (a, b) = edge_nodes(&self.members[pair.edge_member], pair.edge);
        let (p, e) = (&positions[pair.node_member], &positions[pair.edge_member]);
        [p[pair.node], e[a], e[b]]
    }

    /// Checks the current iterate's paths (see the module docs), unless
    /// [`RingContact::check`] did at this iterate, and, with `forces`,
    /// adds the barrier forces at x_θ to the members' forces; with
    /// `terms = Some((terms, sx, sv))`, pushes the pair terms of
    /// `sx ∂F/∂x + sv ∂F/∂v`: the barrier's (its whole Hessian, the
    /// Gauss–Newton and the curvature parts) and friction's.
    pub(crate) fn accumulate(
        &mut self,
        rings: &mut impl Members,
        dt: f64,
        forces: bool,
        mut terms: Option<(&mut Vec<CrossTerm>, f64, f64)>,
    ) -> Result<(), StepError> {
        if !std::mem::take(&mut self.checked) {
            self.check(rings, dt)?;
            self.checked = false;
        }
        if !forces && terms.is_none() {
            return Ok(());
        }
        // Per pair its barrier at x_θ and its friction
        // (`LaggedContact::friction`), equal and opposite on the node and
        // the edge's ends; a pair's terms are pushed one after the other
        // (the island's matrix sums them into one block).
        for pair in self.candidates.iter().filter(|p| !p.closed) {
            let (ea, eb) = edge_nodes(&self.members[pair.edge_member], pair.edge);
            let nodes = [
                (pair.node_member, pair.node),
                (pair.edge_member, ea),
                (pair.edge_member, eb),
            ];
            let barrier = Barrier {
                stiffness: pair.stiffness,
                ..self.barrier(pair.node_member, pair.edge_member)
            };
            let points = self.points(pair, &self.x_theta);
            if let Some(normal) = barrier.normal_derivatives(points) {
                let weights = [1.0, normal.along - 1.0, -normal.along];
                if forces {
                    for (&(member, node), w) in nodes.iter().zip(weights) {
                        rings.get(member).2.forces[node] -= (w * normal.first) * normal.normal;
                    }
                }
                if let Some((terms, sx, _)) = terms.as_mut() {
                    terms.push(CrossTerm {
                        coeff: -*sx * normal.second,
                        nodes,
                        entries: weights.map(|w| w * normal.normal),
                    });
                    // The curvature part too: without it Newton's tail in a
                    // pressed pile converges linearly (by ~0.4 an iteration).
                    for (lambda, entries) in normal.curvature_terms(points[2] - points[1]) {
                        if lambda != 0.0 {
                            terms.push(CrossTerm {
                                coeff: -*sx * lambda,
                                nodes,
                                entries,
                            });
                        }
                    }
                }
            }
            if pair.lagged.normal_force > 0.0 {
                let mu = self.combine.combine(
                    self.members[pair.node_member].friction,
                    self.members[pair.edge_member].friction,
                );
                let velocities = nodes.map(|(member, node)| rings.get(member).2.v_theta[node]);
                let (f, c, entries) = pair.lagged.friction(mu, velocities, dt);
                if forces {
                    for (&(member, node), w) in nodes.iter().zip(pair.lagged.weights()) {
                        rings.get(member).2.forces[node] += w * f;
                    }
                }
                if let Some((terms, _, sv)) = terms.as_mut() {
                    terms.push(CrossTerm {
                        coeff: *sv * c,
                        nodes,
                        entries,
                    });
                }
            }
        }
        self.separate(rings, dt, forces, terms.as_mut());
        Ok(())
    }

    /// Checks the current iterate's paths (see the module docs); the
    /// next [`RingContact::accumulate`] at the same iterate takes its
    /// paths and candidates from here instead of checking them again.
    pub(crate) fn check(&mut self, rings: &mut impl Members, dt: f64) -> Result<(), StepError> {
        self.checked = false;
        self.paths(rings, dt);
        if !self.covered() {
            self.sweep();
            self.prepare_candidates(rings);
        }
        for pair in &self.candidates {
            if pair.closed {
                continue;
            }
            let barrier = self.barrier(pair.node_member, pair.edge_member);
            let points = self.points(pair, &self.start);
            let ends = self.points(pair, &self.end);
            let moves = [ends[0] - points[0], ends[1] - points[1], ends[2] - points[2]];
            if let Path::Reached(gap) = advance(&barrier, points, moves) {
                return Err(StepError::RingContactReached {
                    node: pair.node,
                    edge: pair.edge,
                    gap,
                });
            }
        }
        self.checked = true;
        Ok(())
    }

    /// The converged iterate's path checked once more, and per member the
    /// smallest gap to another member at the end and how many members are
    /// within reach there.
    pub(crate) fn check_end(&mut self, rings: &mut impl Members, dt: f64) -> Result<(), StepError> {
        self.accumulate(rings, dt, false, None)?;
        self.results.fill((f64::INFINITY, 0));
        self.partners.clear();
        for pair in self.candidates.iter().filter(|p| !p.closed) {
            let barrier = self.barrier(pair.node_member, pair.edge_member);
            let [p, a, b] = self.points(pair, &self.end);
            let gap = barrier.gap(p, a, b);
            if gap >= barrier.reach {
                continue;
            }
            for (me, other) in [
                (pair.node_member, pair.edge_member),
                (pair.edge_member, pair.node_member),
            ] {
                let result = &mut self.results[me];
                result.0 = result.0.min(gap);
                // (member, partner) pairs, counted once each below.
                self.partners.push(me * self.members.len() + other);
            }
        }
        for k in 0..self.entangled.len() {
            let (a, b) = self.entangled[k];
            let gap = self.entangled_gap(a, b);
            for (me, other) in [(a, b), (b, a)] {
                let result = &mut self.results[me];
                result.0 = result.0.min(gap);
                self.partners.push(me * self.members.len() + other);
            }
        }
        self.partners.sort_unstable();
        self.partners.dedup();
        for &code in &self.partners {
            self.results[code / self.members.len()].1 += 1;
        }
        Ok(())
    }
}
