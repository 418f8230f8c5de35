//! Members that start a step entangled (a ring spawned or teleported into
//! another): their centre lines cross, one lies inside the other, or a
//! node–edge gap between them is closed. The barrier leaves such a pair
//! alone (it would keep crossed rods crossed); the separation of
//! [`crate::terms::separation`] pushes each one's nodes out of the other
//! instead, until a step starts with every gap between them open.

use super::{Member, RingContact, edge_nodes};
use crate::island::CrossTerm;
use crate::math::Vec2;
use crate::pairs::REACH_PER_RADIUS;
use crate::step::Members;
use crate::terms::barrier::distance;
use crate::terms::separation::{Separation, inside, segments_cross};

/// The separation's largest force on a node, in node loads (its weight and
/// the gas's pressure on one edge): enough to lift it out from under the
/// weight of a few rings, not so much that it dents the other ring deeply.
const SEPARATION_LOADS: f64 = 3.0;

/// The speed at which entangled rods part, m/s.
const SEPARATION_SPEED: f64 = 0.5;

/// The push fades past this many edge lengths inside the other rod.
const FADE_EDGES: f64 = 1.0;

/// Entangled members whose centres are closer than this many fade depths
/// are near-concentric: the nearest wall out of the other, which each
/// node is pushed through, is then the wrong one for the nodes of the
/// arc inside it that still push (those within twice the fade of that
/// wall), and their pushes hold the pair concentric (two rings spawned at
/// one point would stay so for ever). Such a pair is driven apart as a
/// whole instead (see [`Motor`]) until that arc is too deep to push.
const CONCENTRIC_FADES: f64 = 2.5;

/// One node's separation from the other member of its entangled pair,
/// held through the step.
#[derive(Debug, Clone, Copy)]
pub(super) struct Frame {
    separation: Separation,
    /// The node, and the nearest edge's ends at the step's start.
    nodes: [(usize, usize); 3],
    /// δ at the step's start, m.
    depth: f64,
    /// ∇δ over the three nodes.
    gradient: [Vec2; 3],
}

/// A near-concentric entangled pair driven apart as a whole: over each
/// step, equal and opposite forces spread over the two members by mass
/// (a rigid push, no deformation) that bring their centres' relative
/// velocity along `direction` up to [`SEPARATION_SPEED`], none where it is
/// already that fast. The direction is from `b`'s centre to `a`'s at the
/// step's start, or up (+y, `a` the later member) where they coincide.
#[derive(Debug, Clone, Copy)]
pub(super) struct Motor {
    a: usize,
    b: usize,
    direction: Vec2,
    /// The relative velocity still to reach, m/s (≥ 0).
    shortfall: f64,
    /// Each member's mass, kg.
    masses: (f64, f64),
}

/// A member's centre of mass, its velocity, its mass and its size (mean
/// distance of its nodes from the centre) at the step's start.
fn centre(rod: &crate::rod::Rod, state: &crate::state::RodState, start: &[Vec2]) -> (Vec2, Vec2, f64, f64) {
    let mass = rod.total_mass();
    let weighted =
        |x: &[Vec2]| -> Vec2 { rod.masses().iter().zip(x).map(|(m, p)| *m * p).sum::<Vec2>() / mass };
    let c = weighted(start);
    let size = start.iter().map(|p| (p - c).norm()).sum::<f64>() / start.len().max(1) as f64;
    (c, weighted(&state.velocities), mass, size)
}

/// The edges of a member (an open rod has one fewer than nodes).
fn edges(m: &Member) -> usize {
    if m.closed { m.nodes } else { m.nodes - 1 }
}

/// The bounds `[min x, max x, min y, max y]` of `points`.
fn bounds(points: &[Vec2]) -> [f64; 4] {
    points.iter().fold(
        [f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY],
        |b, p| [b[0].min(p.x), b[1].max(p.x), b[2].min(p.y), b[3].max(p.y)],
    )
}

/// Whether box `inner` lies within box `outer`.
fn within(inner: &[f64; 4], outer: &[f64; 4]) -> bool {
    inner[0] >= outer[0] && inner[1] <= outer[1] && inner[2] >= outer[2] && inner[3] <= outer[3]
}

impl RingContact {
    /// The separation between members `a` and `b`.
    pub(super) fn separation(&self, a: usize, b: usize) -> Separation {
        let (a, b) = (&self.members[a], &self.members[b]);
        let target = 0.5 * REACH_PER_RADIUS * a.radius.min(b.radius);
        let stiffness = SEPARATION_LOADS * a.load.max(b.load) / target;
        Separation {
            thickness: a.radius + b.radius,
            target,
            stiffness,
            viscosity: stiffness * target / SEPARATION_SPEED,
            fade: FADE_EDGES * a.edge.max(b.edge),
        }
    }

    /// The member pairs nested at the step's start (one closed rod inside
    /// another, with no edges crossing): the candidates alone do not show
    /// them, as nothing may be near. Called by `begin`.
    pub(super) fn find_nested(&mut self) {
        self.entangled.clear();
        self.entangled_known = false;
        self.frames.clear();
        self.motors.clear();
        let count = self.members.len();
        self.start_bounds.clear();
        self.start_bounds
            .extend(self.start[..count].iter().map(|s| bounds(s)));
        for a in 0..count {
            for b in 0..count {
                let (ma, mb) = (&self.members[a], &self.members[b]);
                if a == b || !ma.closed || !ma.layers.interacts_with(&mb.layers) {
                    continue;
                }
                if within(&self.start_bounds[b], &self.start_bounds[a])
                    && inside(self.start[b][0], &self.start[a])
                {
                    self.entangled.push((a.min(b), a.max(b)));
                }
            }
        }
    }

    /// The entangled pairs among the first sweep's candidates (a gap closed
    /// or an edge crossing at the start: every pair of edges whose boxes
    /// overlap pairs the first node of each with the other's edge), and
    /// every candidate of an entangled pair marked closed so the barrier
    /// leaves it alone. Called after each sweep's start values.
    pub(super) fn mark_entangled(&mut self, rings: &mut impl Members) {
        if !self.entangled_known {
            for pair in &self.candidates {
                let m = &self.members[pair.node_member];
                let crossed = pair.node < edges(m) && {
                    let (p, q) = edge_nodes(m, pair.node);
                    let (a, b) = edge_nodes(&self.members[pair.edge_member], pair.edge);
                    let (s, e) = (&self.start[pair.node_member], &self.start[pair.edge_member]);
                    segments_cross(s[p], s[q], e[a], e[b])
                };
                if pair.closed || crossed {
                    let (a, b) = (pair.node_member, pair.edge_member);
                    self.entangled.push((a.min(b), a.max(b)));
                }
            }
            self.entangled.sort_unstable();
            self.entangled.dedup();
            self.entangled_known = true;
            self.find_frames(rings);
        }
        if self.entangled.is_empty() {
            return;
        }
        for k in 0..self.candidates.len() {
            let (a, b) = (self.candidates[k].node_member, self.candidates[k].edge_member);
            if self.entangled.binary_search(&(a.min(b), a.max(b))).is_ok() {
                self.candidates[k].closed = true;
            }
        }
    }

    /// The edge of member `edge_member` nearest to `p` in `positions`.
    fn nearest(&self, p: Vec2, edge_member: usize, positions: &[Vec2]) -> Option<usize> {
        let m = &self.members[edge_member];
        (0..edges(m))
            .map(|e| {
                let (a, b) = edge_nodes(m, e);
                (e, distance(p, positions[a], positions[b]))
            })
            .min_by(|x, y| x.1.total_cmp(&y.1))
            .map(|(e, _)| e)
    }

    /// Each node's separation frame against the other member of its
    /// entangled pair, at the step's start (see
    /// [`crate::terms::separation`]): every node of either member, against
    /// the other if that is a closed rod.
    fn find_frames(&mut self, rings: &mut impl Members) {
        self.frames.clear();
        self.motors.clear();
        for &(a, b) in &self.entangled {
            // a < b: the later member b goes up where they coincide.
            let (ca, va, ma, sa) = {
                let (rod, state, _, _) = rings.get(a);
                centre(rod, state, &self.start[a])
            };
            let (cb, vb, mb, sb) = {
                let (rod, state, _, _) = rings.get(b);
                centre(rod, state, &self.start[b])
            };
            let offset = cb - ca;
            let size = sa.min(sb);
            if offset.norm() < CONCENTRIC_FADES * self.separation(a, b).fade {
                let direction = if offset.norm() > 1e-9 * size {
                    offset.normalize()
                } else {
                    Vec2::new(0.0, 1.0)
                };
                self.motors.push(Motor {
                    a: b,
                    b: a,
                    direction,
                    shortfall: (SEPARATION_SPEED - direction.dot(&(vb - va))).max(0.0),
                    masses: (mb, ma),
                });
                // Each node's push would be out through the nearest wall,
                // which holds the pair concentric: the motor alone acts.
                continue;
            }
            let separation = self.separation(a, b);
            for (node_member, edge_member) in [(a, b), (b, a)] {
                let other = &self.members[edge_member];
                if !other.closed {
                    continue;
                }
                let e = &self.start[edge_member];
                for node in 0..self.members[node_member].nodes {
                    let p = self.start[node_member][node];
                    let Some(edge) = self.nearest(p, edge_member, e) else {
                        continue;
                    };
                    let (ea, eb) = edge_nodes(other, edge);
                    let within = inside(p, e);
                    let (depth, gradient) = separation.frame(p, e[ea], e[eb], other.orientation, within);
                    if gradient.iter().all(|g| g.iter().all(|c| c.is_finite())) {
                        self.frames.push(Frame {
                            separation,
                            nodes: [(node_member, node), (edge_member, ea), (edge_member, eb)],
                            depth,
                            gradient,
                        });
                    }
                }
            }
        }
    }

    /// Adds the separation of every entangled pair at x_θ to the members'
    /// forces (with `forces`) and its terms (`terms = Some((terms, sx,
    /// sv))`): `−E'(δ) ∇δ − c δ̇ ∇δ`, and `E''(δ)` and `c` on `∇δ ∇δᵀ`
    /// (where the push fades, its negative `E''` is left out: the matrix
    /// stays definite).
    pub(super) fn separate(
        &self,
        rings: &mut impl Members,
        dt: f64,
        forces: bool,
        mut terms: Option<&mut (&mut Vec<CrossTerm>, f64, f64)>,
    ) {
        if forces {
            for motor in &self.motors {
                // The force F = μ Δv / dt on a, −F on b, by mass over the nodes.
                let (ma, mb) = motor.masses;
                let force = ma * mb / (ma + mb) * motor.shortfall / dt * motor.direction;
                for (member, total, sign) in [(motor.a, motor.masses.0, 1.0), (motor.b, motor.masses.1, -1.0)]
                {
                    let (rod, _, ws, _) = rings.get(member);
                    for (f, m) in ws.forces.iter_mut().zip(rod.masses()) {
                        *f += (sign * m / total) * force;
                    }
                }
            }
        }
        for frame in &self.frames {
            let (mut depth, mut rate) = (frame.depth, 0.0);
            for (&(member, i), g) in frame.nodes.iter().zip(&frame.gradient) {
                depth += g.dot(&(self.x_theta[member][i] - self.start[member][i]));
                rate += g.dot(&rings.get(member).2.v_theta[i]);
            }
            let (_, first, second) = frame.separation.scalar(depth);
            if first == 0.0 && second == 0.0 {
                continue;
            }
            let viscosity = frame.separation.viscosity;
            if forces {
                let push = first + viscosity * rate;
                for (&(member, i), g) in frame.nodes.iter().zip(&frame.gradient) {
                    rings.get(member).2.forces[i] -= push * g;
                }
            }
            if let Some((terms, sx, sv)) = terms.as_mut() {
                terms.push(CrossTerm {
                    coeff: -*sx * second.max(0.0) - *sv * viscosity,
                    nodes: frame.nodes,
                    entries: frame.gradient,
                });
            }
        }
    }

    /// The smallest signed gap between the surfaces of members `a` and `b`
    /// at the path ends (negative where they overlap), for `check_end`.
    pub(super) fn entangled_gap(&self, a: usize, b: usize) -> f64 {
        let thickness = self.members[a].radius + self.members[b].radius;
        let mut gap = f64::INFINITY;
        for (node_member, edge_member) in [(a, b), (b, a)] {
            let e = &self.end[edge_member];
            for &p in &self.end[node_member] {
                if let Some(edge) = self.nearest(p, edge_member, e) {
                    let (ea, eb) = edge_nodes(&self.members[edge_member], edge);
                    let d = distance(p, e[ea], e[eb]);
                    let inner = self.members[edge_member].closed && inside(p, e);
                    gap = gap.min(if inner { -d } else { d } - thickness);
                }
            }
        }
        gap
    }
}
