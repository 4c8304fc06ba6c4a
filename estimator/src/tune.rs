//! Noise identification from a recorded run: [`tune`] (with ground truth: odometry,
//! range and bearing noise from the truth, a process-noise inflation chosen for a
//! consistent NEES, a before/after score on a held-out part) and
//! [`estimate_from_innovations`] (without truth: covariance matching of `R`). Their
//! settings ([`TuneOptions`]), results ([`TuneReport`], [`Score`], [`OdometryNoise`],
//! [`LandmarkNoise`], [`InnovationEstimate`]), errors ([`TuneError`]) and the truth
//! heading check ([`heading_glitches`]).
//!
//! It does no IO: the caller loads the datasets (`Dataset::load` merges several files)
//! and prints [`TuneReport::table`] and [`TuneReport::estimator_toml`].
//!
//! # Method (with truth; sources in the project's noise-tuning notes, sections a, b, e)
//!
//! 1. **Split.** The first `1 - holdout_fraction` of the samples tune, the rest score.
//! 2. **Truth heading glitches.** The MRCLAM Vicon heading has isolated samples that are
//!    off by up to π (27 in robot 1, most next to the ±π wrap). A sample is a glitch when
//!    the median over `i = 1..=`[`GLITCH_NEIGHBOURS`] of its offset from the midpoint of
//!    the headings `i` samples before and after it (wrapped) exceeds
//!    `glitch_threshold_rad` (0.2 rad). A turn at a steady rate has its midpoint on the
//!    sample, so only a heading out of line with both sides counts, whatever the turn
//!    rate and the sample rate; the median ignores a neighbouring glitch. Glitch samples are left out of the odometry windows' end points, of the
//!    measurement residuals and of the scoring of heading and NEES (x and y are still
//!    scored there); the report counts them. The filter never sees the truth, so nothing
//!    else changes.
//! 3. **Odometry noise** (model error: MRCLAM's odometry is the velocity *command*).
//!    Over non-overlapping windows of `odometry_window_s`, the odometry is dead-reckoned
//!    from the true pose at the window's start and compared with the true pose at its
//!    end (Thrun, Burgard & Fox 2005, sec. 5.4: the motion error relative to the start
//!    pose): along-track error `e_s` \[m\], the difference of the distances covered
//!    (chords, so that a heading error does not leak into it at first order), and heading
//!    error `e_θ` \[rad\].
//!    The EKF adds `Δt² v_var` of along-track variance per step, `T Δt v_var` over a window
//!    of length `T`, so `v_var = σ_s² / (T Δt)` and `om_var = σ_θ² / (T Δt)`, with σ the
//!    robust scale `1.4826 MAD` (Rousseeuw & Croux 1993; 50 % breakdown) about the median
//!    (the bias, reported). A window of about a second averages out the differencing
//!    noise of the Vicon (per 50 Hz step it is as large as the motion) and captures the
//!    short-term correlation of the command error; the per-step figures are reported too.
//! 4. **Range and bearing noise per landmark.** Residual `z - h(x_true)` (bearing
//!    wrapped) of every observation at a valid, non-glitch truth sample: bias = median,
//!    σ = the 90 % quantile of `|residual - bias|` over Φ⁻¹(0.95) = 1.645 (σ for Gaussian
//!    noise; unmoved by up to 10 % of gross outliers, such as MRCLAM's 1-4 % of ranges off
//!    by more than 0.5 m; unlike 1.4826 MAD, also reported, it follows the shoulders of
//!    a core heavier-tailed than a Gaussian: MRCLAM's bearing residuals have their 75 %
//!    quantile at 2.05 MAD-σ, a Gaussian at 1.15), outlier fraction = share beyond
//!    `outlier_sigmas` σ (0.27 % for Gaussian noise at 3σ). `R = σ²` before step 5:
//!    outliers do not inflate it (they are the gate's business) and neither do biases
//!    (the filter has no bias state, so a bias is reported, not absorbed: see its size
//!    against σ; subtracting the tuning half's biases did not help the held-out half of
//!    MRCLAM, they drift). A landmark with fewer than [`MIN_OBSERVATIONS`] observations
//!    gets the pooled value of all landmarks.
//! 5. **Consistency.** `Q = α diag(v_var, γ om_var)`, `R = diag(β_r σ_r², β_b σ_b²)`. For
//!    any `(γ, β_r, β_b)`, α is chosen by bisection on `log α` so that the mean NEES (3 dof)
//!    of a replay of the tuning part, glitch samples left out, is 3: the NEES cost of Chen
//!    et al., "Weak in the NEES?" (FUSION 2018), `|log(mean NEES / n)|`, driven to 0. That
//!    is one equation for four scales (notes, section b), so among the consistent settings
//!    the one with the smallest tuning-part RMSE (the sum over x, y and heading of the
//!    RMSE relative to the baseline's) is taken: a 5 × 5 grid of `(β_r, β_b)` in factors
//!    of 4 around 1, then a coordinate search over `(γ, β_r, β_b)` in steps of 4, 2 and √2.
//!    The scales absorb what the white-noise model misses. On MRCLAM that is a lot: the
//!    residuals of consecutive observations of a landmark are correlated (lag-1
//!    correlation about 0.95 for range and 0.8 for bearing), so a filter that treats them
//!    as independent needs `R` far above their per-sample spread (β_r about 20), and the
//!    command error is correlated over seconds (α about 25).
//! 6. **Score.** The baseline and the tuned noise are replayed on the held-out part,
//!    started at its first valid non-glitch true pose with `initial_covariance`, and
//!    scored: RMSE per axis, NEES, NIS (accepted, all, and the verdict under the gate),
//!    fractions within 3σ, gated and inflated counts.
//!
//! # Without truth
//!
//! [`estimate_from_innovations`] is covariance matching (Myers & Tapley, IEEE TAC 21(4),
//! 1976; innovation form of Mohamed & Schwarz, J. Geodesy 73, 1999): with `Q` fixed, per
//! landmark `R = cov(ν) - mean(H P⁻ Hᵀ)` over the run, `cov(ν)` taken robustly (1.4826 MAD
//! per channel, so outliers do not inflate it), repeated a few times with the new `R`.
//! Caveats: it is only as good as `Q` and the filter's `P⁻` (an overconfident `P⁻`
//! overstates `R`, an underconfident one understates it, and the subtraction can go
//! negative, then `R` is clamped to a floor and flagged); it cannot separate `Q` from
//! `R` (a mean-NIS equation with both free has a curve of solutions, notes section b);
//! linearisation error and biases end up in `R`; and it runs without a gate, since a
//! gate would truncate the innovations it matches.

use geometry::{Pose, wrap_angle};
use nalgebra::{Matrix2, Matrix3, Vector2, Vector3};
use serde::Serialize;

use crate::config::{EstimatorConfig, PerLandmark};
use crate::consistency::NisVerdict;
use crate::dataset::Dataset;
use crate::ekf::{
    Ekf, EkfParams, Gate, Landmark, LandmarkObservation, Odometry, ScaleModel, jacobian_h,
    measurement_model, motion_model,
};
use crate::replay::{ReplayConfig, ReplayError, ReplayReport, ResolvedNoise, replay_with_scale};

/// Neighbours on each side a sample's truth heading is compared with.
pub const GLITCH_NEIGHBOURS: usize = 5;

/// Fewer observations of a landmark than this, and it gets the pooled noise.
pub const MIN_OBSERVATIONS: usize = 20;

/// `1 / Φ⁻¹(0.75)`: the MAD of a Gaussian times this is its standard deviation.
pub const MAD_TO_SIGMA: f64 = 1.482_602_218_505_602;

/// The quantile of `|residual - bias|` the measurement σ is read from (module doc, step 4).
pub const SIGMA_QUANTILE: f64 = 0.9;

/// `Φ⁻¹(0.95)`: the 90 % quantile of `|x|` for a standard Gaussian.
const SIGMA_QUANTILE_Z: f64 = 1.644_853_626_951_472;

/// Settings of [`tune`].
#[derive(Debug, Clone, PartialEq)]
pub struct TuneOptions {
    /// Fraction of the samples, at the end, held out for scoring, in \[0, 1); 0 scores on
    /// the tuning part itself.
    pub holdout_fraction: f64,
    /// The noise to compare with ("before"), e.g. the scenario's or the dataset's.
    pub baseline: ResolvedNoise,
    /// P0 of the scoring and tuning replays (they start at a true pose).
    pub initial_covariance: Matrix3<f64>,
    /// The gate of every replay.
    pub gate: Gate,
    /// Lidar offset `d` \[m\].
    pub lidar_offset_m: f64,
    /// The filter's optional odometry-scale state, in every replay.
    pub odometry_scale: Option<ScaleModel>,
    /// Length of the odometry identification windows \[s\].
    pub odometry_window_s: f64,
    /// Heading glitch threshold \[rad\] (module doc, step 2).
    pub glitch_threshold_rad: f64,
    /// Outliers are residuals beyond this many robust σ.
    pub outlier_sigmas: f64,
}

impl TuneOptions {
    /// [`TuneOptions::new`] with the gate, the lidar offset and the odometry-scale state
    /// of `config`, so that the score is that of the filter the tuned section configures.
    pub fn from_config(baseline: ResolvedNoise, config: &EstimatorConfig) -> Self {
        Self {
            gate: config.gate,
            lidar_offset_m: config.lidar_offset_m,
            odometry_scale: config.odometry_scale.model(),
            ..Self::new(baseline)
        }
    }

    /// The defaults around `baseline`: holdout 0.5, P0 = diag(1e-4, 1e-4, 1e-4) (the
    /// replays start at the truth), the default gate, lidar at the centre, no scale
    /// state, 1 s odometry windows, 0.2 rad glitch threshold, outliers beyond 3σ.
    pub fn new(baseline: ResolvedNoise) -> Self {
        Self {
            holdout_fraction: 0.5,
            baseline,
            initial_covariance: Matrix3::from_diagonal(&Vector3::new(1e-4, 1e-4, 1e-4)),
            gate: Gate::default(),
            lidar_offset_m: 0.0,
            odometry_scale: None,
            odometry_window_s: 1.0,
            glitch_threshold_rad: 0.2,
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

/// The odometry noise identified (before the inflation α).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct OdometryNoise {
    /// Windows used.
    pub windows: usize,
    /// Windows left out (an end point without valid truth or on a heading glitch).
    pub windows_excluded: usize,
    /// Window length \[s\].
    pub window_s: f64,
    /// Median along-track error per window, odometry minus truth \[m\].
    pub along_track_bias_m: f64,
    /// Median heading error per window \[rad\].
    pub heading_bias_rad: f64,
    /// Speed variance equivalent to the windows' spread \[(m/s)²\].
    pub v_var: f64,
    /// Turn-rate variance equivalent to the windows' spread \[(rad/s)²\].
    pub om_var: f64,
    /// The same from single steps (differencing noise of the truth included) \[(m/s)²\].
    pub v_var_per_step: f64,
    /// The same from single steps \[(rad/s)²\].
    pub om_var_per_step: f64,
    /// Share of windows with an along-track or heading error beyond the outlier bound.
    pub outlier_fraction: f64,
}

/// The measurement noise of one landmark.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct LandmarkNoise {
    /// Landmark number, 1-based (the column of `r` and `b`).
    pub landmark: usize,
    /// Observations used.
    pub observations: usize,
    /// Too few observations: the variances are the pooled ones of all landmarks.
    pub pooled: bool,
    /// Median range residual, measured minus true \[m\].
    pub range_bias_m: f64,
    /// Robust range variance \[m²\] (from the 90 % quantile; module doc, step 4).
    pub range_var_m2: f64,
    /// 1.4826 MAD of the range residuals \[m\] (the Gaussian core), reported.
    pub range_sigma_mad_m: f64,
    /// Share of range residuals beyond the outlier bound.
    pub range_outlier_fraction: f64,
    /// Median bearing residual \[rad\].
    pub bearing_bias_rad: f64,
    /// Robust bearing variance \[rad²\] (from the 90 % quantile).
    pub bearing_var_rad2: f64,
    /// 1.4826 MAD of the bearing residuals \[rad\], reported.
    pub bearing_sigma_mad_rad: f64,
    /// Share of bearing residuals beyond the outlier bound.
    pub bearing_outlier_fraction: f64,
}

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

/// Identifies the noise of `dataset` (module doc) and scores it on the held-out part.
pub fn tune(dataset: &Dataset, options: &TuneOptions) -> Result<TuneReport, TuneError> {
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
    let (inflation, tuning) = choose_inflation(dataset, tune_part, &glitches, &measured, options)?;
    let tuned = scaled(&measured, inflation);
    let before = score_part(
        dataset,
        score_range.clone(),
        &glitches,
        &options.baseline,
        options,
    )?;
    let after = score_part(dataset, score_range.clone(), &glitches, &tuned, options)?;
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
    /// `base` with the tuned variances (`v_var`, `om_var`, `r_var`, `b_var` per landmark).
    pub fn estimator_config(&self, base: &EstimatorConfig) -> EstimatorConfig {
        EstimatorConfig {
            v_var: self.tuned.v_var,
            om_var: self.tuned.om_var,
            r_var: PerLandmark::Each(self.tuned.r_var.clone()),
            b_var: PerLandmark::Each(self.tuned.b_var.clone()),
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
            "odometry ({} windows of {} s, {} left out): v_var {:.3e}, om_var {:.3e} \
             (per step {:.3e}, {:.3e}); bias {:+.4} m and {:+.4} rad per window; \
             outliers {:.1} %;\ninflation: Q x {:.3}, turn rate x {:.3} -> v_var {:.3e}, om_var {:.3e}; \
             R range x {:.3}, bearing x {:.3}; \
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

/// Marks the truth heading glitches of `dataset` (module doc, step 2): `true` at a
/// valid truth sample whose heading is more than `threshold_rad` from the median of its
/// symmetric neighbours' midpoints.
pub fn heading_glitches(dataset: &Dataset, threshold_rad: f64) -> Vec<bool> {
    let n = dataset.n_samples();
    (0..n)
        .map(|k| {
            let Some(here) = dataset.truth(k) else {
                return false;
            };
            let mut offsets: Vec<f64> = (1..=GLITCH_NEIGHBOURS)
                .filter(|&i| i <= k && k + i < n)
                .filter_map(|i| {
                    let (before, after) = (dataset.truth(k - i)?, dataset.truth(k + i)?);
                    let midpoint =
                        before.heading + 0.5 * wrap_angle(after.heading - before.heading);
                    Some(wrap_angle(here.heading - midpoint))
                })
                .collect();
            if offsets.len() < 2 {
                return false;
            }
            median(&mut offsets).abs() > threshold_rad
        })
        .collect()
}

/// What [`estimate_from_innovations`] found for one landmark.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct InnovationNoise {
    /// Landmark number, 1-based.
    pub landmark: usize,
    /// Observations used.
    pub observations: usize,
    /// Estimated range variance \[m²\].
    pub range_var_m2: f64,
    /// Estimated bearing variance \[rad²\].
    pub bearing_var_rad2: f64,
    /// The subtraction went below the floor and was clamped (the estimate is unreliable).
    pub clamped: bool,
}

/// The covariance-matching estimate of `R` (module doc, "Without truth").
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct InnovationEstimate {
    /// Per landmark, landmark 1 first.
    pub landmarks: Vec<InnovationNoise>,
    /// Mean NIS of the last pass (2 if `Q` and the estimated `R` are consistent).
    pub nis_mean: Option<f64>,
    /// Passes run.
    pub passes: usize,
}

/// Covariance matching of the range and bearing variances of every landmark from the
/// filter's innovations over `dataset`, with `config`'s `Q`, P0 and start pose (its `R`
/// is the first guess; its gate is not used: module doc). `passes` re-runs with the new
/// `R` (3 is plenty). A landmark seen fewer than [`MIN_OBSERVATIONS`] times keeps its `R`.
pub fn estimate_from_innovations(
    dataset: &Dataset,
    config: &ReplayConfig,
    passes: usize,
) -> Result<InnovationEstimate, TuneError> {
    let initial = config
        .initial_pose
        .or_else(|| dataset.first_valid_truth())
        .ok_or(ReplayError::NoInitialPose)?;
    let l = dataset.n_landmarks();
    let mut noise = config.noise.clone();
    let mut landmarks = Vec::new();
    let mut nis_mean = None;
    for _ in 0..passes.max(1) {
        let pass = innovation_pass(dataset, config, &noise, initial);
        nis_mean = pass.nis_mean;
        landmarks = (0..l)
            .map(|j| {
                let samples = &pass.by_landmark[j];
                let observations = samples.len();
                if observations < MIN_OBSERVATIONS {
                    return InnovationNoise {
                        landmark: j + 1,
                        observations,
                        range_var_m2: noise.r_var[j],
                        bearing_var_rad2: noise.b_var[j],
                        clamped: false,
                    };
                }
                let robust_var = |channel: usize| {
                    let mut values: Vec<f64> = samples.iter().map(|s| s.nu[channel]).collect();
                    robust_sigma(&mut values).powi(2)
                };
                let predicted = |channel: usize| {
                    samples
                        .iter()
                        .map(|s| s.hph[(channel, channel)])
                        .sum::<f64>()
                        / observations as f64
                };
                // Floor: 1 % of the innovation variance, so R stays positive.
                let (cov_r, cov_b) = (robust_var(0), robust_var(1));
                let (r, b) = (cov_r - predicted(0), cov_b - predicted(1));
                let clamped = r < 0.01 * cov_r || b < 0.01 * cov_b;
                InnovationNoise {
                    landmark: j + 1,
                    observations,
                    range_var_m2: r.max(0.01 * cov_r).max(f64::MIN_POSITIVE),
                    bearing_var_rad2: b.max(0.01 * cov_b).max(f64::MIN_POSITIVE),
                    clamped,
                }
            })
            .collect();
        noise.r_var = landmarks.iter().map(|x| x.range_var_m2).collect();
        noise.b_var = landmarks.iter().map(|x| x.bearing_var_rad2).collect();
    }
    Ok(InnovationEstimate {
        landmarks,
        nis_mean,
        passes: passes.max(1),
    })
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

/// Step 3 of the module doc.
fn identify_odometry(
    dataset: &Dataset,
    part: std::ops::Range<usize>,
    glitches: &[bool],
    options: &TuneOptions,
) -> Result<OdometryNoise, TuneError> {
    let t = dataset.t_s();
    let mut steps: Vec<f64> = t[part.clone()].windows(2).map(|w| w[1] - w[0]).collect();
    if steps.is_empty() {
        return Err(TuneError::NoData {
            what: "odometry steps",
        });
    }
    let dt = median(&mut steps);
    let window_steps = ((options.odometry_window_s / dt).round() as usize).max(1);
    let per_window = window_errors(dataset, part.clone(), glitches, window_steps);
    let per_step = window_errors(dataset, part, glitches, 1);
    if per_window.errors.len() < 10 || per_step.errors.len() < 10 {
        return Err(TuneError::NoData {
            what: "odometry windows with valid truth",
        });
    }
    let window_s = window_steps as f64 * dt;
    let spread = |errors: &[(f64, f64)], length_s: f64| {
        let mut along: Vec<f64> = errors.iter().map(|e| e.0).collect();
        let mut heading: Vec<f64> = errors.iter().map(|e| e.1).collect();
        let (bias_s, sigma_s) = (median(&mut along.clone()), robust_sigma(&mut along));
        let (bias_h, sigma_h) = (median(&mut heading.clone()), robust_sigma(&mut heading));
        (bias_s, sigma_s, bias_h, sigma_h, length_s * dt)
    };
    let (bias_s, sigma_s, bias_h, sigma_h, scale) = spread(&per_window.errors, window_s);
    let (_, step_s, _, step_h, step_scale) = spread(&per_step.errors, dt);
    let k = options.outlier_sigmas;
    let outliers = per_window
        .errors
        .iter()
        .filter(|e| (e.0 - bias_s).abs() > k * sigma_s || (e.1 - bias_h).abs() > k * sigma_h)
        .count();
    let floor = |var: f64| var.max(1e-12);
    Ok(OdometryNoise {
        windows: per_window.errors.len(),
        windows_excluded: per_window.excluded,
        window_s,
        along_track_bias_m: bias_s,
        heading_bias_rad: bias_h,
        v_var: floor(sigma_s * sigma_s / scale),
        om_var: floor(sigma_h * sigma_h / scale),
        v_var_per_step: floor(step_s * step_s / step_scale),
        om_var_per_step: floor(step_h * step_h / step_scale),
        outlier_fraction: outliers as f64 / per_window.errors.len() as f64,
    })
}

/// Along-track and heading errors of dead reckoning over windows of `window_steps`.
struct WindowErrors {
    errors: Vec<(f64, f64)>,
    excluded: usize,
}

fn window_errors(
    dataset: &Dataset,
    part: std::ops::Range<usize>,
    glitches: &[bool],
    window_steps: usize,
) -> WindowErrors {
    let (t, v, om) = (dataset.t_s(), dataset.v_mps(), dataset.omega_radps());
    let clean = |k: usize| dataset.truth(k).filter(|_| !glitches[k]);
    let mut errors = Vec::new();
    let mut excluded = 0;
    let mut start = part.start;
    while start + window_steps < part.end {
        let end = start + window_steps;
        match (clean(start), clean(end)) {
            (Some(from), Some(to)) => {
                let mut state = Vector3::new(from.x, from.y, from.heading);
                for k in start..end {
                    let odometry = Odometry {
                        v_mps: v[k],
                        omega_radps: om[k],
                    };
                    state = motion_model(&state, &odometry, t[k + 1] - t[k]);
                }
                // Distance covered (chord), so that a heading error does not leak into
                // the along-track error at first order.
                let chord = |x: f64, y: f64| (x - from.x).hypot(y - from.y);
                errors.push((
                    chord(state[0], state[1]) - chord(to.x, to.y),
                    wrap_angle(state[2] - to.heading),
                ));
            }
            _ => excluded += 1,
        }
        start = end;
    }
    WindowErrors { errors, excluded }
}

/// Step 4 of the module doc.
fn identify_landmarks(
    dataset: &Dataset,
    part: std::ops::Range<usize>,
    glitches: &[bool],
    options: &TuneOptions,
) -> Result<Vec<LandmarkNoise>, TuneError> {
    let l = dataset.n_landmarks();
    let mut residuals: Vec<Vec<(f64, f64)>> = vec![Vec::new(); l];
    for k in part {
        let Some(truth) = dataset.truth(k).filter(|_| !glitches[k]) else {
            continue;
        };
        let state = Vector3::new(truth.x, truth.y, truth.heading);
        for (j, range_m, bearing_rad) in dataset.observations(k) {
            let expected =
                measurement_model(&state, dataset.landmarks()[j], options.lidar_offset_m);
            residuals[j].push((range_m - expected[0], wrap_angle(bearing_rad - expected[1])));
        }
    }
    let all: Vec<(f64, f64)> = residuals.iter().flatten().copied().collect();
    if all.len() < MIN_OBSERVATIONS {
        return Err(TuneError::NoData {
            what: "landmark observations at valid truth",
        });
    }
    let k = options.outlier_sigmas;
    let pooled = channel_noise(&all, k);
    Ok(residuals
        .iter()
        .enumerate()
        .map(|(j, values)| {
            let own = (values.len() >= MIN_OBSERVATIONS).then(|| channel_noise(values, k));
            let (range, bearing) = own.unwrap_or(pooled);
            LandmarkNoise {
                landmark: j + 1,
                observations: values.len(),
                pooled: own.is_none(),
                range_bias_m: range.bias,
                range_var_m2: range.sigma.powi(2).max(1e-12),
                range_sigma_mad_m: range.sigma_mad,
                range_outlier_fraction: range.outlier_fraction,
                bearing_bias_rad: bearing.bias,
                bearing_var_rad2: bearing.sigma.powi(2).max(1e-12),
                bearing_sigma_mad_rad: bearing.sigma_mad,
                bearing_outlier_fraction: bearing.outlier_fraction,
            }
        })
        .collect())
}

/// Robust bias, scales and outlier share of one channel.
#[derive(Debug, Clone, Copy)]
struct ChannelNoise {
    bias: f64,
    /// [`quantile_sigma`]: the one `R` is made of.
    sigma: f64,
    /// 1.4826 MAD, reported.
    sigma_mad: f64,
    outlier_fraction: f64,
}

/// (range, bearing) noise of residual pairs.
fn channel_noise(values: &[(f64, f64)], outlier_sigmas: f64) -> (ChannelNoise, ChannelNoise) {
    let channel = |pick: fn(&(f64, f64)) -> f64| {
        let mut data: Vec<f64> = values.iter().map(pick).collect();
        let bias = median(&mut data.clone());
        let sigma = quantile_sigma(&data, bias);
        let sigma_mad = robust_sigma(&mut data);
        let outliers = data
            .iter()
            .filter(|x| (*x - bias).abs() > outlier_sigmas * sigma)
            .count();
        ChannelNoise {
            bias,
            sigma,
            sigma_mad,
            outlier_fraction: outliers as f64 / data.len().max(1) as f64,
        }
    };
    (channel(|p| p.0), channel(|p| p.1))
}

/// The scale factors of `R` tried by step 5 (range and bearing each), then refined.
pub const R_SCALES: [f64; 5] = [1.0 / 16.0, 0.25, 1.0, 4.0, 16.0];

/// The scales step 5 chose.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Inflation {
    /// α: `Q = α Q_measured`.
    pub process: f64,
    /// γ: the turn-rate variance is further multiplied by this (`om_var = α γ om_var_measured`).
    pub turn_rate: f64,
    /// `R_range = β_r σ_r²`.
    pub range: f64,
    /// `R_bearing = β_b σ_b²`.
    pub bearing: f64,
}

/// Step 5 of the module doc: for each `(β_r, β_b)` of a log grid (γ = 1), α by bisection
/// on log α for a tuning-part mean NEES of 3; the consistent setting with the smallest
/// RMSE on the tuning part (each axis relative to the baseline's) wins; then a coordinate
/// search over `(γ, β_r, β_b)` in steps of 4, 2 and √2, α re-bisected at every point.
fn choose_inflation(
    dataset: &Dataset,
    part: std::ops::Range<usize>,
    glitches: &[bool],
    measured: &ResolvedNoise,
    options: &TuneOptions,
) -> Result<(Inflation, Score), TuneError> {
    const TARGET_NEES: f64 = 3.0;
    let score_at = |inflation: Inflation| -> Result<Score, TuneError> {
        score_part(
            dataset,
            part.clone(),
            glitches,
            &scaled(measured, inflation),
            options,
        )
    };
    let consistent =
        |turn_rate: f64, range: f64, bearing: f64| -> Result<(Inflation, Score), TuneError> {
            let at = |log_alpha: f64| Inflation {
                process: log_alpha.exp(),
                turn_rate,
                range,
                bearing,
            };
            // NEES falls as Q grows; α in [e^-6, e^12] ≈ [0.0025, 1.6e5].
            let log_alpha = bisect(-6.0, 12.0, |a| Ok(score_at(at(a))?.nees_mean - TARGET_NEES))?;
            Ok((at(log_alpha), score_at(at(log_alpha))?))
        };
    // Accuracy relative to the baseline on the tuning part, every axis weighted alike.
    let baseline = score_part(dataset, part.clone(), glitches, &options.baseline, options)?;
    let cost = |s: &Score| {
        s.rmse_x_m / baseline.rmse_x_m
            + s.rmse_y_m / baseline.rmse_y_m
            + s.rmse_heading_rad / baseline.rmse_heading_rad
    };
    let better = |candidate: &(Inflation, Score), best: &Option<(Inflation, Score)>| {
        best.as_ref()
            .is_none_or(|(_, s)| cost(&candidate.1) < cost(s))
    };
    let mut best: Option<(Inflation, Score)> = None;
    for range in R_SCALES {
        for bearing in R_SCALES {
            let candidate = consistent(1.0, range, bearing)?;
            if better(&candidate, &best) {
                best = Some(candidate);
            }
        }
    }
    for step in [4.0, 2.0, std::f64::consts::SQRT_2] {
        let (centre, _) = best.ok_or(TuneError::NoData {
            what: "consistent setting",
        })?;
        let neighbours = [
            (step, 1.0, 1.0),
            (1.0 / step, 1.0, 1.0),
            (1.0, step, 1.0),
            (1.0, 1.0 / step, 1.0),
            (1.0, 1.0, step),
            (1.0, 1.0, 1.0 / step),
        ];
        for (turn_rate, range, bearing) in neighbours {
            let candidate = consistent(
                centre.turn_rate * turn_rate,
                centre.range * range,
                centre.bearing * bearing,
            )?;
            if better(&candidate, &best) {
                best = Some(candidate);
            }
        }
    }
    best.ok_or(TuneError::NoData {
        what: "consistent setting",
    })
}

/// `measured` scaled by `inflation`.
fn scaled(measured: &ResolvedNoise, inflation: Inflation) -> ResolvedNoise {
    ResolvedNoise {
        v_var: inflation.process * measured.v_var,
        om_var: inflation.process * inflation.turn_rate * measured.om_var,
        r_var: measured.r_var.iter().map(|v| inflation.range * v).collect(),
        b_var: measured
            .b_var
            .iter()
            .map(|v| inflation.bearing * v)
            .collect(),
    }
}

/// The root in `[low, high]` of a decreasing `excess` by 14 bisections (an end of the
/// interval when the sign does not change there): 18 / 2^14 ≈ 0.001 in log α.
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

/// Replays `noise` on the samples `range`, started at its first valid non-glitch true
/// pose, and scores it (step 6 of the module doc).
fn score_part(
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
        let covariance = Matrix3::new(
            estimate.var_x,
            estimate.cov_xy,
            estimate.cov_x_heading,
            estimate.cov_xy,
            estimate.var_y,
            estimate.cov_y_heading,
            estimate.cov_x_heading,
            estimate.cov_y_heading,
            estimate.var_heading,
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
        if let Some(cholesky) = covariance.cholesky() {
            let nees = error.dot(&cholesky.solve(&error));
            if nees.is_finite() {
                sums.nees += nees;
                sums.nees_count += 1;
            }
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
        nis_median_all: (!report.nis_all.is_empty()).then(|| median(&mut report.nis_all.clone())),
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

/// The innovation and predicted measurement covariance of one observation.
struct InnovationSample {
    nu: Vector2<f64>,
    hph: Matrix2<f64>,
}

struct InnovationPass {
    by_landmark: Vec<Vec<InnovationSample>>,
    nis_mean: Option<f64>,
}

/// One ungated run of the filter over `dataset` recording every innovation.
fn innovation_pass(
    dataset: &Dataset,
    config: &ReplayConfig,
    noise: &ResolvedNoise,
    initial: Pose,
) -> InnovationPass {
    let params = EkfParams {
        v_var: noise.v_var,
        om_var: noise.om_var,
        lidar_offset_m: config.lidar_offset_m,
        gate: Gate::Off,
    };
    let landmarks: Vec<Landmark> = dataset
        .landmarks()
        .iter()
        .enumerate()
        .map(|(id, position)| Landmark {
            id,
            position: *position,
            range_var: noise.r_var[id],
            bearing_var: noise.b_var[id],
        })
        .collect();
    let mut ekf = Ekf::new(initial, config.initial_covariance, params);
    let mut by_landmark: Vec<Vec<InnovationSample>> =
        (0..landmarks.len()).map(|_| Vec::new()).collect();
    let (mut nis_sum, mut nis_count) = (0.0, 0u64);
    let (t, v, om) = (dataset.t_s(), dataset.v_mps(), dataset.omega_radps());
    for k in 0..dataset.n_samples() {
        if k > 0 {
            let odometry = Odometry {
                v_mps: v[k - 1],
                omega_radps: om[k - 1],
            };
            ekf.predict(&odometry, t[k] - t[k - 1]);
        }
        for (j, range_m, bearing_rad) in dataset.observations(k) {
            let pose = ekf.pose();
            let state = Vector3::new(pose.x, pose.y, pose.heading);
            let position = landmarks[j].position;
            let Some(h) = jacobian_h(&state, position, config.lidar_offset_m) else {
                continue;
            };
            let expected = measurement_model(&state, position, config.lidar_offset_m);
            let nu = Vector2::new(range_m - expected[0], wrap_angle(bearing_rad - expected[1]));
            let hph = h * ekf.covariance() * h.transpose();
            let observation = LandmarkObservation {
                landmark_id: j,
                range_m,
                bearing_rad,
            };
            if let crate::ekf::CorrectionOutcome::Accepted { nis } =
                ekf.correct(&observation, &landmarks[j])
            {
                nis_sum += nis;
                nis_count += 1;
                by_landmark[j].push(InnovationSample { nu, hph });
            }
        }
    }
    InnovationPass {
        by_landmark,
        nis_mean: (nis_count > 0).then(|| nis_sum / nis_count as f64),
    }
}

/// The median (the mean of the two middle values for an even count); NaN when empty.
/// Reorders `values`.
fn median(values: &mut [f64]) -> f64 {
    if values.is_empty() {
        return f64::NAN;
    }
    values.sort_by(f64::total_cmp);
    let n = values.len();
    if n % 2 == 1 {
        values[n / 2]
    } else {
        0.5 * (values[n / 2 - 1] + values[n / 2])
    }
}

/// `q₀.₉(|x - centre|) / Φ⁻¹(0.95)`: σ for Gaussian data, unmoved by up to 10 % of gross
/// outliers, and (unlike the MAD) following the shoulders of a heavier-tailed core
/// (module doc, step 4).
fn quantile_sigma(values: &[f64], centre: f64) -> f64 {
    let mut deviations: Vec<f64> = values.iter().map(|x| (x - centre).abs()).collect();
    if deviations.is_empty() {
        return f64::NAN;
    }
    deviations.sort_by(f64::total_cmp);
    let position = SIGMA_QUANTILE * (deviations.len() - 1) as f64;
    let (below, fraction) = (position.floor() as usize, position.fract());
    let above = (below + 1).min(deviations.len() - 1);
    let q = deviations[below] + fraction * (deviations[above] - deviations[below]);
    q / SIGMA_QUANTILE_Z
}

/// `1.4826 · median |x - median(x)|`. Reorders `values`.
fn robust_sigma(values: &mut [f64]) -> f64 {
    let centre = median(values);
    let mut deviations: Vec<f64> = values.iter().map(|x| (x - centre).abs()).collect();
    MAD_TO_SIGMA * median(&mut deviations)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn robust_statistics_ignore_outliers() {
        let mut values = vec![1.0, 2.0, 3.0, 4.0, 100.0];
        assert_eq!(median(&mut values), 3.0);
        let mut even = vec![4.0, 1.0, 3.0, 2.0];
        assert_eq!(median(&mut even), 2.5);
        assert!(median(&mut []).is_nan());
        // MAD of [1, 2, 3, 4, 100] about 3 is median(2, 1, 0, 1, 97) = 1.
        let mut values = vec![1.0, 2.0, 3.0, 4.0, 100.0];
        assert!((robust_sigma(&mut values) - MAD_TO_SIGMA).abs() < 1e-12);
    }
}
