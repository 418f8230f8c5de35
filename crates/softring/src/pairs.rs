//! Self contact (DESIGN §11): a rod's nodes against its own non-adjacent
//! edges, through the barrier of [`crate::terms::barrier`].
//!
//! Per Newton iterate the straight path of every node over the step, from
//! its start position to its end position, is swept: a sort-and-sweep over
//! the edges' path boxes finds the node–edge pairs that can come within the
//! barrier's reach, and conservative advancement along the path proves
//! that each pair's gap stays positive. An iterate whose path would close
//! a gap is refused ([`StepError::SelfContactReached`]): the line search
//! shortens the update, so every accepted iterate, and every accepted
//! step, is free of crossings. The forces at `x_θ`, which lies on the
//! path, are then finite.
//!
//! Pairs whose gap is already closed at the start of the step (a rod built
//! folded, or teleported) are left out: the barrier cannot act on them.
//!
//! The layers of a folded rod rub with the rod's own friction coefficient
//! ([`Rod::friction`]): kinetic Coulomb friction on each pair's slip, its
//! normal force lagged from the step's start ([`LaggedContact`], shared
//! with ring–ring contact).

use crate::error::StepError;
use crate::linalg::MatrixSink;
use crate::math::Vec2;
use crate::rod::Rod;
use crate::settings::STANDARD_GRAVITY;
use crate::state::Gas;
use crate::terms::barrier::{Barrier, PairVector, positive_part};
pub use crate::terms::friction::{LaggedContact, reduced_mass};

/// The barrier acts within this fraction of the rod radius of contact.
pub const REACH_PER_RADIUS: f64 = 0.5;

/// The barrier's force at half its reach is about this many times the
/// load on one node (its weight plus the gas pressure on one edge).
const STIFFNESS_PER_LOAD: f64 = 10.0;

/// Conservative advancement along a pair's path takes at most this many
/// steps; a path it cannot clear in them counts as closing the gap.
const MAX_ADVANCES: usize = 64;

/// A path coming closer than this fraction of its starting gap counts as
/// closing it (the barrier's force there is already far beyond any load).
const CLOSEST_FRACTION: f64 = 1e-3;

/// A reusable candidate set covers a clearance of at most this many
/// contact ranges: a path that deforms the rod more than that within the
/// step is swept on its own (its boxes over both ends), not reused.
const MAX_CLEARANCE: f64 = 6.0;

/// Per-rod buffers of self contact, reused from step to step.
#[derive(Debug, Clone)]
pub struct SelfContact {
    enabled: bool,
    thickness: f64,
    reach: f64,
    /// Edges whose nodes lie within this many nodes of a node are not
    /// paired with it.
    hops: usize,
    nodes: usize,
    closed: bool,
    /// Edge indices by the smallest x of their path box (kept sorted from
    /// one call to the next: an insertion sort then costs O(N)).
    order: Vec<usize>,
    /// Per edge, its path box `[min x, max x, min y, max y]`, inflated.
    boxes: Vec<[f64; 4]>,
    /// The node–edge pairs the last sweep found.
    candidates: Vec<Pair>,
    /// The smallest gap at the end of the last path checked, m (∞ without
    /// candidates).
    end_gap: f64,
    /// The shape the candidates were found for (node positions about their
    /// mean), if they may still serve: every pair left out was at least
    /// `clearance` apart in it. Pair distances do not change under rigid
    /// motion, so a later path whose ends are rigid images of this shape,
    /// but for small deviations, brings no pair left out within reach
    /// (see [`SelfContact::covers`]).
    reference: Vec<Vec2>,
    clearance: Option<f64>,
    /// The rigid fit of this step's start positions to `reference`
    /// (angle, largest deviation), once found.
    start_fit: Option<(Vec2, f64)>,
    /// A path end of this step found covered, and by how much
    /// ([`SelfContact::covers`]): an end within a quarter of that of it, in
    /// every node, is covered too, without a fit.
    covered_end: Vec<Vec2>,
    covered_slack: Option<f64>,
}

impl SelfContact {
    /// Buffers for `rod`: the rods' surfaces touch at a centre-line distance
    /// of twice the rod radius, and the barrier reaches
    /// [`REACH_PER_RADIUS`] × the radius beyond.
    pub fn new(rod: &Rod) -> SelfContact {
        let edges = rod.rest_lengths().len();
        let mut contact = SelfContact {
            enabled: true,
            thickness: 0.0,
            reach: 0.0,
            hops: 1,
            nodes: rod.nodes(),
            closed: rod.is_closed(),
            order: (0..edges).collect(),
            boxes: vec![[0.0; 4]; edges],
            candidates: Vec::new(),
            end_gap: f64::INFINITY,
            reference: vec![Vec2::zeros(); rod.nodes()],
            clearance: None,
            start_fit: None,
            covered_end: vec![Vec2::zeros(); rod.nodes()],
            covered_slack: None,
        };
        contact.configure(rod, true);
        contact
    }

    /// Sets the contact geometry for `rod` again (after an edit of its rest
    /// shape or material; no allocation); `enabled` as
    /// [`SolverSettings::self_contact`](crate::SolverSettings::self_contact).
    pub fn configure(&mut self, rod: &Rod, enabled: bool) {
        self.enabled = enabled;
        self.start_fit = None;
        self.covered_slack = None;
        let radius = rod.material().rod_radius;
        self.thickness = 2.0 * radius;
        self.reach = REACH_PER_RADIUS * radius;
        let shortest = rod.rest_lengths().iter().copied().fold(f64::INFINITY, f64::min);
        self.hops = hops(2.0 * (self.thickness + self.reach), shortest);
    }

    /// Heap bytes held.
    pub fn heap_bytes(&self) -> usize {
        self.order.capacity() * std::mem::size_of::<usize>()
            + self.boxes.capacity() * 32
            + self.candidates.capacity() * std::mem::size_of::<Pair>()
            + (self.reference.capacity() + self.covered_end.capacity()) * std::mem::size_of::<Vec2>()
    }

    /// Whether self contact is on and the rod can touch itself at all (it
    /// needs an edge far enough along it from some node).
    pub fn active(&self) -> bool {
        let span = if self.closed {
            self.nodes / 2
        } else {
            self.nodes - 1
        };
        self.enabled && span > self.hops + 1
    }

    /// The barrier of `rod` with gas `gas`: its stiffness κ makes the
    /// force at half the reach `STIFFNESS_PER_LOAD` node loads.
    pub fn barrier(&self, rod: &Rod, gas: &Gas) -> Barrier {
        Barrier {
            thickness: self.thickness,
            reach: self.reach,
            stiffness: stiffness_for(node_load(rod, gas), self.reach),
        }
    }

    /// The smallest gap at the end of the last path checked (∞ when no
    /// pair could come within reach), m.
    pub fn end_gap(&self) -> f64 {
        self.end_gap
    }

    /// The pairs the last [`check_path`](Self::check_path) found.
    pub fn candidates(&self) -> &[Pair] {
        &self.candidates
    }

    /// How many of the candidate pairs are within the barrier's reach at
    /// positions `x`.
    pub fn within_reach(&self, barrier: &Barrier, x: &[Vec2]) -> usize {
        self.candidates
            .iter()
            .filter(|pair| {
                let (a, b) = self.edge(pair.edge);
                if pair.closed {
                    return false;
                }
                barrier.gap(x[pair.node], x[a], x[b]) < barrier.reach
            })
            .count()
    }

    /// The edge from node `e` (to the next node).
    #[inline]
    fn edge(&self, e: usize) -> (usize, usize) {
        (e, if e + 1 == self.nodes { 0 } else { e + 1 })
    }

    /// Whether node `i` is too close along the rod to edge `e` to pair.
    fn excluded(&self, i: usize, e: usize) -> bool {
        let along = |a: usize, b: usize| {
            let d = a.abs_diff(b);
            if self.closed { d.min(self.nodes - d) } else { d }
        };
        let (a, b) = self.edge(e);
        along(i, a) <= self.hops || along(i, b) <= self.hops
    }

    /// Finds the pairs that can come within reach on the path from `start`
    /// to `end` and checks that no gap closes on it (every pair with an
    /// open gap at the start). Errors with the first pair whose gap the
    /// path closes. `velocities` and `masses` are the nodes' at the start
    /// of the step: each pair's stiffness is raised to absorb its approach
    /// (see [`impact_stiffness`]).
    pub fn check_path(
        &mut self,
        barrier: &Barrier,
        start: &[Vec2],
        end: &[Vec2],
        velocities: &[Vec2],
        masses: &[f64],
    ) -> Result<(), StepError> {
        if !self.covers(start, end) {
            self.find_candidates(start, end);
        }
        self.end_gap = f64::INFINITY;
        for k in 0..self.candidates.len() {
            let Pair { node: i, edge: e, .. } = self.candidates[k];
            let (a, b) = self.edge(e);
            let points = [start[i], start[a], start[b]];
            let moves = [end[i] - start[i], end[a] - start[a], end[b] - start[b]];
            let pair = &mut self.candidates[k];
            pair.closed = false;
            match advance(barrier, points, moves) {
                Path::Closed => {
                    // Closed from the start: the barrier cannot act on it.
                    pair.closed = true;
                    continue;
                }
                Path::Clear(gap) => self.end_gap = self.end_gap.min(gap),
                Path::Reached(gap) => {
                    return Err(StepError::SelfContactReached {
                        node: i,
                        edge: e,
                        gap,
                    });
                }
            }
            let approach = [velocities[i], velocities[a], velocities[b]];
            let mass = reduced_mass(masses[i], 0.5 * (masses[a] + masses[b]));
            pair.stiffness = barrier
                .stiffness
                .max(impact_stiffness(barrier, points, approach, mass));
            let stiffness = pair.stiffness;
            pair.lagged = LaggedContact::at(
                &Barrier {
                    stiffness,
                    ..*barrier
                },
                points,
                mass,
            );
        }
        Ok(())
    }

    /// Whether the path from this step's start positions to
    /// `x − origin + dt v` (x the start positions) is covered without a
    /// pair to check: the candidates are empty and the end is near one
    /// found covered (see `SelfContact::covers`). The common case of a
    /// ring nowhere near itself, decided without writing the path out.
    pub fn clear_without_pairs(&self, x: &[Vec2], v: &[Vec2], origin: Vec2, dt: f64) -> bool {
        let (true, Some(_), Some(slack)) = (self.candidates.is_empty(), self.clearance, self.covered_slack)
        else {
            return false;
        };
        let limit = 0.25 * slack * std::f64::consts::FRAC_1_SQRT_2;
        x.iter().zip(v).zip(&self.covered_end).all(|((x, v), c)| {
            let e = (x - origin) + dt * v;
            crate::math::near(e, *c, limit)
        })
    }

    /// The rigid map of the reference shape closest to `z` in angle (the
    /// means matched, the rotation from the summed dot and cross products,
    /// as a unit vector `(cos, sin)`) and the largest distance of a node
    /// from its image.
    fn fit(&self, z: &[Vec2]) -> (Vec2, f64) {
        let mean = z.iter().sum::<Vec2>() / z.len() as f64;
        let mut turn = Vec2::zeros();
        for (y, z) in self.reference.iter().zip(z) {
            let z = z - mean;
            turn += Vec2::new(y.dot(&z), y.perp(&z));
        }
        let turn = turn.try_normalize(0.0).unwrap_or(Vec2::new(1.0, 0.0));
        let worst = self
            .reference
            .iter()
            .zip(z)
            .map(|(y, z)| (z - mean - crate::math::rotate(*y, turn.y, turn.x)).norm_squared())
            .fold(0.0, f64::max);
        (turn, worst.sqrt())
    }

    /// Whether the candidates hold every pair the path from `start` to
    /// `end` can bring within reach. With both ends rigid images of the
    /// reference turned by α₀ and α₁, but for deviations up to δ, a point
    /// of the path between two nodes is `M(t)(y_p − y_q)` plus at most 2δ,
    /// `M(t) = (1 − t)R(α₀) + tR(α₁)` shrinking no vector by more than
    /// `cos((α₁ − α₀)/2)`; so a pair left out, at least the clearance c
    /// apart in the reference, stays `cos((α₁ − α₀)/2) c − 2δ` apart. A
    /// reference the shape has left by more than the contact range is
    /// renewed, so that the candidates stay few.
    ///
    /// An end within η of one found covered with slack σ (the amount by
    /// which the inequality held) in every node is covered while `4η ≤ σ`:
    /// the same rigid map then misses each node by at most 2η more.
    fn covers(&mut self, start: &[Vec2], end: &[Vec2]) -> bool {
        let Some(clearance) = self.clearance else {
            return false;
        };
        if let Some(slack) = self.covered_slack {
            let limit = 0.25 * slack * std::f64::consts::FRAC_1_SQRT_2;
            let near = end
                .iter()
                .zip(&self.covered_end)
                .all(|(e, c)| crate::math::near(*e, *c, limit));
            if near {
                return true;
            }
        }
        let range = self.thickness + self.reach;
        let (r0, d0) = match self.start_fit {
            Some(fit) => fit,
            None => *self.start_fit.insert(self.fit(start)),
        };
        let (r1, d1) = self.fit(end);
        let deviation = d0.max(d1);
        // cos(Δ/2) = √((1 + cos Δ)/2), cos Δ = r₀·r₁.
        let half = (0.5 * (1.0 + r0.dot(&r1))).max(0.0).sqrt();
        let slack = half * clearance - 2.0 * deviation - range;
        let covered = (deviation <= range || self.candidates.is_empty()) && slack >= 0.0;
        if covered {
            self.covered_end.copy_from_slice(end);
            self.covered_slack = Some(slack);
        }
        covered
    }

    /// A new candidate set for the path from `start` to `end`: for the
    /// shape at `start` with a clearance that covers this path with room
    /// to spare (so later iterates and steps reuse it), or, when the path
    /// turns the rod too far for that, for the path itself (boxes over
    /// both ends, not reused).
    fn find_candidates(&mut self, start: &[Vec2], end: &[Vec2]) {
        self.covered_slack = None;
        let mean = start.iter().sum::<Vec2>() / start.len() as f64;
        for (y, x) in self.reference.iter_mut().zip(start) {
            *y = x - mean;
        }
        self.start_fit = Some((Vec2::new(1.0, 0.0), 0.0));
        let (turn, deviation) = self.fit(end);
        let half = (0.5 * (1.0 + turn.x)).max(0.0).sqrt();
        let range = self.thickness + self.reach;
        let clearance = (2.0 * range + 4.0 * deviation) / half.max(f64::MIN_POSITIVE);
        if half > 0.5 && clearance <= MAX_CLEARANCE * range {
            // Covers this path's turn and twice its deviation, and one more
            // range of deformation besides; pairs found by their boxes but
            // farther apart than that are left out.
            self.clearance = Some(clearance);
            self.sweep(start, start, 0.5 * clearance);
            let (candidates, nodes, closed) = (&mut self.candidates, self.nodes, self.closed);
            candidates.retain(|pair| {
                let b = if pair.edge + 1 == nodes && closed {
                    0
                } else {
                    pair.edge + 1
                };
                crate::terms::barrier::distance(start[pair.node], start[pair.edge], start[b]) < clearance
            });
        } else {
            self.clearance = None;
            self.sweep(start, end, 0.5 * range);
        }
    }

    /// The sort-and-sweep: every edge's box over the path (both ends at
    /// both times), inflated by `pad`, sorted by its
    /// smallest x; overlapping boxes pair each one's own node (the edge's
    /// first, and an open rod's last node with its last edge) with the
    /// other edge.
    fn sweep(&mut self, start: &[Vec2], end: &[Vec2], pad: f64) {
        self.candidates.clear();
        for e in 0..self.boxes.len() {
            let (a, b) = self.edge(e);
            let (p, q, r, s) = (start[a], start[b], end[a], end[b]);
            self.boxes[e] = [
                p.x.min(q.x).min(r.x.min(s.x)) - pad,
                p.x.max(q.x).max(r.x.max(s.x)) + pad,
                p.y.min(q.y).min(r.y.min(s.y)) - pad,
                p.y.max(q.y).max(r.y.max(s.y)) + pad,
            ];
        }
        // Insertion sort: the order changes little from call to call.
        let boxes = &self.boxes;
        for k in 1..self.order.len() {
            let mut j = k;
            while j > 0 && boxes[self.order[j - 1]][0] > boxes[self.order[j]][0] {
                self.order.swap(j - 1, j);
                j -= 1;
            }
        }
        let edges = self.boxes.len();
        let owns = |node: usize, e: usize| node == e || (node == edges && e + 1 == edges);
        for k in 0..edges {
            let e1 = self.order[k];
            let b1 = self.boxes[e1];
            for &e2 in &self.order[k + 1..] {
                let b2 = self.boxes[e2];
                if b2[0] > b1[1] {
                    break;
                }
                if b2[2] > b1[3] || b1[2] > b2[3] {
                    continue;
                }
                for (mine, other) in [(e1, e2), (e2, e1)] {
                    let (a, b) = self.edge(mine);
                    for node in [a, b] {
                        if owns(node, mine) && !self.excluded(node, other) {
                            self.candidates.push(Pair {
                                node,
                                edge: other,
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

    /// Adds the barrier's force (its negated gradient) of every candidate
    /// pair at `x` to `forces` and, if given, `scale ×` its Hessian's
    /// positive part to the sink's low-rank part. Returns the number of
    /// pairs within reach.
    pub fn accumulate(
        &self,
        barrier: &Barrier,
        x: &[Vec2],
        forces: &mut [Vec2],
        mut hess: Option<&mut MatrixSink>,
    ) -> usize {
        let mut active = 0;
        let mut parts = [(0.0, PairVector::zeros()); 6];
        for pair in self.candidates.iter().filter(|p| !p.closed) {
            let (i, (a, b)) = (pair.node, self.edge(pair.edge));
            let barrier = Barrier {
                stiffness: pair.stiffness,
                ..*barrier
            };
            let Some((_, g, h)) = barrier.derivatives(x[i], x[a], x[b]) else {
                continue;
            };
            active += 1;
            let nodes = [i, a, b];
            for (slot, &node) in nodes.iter().enumerate() {
                forces[node] -= Vec2::new(g[2 * slot], g[2 * slot + 1]);
            }
            if let Some(sink) = hess.as_deref_mut() {
                let count = positive_part(&h, &mut parts);
                for (lambda, v) in &parts[..count] {
                    let u = sink.low_rank.push(sink.scale * lambda);
                    for (slot, &node) in nodes.iter().enumerate() {
                        u[2 * node] += v[2 * slot];
                        u[2 * node + 1] += v[2 * slot + 1];
                    }
                }
            }
        }
        active
    }

    /// Adds the friction of every candidate pair in contact at the step's
    /// start ([`LaggedContact::friction`], coefficient `mu`) at velocities
    /// `v` to `forces` and, if given, `scale ×` its velocity Jacobian to
    /// the sink's low-rank part.
    pub fn add_friction(
        &self,
        mu: f64,
        v: &[Vec2],
        dt: f64,
        forces: &mut [Vec2],
        mut jac: Option<&mut MatrixSink>,
    ) {
        if mu == 0.0 {
            return;
        }
        for pair in self
            .candidates
            .iter()
            .filter(|p| !p.closed && p.lagged.normal_force > 0.0)
        {
            let (a, b) = self.edge(pair.edge);
            let nodes = [pair.node, a, b];
            let (f, c, entries) = pair.lagged.friction(mu, nodes.map(|k| v[k]), dt);
            for (&node, w) in nodes.iter().zip(pair.lagged.weights()) {
                forces[node] += w * f;
            }
            if let Some(sink) = jac.as_deref_mut() {
                let u = sink.low_rank.push(sink.scale * c);
                for (&node, e) in nodes.iter().zip(&entries) {
                    u[2 * node] += e.x;
                    u[2 * node + 1] += e.y;
                }
            }
        }
    }
}

/// The load on one node of `rod`: its weight plus the gas pressure on one
/// edge, N.
pub fn node_load(rod: &Rod, gas: &Gas) -> f64 {
    let n = rod.nodes() as f64;
    let weight = rod.total_mass() * STANDARD_GRAVITY / n;
    let edge = rod.rest_lengths().iter().sum::<f64>() / rod.rest_lengths().len() as f64;
    let pressure = if rod.is_closed() {
        gas.pressure_at(rod.rest_area()).abs()
    } else {
        0.0
    };
    weight + pressure * edge
}

/// The barrier stiffness κ whose force at half the reach is
/// `STIFFNESS_PER_LOAD` times `load` (at d = d̂/2 the force is 1.19 κ d̂,
/// to 3 digits).
pub fn stiffness_for(load: f64, reach: f64) -> f64 {
    STIFFNESS_PER_LOAD * load / (1.19 * reach)
}

/// Nodes within this many of each other along the rod are not paired:
/// their edges are within `range` (twice the contact distance plus the
/// reach) of each other along the rod, so they could only touch through a
/// fold sharper than the rod's own thickness, which its bending
/// stiffness resists.
fn hops(range: f64, shortest_edge: f64) -> usize {
    let hops = (range / shortest_edge).ceil();
    if hops >= 1.0 { hops.min(1e9) as usize } else { 1 }
}

/// A node–edge pair of self contact.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pair {
    /// The node.
    pub node: usize,
    /// The edge, from node `edge` to the next.
    pub edge: usize,
    /// The barrier's stiffness κ for this pair in this step, N/m.
    pub stiffness: f64,
    /// Whether the gap was closed at the step's start (the barrier cannot
    /// act on the pair then).
    pub closed: bool,
    /// The contact at the step's start, which its friction lags.
    pub lagged: LaggedContact,
}

/// The stiffness at which the barrier absorbs the pair's approach: the
/// kinetic energy of the node's normal velocity relative to its closest
/// point on the edge, `½ μ v_n²` with `mass` the reduced mass μ of the
/// node and the edge, equals the barrier's energy between `d̂` and `d̂/10`
/// (`1.86 κ d̂²`), so a node that comes in fast is stopped within the
/// barrier's reach rather than squeezed to a vanishing gap.
pub fn impact_stiffness(barrier: &Barrier, points: [Vec2; 3], velocities: [Vec2; 3], mass: f64) -> f64 {
    let [p, a, b] = points;
    let [vp, va, vb] = velocities;
    let e = b - a;
    let t = ((p - a).dot(&e) / e.norm_squared()).clamp(0.0, 1.0);
    let offset = p - (a + t * e);
    let distance = offset.norm();
    if !(distance > 0.0) {
        return 0.0;
    }
    let closing = -(vp - (va + t * (vb - va))).dot(&offset) / distance;
    if !(closing > 0.0) {
        return 0.0;
    }
    let reach2 = barrier.reach * barrier.reach;
    0.5 * mass * closing * closing / (1.86 * reach2)
}

/// What conservative advancement found on a pair's path.
pub(crate) enum Path {
    /// The gap stays open; the gap at the end.
    Clear(f64),
    /// The gap comes within [`CLOSEST_FRACTION`] of closing (or the
    /// advances ran out); the smallest gap found.
    Reached(f64),
    /// The gap is closed at the start.
    Closed,
}

/// Conservative advancement of one pair along `points + t moves`,
/// t ∈ [0, 1]: the gap changes at most at the rate
/// `max(|δp − δa|, |δp − δb|)` (the node's motion relative to the closest
/// point on the edge, a convex combination of the ends), so it stays
/// open for `0.9 gap / rate` more.
pub(crate) fn advance(barrier: &Barrier, points: [Vec2; 3], moves: [Vec2; 3]) -> Path {
    let [p, a, b] = points;
    let [dp, da, db] = moves;
    let rate = (dp - da).norm().max((dp - db).norm());
    let start = barrier.gap(p, a, b);
    if !(start > 0.0) {
        return Path::Closed;
    }
    let (mut t, mut gap) = (0.0, start);
    for _ in 0..MAX_ADVANCES {
        if !(rate * (1.0 - t) >= 0.9 * gap) {
            // The rest of the path cannot close it; the end must keep the
            // same margin as the way there (else an iterate ending just
            // short of closing would pass while every iterate near it
            // failed, and a line search from it could not go on).
            let end = barrier.gap(p + dp, a + da, b + db);
            return if end > CLOSEST_FRACTION * start {
                Path::Clear(end)
            } else {
                Path::Reached(end)
            };
        }
        t += 0.9 * gap / rate;
        gap = barrier.gap(p + t * dp, a + t * da, b + t * db);
        if !(gap > CLOSEST_FRACTION * start) {
            return Path::Reached(gap);
        }
    }
    Path::Reached(gap)
}
