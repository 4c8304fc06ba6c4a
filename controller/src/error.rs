//! [`ConfigError`]: why a [`crate::ControllerConfig`] or a path handed to
//! [`crate::PathFollower::new`] was refused. It owns the messages, which name the
//! offending key; it deliberately knows nothing of files or of the CLI that reports it.

use thiserror::Error;

/// A refused controller configuration or path.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum ConfigError {
    /// A configuration value is out of range.
    #[error("{key} must be {allowed} (got {value})")]
    OutOfRange {
        /// The key as the user writes it, e.g. `controller.gain`.
        key: &'static str,
        /// What is allowed, e.g. `> 0 and finite`.
        allowed: &'static str,
        /// The refused value.
        value: f64,
    },
    /// The path to follow has no segments.
    #[error("the path to follow has no segments")]
    EmptyPath,
    /// A segment of the path is not a valid line or arc.
    #[error("path segment {index} is invalid: {reason}")]
    InvalidSegment {
        /// Index of the segment in `Path::segments`.
        index: usize,
        /// What is wrong with it.
        reason: &'static str,
    },
}
