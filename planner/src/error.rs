//! The planner's errors: [`ConfigError`] (an invalid `[mission]` or `[planner]`
//! value, naming its key) and [`PlanError`] (why a mission could not be planned).
//!
//! It deliberately holds no parsing errors: the caller owns the file and its
//! deserializer (unknown keys are rejected there by `deny_unknown_fields`).

/// An invalid configuration value. Every message names the key, says what is
/// allowed and shows the value found.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ConfigError {
    /// A list that must have at least one entry is empty.
    #[error("{key} must be non-empty (got an empty list)")]
    Empty {
        /// The key, e.g. `mission.waypoints`.
        key: String,
    },
    /// A number that must be finite is NaN or infinite.
    #[error("{key} must be a finite number (got {value})")]
    NotFinite {
        /// The key, e.g. `mission.waypoints[2].x`.
        key: String,
        /// The value found.
        value: f64,
    },
    /// A number that must be finite and > 0 is not.
    #[error("{key} must be finite and > 0 (got {value})")]
    NotPositive {
        /// The key, e.g. `planner.turn_radius`.
        key: String,
        /// The value found.
        value: f64,
    },
    /// A number is outside the range the planner supports.
    #[error("{key} must be between {min} and {max} {unit} (got {value})")]
    OutOfRange {
        /// The key, e.g. `mission.waypoints[2].x`.
        key: String,
        /// The value found.
        value: f64,
        /// Smallest allowed value.
        min: f64,
        /// Largest allowed value.
        max: f64,
        /// Unit of the value, for the message.
        unit: &'static str,
    },
}

impl ConfigError {
    /// The offending key, e.g. `mission.speed`.
    pub fn key(&self) -> &str {
        match self {
            ConfigError::Empty { key }
            | ConfigError::NotFinite { key, .. }
            | ConfigError::NotPositive { key, .. }
            | ConfigError::OutOfRange { key, .. } => key,
        }
    }
}

/// Why [`crate::MissionPlan::plan`] failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PlanError {
    /// The mission or planner configuration is invalid.
    #[error("invalid configuration: {0}")]
    Config(#[from] ConfigError),
    /// No Dubins path exists for a leg although the configuration is valid: the
    /// geometry overflows (coordinates near the largest `f64`).
    #[error("no Dubins path for leg {number} (the 1-based leg ending at waypoint {number}): the geometry is not finite", number = leg + 1)]
    NoPath {
        /// Index of the leg: leg 0 goes from the start to waypoint 0.
        leg: usize,
    },
}
