//! Typed errors: construction errors ([`BuildError`]) and step failures
//! ([`StepError`]). A failed step never changes the state.

use thiserror::Error;

/// Why a rod, a ring, a state or solver settings could not be built.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum BuildError {
    /// Fewer than 3 nodes.
    #[error("a rod needs at least 3 nodes, got {nodes}")]
    TooFewNodes {
        /// The node count given.
        nodes: usize,
    },
    /// A parameter that must be finite is NaN or infinite.
    #[error("{field} must be finite, got {value}")]
    NonFinite {
        /// The parameter's name.
        field: &'static str,
        /// The value given.
        value: f64,
    },
    /// A parameter that must be strictly positive is not.
    #[error("{field} must be > 0, got {value}")]
    NotPositive {
        /// The parameter's name.
        field: &'static str,
        /// The value given.
        value: f64,
    },
    /// A parameter that must be non-negative is negative.
    #[error("{field} must be >= 0, got {value}")]
    Negative {
        /// The parameter's name.
        field: &'static str,
        /// The value given.
        value: f64,
    },
    /// A parameter lies outside its allowed range.
    #[error("{field} must lie in {range}, got {value}")]
    OutOfRange {
        /// The parameter's name.
        field: &'static str,
        /// The allowed range, as text.
        range: &'static str,
        /// The value given.
        value: f64,
    },
    /// A node coordinate is NaN or infinite.
    #[error("node {node} has a non-finite position")]
    NonFinitePosition {
        /// The node index.
        node: usize,
    },
    /// An edge is (nearly) zero-length.
    #[error("edge {edge} (nodes {edge} → next) is degenerate: length {length:e} m")]
    DegenerateEdge {
        /// The edge index (edge i joins node i and node i+1).
        edge: usize,
        /// Its length.
        length: f64,
    },
    /// Two consecutive edges fold back onto each other (turning angle ±π).
    #[error("the rest shape folds back at node {node} (turning angle ±π)")]
    FoldedHinge {
        /// The hinge node.
        node: usize,
    },
    /// A closed ring crosses itself.
    #[error("the ring crosses itself: edges {first} and {second} intersect")]
    SelfCrossing {
        /// One crossing edge.
        first: usize,
        /// The other.
        second: usize,
    },
    /// A closed ring encloses no area.
    #[error("the ring encloses no area")]
    ZeroArea,
    /// Pressure needs an enclosed area: only closed rings take it.
    #[error("pressure applies to closed rings only, not to open rods")]
    PressureOnOpenRod,
    /// A constant pressure at or above what the rod's stretch can hold: the
    /// ring would inflate without bound (see
    /// [`Rod::constant_pressure_limit`](crate::rod::Rod::constant_pressure_limit)).
    #[error(
        "pressure {pressure} N/m has no equilibrium with constant pressure: the rod holds at most {limit:.1} N/m (use IdealGas or a stiffer rod)"
    )]
    NoEquilibrium {
        /// The pressure given, N/m.
        pressure: f64,
        /// The largest pressure the rod holds, N/m.
        limit: f64,
    },
    /// `dt_min` exceeds `dt_max`.
    #[error("dt_min ({dt_min:e} s) must not exceed dt_max ({dt_max:e} s)")]
    InvertedDtLimits {
        /// The smallest step.
        dt_min: f64,
        /// The largest step.
        dt_max: f64,
    },
    /// A per-node array has the wrong length.
    #[error("{field} has {got} entries, the rod has {expected} nodes")]
    WrongLength {
        /// The array's name.
        field: &'static str,
        /// Entries given.
        got: usize,
        /// Node count.
        expected: usize,
    },
    /// A shape has too few points.
    #[error("needs at least {need} points, got {got}")]
    TooFewPoints {
        /// Points given.
        got: usize,
        /// Points needed.
        need: usize,
    },
    /// A convex polygon is not convex.
    #[error("the polygon is not convex at point {vertex} (or has three points in a line there)")]
    NotConvex {
        /// The vertex where it turns the wrong way.
        vertex: usize,
    },
    /// A node index is out of range.
    #[error("node index {node} is out of range (the rod has {nodes} nodes)")]
    NodeOutOfRange {
        /// The index given.
        node: usize,
        /// Node count.
        nodes: usize,
    },
}

impl BuildError {
    /// The parameter the error is about, where it names one (`nodes` for
    /// too few nodes, `dt_min` for inverted step limits, `pressure` for a
    /// pressure with no equilibrium).
    pub fn field(&self) -> Option<&'static str> {
        match self {
            BuildError::NonFinite { field, .. }
            | BuildError::NotPositive { field, .. }
            | BuildError::Negative { field, .. }
            | BuildError::OutOfRange { field, .. } => Some(field),
            BuildError::TooFewNodes { .. } => Some("nodes"),
            BuildError::TooFewPoints { .. } | BuildError::NotConvex { .. } => Some("points"),
            BuildError::InvertedDtLimits { .. } => Some("dt_min"),
            BuildError::NoEquilibrium { .. } | BuildError::PressureOnOpenRod => Some("pressure"),
            _ => None,
        }
    }
}

/// Why one time step failed. The state keeps its last good value.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum StepError {
    /// Newton's method did not reach the tolerance within the iteration cap.
    #[error(
        "Newton did not converge in {iterations} iterations (residual {residual:e} N, tolerance {tolerance:e} N)"
    )]
    NotConverged {
        /// Iterations taken.
        iterations: usize,
        /// Final force-scaled residual.
        residual: f64,
        /// The tolerance it had to reach.
        tolerance: f64,
    },
    /// A hinge folded back (turning angle reached ±π): the bending energy is
    /// singular there.
    #[error("hinge at node {node} folded back (turning angle ±π)")]
    FoldedHinge {
        /// The hinge node.
        node: usize,
    },
    /// An edge collapsed to zero length.
    #[error("edge {edge} collapsed to zero length")]
    CollapsedEdge {
        /// The edge index.
        edge: usize,
    },
    /// The ring's enclosed area became zero or negative (the ideal gas law
    /// needs A > 0).
    #[error("the enclosed area became non-positive ({area:e} m²)")]
    InvertedArea {
        /// The area reached.
        area: f64,
    },
    /// A force, a Jacobian entry or the update became NaN or infinite.
    #[error("a non-finite value appeared in the solve")]
    NonFinite,
    /// An iterate's path over the step would bring a node onto a
    /// non-adjacent edge of its own rod (the surfaces' gap reaching zero):
    /// the line search shortens the update, and a solve that cannot avoid
    /// it fails.
    #[error("node {node} would reach edge {edge} of its own rod (gap {gap:e} m)")]
    SelfContactReached {
        /// The node.
        node: usize,
        /// The edge (from node `edge` to the next).
        edge: usize,
        /// The smallest gap found on the path, m.
        gap: f64,
    },
    /// An iterate's path over the step would bring a node of one rod onto
    /// an edge of another stepped with it (the surfaces' gap reaching
    /// zero): the line search shortens the update, and a solve that cannot
    /// avoid it fails.
    #[error("node {node} would reach edge {edge} of another rod (gap {gap:e} m)")]
    RingContactReached {
        /// The node.
        node: usize,
        /// The other rod's edge (from node `edge` to the next).
        edge: usize,
        /// The smallest gap found on the path, m.
        gap: f64,
    },
    /// The outline at the end of the step crosses itself (two non-adjacent
    /// edges intersect).
    #[error("the outline crosses itself at the end of the step (edges {first} and {second})")]
    SelfCrossing {
        /// One of the edges.
        first: usize,
        /// The other.
        second: usize,
    },
    /// A surface names a rigid body the step was not given.
    #[error("a surface names rigid body {body}, which the world does not have")]
    UnknownBody {
        /// The body's index.
        body: usize,
    },
    /// The contact active set kept changing for the allowed rounds.
    #[error("the contact active set did not settle in {rounds} rounds")]
    ContactsUnsettled {
        /// Rounds taken.
        rounds: usize,
    },
    /// The largest contact impulse exceeded the limit (DESIGN §5): retry
    /// with a smaller step. Found after the solve, or before a round's
    /// solve from the normal impulse its contacts are bound to take (see
    /// [`step`](crate::step::step)).
    #[error("contact impulse {impulse:e} N·s exceeds the limit {limit:e} N·s")]
    ImpulseTooLarge {
        /// The largest impulse `max_i |R_i| dt` (or the predicted one).
        impulse: f64,
        /// The limit.
        limit: f64,
    },
    /// The Newton matrix was singular.
    #[error("the Newton matrix is singular")]
    Singular,
    /// An advance took as many attempts as its budget allows (see
    /// [`step_budget`](crate::advance::step_budget)) without covering its
    /// duration.
    #[error("step budget of {attempts} attempts used up before {duration} s were covered")]
    StepBudgetExhausted {
        /// The budget.
        attempts: usize,
        /// The duration asked for, s.
        duration: f64,
    },
    /// The requested time step is not a positive finite number.
    #[error("invalid time step {dt:e} s")]
    InvalidTimeStep {
        /// The step requested.
        dt: f64,
    },
    /// A per-node array of the state, or the workspace, does not match the
    /// rod's node count (or the workspace was built for another solver).
    #[error("state or workspace sized for {got} nodes, the rod has {expected}")]
    SizeMismatch {
        /// Nodes in the state.
        got: usize,
        /// Nodes in the rod.
        expected: usize,
    },
}

// Checks every constructor uses; each error names the field.

/// `value` is finite.
pub(crate) fn finite(field: &'static str, value: f64) -> Result<(), BuildError> {
    if value.is_finite() {
        Ok(())
    } else {
        Err(BuildError::NonFinite { field, value })
    }
}

/// `value` is finite and > 0.
pub(crate) fn positive(field: &'static str, value: f64) -> Result<(), BuildError> {
    finite(field, value)?;
    if value > 0.0 {
        Ok(())
    } else {
        Err(BuildError::NotPositive { field, value })
    }
}

/// `value` is finite and ≥ 0.
pub(crate) fn non_negative(field: &'static str, value: f64) -> Result<(), BuildError> {
    finite(field, value)?;
    if value >= 0.0 {
        Ok(())
    } else {
        Err(BuildError::Negative { field, value })
    }
}
