//! Step 6 of [`crate::tune`](mod@crate::tune): a replay of a part of the dataset scored against the
//! truth, [`Score`]; the held-out scoring of the baseline and the tuned noise, and the
//! tuning-part scoring the inflation search of step 5 ranks settings by.
//!
//! # Step 6: score
//!
//! The baseline and the tuned noise are replayed on the held-out part exactly as
//! `bikeloop replay` replays a file of those samples with the written scenario
//! ([`crate::replay()`]: started at its first valid true pose that is no heading glitch,
//! with the section's P0, gate, divergence monitor and model), and scored from the
//! replay's own report: RMSE per axis, NEES, NIS (accepted, all, and the verdict under
//! the gate), fractions within 3σ, gated and inflated counts, re-initialisations.

use serde::Serialize;

use super::robust::median;
use super::{TuneError, TuneOptions};
use crate::consistency::NisVerdict;
use crate::dataset::Dataset;
use crate::replay::{ReplayConfig, ReplayReport, ResolvedNoise, replay};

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
    /// Times the filter re-initialised itself after a divergence.
    pub reinitialisations: u64,
}

/// Replays `noise` on the samples `range` as `bikeloop replay` replays a file of them
/// (started at their first valid true pose that is no heading glitch, with the filter of
/// `options`), and scores it (step 6 of the module doc).
pub(crate) fn score_part(
    dataset: &Dataset,
    range: std::ops::Range<usize>,
    noise: &ResolvedNoise,
    options: &TuneOptions,
) -> Result<Score, TuneError> {
    let part = dataset.samples(range).ok_or(TuneError::NoTruth)?;
    let config = ReplayConfig {
        max_range_m: options.max_range_m,
        ..ReplayConfig::new(&options.filter, noise)
    };
    let report = replay(&part, &config)?;
    score(&report).ok_or(TuneError::NoTruth)
}

/// A replay's figures as a [`Score`]; `None` without truth.
pub fn score(report: &ReplayReport) -> Option<Score> {
    let w = report.within_3sigma;
    Some(Score {
        samples: report.truth_samples as usize,
        heading_samples_excluded: report.heading_glitches as usize,
        rmse_x_m: report.rmse_x_m?,
        rmse_y_m: report.rmse_y_m?,
        rmse_heading_rad: report.rmse_heading_rad.unwrap_or(f64::NAN),
        nees_mean: report.nees_mean.unwrap_or(f64::NAN),
        within_3sigma_x: w.x?,
        within_3sigma_y: w.y?,
        within_3sigma_heading: w.heading.unwrap_or(f64::NAN),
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
        reinitialisations: report.reinitialisations,
    })
}
