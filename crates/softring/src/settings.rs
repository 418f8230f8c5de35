//! Solver settings and the environment a rod moves in.

use crate::collider::Surface;
use crate::error::BuildError;
use crate::linalg::LinearSolverKind;
use crate::math::Vec2;
use crate::rod::positive;

/// Standard gravity, m/s²: the force scale of the Newton tolerance when
/// gravity is off.
pub const STANDARD_GRAVITY: f64 = 9.80665;

/// Settings of the implicit step and of the time step controller: one type
/// for the library, the scene files' `solver` block (every field optional,
/// defaulting to [`SolverSettings::default`]) and the Bevy plugin's
/// resource.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(default, deny_unknown_fields))]
#[cfg_attr(feature = "bevy_reflect", derive(bevy_reflect::Reflect))]
pub struct SolverSettings {
    /// Largest time step, s.
    pub dt_max: f64,
    /// Smallest time step, s: a step failing at this size fails the advance.
    pub dt_min: f64,
    /// Newton tolerance, relative to the rod's weight: converged when
    /// `max_i m_i |r_i| / dt ≤ newton_tol · M · max(|g|, g₀)` (DESIGN §3).
    pub newton_tol: f64,
    /// Iteration cap per solve.
    pub newton_max_iter: usize,
    /// θ of the implicit scheme, in [½, 1]: 1 is backward Euler, ½ the
    /// implicit midpoint rule (DESIGN §3), with the stretch force as its
    /// discrete gradient (energy-exact: see
    /// [`midpoint_gradient`](crate::terms::stretch::midpoint_gradient)).
    pub theta: f64,
    /// Solver of the sparse part of the Newton matrix.
    pub linear_solver: LinearSolverKind,
    /// Largest contact impulse `max_i |R_i| dt` a step may take, N·s
    /// (DESIGN §5; the seed used 1–5 mN·s); `None` turns the criterion off.
    pub impulse_limit: Option<f64>,
    /// Active-set rounds per step before it is rejected (DESIGN §3: ~8).
    pub max_contact_rounds: usize,
    /// Chord iterations: a Newton iteration may reuse the factorised matrix
    /// of an earlier iterate (of the same step or an earlier one with the
    /// same dt and contact filter) while that still shrinks the residual
    /// twentyfold per iteration; otherwise the matrix is rebuilt. The
    /// converged result meets the same tolerance either way.
    pub jacobian_reuse: bool,
    /// Self contact (DESIGN §11): a ring's (or rod's) nodes are kept off its
    /// own non-adjacent edges by a barrier, so it never passes through
    /// itself. Off, a ring crushed flat fails its step instead.
    pub self_contact: bool,
    /// Sleeping (see [`crate::sleep`]): a ring still for a while stops
    /// being stepped until something disturbs it; `None` (the default)
    /// steps every ring every time.
    pub sleeping: Option<crate::sleep::Sleeping>,
}

impl Default for SolverSettings {
    fn default() -> Self {
        SolverSettings {
            dt_max: 5e-3,
            dt_min: 1e-6,
            newton_tol: 1e-7,
            newton_max_iter: 25,
            theta: 1.0,
            linear_solver: LinearSolverKind::Banded,
            impulse_limit: Some(1e-3),
            max_contact_rounds: 8,
            jacobian_reuse: true,
            self_contact: true,
            sleeping: None,
        }
    }
}

impl SolverSettings {
    /// Checks every field; errors name the field.
    pub fn validate(&self) -> Result<(), BuildError> {
        positive("dt_max", self.dt_max)?;
        positive("dt_min", self.dt_min)?;
        if self.dt_min > self.dt_max {
            return Err(BuildError::InvertedDtLimits {
                dt_min: self.dt_min,
                dt_max: self.dt_max,
            });
        }
        positive("newton_tol", self.newton_tol)?;
        if self.newton_max_iter == 0 {
            return Err(BuildError::NotPositive {
                field: "newton_max_iter",
                value: 0.0,
            });
        }
        if let Some(limit) = self.impulse_limit {
            positive("impulse_limit", limit)?;
        }
        if self.max_contact_rounds == 0 {
            return Err(BuildError::NotPositive {
                field: "max_contact_rounds",
                value: 0.0,
            });
        }
        if let Some(sleeping) = self.sleeping {
            positive("sleeping.speed", sleeping.speed)?;
            positive("sleeping.time", sleeping.time)?;
        }
        if !(0.5..=1.0).contains(&self.theta) {
            return Err(BuildError::OutOfRange {
                field: "theta",
                range: "[0.5, 1]",
                value: self.theta,
            });
        }
        Ok(())
    }
}

/// The world a rod moves in.
#[derive(Debug, Clone, PartialEq)]
pub struct Environment {
    /// Gravitational acceleration, m/s².
    pub gravity: Vec2,
    /// The surfaces the rod can touch (contact states name them by index).
    pub surfaces: Vec<Surface>,
}

impl Default for Environment {
    fn default() -> Self {
        Environment {
            gravity: Vec2::new(0.0, -9.81),
            surfaces: Vec::new(),
        }
    }
}

impl Environment {
    /// Standard gravity (−9.81 ŷ) over the given surfaces.
    pub fn with_surfaces(surfaces: Vec<Surface>) -> Environment {
        Environment {
            surfaces,
            ..Environment::default()
        }
    }

    /// No gravity.
    pub fn zero_gravity() -> Environment {
        Environment {
            gravity: Vec2::zeros(),
            surfaces: Vec::new(),
        }
    }
}
