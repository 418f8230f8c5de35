//! Newton's method for one implicit step at a fixed active set (DESIGN §3).
//!
//! Unknown Δv; `v⁺ = v + Δv`; `v_θ = v + θ SΔv + (I − S)Δv` (free
//! components mix old and new velocity by θ, constrained components move at
//! their prescribed new velocity, so a contact node lands exactly on its
//! surface); `x⁺ = x + dt v_θ`; forces at `x_θ = x + θ dt v_θ`, `v_θ`.
//! Residual `r = Δv − dt W F(x_θ, v_θ) − z`, `W_i = S_i/m_i`; Newton matrix
//! `J = I − W A`, `A = θ²dt² ∂F/∂x + θ dt ∂F/∂v` (the constrained components
//! of Δv equal z from the start, so their columns never act), solved in the
//! symmetric form `(M − S A S) δ = −M S r` (DESIGN §3).
//!
//! This module is the iteration (warm and cold starts, line search, chord
//! steps, convergence) over a [`System`]; one rod's parts of it are in
//! [`crate::rod_newton`].

use crate::error::StepError;
use crate::settings::SolverSettings;

/// Shortest step length of the backtracking line search.
const MIN_STEP_LENGTH: f64 = 1.0 / 64.0;

/// Halvings of the line search's step length before an update whose
/// iterates cannot be evaluated (a fold, an inverted area) fails the solve:
/// the step length is then below 1e-12.
const MAX_HALVINGS: usize = 40;

/// A warm start whose residual is below this multiple of the weight is
/// taken without trying the cold one: in a step's first round (the last
/// step's acceleration continued), and in later rounds (the last round's
/// solution under the new active set). Over the bundled scenes and the tick
/// benchmark's rings, 3 takes the same steps with as many or fewer
/// iterations as 0.3 (the value before the force evaluation got cheaper)
/// and 1.5–3.5 % fewer instructions; 10 starts to add iterations on the
/// sloped scene. The cold start stays for the warm starts that are far
/// off (a landing the last acceleration did not foresee).
const WARM_ENOUGH: f64 = 3.0;

/// A chord iteration must shrink the residual's mass-weighted norm by at
/// least this factor, or the next iteration rebuilds the matrix (and a
/// Newton step must have, for chord iterations to follow it). Over the
/// bundled scenes 0.03–0.1 cost the same work; 0.05 keeps the linear solves
/// per Newton solve below 4, 0.25 and more take over 4, and 0.5 spends
/// the iteration cap on slow chord iterations in hard steps.
const CHORD_CONTRACTION: f64 = 0.05;

/// A round's solve with an early judgement is judged when its residual
/// is within this multiple of the tolerance: far enough to tell whether
/// the active set changes (then the round ends there and the next one
/// starts from its iterate), and only a round that does not goes on to
/// the tolerance.
const ROUND_TOLERANCE: f64 = 1e3;

/// A converged Newton solve (or one its early judgement stopped short:
/// see `changed_early`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Solved {
    /// Newton iterations (linear solves).
    pub iterations: usize,
    /// Of those, the ones that built and factored a new matrix (the others
    /// were chord iterations).
    pub factorizations: usize,
    /// Final force-scaled residual, N.
    pub residual: f64,
    /// Whether the early judgement found the round's active set changed
    /// (the solve then stopped short of the tolerance).
    pub changed_early: bool,
    /// Gas pressure at x_θ, N/m.
    pub pressure: f64,
}

/// What Newton's method needs of the system it solves: one rod alone
/// or rods in contact stepped together
/// ([`Island`](crate::island::Island)). The unknowns are every node's Δv;
/// the iterate, its spare (the line search's base) and the update live in
/// the rods' workspaces.
pub(crate) trait System {
    /// The step's θ and dt.
    fn theta_dt(&self) -> (f64, f64);
    /// The force scale of the tolerance (a weight, N).
    fn force_scale(&mut self) -> f64;
    /// Sets the starts: `dv` the cold one, `dv_base` the warm one.
    fn start(&mut self, first_round: bool);
    /// Clears the residual history, with room for `capacity` entries.
    fn clear_history(&mut self, capacity: usize);
    /// Appends to the residual history.
    fn record(&mut self, residual: f64);
    /// The rounding floor of the held factors, if they were made for these
    /// coefficients and filter (a chord iteration may reuse them).
    fn reusable_factors(&mut self, sx: f64, sv: f64) -> Option<f64>;
    /// Marks the held factors stale.
    fn invalidate_factors(&mut self);
    /// Swaps the iterate with its spare.
    fn swap_iterates(&mut self);
    /// The last resort start (see [`still_start`]).
    fn still_start(&mut self);
    /// The residual at the iterate, with the force Jacobian if asked.
    fn residual(&mut self, matrix: Option<(f64, f64)>) -> Result<Residual, StepError>;
    /// A Newton update of the iterate (see
    /// [`project_system`](crate::rod_newton::project_system), saving the
    /// iterate in `dv_base` and the direction in `delta`).
    fn newton_update(&mut self, coefficients: (f64, f64, f64), assembled: bool) -> Result<Update, StepError>;
    /// A chord update with the held factors (see [`chord_update`]).
    fn chord_update(&mut self) -> Result<(), StepError>;
    /// Back to the iterate before the last update.
    fn restore_base(&mut self);
    /// The iterate `base + α δ` of the line search.
    fn line_point(&mut self, alpha: f64);
}

/// Solves the step's nonlinear system for every node's Δv, with the
/// filter and z already in the workspaces. Leaves the converged iterate
/// (Δv, x_θ, v_θ, forces) in the workspaces; the states are not touched.
/// With `early`, the active set is judged by it (see `ROUND_TOLERANCE`):
/// it returns whether the round is settled, and if so the solve goes on
/// to the tolerance; else it stops there, and the iterate it leaves is
/// the next round's start, not a converged one.
pub(crate) fn solve<S: System>(
    system: &mut S,
    settings: &SolverSettings,
    first_round: bool,
    mut early: Option<&mut dyn FnMut(&mut S) -> bool>,
) -> Result<Solved, StepError> {
    let (theta, dt) = system.theta_dt();
    system.start(first_round);
    let force_scale = system.force_scale();
    let full_tol = settings.newton_tol * force_scale;
    let mut tol = if early.is_some() {
        ROUND_TOLERANCE * full_tol
    } else {
        full_tol
    };
    let (sx, sv) = (theta * theta * dt * dt, theta * dt);
    system.clear_history(settings.newton_max_iter + 1);
    let (mut iterations, mut factorizations) = (0, 0);
    // Of the two starts the smaller residual wins; the warm one (in
    // `dv_base`) is tried first, and if it is already close (see
    // `WARM_ENOUGH`) the cold one is not evaluated at all (the cold start's
    // residual is about each free node's weight).
    // Chord iterations reuse factors made for the same coefficients and
    // filter (this solve's, or an earlier step's) while they converge fast.
    // Without such factors the first iteration is a Newton one at the warm
    // start (when that is taken), so its matrix is assembled along with
    // the warm start's forces (the held factors' low-rank vectors are then
    // overwritten: they are marked stale).
    let reusable = if settings.jacobian_reuse {
        system.reusable_factors(sx, sv)
    } else {
        None
    };
    let mut chord = reusable.is_some();
    let with_matrix = (!chord).then_some((sx, sv));
    if with_matrix.is_some() {
        system.invalidate_factors();
    }
    system.swap_iterates();
    let warm = system.residual(with_matrix);
    let mut assembled = with_matrix.is_some() && warm.is_ok();
    // A start whose forces cannot be evaluated (a hinge folded, the area
    // inverted) counts as infinitely far off; if both are, the nodes start
    // from standing still (`still_start`), where the forces are the start
    // state's own.
    let mut current = match warm {
        Ok(w) if w.max <= tol.max(WARM_ENOUGH * force_scale) => w,
        _ => {
            system.swap_iterates();
            let cold = system.residual(None);
            match (warm, cold) {
                (Ok(w), Ok(c)) if w.merit < c.merit => {
                    system.swap_iterates();
                    w
                }
                (Ok(w), Err(_)) => {
                    system.swap_iterates();
                    w
                }
                (_, Ok(c)) => {
                    assembled = false;
                    c
                }
                (Err(_), Err(_)) => {
                    assembled = false;
                    system.still_start();
                    system.residual(None)?
                }
            }
        }
    };
    // The tolerance, raised to the rounding floor of the residual where that
    // is higher: for very fine or stiff rods the forces that one rounding of
    // the coordinates makes (~EI·ε·|x|/l̄⁴ per node) exceed the tolerance.
    let mut floor = reusable.unwrap_or(0.0);
    let mut reachable = tol.max(floor);
    let mut changed_early = false;
    loop {
        system.record(current.max);
        if current.max <= reachable {
            match early.take() {
                // Short of the tolerance: judged here, and if settled on
                // to the tolerance from this iterate.
                Some(judge) if current.max > full_tol.max(floor) => {
                    if !judge(system) {
                        changed_early = true;
                        break;
                    }
                    tol = full_tol;
                    reachable = tol.max(floor);
                }
                _ => break,
            }
        }
        if iterations == settings.newton_max_iter {
            return Err(StepError::NotConverged {
                iterations,
                residual: current.max,
                tolerance: reachable,
            });
        }
        iterations += 1;
        if chord {
            let next = system.chord_update().and_then(|()| system.residual(None));
            match next {
                Ok(next) if next.merit <= CHORD_CONTRACTION * CHORD_CONTRACTION * current.merit => {
                    current = next;
                    continue;
                }
                // Slow but downhill: keep the iterate, rebuild the matrix.
                Ok(next) if next.merit < current.merit => current = next,
                // Uphill or unevaluable: back to the iterate before it.
                _ => {
                    system.restore_base();
                    current = system.residual(None)?;
                }
            }
            chord = false;
            continue;
        }
        let update = system.newton_update((theta, sx, sv), assembled)?;
        assembled = false;
        factorizations += 1;
        floor = update.floor;
        reachable = tol.max(floor);
        let before = current.merit;
        // Backtracking on the mass-weighted residual norm ‖m r‖₂, for which
        // the Newton direction is a descent direction; an iterate whose
        // forces cannot be evaluated (a fold, an inverted area) counts as
        // infinitely worse, and the search goes on shortening past
        // `MIN_STEP_LENGTH` until it can be (the iterate it started from
        // could), `MAX_HALVINGS` times at most.
        let mut alpha = 1.0;
        let mut halvings = 0;
        current = loop {
            match system.residual(None) {
                Ok(next)
                    if next.merit <= (1.0 - 1e-4 * alpha) * current.merit || alpha <= MIN_STEP_LENGTH =>
                {
                    break next;
                }
                Err(e) if halvings == MAX_HALVINGS => return Err(e),
                _ => {
                    halvings += 1;
                    alpha *= 0.5;
                    system.line_point(alpha);
                }
            }
        };
        // Chord iterations follow only a full Newton step that converged
        // fast: the iterate is then close enough for the matrix to serve on.
        chord = settings.jacobian_reuse
            && alpha == 1.0
            && current.merit <= CHORD_CONTRACTION * CHORD_CONTRACTION * before;
    }
    Ok(Solved {
        iterations,
        factorizations,
        residual: current.max,
        changed_early,
        pressure: current.pressure,
    })
}

/// What one Newton update did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Update {
    /// Force-scaled size of the update, `max_i m_i |δ_i| / dt`, N.
    pub size: f64,
    /// Estimated rounding floor of the force residual at this iterate,
    /// `8 ε max_i |A_ii|/(θ²dt²) · max_i |x_θ,i|`, N: the residual cannot be
    /// resolved below the forces that one rounding of the coordinates makes.
    pub floor: f64,
}

/// The residual at the iterate `ws.dv`.
#[derive(Clone, Copy)]
pub(crate) struct Residual {
    /// Force-scaled max norm `max_i m_i |r_i| / dt`, N.
    pub(crate) max: f64,
    /// Squared mass-weighted norm `Σ (m_i |r_i| / dt)²`: the line search merit.
    pub(crate) merit: f64,
    /// Gas pressure at x_θ.
    pub(crate) pressure: f64,
}
