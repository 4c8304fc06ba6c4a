//! Noise identification from a recorded run: [`tune`] (with ground truth: what the range
//! is, how the robot follows its odometry, the odometry and measurement noise and how long
//! the measurement errors persist, all from the truth; the scales that make the filter
//! consistent in both NEES and NIS; physical bounds; a before/after score on a held-out
//! part) and [`estimate_from_innovations`] (without truth: covariance matching of `R`).
//! Their settings ([`TuneOptions`]), results ([`TuneReport`], [`Score`], [`OdometryNoise`],
//! [`RangeFit`], [`LandmarkNoise`], [`Correlation`], [`RemainingErrors`], [`BoundCheck`],
//! [`InnovationEstimate`]) and errors ([`TuneError`]).
//!
//! This module holds the entry point [`tune`], its options, errors and report (its
//! table is in `table`); each step of the method below has its own module, and
//! everything public in them is re-exported here.
//!
//! It does no IO: the caller loads the datasets (`Dataset::load` merges several files)
//! and prints [`TuneReport::table`] and [`TuneReport::estimator_toml`].
//!
//! # Method (with truth; sources in the project's noise-tuning notes, sections a, b, e)
//!
//! 1. **Split.** The first `1 - holdout_fraction` of the samples tune, the rest score.
//! 2. **Truth heading glitches** ([`crate::truth_glitches`]), left out of the odometry
//!    windows' end points, the measurement residuals and the heading and NEES scores.
//! 3. **Odometry** ([`odometry`]): its delay, its turn-rate scale, then `v_var`, `om_var`
//!    from the robust spread of dead-reckoning windows.
//! 4. **Measurements** ([`measurement`], [`correlation`], [`remaining`]): what the range
//!    is (Euclidean or a camera's depth, with a calibration), the noise per landmark (or
//!    pooled, when the written scenario has one value for all), the share of it that
//!    persists and for how long, and the checks of what the filter does not model (the
//!    map, a time offset, the truth's heading axis).
//! 5. **Consistency** ([`inflation`]): `Q = α Q_identified`, `R = β R_identified`, α and
//!    β for NEES = 3 and NIS = 2 at once on the tuning part (Chen et al.'s joint cost),
//!    and the odometry scale's walk.
//! 6. **Bounds** ([`bounds`]): every tuned quantity against its physical bound; a value
//!    beyond one is reported as a model error.
//! 7. **Score** ([`score`]): the baseline and the tuned filter replayed on the held-out
//!    part as `bikeloop replay` replays a file of it, and scored from the replay's report.
//!
//! The robust statistics the steps use are in [`robust`].
//!
//! # The error that remains (MRCLAM robot 1)
//!
//! The previous tune (Q and R inflated, white noise, the Euclidean range) reached a mean
//! NEES of 4.3 on the held-out half only with a NIS of 1.0 against 2: R inflated 23
//! times, Q 24 times. Every setting of that model traded one test for the other (a grid
//! in issue 29: NEES 9.96 at NIS 0.84, 3.95 at 0.34, 20.0 at 1.75): the estimate agreed
//! with the measurements better than with the truth. What the data shows, tuning half,
//! and what each does to the held-out half:
//!
//! - **The range is the camera's depth** (step 4.1): against the true depth, calibrated
//!   as 1.013 × depth + 0.053 m, the range residuals' robust σ is 0.024 m, against 0.084 m
//!   as a Euclidean range; off-axis landmarks read short by `r (1 - cos b)`. Modelled
//!   ([`crate::model_config::RangeConfig`]): the RMSE falls from 0.088 / 0.089 m to about
//!   0.05 / 0.05 m. The coupling stays: NEES 3 still costs NIS 0.6.
//! - **The odometry is a command followed late** (step 3): 0.2 s late (the windows'
//!   heading spread falls by a fifth), and the robot turns 0.93 rad per commanded rad.
//!   Modelled ([`crate::model_config::OdometryModelConfig`]).
//! - **The camera's errors persist** (step 4.3): with the depth range, residuals 0.2-0.5 s
//!   apart are correlated 0.73 (range) and 0.85 (bearing), 0.5 and 0.6 at 2-5 s, about 0.1
//!   at 10-30 s; a Gauss-Markov error of about a 10 s time constant carries most of the
//!   variance. A filter that takes them as white averages them away: this is the error
//!   the measurements cannot see. Modelled as considered states of a Schmidt-Kalman update
//!   ([`crate::model_config::CorrelatedNoiseConfig`]), it decouples the tests: at NIS 2 the
//!   NEES is about 3.7 where the white model gives 8.
//! - **Not the map, the clock or the truth's reference** (step 4.4, reported): the
//!   positions the scans imply differ from the surveyed ones by a few centimetres (below
//!   the correlated error's σ), the scans are not measurably late (a time offset of a few
//!   hundredths of a second at most moves the residuals' spread by under 2 %), and the
//!   truth's heading lies about 0.016 rad off the direction of travel: the filter's mean
//!   heading error of about 0.02 rad is that, an offset no filter can see.
//!
//! The figures of the current tune are in the README ("Replay and noise settings"), from
//! `bikeloop tune ../shared/data/mrclam2_robot1.mat --holdout 0.5`.
//!
//! # Without truth
//!
//! [`estimate_from_innovations`] ([`innovations`]) is covariance matching of `R` from
//! the filter's innovations, with `Q` fixed; its method and caveats are in that module.

use geometry::Pose;
use serde::Serialize;

use crate::config::{CorrelatedNoiseConfig, EstimatorConfig, OdometryModelConfig, PerLandmark};
use crate::dataset::Dataset;
use crate::replay::{ReplayError, ResolvedNoise};

pub mod bounds;
pub mod correlation;
pub mod inflation;
pub mod innovations;
pub mod measurement;
pub mod odometry;
pub mod remaining;
pub mod robust;
pub mod score;
mod table;

pub use crate::truth_glitches::{GLITCH_NEIGHBOURS, GLITCH_THRESHOLD_RAD, heading_glitches};
pub use bounds::BoundCheck;
pub use correlation::Correlation;
pub use inflation::{
    BETAS, Candidate, Inflation, MAX_PROCESS_INFLATION, RoundRunner, WALK_STDS, in_order,
};
pub use innovations::{InnovationEstimate, InnovationNoise, estimate_from_innovations};
pub use measurement::{LandmarkNoise, MIN_OBSERVATIONS, RangeFit, SIGMA_QUANTILE};
pub use odometry::OdometryNoise;
pub use remaining::RemainingErrors;
pub use robust::MAD_TO_SIGMA;
pub use score::Score;

use inflation::{Identified, choose_inflation};
use measurement::{identify_landmarks, identify_range, residuals};
use odometry::identify_odometry;
use score::score_part;

/// Settings of [`tune`].
#[derive(Debug, Clone, PartialEq)]
pub struct TuneOptions {
    /// Fraction of the samples, at the end, held out for scoring, in \[0, 1); 0 scores on
    /// the tuning part itself.
    pub holdout_fraction: f64,
    /// The noise to compare with ("before"), e.g. the scenario's or the dataset's.
    pub baseline: ResolvedNoise,
    /// The filter of every replay, the `[estimator]` section the tuned noise is written
    /// into (its noise keys are replaced by the noise replayed): P0, gate, lidar offset,
    /// divergence monitor, odometry scale. "Before" is replayed with it as it is, "after"
    /// with the model parts the tune identifies (range, odometry, correlated noise).
    pub filter: EstimatorConfig,
    /// One range and one bearing noise for every landmark (the written scenario's world
    /// has other landmarks than the dataset, so its lists cannot be per landmark).
    pub pool_landmarks: bool,
    /// Ignore observations farther than this \[m\], in the identification and every
    /// replay (`--max-range`, as `bikeloop replay` has it).
    pub max_range_m: Option<f64>,
    /// Length of the odometry identification windows \[s\].
    pub odometry_window_s: f64,
    /// Heading glitch threshold \[rad\] (module doc, step 2).
    pub glitch_threshold_rad: f64,
    /// Outliers are residuals beyond this many robust σ.
    pub outlier_sigmas: f64,
}

impl TuneOptions {
    /// [`TuneOptions::new`] with the filter of `config`, so that the score is that of
    /// the filter the tuned section configures (and `bikeloop replay` replays).
    pub fn from_config(baseline: ResolvedNoise, config: &EstimatorConfig) -> Self {
        Self {
            filter: config.clone(),
            ..Self::new(baseline)
        }
    }

    /// The defaults around `baseline`: holdout 0.5; the default `[estimator]` section
    /// without its odometry-scale state and with P0 = diag(1e-4, 1e-4, 1e-4) (the replays
    /// start at the truth); per landmark; every range; 1 s odometry windows, 0.2 rad glitch
    /// threshold, outliers beyond 3σ.
    pub fn new(baseline: ResolvedNoise) -> Self {
        let mut filter = EstimatorConfig {
            initial_covariance: [1e-4; 3],
            ..EstimatorConfig::default()
        };
        filter.odometry_scale.estimate = false;
        Self {
            holdout_fraction: 0.5,
            baseline,
            filter,
            pool_landmarks: false,
            max_range_m: None,
            odometry_window_s: 1.0,
            glitch_threshold_rad: GLITCH_THRESHOLD_RAD,
            outlier_sigmas: 3.0,
        }
    }
}

/// Why [`tune`] could not run.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TuneError {
    /// The dataset has no valid ground truth.
    #[error(
        "the dataset has no valid ground truth (x_true, y_true, th_true): tuning needs it; \
         without truth use the innovation-based estimate (covariance matching)"
    )]
    NoTruth,
    /// An option is out of range.
    #[error("tune option {name} must be {requirement} (got {got})")]
    Option {
        /// The option.
        name: &'static str,
        /// What is allowed.
        requirement: &'static str,
        /// The value given.
        got: String,
    },
    /// A part of the split is too short to tune or score.
    #[error(
        "the {part} part has {samples} samples with valid truth; at least {needed} are needed \
         (use a smaller or larger --holdout, or a longer dataset)"
    )]
    TooShort {
        /// "tuning" or "held-out".
        part: &'static str,
        /// Valid samples it has.
        samples: usize,
        /// Samples needed.
        needed: usize,
    },
    /// There was nothing to identify a noise from.
    #[error("no {what} in the tuning part to identify the noise from")]
    NoData {
        /// What was missing.
        what: &'static str,
    },
    /// A replay failed.
    #[error(transparent)]
    Replay(#[from] ReplayError),
}

/// Everything [`tune`] found.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TuneReport {
    /// Samples `[0, tune_samples)` tuned, `[tune_samples, n)` scored (all when not held out).
    pub tune_samples: usize,
    /// Samples in the dataset.
    pub total_samples: usize,
    /// Truth heading glitches found in the whole dataset (module doc, step 2).
    pub heading_glitches: usize,
    /// Of those, in the held-out part (left out of its heading and NEES scores).
    pub heading_glitches_held_out: usize,
    /// The odometry identified (step 3).
    pub odometry: OdometryNoise,
    /// What the range is (step 4.1).
    pub range: RangeFit,
    /// The measurement noise of each landmark, landmark 1 first (step 4.2).
    pub landmarks: Vec<LandmarkNoise>,
    /// How long the measurement errors persist (step 4.3).
    pub correlation: Correlation,
    /// The checks of what the filter does not model (step 4.4).
    pub remaining: RemainingErrors,
    /// The scales of step 5 applied to the identified noise.
    pub inflation: Inflation,
    /// The tuning part scored with the tuned filter (NEES 3 and NIS 2 when reached).
    pub tuning: Score,
    /// The tuned white noise: `α v_var, α om_var` and the landmarks' `β (1 - f) σ²`.
    pub tuned: ResolvedNoise,
    /// The tuned correlated measurement errors: `β f σ²` as standard deviations, and `τ`.
    pub correlated: CorrelatedNoiseConfig,
    /// Every tuned quantity against its physical bound (step 6).
    pub bounds: Vec<BoundCheck>,
    /// The baseline noise scored on the held-out part.
    pub before: Score,
    /// The tuned filter scored on the held-out part.
    pub after: Score,
}

/// The true pose at sample `k` when it is valid and no heading glitch.
pub(crate) fn glitch_free(dataset: &Dataset, glitches: &[bool], k: usize) -> Option<Pose> {
    dataset.truth(k).filter(|_| !glitches[k])
}

/// Identifies the filter of `dataset` (module doc) and scores it on the held-out part.
pub fn tune(dataset: &Dataset, options: &TuneOptions) -> Result<TuneReport, TuneError> {
    tune_with(dataset, options, &in_order)
}

/// [`tune`], with the candidates of each round of step 5 run by `run_round` (e.g. on
/// several threads; the report is the same).
pub fn tune_with(
    dataset: &Dataset,
    options: &TuneOptions,
    run_round: RoundRunner<'_>,
) -> Result<TuneReport, TuneError> {
    check_options(options)?;
    if !dataset.has_valid_truth() {
        return Err(TuneError::NoTruth);
    }
    let n = dataset.n_samples();
    let glitches = heading_glitches(dataset, options.glitch_threshold_rad);
    let tune_samples = if options.holdout_fraction > 0.0 {
        ((n as f64) * (1.0 - options.holdout_fraction)).round() as usize
    } else {
        n
    };
    let (tune_part, score_range) = if tune_samples < n {
        (0..tune_samples, tune_samples..n)
    } else {
        (0..n, 0..n)
    };
    for (part, range) in [("tuning", &tune_part), ("held-out", &score_range)] {
        let samples = range
            .clone()
            .filter(|&k| dataset.truth(k).is_some())
            .count();
        let needed = 100;
        if samples < needed {
            return Err(TuneError::TooShort {
                part,
                samples,
                needed,
            });
        }
    }

    // Steps 3 and 4: the model and its noise.
    let odometry = identify_odometry(dataset, tune_part.clone(), &glitches, options)?;
    let range = identify_range(dataset, tune_part.clone(), &glitches, options)?;
    let found = residuals(
        dataset,
        tune_part.clone(),
        &glitches,
        options,
        range.model(),
    );
    let landmarks = identify_landmarks(dataset, &found, options, options.pool_landmarks)?;
    let correlation = correlation::correlation(&found, dataset.t_s());
    let remaining = remaining::remaining_errors(
        dataset,
        tune_part.clone(),
        &glitches,
        options,
        range.model(),
        &found,
    );
    let identified = identified(&odometry, &landmarks, &correlation);
    let mut model = options.clone();
    model.filter.range = crate::config::RangeConfig {
        kind: range.kind,
        scale: range.scale,
        offset_m: range.offset_m,
    };
    model.filter.odometry = OdometryModelConfig {
        delay_s: odometry.delay_s,
        turn_rate_scale: odometry.turn_rate_scale,
    };

    // Step 5: consistency; step 6: the bounds; step 7: the score.
    let (inflation, tuning) =
        choose_inflation(dataset, tune_part.clone(), &identified, &model, run_round)?;
    let (after_options, tuned) = inflation.apply(&identified, &model);
    let bounds = bounds::check(
        &bounds::Tuned {
            tuning_nees: tuning.nees_mean,
            ..tuned_quantities(&tuned, &after_options, &inflation, &odometry, &range)
        },
        &data_scales(dataset, tune_part, &odometry),
    );
    let before = score_part(dataset, score_range.clone(), &options.baseline, options)?;
    let after = score_part(dataset, score_range.clone(), &tuned, &after_options)?;
    Ok(TuneReport {
        tune_samples: tune_samples.min(n),
        total_samples: n,
        heading_glitches: glitches.iter().filter(|&&g| g).count(),
        heading_glitches_held_out: score_range.filter(|&k| glitches[k]).count(),
        odometry,
        range,
        landmarks,
        correlation,
        remaining,
        inflation,
        tuning,
        tuned,
        correlated: after_options.filter.correlated_noise,
        bounds,
        before,
        after,
    })
}

/// The noise of steps 3 and 4 split into its white part per landmark and its correlated
/// part (the share `f` of the observation-weighted mean variance, step 4.3).
fn identified(
    odometry: &OdometryNoise,
    landmarks: &[LandmarkNoise],
    correlation: &Correlation,
) -> Identified {
    let weighted = |pick: fn(&LandmarkNoise) -> f64| {
        let total: f64 = landmarks.iter().map(|l| l.observations as f64).sum();
        if total > 0.0 {
            landmarks
                .iter()
                .map(|l| l.observations as f64 * pick(l))
                .sum::<f64>()
                / total
        } else {
            landmarks.iter().map(pick).sum::<f64>() / landmarks.len().max(1) as f64
        }
    };
    let (f_r, f_b) = (correlation.range_share, correlation.bearing_share);
    Identified {
        noise: ResolvedNoise {
            v_var: odometry.v_var,
            om_var: odometry.om_var,
            r_var: landmarks
                .iter()
                .map(|l| (1.0 - f_r) * l.range_var_m2)
                .collect(),
            b_var: landmarks
                .iter()
                .map(|l| (1.0 - f_b) * l.bearing_var_rad2)
                .collect(),
        },
        correlated: CorrelatedNoiseConfig {
            range_std_m: (f_r * weighted(|l| l.range_var_m2)).sqrt(),
            common_bearing_std_rad: (f_b * weighted(|l| l.bearing_var_rad2)).sqrt(),
            time_constant_s: correlation.time_constant_s,
        },
    }
}

/// The quantities step 6 checks, of the tuned filter.
fn tuned_quantities(
    tuned: &ResolvedNoise,
    options: &TuneOptions,
    inflation: &Inflation,
    odometry: &OdometryNoise,
    range: &RangeFit,
) -> bounds::Tuned {
    let correlated = &options.filter.correlated_noise;
    let largest = |values: &[f64]| values.iter().copied().fold(0.0, f64::max);
    bounds::Tuned {
        v_var: tuned.v_var,
        om_var: tuned.om_var,
        range_sigma_m: (largest(&tuned.r_var) + correlated.range_std_m.powi(2)).sqrt(),
        bearing_sigma_rad: (largest(&tuned.b_var) + correlated.common_bearing_std_rad.powi(2))
            .sqrt(),
        process_inflation: inflation.process,
        measurement_inflation: inflation.measurement,
        range_scale: range.scale,
        range_offset_m: range.offset_m,
        delay_s: odometry.delay_s,
        turn_rate_scale: odometry.turn_rate_scale,
        time_constant_s: correlated.is_on().then_some(correlated.time_constant_s),
        tuning_nees: f64::NAN,
    }
}

/// What the bounds of step 6 depend on, from the tuning part.
fn data_scales(
    dataset: &Dataset,
    part: std::ops::Range<usize>,
    odometry: &OdometryNoise,
) -> bounds::DataScales {
    let largest = |values: &[f64]| values.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
    let mut ranges = Vec::new();
    let (mut low, mut high) = (f64::INFINITY, f64::NEG_INFINITY);
    for k in part.clone() {
        for (_, range_m, bearing_rad) in dataset.observations(k) {
            ranges.push(range_m);
            low = low.min(bearing_rad);
            high = high.max(bearing_rad);
        }
    }
    let t = dataset.t_s();
    bounds::DataScales {
        dt_s: odometry.dt_s,
        max_speed_mps: largest(&dataset.v_mps()[part.clone()]),
        max_turn_radps: largest(&dataset.omega_radps()[part.clone()]),
        median_range_m: robust::median(&mut ranges),
        bearing_spread_rad: (high - low).max(0.0),
        duration_s: t[part.end - 1] - t[part.start],
    }
}

impl TuneReport {
    /// `base` with the tuned filter: the noise (`v_var`, `om_var`, `r_var`, `b_var` per
    /// landmark), the range model, the odometry model, the correlated noise and, when
    /// `base` estimates the odometry scale, the chosen scale walk.
    pub fn estimator_config(&self, base: &EstimatorConfig) -> EstimatorConfig {
        let mut odometry_scale = base.odometry_scale;
        if let (true, Some(walk_std)) = (odometry_scale.estimate, self.inflation.scale_walk_std) {
            odometry_scale.walk_std = walk_std;
        }
        EstimatorConfig {
            v_var: self.tuned.v_var,
            om_var: self.tuned.om_var,
            r_var: PerLandmark::Each(self.tuned.r_var.clone()),
            b_var: PerLandmark::Each(self.tuned.b_var.clone()),
            odometry_scale,
            range: crate::config::RangeConfig {
                kind: self.range.kind,
                scale: self.range.scale,
                offset_m: self.range.offset_m,
            },
            odometry: OdometryModelConfig {
                delay_s: self.odometry.delay_s,
                turn_rate_scale: self.odometry.turn_rate_scale,
            },
            correlated_noise: self.correlated,
            ..base.clone()
        }
    }

    /// The `[estimator]` section of [`TuneReport::estimator_config`] as TOML, to paste
    /// into a scenario.
    pub fn estimator_toml(&self, base: &EstimatorConfig) -> Result<String, toml::ser::Error> {
        #[derive(Serialize)]
        struct Section {
            estimator: EstimatorConfig,
        }
        toml::to_string(&Section {
            estimator: self.estimator_config(base),
        })
    }

    /// Each tuned value beyond its physical bound, as a model error (step 6).
    pub fn model_errors(&self) -> Vec<String> {
        self.bounds
            .iter()
            .filter_map(BoundCheck::model_error)
            .collect()
    }
}

fn check_options(options: &TuneOptions) -> Result<(), TuneError> {
    let bad = |name, requirement, got: f64| {
        Err(TuneError::Option {
            name,
            requirement,
            got: got.to_string(),
        })
    };
    let o = options;
    if !(o.holdout_fraction >= 0.0 && o.holdout_fraction < 1.0) {
        return bad("holdout", "a fraction in [0, 1)", o.holdout_fraction);
    }
    if !(o.odometry_window_s.is_finite() && o.odometry_window_s > 0.0) {
        return bad("odometry_window_s", "a duration > 0", o.odometry_window_s);
    }
    if !(o.glitch_threshold_rad.is_finite() && o.glitch_threshold_rad > 0.0) {
        return bad(
            "glitch_threshold_rad",
            "an angle > 0",
            o.glitch_threshold_rad,
        );
    }
    if !(o.outlier_sigmas.is_finite() && o.outlier_sigmas > 0.0) {
        return bad("outlier_sigmas", "a number > 0", o.outlier_sigmas);
    }
    Ok(())
}
