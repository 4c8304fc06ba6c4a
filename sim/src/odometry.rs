//! [`WheelOdometry`] and its sensor [`OdometrySensor`]: the robot's own motion readings, a
//! speed from the rear wheel's encoder and a yaw rate from a gyro, each with Gaussian noise.
//!
//! # Model
//!
//! Between two reads at `t₀` and `t₁` (normally one control period apart):
//!
//! ```text
//! v = r (θ_w(t₁) − θ_w(t₀)) / (t₁ − t₀) + n_v,    n_v ~ N(0, v_var)
//! ω = (ψ(t₁) − ψ(t₀)) / (t₁ − t₀)        + n_ω,    n_ω ~ N(0, om_var)
//! ```
//!
//! with `θ_w` the wheel's spin angle (the encoder count) and `ψ` the unwrapped heading (the
//! integrated gyro). So `v` is the mean *wheel surface* speed over the period: it equals the
//! ground speed only while the tyre does not slip, which is how slip corrupts dead reckoning.
//! Means over the period (not samples) make a unicycle prediction over that period exact when
//! there is no slip. The first read, or a second read in the same tick, has no period and
//! returns the instantaneous values instead. The defaults are the seed's Q = diag(0.01, 0.25).
//!
//! Deliberately absent: encoder quantisation, gyro bias and scale errors.

use rand_chacha::ChaCha8Rng;

use crate::config::OdometryConfig;
use crate::noise::{NoiseSource, gaussian};

/// One odometry reading.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct WheelOdometry {
    /// Forward speed from the rear wheel encoder (wheel surface speed), noisy [m/s].
    pub v_mps: f64,
    /// Yaw rate from the gyro, noisy [rad/s].
    pub omega_radps: f64,
}

/// What the sensor integrates: the state at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OdometrySample {
    /// Simulated time [s].
    pub time_s: f64,
    /// Encoder: the rear wheel's accumulated spin angle [rad].
    pub wheel_angle_rad: f64,
    /// Gyro: the accumulated (unwrapped) heading [rad].
    pub heading_unwrapped_rad: f64,
    /// Instantaneous wheel surface speed [m/s] (used when there is no period).
    pub wheel_surface_speed_mps: f64,
    /// Instantaneous yaw rate [rad/s] (used when there is no period).
    pub yaw_rate_radps: f64,
}

/// The encoder + gyro pair with its noise streams and the last read's sample.
#[derive(Debug, Clone)]
pub struct OdometrySensor {
    config: OdometryConfig,
    speed_rng: ChaCha8Rng,
    yaw_rate_rng: ChaCha8Rng,
    last_read: Option<OdometrySample>,
}

impl OdometrySensor {
    /// A sensor with the given noise, seeded from the scenario `seed`.
    pub fn new(config: OdometryConfig, seed: u64) -> Self {
        Self {
            config,
            speed_rng: NoiseSource::OdometrySpeed.rng(seed),
            yaw_rate_rng: NoiseSource::OdometryYawRate.rng(seed),
            last_read: None,
        }
    }

    /// The reading for the period since the last read (see the module doc).
    pub fn read(&mut self, now: OdometrySample, wheel_radius_m: f64) -> WheelOdometry {
        let (v_mps, omega_radps) = match self.last_read {
            Some(last) if now.time_s > last.time_s => {
                let period_s = now.time_s - last.time_s;
                (
                    wheel_radius_m * (now.wheel_angle_rad - last.wheel_angle_rad) / period_s,
                    (now.heading_unwrapped_rad - last.heading_unwrapped_rad) / period_s,
                )
            }
            _ => (now.wheel_surface_speed_mps, now.yaw_rate_radps),
        };
        self.last_read = Some(now);
        WheelOdometry {
            v_mps: v_mps + gaussian(&mut self.speed_rng, self.config.v_var),
            omega_radps: omega_radps + gaussian(&mut self.yaw_rate_rng, self.config.om_var),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample(time_s: f64, wheel_angle_rad: f64, heading_unwrapped_rad: f64) -> OdometrySample {
        OdometrySample {
            time_s,
            wheel_angle_rad,
            heading_unwrapped_rad,
            wheel_surface_speed_mps: 9.0,
            yaw_rate_radps: -9.0,
        }
    }

    #[test]
    fn noiseless_reads_are_period_means() {
        let mut sensor = OdometrySensor::new(
            OdometryConfig {
                v_var: 0.0,
                om_var: 0.0,
            },
            1,
        );
        let first = sensor.read(sample(0.0, 0.0, 0.0), 0.1);
        assert_eq!(
            first,
            WheelOdometry {
                v_mps: 9.0,
                omega_radps: -9.0
            }
        );
        // 0.02 s later the wheel turned 1 rad (0.1 m) and the heading 0.02 rad.
        let second = sensor.read(sample(0.02, 1.0, 0.02), 0.1);
        assert!((second.v_mps - 5.0).abs() < 1e-12);
        assert!((second.omega_radps - 1.0).abs() < 1e-12);
        // Same instant again: no period, instantaneous values.
        assert_eq!(sensor.read(sample(0.02, 1.0, 0.02), 0.1).v_mps, 9.0);
    }

    #[test]
    fn noise_has_the_seeds_variances() {
        let mut sensor = OdometrySensor::new(OdometryConfig::default(), 3);
        let n = 4000;
        let (mut sum_v2, mut sum_w2) = (0.0, 0.0);
        sensor.read(sample(0.0, 0.0, 0.0), 0.1);
        for k in 1..=n {
            let reading = sensor.read(sample(k as f64 * 0.02, 0.0, 0.0), 0.1);
            sum_v2 += reading.v_mps.powi(2);
            sum_w2 += reading.omega_radps.powi(2);
        }
        let (var_v, var_w) = (sum_v2 / n as f64, sum_w2 / n as f64);
        // Relative standard error of a variance estimate: √(2/n) = 2.2 %.
        assert!((var_v / 0.01 - 1.0).abs() < 0.09, "{var_v}");
        assert!((var_w / 0.25 - 1.0).abs() < 0.09, "{var_w}");
    }
}
