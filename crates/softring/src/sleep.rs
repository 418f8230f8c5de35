//! Sleeping, as rigid-body engines do it: a ring (or an island of rings
//! stepped together) that has stayed still for a while stops being
//! stepped until something disturbs it. A pile at rest then costs next to
//! nothing per tick.
//!
//! A ring is *still* over an advance when no node ends it faster than
//! [`Sleeping::speed`]; once it (every member of its island) has been
//! still for [`Sleeping::time`], it falls asleep: its velocities and its
//! step's warm start are zeroed and its advances only move its clock. Its
//! positions, contact states and last reactions stay as they were (a
//! sleeping ring resting on the ground still reports the reactions that
//! carry it).
//!
//! It never sleeps, and is woken if asleep, when its settings do not
//! allow it ([`SolverSettings::sleeping`] `None`, the default), when a
//! surface it may touch moves (a kinematic collider with a velocity) or
//! names a rigid body (whose motion the ring's steps carry), or when one
//! of its nodes is driven at a velocity. An awake ring that comes within
//! reach of a sleeping one joins its island, and the whole island wakes.
//! A host that changes a ring's state or surfaces by hand (a teleport, an
//! impulse, a new force, a collider moved) calls
//! [`Simulation::wake`](crate::Simulation::wake).

use crate::settings::{Environment, SolverSettings};
use crate::state::{NodeConstraint, RodState};

/// When a still ring falls asleep ([`SolverSettings::sleeping`]).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(default, deny_unknown_fields))]
#[cfg_attr(feature = "bevy_reflect", derive(bevy_reflect::Reflect))]
pub struct Sleeping {
    /// The speed no node may exceed for the ring to count as still, m/s
    /// (default 0.05).
    pub speed: f64,
    /// How long a ring (every member of its island) must stay still to
    /// fall asleep, s (default 0.5).
    pub time: f64,
}

impl Default for Sleeping {
    fn default() -> Self {
        Sleeping {
            speed: 0.05,
            time: 0.5,
        }
    }
}

/// A ring's sleep: how long it has been still, and whether it sleeps.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub(crate) struct Sleep {
    /// Time still, s.
    pub(crate) still: f64,
    /// Asleep: its advances only move its clock.
    pub(crate) asleep: bool,
}

/// Whether a ring with these settings, state and environment may sleep at
/// all (see the module docs).
pub(crate) fn may_sleep(settings: &SolverSettings, state: &RodState, env: &Environment) -> bool {
    settings.sleeping.is_some()
        && env.surfaces.iter().all(|s| {
            s.body.is_none() && s.velocity == crate::math::Vec2::zeros() && s.angular_velocity == 0.0
        })
        && state.constraints.iter().all(|c| match c {
            NodeConstraint::Free => true,
            NodeConstraint::Fixed(v) => *v == crate::math::Vec2::zeros(),
        })
}

impl Sleep {
    /// Takes in an accepted advance of `duration` that ended in `state`:
    /// the still time grows if the ring may sleep and no node is faster
    /// than the threshold, else it starts again. Returns whether the ring
    /// has been still long enough to fall asleep.
    pub(crate) fn observe(
        &mut self,
        settings: &SolverSettings,
        state: &RodState,
        env: &Environment,
        duration: f64,
    ) -> bool {
        let still = settings.sleeping.filter(|s| {
            may_sleep(settings, state, env)
                && state
                    .velocities
                    .iter()
                    .all(|v| v.norm_squared() <= s.speed * s.speed)
        });
        match still {
            Some(s) => {
                self.still += duration;
                self.still >= s.time
            }
            None => {
                self.still = 0.0;
                false
            }
        }
    }

    /// Puts the ring to sleep: its velocities and warm start zeroed.
    pub(crate) fn fall_asleep(&mut self, state: &mut RodState) {
        self.asleep = true;
        for v in state.velocities.iter_mut().chain(&mut state.accelerations) {
            *v = crate::math::Vec2::zeros();
        }
    }

    /// Wakes the ring; its still time starts again.
    pub(crate) fn wake(&mut self) {
        *self = Sleep::default();
    }
}
