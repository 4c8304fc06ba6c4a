//! [`Steering`]: the front wheel's steer angle from the commanded yaw rate, through the
//! kinematic bicycle's inverse and an optional yaw-rate PI loop, with angle and rate limits
//! ([`SteeringConfig`]).
//!
//! # Model
//!
//! The kinematic bicycle about the rear axle (Rajamani, *Vehicle Dynamics and Control*,
//! 2nd ed., sec. 2.2, with the slip angles set to zero) gives `ω = v tan δ / L`, so
//!
//! ```text
//! δ_ff = atan(L ω_cmd / v)                           feed-forward (v floored at v_min)
//! u    = kp (ω_cmd − ω) + ki ∫(ω_cmd − ω) dt          yaw-rate correction [rad/s] (optional)
//! δ*   = sat_{±δ_max}( atan(L (ω_cmd + u) / v) )
//! δ   ← δ + sat_{±δ̇_max dt}(δ* − δ)                  steering servo rate limit
//! ```
//!
//! The correction is added in yaw-rate units, so the loop gain does not change with speed.
//! `v` is the rear wheel's encoder speed (what the robot itself knows, so a spinning wheel
//! fools it as it would a real one) and `ω` the true yaw rate (a clean on-board rate gyro in
//! the low-level loop; the noisy gyro of [`crate::odometry`] is the estimator's sensor).
//! The integral is conditional, as in [`crate::driven_wheel`].
//!
//! Deliberately absent: steering compliance and servo dynamics beyond the rate limit.

use serde::{Deserialize, Serialize};

use crate::error::ConfigError;
use crate::error::{check_non_negative, check_positive};

/// The steering actuator and yaw-rate loop (`[sim.vehicle.steering]`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SteeringConfig {
    /// Steer angle limit [deg], in (0, 90).
    pub max_steer_deg: f64,
    /// Steer rate limit of the servo [deg/s].
    pub max_steer_rate_deg_s: f64,
    /// Whether the yaw-rate PI loop corrects the feed-forward steer angle.
    pub yaw_rate_loop: bool,
    /// Proportional gain of the yaw-rate loop [-] (rad/s of correction per rad/s of error).
    pub yaw_rate_kp: f64,
    /// Integral gain of the yaw-rate loop [1/s].
    pub yaw_rate_ki_per_s: f64,
    /// Speed floor of the feed-forward `atan(L ω / v)` [m/s].
    pub min_speed_mps: f64,
}

impl Default for SteeringConfig {
    fn default() -> Self {
        Self {
            max_steer_deg: 30.0,
            max_steer_rate_deg_s: 360.0,
            yaw_rate_loop: true,
            yaw_rate_kp: 0.5,
            yaw_rate_ki_per_s: 4.0,
            min_speed_mps: 0.5,
        }
    }
}

impl SteeringConfig {
    /// Checks the parameters; `key` is the section, e.g. `sim.vehicle.steering`.
    pub fn validate(&self, key: &str) -> Result<(), ConfigError> {
        if !(self.max_steer_deg > 0.0 && self.max_steer_deg < 90.0) {
            return Err(ConfigError::new(
                format!("{key}.max_steer_deg"),
                "must be in (0, 90)",
                self.max_steer_deg,
            ));
        }
        check_positive(
            &format!("{key}.max_steer_rate_deg_s"),
            self.max_steer_rate_deg_s,
        )?;
        check_non_negative(&format!("{key}.yaw_rate_kp"), self.yaw_rate_kp)?;
        check_non_negative(&format!("{key}.yaw_rate_ki_per_s"), self.yaw_rate_ki_per_s)?;
        check_positive(&format!("{key}.min_speed_mps"), self.min_speed_mps)
    }
}

/// The steering state.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Steering {
    /// Steer angle of the front wheel [rad], positive to the left.
    pub angle_rad: f64,
    /// Integral of the yaw-rate error [rad].
    pub yaw_error_integral_rad: f64,
}

/// The kinematic bicycle's inverse: the steer angle [rad] that turns at `omega_radps` when
/// the rear axle moves at `speed_mps`, with `|speed|` floored at `min_speed_mps` (a standing
/// robot steers as if rolling forward at the floor speed).
pub fn kinematic_steer_angle(
    wheelbase_m: f64,
    omega_radps: f64,
    speed_mps: f64,
    min_speed_mps: f64,
) -> f64 {
    let speed = if speed_mps.abs() >= min_speed_mps {
        speed_mps
    } else if speed_mps < 0.0 {
        -min_speed_mps
    } else {
        min_speed_mps
    };
    (wheelbase_m * omega_radps / speed).atan()
}

impl Steering {
    /// One control update over `dt_s`: moves the steer angle towards the angle that yields
    /// `omega_cmd_radps`, given the encoder speed and the measured yaw rate; returns it [rad].
    pub fn update(
        &mut self,
        config: &SteeringConfig,
        wheelbase_m: f64,
        omega_cmd_radps: f64,
        speed_mps: f64,
        yaw_rate_radps: f64,
        dt_s: f64,
    ) -> f64 {
        let max_steer_rad = config.max_steer_deg.to_radians();
        let mut correction = 0.0;
        if config.yaw_rate_loop {
            let error = omega_cmd_radps - yaw_rate_radps;
            let integral = self.yaw_error_integral_rad + error * dt_s;
            let candidate = kinematic_steer_angle(
                wheelbase_m,
                omega_cmd_radps + config.yaw_rate_kp * error + config.yaw_rate_ki_per_s * integral,
                speed_mps,
                config.min_speed_mps,
            );
            let unwinds = error * self.yaw_error_integral_rad < 0.0;
            if candidate.abs() < max_steer_rad || unwinds {
                self.yaw_error_integral_rad = integral;
            }
            correction =
                config.yaw_rate_kp * error + config.yaw_rate_ki_per_s * self.yaw_error_integral_rad;
        }
        let target = kinematic_steer_angle(
            wheelbase_m,
            omega_cmd_radps + correction,
            speed_mps,
            config.min_speed_mps,
        )
        .clamp(-max_steer_rad, max_steer_rad);
        let max_change = config.max_steer_rate_deg_s.to_radians() * dt_s;
        self.angle_rad += (target - self.angle_rad).clamp(-max_change, max_change);
        self.angle_rad
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn open_loop() -> SteeringConfig {
        SteeringConfig {
            yaw_rate_loop: false,
            ..SteeringConfig::default()
        }
    }

    #[test]
    fn feed_forward_is_the_kinematic_inverse() {
        // L = 0.5, ω = 1, v = 5: δ = atan(0.1).
        assert!((kinematic_steer_angle(0.5, 1.0, 5.0, 0.5) - 0.1f64.atan()).abs() < 1e-15);
        // Reversing flips the steer direction for the same yaw rate.
        assert!((kinematic_steer_angle(0.5, 1.0, -5.0, 0.5) + 0.1f64.atan()).abs() < 1e-15);
        // Standing still: floored at 0.5 m/s.
        assert!((kinematic_steer_angle(0.5, 0.2, 0.0, 0.5) - 0.2f64.atan()).abs() < 1e-15);
    }

    #[test]
    fn angle_and_rate_limits_hold() {
        let config = open_loop();
        let mut steering = Steering::default();
        // One 10 ms update may move at most 3.6 degrees.
        let first = steering.update(&config, 0.5, 100.0, 5.0, 0.0, 0.01);
        assert!((first - 3.6f64.to_radians()).abs() < 1e-12, "{first}");
        for _ in 0..100 {
            steering.update(&config, 0.5, 100.0, 5.0, 0.0, 0.01);
        }
        assert!((steering.angle_rad - 30f64.to_radians()).abs() < 1e-12);
    }

    #[test]
    fn yaw_rate_loop_steers_more_when_the_robot_under_turns() {
        let config = SteeringConfig::default();
        let mut steering = Steering::default();
        for _ in 0..200 {
            steering.update(&config, 0.5, 1.0, 5.0, 0.8, 0.005);
        }
        // The correction grows with the integral: well above the feed-forward atan(0.1).
        assert!(
            steering.angle_rad > 0.1f64.atan() * 1.2,
            "{}",
            steering.angle_rad
        );
        // Without an error the loop adds nothing.
        let mut matched = Steering::default();
        for _ in 0..200 {
            matched.update(&config, 0.5, 1.0, 5.0, 1.0, 0.005);
        }
        assert!((matched.angle_rad - 0.1f64.atan()).abs() < 1e-12);
    }
}
