//! [`NoiseSource`]: one seeded random stream per noise source, so that adding, removing or
//! consuming one source never changes the numbers any other source draws.
//!
//! Each source gets `ChaCha8Rng::seed_from_u64(seed)` switched to its own stream
//! (`set_stream(source.stream_id())`): ChaCha's 64-bit stream id selects an independent
//! key-stream under the same key, so the sources are independent and each is reproducible
//! from (seed, source) alone. Gaussian draws are `σ · z` with `z ~ N(0, 1)` from
//! `rand_distr::StandardNormal`, so a zero variance gives exact zero noise.
//!
//! Deliberately absent: bias, drift and outliers (faults add those later).

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;

/// A named source of sensor noise.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum NoiseSource {
    /// The wheel encoder's speed reading.
    OdometrySpeed,
    /// The gyro's yaw-rate reading.
    OdometryYawRate,
    /// The lidar's raw beam ranges.
    LidarBeams,
    /// The range and bearing readings of one landmark (1-based id).
    Landmark(usize),
    /// The estimator's initial error in a simulated run (`estimator.initial_error`): the
    /// world decides how far from the truth the filter believes it starts.
    InitialEstimate,
}

/// Stream ids below this are for the fixed sources; landmark `id` uses `LANDMARK_STREAM_BASE + id`.
const LANDMARK_STREAM_BASE: u64 = 1_000;

impl NoiseSource {
    /// The ChaCha stream id of this source (stable: part of the replay contract).
    pub fn stream_id(self) -> u64 {
        match self {
            NoiseSource::OdometrySpeed => 1,
            NoiseSource::OdometryYawRate => 2,
            NoiseSource::LidarBeams => 3,
            NoiseSource::InitialEstimate => 4,
            NoiseSource::Landmark(id) => LANDMARK_STREAM_BASE + id as u64,
        }
    }

    /// This source's generator for the scenario `seed`.
    pub fn rng(self, seed: u64) -> ChaCha8Rng {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        rng.set_stream(self.stream_id());
        rng
    }
}

/// One draw of zero-mean Gaussian noise with variance `variance` (>= 0).
pub fn gaussian(rng: &mut ChaCha8Rng, variance: f64) -> f64 {
    let z: f64 = rng.sample(StandardNormal);
    variance.sqrt() * z
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sources_are_reproducible_and_distinct() {
        let a: Vec<u64> = (0..4)
            .map(|_| NoiseSource::OdometrySpeed.rng(42).random())
            .collect();
        let mut rng = NoiseSource::OdometrySpeed.rng(42);
        let b: Vec<u64> = (0..4).map(|_| rng.random()).collect();
        assert_ne!(
            a, b,
            "each call makes a fresh generator, so a repeats its first draw"
        );
        assert!(a.iter().all(|&x| x == a[0]));
        assert_eq!(a[0], b[0]);
        let mut other = NoiseSource::OdometryYawRate.rng(42);
        assert_ne!(other.random::<u64>(), b[0]);
        let mut landmark = NoiseSource::Landmark(1).rng(42);
        assert_ne!(landmark.random::<u64>(), b[0]);
        let mut other_seed = NoiseSource::OdometrySpeed.rng(43);
        assert_ne!(other_seed.random::<u64>(), b[0]);
    }

    #[test]
    fn gaussian_has_the_requested_variance() {
        let mut rng = NoiseSource::LidarBeams.rng(1);
        let n = 20_000;
        let draws: Vec<f64> = (0..n).map(|_| gaussian(&mut rng, 0.25)).collect();
        let mean = draws.iter().sum::<f64>() / n as f64;
        let var = draws.iter().map(|d| (d - mean).powi(2)).sum::<f64>() / (n - 1) as f64;
        // Standard error of the mean 0.0035, of the variance 0.0025.
        assert!(mean.abs() < 0.015, "{mean}");
        assert!((var - 0.25).abs() < 0.0125, "{var}");
        assert_eq!(gaussian(&mut rng, 0.0), 0.0);
    }
}
