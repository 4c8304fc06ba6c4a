//! The largest numbers a scenario's `[estimator]` section may give, shared by its checks
//! (`config.rs`, `model_config.rs`).

/// The largest standard deviation the filter is given (initial error, process and
/// measurement noise, the odometry scale's walks), in SI units: a million metres, metres
/// per second, radians. Far above it the covariance overflows in its products: at 1e308
/// in the initial covariance at once, in `v_var` after 77 s of the seed mission.
pub const MAX_STD: f64 = 1e6;
/// The largest variance, [`MAX_STD`] squared.
pub const MAX_VARIANCE: f64 = MAX_STD * MAX_STD;
