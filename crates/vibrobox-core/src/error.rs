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
    #[error("{}", stall_message(*.time, *.events, *.window, *.contact_time))]
    Stall {
        /// Simulated time at which the stall was detected [s].
        time: f64,
        /// Events counted inside the window.
        events: u64,
        /// The window of simulated time [s].
        window: f64,
        /// The TC model's contact time t_c of the run [s] (0: the model is off).
        contact_time: f64,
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

/// What a stall says: without the TC model, to turn it on; with it on (t_c > 0 did not stop
/// the sequence), what else to change.
fn stall_message(time: f64, events: u64, window: f64, contact_time: f64) -> String {
    let what = format!("simulation stalled at t = {time} s: {events} events happened within {window} s of simulated time");
    if contact_time > 0.0 {
        format!(
            "{what}, although the TC model is on (collisions.contact_time = {contact_time} s): a sequence of \
             collisions faster than t_c stops (a dense cluster, or a deep bed resting on a wall). To get past it, \
             increase collisions.contact_time; make slow impacts less inelastic (raise collisions.restitution, or \
             collisions.r0 or collisions.v0 of r(v)); put fewer layers at rest on the piston (system.layers); or, \
             if the run is legitimately this busy, allow more events per window (run.watchdog_events, \
             run.watchdog_seconds)"
        )
    } else {
        format!(
            "{what} (inelastic collapse or an endless collision sequence; a contact time t_c > 0 \
             (collisions.contact_time) usually cures it)"
        )
    }
}

/// Result with the engine's error.
pub type Result<T> = std::result::Result<T, Error>;

#[cfg(test)]
mod tests {
    use super::*;

    fn stall(contact_time: f64) -> String {
        Error::Stall { time: 0.5, events: 1_000_001, window: 1e-9, contact_time }.to_string()
    }

    #[test]
    fn a_stall_without_the_tc_model_recommends_it() {
        let m = stall(0.0);
        assert!(m.starts_with("simulation stalled at t = 0.5 s: 1000001 events happened within 0.000000001 s"), "{m}");
        assert!(m.contains("a contact time t_c > 0 (collisions.contact_time) usually cures it"), "{m}");
    }

    #[test]
    fn a_stall_with_the_tc_model_on_says_what_else_to_change() {
        // t_c is already positive: recommending "t_c > 0" would be no advice at all.
        let m = stall(1e-5);
        assert!(m.starts_with("simulation stalled at t = 0.5 s: 1000001 events"), "{m}");
        assert!(!m.contains("t_c > 0"), "{m}");
        assert!(m.contains("the TC model is on (collisions.contact_time = 0.00001 s)"), "{m}");
        for key in ["increase collisions.contact_time", "collisions.restitution", "collisions.v0", "system.layers", "run.watchdog_events"] {
            assert!(m.contains(key), "{key}: {m}");
        }
    }
}
