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

/// A ring's advance failed at `dt_min`: it was retried below `dt_min`
/// (down to a hard floor) in the same tick, and went on from there, or was
/// recovered ([`RingRecovered`]).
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

/// A ring whose step failed even below `dt_min` was recovered: its rest
/// shape, turned to its best-fit rotation, at its centre of mass with its
/// linear and angular momentum, pushed out of the surfaces (see
/// `softring::recover::recover_rigid`). The other rings never notice.
#[derive(Message, Debug, Clone, PartialEq)]
pub struct RingRecovered {
    /// The ring.
    pub ring: Entity,
    /// Simulated time of the failure, s.
    pub time: f64,
    /// Why its step failed.
    pub reason: String,
}

/// Two rings started touching (came within the contact barrier's reach of
/// each other) in this tick; `a < b`.
#[derive(Message, Debug, Clone, PartialEq)]
pub struct RingsTouched {
    /// One ring.
    pub a: Entity,
    /// The other.
    pub b: Entity,
}

/// Two rings that touched at the last tick no longer do; `a < b`.
#[derive(Message, Debug, Clone, PartialEq)]
pub struct RingsSeparated {
    /// One ring.
    pub a: Entity,
    /// The other.
    pub b: Entity,
}
