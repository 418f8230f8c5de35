//! The active-set rounds of a step (DESIGN §3): each rod's start (the
//! contacts carried over and the first round's prediction), each round's
//! filters, and the judgement of a round's solve.

use super::{Rings, check_inputs, limited};
use crate::collider::{Contact, Surface};
use crate::contact;
use crate::error::StepError;
use crate::rod::Rod;
use crate::settings::SolverSettings;
use crate::state::{NodeConstraint, RodState};
use crate::workspace::Workspace;

/// The end of a round's solve: every rod's active set refined at the
/// bodies' solved motion ([`contact::refine`]). Returns whether it is
/// settled: nothing changed, or only a lagged normal force where
/// `lag_settles`. A settled `early` judgement (the solve short of its
/// tolerance) leaves the lagged forces as the solve had them, for it to
/// go on with the same problem.
pub(super) fn judge<R: Rings>(
    island: &mut crate::island::Island<'_, R>,
    theta: f64,
    lag_settles: bool,
    early: bool,
) -> bool {
    if let Some(border) = island.border.as_deref() {
        border.end_placements(island.rings);
    }
    let mut change = contact::Change::None;
    for j in 0..island.rings.len() {
        let (rod, state, ws, env) = island.rings.get(j);
        if early {
            ws.lambda_spare.copy_from_slice(&ws.lambda);
        }
        change = change.max(contact::refine(rod, state, ws, &env.surfaces, island.dt, theta));
    }
    let settled = change == contact::Change::None || (change == contact::Change::Lag && lag_settles);
    if settled && early {
        for j in 0..island.rings.len() {
            let ws = island.rings.get(j).2;
            ws.lambda.copy_from_slice(&ws.lambda_spare);
        }
    }
    settled
}

/// A rod's step begins: its inputs checked, its self contact configured,
/// the contacts carried over and the first round's active set predicted.
/// Returns whether the prediction changed the carried contacts.
pub(super) fn begin(
    rod: &Rod,
    state: &RodState,
    ws: &mut Workspace,
    surfaces: &[crate::collider::Surface],
    settings: &SolverSettings,
    dt: f64,
) -> Result<bool, StepError> {
    check_inputs(rod, state, ws, settings, dt)?;
    ws.residuals.clear();
    ws.self_contact.configure(rod, settings.self_contact);
    ws.barrier = ws.self_contact.barrier(rod, &state.gas);
    carry_contacts(state, ws, surfaces.len(), dt);
    ws.released.fill(false);
    ws.detached.fill(false);
    ws.pinned.fill(false);
    ws.reprojected.fill(None);
    // The first round starts from the active set the warm start predicts.
    contact::gather(rod, state, ws, surfaces, dt);
    contact::predict(rod, state, ws, surfaces, dt, settings.theta);
    Ok(ws.trial != state.contacts)
}

/// A round's contact frames, filters and prescribed velocity changes;
/// with a limit, the round is refused if its contacts are bound to take
/// more impulse (see [`predicted_impulse`]). Surfaces of rigid bodies
/// in `border` move at the bodies' present velocities.
#[allow(clippy::too_many_arguments)]
pub(super) fn prepare_round(
    rod: &Rod,
    state: &RodState,
    ws: &mut Workspace,
    surfaces: &[crate::collider::Surface],
    border: Option<&crate::border::Border>,
    dt: f64,
    limit: Option<f64>,
    first_round: bool,
) -> Result<(), StepError> {
    contact::touches(state, ws, surfaces);
    if let Some(border) = border {
        border.set_touches(state, ws, surfaces);
        border.set_inertia(rod.masses(), ws, surfaces);
    } else {
        ws.inertia.clear();
    }
    let nodes = ws
        .filter
        .iter_mut()
        .zip(&mut ws.z)
        .zip(ws.trial.iter().zip(&state.constraints))
        .zip(ws.touches.iter().zip(&state.velocities));
    for (((s, z), (&trial, &constraint)), (touch, &v)) in nodes {
        (*s, *z) = contact::filter(constraint, trial, touch, v, dt);
    }
    if let Some(limit) = limit {
        let impulse = predicted_impulse(rod, state, ws, surfaces, dt, first_round);
        if impulse > limit {
            return Err(StepError::ImpulseTooLarge { impulse, limit });
        }
    }
    Ok(())
}

/// The contacts carried over from the last step as the trial active set
/// (those on a surface that no longer exists are dropped), with their
/// lagged normal forces (kinetic friction's) grown on at their last rate.
pub(super) fn carry_contacts(state: &RodState, ws: &mut Workspace, surfaces: usize, dt: f64) {
    let nodes = ws.trial.iter_mut().zip(&mut ws.lambda).zip(
        state
            .contacts
            .iter()
            .zip(&state.normal_forces)
            .zip(&ws.normal_force_rates),
    );
    for ((trial, lambda), ((&carried, &force), &rate)) in nodes {
        let valid = carried.surface().is_none_or(|k| k < surfaces);
        *trial = if valid { carried } else { Contact::Free };
        *lambda = if valid { (force + dt * rate).max(0.0) } else { 0.0 };
    }
}

/// The largest normal impulse a contact node of this round is bound to
/// take: its normal velocity change is prescribed (`z·n`, the node lands on
/// the surface), so while it stays in contact its reaction impulse is at
/// least `λ dt = m z·n − dt F·n`. The force F is estimated by the last
/// round's (in a step's first round, the last step's `m a − R`, its normal
/// part growing on as it grew over the last step; that round's active set
/// already holds the nodes the warm start lands, see [`contact::predict`]).
/// A node landing faster than `limit / m` makes this exceed the limit at
/// any dt, and the step would be rejected after its solves anyway. (Of the
/// rejections after a solve on the seed's bouncing ring, most missed the
/// limit by a few per cent while the ring was still being compressed: the
/// growth term catches them before the solve.)
fn predicted_impulse(
    rod: &Rod,
    state: &RodState,
    ws: &Workspace,
    surfaces: &[Surface],
    dt: f64,
    first_round: bool,
) -> f64 {
    let mass = rod.masses();
    let mut largest: f64 = 0.0;
    for i in 0..rod.nodes() {
        if state.constraints[i] != NodeConstraint::Free {
            continue;
        }
        if !limited(surfaces, ws.trial[i]) {
            continue;
        }
        let force = if first_round {
            state.last_force(i, mass[i])
        } else {
            ws.forces[i]
        };
        let n = ws.touches[i].normal;
        // A first round's force is the last step's: a normal force that was
        // growing is taken to grow on at the same rate.
        let growth = if first_round {
            dt * dt * ws.normal_force_rates[i].max(0.0)
        } else {
            0.0
        };
        largest = largest.max(mass[i] * ws.z[i].dot(&n) - dt * force.dot(&n) + growth);
    }
    largest
}
