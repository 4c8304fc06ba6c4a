//! Offline replay of a [`Dataset`] through the [`Ekf`]: [`replay()`], its settings
//! ([`ReplayConfig`], [`ResolvedNoise`] with the precedence rule
//! [`ResolvedNoise::resolve`]) and its result ([`ReplayReport`], [`EstimateRecord`]).
//!
//! It deliberately does no IO: the caller loads the dataset and writes the report
//! (JSON) and the trajectory (CSV). Nothing here reads a clock.
//!
//! This file holds the step loop, its errors ([`ReplayError`]) and the running sums the
//! metrics come from; the settings and the noise precedence are in the private
//! submodule `config`, the report's types in `report`.
//!
//! # Step loop and indexing
//!
//! Row `k` of the dataset holds the odometry commanded at `t[k]` (`v[k]`, `om[k]`)
//! and the observations taken at `t[k]` (`r[k, :]`, `b[k, :]`). Hence, from the
//! start sample `k0` (0, or the first valid true pose when the filter is started
//! from the truth, that is without a given start or one the dataset carries):
//!
//! ```text
//! correct with row k0
//! for k in k0+1 .. N:
//!     predict over dt = t[k] - t[k-1] with (v[k-1], om[k-1])   -- the input held over [t[k-1], t[k])
//!     correct with every landmark j seen in row k (r[k, j] > 0, and r <= max_range if set)
//!     record the estimate at t[k]
//! ```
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
//! Over every recorded sample (including the start) whose truth is valid:
//! RMSE and maximum absolute error of x, y and the wrapped heading, the fraction
//! of samples whose error is within 3σ of the filter's own variance, and the mean
//! NEES (3 dof). `nis_mean` is over accepted observations only (gated ones are,
//! by construction, the large ones), so under a hard gate it is judged against the
//! truncated χ²(2) ([`crate::consistency::nis_verdict`], in `nis_verdict`: 1.907, not 2,
//! for a consistent filter under the 99 % gate); `nis_mean_all` is over every usable
//! observation, gated or not, and is χ²(2) for a consistent filter whatever the gate.
//! Without truth the metric fields are `None` (JSON `null`).

use geometry::{Pose, wrap_angle};

use crate::config::ConfigError;
use crate::consistency::nis_verdict;
use crate::dataset::Dataset;
use crate::ekf::{
    CorrectionOutcome, Ekf, EkfParams, Landmark, LandmarkObservation, Odometry, nees,
};

mod config;
mod report;

use self::config::validate;
pub use self::config::{NoiseOverrides, NoiseSource, NoiseSources, ReplayConfig, ResolvedNoise};
pub use self::report::{
    EstimateRecord, ObservationFate, ObservationRecord, ReplayReport, Within3Sigma,
};

/// Why a replay could not run.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ReplayError {
    /// No initial pose was given and the dataset has no valid truth to start from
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

/// Runs the filter over `dataset` (see the module doc for the step loop).
pub fn replay(dataset: &Dataset, config: &ReplayConfig) -> Result<ReplayReport, ReplayError> {
    replay_with_scale(dataset, config, None)
}

/// [`replay`] with the filter's optional odometry-scale state
/// ([`crate::ekf::Ekf::with_odometry_scale`]), as `bikeloop run` configures it.
pub fn replay_with_scale(
    dataset: &Dataset,
    config: &ReplayConfig,
    scale: Option<crate::ekf::ScaleModel>,
) -> Result<ReplayReport, ReplayError> {
    validate(dataset, config)?;
    let (start, initial) = match config.initial_pose.or(dataset.initial_estimate()) {
        Some(pose) => (0, pose),
        // The same sample `Dataset::first_valid_truth` gives, with its index.
        None => (0..dataset.n_samples())
            .find_map(|k| dataset.truth(k).map(|pose| (k, pose)))
            .ok_or(ReplayError::NoInitialPose)?,
    };
    let landmarks = config.noise.landmarks(dataset);
    let params = EkfParams {
        v_var: config.noise.v_var,
        om_var: config.noise.om_var,
        lidar_offset_m: config.lidar_offset_m,
        gate: config.gate,
    };
    let mut ekf = Ekf::new(initial, config.initial_covariance, params);
    if let Some(model) = scale {
        ekf = ekf.with_odometry_scale(model);
    }
    let mut metrics = Metrics::default();
    let mut trajectory = Vec::with_capacity(dataset.n_samples() - start);
    let (t, v, om) = (dataset.t_s(), dataset.v_mps(), dataset.omega_radps());

    correct_row(
        &mut ekf,
        dataset,
        start,
        &landmarks,
        config.max_range_m,
        &mut metrics,
    );
    trajectory.push(metrics.record(&ekf, t[start], dataset.truth(start)));
    let mut steps = 0u64;
    for k in start + 1..dataset.n_samples() {
        let odometry = Odometry {
            v_mps: v[k - 1],
            omega_radps: om[k - 1],
        };
        ekf.predict(&odometry, t[k] - t[k - 1]);
        steps += 1;
        correct_row(
            &mut ekf,
            dataset,
            k,
            &landmarks,
            config.max_range_m,
            &mut metrics,
        );
        trajectory.push(metrics.record(&ekf, t[k], dataset.truth(k)));
    }

    let stats = ekf.stats();
    let per_landmark = |f: fn(crate::ekf::LandmarkCounts) -> u64| -> Vec<u64> {
        (0..dataset.n_landmarks())
            .map(|j| f(stats.landmark(j)))
            .collect()
    };
    Ok(ReplayReport {
        steps,
        updates: stats.updates,
        gated: stats.gated,
        inflated: stats.inflated,
        rmse_x_m: metrics.rmse(|s| s.sq_x),
        rmse_y_m: metrics.rmse(|s| s.sq_y),
        rmse_heading_rad: metrics.rmse(|s| s.sq_heading),
        max_error_x_m: metrics.max(metrics.max_x),
        max_error_y_m: metrics.max(metrics.max_y),
        max_error_heading_rad: metrics.max(metrics.max_heading),
        within_3sigma: Within3Sigma {
            x: metrics.fraction(metrics.within_x),
            y: metrics.fraction(metrics.within_y),
            heading: metrics.fraction(metrics.within_heading),
        },
        nis_mean: (metrics.nis_count > 0).then(|| metrics.nis_sum / metrics.nis_count as f64),
        nis_mean_all: (metrics.nis_all_count > 0)
            .then(|| metrics.nis_all_sum / metrics.nis_all_count as f64),
        nis_verdict: (metrics.nis_count > 0)
            .then(|| {
                nis_verdict(
                    metrics.nis_sum / metrics.nis_count as f64,
                    metrics.nis_count,
                    2.0,
                    config.gate.rejection_threshold(),
                )
            })
            .flatten(),
        nees_mean: (metrics.nees_count > 0).then(|| metrics.nees_sum / metrics.nees_count as f64),
        gated_per_landmark: per_landmark(|c| c.gated),
        updates_per_landmark: per_landmark(|c| c.updates),
        inflated_per_landmark: per_landmark(|c| c.inflated),
        invalid_predictions: stats.invalid_predictions,
        rejected_invalid: stats.rejected_invalid,
        rejected_invalid_per_landmark: per_landmark(|c| c.rejected_invalid),
        noise: config.noise.clone(),
        gate: config.gate,
        trajectory,
        observations: metrics.observations,
    })
}

/// Fuses every usable observation of row `k`.
fn correct_row(
    ekf: &mut Ekf,
    dataset: &Dataset,
    k: usize,
    landmarks: &[Landmark],
    max_range_m: Option<f64>,
    metrics: &mut Metrics,
) {
    for (j, range_m, bearing_rad) in dataset.observations(k) {
        if max_range_m.is_some_and(|max| range_m > max) {
            continue;
        }
        let observation = LandmarkObservation {
            landmark_id: j,
            range_m,
            bearing_rad,
        };
        let (nis, fate) = match ekf.correct(&observation, &landmarks[j]) {
            CorrectionOutcome::Accepted { nis, inflated } => {
                metrics.nis_sum += nis;
                metrics.nis_count += 1;
                let fate = if inflated {
                    ObservationFate::Inflated
                } else {
                    ObservationFate::Accepted
                };
                (nis, fate)
            }
            CorrectionOutcome::Gated { nis } => (nis, ObservationFate::Gated),
            CorrectionOutcome::Invalid => continue,
        };
        metrics.nis_all_sum += nis;
        metrics.nis_all_count += 1;
        metrics.observations.push(ObservationRecord {
            sample: k,
            landmark: j,
            nis,
            fate,
        });
    }
}

/// Running sums for the report.
#[derive(Debug, Default)]
struct Metrics {
    samples: u64,
    sq: SquaredErrors,
    max_x: f64,
    max_y: f64,
    max_heading: f64,
    within_x: u64,
    within_y: u64,
    within_heading: u64,
    nees_sum: f64,
    nees_count: u64,
    nis_sum: f64,
    nis_count: u64,
    nis_all_sum: f64,
    nis_all_count: u64,
    observations: Vec<ObservationRecord>,
}

#[derive(Debug, Default, Clone, Copy)]
struct SquaredErrors {
    sq_x: f64,
    sq_y: f64,
    sq_heading: f64,
}

impl Metrics {
    /// Adds the estimate at one sample to the sums; returns its record.
    fn record(&mut self, ekf: &Ekf, t: f64, truth: Option<Pose>) -> EstimateRecord {
        let pose = ekf.pose();
        let p = ekf.covariance();
        if let Some(truth) = truth {
            let ex = (pose.x - truth.x).abs();
            let ey = (pose.y - truth.y).abs();
            let eh = wrap_angle(pose.heading - truth.heading).abs();
            self.samples += 1;
            self.sq.sq_x += ex * ex;
            self.sq.sq_y += ey * ey;
            self.sq.sq_heading += eh * eh;
            self.max_x = self.max_x.max(ex);
            self.max_y = self.max_y.max(ey);
            self.max_heading = self.max_heading.max(eh);
            self.within_x += u64::from(ex <= 3.0 * p[(0, 0)].sqrt());
            self.within_y += u64::from(ey <= 3.0 * p[(1, 1)].sqrt());
            self.within_heading += u64::from(eh <= 3.0 * p[(2, 2)].sqrt());
            if let Some(value) = nees(pose, &p, truth) {
                self.nees_sum += value;
                self.nees_count += 1;
            }
        }
        EstimateRecord {
            t,
            x: pose.x,
            y: pose.y,
            heading: pose.heading,
            var_x: p[(0, 0)],
            var_y: p[(1, 1)],
            var_heading: p[(2, 2)],
            cov_xy: p[(0, 1)],
            cov_x_heading: p[(0, 2)],
            cov_y_heading: p[(1, 2)],
        }
    }

    fn rmse(&self, component: fn(&SquaredErrors) -> f64) -> Option<f64> {
        (self.samples > 0).then(|| (component(&self.sq) / self.samples as f64).sqrt())
    }

    fn max(&self, value: f64) -> Option<f64> {
        (self.samples > 0).then_some(value)
    }

    fn fraction(&self, count: u64) -> Option<f64> {
        (self.samples > 0).then(|| count as f64 / self.samples as f64)
    }
}
