//! Offline replay of a [`Dataset`] through the estimator of a run
//! ([`crate::localiser::Localiser`]: the EKF with its gate, divergence monitor and
//! re-initialisation): [`replay()`], its settings ([`ReplayConfig`], [`ResolvedNoise`]
//! with the precedence rule [`ResolvedNoise::resolve`]) and its result ([`ReplayReport`],
//! [`EstimateRecord`], [`ReplayEvent`]).
//!
//! It deliberately does no IO: the caller loads the dataset and writes the report
//! (JSON) and the trajectory (CSV). Nothing here reads a clock.
//!
//! This file holds the step loop and its errors ([`ReplayError`]); the settings and the
//! noise precedence are in the private submodule `config`, the report's types in
//! `report`, the running sums of its figures in `metrics`.
//!
//! # Step loop and indexing
//!
//! Row `k` of the dataset holds the odometry commanded at `t[k]` (`v[k]`, `om[k]`)
//! and the observations taken at `t[k]` (`r[k, :]`, `b[k, :]`). Hence, from the
//! start sample `k0` (0, or the first valid true pose that is no heading glitch when the
//! filter is started from the truth, that is without a given start or one the dataset
//! carries), one [`crate::localiser::Localiser::update`] a row:
//!
//! ```text
//! step at t[k0] with row k0's odometry (nothing to predict yet) and row k0's observations
//! for k in k0+1 .. N:
//!     step at t[k]: predict over dt = t[k] - t[k-1] with (v[k-1], om[k-1])  -- the input
//!                   held over [t[k-1], t[k]); none when odometry_held[k-1] says the
//!                   recorded filter held its previous odometry there
//!                   correct with every landmark j seen in row k (r[k, j] > 0, and
//!                   r <= max_range if set), as landmark j + 1, in landmark order (or in
//!                   the order the `scan` variable lists row k's observations, when it
//!                   does); re-initialise if diverged
//!     record the estimate at t[k]
//! ```
//!
//! That is the step a run's estimator node takes at each control tick, with the same
//! values: a run's log (`log.mat`) holds, per row, the odometry and the scan as the
//! node received them, so the replay gives the run's estimate bit for bit.
//!
//! The seed corrected the prediction to `t[k]` with row `k - 1`, i.e. with
//! observations one sample old, compared against a state one step ahead of them.
//! That is only right for logs whose measurement rows lag by one; for data where
//! row `k` is measured at `t[k]` (simulated logs, the MRCLAM conversion) the
//! same-row rule is the consistent one. On a simulated 10 Hz log at 1 m/s the
//! seed's rule is measurably worse (test `seed_indexing_is_worse_on_synthetic_data`);
//! on MRCLAM (50 Hz, about 0.1 m/s, so one sample is ~2 mm of travel) the two agree
//! to 1 mm of RMSE.
//!
//! # Metrics
//!
//! Over every recorded sample (including the start) whose truth is valid: RMSE and
//! maximum absolute error of x, y and the wrapped heading, the fraction of samples
//! whose error is within 3σ of the filter's own variance, and the mean NEES (3 dof).
//! Samples whose true heading is a glitch ([`crate::truth_glitches`]) count for x and
//! y but not for the heading or the NEES; `heading_glitches` says how many. `nis_mean` is
//! over accepted observations only (gated ones are, by construction, the large ones), so
//! under a hard gate it is judged against the truncated χ²(2)
//! ([`crate::consistency::nis_verdict`]: 1.907, not 2, for a consistent filter under the
//! 99 % gate); `nis_mean_all` is over every usable observation, gated or not, and is
//! χ²(2) for a consistent filter whatever the gate. Without truth the metric fields are
//! `None` (JSON `null`).

use crate::config::ConfigError;
use crate::consistency::{nis_verdict, what_disagreement_means};
use crate::dataset::Dataset;
use crate::ekf::{LandmarkObservation, Odometry};
use crate::localiser::Localiser;
use crate::truth_glitches::{GLITCH_THRESHOLD_RAD, heading_glitches};

mod config;
mod metrics;
mod report;

use self::config::validate;
pub use self::config::{NoiseOverrides, NoiseSource, NoiseSources, ReplayConfig, ResolvedNoise};
use self::metrics::Metrics;
pub use self::report::{
    EstimateRecord, ObservationFate, ObservationRecord, ReplayEvent, ReplayEventKind, ReplayReport,
    Within3Sigma,
};

/// Why a replay could not run.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ReplayError {
    /// No initial pose was given and the dataset has no valid ground truth to start from
    /// (see [`Dataset::first_valid_truth`]).
    #[error(
        "no initial pose: none was given and the dataset has no valid ground truth to start \
         from (x_true, y_true, th_true are missing, or true_valid is 0 at every sample); \
         give a start pose (e.g. --init x,y,heading_deg or the scenario's mission.start)"
    )]
    NoInitialPose,
    /// A setting is out of range or does not fit the dataset.
    #[error(transparent)]
    Config(#[from] ConfigError),
}

/// Runs the estimator over `dataset` (see the module doc for the step loop).
pub fn replay(dataset: &Dataset, config: &ReplayConfig) -> Result<ReplayReport, ReplayError> {
    validate(dataset, config)?;
    let glitches = heading_glitches(dataset, GLITCH_THRESHOLD_RAD);
    let (start, initial) = match config.initial_pose.or(dataset.initial_estimate()) {
        Some(pose) => (0, pose),
        None => (0..dataset.n_samples())
            .find_map(|k| {
                dataset
                    .truth(k)
                    .filter(|_| !glitches[k])
                    .map(|pose| (k, pose))
            })
            .ok_or(ReplayError::NoInitialPose)?,
    };
    let mut localiser = Localiser::new(&config.filter, initial, dataset.landmarks())?;
    let mut metrics = Metrics::with_capacity(dataset.n_samples() - start);
    let (t, v, om) = (dataset.t_s(), dataset.v_mps(), dataset.omega_radps());
    let held = dataset.odometry_held();
    let mut row = Vec::with_capacity(dataset.n_landmarks());
    let mut scan = Vec::with_capacity(dataset.n_landmarks());
    for k in start..dataset.n_samples() {
        // The odometry of the period that ends at t[k]: row k - 1's (row k's own at the start).
        let from = if k > start { k - 1 } else { k };
        let odometry = (!held.is_some_and(|held| held[from] && k > start)).then_some(Odometry {
            v_mps: v[from],
            omega_radps: om[from],
        });
        dataset.scan_into(k, &mut row);
        scan.clear();
        scan.extend(
            row.iter()
                .copied()
                .filter(|&(_, range_m, _)| config.max_range_m.is_none_or(|max| range_m <= max))
                .map(|(j, range_m, bearing_rad)| LandmarkObservation {
                    landmark_id: j + 1,
                    range_m,
                    bearing_rad,
                }),
        );
        let events = localiser.update(
            t[k],
            odometry.as_ref(),
            (!scan.is_empty()).then_some(scan.as_slice()),
        );
        metrics.events(k, t[k], &events);
        for (observation, outcome) in localiser.corrections().unwrap_or(&[]) {
            metrics.observation(k, observation.landmark_id - 1, outcome);
        }
        metrics.record(&localiser, t[k], dataset.truth(k), glitches[k]);
    }
    Ok(report(dataset, config, &localiser, metrics))
}

/// The report of a finished replay.
fn report(
    dataset: &Dataset,
    config: &ReplayConfig,
    localiser: &Localiser,
    metrics: Metrics,
) -> ReplayReport {
    let stats = localiser.ekf().stats();
    let per_landmark = |f: fn(crate::ekf::LandmarkCounts) -> u64| -> Vec<u64> {
        (0..dataset.n_landmarks())
            .map(|j| f(stats.landmark(j + 1)))
            .collect()
    };
    let gate = config.filter.gate;
    let nis_mean = metrics.nis_mean();
    let nis_verdict = nis_mean
        .and_then(|mean| nis_verdict(mean, metrics.nis_count(), 2.0, gate.rejection_threshold()));
    let nees_mean = metrics.nees_mean();
    ReplayReport {
        steps: stats.predictions + stats.invalid_predictions,
        updates: stats.updates,
        gated: stats.gated,
        inflated: stats.inflated,
        truth_samples: metrics.truth_samples(),
        rmse_x_m: metrics.rmse(0),
        rmse_y_m: metrics.rmse(1),
        rmse_heading_rad: metrics.rmse(2),
        max_error_x_m: metrics.max(0),
        max_error_y_m: metrics.max(1),
        max_error_heading_rad: metrics.max(2),
        within_3sigma: metrics.within_3sigma(),
        heading_glitches: metrics.heading_glitches(),
        nis_mean,
        nis_mean_all: metrics.nis_mean_all(),
        nis_verdict,
        nees_mean,
        consistency: what_disagreement_means(nees_mean, nis_verdict.as_ref()),
        gated_per_landmark: per_landmark(|c| c.gated),
        updates_per_landmark: per_landmark(|c| c.updates),
        inflated_per_landmark: per_landmark(|c| c.inflated),
        invalid_predictions: stats.invalid_predictions,
        rejected_invalid: stats.rejected_invalid,
        rejected_invalid_per_landmark: per_landmark(|c| c.rejected_invalid),
        odometry_held: localiser.odometry_held(),
        divergences: localiser.divergences(),
        reinitialisations: stats.reinitialisations,
        fixes_refused: localiser.fixes_refused(),
        noise: ResolvedNoise::of(&config.filter, dataset.n_landmarks()),
        gate,
        events: metrics.events_list(),
        trajectory: metrics.trajectory,
        observations: metrics.observations,
    }
}
