//! Step 6 of [`crate::tune`]: a replay of a part of the dataset scored against the
//! truth, [`Score`]; the held-out scoring of the baseline and the tuned noise, and the
//! tuning-part scoring the inflation search of step 5 ranks settings by.
//!
//! # Step 6: score
//!
//! The baseline and the tuned noise are replayed on the held-out part, started at its
//! first valid non-glitch true pose with `initial_covariance`, and scored: RMSE per
//! axis, NEES, NIS (accepted, all, and the verdict under the gate), fractions within
//! 3σ, gated and inflated counts.

use geometry::wrap_angle;
use nalgebra::Vector3;
use serde::Serialize;

use super::robust::median;
use super::{TuneError, TuneOptions};
use crate::consistency::NisVerdict;
use crate::dataset::Dataset;
use crate::ekf::nees;
use crate::replay::{ReplayConfig, ReplayReport, ResolvedNoise, replay_with_scale};

/// One replay scored against the truth (heading glitches left out of heading and NEES).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Score {
    /// Samples scored for x and y.
    pub samples: usize,
    /// Of those, left out of the heading and NEES scores as truth heading glitches.
    pub heading_samples_excluded: usize,
    /// RMSE of x \[m\].
    pub rmse_x_m: f64,
    /// RMSE of y \[m\].
    pub rmse_y_m: f64,
    /// RMSE of the wrapped heading \[rad\].
    pub rmse_heading_rad: f64,
    /// Mean NEES (3 dof; 3 if consistent).
    pub nees_mean: f64,
    /// Fraction of x errors within 3σ.
    pub within_3sigma_x: f64,
    /// Fraction of y errors within 3σ.
    pub within_3sigma_y: f64,
    /// Fraction of heading errors within 3σ.
    pub within_3sigma_heading: f64,
    /// Mean NIS of the accepted observations.
    pub nis_mean: Option<f64>,
    /// Mean NIS of every usable observation (gated included; 2 if consistent).
    pub nis_mean_all: Option<f64>,
    /// Median NIS of every usable observation (2 ln 2 = 1.386 if consistent; robust to
    /// the outliers that dominate the mean).
    pub nis_median_all: Option<f64>,
    /// The NIS verdict under the gate.
    pub nis_verdict: Option<NisVerdict>,
    /// Observations accepted.
    pub updates: u64,
    /// Observations rejected by the gate.
    pub gated: u64,
    /// Accepted observations the soft gate inflated.
    pub inflated: u64,
}

/// Replays `noise` on the samples `range`, started at its first valid non-glitch true
/// pose, and scores it (step 6 of the module doc).
pub(crate) fn score_part(
    dataset: &Dataset,
    range: std::ops::Range<usize>,
    glitches: &[bool],
    noise: &ResolvedNoise,
    options: &TuneOptions,
) -> Result<Score, TuneError> {
    let first = range
        .clone()
        .find(|&k| dataset.truth(k).is_some() && !glitches[k])
        .ok_or(TuneError::NoTruth)?;
    let part = dataset
        .samples(first..range.end)
        .ok_or(TuneError::NoTruth)?;
    let config = ReplayConfig {
        initial_pose: dataset.truth(first),
        initial_covariance: options.initial_covariance,
        noise: noise.clone(),
        gate: options.gate,
        lidar_offset_m: options.lidar_offset_m,
        max_range_m: None,
    };
    let report = replay_with_scale(&part, &config, options.odometry_scale)?;
    Ok(score(&part, &report, &glitches[first..range.end]))
}

/// Scores a replay's trajectory against the truth, glitch samples out of heading and NEES.
fn score(dataset: &Dataset, report: &ReplayReport, glitches: &[bool]) -> Score {
    let offset = dataset.n_samples() - report.trajectory.len();
    let mut sums = ScoreSums::default();
    for (i, estimate) in report.trajectory.iter().enumerate() {
        let k = offset + i;
        let Some(truth) = dataset.truth(k) else {
            continue;
        };
        let error = Vector3::new(
            estimate.x - truth.x,
            estimate.y - truth.y,
            wrap_angle(estimate.heading - truth.heading),
        );
        sums.samples += 1;
        sums.sq_x += error[0] * error[0];
        sums.sq_y += error[1] * error[1];
        sums.within_x += usize::from(error[0].abs() <= 3.0 * estimate.var_x.sqrt());
        sums.within_y += usize::from(error[1].abs() <= 3.0 * estimate.var_y.sqrt());
        if glitches[k] {
            sums.glitches += 1;
            continue;
        }
        sums.sq_heading += error[2] * error[2];
        sums.within_heading += usize::from(error[2].abs() <= 3.0 * estimate.var_heading.sqrt());
        if let Some(nees) = nees(estimate.pose(), &estimate.covariance(), truth) {
            sums.nees += nees;
            sums.nees_count += 1;
        }
    }
    let per = |sum: f64, count: usize| {
        if count > 0 {
            sum / count as f64
        } else {
            f64::NAN
        }
    };
    let heading_samples = sums.samples - sums.glitches;
    Score {
        samples: sums.samples,
        heading_samples_excluded: sums.glitches,
        rmse_x_m: per(sums.sq_x, sums.samples).sqrt(),
        rmse_y_m: per(sums.sq_y, sums.samples).sqrt(),
        rmse_heading_rad: per(sums.sq_heading, heading_samples).sqrt(),
        nees_mean: per(sums.nees, sums.nees_count),
        within_3sigma_x: per(sums.within_x as f64, sums.samples),
        within_3sigma_y: per(sums.within_y as f64, sums.samples),
        within_3sigma_heading: per(sums.within_heading as f64, heading_samples),
        nis_mean: report.nis_mean,
        nis_mean_all: report.nis_mean_all,
        nis_median_all: (!report.observations.is_empty()).then(|| {
            median(
                &mut report
                    .observations
                    .iter()
                    .map(|o| o.nis)
                    .collect::<Vec<_>>(),
            )
        }),
        nis_verdict: report.nis_verdict,
        updates: report.updates,
        gated: report.gated,
        inflated: report.inflated,
    }
}

#[derive(Debug, Default)]
struct ScoreSums {
    samples: usize,
    glitches: usize,
    sq_x: f64,
    sq_y: f64,
    sq_heading: f64,
    within_x: usize,
    within_y: usize,
    within_heading: usize,
    nees: f64,
    nees_count: usize,
}
