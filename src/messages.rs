//! Messages the plugin writes in
//! [`SoftRingSystems::Writeback`](crate::SoftRingSystems::Writeback).

use bevy::ecs::entity::Entity;
use bevy::prelude::Message;

/// A ring started touching a surface in this tick.
#[derive(Message, Debug, Clone, PartialEq)]
pub struct ContactStarted {
    /// The ring.
    pub ring: Entity,
    /// The surface.
    pub surface: Entity,
    /// Normal impulse on the ring from the surface in this tick, N·s.
    pub impulse: f64,
}

/// A ring stopped touching a surface in this tick.
#[derive(Message, Debug, Clone, PartialEq)]
pub struct ContactEnded {
    /// The ring.
    pub ring: Entity,
    /// The surface.
    pub surface: Entity,
    /// Normal impulse over the whole contact, N·s.
    pub impulse: f64,
}

/// A ring's step failed at dt_min; its state stays at the last good step
/// and it is not stepped again until its `SoftRing` changes.
#[derive(Message, Debug, Clone, PartialEq)]
pub struct StepFailed {
    /// The ring.
    pub ring: Entity,
    /// Simulated time of its last good state, s.
    pub time: f64,
    /// Why.
    pub reason: String,
}

/// A `SoftRing` could not be built.
#[derive(Message, Debug, Clone, PartialEq)]
pub struct RingInvalid {
    /// The ring.
    pub ring: Entity,
    /// Why, with the field.
    pub reason: String,
}
