//! Scene files (DESIGN §8): one RON format for the command-line runner, the
//! examples and the tests. Every field but `duration` and, per ring,
//! `center`, `radius` and `nodes` has a default (the seed's values), listed
//! on each type. Parse errors name the file, line and column; invalid
//! values name their field path, e.g. `rings[0].youngs_modulus must be > 0`.
//!
//! ```ron
//! Scene(
//!   gravity: (0.0, -9.81), duration: 2.5, output_interval: 0.01,
//!   solver: (dt_max: 5e-3, dt_min: 1e-5, impulse_limit: 1e-3,
//!            newton_tol: 1e-7, newton_max_iter: 25, theta: 1.0),
//!   surfaces: [ HalfPlane(point: (0.0, 0.0), normal: (0.0, 1.0),
//!                         static_friction: 0.5, dynamic_friction: 0.5) ],
//!   rings: [ Ring(center: (0.0, 1.0), radius: 0.15, nodes: 32,
//!                 pressure: 10.0, pressure_law: IdealGas,
//!                 damping: CenterOfMass(0.0), velocity: (-2.5, -7.5)) ],
//! )
//! ```

use crate::advance::Simulation;
use crate::collider::Surface;
use crate::error::BuildError;
use crate::math::Vec2;
use crate::ring_contact::FrictionCombine;
use crate::rod::{CollisionLayers, Damping, Material, Pressure, Rod};
use crate::settings::{Environment, SolverSettings};
use crate::state::RodState;
use crate::world::World;
use serde::{Deserialize, Serialize};
use std::path::Path;

mod surfaces;

pub use surfaces::SurfaceSpec;

/// A whole scene: the world, the solver settings and the bodies.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scene {
    /// Gravitational acceleration, m/s² (default (0, −9.81)).
    #[serde(default = "default_gravity")]
    pub gravity: (f64, f64),
    /// Simulated time to run, s.
    pub duration: f64,
    /// Time between output frames, s (default 0.01).
    #[serde(default = "default_output_interval")]
    pub output_interval: f64,
    /// Solver settings; each field defaults to [`SolverSettings`]'s
    /// default (dt_max 5 ms, dt_min 1 µs, impulse_limit 1 mN·s, newton_tol
    /// 1e-7, newton_max_iter 25, theta 1, max_contact_rounds 8,
    /// linear_solver Banded, jacobian_reuse true).
    #[serde(default)]
    pub solver: SolverSettings,
    /// Rigid surfaces.
    #[serde(default)]
    pub surfaces: Vec<SurfaceSpec>,
    /// Closed rings.
    #[serde(default)]
    pub rings: Vec<Ring>,
    /// Open rods.
    #[serde(default)]
    pub rods: Vec<OpenRod>,
    /// Whether rings and rods touch one another (default true; see
    /// [`World`]).
    #[serde(default = "default_true")]
    pub ring_contact: bool,
    /// How two bodies' `friction` combine where they touch (default Min).
    #[serde(default)]
    pub friction_combine: FrictionCombine,
}

/// Which pressure law a ring's `pressure` follows.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum PressureLaw {
    /// Constant pressure.
    Constant,
    /// Isothermal ideal gas, `pressure` at the rest area (the default).
    #[default]
    IdealGas,
}

/// A closed ring: a circle of `nodes` nodes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Ring {
    /// Centre, m.
    pub center: (f64, f64),
    /// Radius, m.
    pub radius: f64,
    /// Node count (≥ 3).
    pub nodes: usize,
    /// Cross-section radius, m (default 3.25e-3).
    #[serde(default = "default_rod_radius")]
    pub rod_radius: f64,
    /// Young's modulus, Pa (default 1e7).
    #[serde(default = "default_youngs_modulus")]
    pub youngs_modulus: f64,
    /// Density, kg/m³ (default 1000).
    #[serde(default = "default_density")]
    pub density: f64,
    /// Inflation pressure, N/m (default 0: no gas).
    #[serde(default)]
    pub pressure: f64,
    /// The law `pressure` follows (default IdealGas).
    #[serde(default)]
    pub pressure_law: PressureLaw,
    /// Damping (default None).
    #[serde(default)]
    pub damping: Damping,
    /// Initial velocity, m/s (default 0).
    #[serde(default)]
    pub velocity: (f64, f64),
    /// Initial spin about the centre, rad/s, counter-clockwise (default 0).
    #[serde(default)]
    pub angular_velocity: f64,
    /// Friction coefficient against other rings and rods (default 0.5).
    #[serde(default = "default_friction")]
    pub friction: f64,
    /// Collision groups the body belongs to, a bit mask (default all).
    #[serde(default = "default_layers")]
    pub collision_groups: u32,
    /// Collision groups the body touches, a bit mask (default all): two
    /// bodies touch if each one's groups meet the other's `collides_with`.
    #[serde(default = "default_layers")]
    pub collides_with: u32,
    /// Indices into `surfaces` of the surfaces this ring touches (default:
    /// all). Rings side by side on grounds of different friction use it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub surfaces: Option<Vec<usize>>,
}

/// An open rod through `points`, with clamped nodes and tip loads.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OpenRod {
    /// Node positions of the rest shape, m.
    pub points: Vec<(f64, f64)>,
    /// Nodes fixed in place (default none).
    #[serde(default)]
    pub clamped: Vec<usize>,
    /// Constant node loads `(node, (fx, fy))`, N (default none).
    #[serde(default)]
    pub loads: Vec<(usize, (f64, f64))>,
    /// Cross-section radius, m (default 3.25e-3).
    #[serde(default = "default_rod_radius")]
    pub rod_radius: f64,
    /// Young's modulus, Pa (default 1e7).
    #[serde(default = "default_youngs_modulus")]
    pub youngs_modulus: f64,
    /// Density, kg/m³ (default 1000).
    #[serde(default = "default_density")]
    pub density: f64,
    /// Damping (default None).
    #[serde(default)]
    pub damping: Damping,
    /// Initial velocity, m/s (default 0).
    #[serde(default)]
    pub velocity: (f64, f64),
    /// Friction coefficient against other rings and rods (default 0.5).
    #[serde(default = "default_friction")]
    pub friction: f64,
    /// Collision groups the body belongs to, a bit mask (default all).
    #[serde(default = "default_layers")]
    pub collision_groups: u32,
    /// Collision groups the body touches, a bit mask (default all): two
    /// bodies touch if each one's groups meet the other's `collides_with`.
    #[serde(default = "default_layers")]
    pub collides_with: u32,
}

fn default_true() -> bool {
    true
}
fn default_friction() -> f64 {
    crate::rod::DEFAULT_RING_FRICTION
}
fn default_layers() -> u32 {
    u32::MAX
}

fn default_gravity() -> (f64, f64) {
    (0.0, -9.81)
}
fn default_output_interval() -> f64 {
    0.01
}
fn default_rod_radius() -> f64 {
    Material::SEED.rod_radius
}
fn default_youngs_modulus() -> f64 {
    Material::SEED.youngs_modulus
}
fn default_density() -> f64 {
    Material::SEED.density
}

/// Why a scene could not be read or built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SceneError {
    /// The file could not be read.
    #[error("{file}: {message}")]
    Io {
        /// The path.
        file: String,
        /// The reason.
        message: String,
    },
    /// The text is not a valid scene.
    #[error("{file}:{line}:{column}: {message}")]
    Parse {
        /// The path (or `<string>`).
        file: String,
        /// 1-based line.
        line: usize,
        /// 1-based column.
        column: usize,
        /// What is wrong.
        message: String,
    },
    /// A value is out of range.
    #[error("{path} {message}")]
    Invalid {
        /// Field path, e.g. `rings[0].youngs_modulus`.
        path: String,
        /// What is wrong with it, e.g. `must be > 0, got -1`.
        message: String,
    },
}

impl SceneError {
    fn invalid(prefix: &str, e: BuildError) -> SceneError {
        let (field, message) = describe(&e);
        let path = match (prefix.is_empty(), field) {
            (true, Some(f)) => f.to_string(),
            (false, Some(f)) => format!("{prefix}.{f}"),
            (_, None) => prefix.to_string(),
        };
        SceneError::Invalid { path, message }
    }
}

/// The field a build error names and the rest of its message.
fn describe(e: &BuildError) -> (Option<&'static str>, String) {
    let message = match e {
        BuildError::NonFinite { value, .. } => format!("must be finite, got {value}"),
        BuildError::NotPositive { value, .. } => format!("must be > 0, got {value}"),
        BuildError::Negative { value, .. } => format!("must be >= 0, got {value}"),
        BuildError::OutOfRange { range, value, .. } => format!("must lie in {range}, got {value}"),
        BuildError::TooFewNodes { nodes } => format!("must be at least 3, got {nodes}"),
        BuildError::InvertedDtLimits { dt_min, dt_max } => {
            format!("({dt_min:e} s) must not exceed dt_max ({dt_max:e} s)")
        }
        BuildError::NoEquilibrium { pressure, limit } => format!(
            "{pressure} N/m has no equilibrium with constant pressure: the rod holds at most {limit:.1} N/m (use IdealGas or a stiffer rod)"
        ),
        BuildError::NodeOutOfRange { node, nodes } => {
            format!("names node {node}, but the rod has {nodes} nodes")
        }
        other => return (None, other.to_string()),
    };
    (e.field(), message)
}

impl Scene {
    /// Parses RON text; `file` names it in errors.
    pub fn from_ron(text: &str, file: &str) -> Result<Scene, SceneError> {
        let options =
            ron::Options::default().with_default_extension(ron::extensions::Extensions::IMPLICIT_SOME);
        options
            .from_str(text)
            .map_err(|e: ron::error::SpannedError| SceneError::Parse {
                file: file.to_string(),
                line: e.span.start.line,
                column: e.span.start.col,
                message: e.code.to_string(),
            })
    }

    /// Reads and parses a scene file.
    pub fn load(path: impl AsRef<Path>) -> Result<Scene, SceneError> {
        let path = path.as_ref();
        let file = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| SceneError::Io {
            file: file.clone(),
            message: e.to_string(),
        })?;
        Scene::from_ron(&text, &file)
    }

    /// The scene as RON text.
    pub fn to_ron(&self) -> String {
        ron::ser::to_string_pretty(self, ron::ser::PrettyConfig::default()).expect("a scene serialises")
    }

    /// Validated solver settings.
    pub fn settings(&self) -> Result<SolverSettings, SceneError> {
        let settings = self.solver;
        settings
            .validate()
            .map_err(|e| SceneError::invalid("solver", e))?;
        Ok(settings)
    }

    /// Validated surfaces.
    pub fn build_surfaces(&self) -> Result<Vec<Surface>, SceneError> {
        self.surfaces
            .iter()
            .enumerate()
            .map(|(i, s)| s.build(&format!("surfaces[{i}]")))
            .collect()
    }

    /// Builds one [`Simulation`] per body (rings first, then rods), each
    /// with the scene's gravity, surfaces and solver settings.
    pub fn build(&self) -> Result<Vec<Simulation>, SceneError> {
        let check = |path: &str, value: f64| {
            crate::rod::positive("", value).map_err(|e| SceneError::Invalid {
                path: path.to_string(),
                message: describe(&e).1,
            })
        };
        check("duration", self.duration)?;
        check("output_interval", self.output_interval)?;
        crate::rod::finite("gravity", self.gravity.0)
            .and(crate::rod::finite("gravity", self.gravity.1))
            .map_err(|e| SceneError::invalid("", e))?;
        let settings = self.settings()?;
        let env = Environment {
            gravity: v(self.gravity),
            surfaces: self.build_surfaces()?,
        };
        let mut sims = Vec::with_capacity(self.rings.len() + self.rods.len());
        for (i, ring) in self.rings.iter().enumerate() {
            let prefix = format!("rings[{i}]");
            let (rod, state) = ring.build().map_err(|e| SceneError::invalid(&prefix, e))?;
            let mut env = env.clone();
            if let Some(touched) = &ring.surfaces {
                for (j, &k) in touched.iter().enumerate() {
                    if k >= env.surfaces.len() {
                        return Err(SceneError::Invalid {
                            path: format!("{prefix}.surfaces[{j}]"),
                            message: format!("no surface {k} (the scene has {})", env.surfaces.len()),
                        });
                    }
                }
                env.surfaces = touched.iter().map(|&k| env.surfaces[k].clone()).collect();
            }
            sims.push(
                Simulation::new(rod, state, env, settings).map_err(|e| SceneError::invalid(&prefix, e))?,
            );
        }
        for (i, spec) in self.rods.iter().enumerate() {
            let prefix = format!("rods[{i}]");
            let (rod, state) = spec.build().map_err(|e| SceneError::invalid(&prefix, e))?;
            sims.push(
                Simulation::new(rod, state, env.clone(), settings)
                    .map_err(|e| SceneError::invalid(&prefix, e))?,
            );
        }
        Ok(sims)
    }

    /// The scene's bodies as a [`World`] (see [`Scene::build`]), with its
    /// ring contact settings.
    pub fn build_world(&self) -> Result<World, SceneError> {
        let mut world = World::new(self.build()?);
        world.ring_contact = self.ring_contact;
        world.friction_combine = self.friction_combine;
        Ok(world)
    }

    /// Angle of the first half-plane's boundary, degrees counter-clockwise
    /// from +x (0 for flat ground or none): the viewer's `groundAngle`.
    pub fn ground_angle_degrees(&self) -> f64 {
        self.surfaces
            .iter()
            .find_map(|s| match s {
                SurfaceSpec::HalfPlane { normal, angle, .. } => {
                    Some((-normal.0).atan2(normal.1).to_degrees() + angle.to_degrees())
                }
                _ => None,
            })
            .unwrap_or(0.0)
    }
}

impl Ring {
    /// The ring's material.
    pub fn material(&self) -> Material {
        Material {
            youngs_modulus: self.youngs_modulus,
            density: self.density,
            rod_radius: self.rod_radius,
        }
    }

    /// The ring's gas: `pressure` under `pressure_law` (none at 0).
    pub fn gas(&self) -> Pressure {
        match (self.pressure, self.pressure_law) {
            (0.0, _) => Pressure::None,
            (p, PressureLaw::Constant) => Pressure::Constant(p),
            (p, PressureLaw::IdealGas) => Pressure::IdealGas(p),
        }
    }

    /// The rod and its initial state.
    pub fn build(&self) -> Result<(Rod, RodState), BuildError> {
        let rod = Rod::circle(v(self.center), self.radius, self.nodes, self.material())?
            .with_pressure(self.gas())?
            .with_damping(self.damping)?
            .with_friction(self.friction)?
            .with_layers(layers(self.collision_groups, self.collides_with));
        let state =
            RodState::at_rest(&rod).with_rigid_velocity(&rod, v(self.velocity), self.angular_velocity)?;
        Ok((rod, state))
    }
}

impl OpenRod {
    /// The rod's material.
    pub fn material(&self) -> Material {
        Material {
            youngs_modulus: self.youngs_modulus,
            density: self.density,
            rod_radius: self.rod_radius,
        }
    }

    /// The rod and its initial state.
    pub fn build(&self) -> Result<(Rod, RodState), BuildError> {
        let points: Vec<Vec2> = self.points.iter().map(|&p| v(p)).collect();
        let rod = Rod::open(&points, self.material())?
            .with_damping(self.damping)?
            .with_friction(self.friction)?
            .with_layers(layers(self.collision_groups, self.collides_with));
        let mut state = RodState::at_rest(&rod).with_rigid_velocity(&rod, v(self.velocity), 0.0)?;
        for &node in &self.clamped {
            state.clamp(node)?;
        }
        let nodes = rod.nodes();
        for &(node, (fx, fy)) in &self.loads {
            crate::rod::finite("loads", fx)?;
            crate::rod::finite("loads", fy)?;
            *state
                .external_forces
                .get_mut(node)
                .ok_or(BuildError::NodeOutOfRange { node, nodes })? = Vec2::new(fx, fy);
        }
        Ok((rod, state))
    }
}

fn layers(memberships: u32, filters: u32) -> CollisionLayers {
    CollisionLayers { memberships, filters }
}

fn v((x, y): (f64, f64)) -> Vec2 {
    Vec2::new(x, y)
}
