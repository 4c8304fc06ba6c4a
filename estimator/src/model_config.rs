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
use crate::limits::MAX_STD;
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
        within(
            "estimator.range.scale",
            self.scale,
            Above(0.0),
            MAX_SCALE,
            "a calibration scale > 0 and <= 10",
        )?;
        within(
            "estimator.range.offset_m",
            self.offset_m,
            AtLeast(-MAX_STD),
            MAX_STD,
            "a calibration offset of at most 1e6 m either way",
        )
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
        within(
            "estimator.odometry.delay_s",
            self.delay_s,
            AtLeast(0.0),
            MAX_DELAY_S,
            "a delay >= 0 and <= 10 in seconds",
        )?;
        within(
            "estimator.odometry.turn_rate_scale",
            self.turn_rate_scale,
            Above(0.0),
            MAX_SCALE,
            "a calibration scale > 0 and <= 10",
        )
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
            within(
                key,
                value,
                AtLeast(0.0),
                MAX_STD,
                "a standard deviation >= 0 and <= 1e6",
            )?;
        }
        within(
            "estimator.correlated_noise.time_constant_s",
            self.time_constant_s,
            Above(0.0),
            MAX_TIME_CONSTANT_S,
            "a correlation time > 0 and <= 1e9 in seconds",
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

/// The largest calibration scale a scenario may give (range, turn rate): far beyond any
/// sensor's, and the fuzzing found 1e308 overflowing the prediction within a second.
const MAX_SCALE: f64 = 10.0;
/// The longest odometry delay \[s\]: far beyond a velocity command's latency; the filter
/// keeps the odometry of that long in memory.
const MAX_DELAY_S: f64 = 10.0;
/// The longest correlation time \[s\] (about 30 years: "constant").
const MAX_TIME_CONSTANT_S: f64 = 1e9;

/// The lower end of an allowed interval: inclusive or not.
#[derive(Debug, Clone, Copy)]
enum Low {
    AtLeast(f64),
    Above(f64),
}
use Low::{Above, AtLeast};

/// `value` must be finite, above `low` and at most `high` (`requirement` says so, for the
/// user).
fn within(
    key: &str,
    value: f64,
    low: Low,
    high: f64,
    requirement: &'static str,
) -> Result<(), ConfigError> {
    let low_ok = match low {
        AtLeast(low) => value >= low,
        Above(low) => value > low,
    };
    if value.is_finite() && low_ok && value <= high {
        Ok(())
    } else {
        Err(ConfigError::Invalid {
            key: key.to_owned(),
            requirement,
            got: value.to_string(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Regression: the fuzzing set `estimator.odometry.turn_rate_scale = 1e308`, which the
    /// checks passed and which overflowed the prediction 1.24 s into the seed mission. Each
    /// quantity is refused just beyond its bound, naming its key, and accepted at it.
    #[test]
    fn every_model_quantity_is_refused_beyond_its_bound_naming_its_key() {
        type Set = fn(&mut (RangeConfig, OdometryModelConfig, CorrelatedNoiseConfig), f64);
        let cases: [(&str, Set, f64, f64); 7] = [
            (
                "estimator.range.scale",
                |c, v| c.0.scale = v,
                MAX_SCALE,
                1e308,
            ),
            (
                "estimator.range.offset_m",
                |c, v| c.0.offset_m = v,
                -MAX_STD,
                -1e7,
            ),
            (
                "estimator.odometry.delay_s",
                |c, v| c.1.delay_s = v,
                MAX_DELAY_S,
                11.0,
            ),
            (
                "estimator.odometry.turn_rate_scale",
                |c, v| c.1.turn_rate_scale = v,
                MAX_SCALE,
                1e308,
            ),
            (
                "estimator.correlated_noise.range_std_m",
                |c, v| c.2.range_std_m = v,
                MAX_STD,
                1e7,
            ),
            (
                "estimator.correlated_noise.common_bearing_std_rad",
                |c, v| c.2.common_bearing_std_rad = v,
                MAX_STD,
                f64::INFINITY,
            ),
            (
                "estimator.correlated_noise.time_constant_s",
                |c, v| c.2.time_constant_s = v,
                MAX_TIME_CONSTANT_S,
                0.0,
            ),
        ];
        for (key, set, accepted, refused) in cases {
            let mut sections = Default::default();
            set(&mut sections, accepted);
            let (range, odometry, correlated) = &sections;
            assert_eq!(
                validate_models(range, odometry, correlated),
                Ok(()),
                "{key}"
            );
            set(&mut sections, refused);
            let (range, odometry, correlated) = &sections;
            match validate_models(range, odometry, correlated) {
                Err(ConfigError::Invalid { key: got, .. }) => assert_eq!(got, key),
                other => panic!("{key} = {refused}: {other:?}"),
            }
        }
    }
}
