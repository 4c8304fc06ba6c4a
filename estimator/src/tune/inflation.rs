//! Step 5 of [`crate::tune`](mod@crate::tune): the scales that make the identified filter consistent in
//! both NEES and NIS, [`Inflation`].
//!
//! # Step 5: consistency in NEES and NIS
//!
//! `Q = α Q_identified` (both odometry variances) and `R = β R_identified` (the white and
//! the correlated parts of range and bearing). Two equations, mean NEES = 3 and mean NIS
//! = its consistent value under the gate (2, or the truncated mean under a hard gate), for
//! the two unknowns: the joint cost of Chen et al., "Weak in the NEES?" (FUSION 2018),
//! `|log(NEES / 3)| + |log(NIS / 2)|`, driven to its minimum, 0 where both are met, within
//! the physical bounds of both scales: α and β in [1, [`MAX_PROCESS_INFLATION`]]. Below 1
//! the filter would claim less noise than the truth shows (the odometry's windows, the
//! measurements' residuals: physical quantities measured in steps 3 and 4); beyond 100 the
//! noise is not noise but a model error ([`super::bounds`]). For each β, α by bisection on
//! `log α` for NEES = 3 (NEES falls as Q grows); then β minimises the joint cost, first
//! over a grid of [`BETAS`] run as one round, then by golden-section search between the
//! grid neighbours of the best point. Where the cost stays above 0 the model misses
//! something both tests see, and the report says how far off each is (the study in
//! [`crate::tune`](mod@crate::tune)).
//!
//! With the odometry-scale state, its random walk with time is process noise too: before
//! the joint search its `walk_std` is taken from [`WALK_STDS`] (each made NEES-consistent
//! at β = 1) by the smallest tuning-part RMSE, the sum over x, y and heading of each
//! axis's RMSE relative to that of the section's own walk: a yardstick of the data, not
//! of the baseline. On MRCLAM the velocity command's scale drifts, the simulated robot's
//! does not.

use serde::Serialize;

use super::score::{Score, score_part};
use super::{TuneError, TuneOptions};
use crate::config::CorrelatedNoiseConfig;
use crate::dataset::Dataset;
use crate::replay::ResolvedNoise;

/// The largest Q and R inflation step 5 tries: [`super::bounds`]' bound on them.
pub const MAX_PROCESS_INFLATION: f64 = 100.0;

/// The R scales of the first round of the β search (1 to 100).
pub const BETAS: [f64; 7] = [1.0, 2.154, 4.642, 10.0, 21.54, 46.42, 100.0];

/// The odometry scale's random walks with time tried by step 5 \[1/√s\].
pub const WALK_STDS: [f64; 5] = [0.0, 0.003, 0.01, 0.03, 0.1];

/// The scales step 5 chose.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Inflation {
    /// α: `Q = α Q_identified`.
    pub process: f64,
    /// β: `R = β R_identified`, the white and the correlated parts.
    pub measurement: f64,
    /// The odometry scale's `walk_std` \[1/√s\] chosen from [`WALK_STDS`]; `None` when the
    /// filter has no scale state.
    pub scale_walk_std: Option<f64>,
    /// Chen et al.'s joint cost at the choice: 0 when both tests are met on the tuning part.
    pub joint_cost: f64,
}

/// The noise steps 3 and 4 identified, before step 5's scales.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Identified {
    /// The white noise.
    pub(crate) noise: ResolvedNoise,
    /// The correlated measurement errors (off when none was found).
    pub(crate) correlated: CorrelatedNoiseConfig,
}

impl Inflation {
    /// `options` with the filter of this inflation: the scale walk, and the correlated
    /// noise of `identified` scaled by β; and its noise.
    pub(crate) fn apply(
        &self,
        identified: &Identified,
        options: &TuneOptions,
    ) -> (TuneOptions, ResolvedNoise) {
        let mut options = options.clone();
        if let (true, Some(walk_std)) =
            (options.filter.odometry_scale.estimate, self.scale_walk_std)
        {
            options.filter.odometry_scale.walk_std = walk_std;
        }
        let root = self.measurement.sqrt();
        options.filter.correlated_noise = CorrelatedNoiseConfig {
            range_std_m: root * identified.correlated.range_std_m,
            common_bearing_std_rad: root * identified.correlated.common_bearing_std_rad,
            ..identified.correlated
        };
        let noise = &identified.noise;
        let scaled = ResolvedNoise {
            v_var: self.process * noise.v_var,
            om_var: self.process * noise.om_var,
            r_var: noise.r_var.iter().map(|v| self.measurement * v).collect(),
            b_var: noise.b_var.iter().map(|v| self.measurement * v).collect(),
        };
        (options, scaled)
    }
}

/// One candidate of step 5: its consistent inflation with its score, or why there is none.
pub type Candidate = Result<(Inflation, Score), TuneError>;

/// How step 5 runs a round of independent candidates: `run_round(count, job)` returns
/// `job(0)`, ..., `job(count - 1)` in that order, however it runs them (one after another:
/// [`in_order`]; the `bikeloop tune` command runs them on its cores). What is tuned does not
/// depend on it.
pub type RoundRunner<'a> =
    &'a (dyn Fn(usize, &(dyn Fn(usize) -> Candidate + Sync)) -> Vec<Candidate> + Sync);

/// The candidates of a round one after another, on this thread.
pub fn in_order(count: usize, job: &(dyn Fn(usize) -> Candidate + Sync)) -> Vec<Candidate> {
    (0..count).map(job).collect()
}

/// Step 5 of the module doc on the samples `part`.
pub(crate) fn choose_inflation(
    dataset: &Dataset,
    part: std::ops::Range<usize>,
    identified: &Identified,
    options: &TuneOptions,
    run_round: RoundRunner<'_>,
) -> Result<(Inflation, Score), TuneError> {
    const TARGET_NEES: f64 = 3.0;
    let score_at = |inflation: &Inflation| -> Result<Score, TuneError> {
        let (options, noise) = inflation.apply(identified, options);
        score_part(dataset, part.clone(), &noise, &options)
    };
    // The NEES-consistent α for the β and walk of `shape`.
    let consistent = |shape: Inflation| -> Candidate {
        let at = |log_alpha: f64| Inflation {
            process: log_alpha.exp().clamp(1.0, MAX_PROCESS_INFLATION),
            ..shape
        };
        // NEES falls as Q grows; α in [1, MAX_PROCESS_INFLATION].
        let log_alpha = bisect(0.0, MAX_PROCESS_INFLATION.ln(), |a| {
            Ok(score_at(&at(a))?.nees_mean - TARGET_NEES)
        })?;
        let inflation = at(log_alpha);
        let score = score_at(&inflation)?;
        Ok((
            Inflation {
                joint_cost: joint_cost(&score),
                ..inflation
            },
            score,
        ))
    };
    let round = |shapes: &[Inflation]| -> Result<Vec<(Inflation, Score)>, TuneError> {
        let job = |index: usize| match shapes.get(index) {
            Some(&shape) => consistent(shape),
            None => Err(TuneError::NoData {
                what: "consistent setting",
            }),
        };
        run_round(shapes.len(), &job).into_iter().collect()
    };
    let filter = &options.filter;
    let unit = Inflation {
        process: 1.0,
        measurement: 1.0,
        scale_walk_std: filter
            .odometry_scale
            .estimate
            .then_some(filter.odometry_scale.walk_std),
        joint_cost: f64::NAN,
    };
    // The scale walk, by accuracy among the NEES-consistent settings at β = 1.
    let walk = match filter.odometry_scale.model() {
        None => unit,
        Some(scale) => {
            // A walk of 0 with no other scale noise would freeze the state.
            let frozen = scale.initial_std == 0.0 && scale.speed_change_walk == 0.0;
            let mut ladder = vec![unit];
            ladder.extend(
                WALK_STDS
                    .into_iter()
                    .filter(|&w| (w > 0.0 || !frozen) && Some(w) != unit.scale_walk_std)
                    .map(|walk_std| Inflation {
                        scale_walk_std: Some(walk_std),
                        ..unit
                    }),
            );
            let found = round(&ladder)?;
            let reference = found[0].1;
            let cost = |s: &Score| {
                s.rmse_x_m / reference.rmse_x_m
                    + s.rmse_y_m / reference.rmse_y_m
                    + s.rmse_heading_rad / reference.rmse_heading_rad
            };
            let mut best = found[0];
            for candidate in &found[1..] {
                if cost(&candidate.1) < cost(&best.1) {
                    best = *candidate;
                }
            }
            best.0
        }
    };
    // β: a round over the grid, then golden-section search around its best point.
    let at_beta = |beta: f64| Inflation {
        measurement: beta,
        ..walk
    };
    let grid: Vec<Inflation> = BETAS.into_iter().map(at_beta).collect();
    let found = round(&grid)?;
    let best = (0..found.len())
        .min_by(|&a, &b| found[a].0.joint_cost.total_cmp(&found[b].0.joint_cost))
        .ok_or(TuneError::NoData {
            what: "consistent setting",
        })?;
    let (mut low, mut high) = (
        BETAS[best.saturating_sub(1)].ln(),
        BETAS[(best + 1).min(BETAS.len() - 1)].ln(),
    );
    let cost = |log_beta: f64| -> Candidate { consistent(at_beta(log_beta.exp())) };
    const GOLDEN: f64 = 0.618_033_988_749_895;
    let mut inner = (high - GOLDEN * (high - low), low + GOLDEN * (high - low));
    let mut values = (cost(inner.0)?, cost(inner.1)?);
    for _ in 0..10 {
        if values.0.0.joint_cost <= values.1.0.joint_cost {
            high = inner.1;
            inner = (high - GOLDEN * (high - low), inner.0);
            values = (cost(inner.0)?, values.0);
        } else {
            low = inner.0;
            inner = (inner.1, low + GOLDEN * (high - low));
            values = (values.1, cost(inner.1)?);
        }
    }
    let refined = if values.0.0.joint_cost <= values.1.0.joint_cost {
        values.0
    } else {
        values.1
    };
    Ok(if refined.0.joint_cost <= found[best].0.joint_cost {
        refined
    } else {
        found[best]
    })
}

/// The mean NIS of a consistent filter under the replay's gate (2 without truncation).
fn nis_target(score: &Score) -> f64 {
    score.nis_verdict.map_or(2.0, |v| v.expected_mean)
}

/// Chen et al.'s `|log(NEES / 3)| + |log(NIS / NIS_consistent)|`.
fn joint_cost(score: &Score) -> f64 {
    let nis = score.nis_mean.unwrap_or(f64::NAN);
    (score.nees_mean / 3.0).ln().abs() + (nis / nis_target(score)).ln().abs()
}

/// The root in `[low, high]` of a decreasing `excess` by 14 bisections (an end of the
/// interval when the sign does not change there): 4.6 / 2^14 ≈ 0.0003 in log α.
fn bisect(
    mut low: f64,
    mut high: f64,
    excess: impl Fn(f64) -> Result<f64, TuneError>,
) -> Result<f64, TuneError> {
    if excess(low)? <= 0.0 {
        return Ok(low);
    }
    if excess(high)? >= 0.0 {
        return Ok(high);
    }
    for _ in 0..14 {
        let middle = 0.5 * (low + high);
        if excess(middle)? > 0.0 {
            low = middle;
        } else {
            high = middle;
        }
    }
    Ok(0.5 * (low + high))
}
