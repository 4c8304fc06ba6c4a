//! [`SensorDraws`]: what the sensor stages draw from and look up: the seed of the
//! stateless draws, the sensors' nominal noise (with per-landmark overrides of the lidar's)
//! and the map's landmark ids; and `extra_std`, the noise `noise-scale` adds.
//!
//! Read-only while the stages run; the stages' memory and counters are theirs.

use std::collections::BTreeMap;

use crate::nominal_noise::NominalNoise;
use crate::unit_draw::{gaussian_draw, unit_draw};

/// What the stages need to draw and to look up.
#[derive(Debug, Clone)]
pub(crate) struct SensorDraws {
    seed: u64,
    /// The sensors' own noise.
    pub(crate) nominal: NominalNoise,
    /// Per-landmark (range std, bearing std) overrides.
    landmark_noise: BTreeMap<usize, (f64, f64)>,
    /// Sorted, distinct.
    pub(crate) landmark_ids: Vec<usize>,
}

impl SensorDraws {
    /// Draws from `seed`, with the map's `landmark_ids` (any order, repeats allowed).
    pub(crate) fn new(seed: u64, nominal: NominalNoise, landmark_ids: &[usize]) -> Self {
        let mut ids = landmark_ids.to_vec();
        ids.sort_unstable();
        ids.dedup();
        Self {
            seed,
            nominal,
            landmark_noise: BTreeMap::new(),
            landmark_ids: ids,
        }
    }

    /// Overrides the nominal lidar noise of one landmark.
    pub(crate) fn set_landmark_noise(
        &mut self,
        landmark_id: usize,
        range_std_m: f64,
        bearing_std_rad: f64,
    ) {
        self.landmark_noise
            .insert(landmark_id, (range_std_m, bearing_std_rad));
    }

    /// [`unit_draw`] with this seed.
    pub(crate) fn unit(&self, fault: usize, tick: u64, sub: u64) -> f64 {
        unit_draw(self.seed, fault, tick, sub)
    }

    /// [`gaussian_draw`] with this seed (uses `sub` and `sub + 1`).
    pub(crate) fn gaussian(&self, fault: usize, tick: u64, sub: u64) -> f64 {
        gaussian_draw(self.seed, fault, tick, sub)
    }

    /// (range std, bearing std) of landmark `id`.
    pub(crate) fn lidar_std(&self, id: usize) -> (f64, f64) {
        self.landmark_noise
            .get(&id)
            .copied()
            .unwrap_or((self.nominal.range_std_m, self.nominal.bearing_std_rad))
    }
}

/// The std of the noise to add so that the total std is `factor` × `nominal`.
pub(crate) fn extra_std(nominal: f64, factor: f64) -> f64 {
    nominal * (factor * factor - 1.0).max(0.0).sqrt()
}
