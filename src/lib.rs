//! `bevy_softring`: the Bevy plugin for soft rings (placeholder until the plugin issue lands).
//!
//! Today it re-exports the solver crate [`softring`].
pub use softring;
