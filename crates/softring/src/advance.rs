//! Adaptive time stepping (DESIGN §5) and [`Simulation`], which bundles one
//! rod with its state, workspace, settings and controller.

use crate::error::{BuildError, StepError};
use crate::math::Vec2;
use crate::rod::Rod;
use crate::settings::{Environment, SolverSettings};
use crate::sleep::Sleep;
use crate::state::RodState;
use crate::step::{StepReport, step, step_limited};
use crate::workspace::Workspace;
use thiserror::Error;

/// A remainder this small relative to dt is merged into the step before it.
const SLIVER: f64 = 1e-6;

/// The time step controller: the current dt, carried across advances.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TimeStepController {
    /// The step size the next step will try, s.
    pub dt: f64,
}

impl TimeStepController {
    /// Starts at `settings.dt_max`.
    pub fn new(settings: &SolverSettings) -> TimeStepController {
        TimeStepController { dt: settings.dt_max }
    }

    /// After a failed step of size `dt`: for a contact impulse over the
    /// limit, `dt ← (0.3ρ + 0.45) dt` with ρ = limit/impulse (DESIGN §5);
    /// for anything else (a Newton failure, an unsettled active set), half;
    /// never below `dt_min`.
    pub fn reject(&mut self, dt: f64, error: &StepError, settings: &SolverSettings) {
        let factor = match *error {
            StepError::ImpulseTooLarge { impulse, limit } => 0.3 * (limit / impulse) + 0.45,
            _ => 0.5,
        };
        self.dt = (factor * dt).max(settings.dt_min);
    }

    /// After an accepted step of full size: grow by `0.6ρ + 0.4` where
    /// ρ = limit / impulse is the margin of the impulse criterion, up to
    /// `dt_max` (DESIGN §5; a step without contact, or without the
    /// criterion, goes straight back to `dt_max`). An earlier version capped
    /// the growth at ×2 per step; since rejections cost little (see
    /// [`step`]'s impulse prediction) the formula alone does better (2.7–4 %
    /// less work over the bundled scenes).
    pub fn accept(&mut self, impulse_margin: Option<f64>, settings: &SolverSettings) {
        let growth = match impulse_margin {
            Some(rho) if rho <= 1.0 => 1.0,
            Some(rho) => 0.6 * rho + 0.4,
            None => f64::INFINITY,
        };
        self.dt = (self.dt * growth).min(settings.dt_max);
    }
}

/// Statistics of one [`advance`].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct AdvanceStats {
    /// Steps accepted.
    pub accepted: usize,
    /// Steps rejected and retried with a smaller dt.
    pub rejected: usize,
    /// Newton iterations over all accepted steps.
    pub newton_iterations: usize,
    /// Of those, the ones that factored a new matrix.
    pub factorizations: usize,
    /// Smallest accepted dt, s (∞ if none).
    pub dt_smallest: f64,
    /// Largest accepted dt, s.
    pub dt_largest: f64,
    /// Largest contact impulse of an accepted step, N·s.
    pub max_impulse: f64,
    /// Active-set rounds over all accepted steps.
    pub rounds: usize,
    /// Accepted steps whose contact impulse exceeded the limit: taken at
    /// `dt_min`, where shrinking cannot meet it (every step in fixed-step
    /// mode, `dt_min == dt_max`).
    pub over_impulse_limit: usize,
    /// Smallest self-contact gap at the end of an accepted step, m (see
    /// [`StepReport::self_gap`]; ∞ if no pair came within the barrier's
    /// reach, and never negative: a step cannot close a gap).
    pub min_self_gap: f64,
    /// Smallest gap between two rods' surfaces at the end of an accepted
    /// step, m (see [`StepReport::ring_gap`]; ∞ if no two rods came within
    /// the barrier's reach; never negative).
    pub min_ring_gap: f64,
}

impl AdvanceStats {
    /// No steps yet (`dt_smallest` = ∞).
    pub fn new() -> Self {
        AdvanceStats {
            dt_smallest: f64::INFINITY,
            min_self_gap: f64::INFINITY,
            min_ring_gap: f64::INFINITY,
            ..Default::default()
        }
    }

    /// Mean Newton iterations per accepted step.
    pub fn mean_iterations(&self) -> f64 {
        self.newton_iterations as f64 / self.accepted.max(1) as f64
    }

    /// Adds another advance's figures.
    pub fn merge(&mut self, other: &AdvanceStats) {
        self.accepted += other.accepted;
        self.rejected += other.rejected;
        self.newton_iterations += other.newton_iterations;
        self.factorizations += other.factorizations;
        self.dt_smallest = self.dt_smallest.min(other.dt_smallest);
        self.dt_largest = self.dt_largest.max(other.dt_largest);
        self.max_impulse = self.max_impulse.max(other.max_impulse);
        self.rounds += other.rounds;
        self.over_impulse_limit += other.over_impulse_limit;
        self.min_self_gap = self.min_self_gap.min(other.min_self_gap);
        self.min_ring_gap = self.min_ring_gap.min(other.min_ring_gap);
    }

    /// Counts one accepted step.
    pub fn record(&mut self, report: &StepReport) {
        self.accepted += 1;
        self.newton_iterations += report.iterations;
        self.factorizations += report.factorizations;
        self.rounds += report.rounds;
        self.dt_smallest = self.dt_smallest.min(report.dt);
        self.dt_largest = self.dt_largest.max(report.dt);
        self.max_impulse = self.max_impulse.max(report.max_contact_impulse);
        self.min_self_gap = self.min_self_gap.min(report.self_gap);
        self.min_ring_gap = self.min_ring_gap.min(report.ring_gap);
    }
}

/// Attempts (accepted and rejected steps) an [`advance`] of duration T may
/// take: `STEP_BUDGET_PER_MIN_STEP · ⌈T/dt_min⌉ + STEP_BUDGET_SLACK`. An
/// accepted step that is not the last covers at least `dt_min`, so at most
/// ⌈T/dt_min⌉ + 1 steps are accepted; the rest of the budget is for
/// rejections (a run of them shrinks dt by at least a quarter each, down to
/// the floor). An advance that uses it all up fails with
/// [`StepError::StepBudgetExhausted`] at the time it reached.
pub const STEP_BUDGET_PER_MIN_STEP: usize = 4;

/// See [`STEP_BUDGET_PER_MIN_STEP`].
pub const STEP_BUDGET_SLACK: usize = 64;

/// The attempt budget of an advance of `duration` seconds (see
/// [`STEP_BUDGET_PER_MIN_STEP`]), saturating for absurd ratios.
pub fn step_budget(duration: f64, dt_min: f64) -> usize {
    let steps = (duration / dt_min).ceil();
    let steps = if steps.is_finite() && steps >= 0.0 {
        steps.min(usize::MAX as f64 / 8.0) as usize
    } else {
        0
    };
    steps
        .saturating_mul(STEP_BUDGET_PER_MIN_STEP)
        .saturating_add(STEP_BUDGET_SLACK)
}

/// Advances `state` by exactly `duration` seconds with adaptive substeps:
/// a failed step is retried with a smaller dt (see
/// [`TimeStepController::reject`]); a step that fails while the controller
/// is at `dt_min` stops the advance with an error, the state at its last
/// accepted step. The last substep is clipped to land on `duration`; the
/// controller's dt carries over to the next call.
///
/// Every loop is bounded (DESIGN §5): "at the floor" is the controller's
/// state (`dt ≤ dt_min`), never a comparison with a clipped step, and the
/// attempts are capped by [`step_budget`]. At the floor the impulse limit
/// cannot be met by shrinking, so it is not enforced there: such steps are
/// accepted and counted in [`AdvanceStats::over_impulse_limit`]. With
/// `dt_min == dt_max` (fixed-step mode) that is every step.
pub fn advance(
    rod: &Rod,
    state: &mut RodState,
    ws: &mut Workspace,
    env: &Environment,
    settings: &SolverSettings,
    controller: &mut TimeStepController,
    duration: f64,
) -> Result<AdvanceStats, AdvanceError> {
    advance_with(
        rod,
        state,
        ws,
        env,
        settings,
        controller,
        duration,
        &mut |_, _| {},
    )
}

/// [`advance`], calling `observer` after every accepted step with the new
/// state and the step's report.
#[allow(clippy::too_many_arguments)]
pub fn advance_with(
    rod: &Rod,
    state: &mut RodState,
    ws: &mut Workspace,
    env: &Environment,
    settings: &SolverSettings,
    controller: &mut TimeStepController,
    duration: f64,
    observer: &mut dyn FnMut(&RodState, &StepReport),
) -> Result<AdvanceStats, AdvanceError> {
    let mut lone = LoneStepper {
        rod,
        state,
        ws,
        env,
        settings,
        observer,
    };
    drive(&mut lone, settings, controller, duration)
}

/// What [`drive`] steps: one rod, or an island of rods in contact.
pub(crate) trait Stepper {
    /// The simulated time, s.
    fn time(&self) -> f64;
    /// Sets the simulated time (the clipped last step lands on it).
    fn set_time(&mut self, time: f64);
    /// One step of `dt` with the impulse limit given; on success records
    /// it in `stats` and returns its largest contact impulse the limit
    /// applies to ([`StepReport::max_limited_impulse`]), N·s.
    fn attempt(&mut self, dt: f64, limit: Option<f64>, stats: &mut AdvanceStats) -> Result<f64, StepError>;
}

/// A lone rod as a [`Stepper`].
struct LoneStepper<'a, 'o> {
    rod: &'a Rod,
    state: &'a mut RodState,
    ws: &'a mut Workspace,
    env: &'a Environment,
    settings: &'a SolverSettings,
    observer: &'o mut dyn FnMut(&RodState, &StepReport),
}

impl Stepper for LoneStepper<'_, '_> {
    fn time(&self) -> f64 {
        self.state.time
    }
    fn set_time(&mut self, time: f64) {
        self.state.time = time;
    }
    fn attempt(&mut self, dt: f64, limit: Option<f64>, stats: &mut AdvanceStats) -> Result<f64, StepError> {
        let report = step_limited(self.rod, self.state, self.ws, self.env, self.settings, dt, limit)?;
        stats.record(&report);
        (self.observer)(self.state, &report);
        Ok(report.max_limited_impulse)
    }
}

/// The adaptive loop of [`advance_with`] for any [`Stepper`].
pub(crate) fn drive(
    stepper: &mut impl Stepper,
    settings: &SolverSettings,
    controller: &mut TimeStepController,
    duration: f64,
) -> Result<AdvanceStats, AdvanceError> {
    let mut stats = AdvanceStats::new();
    if !(duration >= 0.0 && duration.is_finite()) {
        return Err(AdvanceError {
            time: stepper.time(),
            dt: duration,
            source: StepError::InvalidTimeStep { dt: duration },
            stats: Box::new(stats),
        });
    }
    let start = stepper.time();
    let budget = step_budget(duration, settings.dt_min);
    let mut attempts = 0;
    let mut elapsed = 0.0;
    while elapsed < duration {
        if attempts >= budget {
            return Err(AdvanceError {
                time: stepper.time(),
                dt: controller.dt,
                source: StepError::StepBudgetExhausted {
                    attempts: budget,
                    duration,
                },
                stats: Box::new(stats),
            });
        }
        attempts += 1;
        let remaining = duration - elapsed;
        // Clip to land on `duration`; a step that would leave a sliver
        // (rounding of the elapsed sum) takes the sliver along. (Splitting
        // the rest into equal substeps instead, so that the factorised
        // matrix carries over between fixed ticks, saved 3 % in the tick
        // benchmark: not worth leaving DESIGN §5.)
        let clipped = controller.dt * (1.0 + SLIVER) >= remaining;
        let dt = if clipped { remaining } else { controller.dt };
        let at_floor = controller.dt <= settings.dt_min;
        let limit = if at_floor { None } else { settings.impulse_limit };
        match stepper.attempt(dt, limit, &mut stats) {
            Ok(impulse) => {
                if at_floor
                    && let Some(limit) = settings.impulse_limit
                    && impulse > limit
                {
                    stats.over_impulse_limit += 1;
                }
                if clipped {
                    elapsed = duration;
                    stepper.set_time(start + duration);
                } else {
                    elapsed += dt;
                    let margin = settings.impulse_limit.map(|limit| limit / impulse);
                    controller.accept(margin, settings);
                }
            }
            Err(source) => {
                stats.rejected += 1;
                if at_floor {
                    return Err(AdvanceError {
                        time: stepper.time(),
                        dt,
                        source,
                        stats: Box::new(stats),
                    });
                }
                controller.reject(dt, &source, settings);
            }
        }
    }
    Ok(stats)
}

/// One rod with everything needed to step it.
#[derive(Debug)]
pub struct Simulation {
    /// The rod model.
    pub rod: Rod,
    /// Its state.
    pub state: RodState,
    /// Gravity.
    pub env: Environment,
    pub(crate) settings: SolverSettings,
    pub(crate) workspace: Workspace,
    pub(crate) controller: TimeStepController,
    pub(crate) sleep: Sleep,
}

impl Simulation {
    /// A simulation of `rod` from `state`; validates the settings and sizes.
    pub fn new(
        rod: Rod,
        state: RodState,
        env: Environment,
        settings: SolverSettings,
    ) -> Result<Simulation, BuildError> {
        settings.validate()?;
        let check = |field: &'static str, got: usize| {
            if got == rod.nodes() {
                Ok(())
            } else {
                Err(BuildError::WrongLength {
                    field,
                    got,
                    expected: rod.nodes(),
                })
            }
        };
        check("positions", state.positions.len())?;
        check("velocities", state.velocities.len())?;
        check("constraints", state.constraints.len())?;
        check("external_forces", state.external_forces.len())?;
        check("accelerations", state.accelerations.len())?;
        check("reactions", state.reactions.len())?;
        for (node, p) in state.positions.iter().chain(&state.velocities).enumerate() {
            if !(p.x.is_finite() && p.y.is_finite()) {
                return Err(BuildError::NonFinitePosition {
                    node: node % rod.nodes(),
                });
            }
        }
        if let crate::state::Gas::Constant { pressure } = state.gas {
            rod.check_constant_pressure(pressure)?;
        }
        let workspace = Workspace::new(&rod, settings.linear_solver);
        let controller = TimeStepController::new(&settings);
        Ok(Simulation {
            rod,
            state,
            env,
            settings,
            workspace,
            controller,
            sleep: Sleep::default(),
        })
    }

    /// A rod at rest in its rest shape under standard gravity (−9.81 ŷ).
    pub fn at_rest(rod: Rod, settings: SolverSettings) -> Result<Simulation, BuildError> {
        let state = RodState::at_rest(&rod);
        Simulation::new(rod, state, Environment::default(), settings)
    }

    /// One step of size `dt` (no adaptivity). On error the state is unchanged.
    pub fn step(&mut self, dt: f64) -> Result<StepReport, crate::error::StepError> {
        step(
            &self.rod,
            &mut self.state,
            &mut self.workspace,
            &self.env,
            &self.settings,
            dt,
        )
    }

    /// Advances by exactly `duration` seconds (see [`advance`]).
    pub fn advance(&mut self, duration: f64) -> Result<AdvanceStats, AdvanceError> {
        self.advance_observing(duration, |_, _, _| {})
    }

    /// [`advance`](Self::advance), calling `observer` after every accepted
    /// step (see [`advance_with`]).
    pub fn advance_with(
        &mut self,
        duration: f64,
        mut observer: impl FnMut(&RodState, &StepReport),
    ) -> Result<AdvanceStats, AdvanceError> {
        self.advance_observing(duration, |_, state, report| observer(state, report))
    }

    /// [`advance_with`](Self::advance_with), with the rod passed to the
    /// observer too (for figures that need the model, such as a
    /// [`RingSummary`](crate::summary::RingSummary)).
    pub fn advance_observing(
        &mut self,
        duration: f64,
        mut observer: impl FnMut(&Rod, &RodState, &StepReport),
    ) -> Result<AdvanceStats, AdvanceError> {
        if self.sleep.asleep {
            if self.may_sleep() {
                self.state.time += duration;
                return Ok(AdvanceStats::new());
            }
            self.wake();
        }
        let rod = &self.rod;
        let result = advance_with(
            rod,
            &mut self.state,
            &mut self.workspace,
            &self.env,
            &self.settings,
            &mut self.controller,
            duration,
            &mut |state, report| observer(rod, state, report),
        );
        match result {
            Ok(_)
                if self
                    .sleep
                    .observe(&self.settings, &self.state, &self.env, duration) =>
            {
                self.sleep.fall_asleep(&mut self.state)
            }
            Ok(_) => {}
            Err(_) => self.wake(),
        }
        result
    }

    /// Whether the ring sleeps (see [`crate::sleep`]): its advances only
    /// move its clock until it is woken.
    pub fn is_sleeping(&self) -> bool {
        self.sleep.asleep
    }

    /// Wakes the ring (see [`crate::sleep`]), and starts its still time
    /// again: to call after changing its state or surfaces by hand.
    pub fn wake(&mut self) {
        self.sleep.wake();
    }

    /// Whether the ring may sleep at all now (see [`crate::sleep`]).
    pub(crate) fn may_sleep(&self) -> bool {
        crate::sleep::may_sleep(&self.settings, &self.state, &self.env)
    }

    /// Recovers a ring whose step cannot be taken (see
    /// [`recover_rigid`](crate::recover::recover_rigid)): the rest shape at
    /// its centre of mass with its momentum, out of the surfaces, the time
    /// step controller back at `dt_max`. `fallback`: the last good node
    /// positions, for a state that holds non-finite ones. Returns the
    /// push-out distance, m.
    pub fn recover(&mut self, fallback: Option<&[Vec2]>) -> f64 {
        self.controller = TimeStepController::new(&self.settings);
        self.sleep.wake();
        crate::recover::recover_rigid(&self.rod, &mut self.state, &self.env.surfaces, fallback)
    }

    /// The solver settings.
    pub fn settings(&self) -> &SolverSettings {
        &self.settings
    }

    /// Replaces the settings (rebuilding the workspace if the solver changed).
    pub fn set_settings(&mut self, settings: SolverSettings) -> Result<(), BuildError> {
        settings.validate()?;
        if !self.workspace.fits(&self.rod, settings.linear_solver) {
            self.workspace = Workspace::new(&self.rod, settings.linear_solver);
        }
        self.controller.dt = self.controller.dt.clamp(settings.dt_min, settings.dt_max);
        self.settings = settings;
        Ok(())
    }

    /// The workspace (residual history of the last solve, forces).
    pub fn workspace(&self) -> &Workspace {
        &self.workspace
    }

    /// One Newton iteration at the last step's iterate (see
    /// [`newton_iteration`](crate::step::newton_iteration)), for timing.
    pub fn newton_iteration(&mut self, dt: f64) -> Result<crate::step::Update, crate::error::StepError> {
        crate::step::newton_iteration(
            &self.rod,
            &self.state,
            &mut self.workspace,
            &self.env,
            &self.settings,
            dt,
        )
    }

    /// The time step controller.
    pub fn controller(&self) -> &TimeStepController {
        &self.controller
    }

    /// Saves the state and the controller into `checkpoint` (its buffers
    /// reused), to go back to with [`Simulation::restore`].
    pub fn save(&self, checkpoint: &mut Checkpoint) {
        checkpoint.state.clone_from(&self.state);
        checkpoint.controller = self.controller;
        checkpoint.sleep = self.sleep;
    }

    /// Back to the state and controller of `checkpoint`: the advances since
    /// it was saved are undone (the rod, environment and settings are not
    /// part of it).
    pub fn restore(&mut self, checkpoint: &Checkpoint) {
        self.state.clone_from(&checkpoint.state);
        self.controller = checkpoint.controller;
        self.sleep = checkpoint.sleep;
    }

    /// Centre of mass, m.
    pub fn center_of_mass(&self) -> Vec2 {
        self.state.center_of_mass(&self.rod)
    }

    /// Heap bytes held by the rod, state and workspace.
    pub fn heap_bytes(&self) -> usize {
        self.rod.heap_bytes() + self.state.heap_bytes() + self.workspace.heap_bytes()
    }
}

/// A simulation's state and time step controller, saved by
/// [`Simulation::save`] to undo advances with [`Simulation::restore`] (an
/// island advanced again after it met another, say).
#[derive(Debug, Clone)]
pub struct Checkpoint {
    state: RodState,
    controller: TimeStepController,
    sleep: Sleep,
}

impl Checkpoint {
    /// The checkpoint of `sim` now.
    pub fn of(sim: &Simulation) -> Checkpoint {
        Checkpoint {
            state: sim.state.clone(),
            controller: sim.controller,
            sleep: sim.sleep,
        }
    }

    /// The saved state.
    pub fn state(&self) -> &RodState {
        &self.state
    }
}

/// An `advance` that stopped early: the step at `time` failed at the
/// smallest allowed time step (or the advance used up its step budget).
/// The state holds the last accepted step.
#[derive(Debug, Clone, PartialEq, Error)]
#[error("step failed at t = {time} s with dt = {dt:e} s: {source}")]
pub struct AdvanceError {
    /// What the advance did before it stopped (its accepted steps and the
    /// rejections, the failed one included).
    /// (Boxed: the error stays small.)
    pub stats: Box<AdvanceStats>,
    /// Simulated time of the last good state.
    pub time: f64,
    /// The time step of the failed attempt (the controller's minimum).
    pub dt: f64,
    /// Why the step failed.
    pub source: StepError,
}
