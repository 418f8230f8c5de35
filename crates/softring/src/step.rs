//! One implicit step (DESIGN §3): the contact active set, re-solved from
//! the same start state until no node changes, around the Newton solve of
//! [`crate::newton`] (the rounds' parts in `rounds`); then the impulse
//! check and the commit.

use crate::collider::{Contact, Surface};
use crate::error::StepError;
use crate::math::{Vec2, all_finite, all_finite_values};
use crate::newton::solve;
use crate::rod::Rod;
use crate::settings::{Environment, SolverSettings};
use crate::state::{NodeConstraint, RodState};
use crate::workspace::Workspace;

mod rounds;

use rounds::{begin, carry_contacts, judge, prepare_round};

pub use crate::newton::Update;
pub use crate::rod_newton::{evaluate_forces, newton_iteration};

/// What one accepted step did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepReport {
    /// The step size, s.
    pub dt: f64,
    /// Newton iterations (linear solves) over all active-set rounds.
    pub iterations: usize,
    /// Of those, the ones that factored a new matrix (the rest reused one:
    /// chord iterations, see [`SolverSettings::jacobian_reuse`]).
    pub factorizations: usize,
    /// Active-set rounds (Newton solves from the start state).
    pub rounds: usize,
    /// Final force-scaled residual, N.
    pub residual: f64,
    /// Gas pressure at the end of the step, N/m.
    pub pressure: f64,
    /// Largest reaction impulse `|R_i| dt` at a node in contact, N·s.
    pub max_contact_impulse: f64,
    /// The same over the nodes touching surfaces the impulse limit
    /// applies to ([`Surface::impulse_limited`](crate::collider::Surface)),
    /// N·s: the one the limit checks.
    pub max_limited_impulse: f64,
    /// Largest reaction impulse at a clamped (fixed) node, N·s.
    pub max_constraint_impulse: f64,
    /// Nodes in contact at the end of the step.
    pub contact_nodes: usize,
    /// Centre of mass at the end of the step, m.
    pub center_of_mass: Vec2,
    /// Enclosed area at the end of the step, m² (closed rods; 0 for open
    /// ones).
    pub area: f64,
    /// Smallest gap between the rod's surface and its own at the end of the
    /// step, over the node–edge pairs within reach of each other
    /// (DESIGN §11), m; ∞ if there are none. Never negative.
    pub self_gap: f64,
    /// Node–edge pairs of self contact within the barrier's reach at the
    /// end of the step.
    pub self_contacts: usize,
    /// Smallest gap between the rod's surface and another rod's stepped
    /// with it (DESIGN §11), m; ∞ if none came within reach. Never
    /// negative.
    pub ring_gap: f64,
    /// Other rods within the contact barrier's reach of this one at the
    /// end of the step.
    pub ring_contacts: usize,
}

/// Advances `state` by one step of size `dt`. On error the state is
/// unchanged. The settings' impulse limit applies when `dt > dt_min` (at
/// the floor shrinking cannot meet it); [`advance`](crate::advance::advance)
/// decides that from its controller instead, through [`step_limited`].
pub fn step(
    rod: &Rod,
    state: &mut RodState,
    ws: &mut Workspace,
    env: &Environment,
    settings: &SolverSettings,
    dt: f64,
) -> Result<StepReport, StepError> {
    let limit = settings.impulse_limit.filter(|_| dt > settings.dt_min);
    step_limited(rod, state, ws, env, settings, dt, limit)
}

/// [`step`] with the impulse limit given (`None`: not enforced). With a
/// limit, a round whose contact nodes are bound to take more normal
/// impulse than the limit (see `predicted_impulse`) is rejected before its
/// solve: a node landing faster than `limit / m` exceeds it at any dt.
/// A closed ring whose outline would end the step inverted (area ≤ 0) or
/// crossing itself is rejected like a failed solve (self contact keeps
/// every accepted iterate free of crossings; the outline check is the
/// proof on the result).
pub fn step_limited(
    rod: &Rod,
    state: &mut RodState,
    ws: &mut Workspace,
    env: &Environment,
    settings: &SolverSettings,
    dt: f64,
    limit: Option<f64>,
) -> Result<StepReport, StepError> {
    let mut one = One { rod, state, ws, env };
    let mut report = None;
    step_rings(&mut one, None, None, settings, dt, limit, &mut |_, r| {
        report = Some(r)
    })?;
    Ok(report.expect("a report for the one rod"))
}

/// The rods a Newton solve works on: one rod alone, or the members of an
/// island (see [`crate::island`]).
pub(crate) trait Members {
    /// How many rods.
    fn len(&self) -> usize;
    /// The `j`-th rod, its state, its workspace and its environment.
    fn get(&mut self, j: usize) -> (&Rod, &RodState, &mut Workspace, &Environment);
}

/// [`Members`] whose states a step commits to.
pub(crate) trait Rings: Members {
    /// The `j`-th rod, its state (to commit to), its workspace and its
    /// environment.
    fn get_mut(&mut self, j: usize) -> (&Rod, &mut RodState, &mut Workspace, &Environment);
}

/// One rod alone as [`Rings`].
pub(crate) struct One<'a> {
    pub(crate) rod: &'a Rod,
    pub(crate) state: &'a mut RodState,
    pub(crate) ws: &'a mut Workspace,
    pub(crate) env: &'a Environment,
}

impl Members for One<'_> {
    fn len(&self) -> usize {
        1
    }
    fn get(&mut self, _: usize) -> (&Rod, &RodState, &mut Workspace, &Environment) {
        (self.rod, self.state, self.ws, self.env)
    }
}

impl Rings for One<'_> {
    fn get_mut(&mut self, _: usize) -> (&Rod, &mut RodState, &mut Workspace, &Environment) {
        (self.rod, self.state, self.ws, self.env)
    }
}

/// One rod alone, its state only read (a Newton iteration on its own).
pub(crate) struct Lone<'a> {
    pub(crate) rod: &'a Rod,
    pub(crate) state: &'a RodState,
    pub(crate) ws: &'a mut Workspace,
    pub(crate) env: &'a Environment,
}

impl Members for Lone<'_> {
    fn len(&self) -> usize {
        1
    }
    fn get(&mut self, _: usize) -> (&Rod, &RodState, &mut Workspace, &Environment) {
        (self.rod, self.state, self.ws, self.env)
    }
}

/// One step of the rods of `rings` with the same dt and settings, each in
/// its own environment, solved as one Newton system (coupled by
/// `coupling`'s ring–ring contact, if any): the contact rounds of every
/// rod, then every rod's checks, and only if all pass the commit of all,
/// each rod's report passed to `report`. With `border`, the rigid
/// bodies it was begun with move with the rods ([`crate::border`]): their
/// solved velocities are then in it. On error no state is changed.
pub(crate) fn step_rings(
    rings: &mut impl Rings,
    mut coupling: Option<&mut crate::island::Coupling>,
    mut border: Option<&mut crate::border::Border>,
    settings: &SolverSettings,
    dt: f64,
    limit: Option<f64>,
    report: &mut dyn FnMut(usize, StepReport),
) -> Result<(), StepError> {
    let mut predicted = false;
    for j in 0..rings.len() {
        let (rod, state, ws, env) = rings.get(j);
        predicted |= begin(rod, state, ws, &env.surfaces, settings, dt)?;
    }
    if let Some(coupling) = coupling.as_deref_mut() {
        coupling.begin(rings);
    }
    let (mut iterations, mut factorizations) = (0, 0);
    // Where several rods or bodies are solved together, a node changing
    // state anywhere re-solves them all: a round's solve is then judged
    // as soon as it is within `ROUND_TOLERANCE` of converging, and only a
    // round that changes nothing goes on to the tolerance (and is judged
    // again there).
    let inexact = rings.len() > 1 || border.is_some();
    let mut rounds = 0;
    let solved = loop {
        for j in 0..rings.len() {
            let (rod, state, ws, env) = rings.get(j);
            prepare_round(
                rod,
                state,
                ws,
                &env.surfaces,
                border.as_deref(),
                dt,
                limit,
                rounds == 0,
            )?;
        }
        if let Some(border) = border.as_deref_mut() {
            border.gather(rings)?;
        }
        let mut system = crate::island::Island {
            rings: &mut *rings,
            coupling: coupling.as_deref_mut(),
            border: border.as_deref_mut(),
            theta: settings.theta,
            dt,
        };
        // This round is the last allowed to go on for a lagged force alone.
        let lag_settles = rounds + 1 > settings.max_contact_rounds;
        let mut early =
            |island: &mut crate::island::Island<'_, _>| judge(island, settings.theta, lag_settles, true);
        let early = inexact.then_some(&mut early as &mut dyn FnMut(&mut _) -> bool);
        let solved = match solve(&mut system, settings, rounds == 0, early) {
            Ok(solved) => solved,
            // A prediction from a wild last acceleration (the midpoint rule's
            // stiff modes alternate) can land a node far from the ground in
            // one step, which no start of the solve can take without the
            // rod meeting itself: the round is tried once more from the
            // carried contacts alone.
            Err(_) if rounds == 0 && predicted => {
                predicted = false;
                for j in 0..rings.len() {
                    let (_, state, ws, env) = rings.get(j);
                    carry_contacts(state, ws, env.surfaces.len(), dt);
                }
                continue;
            }
            Err(e) => return Err(e),
        };
        iterations += solved.iterations;
        factorizations += solved.factorizations;
        rounds += 1;
        // (A solve stopped by its early judgement is not judged again.)
        if !solved.changed_early && judge(&mut system, settings.theta, lag_settles, false) {
            break solved;
        }
        if rounds > settings.max_contact_rounds {
            return Err(StepError::ContactsUnsettled { rounds });
        }
    };
    for j in 0..rings.len() {
        let (rod, state, ws, env) = rings.get(j);
        check_end(rod, state, ws, &env.surfaces, dt, limit)?;
    }
    if let Some(coupling) = coupling.as_deref_mut() {
        coupling.check_end(rings, dt)?;
    }
    for j in 0..rings.len() {
        let (rod, state, ws, _) = rings.get_mut(j);
        let mut r = commit(rod, state, ws, dt);
        (r.iterations, r.factorizations, r.rounds, r.residual) =
            (iterations, factorizations, rounds, solved.residual);
        if let Some(coupling) = coupling.as_deref() {
            (r.ring_gap, r.ring_contacts) = coupling.member_contacts(j);
        }
        report(j, r);
    }
    Ok(())
}

/// Whether a node in `contact` is one the impulse limit applies to (in
/// contact, with a surface it applies to).
fn limited(surfaces: &[Surface], contact: Contact) -> bool {
    contact
        .surface()
        .is_some_and(|k| surfaces.get(k).is_none_or(|s| s.impulse_limited))
}

/// What a rod's solved step will report, found before anything is
/// committed (kept in its workspace between [`check_end`] and [`commit`]).
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct Pending {
    contact_impulse: f64,
    limited_impulse: f64,
    clamp_impulse: f64,
    contact_nodes: usize,
    center: Vec2,
    area: f64,
    self_gap: f64,
    self_contacts: usize,
}

/// The checks of a rod's solved step: the impulse limit, and the end
/// positions (into `ws.x_theta_spare`): a closed outline must enclose a
/// positive area without crossing itself, self contact must stay open.
fn check_end(
    rod: &Rod,
    state: &RodState,
    ws: &mut Workspace,
    surfaces: &[Surface],
    dt: f64,
    limit: Option<f64>,
) -> Result<(), StepError> {
    let mass = rod.masses();
    let (mut contact_impulse, mut clamp_impulse, mut contact_nodes): (f64, f64, usize) = (0.0, 0.0, 0);
    let mut limited_impulse: f64 = 0.0;
    let nodes = state
        .constraints
        .iter()
        .zip(&ws.trial)
        .zip(ws.dv.iter().zip(&ws.forces).zip(mass));
    for ((constraint, trial), ((&dv, &force), &m)) in nodes {
        let impulse = || (m * dv - dt * force).norm();
        if *constraint != NodeConstraint::Free {
            clamp_impulse = clamp_impulse.max(impulse());
        } else if *trial != Contact::Free {
            let impulse = impulse();
            contact_impulse = contact_impulse.max(impulse);
            if limited(surfaces, *trial) {
                limited_impulse = limited_impulse.max(impulse);
            }
            contact_nodes += 1;
        }
    }
    if let Some(limit) = limit
        && limited_impulse > limit
    {
        return Err(StepError::ImpulseTooLarge {
            impulse: limited_impulse,
            limit,
        });
    }
    let end = &mut ws.x_theta_spare;
    let mut moment = Vec2::zeros();
    for (((e, &x), &v_theta), &m) in end.iter_mut().zip(&state.positions).zip(&ws.v_theta).zip(mass) {
        *e = x + dt * v_theta;
        moment += m * *e;
    }
    let center = moment / rod.total_mass();
    let area = if rod.is_closed() {
        check_outline(end, center, &mut ws.edge_order)?
    } else {
        0.0
    };
    let (self_gap, self_contacts) = crate::rod_newton::self_contact_at_end(rod, state, ws, dt)?;
    ws.pending = Pending {
        contact_impulse,
        limited_impulse,
        clamp_impulse,
        contact_nodes,
        center,
        area,
        self_gap,
        self_contacts,
    };
    Ok(())
}

/// Commits a rod's checked step (see [`check_end`]) to its state. The
/// report's solve figures are the caller's to fill in.
fn commit(rod: &Rod, state: &mut RodState, ws: &mut Workspace, dt: f64) -> StepReport {
    let mass = rod.masses();
    let inverse_dt = 1.0 / dt;
    let motion = state
        .positions
        .iter_mut()
        .zip(&mut state.velocities)
        .zip(state.accelerations.iter_mut().zip(&mut state.reactions))
        .zip(ws.dv.iter().zip(&ws.x_theta_spare).zip(&ws.forces).zip(mass));
    for (((x, v), (a, reaction)), (((&dv, &end), &force), &m)) in motion {
        *x = end;
        *v += dv;
        *a = dv * inverse_dt;
        *reaction = m * *a - force;
    }
    state.friction_forces.copy_from_slice(&ws.friction);
    let contacts = state
        .contacts
        .iter_mut()
        .zip(&mut state.normal_forces)
        .zip(ws.trial.iter().zip(&ws.lambda).zip(&mut ws.normal_force_rates));
    for ((contact, normal_force), ((&trial, &lambda), rate)) in contacts {
        *rate = match (contact.surface(), trial.surface()) {
            (Some(before), Some(after)) if before == after => (lambda - *normal_force) * inverse_dt,
            _ => 0.0,
        };
        *contact = trial;
        *normal_force = lambda;
    }
    state.time += dt;
    let p = ws.pending;
    StepReport {
        dt,
        iterations: 0,
        factorizations: 0,
        rounds: 0,
        residual: 0.0,
        pressure: if rod.is_closed() {
            state.gas.pressure_at(p.area)
        } else {
            0.0
        },
        max_contact_impulse: p.contact_impulse,
        max_limited_impulse: p.limited_impulse,
        max_constraint_impulse: p.clamp_impulse,
        contact_nodes: p.contact_nodes,
        center_of_mass: p.center,
        self_gap: p.self_gap,
        self_contacts: p.self_contacts,
        ring_gap: f64::INFINITY,
        ring_contacts: 0,
        area: p.area,
    }
}

/// A closed ring's end outline must enclose a positive area and must not
/// cross itself (a star shape about the centre of mass is simple: O(N);
/// others go through the sweep of
/// [`first_crossing`](crate::math::first_crossing)). Returns the area.
fn check_outline(end: &[Vec2], center: Vec2, order: &mut Vec<usize>) -> Result<f64, StepError> {
    let area = crate::math::polygon_area(end);
    if !(area > 0.0) {
        return Err(StepError::InvertedArea { area });
    }
    if !crate::math::star_shaped_about(end, center)
        && let Some((first, second)) = crate::math::first_crossing(end, order)
    {
        return Err(StepError::SelfCrossing { first, second });
    }
    Ok(area)
}

/// Sizes, the step and the state must be sane before anything is touched.
fn check_inputs(
    rod: &Rod,
    state: &RodState,
    ws: &Workspace,
    settings: &SolverSettings,
    dt: f64,
) -> Result<(), StepError> {
    let n = rod.nodes();
    let lengths = [
        state.positions.len(),
        state.velocities.len(),
        state.constraints.len(),
        state.external_forces.len(),
        state.accelerations.len(),
        state.reactions.len(),
        state.contacts.len(),
        state.normal_forces.len(),
        state.friction_forces.len(),
    ];
    if let Some(&got) = lengths.iter().find(|&&len| len != n) {
        return Err(StepError::SizeMismatch { got, expected: n });
    }
    if !ws.fits(rod, settings.linear_solver) {
        return Err(StepError::SizeMismatch {
            got: ws.nodes(),
            expected: n,
        });
    }
    if !(dt > 0.0 && dt.is_finite()) {
        return Err(StepError::InvalidTimeStep { dt });
    }
    if !(all_finite(&state.positions)
        && all_finite(&state.velocities)
        && all_finite(&state.accelerations)
        && all_finite(&state.external_forces)
        && all_finite_values(&state.normal_forces))
    {
        return Err(StepError::NonFinite);
    }
    Ok(())
}
