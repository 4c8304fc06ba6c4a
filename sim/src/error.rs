//! [`ConfigError`]: the one error type of the `sim` crate, raised when a scenario's
//! `[sim]` section (or an argument of a world-editing call such as
//! [`crate::SimWorld::kidnap`]) is not usable. It names the offending key, says what is
//! allowed and shows the value it got.
//!
//! Deliberately absent: runtime errors. Once a [`crate::SimWorld`] is built, stepping it
//! cannot fail; expected numeric outcomes elsewhere in the crate are plain values.

use thiserror::Error;

/// A configuration value that cannot be used, e.g. `sim.lidar.beams must be >= 1 (got 0)`.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
#[error("{key} {requirement} (got {got})")]
pub struct ConfigError {
    /// The dotted key of the offending value, e.g. `sim.lidar.beams` or `sim.landmarks[2].radius_m`.
    pub key: String,
    /// What is allowed, phrased to follow the key, e.g. `must be >= 1`.
    pub requirement: String,
    /// The value that was given, formatted for humans.
    pub got: String,
}

impl ConfigError {
    /// An error for `key`, which `requirement` (e.g. "must be > 0"), given `got`.
    pub fn new(key: impl Into<String>, requirement: impl Into<String>, got: impl ToString) -> Self {
        Self {
            key: key.into(),
            requirement: requirement.into(),
            got: got.to_string(),
        }
    }
}
