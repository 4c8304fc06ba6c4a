//! Noise identification from a recorded run: [`tune`] (with ground truth: odometry,
//! range and bearing noise from the truth, a process-noise inflation chosen for a
//! consistent NEES, a before/after score on a held-out part) and
//! [`estimate_from_innovations`] (without truth: covariance matching of `R`). Their
//! settings ([`TuneOptions`]), results ([`TuneReport`], [`Score`], [`OdometryNoise`],
//! [`LandmarkNoise`], [`InnovationEstimate`]), errors ([`TuneError`]) and the truth
//! heading check ([`heading_glitches`]).
//!
//! This module holds the entry point [`tune`], its options, errors and report; each
//! step of the method below has its own module, and everything public in them is
//! re-exported here.
//!
//! It does no IO: the caller loads the datasets (`Dataset::load` merges several files)
//! and prints [`TuneReport::table`] and [`TuneReport::estimator_toml`].
//!
//! # Method (with truth; sources in the project's noise-tuning notes, sections a, b, e)
//!
//! 1. **Split.** The first `1 - holdout_fraction` of the samples tune, the rest score.
//! 2. **Truth heading glitches** ([`glitches`]). Truth samples whose heading is out of
//!    line with the samples on both sides (over `glitch_threshold_rad`) are marked and
//!    left out of the odometry windows' end points, of the measurement residuals and of
//!    the scoring of heading and NEES; the report counts them.
//! 3. **Odometry noise** ([`odometry`]). The odometry is dead-reckoned over windows of
//!    `odometry_window_s` from the true pose and compared with the true pose at the
//!    window's end; `v_var` and `om_var` follow from the robust spread of the
//!    along-track and heading errors.
//! 4. **Range and bearing noise per landmark** ([`measurement`]). Bias and robust σ of
//!    the residuals `z - h(x_true)`; `R = σ²` before step 5.
//! 5. **Consistency** ([`inflation`]). `Q = α diag(v_var, γ om_var)`,
//!    `R = diag(β_r σ_r², β_b σ_b²)`: α by bisection for a mean NEES of 3 on the tuning
//!    part, `(γ, β_r, β_b)` and, with a scale state, the scale's `walk_std` the
//!    consistent setting with the smallest tuning-part RMSE (measured against the
//!    identified noise made consistent, so the baseline does not enter).
//! 6. **Score** ([`score`]). The baseline and the tuned noise are replayed on the
//!    held-out part and scored.
//!
//! The robust statistics the steps use are in [`robust`].
//!
//! # Without truth
//!
//! [`estimate_from_innovations`] ([`innovations`]) is covariance matching of `R` from
//! the filter's innovations, with `Q` fixed; its method and caveats are in that module.

use serde::Serialize;

use crate::config::{EstimatorConfig, PerLandmark};
use crate::dataset::Dataset;
use crate::replay::{ReplayError, ResolvedNoise};

pub mod inflation;
pub mod innovations;
pub mod measurement;
pub mod odometry;
pub mod robust;
pub mod score;

pub use crate::truth_glitches::{GLITCH_NEIGHBOURS, GLITCH_THRESHOLD_RAD, heading_glitches};
pub use inflation::{Candidate, Inflation, R_SCALES, RoundRunner, WALK_STDS, in_order};
pub use innovations::{InnovationEstimate, InnovationNoise, estimate_from_innovations};
pub use measurement::{LandmarkNoise, MIN_OBSERVATIONS, SIGMA_QUANTILE};
pub use odometry::OdometryNoise;
pub use robust::MAD_TO_SIGMA;
pub use score::Score;

use inflation::{choose_inflation, scaled};
use measurement::identify_landmarks;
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
    /// divergence monitor, odometry scale, and the model parts.
    pub filter: EstimatorConfig,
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
    /// start at the truth); every range; 1 s odometry windows, 0.2 rad glitch threshold,
    /// outliers beyond 3σ.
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
    /// The odometry noise identified.
    pub odometry: OdometryNoise,
    /// The measurement noise of each landmark, landmark 1 first.
    pub landmarks: Vec<LandmarkNoise>,
    /// The scales of step 5 (module doc) applied to the identified noise.
    pub inflation: Inflation,
    /// The tuning part scored with the tuned noise (NEES 3 when α was bracketed).
    pub tuning: Score,
    /// The tuned noise: `α v_var, α om_var` and the landmarks' `σ²`.
    pub tuned: ResolvedNoise,
    /// The baseline noise scored on the held-out part.
    pub before: Score,
    /// The tuned noise scored on the held-out part.
    pub after: Score,
}

/// Identifies the noise of `dataset` (module doc) and scores it on the held-out part.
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

    let odometry = identify_odometry(dataset, tune_part.clone(), &glitches, options)?;
    let landmarks = identify_landmarks(dataset, tune_part.clone(), &glitches, options)?;
    let measured = ResolvedNoise {
        v_var: odometry.v_var,
        om_var: odometry.om_var,
        r_var: landmarks.iter().map(|l| l.range_var_m2).collect(),
        b_var: landmarks.iter().map(|l| l.bearing_var_rad2).collect(),
    };
    let (inflation, tuning) = choose_inflation(dataset, tune_part, &measured, options, run_round)?;
    let tuned = scaled(&measured, inflation);
    let before = score_part(dataset, score_range.clone(), &options.baseline, options)?;
    let after = score_part(
        dataset,
        score_range.clone(),
        &tuned,
        &inflation.options(options),
    )?;
    Ok(TuneReport {
        tune_samples: tune_samples.min(n),
        total_samples: n,
        heading_glitches: glitches.iter().filter(|&&g| g).count(),
        heading_glitches_held_out: score_range.filter(|&k| glitches[k]).count(),
        odometry,
        landmarks,
        inflation,
        tuning,
        tuned,
        before,
        after,
    })
}

impl TuneReport {
    /// `base` with the tuned variances (`v_var`, `om_var`, `r_var`, `b_var` per landmark)
    /// and, when `base` estimates the odometry scale, the chosen scale walk.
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

    /// The before/after table of the held-out part, with what was identified.
    pub fn table(&self) -> String {
        use std::fmt::Write as _;
        let mut out = String::new();
        let held_out = self.total_samples - self.tune_samples;
        let _ = writeln!(
            out,
            "tuned on samples 1..{}, scored on {} (held out: {}); truth heading glitches: {} \
             ({} in the scored part, left out of heading and NEES)",
            self.tune_samples,
            if held_out > 0 {
                format!("{}..{}", self.tune_samples + 1, self.total_samples)
            } else {
                "the same samples".to_owned()
            },
            held_out,
            self.heading_glitches,
            self.heading_glitches_held_out,
        );
        let o = &self.odometry;
        let _ = writeln!(
            out,
            "odometry ({} windows of {:.3} s, {} left out): v_var {:.3e}, om_var {:.3e} \
             (per step {:.3e}, {:.3e}); bias {:+.4} m and {:+.4} rad per window; \
             outliers {:.1} %;\ninflation: Q x {:.3}, turn rate x {:.3} -> v_var {:.3e}, om_var {:.3e}; \
             R range x {:.3}, bearing x {:.3}; odometry scale walk {}; \
             tuning part NEES {:.2}, median NIS {:.3}",
            o.windows,
            o.window_s,
            o.windows_excluded,
            o.v_var,
            o.om_var,
            o.v_var_per_step,
            o.om_var_per_step,
            o.along_track_bias_m,
            o.heading_bias_rad,
            100.0 * o.outlier_fraction,
            self.inflation.process,
            self.inflation.turn_rate,
            self.tuned.v_var,
            self.tuned.om_var,
            self.inflation.range,
            self.inflation.bearing,
            self.inflation.scale_walk_std.map_or_else(
                || "- (no scale state)".to_owned(),
                |w| format!("{w}/sqrt(s)")
            ),
            self.tuning.nees_mean,
            self.tuning.nis_median_all.unwrap_or(f64::NAN)
        );
        let _ = writeln!(
            out,
            "landmark   obs  range bias  sigma_r (MAD)     out %  bearing bias  sigma_b (MAD)        out %"
        );
        for l in &self.landmarks {
            let _ = writeln!(
                out,
                "{:>8} {:>5}  {:>+9.3} m {:>7.3} ({:.3}) m {:>5.1}  {:>+9.4} rad {:>7.4} ({:.4}) rad {:>5.1}{}",
                l.landmark,
                l.observations,
                l.range_bias_m,
                l.range_var_m2.sqrt(),
                l.range_sigma_mad_m,
                100.0 * l.range_outlier_fraction,
                l.bearing_bias_rad,
                l.bearing_var_rad2.sqrt(),
                l.bearing_sigma_mad_rad,
                100.0 * l.bearing_outlier_fraction,
                if l.pooled { "  (pooled)" } else { "" }
            );
        }
        let _ = writeln!(
            out,
            "{:<8} {:>7} {:>7} {:>7} {:>7} {:>6} {:>6} {:>6} {:>6} {:>6} {:>6} {:>7}",
            "",
            "rmse_x",
            "rmse_y",
            "rmse_h",
            "NEES",
            "NIS",
            "NISall",
            "3s_x",
            "3s_y",
            "3s_h",
            "gated",
            "inflated"
        );
        for (name, s) in [("before", &self.before), ("after", &self.after)] {
            let opt = |v: Option<f64>| v.map_or_else(|| "-".to_owned(), |v| format!("{v:.2}"));
            let _ = writeln!(
                out,
                "{:<8} {:>7.3} {:>7.3} {:>7.3} {:>7.2} {:>6} {:>6} {:>6.3} {:>6.3} {:>6.3} {:>6} {:>7}",
                name,
                s.rmse_x_m,
                s.rmse_y_m,
                s.rmse_heading_rad,
                s.nees_mean,
                opt(s.nis_mean),
                opt(s.nis_mean_all),
                s.within_3sigma_x,
                s.within_3sigma_y,
                s.within_3sigma_heading,
                s.gated,
                s.inflated
            );
        }
        out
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
