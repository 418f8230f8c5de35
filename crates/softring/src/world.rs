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
//!
//! The world's rigid bodies ([`World::bodies`]) move with the rods that
//! touch them: a rod's surfaces that name a body ([`BodyLink`]) are placed
//! where the body is before every step, the body's velocities are
//! unknowns of the step (docs/COUPLING.md), and it moves by them. The
//! rods linked to one body are stepped in one island.

use crate::advance::{AdvanceError, AdvanceStats, Checkpoint, Simulation, Stepper, drive};
use crate::body::{BodyContact, BodyLink, RigidBody};
use crate::border::Border;
use crate::error::StepError;
use crate::island::{Coupling, IslandSolver};
use crate::islands::{Islands, contact_pad, grow};
use crate::ring_contact::FrictionCombine;
use crate::rod::{CollisionLayers, Rod};
use crate::settings::{Environment, SolverSettings};
use crate::state::RodState;
use crate::step::{Members, Rings, StepReport, step_rings};
use crate::workspace::Workspace;
use thiserror::Error;

/// The default [`World::sync_interval`]: a game's fixed tick of 64 Hz.
pub const SYNC_INTERVAL: f64 = 1.0 / 64.0;

/// Rods that can touch one another, each a [`Simulation`] (its rod, state,
/// environment, settings and controller). Rods stepped together in an
/// island keep their own environments (gravity and surfaces) and take the
/// solver settings of its first member (the lowest index): they share
/// the time step.
#[derive(Debug)]
pub struct World {
    /// The rods (boxed: a host that keeps each rod elsewhere, such as the
    /// Bevy plugin, moves them in and out without copying).
    pub sims: Vec<Box<Simulation>>,
    /// Whether rods touch one another (on by default); off, every rod
    /// steps alone.
    pub ring_contact: bool,
    /// How two rods' friction coefficients combine (default the smaller).
    pub friction_combine: FrictionCombine,
    /// The longest piece of an advance whose islands are formed at once,
    /// s (default [`SYNC_INTERVAL`]): a longer advance is split into equal
    /// pieces, so that rods far apart over one piece step on their own.
    pub sync_interval: f64,
    /// How islands' coupled linear systems are solved (default
    /// [`IslandSolver::Auto`]).
    pub island_solver: IslandSolver,
    /// The rigid bodies the rods' surfaces may name ([`BodyLink`]): each
    /// moves with the rods that touch it, advanced by every step of their
    /// island (one a body's rods share). A body no rod names is left as
    /// it is.
    pub bodies: Vec<RigidBody>,
    /// The bodies' contacts with what the rods do not move (their
    /// engine's other bodies, the static world), which their motion may
    /// not close (at most [`MAX_BODY_CONTACTS`](crate::body::MAX_BODY_CONTACTS)
    /// per body count, the first given).
    pub body_contacts: Vec<BodyContact>,
    coupling: Coupling,
    border: Border,
    saved_bodies: Vec<RigidBody>,
    /// Per body, the first rod that names it (while uniting islands).
    first_rod: Vec<usize>,
    /// The bodies the island being advanced names.
    linked: Vec<usize>,
    saved: Vec<Checkpoint>,
    islands: Islands,
    layers: Vec<CollisionLayers>,
    /// Per rod, whether its island must be advanced in this pass.
    pending: Vec<bool>,
    /// Island roots before a join.
    before: Vec<usize>,
    /// Per island member, its clock's offset from the first member's.
    offsets: Vec<f64>,
    reports: Vec<StepReport>,
}

/// A [`World::advance`] that stopped early: rod `ring`'s advance (or its
/// island's, named by its first member) failed.
#[derive(Debug, Clone, PartialEq, Error)]
#[error("ring {ring}: {source}")]
pub struct WorldError {
    /// The failing rod (an island's first member).
    pub ring: usize,
    /// The advance's error (its statistics those of the failed advance).
    pub source: AdvanceError,
    /// The statistics of every rod's advance up to the failure, the failed
    /// one's included.
    pub stats: Box<AdvanceStats>,
}

impl WorldError {
    fn new(ring: usize, source: AdvanceError, mut stats: AdvanceStats) -> WorldError {
        stats.merge(&source.stats);
        WorldError {
            ring,
            source,
            stats: Box::new(stats),
        }
    }
}

impl World {
    /// A world of `sims`, ring–ring contact on.
    pub fn new(sims: Vec<Simulation>) -> World {
        World::from_boxed(sims.into_iter().map(Box::new).collect())
    }

    /// A world of boxed `sims`, ring–ring contact on.
    pub fn from_boxed(sims: Vec<Box<Simulation>>) -> World {
        World {
            sims,
            ring_contact: true,
            friction_combine: FrictionCombine::Min,
            sync_interval: SYNC_INTERVAL,
            island_solver: IslandSolver::Auto,
            bodies: Vec::new(),
            body_contacts: Vec::new(),
            coupling: Coupling::new(),
            border: Border::new(),
            saved_bodies: Vec::new(),
            first_rod: Vec::new(),
            linked: Vec::new(),
            saved: Vec::new(),
            islands: Islands::new(),
            layers: Vec::new(),
            pending: Vec::new(),
            before: Vec::new(),
            offsets: Vec::new(),
            reports: Vec::new(),
        }
    }

    /// Takes rod `i` out of the world (as `sims.remove(i)`), waking every
    /// sleeping rod within reach of it (see [`crate::sleep`]): those it
    /// carried must fall. `None` if there is no rod `i`.
    pub fn remove(&mut self, i: usize) -> Option<Box<Simulation>> {
        if i >= self.sims.len() {
            return None;
        }
        let gone = self.sims.remove(i);
        for sim in &mut self.sims {
            if sim.is_sleeping() && crate::islands::within_reach(sim, &gone) {
                sim.wake();
            }
        }
        Some(gone)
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
        let alone = !self.ring_contact || self.sims.len() < 2;
        if (alone && !self.any_links()) || !(duration > self.sync_interval) {
            return self.advance_piece(duration, &mut observer);
        }
        // Islands are formed per piece of at most `sync_interval` (equal
        // pieces; a NaN or infinite duration goes to `advance_piece` whole
        // and fails there).
        let pieces = (duration / self.sync_interval).ceil();
        let pieces = if pieces.is_finite() { pieces as usize } else { 1 };
        let piece = duration / pieces as f64;
        let mut stats = AdvanceStats::new();
        for _ in 0..pieces {
            match self.advance_piece(piece, &mut observer) {
                Ok(s) => stats.merge(&s),
                Err(mut e) => {
                    stats.merge(&e.stats);
                    e.stats = Box::new(stats);
                    return Err(e);
                }
            }
        }
        Ok(stats)
    }

    /// One piece of [`World::advance`]: the islands formed once for all of
    /// it.
    fn advance_piece(
        &mut self,
        duration: f64,
        mut observer: &mut impl FnMut(usize, &Rod, &RodState, &StepReport),
    ) -> Result<AdvanceStats, WorldError> {
        let count = self.sims.len();
        let mut stats = AdvanceStats::new();
        if (!self.ring_contact || count < 2) && !self.any_links() {
            for (i, sim) in self.sims.iter_mut().enumerate() {
                match sim.advance_observing(duration, |rod, state, report| observer(i, rod, state, report)) {
                    Ok(s) => stats.merge(&s),
                    Err(source) => return Err(WorldError::new(i, source, stats)),
                }
            }
            return Ok(stats);
        }
        self.saved.truncate(count);
        for (i, sim) in self.sims.iter().enumerate() {
            match self.saved.get_mut(i) {
                Some(checkpoint) => sim.save(checkpoint),
                None => self.saved.push(Checkpoint::of(sim)),
            }
        }
        let pad = contact_pad(self.sims.iter().map(|s| &**s));
        self.layers.clear();
        self.layers.extend(self.sims.iter().map(|s| s.rod.layers()));
        self.saved_bodies.clone_from(&self.bodies);
        self.islands.predict(self.sims.iter().map(|s| &**s), duration);
        if self.ring_contact {
            self.islands.join(&self.layers, pad);
        }
        self.unite_by_bodies();
        self.pending.clear();
        self.pending.resize(count, true);
        // Each pass either finds no new overlap or merges two islands.
        for _ in 0..count {
            self.islands.group();
            for i in 0..count {
                if self.pending[i] {
                    self.islands.reset_box(i, &self.sims[i].state.positions);
                }
            }
            for k in 0..self.islands.count() {
                let first = self.islands.island(k)[0];
                if !self.pending[first] {
                    continue;
                }
                match self.advance_island(k, duration, &mut observer) {
                    Ok(s) => stats.merge(&s),
                    Err(source) => return Err(WorldError::new(first, source, stats)),
                }
            }
            self.pending.fill(false);
            // Island roots before the join: an island whose root changes,
            // or that took another in, is advanced again from the start.
            self.before.clear();
            self.before.extend_from_slice(self.islands.roots());
            if !self.ring_contact || !self.islands.join(&self.layers, pad) {
                return Ok(stats);
            }
            for i in 0..count {
                let root = self.islands.find(i);
                if root != self.before[i] {
                    self.pending[root] = true;
                }
            }
            for i in 0..count {
                let root = self.islands.find(i);
                self.pending[i] = self.pending[root];
                if self.pending[i] {
                    self.sims[i].restore(&self.saved[i]);
                    for link in links(&self.sims[i]) {
                        if let (Some(b), Some(saved)) =
                            (self.bodies.get_mut(link.body), self.saved_bodies.get(link.body))
                        {
                            *b = *saved;
                        }
                    }
                }
            }
        }
        Ok(stats)
    }

    /// Advances island `k` by `duration`, each accepted step's positions
    /// added to its members' boxes.
    fn advance_island(
        &mut self,
        k: usize,
        duration: f64,
        observer: &mut impl FnMut(usize, &Rod, &RodState, &StepReport),
    ) -> Result<AdvanceStats, AdvanceError> {
        let (members, boxes) = self.islands.split(k);
        self.linked.clear();
        for &i in members {
            self.linked.extend(links(&self.sims[i]).map(|l| l.body));
        }
        self.linked.sort_unstable();
        self.linked.dedup();
        if let [i] = *members
            && self.linked.is_empty()
        {
            let (sim, b) = (&mut self.sims[i], &mut boxes[i]);
            return sim.advance_observing(duration, |rod, state, report| {
                *b = grow(*b, &state.positions);
                observer(i, rod, state, report)
            });
        }
        // An island asleep (every member, none woken) only moves its
        // clocks; one with a member awake wakes whole (see `crate::sleep`).
        let mut asleep = self.linked.is_empty();
        for &i in members {
            asleep &= self.sims[i].sleep.asleep && self.sims[i].may_sleep();
        }
        if asleep {
            for &i in members {
                self.sims[i].state.time += duration;
            }
            return Ok(AdvanceStats::new());
        }
        if members.iter().any(|&i| self.sims[i].sleep.asleep) {
            for &i in members {
                self.sims[i].wake();
            }
        }
        let first = members[0];
        let settings = self.sims[first].settings;
        self.coupling.contact.combine = self.friction_combine;
        self.coupling.solver = self.island_solver;
        let mut controller = self.sims[first].controller;
        self.offsets.clear();
        for &i in members {
            controller.dt = controller.dt.min(self.sims[i].controller.dt);
            self.offsets
                .push(self.sims[i].state.time - self.sims[first].state.time);
        }
        let mut stepper = IslandStepper {
            group: Group {
                sims: &mut self.sims,
                members,
            },
            coupling: (self.ring_contact && members.len() > 1).then_some(&mut self.coupling),
            bodies: &mut self.bodies,
            body_contacts: &self.body_contacts,
            border: &mut self.border,
            linked: &self.linked,
            settings: &settings,
            reports: &mut self.reports,
            offsets: &self.offsets,
            boxes,
            observer,
        };
        let result = drive(&mut stepper, &settings, &mut controller, duration);
        let mut still = result.is_ok() && self.linked.is_empty();
        for &i in members {
            let sim = &mut *self.sims[i];
            sim.controller = controller;
            still &= sim.sleep.observe(&sim.settings, &sim.state, &sim.env, duration);
        }
        for &i in members {
            let sim = &mut *self.sims[i];
            if still {
                sim.sleep.fall_asleep(&mut sim.state);
            } else if result.is_err() {
                sim.wake();
            }
        }
        result
    }
}

/// The body links of a rod's surfaces.
fn links(sim: &Simulation) -> impl Iterator<Item = BodyLink> + '_ {
    sim.env.surfaces.iter().filter_map(|s| s.body)
}

impl World {
    /// Whether any rod's surface names a body.
    fn any_links(&self) -> bool {
        self.sims.iter().any(|s| links(s).next().is_some())
    }

    /// Joins the islands of rods that name the same body, or two bodies
    /// in contact.
    fn unite_by_bodies(&mut self) {
        self.first_rod.clear();
        self.first_rod.resize(self.bodies.len(), usize::MAX);
        for (i, sim) in self.sims.iter().enumerate() {
            for link in links(sim) {
                if let Some(first) = self.first_rod.get_mut(link.body) {
                    if *first == usize::MAX {
                        *first = i;
                    } else {
                        self.islands.unite(*first, i);
                    }
                }
            }
        }
        // Two bodies in contact that rods name: one island, so that the
        // contact's impulse is one unknown of the step of both.
        for c in &self.body_contacts {
            if let Some((other, _)) = c.other
                && let (Some(&one), Some(&two)) = (self.first_rod.get(c.body), self.first_rod.get(other))
                && one != usize::MAX
                && two != usize::MAX
            {
                self.islands.unite(one, two);
            }
        }
    }
}

/// The members of an island, in the world's storage.
struct Group<'a> {
    sims: &'a mut [Box<Simulation>],
    members: &'a [usize],
}

impl Members for Group<'_> {
    fn len(&self) -> usize {
        self.members.len()
    }
    fn get(&mut self, j: usize) -> (&Rod, &RodState, &mut Workspace, &Environment) {
        let sim = &mut self.sims[self.members[j]];
        (&sim.rod, &sim.state, &mut sim.workspace, &sim.env)
    }
}

impl Rings for Group<'_> {
    fn get_mut(&mut self, j: usize) -> (&Rod, &mut RodState, &mut Workspace, &Environment) {
        let sim = &mut self.sims[self.members[j]];
        (&sim.rod, &mut sim.state, &mut sim.workspace, &sim.env)
    }
}

/// An island as a [`Stepper`].
struct IslandStepper<'a, O> {
    group: Group<'a>,
    coupling: Option<&'a mut Coupling>,
    bodies: &'a mut [RigidBody],
    body_contacts: &'a [BodyContact],
    border: &'a mut Border,
    /// The bodies the members' surfaces name.
    linked: &'a [usize],
    settings: &'a SolverSettings,
    reports: &'a mut Vec<StepReport>,
    offsets: &'a [f64],
    boxes: &'a mut [[f64; 4]],
    observer: &'a mut O,
}

impl<O: FnMut(usize, &Rod, &RodState, &StepReport)> Stepper for IslandStepper<'_, O> {
    fn time(&self) -> f64 {
        self.group.sims[self.group.members[0]].state.time
    }

    fn set_time(&mut self, time: f64) {
        // Each member's clock keeps its offset from the first's (rods
        // built at different times count time from their own start).
        for (&i, &offset) in self.group.members.iter().zip(self.offsets) {
            self.group.sims[i].state.time = time + offset;
        }
    }

    fn attempt(&mut self, dt: f64, limit: Option<f64>, stats: &mut AdvanceStats) -> Result<f64, StepError> {
        let reports = &mut *self.reports;
        reports.clear();
        for &i in self.group.members {
            let sim = &mut self.group.sims[i];
            let time = sim.state.time;
            for s in &mut sim.env.surfaces {
                if let Some(link) = s.body
                    && let Some(body) = self.bodies.get(link.body)
                {
                    body.place(s, link.local, time);
                    // The body's motion is solved with the step: a shorter
                    // step makes its contacts no more accurate.
                    s.impulse_limited = false;
                }
            }
        }
        let border = if self.linked.is_empty() {
            None
        } else {
            self.border.begin(
                self.bodies,
                self.body_contacts,
                self.linked,
                self.settings.theta,
                dt,
            )?;
            Some(&mut *self.border)
        };
        step_rings(
            &mut self.group,
            self.coupling.as_deref_mut(),
            border,
            self.settings,
            dt,
            limit,
            &mut |_, report| reports.push(report),
        )?;
        for &b in self.linked {
            if let Some(body) = self.bodies.get_mut(b) {
                body.advance(self.border.velocity(b), dt);
            }
        }
        let mut impulse: f64 = 0.0;
        for (&i, report) in self.group.members.iter().zip(self.reports.iter()) {
            stats.record(report);
            impulse = impulse.max(report.max_limited_impulse);
            let sim = &self.group.sims[i];
            self.boxes[i] = grow(self.boxes[i], &sim.state.positions);
            (self.observer)(i, &sim.rod, &sim.state, report);
        }
        Ok(impulse)
    }
}
