//! The parts of the `[estimator]` section that describe the robot and its sensors beyond
//! white noise, each off (the identity) by default, so that a simulated run's filter is
//! the plain one: [`RangeConfig`] (`[estimator.range]`: what the sensor's range is),
//! [`OdometryModelConfig`] (`[estimator.odometry]`: how the robot follows its odometry)
//! and [`CorrelatedNoiseConfig`] (`[estimator.correlated_noise]`: measurement errors that
//! persist over seconds). Why each exists, and what it measured on the real MRCLAM robot,
//! is in [`crate::tune`](mod@crate::tune) ("The error that remains").
//!
//! ```toml
//! [estimator.range]
//! kind = "euclidean"        # "depth": the distance along the sensor's axis (a camera's)
//! scale = 1.0               # range = scale * (euclidean or depth distance) + offset_m
//! offset_m = 0.0
//!
//! [estimator.odometry]
//! delay_s = 0.0             # the robot follows its odometry (a velocity command) this late
//! turn_rate_scale = 1.0     # the robot turns this much per unit of odometry turn rate
//!
//! [estimator.correlated_noise]
//! range_std_m = 0.0             # per landmark, a first-order Gauss-Markov range error
//! common_bearing_std_rad = 0.0  # one bearing error all landmarks share (on top of r_var, b_var)
//! time_constant_s = 10.0        # their correlation time
//! ```

use serde::{Deserialize, Serialize};

use crate::config_error::ConfigError;
use crate::model::{RangeKind, RangeModel};

/// `[estimator.range]`: the range the sensor reports, as a function of where the landmark
/// is ([`RangeModel`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RangeConfig {
    /// `"euclidean"` (a lidar) or `"depth"` (the distance along the sensor's axis: a
    /// camera that reads range from a landmark's apparent size).
    pub kind: RangeKind,
    /// Multiplies the distance \[-\].
    pub scale: f64,
    /// Added to it \[m\].
    pub offset_m: f64,
}

impl Default for RangeConfig {
    /// The Euclidean range itself.
    fn default() -> Self {
        Self {
            kind: RangeKind::Euclidean,
            scale: 1.0,
            offset_m: 0.0,
        }
    }
}

impl RangeConfig {
    /// The model of this section.
    pub fn model(&self) -> RangeModel {
        RangeModel {
            kind: self.kind,
            scale: self.scale,
            offset_m: self.offset_m,
        }
    }

    fn validate(&self) -> Result<(), ConfigError> {
        positive_finite("estimator.range.scale", self.scale)?;
        finite("estimator.range.offset_m", self.offset_m)
    }
}

/// `[estimator.odometry]`: how the robot's motion follows its odometry.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct OdometryModelConfig {
    /// The robot follows its odometry this late \[s\] (a velocity command's latency; 0 for
    /// an odometry that measures the motion).
    pub delay_s: f64,
    /// The turn rate the robot makes per unit of odometry turn rate \[-\].
    pub turn_rate_scale: f64,
}

impl Default for OdometryModelConfig {
    /// No delay, the turn rate as it is.
    fn default() -> Self {
        Self {
            delay_s: 0.0,
            turn_rate_scale: 1.0,
        }
    }
}

impl OdometryModelConfig {
    fn validate(&self) -> Result<(), ConfigError> {
        if !(self.delay_s.is_finite() && self.delay_s >= 0.0) {
            return Err(ConfigError::Invalid {
                key: "estimator.odometry.delay_s".to_owned(),
                requirement: "a finite delay >= 0 in seconds",
                got: self.delay_s.to_string(),
            });
        }
        positive_finite("estimator.odometry.turn_rate_scale", self.turn_rate_scale)
    }
}

/// `[estimator.correlated_noise]`: a range error per landmark and a bearing error common
/// to all landmarks that persist over `time_constant_s` (first-order Gauss-Markov),
/// carried as considered states of a Schmidt-Kalman update (`crate::ekf`'s `considered`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CorrelatedNoiseConfig {
    /// Standard deviation of each landmark's range error \[m\] (0: none).
    pub range_std_m: f64,
    /// Standard deviation of the bearing error all landmarks share \[rad\] (0: none): the
    /// sensor's yaw against the robot's heading, which the filter cannot tell from a
    /// heading error.
    pub common_bearing_std_rad: f64,
    /// Their correlation time \[s\].
    pub time_constant_s: f64,
}

impl Default for CorrelatedNoiseConfig {
    /// None (the white noise of `r_var` and `b_var` only).
    fn default() -> Self {
        Self {
            range_std_m: 0.0,
            common_bearing_std_rad: 0.0,
            time_constant_s: 10.0,
        }
    }
}

impl CorrelatedNoiseConfig {
    /// Whether there is any correlated error to carry.
    pub fn is_on(&self) -> bool {
        self.range_std_m > 0.0 || self.common_bearing_std_rad > 0.0
    }

    fn validate(&self) -> Result<(), ConfigError> {
        for (key, value) in [
            ("estimator.correlated_noise.range_std_m", self.range_std_m),
            (
                "estimator.correlated_noise.common_bearing_std_rad",
                self.common_bearing_std_rad,
            ),
        ] {
            if !(value.is_finite() && value >= 0.0) {
                return Err(ConfigError::Invalid {
                    key: key.to_owned(),
                    requirement: "a finite standard deviation >= 0",
                    got: value.to_string(),
                });
            }
        }
        positive_finite(
            "estimator.correlated_noise.time_constant_s",
            self.time_constant_s,
        )
    }
}

/// Checks the three sections of this file.
pub(crate) fn validate_models(
    range: &RangeConfig,
    odometry: &OdometryModelConfig,
    correlated: &CorrelatedNoiseConfig,
) -> Result<(), ConfigError> {
    range.validate()?;
    odometry.validate()?;
    correlated.validate()
}

fn positive_finite(key: &str, value: f64) -> Result<(), ConfigError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(ConfigError::Invalid {
            key: key.to_owned(),
            requirement: "a finite number > 0",
            got: value.to_string(),
        })
    }
}

fn finite(key: &str, value: f64) -> Result<(), ConfigError> {
    if value.is_finite() {
        Ok(())
    } else {
        Err(ConfigError::Invalid {
            key: key.to_owned(),
            requirement: "a finite number",
            got: value.to_string(),
        })
    }
}
