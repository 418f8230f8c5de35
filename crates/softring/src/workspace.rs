//! Per-rod buffers of the step: everything a Newton solve touches lives
//! here, so a steady-state step allocates nothing.

use crate::collider::{Contact, Nearby, Touch};
use crate::linalg::woodbury::Woodbury;
use crate::linalg::{AnySolver, BlockBand, LinearSolverKind, LowRank, MAX_RANK, SparseSolver};
use crate::math::{Mat2, Vec2};
use crate::pairs::SelfContact;
use crate::rod::Rod;
use crate::terms::barrier::Barrier;

/// What the factorisation held in a workspace's solver was made for: a
/// later Newton iteration, of this step or a later one, may reuse it as a
/// chord iteration when the matrix's step coefficients and contact filter
/// are the same (the matrix then differs only through the iterate).
#[derive(Debug, Clone)]
pub(crate) struct Factored {
    /// Whether the solver holds factors at all.
    pub(crate) valid: bool,
    /// `θ²dt²`, the coefficient of ∂F/∂x.
    pub(crate) sx: f64,
    /// `θ dt`, the coefficient of ∂F/∂v.
    pub(crate) sv: f64,
    /// The filter S of every node.
    pub(crate) filter: Vec<Mat2>,
    /// The rounding floor of the residual at that iterate, N.
    pub(crate) floor: f64,
}

impl Factored {
    /// Whether the factors were made for these coefficients and filter.
    pub(crate) fn matches(&self, sx: f64, sv: f64, filter: &[Mat2]) -> bool {
        self.valid && self.sx == sx && self.sv == sv && self.filter == filter
    }
}

/// Reusable buffers of one rod's step.
#[derive(Debug)]
pub struct Workspace {
    pub(crate) dv: Vec<Vec2>,
    pub(crate) dv_base: Vec<Vec2>,
    pub(crate) delta: Vec<Vec2>,
    pub(crate) x_theta: Vec<Vec2>,
    pub(crate) v_theta: Vec<Vec2>,
    pub(crate) forces: Vec<Vec2>,
    pub(crate) forces_spare: Vec<Vec2>,
    /// The kinetic friction part of `forces` (and of `forces_spare`).
    pub(crate) friction: Vec<Vec2>,
    pub(crate) friction_spare: Vec<Vec2>,
    pub(crate) x_theta_spare: Vec<Vec2>,
    pub(crate) v_theta_spare: Vec<Vec2>,
    pub(crate) rhs_spare: Vec<f64>,
    pub(crate) filter: Vec<Mat2>,
    pub(crate) z: Vec<Vec2>,
    pub(crate) rhs: Vec<f64>,
    pub(crate) band: BlockBand,
    pub(crate) low_rank: LowRank,
    pub(crate) left: Vec<Vec<f64>>,
    pub(crate) solver: AnySolver,
    pub(crate) woodbury: Woodbury,
    pub(crate) residuals: Vec<f64>,
    pub(crate) factored: Factored,
    pub(crate) trial: Vec<Contact>,
    pub(crate) lambda: Vec<f64>,
    /// `lambda` before a round's refinement: a round solved on to the
    /// tolerance keeps the lagged forces it was solved with.
    pub(crate) lambda_spare: Vec<f64>,
    pub(crate) released: Vec<bool>,
    pub(crate) detached: Vec<bool>,
    pub(crate) pinned: Vec<bool>,
    /// Per node, the rate (N/s) at which its normal force changed over the
    /// last step, if it stayed on the same surface (else 0): the impulse
    /// prediction's trend, and the first round's lagged normal force.
    pub(crate) normal_force_rates: Vec<f64>,
    /// Edge order of the outline's crossing sweep (see
    /// [`first_crossing`](crate::math::first_crossing)).
    pub(crate) edge_order: Vec<usize>,
    /// The step's broad phase: the surfaces' placements and those the rod
    /// can reach.
    pub(crate) nearby: Nearby,
    /// Per node, its contact frame with the surface the trial active set
    /// puts it on (meaningless for free nodes).
    pub(crate) touches: Vec<Touch>,
    /// Per free node, the surface its path in this round touches first
    /// and the fraction of the step at which it does.
    pub(crate) hits: Vec<Option<(usize, f64)>>,
    /// Per node, the surface whose constraint `contact::reproject` took
    /// again at the end position in this step.
    pub(crate) reprojected: Vec<Option<usize>>,
    /// Self contact's pairs and sweep (DESIGN §11).
    pub(crate) self_contact: SelfContact,
    /// The self-contact barrier of this step.
    pub(crate) barrier: Barrier,
    /// Start and end positions of the current iterate's path, relative to
    /// node 0's start position (for self contact).
    pub(crate) path_start: Vec<Vec2>,
    pub(crate) path_end: Vec<Vec2>,
    /// Per node, the mass whose approach self contact's barrier is made
    /// stiff enough to absorb where rigid bodies move with the rod: the
    /// node's own plus the bodies' it touches in this round, which push
    /// the whole rod (empty without bodies: the nodes' own masses serve).
    pub(crate) inertia: Vec<f64>,
    /// The gas pressure at the last iterate's x_θ, N/m.
    pub(crate) pressure: f64,
    /// The report of a checked step not yet committed.
    pub(crate) pending: crate::step::Pending,
}

impl Workspace {
    /// Buffers for `rod` with the given linear solver.
    pub fn new(rod: &Rod, kind: LinearSolverKind) -> Workspace {
        let n = rod.nodes();
        let band = BlockBand::new(n, rod.is_closed());
        Workspace {
            dv: vec![Vec2::zeros(); n],
            dv_base: vec![Vec2::zeros(); n],
            delta: vec![Vec2::zeros(); n],
            x_theta: vec![Vec2::zeros(); n],
            v_theta: vec![Vec2::zeros(); n],
            forces: vec![Vec2::zeros(); n],
            forces_spare: vec![Vec2::zeros(); n],
            friction: vec![Vec2::zeros(); n],
            friction_spare: vec![Vec2::zeros(); n],
            x_theta_spare: vec![Vec2::zeros(); n],
            v_theta_spare: vec![Vec2::zeros(); n],
            rhs_spare: vec![0.0; 2 * n],
            filter: vec![Mat2::identity(); n],
            z: vec![Vec2::zeros(); n],
            rhs: vec![0.0; 2 * n],
            low_rank: LowRank::new(n),
            left: (0..MAX_RANK).map(|_| vec![0.0; 2 * n]).collect(),
            solver: AnySolver::new(kind, &band),
            woodbury: Woodbury::new(2 * n),
            band,
            residuals: Vec::with_capacity(64),
            factored: Factored {
                valid: false,
                sx: 0.0,
                sv: 0.0,
                filter: vec![Mat2::identity(); n],
                floor: 0.0,
            },
            trial: vec![Contact::Free; n],
            lambda: vec![0.0; n],
            lambda_spare: vec![0.0; n],
            released: vec![false; n],
            detached: vec![false; n],
            pinned: vec![false; n],
            normal_force_rates: vec![0.0; n],
            edge_order: Vec::with_capacity(n),
            nearby: Nearby::default(),
            touches: vec![Touch::default(); n],
            hits: vec![None; n],
            reprojected: vec![None; n],
            self_contact: SelfContact::new(rod),
            barrier: Barrier {
                thickness: 0.0,
                reach: 0.0,
                stiffness: 0.0,
            },
            path_start: vec![Vec2::zeros(); n],
            path_end: vec![Vec2::zeros(); n],
            inertia: Vec::new(),
            pressure: 0.0,
            pending: Default::default(),
        }
    }

    /// Number of nodes this workspace is sized for.
    pub fn nodes(&self) -> usize {
        self.dv.len()
    }

    /// Whether this workspace fits `rod` and solver `kind`.
    pub fn fits(&self, rod: &Rod, kind: LinearSolverKind) -> bool {
        self.dv.len() == rod.nodes() && self.band.is_closed() == rod.is_closed() && self.solver.kind() == kind
    }

    /// Force-scaled Newton residuals (N) of the last step's last solve, one
    /// per evaluation, the last one the converged (or final) value; empty
    /// if that step was rejected before any solve.
    pub fn residual_history(&self) -> &[f64] {
        &self.residuals
    }

    /// Total force on each node at the last evaluation (x_θ, v_θ), N.
    pub fn forces(&self) -> &[Vec2] {
        &self.forces
    }

    /// Heap bytes held.
    pub fn heap_bytes(&self) -> usize {
        let vec2s = [
            &self.dv,
            &self.dv_base,
            &self.delta,
            &self.x_theta,
            &self.v_theta,
            &self.forces,
            &self.forces_spare,
            &self.friction,
            &self.friction_spare,
            &self.x_theta_spare,
            &self.v_theta_spare,
            &self.z,
            &self.path_start,
            &self.path_end,
        ];
        vec2s
            .iter()
            .map(|v| v.capacity() * std::mem::size_of::<Vec2>())
            .sum::<usize>()
            + (self.filter.capacity() + self.factored.filter.capacity()) * std::mem::size_of::<Mat2>()
            + (self.rhs.capacity()
                + self.rhs_spare.capacity()
                + self.residuals.capacity()
                + self.lambda.capacity()
                + self.lambda_spare.capacity()
                + self.normal_force_rates.capacity()
                + self.edge_order.capacity())
                * 8
            + self.trial.capacity() * std::mem::size_of::<Contact>()
            + self.released.capacity()
            + self.detached.capacity()
            + self.pinned.capacity()
            + self.left.iter().map(|l| l.capacity() * 8).sum::<usize>()
            + self.band.heap_bytes()
            + self.low_rank.heap_bytes()
            + self.solver.heap_bytes()
            + self.woodbury.heap_bytes()
            + self.self_contact.heap_bytes()
    }
}
