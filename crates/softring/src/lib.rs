//! `softring`: soft inflatable rings and elastic rods in 2D, simulated as
//! discrete elastic rods (DER) and stepped implicitly with Newton's method.
//!
//! - [`Rod`]: rest shape, material, [`Pressure`] law and [`Damping`];
//!   built by [`Rod::circle`], [`Rod::ring`] or [`Rod::open`], validated.
//! - [`RodState`]: positions, velocities, [`NodeConstraint`]s, loads, gas.
//! - [`step()`](step::step): one implicit θ-step (DESIGN §3);
//!   [`advance()`](advance::advance): adaptive steps covering a duration
//!   (DESIGN §5); [`Simulation`] bundles all of it.
//! - [`terms`]: the physical terms, one file each, with value, gradient and
//!   Hessian. The Newton iteration (`newton`), its scratch memory
//!   (`workspace`) and the linear-algebra kernels (`linalg`) are public for
//!   the benchmarks and tests only, and hidden from these docs; their
//!   settings ([`LinearSolverKind`], [`Workspace`] for [`step()`](step::step))
//!   are re-exported here.
//!
//! ```
//! use softring::{Material, Pressure, Rod, Simulation, SolverSettings, Vec2};
//! let rod = Rod::circle(Vec2::new(0.0, 1.0), 0.15, 32, Material::SEED)?
//!     .with_pressure(Pressure::IdealGas(10.0))?;
//! let mut sim = Simulation::at_rest(rod, SolverSettings::default())?;
//! sim.advance(0.1)?; // 20 steps of dt_max = 5 ms
//! // Free fall: y = 1 − g t²/2, less backward Euler's lag g·dt·t/2.
//! let (g, t, dt) = (9.81, 0.1, 5e-3);
//! assert!((sim.center_of_mass().y - (1.0 - 0.5 * g * t * t - 0.5 * g * dt * t)).abs() < 1e-9);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

#![warn(missing_docs)]
// `!(x > y)` is deliberate throughout: it also rejects NaN.
#![allow(clippy::neg_cmp_op_on_partial_ord)]
// Node loops walk several per-node arrays in step; an index reads best.
#![allow(clippy::needless_range_loop)]

pub mod advance;
pub mod body;
mod border;
pub mod collider;
pub mod contact;
pub mod error;
pub mod island;
mod island_matrix;
pub mod islands;
#[doc(hidden)]
pub mod linalg;
pub mod math;
#[doc(hidden)]
pub mod newton;
pub mod pairs;
pub mod recover;
pub mod ring_contact;
pub mod rod;
#[doc(hidden)]
pub mod rod_newton;
#[cfg(feature = "serde")]
pub mod scene;
pub mod settings;
pub mod sleep;
pub mod state;
pub mod step;
pub mod summary;
pub mod terms;
#[doc(hidden)]
pub mod workspace;
pub mod world;

pub use advance::{
    AdvanceError, AdvanceStats, Checkpoint, Simulation, TimeStepController, advance, advance_with,
    step_budget,
};
pub use body::{BodyContact, BodyLink, RigidBody};
pub use collider::{Contact, Surface};
pub use error::{BuildError, StepError};
pub use island::IslandSolver;
pub use linalg::LinearSolverKind;
pub use math::{Mat2, Vec2};
pub use ring_contact::FrictionCombine;
pub use rod::{CollisionLayers, Damping, Material, Pressure, Rod};
pub use settings::{Environment, SolverSettings};
pub use sleep::Sleeping;
pub use state::{Gas, NodeConstraint, RodState};
pub use step::{StepReport, step};
pub use workspace::Workspace;
pub use world::{World, WorldError};
