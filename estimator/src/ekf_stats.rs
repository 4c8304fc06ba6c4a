//! What one correction did ([`CorrectionOutcome`]) and the counters of the filter:
//! [`EkfStats`] (predictions, accepted, inflated, gated and invalid observations,
//! re-initialisations) and [`LandmarkCounts`] (the observation counters of one
//! landmark), kept by [`crate::ekf::Ekf`] and read through [`crate::ekf::Ekf::stats`].

use std::collections::BTreeMap;

/// What [`crate::ekf::Ekf::correct`] did with one observation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum CorrectionOutcome {
    /// The state and covariance were updated; under a soft gate
    /// ([`crate::gate::Gate::Inflate`]) possibly with an inflated innovation covariance.
    Accepted {
        /// Normalised innovation squared of the observation, before any inflation.
        nis: f64,
        /// The soft gate inflated the innovation covariance (also counted in
        /// [`EkfStats::inflated`]; [`crate::gate::Gate::decide`] of `nis` tells by how much).
        inflated: bool,
    },
    /// The NIS exceeded the gate's rejection threshold; nothing changed.
    Gated {
        /// Normalised innovation squared of the observation.
        nis: f64,
    },
    /// The observation could not be used (non-finite input, landmark id mismatch,
    /// sensor on the landmark, `S` not positive definite, non-finite result); nothing changed.
    Invalid,
}

/// Per-landmark counters.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct LandmarkCounts {
    /// Observations accepted.
    pub updates: u64,
    /// Of the accepted observations, those a soft gate inflated.
    pub inflated: u64,
    /// Observations rejected by the gate.
    pub gated: u64,
    /// Observations rejected as invalid.
    pub rejected_invalid: u64,
}

/// Counters of what the filter has done.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct EkfStats {
    /// Prediction steps applied.
    pub predictions: u64,
    /// Prediction steps refused (negative or non-finite `dt`, non-finite odometry or result).
    pub invalid_predictions: u64,
    /// Observations accepted (including the inflated ones).
    pub updates: u64,
    /// Of the accepted observations, those a soft gate ([`crate::gate::Gate::Inflate`]) fused with an
    /// inflated innovation covariance: counted apart so that nothing is softened silently.
    pub inflated: u64,
    /// Observations rejected by the gate.
    pub gated: u64,
    /// Observations rejected as invalid.
    pub rejected_invalid: u64,
    /// Times the state was reset by [`crate::ekf::Ekf::reinitialise`].
    pub reinitialisations: u64,
    /// Calls of [`crate::ekf::Ekf::reinitialise`] refused (non-finite pose, covariance not
    /// symmetric positive definite after symmetrising).
    pub rejected_reinitialisations: u64,
    per_landmark: BTreeMap<usize, LandmarkCounts>,
}

impl EkfStats {
    /// Counters of landmark `id` (all zero for a landmark never observed).
    pub fn landmark(&self, id: usize) -> LandmarkCounts {
        self.per_landmark.get(&id).copied().unwrap_or_default()
    }

    /// Every observed landmark's counters, by ascending id.
    pub fn landmarks(&self) -> impl Iterator<Item = (usize, LandmarkCounts)> + '_ {
        self.per_landmark.iter().map(|(id, counts)| (*id, *counts))
    }

    pub(crate) fn record(&mut self, id: usize, outcome: &CorrectionOutcome) {
        let counts = self.per_landmark.entry(id).or_default();
        match *outcome {
            CorrectionOutcome::Accepted { inflated, .. } => {
                self.updates += 1;
                counts.updates += 1;
                if inflated {
                    self.inflated += 1;
                    counts.inflated += 1;
                }
            }
            CorrectionOutcome::Gated { .. } => {
                self.gated += 1;
                counts.gated += 1;
            }
            CorrectionOutcome::Invalid => {
                self.rejected_invalid += 1;
                counts.rejected_invalid += 1;
            }
        }
    }
}
