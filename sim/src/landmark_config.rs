//! [`LandmarkConfig`]: one `[[sim.landmarks]]` post. Its own file because both the `[sim]`
//! section ([`crate::config`]) and the seed world ([`crate::seed_scenario`]) make them.

use geometry::Point;
use serde::{Deserialize, Serialize};

use crate::error::{ConfigError, check_finite, check_noise_variance, check_positive};

/// One `[[sim.landmarks]]` entry: a fixed circular post the lidar can identify.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LandmarkConfig {
    /// Post centre, world x [m].
    pub x: f64,
    /// Post centre, world y [m].
    pub y: f64,
    /// Post radius [m].
    #[serde(default = "default_landmark_radius_m")]
    pub radius_m: f64,
    /// Variance of the range reading's Gaussian noise [m²].
    #[serde(default = "default_landmark_range_var")]
    pub range_var: f64,
    /// Variance of the bearing reading's Gaussian noise [rad²].
    #[serde(default = "default_landmark_bearing_var")]
    pub bearing_var: f64,
}

fn default_landmark_radius_m() -> f64 {
    0.2
}
fn default_landmark_range_var() -> f64 {
    0.01
}
fn default_landmark_bearing_var() -> f64 {
    0.25
}

impl LandmarkConfig {
    /// A post at (`x`, `y`) [m] with the default radius and the given noise variances.
    pub fn new(x: f64, y: f64, range_var: f64, bearing_var: f64) -> Self {
        Self {
            x,
            y,
            radius_m: default_landmark_radius_m(),
            range_var,
            bearing_var,
        }
    }

    /// The post centre.
    pub fn centre(&self) -> Point {
        Point::new(self.x, self.y)
    }

    /// Checks the post; `key` is its dotted position, e.g. `sim.landmarks[2]`.
    pub fn validate(&self, key: &str) -> Result<(), ConfigError> {
        check_finite(&format!("{key}.x"), self.x)?;
        check_finite(&format!("{key}.y"), self.y)?;
        check_positive(&format!("{key}.radius_m"), self.radius_m)?;
        check_noise_variance(&format!("{key}.range_var"), self.range_var)?;
        check_noise_variance(&format!("{key}.bearing_var"), self.bearing_var)
    }
}
