//! [`ConfigError`]: why an estimator setting cannot be used. Its own file because both the
//! `[estimator]` section ([`crate::config`]) and the sections it holds
//! ([`crate::divergence::DivergenceConfig`]) report it.

/// Why an estimator setting cannot be used.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ConfigError {
    /// A value is out of its allowed range.
    #[error("{key} must be {requirement} (got {got})")]
    Invalid {
        /// The setting, e.g. `estimator.v_var`.
        key: String,
        /// What is allowed.
        requirement: &'static str,
        /// The offending value.
        got: String,
    },
    /// A per-landmark list does not have one value per landmark.
    #[error(
        "{key} has {got} values but there are {n_landmarks} landmarks; \
         give a single number, or {n_landmarks} values"
    )]
    LandmarkCount {
        /// The setting, e.g. `estimator.r_var`.
        key: String,
        /// How many values were given.
        got: usize,
        /// How many landmarks the map has.
        n_landmarks: usize,
    },
    /// The dataset's map is empty, so there is nothing to localise against.
    #[error(
        "the dataset has 0 landmarks (`l` is empty and `r`, `b` have 0 columns); \
         the replay needs at least one landmark"
    )]
    NoLandmarks,
}
