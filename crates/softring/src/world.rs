//! Many rods in one world, touching one another (DESIGN §11): every
//! advance groups the rods into islands, the rods whose paths over it can
//! come within contact range of each other, and advances each island on
//! its own, its members with the same adaptive steps
//! ([`crate::island`]). A rod alone is an island of one and steps exactly
//! as a [`Simulation`] does.
//!
//! The islands are formed from each rod's predicted sweep over the
//! advance (positions continued by velocity and gravity); after the
//! advance, the rods' actual sweeps are compared, and islands whose rods
//! came within range of each other are merged and advanced again from the
//! start, so that no contact between islands is missed. Each pass merges
//! at least two islands: at most one pass per rod.

use crate::advance::{AdvanceError, AdvanceStats, Simulation, Stepper, TimeStepController, drive};
use crate::error::StepError;
use crate::island::Coupling;
use crate::pairs::REACH_PER_RADIUS;
use crate::rod::Rod;
use crate::settings::{Environment, SolverSettings};
use crate::state::RodState;
use crate::step::{Members, Rings, StepReport, step_rings};
use crate::workspace::Workspace;
use thiserror::Error;

/// Rods that can touch one another, each a [`Simulation`] (its rod, state,
/// environment, settings and controller). Rods stepped together in an
/// island take the settings and environment of its first member (the
/// lowest index).
#[derive(Debug)]
pub struct World {
    /// The rods.
    pub sims: Vec<Simulation>,
    /// Whether rods touch one another (on by default); off, every rod
    /// steps alone.
    pub ring_contact: bool,
    coupling: Coupling,
    saved: Vec<(RodState, TimeStepController)>,
    /// Union–find parents of the islands.
    parent: Vec<usize>,
    /// Rod indices grouped by island, and where each island begins.
    members: Vec<usize>,
    starts: Vec<usize>,
    /// Per rod, whether its island must be advanced in this pass.
    pending: Vec<bool>,
    /// Per rod, its box `[min x, max x, min y, max y]`: predicted, then
    /// the sweep over the advance.
    boxes: Vec<[f64; 4]>,
    order: Vec<usize>,
    /// Per rod, its island's root at the last grouping.
    roots: Vec<usize>,
    reports: Vec<StepReport>,
}

/// A [`World::advance`] that stopped early: rod `ring`'s advance (or its
/// island's, named by its first member) failed.
#[derive(Debug, Clone, PartialEq, Error)]
#[error("ring {ring}: {source}")]
pub struct WorldError {
    /// The failing rod (an island's first member).
    pub ring: usize,
    /// The advance's error.
    pub source: AdvanceError,
}

impl World {
    /// A world of `sims`, ring–ring contact on.
    pub fn new(sims: Vec<Simulation>) -> World {
        World {
            sims,
            ring_contact: true,
            coupling: Coupling::new(),
            saved: Vec::new(),
            parent: Vec::new(),
            members: Vec::new(),
            starts: Vec::new(),
            pending: Vec::new(),
            boxes: Vec::new(),
            order: Vec::new(),
            roots: Vec::new(),
            reports: Vec::new(),
        }
    }

    /// Advances every rod by exactly `duration` seconds (see the module
    /// docs), calling `observer(rod index, rod, state, report)` after
    /// every accepted step. A rod whose island is advanced again after a
    /// merge is observed on both attempts. Returns the statistics of all
    /// rods.
    pub fn advance(
        &mut self,
        duration: f64,
        mut observer: impl FnMut(usize, &Rod, &RodState, &StepReport),
    ) -> Result<AdvanceStats, WorldError> {
        let count = self.sims.len();
        let mut stats = AdvanceStats::new();
        if !self.ring_contact || count < 2 {
            for (i, sim) in self.sims.iter_mut().enumerate() {
                let s = sim
                    .advance_observing(duration, |rod, state, report| observer(i, rod, state, report))
                    .map_err(|source| WorldError { ring: i, source })?;
                stats.merge(&s);
            }
            return Ok(stats);
        }
        self.saved.truncate(count);
        for (i, sim) in self.sims.iter().enumerate() {
            match self.saved.get_mut(i) {
                Some((state, controller)) => {
                    state.clone_from(&sim.state);
                    *controller = sim.controller;
                }
                None => self.saved.push((sim.state.clone(), sim.controller)),
            }
        }
        let pad = 0.5 * self.range();
        self.parent.clear();
        self.parent.extend(0..count);
        self.predict_boxes(duration);
        self.join_overlapping(pad);
        self.pending.clear();
        self.pending.resize(count, true);
        // Each pass either finds no new overlap or merges two islands.
        for _ in 0..count {
            self.group();
            for i in 0..count {
                if self.pending[i] {
                    self.boxes[i] = bounds(&self.sims[i].state.positions);
                }
            }
            for k in 0..self.starts.len() - 1 {
                let island = self.starts[k]..self.starts[k + 1];
                let first = self.members[island.start];
                if !self.pending[first] {
                    continue;
                }
                let s = self
                    .advance_island(island, duration, &mut observer)
                    .map_err(|source| WorldError { ring: first, source })?;
                stats.merge(&s);
            }
            self.pending.fill(false);
            // Island roots before the join: an island whose root changes,
            // or that took another in, is advanced again from the start.
            let before: Vec<usize> = std::mem::take(&mut self.roots);
            if !self.join_overlapping(pad) {
                self.roots = before;
                return Ok(stats);
            }
            for i in 0..count {
                let root = self.find(i);
                if root != before[i] {
                    self.pending[root] = true;
                }
            }
            for i in 0..count {
                let root = self.find(i);
                self.pending[i] = self.pending[root];
                if self.pending[i] {
                    let (state, controller) = &self.saved[i];
                    self.sims[i].state.clone_from(state);
                    self.sims[i].controller = *controller;
                }
            }
            self.roots = before;
        }
        Ok(stats)
    }

    /// The largest centre-line distance at which two of the rods can
    /// touch through the barrier, m.
    fn range(&self) -> f64 {
        let radius = self
            .sims
            .iter()
            .map(|s| s.rod.material().rod_radius)
            .fold(0.0, f64::max);
        (2.0 + REACH_PER_RADIUS) * radius
    }

    /// Each rod's box over its nodes now and continued by velocity and
    /// gravity over `duration`.
    fn predict_boxes(&mut self, duration: f64) {
        self.boxes.clear();
        for sim in &self.sims {
            let g = sim.env.gravity;
            let mut b = bounds(&sim.state.positions);
            for (x, v) in sim.state.positions.iter().zip(&sim.state.velocities) {
                let e = x + duration * v + 0.5 * duration * duration * g;
                b = grow(b, std::slice::from_ref(&e));
            }
            self.boxes.push(b);
        }
    }

    /// Joins the islands of rods whose boxes, inflated by `pad`, overlap
    /// (sort and sweep on the smallest x). Returns whether two islands
    /// were joined.
    fn join_overlapping(&mut self, pad: f64) -> bool {
        self.order.clear();
        self.order.extend(0..self.boxes.len());
        let boxes = &self.boxes;
        self.order
            .sort_unstable_by(|&a, &b| boxes[a][0].total_cmp(&boxes[b][0]));
        let mut joined = false;
        for k in 0..self.order.len() {
            let a = self.order[k];
            for l in k + 1..self.order.len() {
                let b = self.order[l];
                let (ba, bb) = (self.boxes[a], self.boxes[b]);
                if bb[0] - pad > ba[1] + pad {
                    break;
                }
                if bb[2] - pad > ba[3] + pad || ba[2] - pad > bb[3] + pad {
                    continue;
                }
                let (ra, rb) = (self.find(a), self.find(b));
                if ra != rb {
                    self.parent[ra.max(rb)] = ra.min(rb);
                    joined = true;
                }
            }
        }
        joined
    }

    /// The island root of rod `i` (the lowest index in it).
    fn find(&mut self, mut i: usize) -> usize {
        while self.parent[i] != i {
            self.parent[i] = self.parent[self.parent[i]];
            i = self.parent[i];
        }
        i
    }

    /// Groups the rods by island (members in index order).
    fn group(&mut self) {
        let count = self.sims.len();
        self.members.clear();
        self.members.extend(0..count);
        self.roots.clear();
        for i in 0..count {
            let root = self.find(i);
            self.roots.push(root);
        }
        let roots = &self.roots;
        self.members.sort_by_key(|&i| (roots[i], i));
        self.starts.clear();
        for (p, &i) in self.members.iter().enumerate() {
            if p == 0 || roots[self.members[p - 1]] != roots[i] {
                self.starts.push(p);
            }
        }
        self.starts.push(count);
    }

    /// Advances the island `members[range]` by `duration`, each accepted
    /// step's positions added to its members' boxes.
    fn advance_island(
        &mut self,
        range: std::ops::Range<usize>,
        duration: f64,
        observer: &mut impl FnMut(usize, &Rod, &RodState, &StepReport),
    ) -> Result<AdvanceStats, AdvanceError> {
        let members = &self.members[range];
        if let [i] = *members {
            let (sim, b) = (&mut self.sims[i], &mut self.boxes[i]);
            return sim.advance_observing(duration, |rod, state, report| {
                *b = grow(*b, &state.positions);
                observer(i, rod, state, report)
            });
        }
        let first = members[0];
        let env = std::mem::take(&mut self.sims[first].env);
        let settings = self.sims[first].settings;
        let mut controller = self.sims[first].controller;
        for &i in members {
            controller.dt = controller.dt.min(self.sims[i].controller.dt);
        }
        let mut stepper = IslandStepper {
            group: Group {
                sims: &mut self.sims,
                members,
            },
            coupling: &mut self.coupling,
            env: &env,
            settings: &settings,
            reports: &mut self.reports,
            boxes: &mut self.boxes,
            observer,
        };
        let result = drive(&mut stepper, &settings, &mut controller, duration);
        self.sims[first].env = env;
        for &i in members {
            self.sims[i].controller = controller;
        }
        result
    }
}

/// The bounds `[min x, max x, min y, max y]` of `points`.
fn bounds(points: &[crate::math::Vec2]) -> [f64; 4] {
    grow(
        [f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY],
        points,
    )
}

/// `b` grown to hold `points`.
fn grow(mut b: [f64; 4], points: &[crate::math::Vec2]) -> [f64; 4] {
    for p in points {
        b = [b[0].min(p.x), b[1].max(p.x), b[2].min(p.y), b[3].max(p.y)];
    }
    b
}

/// The members of an island, in the world's storage.
struct Group<'a> {
    sims: &'a mut [Simulation],
    members: &'a [usize],
}

impl Members for Group<'_> {
    fn len(&self) -> usize {
        self.members.len()
    }
    fn get(&mut self, j: usize) -> (&Rod, &RodState, &mut Workspace) {
        let sim = &mut self.sims[self.members[j]];
        (&sim.rod, &sim.state, &mut sim.workspace)
    }
}

impl Rings for Group<'_> {
    fn get_mut(&mut self, j: usize) -> (&Rod, &mut RodState, &mut Workspace) {
        let sim = &mut self.sims[self.members[j]];
        (&sim.rod, &mut sim.state, &mut sim.workspace)
    }
}

/// An island as a [`Stepper`].
struct IslandStepper<'a, O> {
    group: Group<'a>,
    coupling: &'a mut Coupling,
    env: &'a Environment,
    settings: &'a SolverSettings,
    reports: &'a mut Vec<StepReport>,
    boxes: &'a mut [[f64; 4]],
    observer: &'a mut O,
}

impl<O: FnMut(usize, &Rod, &RodState, &StepReport)> Stepper for IslandStepper<'_, O> {
    fn time(&self) -> f64 {
        self.group.sims[self.group.members[0]].state.time
    }

    fn set_time(&mut self, time: f64) {
        for &i in self.group.members {
            self.group.sims[i].state.time = time;
        }
    }

    fn attempt(&mut self, dt: f64, limit: Option<f64>, stats: &mut AdvanceStats) -> Result<f64, StepError> {
        let reports = &mut *self.reports;
        reports.clear();
        step_rings(
            &mut self.group,
            Some(&mut *self.coupling),
            self.env,
            self.settings,
            dt,
            limit,
            &mut |_, report| reports.push(report),
        )?;
        let mut impulse: f64 = 0.0;
        for (&i, report) in self.group.members.iter().zip(self.reports.iter()) {
            stats.record(report);
            impulse = impulse.max(report.max_contact_impulse);
            let sim = &self.group.sims[i];
            self.boxes[i] = grow(self.boxes[i], &sim.state.positions);
            (self.observer)(i, &sim.rod, &sim.state, report);
        }
        Ok(impulse)
    }
}
