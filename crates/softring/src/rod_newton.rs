//! One rod's parts of a Newton iteration (DESIGN §3), for a lone rod and
//! for every member of an island ([`crate::island`]): the starts, the
//! forces and their Jacobian at an iterate, the residual, the
//! factorisation of the rod's block and the update. [`crate::newton`]
//! runs the iteration itself over any [`crate::newton::System`].

use crate::error::StepError;
use crate::linalg::{LowRank, MatrixSink, SparseSolver};
use crate::math::{Mat2, Vec2};
use crate::newton::{Residual, System, Update};
use crate::rod::Rod;
use crate::settings::{Environment, STANDARD_GRAVITY, SolverSettings};
use crate::state::RodState;
use crate::terms::friction::KineticFriction;
use crate::terms::{bend, damping, friction, gravity, ring, stretch};
use crate::workspace::Workspace;

/// The force scale of a rod's tolerance: its weight (at least under
/// standard gravity), N.
pub(crate) fn force_scale(rod: &Rod, env: &Environment) -> f64 {
    rod.total_mass() * env.gravity.norm().max(STANDARD_GRAVITY)
}

/// The starts of a solve: in a step's first round, Δv = z (the free parts
/// zero) and the last step's acceleration continued; in later rounds (the
/// active set changed), the last round's solution under the new filter as
/// well. The cold start goes to `dv`, the warm one to `dv_base`.
pub(crate) fn set_starts(state: &RodState, ws: &mut Workspace, dt: f64, first_round: bool) {
    let starts = ws
        .dv
        .iter_mut()
        .zip(&mut ws.dv_base)
        .zip(ws.filter.iter().zip(&ws.z).zip(&state.accelerations));
    for ((dv, base), ((s, &z), &a)) in starts {
        let previous = if first_round { a * dt } else { *dv };
        *dv = z;
        *base = s * previous + z;
    }
}

/// `Δv = base + α δ`, the line search's iterate.
pub(crate) fn line_point(ws: &mut Workspace, alpha: f64) {
    for ((dv, &base), &delta) in ws.dv.iter_mut().zip(&ws.dv_base).zip(&ws.delta) {
        *dv = base + alpha * delta;
    }
}

/// The total force `F(x, v)` on every node, into `forces` (with kinetic
/// friction on sliding nodes if `friction` is given); with `jacobian`,
/// also `scale_x ∂F/∂x + scale_v ∂F/∂v` into its band and low-rank parts
/// (cleared first). Returns the gas pressure at `x`.
#[allow(clippy::too_many_arguments)]
pub fn evaluate_forces(
    rod: &Rod,
    state: &RodState,
    env: &Environment,
    x: &[Vec2],
    v: &[Vec2],
    forces: &mut [Vec2],
    friction: Option<&KineticFriction>,
    jacobian: Option<(&mut crate::linalg::BlockBand, &mut LowRank, f64, f64)>,
) -> Result<f64, StepError> {
    forces.fill(Vec2::zeros());
    // Energy terms add their gradients (−F) and `−scale_x ×` their Hessians.
    let (mut sink_x, jac_v) = match jacobian {
        Some((band, low_rank, sx, sv)) => {
            // A closed ring's pass sets every row of the band itself.
            if !rod.is_closed() {
                band.clear();
            }
            low_rank.clear();
            (
                Some(MatrixSink {
                    band,
                    low_rank,
                    scale: -sx,
                }),
                Some(sv),
            )
        }
        None => (None, None),
    };
    let p = if rod.is_closed() {
        ring::accumulate(rod, &state.gas, x, forces, sink_x.as_mut())?
    } else {
        stretch::accumulate(rod, x, forces, sink_x.as_mut())?;
        bend::accumulate(rod, x, forces, sink_x.as_mut())?;
        0.0
    };
    // Forces: the energy terms' negated gradient, plus the loads (gravity's
    // gradient taken in the same pass).
    for ((f, m), load) in forces.iter_mut().zip(rod.masses()).zip(&state.external_forces) {
        *f = gravity::node_load(*m, env.gravity, *load) - *f;
    }
    let mut sink_v = match (sink_x, jac_v) {
        (Some(s), Some(sv)) => Some(MatrixSink {
            band: s.band,
            low_rank: s.low_rank,
            scale: sv,
        }),
        _ => None,
    };
    damping::accumulate(rod, x, v, forces, sink_v.as_mut());
    if let Some(kf) = friction {
        friction::accumulate(kf, v, forces, sink_v.as_mut());
    }
    if !crate::math::all_finite(forces) {
        return Err(StepError::NonFinite);
    }
    Ok(p)
}

/// One Newton iteration (assemble, factor, solve, update) at the iterate the
/// workspace holds from the last [`step`](crate::step::step) of this rod and state, with that
/// step's residual as right-hand side. `step` runs the same code; this entry
/// point exists to time an iteration on its own.
pub fn newton_iteration(
    rod: &Rod,
    state: &RodState,
    ws: &mut Workspace,
    env: &Environment,
    settings: &SolverSettings,
    dt: f64,
) -> Result<Update, StepError> {
    let mut one = crate::step::Lone { rod, state, ws, env };
    let theta = settings.theta;
    let mut system = crate::island::Island {
        rings: &mut one,
        coupling: None,
        border: None,
        theta,
        dt,
    };
    system.newton_update((theta, theta * theta * dt * dt, theta * dt), false)
}

/// Rounding of a coordinate perturbs a node's force through its own and
/// its neighbours' stiffness: this many times the diagonal one covers it.
const ROUNDING_FLOOR_FACTOR: f64 = 8.0;

/// Evaluates the forces at the iterate `ws.dv` (into `ws.forces`);
/// `ws.x_theta` holds x_θ relative to node 0's start position. With
/// `matrix = Some((sx, sv))`, also the force Jacobian
/// `sx ∂F/∂x + sv ∂F/∂v` (into `ws.band` and `ws.low_rank`), for a Newton
/// update at this iterate. Returns the gas pressure at x_θ.
pub(crate) fn iterate(
    rod: &Rod,
    state: &RodState,
    ws: &mut Workspace,
    env: &Environment,
    dt: f64,
    theta: f64,
    matrix: Option<(f64, f64)>,
) -> Result<f64, StepError> {
    kinematics(state, ws, dt, theta);
    forces(rod, state, ws, env, dt, theta, matrix)
}

/// The iterate's v_θ and x_θ from its Δv (the first half of [`iterate`]:
/// an island checks its rods' paths against each other between the two).
pub(crate) fn kinematics(state: &RodState, ws: &mut Workspace, dt: f64, theta: f64) {
    // Every force is translation invariant, so they are evaluated in
    // coordinates relative to node 0's start position: positions far from
    // the world origin then keep their precision (the rounding of x_θ sets
    // the floor of the residual).
    let origin = state.positions[0];
    let nodes = ws
        .dv
        .iter()
        .zip(&ws.filter)
        .zip(state.velocities.iter().zip(&state.positions))
        .zip(ws.v_theta.iter_mut().zip(ws.x_theta.iter_mut()));
    for (((&dv, s), (&v, &x)), (v_theta, x_theta)) in nodes {
        *v_theta = v + dv;
        // Backward Euler (θ = 1) mixes nothing: v_θ = v⁺ throughout.
        if theta != 1.0 {
            *v_theta -= (1.0 - theta) * (s * dv);
        }
        *x_theta = (x - origin) + theta * dt * *v_theta;
    }
}

/// The forces at the iterate whose v_θ and x_θ [`kinematics`] set (the
/// second half of [`iterate`]); returns the gas pressure at x_θ.
pub(crate) fn forces(
    rod: &Rod,
    state: &RodState,
    ws: &mut Workspace,
    env: &Environment,
    dt: f64,
    theta: f64,
    matrix: Option<(f64, f64)>,
) -> Result<f64, StepError> {
    ws.pressure = forces_at_iterate(rod, state, ws, env, dt, theta, matrix)?;
    Ok(ws.pressure)
}

/// The negated residual at the iterate whose forces `ws.forces` holds
/// (into `ws.rhs`), and its norms.
pub(crate) fn residual_norms(rod: &Rod, ws: &mut Workspace, dt: f64) -> Result<Residual, StepError> {
    let mass = rod.masses();
    let (mut max2, mut merit): (f64, f64) = (0.0, 0.0);
    let (inverse_mass, inverse_dt) = (rod.inverse_masses(), 1.0 / dt);
    let nodes = ws
        .dv
        .iter()
        .zip(&ws.filter)
        .zip(ws.forces.iter().zip(&ws.z))
        .zip(mass.iter().zip(inverse_mass))
        .zip(ws.rhs.as_chunks_mut::<2>().0);
    for ((((&dv, s), (&f, &z)), (&m, &inv_m)), rhs) in nodes {
        let r = dv - (dt * inv_m) * (s * f) - z;
        *rhs = [-r.x, -r.y];
        let f2 = (m * inverse_dt).powi(2) * r.norm_squared();
        // (A NaN is caught through the merit below: no NaN-aware max.)
        if f2 > max2 {
            max2 = f2;
        }
        merit += f2;
    }
    if !merit.is_finite() {
        return Err(StepError::NonFinite);
    }
    Ok(Residual {
        max: max2.sqrt(),
        merit,
        pressure: ws.pressure,
    })
}

/// Whether the stretch force is the midpoint discrete gradient
/// ([`stretch::midpoint_gradient`]): at θ = ½, the midpoint rule.
fn discrete_gradient(theta: f64) -> bool {
    theta == 0.5
}

/// [`evaluate_forces`] at the workspace's x_θ, v_θ (into `ws.forces`), with
/// kinetic friction on the trial contacts; with `matrix = Some((sx, sv))`
/// also `sx ∂F/∂x + sv ∂F/∂v` into `ws.band` and `ws.low_rank`.
fn forces_at_iterate(
    rod: &Rod,
    state: &RodState,
    ws: &mut Workspace,
    env: &Environment,
    dt: f64,
    theta: f64,
    matrix: Option<(f64, f64)>,
) -> Result<f64, StepError> {
    // An iterate whose path meets the rod itself is refused before any
    // force is evaluated.
    if ws.self_contact.active() {
        check_self_contact_path(rod, state, ws, dt)?;
    }
    let pressure = {
        let friction = kinetic_friction(rod, &ws.trial, &ws.touches, &ws.lambda, env, dt);
        let pressure = evaluate_forces(
            rod,
            state,
            env,
            &ws.x_theta,
            &ws.v_theta,
            &mut ws.forces,
            friction.as_ref(),
            matrix.map(|(sx, sv)| (&mut ws.band, &mut ws.low_rank, sx, sv)),
        )?;
        // The friction part alone: with the reaction, a contact's whole
        // force on its node (see `RodState::friction_forces`).
        ws.friction.fill(Vec2::zeros());
        if let Some(kf) = &friction {
            friction::accumulate(kf, &ws.v_theta, &mut ws.friction, None);
        }
        pressure
    };
    if discrete_gradient(theta) {
        let mut sink = matrix.map(|(sx, _)| MatrixSink {
            band: &mut ws.band,
            low_rank: &mut ws.low_rank,
            scale: -sx,
        });
        // Only edges enter: the start positions serve as they are.
        stretch::midpoint_correction(rod, &state.positions, &ws.x_theta, &mut ws.forces, sink.as_mut())?;
    }
    if ws.self_contact.active() {
        let mut sink = matrix.map(|(sx, _)| MatrixSink {
            band: &mut ws.band,
            low_rank: &mut ws.low_rank,
            scale: -sx,
        });
        ws.self_contact
            .accumulate(&ws.barrier, &ws.x_theta, &mut ws.forces, sink.as_mut());
        let mut sink = matrix.map(|(_, sv)| MatrixSink {
            band: &mut ws.band,
            low_rank: &mut ws.low_rank,
            scale: sv,
        });
        ws.self_contact
            .add_friction(rod.friction(), &ws.v_theta, dt, &mut ws.forces, sink.as_mut());
    }
    Ok(pressure)
}

/// Self contact's sweep and path check (see [`crate::pairs`]) for the
/// iterate's path, from the start positions to `x + dt v_θ` (relative to
/// node 0's start position, as x_θ).
fn check_self_contact_path(
    rod: &Rod,
    state: &RodState,
    ws: &mut Workspace,
    dt: f64,
) -> Result<(), StepError> {
    let origin = state.positions[0];
    if ws
        .self_contact
        .clear_without_pairs(&state.positions, &ws.v_theta, origin, dt)
    {
        return Ok(());
    }
    let path = ws
        .path_start
        .iter_mut()
        .zip(&mut ws.path_end)
        .zip(state.positions.iter().zip(&ws.v_theta));
    for ((start, end), (&x, &v)) in path {
        *start = x - origin;
        *end = *start + dt * v;
    }
    let masses = if ws.inertia.is_empty() {
        rod.masses()
    } else {
        &ws.inertia
    };
    ws.self_contact.check_path(
        &ws.barrier,
        &ws.path_start,
        &ws.path_end,
        &state.velocities,
        masses,
    )
}

/// The converged iterate's self contact at the end of the step: its path
/// checked once more, the smallest gap at the end and the pairs within
/// reach there.
pub(crate) fn self_contact_at_end(
    rod: &Rod,
    state: &RodState,
    ws: &mut Workspace,
    dt: f64,
) -> Result<(f64, usize), StepError> {
    if !ws.self_contact.active() {
        return Ok((f64::INFINITY, 0));
    }
    check_self_contact_path(rod, state, ws, dt)?;
    let within = ws.self_contact.within_reach(&ws.barrier, &ws.path_end);
    Ok((ws.self_contact.end_gap(), within))
}

/// The friction term's view of the trial contacts, if any node slides.
fn kinetic_friction<'a>(
    rod: &'a Rod,
    contacts: &'a [crate::collider::Contact],
    touches: &'a [crate::collider::Touch],
    normal_forces: &'a [f64],
    env: &'a Environment,
    dt: f64,
) -> Option<KineticFriction<'a>> {
    contacts
        .iter()
        .any(|c| matches!(c, crate::collider::Contact::Sliding(_)))
        .then(|| KineticFriction {
            contacts,
            surfaces: &env.surfaces,
            touches,
            normal_forces,
            masses: rod.masses(),
            dt,
        })
}

/// The last resort start, when neither the warm nor the cold one can be
/// evaluated: the free velocity components stop for the step (`v_θ` loses
/// its free part, `Δv = z − S v/θ`), so free nodes stay where they are and
/// constrained ones move as prescribed.
pub(crate) fn still_start(state: &RodState, ws: &mut Workspace, theta: f64) {
    let nodes = ws
        .dv
        .iter_mut()
        .zip(&ws.filter)
        .zip(ws.z.iter().zip(&state.velocities));
    for ((dv, s), (&z, &v)) in nodes {
        *dv = z - (s * v) / theta;
    }
}

/// Swaps the current iterate (Δv, x_θ, v_θ, forces, residual) with the spare.
pub(crate) fn swap_iterates(ws: &mut Workspace) {
    std::mem::swap(&mut ws.dv, &mut ws.dv_base);
    std::mem::swap(&mut ws.forces, &mut ws.forces_spare);
    std::mem::swap(&mut ws.friction, &mut ws.friction_spare);
    std::mem::swap(&mut ws.rhs, &mut ws.rhs_spare);
    std::mem::swap(&mut ws.x_theta, &mut ws.x_theta_spare);
    std::mem::swap(&mut ws.v_theta, &mut ws.v_theta_spare);
}

/// The Newton system of one rod at the current iterate: assembles
/// `M − S A S`, `A = sx ∂F/∂x + sv ∂F/∂v` (unless `assembled`: the
/// residual evaluation there already left A in the workspace), in the
/// band and the low-rank terms' left vectors, and its right-hand side
/// `−M S r` in `ws.rhs`; the rod's own factors are then stale (see
/// [`factor_own`]). Returns the residual's rounding floor.
pub(crate) fn project_system(
    rod: &Rod,
    state: &RodState,
    ws: &mut Workspace,
    env: &Environment,
    (theta, sx, sv): (f64, f64, f64),
    dt: f64,
    assembled: bool,
) -> Result<f64, StepError> {
    let n = rod.nodes();
    let mass = rod.masses();
    if !assembled {
        forces_at_iterate(rod, state, ws, env, dt, theta, Some((sx, sv)))?;
    }
    // The Newton system J δ = −r with J = I − S M⁻¹ A, multiplied by M and
    // restricted to the free components (δ's constrained components are
    // zero): K δ = −M S r with K = M − S A S, symmetric where A is (all but the
    // midpoint discrete gradient of the stretch, at θ = ½). On the
    // way, the largest diagonal stiffness |A_ii|/(θ²dt²) and coordinate, for
    // the rounding floor.
    let (mut stiffness, mut extent): (f64, f64) = (0.0, 0.0);
    // Free nodes (most of them) have S = I: one pass changes every block's
    // sign (projecting only the diagonal blocks of constrained nodes), and a
    // second one applies S_i from the left to the rows and from the right
    // to the columns of the few constrained nodes: −S_i A_ij S_j in all.
    let identity = Mat2::identity();
    let h = crate::linalg::HALF_BAND;
    let nodes = ws
        .band
        .rows_mut()
        .iter_mut()
        .zip(ws.rhs.as_chunks_mut::<2>().0)
        .zip(ws.filter.iter().zip(&ws.x_theta).zip(mass));
    for ((row, rhs), ((&si, x), &m)) in nodes {
        // Plain comparisons: the floor is an estimate, and a NaN here is
        // caught by the factorisation or the residual.
        for c in x.iter() {
            if c.abs() > extent {
                extent = c.abs();
            }
        }
        let (before, rest) = row.split_at_mut(h);
        let (diagonal, after) = rest.split_first_mut().expect("the diagonal slot");
        for block in before.iter_mut().chain(after) {
            *block = -*block;
        }
        for c in diagonal.iter() {
            if c.abs() > stiffness {
                stiffness = c.abs();
            }
        }
        let projected = if si == identity {
            *diagonal
        } else {
            si * *diagonal * si
        };
        *diagonal = m * identity - projected;
        let r = Vec2::new(rhs[0], rhs[1]);
        let r = if si == identity { r } else { si * r } * m;
        *rhs = [r.x, r.y];
    }
    let constrained = |s: &Mat2| *s != identity;
    if ws.filter.iter().any(constrained) {
        // Slot d of node j names column j + d (mod n; open rods have zero
        // blocks past their ends).
        for c in (0..n).filter(|&c| constrained(&ws.filter[c])) {
            let sc = ws.filter[c];
            let (before, rest) = ws.band.row_mut(c).split_at_mut(h);
            for block in before.iter_mut().chain(&mut rest[1..]) {
                *block = sc * *block;
            }
        }
        for c in (0..n).filter(|&c| constrained(&ws.filter[c])) {
            let sc = ws.filter[c];
            for slot in (0..crate::linalg::SLOTS).filter(|&slot| slot != h) {
                // Node j = c − d, d = slot − h, has column c in this slot.
                let j = (c + n + h - slot) % n;
                let block = &mut ws.band.row_mut(j)[slot];
                *block *= sc;
            }
        }
    }
    let floor = ROUNDING_FLOOR_FACTOR * f64::EPSILON * (stiffness / sx) * extent;
    let rank = ws.low_rank.len();
    while ws.left.len() < rank {
        ws.left.push(vec![0.0; 2 * n]);
    }
    for k in 0..rank {
        let (c, u) = ws.low_rank.term_mut(k);
        let c = *c;
        let left = ws.left[k].as_chunks_mut::<2>().0;
        for ((u, left), s) in u.as_chunks_mut::<2>().0.iter_mut().zip(left).zip(&ws.filter) {
            let mut su = Vec2::new(u[0], u[1]);
            if *s != identity {
                su = s * su;
                *u = [su.x, su.y];
            }
            *left = [-c * su.x, -c * su.y];
        }
    }
    ws.factored.valid = false;
    ws.factored.floor = floor;
    Ok(floor)
}

/// Factors the rod's own system as [`project_system`] left it (banded
/// part, low-rank part by Woodbury) and solves it in place in `ws.rhs`;
/// the factors are then held for chord iterations with these
/// coefficients and filter.
pub(crate) fn factor_own(ws: &mut Workspace, (theta, sx, sv): (f64, f64, f64)) -> Result<(), StepError> {
    // The midpoint discrete gradient's Jacobian is not symmetric: LU.
    if discrete_gradient(theta) {
        ws.solver.factor(&ws.band)
    } else {
        ws.solver.factor_symmetric(&ws.band)
    }
    .map_err(|_| StepError::Singular)?;
    ws.woodbury
        .solve(
            &mut ws.solver as &mut dyn SparseSolver,
            &ws.left,
            &ws.low_rank,
            &mut ws.rhs,
        )
        .map_err(|_| StepError::Singular)?;
    let factored = &mut ws.factored;
    (factored.valid, factored.sx, factored.sv) = (true, sx, sv);
    factored.filter.copy_from_slice(&ws.filter);
    Ok(())
}

/// A chord update's right-hand side `M S r` in `ws.rhs` (from the negated
/// residual there), the iterate saved in `dv_base`.
pub(crate) fn chord_rhs(rod: &Rod, ws: &mut Workspace) {
    ws.dv_base.copy_from_slice(&ws.dv);
    let nodes = ws
        .rhs
        .as_chunks_mut::<2>()
        .0
        .iter_mut()
        .zip(&ws.filter)
        .zip(rod.masses());
    for ((rhs, s), &m) in nodes {
        let r = s * Vec2::new(rhs[0], rhs[1]) * m;
        *rhs = [r.x, r.y];
    }
}

/// Takes the full update `δ` from `ws.rhs`: the iterate is saved in
/// `dv_base`, the direction in `delta` (for the line search). Returns the
/// force-scaled size `max_i m_i |δ_i| / dt`.
pub(crate) fn apply_update(rod: &Rod, ws: &mut Workspace, dt: f64) -> Result<f64, StepError> {
    let mut largest: f64 = 0.0;
    let nodes = ws
        .rhs
        .as_chunks::<2>()
        .0
        .iter()
        .zip(rod.masses())
        .zip(ws.dv.iter_mut().zip(&mut ws.dv_base).zip(&mut ws.delta));
    for ((&[x, y], &m), ((dv, base), delta)) in nodes {
        let d = Vec2::new(x, y);
        *base = *dv;
        *delta = d;
        *dv += d;
        let size2 = m * m * d.norm_squared();
        if size2 > largest {
            largest = size2;
        }
    }
    if !crate::math::all_finite_values(&ws.rhs) {
        return Err(StepError::NonFinite);
    }
    Ok(largest.sqrt() / dt)
}
