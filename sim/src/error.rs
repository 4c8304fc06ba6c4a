//! [`ConfigError`]: the one error type of the `sim` crate, raised when a scenario's
//! `[sim]` section (or an argument of a world-editing call such as
//! [`crate::SimWorld::kidnap`]) is not usable. It names the offending key, says what is
//! allowed and shows the value it got. The value checks that raise it (`check_positive`
//! and the like) are here too, for every section's `validate`.
//!
//! Deliberately absent: runtime errors. A step fails only when the world's state became
//! non-finite ([`crate::SimError`]); expected numeric outcomes elsewhere in the crate are
//! plain values.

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

/// `value` must be finite.
pub(crate) fn check_finite(key: &str, value: f64) -> Result<(), ConfigError> {
    if value.is_finite() {
        Ok(())
    } else {
        Err(ConfigError::new(key, "must be finite", value))
    }
}

/// Both coordinates must be finite.
pub(crate) fn check_finite_pair(key: &str, value: [f64; 2]) -> Result<(), ConfigError> {
    if value[0].is_finite() && value[1].is_finite() {
        Ok(())
    } else {
        Err(ConfigError::new(
            key,
            "must be finite",
            format!("[{}, {}]", value[0], value[1]),
        ))
    }
}

/// A pose (of the robot: at the start, after a kidnap) must be finite.
pub(crate) fn check_pose(key: &str, pose: geometry::Pose) -> Result<(), ConfigError> {
    if pose.is_finite() {
        Ok(())
    } else {
        Err(ConfigError::new(
            key,
            "must be finite",
            format!("({}, {}, {})", pose.x, pose.y, pose.heading),
        ))
    }
}

/// A fault's time window `[start_s, end_s)`: both finite and `end_s` after `start_s`
/// (`key` names `end_s` in the error).
pub(crate) fn check_window(key: &'static str, start_s: f64, end_s: f64) -> Result<(), ConfigError> {
    if start_s.is_finite() && end_s.is_finite() && end_s > start_s {
        Ok(())
    } else {
        Err(ConfigError::new(
            key,
            format!("must be finite and > start_s = {start_s}"),
            end_s,
        ))
    }
}

/// `value` must be finite and > 0.
pub(crate) fn check_positive(key: &str, value: f64) -> Result<(), ConfigError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(ConfigError::new(key, "must be finite and > 0", value))
    }
}

/// `value` must be finite and >= 0.
pub(crate) fn check_non_negative(key: &str, value: f64) -> Result<(), ConfigError> {
    if value.is_finite() && value >= 0.0 {
        Ok(())
    } else {
        Err(ConfigError::new(key, "must be finite and >= 0", value))
    }
}

/// The magnitudes a vehicle's sizes, mass, inertia and motor torque may take, in SI units.
/// The physics stays finite well beyond both ends (runs checked from 1e-9 to 1e20); at 1e-300
/// or 1e50 it does not.
pub const PHYSICAL_MAGNITUDES: std::ops::RangeInclusive<f64> = 1e-6..=1e6;

/// The largest variance of a sensor's noise (the lidar's, the encoder's, the gyro's), in SI
/// units squared: a standard deviation of 1e6. At 1e308 the readings made the estimator's
/// NIS sum and covariance overflow.
pub const MAX_NOISE_VARIANCE: f64 = 1e12;

/// A noise variance: finite, >= 0 and at most [`MAX_NOISE_VARIANCE`].
pub(crate) fn check_noise_variance(key: &str, value: f64) -> Result<(), ConfigError> {
    check_in_range(key, value, 0.0, MAX_NOISE_VARIANCE)
}

/// The largest friction coefficient, of the floor (`[sim.friction]`) and of a slip fault: ten
/// times rubber on dry asphalt. At 1e308 the tyre forces became NaN.
pub const MAX_MU: f64 = 10.0;

/// A friction coefficient: finite, >= 0 and at most [`MAX_MU`].
pub(crate) fn check_mu(key: &str, value: f64) -> Result<(), ConfigError> {
    check_in_range(key, value, 0.0, MAX_MU)
}

/// `value` must lie in [`PHYSICAL_MAGNITUDES`].
pub(crate) fn check_physical(key: &str, value: f64) -> Result<(), ConfigError> {
    check_in_range(
        key,
        value,
        *PHYSICAL_MAGNITUDES.start(),
        *PHYSICAL_MAGNITUDES.end(),
    )
}

/// `value` must lie in `[low, high]` (both finite).
pub(crate) fn check_in_range(
    key: &str,
    value: f64,
    low: f64,
    high: f64,
) -> Result<(), ConfigError> {
    if value.is_finite() && value >= low && value <= high {
        Ok(())
    } else {
        Err(ConfigError::new(
            key,
            format!("must be in [{low}, {high}]"),
            value,
        ))
    }
}
