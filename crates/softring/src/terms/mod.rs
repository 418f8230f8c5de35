//! The physical terms of the model, one file each (DESIGN §2). Energy terms
//! give their value, gradient and Hessian; damping gives its force and
//! velocity Jacobian. Gradients add into node-major slices of [`Vec2`];
//! Hessians add `scale ×` themselves into a [`MatrixSink`].
//!
//! | term | energy / force | file |
//! |---|---|---|
//! | stretch | `½ EA l̄ (|e|/l̄ − 1)²` per edge (at θ = ½ its discrete gradient) | [`stretch`] |
//! | bend | `½ EI (κ − κ̄)²/Δl̄` per hinge, `κ = 2 tan(φ/2)` | [`bend`] |
//! | pressure | `−pA` (constant) or `−C ln A` (ideal gas) | [`pressure`] |
//! | gravity and loads | `−Σ (m_i g + f_i)·x_i` | [`gravity`] |
//! | damping | `−γ m_i (v_i − v_ref,i)` | [`damping`] |
//! | kinetic friction | `−μk λ_i ŝ t` on sliding nodes | [`friction`] |
//! | self contact | `κ b(d)`, `b = −(d − d̂)² ln(d/d̂)` per node–edge pair | [`barrier`] |
//! | separation of entangled rods | `½ k δ²` (Huber) on each node's depth into the other rod, `−c u` on its normal velocity | [`separation`] |
//!
//! On a closed ring the force evaluation takes stretch, bend and pressure
//! together in one pass over the nodes ([`ring`], from the same element
//! functions).
//!
//! [`Vec2`]: crate::Vec2
//! [`MatrixSink`]: crate::linalg::MatrixSink

pub mod barrier;
pub mod bend;
pub mod damping;
pub mod friction;
pub mod gravity;
pub mod pressure;
pub mod ring;
pub mod separation;
pub mod stretch;
