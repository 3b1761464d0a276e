//! The engine's one error type. Every message is written for the physicist reading it.

use thiserror::Error;

/// Everything that can go wrong in vibrobox-core.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum Error {
    /// A configuration value is out of range or inconsistent with another.
    #[error("{key} = {value}: {allowed}")]
    Config {
        /// The offending field of the engine config (`diameter`, `pair_law.r0`, `particles` for
        /// the area fraction); the Python package names the user's dotted key instead.
        key: String,
        /// The value as given.
        value: String,
        /// What is allowed instead.
        allowed: String,
    },
    /// Events kept happening without simulated time advancing (inelastic collapse, Zeno).
    #[error(
        "simulation stalled at t = {time} s: {events} events happened within {window} s of \
         simulated time (inelastic collapse or an endless collision sequence; \
         a contact time t_c > 0 (collisions.contact_time) usually cures it)"
    )]
    Stall {
        /// Simulated time at which the stall was detected [s].
        time: f64,
        /// Events counted inside the window.
        events: u64,
        /// The window of simulated time [s].
        window: f64,
    },
    /// A checkpoint cannot be used: not a checkpoint, another format or version, or damaged.
    #[error("checkpoint refused: {0}")]
    Checkpoint(String),
    /// An invariant of the engine was violated (overlap, a disk outside the box, calendar).
    #[error("invariant violated at t = {time} s: {what}")]
    Invariant {
        /// Simulated time [s].
        time: f64,
        /// Description of the violation.
        what: String,
    },
}

impl Error {
    /// Shorthand for a configuration error.
    pub fn config(key: &str, value: impl std::fmt::Display, allowed: &str) -> Self {
        Error::Config { key: key.to_string(), value: value.to_string(), allowed: allowed.to_string() }
    }
}

/// Result with the engine's error.
pub type Result<T> = std::result::Result<T, Error>;
