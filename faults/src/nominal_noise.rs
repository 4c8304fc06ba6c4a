//! [`NominalNoise`]: the standard deviations the simulated sensors already have, which
//! `noise-scale` multiplies. The caller (the sim shell) takes them from the `[sim]` section.
//!
//! Plain data; it draws nothing (see [`crate::unit_draw`]).

use serde::{Deserialize, Serialize};

/// Nominal sensor noise, as standard deviations.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct NominalNoise {
    /// Range std of the lidar \[m\] (per-landmark values: [`crate::SensorFaults::with_landmark_noise`]).
    pub range_std_m: f64,
    /// Bearing std of the lidar \[rad\].
    pub bearing_std_rad: f64,
    /// Encoder speed std \[m/s\].
    pub v_std_mps: f64,
    /// Gyro turn-rate std \[rad/s\].
    pub omega_std_radps: f64,
}
