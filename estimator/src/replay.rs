//! Offline replay of a [`Dataset`] through the [`Ekf`]: [`replay()`], its settings
//! ([`ReplayConfig`], [`ResolvedNoise`] with the precedence rule
//! [`ResolvedNoise::resolve`]) and its result ([`ReplayReport`], [`EstimateRecord`]).
//!
//! It deliberately does no IO: the caller loads the dataset and writes the report
//! (JSON) and the trajectory (CSV). Nothing here reads a clock.
//!
//! # Step loop and indexing
//!
//! Row `k` of the dataset holds the odometry commanded at `t[k]` (`v[k]`, `om[k]`)
//! and the observations taken at `t[k]` (`r[k, :]`, `b[k, :]`). Hence, from the
//! start sample `k0` (0, or the first valid true pose when the filter is started
//! from the truth):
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
use nalgebra::Matrix3;
use serde::Serialize;

use crate::config::{ConfigError, EstimatorConfig, PerLandmark, check_gate, check_variance};
use crate::consistency::{NisVerdict, nis_verdict};
use crate::dataset::{Dataset, DatasetNoise};
use crate::ekf::{
    CorrectionOutcome, Ekf, EkfParams, Gate, Landmark, LandmarkObservation, Odometry, nees,
};

/// Everything a replay needs besides the dataset.
#[derive(Debug, Clone, PartialEq)]
pub struct ReplayConfig {
    /// Start pose; `None` starts at the first valid true pose of the dataset
    /// ([`Dataset::first_valid_truth`]); that is [`ReplayError::NoInitialPose`] when it
    /// has none, so a caller checks [`Dataset::has_valid_truth`] and passes e.g. the
    /// scenario's start instead.
    pub initial_pose: Option<Pose>,
    /// P0, symmetric positive definite.
    pub initial_covariance: Matrix3<f64>,
    /// Noise variances, one range and bearing variance per landmark.
    pub noise: ResolvedNoise,
    /// Outlier gate.
    pub gate: Gate,
    /// Lidar offset `d` \[m\].
    pub lidar_offset_m: f64,
    /// Ignore observations farther than this \[m\], if set.
    pub max_range_m: Option<f64>,
}

/// The noise variances a replay uses, per landmark where it matters.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ResolvedNoise {
    /// Odometry speed variance \[(m/s)²\].
    pub v_var: f64,
    /// Odometry turn-rate variance \[(rad/s)²\].
    pub om_var: f64,
    /// Range variance of each landmark \[m²\], index `j` = landmark `j + 1`.
    pub r_var: Vec<f64>,
    /// Bearing variance of each landmark \[rad²\].
    pub b_var: Vec<f64>,
}

/// Noise values given on the command line; `None` = not given.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct NoiseOverrides {
    /// `--v-var`.
    pub v_var: Option<f64>,
    /// `--om-var`.
    pub om_var: Option<f64>,
    /// `--r-var`: one number or one per landmark.
    pub r_var: Option<PerLandmark>,
    /// `--b-var`: one number or one per landmark.
    pub b_var: Option<PerLandmark>,
}

/// Where a noise value came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum NoiseSource {
    /// A command-line flag.
    Flag,
    /// A variable in the dataset file.
    Dataset,
    /// The scenario's `[estimator]` section (or its defaults).
    Scenario,
}

/// The source of each resolved noise value.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct NoiseSources {
    /// Source of `v_var`.
    pub v_var: NoiseSource,
    /// Source of `om_var`.
    pub om_var: NoiseSource,
    /// Source of `r_var`.
    pub r_var: NoiseSource,
    /// Source of `b_var`.
    pub b_var: NoiseSource,
}

impl ResolvedNoise {
    /// Picks each variance by precedence: flags, then the dataset's variables, then
    /// the scenario; records where each came from. Every value is validated, and a
    /// per-landmark list must have `n_landmarks` values (the error says how to fix it).
    /// `n_landmarks == 0` is [`ConfigError::NoLandmarks`]: a replay needs a landmark.
    pub fn resolve(
        flags: &NoiseOverrides,
        dataset: &DatasetNoise,
        scenario: &EstimatorConfig,
        n_landmarks: usize,
    ) -> Result<(ResolvedNoise, NoiseSources), ConfigError> {
        if n_landmarks == 0 {
            return Err(ConfigError::NoLandmarks);
        }
        let (v_var, v_src) = pick_scalar("v_var", flags.v_var, dataset.v_var, scenario.v_var)?;
        let (om_var, om_src) =
            pick_scalar("om_var", flags.om_var, dataset.om_var, scenario.om_var)?;
        let (r_var, r_src) = pick_list(
            "r_var",
            flags.r_var.as_ref(),
            dataset.r_var.as_deref(),
            &scenario.r_var,
            n_landmarks,
        )?;
        let (b_var, b_src) = pick_list(
            "b_var",
            flags.b_var.as_ref(),
            dataset.b_var.as_deref(),
            &scenario.b_var,
            n_landmarks,
        )?;
        Ok((
            ResolvedNoise {
                v_var,
                om_var,
                r_var,
                b_var,
            },
            NoiseSources {
                v_var: v_src,
                om_var: om_src,
                r_var: r_src,
                b_var: b_src,
            },
        ))
    }
}

/// What a replay measured. Serialises (JSON) with exactly these keys; the
/// trajectory is skipped and written separately by the caller.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ReplayReport {
    /// Prediction steps run.
    pub steps: u64,
    /// Observations accepted.
    pub updates: u64,
    /// Observations rejected by the gate.
    pub gated: u64,
    /// Of the accepted observations, those fused with an inflated innovation
    /// covariance by a soft gate ([`Gate::Inflate`]).
    pub inflated: u64,
    /// RMSE of x over valid-truth samples \[m\].
    pub rmse_x_m: Option<f64>,
    /// RMSE of y \[m\].
    pub rmse_y_m: Option<f64>,
    /// RMSE of the wrapped heading error \[rad\].
    pub rmse_heading_rad: Option<f64>,
    /// Largest |x error| \[m\].
    pub max_error_x_m: Option<f64>,
    /// Largest |y error| \[m\].
    pub max_error_y_m: Option<f64>,
    /// Largest |heading error| \[rad\].
    pub max_error_heading_rad: Option<f64>,
    /// Fraction of valid-truth samples with |error| <= 3σ, per state component.
    pub within_3sigma: Within3Sigma,
    /// Mean NIS of accepted observations (2 dof: 2 for a consistent filter without a
    /// hard gate, the truncated mean under one; see `nis_verdict`).
    pub nis_mean: Option<f64>,
    /// Mean NIS of every usable observation, gated ones included (2 if consistent).
    pub nis_mean_all: Option<f64>,
    /// The one-run NIS test of the accepted observations under this gate.
    pub nis_verdict: Option<NisVerdict>,
    /// Mean NEES over valid-truth samples (3 dof: 3 for a consistent filter).
    pub nees_mean: Option<f64>,
    /// Gated observations per landmark, index `j` = landmark `j + 1`.
    pub gated_per_landmark: Vec<u64>,
    /// Accepted observations per landmark, index `j` = landmark `j + 1`.
    pub updates_per_landmark: Vec<u64>,
    /// Inflated observations per landmark, index `j` = landmark `j + 1`.
    pub inflated_per_landmark: Vec<u64>,
    /// Prediction steps the filter refused (non-finite odometry, time step or
    /// result, e.g. an overflowing covariance); the estimate is held over them.
    pub invalid_predictions: u64,
    /// Observations rejected as unusable (non-finite values or NIS, sensor on the
    /// landmark, `S` not positive definite).
    pub rejected_invalid: u64,
    /// Observations rejected as unusable per landmark, index `j` = landmark `j + 1`.
    pub rejected_invalid_per_landmark: Vec<u64>,
    /// The noise the replay used.
    pub noise: ResolvedNoise,
    /// The gate: a probability, or `"off"`.
    pub gate: Gate,
    /// The estimate at every recorded sample (not serialised).
    #[serde(skip)]
    pub trajectory: Vec<EstimateRecord>,
    /// The NIS of every usable observation, gated ones included, in the order fused
    /// (not serialised; what `nis_mean_all` averages).
    #[serde(skip)]
    pub nis_all: Vec<f64>,
}

/// Fractions of samples within 3σ (`None` without truth).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Within3Sigma {
    /// x component.
    pub x: Option<f64>,
    /// y component.
    pub y: Option<f64>,
    /// Heading component.
    pub heading: Option<f64>,
}

/// The filter's estimate at one sample.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct EstimateRecord {
    /// Sample time \[s\].
    pub t: f64,
    /// x \[m\].
    pub x: f64,
    /// y \[m\].
    pub y: f64,
    /// Heading \[rad\].
    pub heading: f64,
    /// Variance of x \[m²\].
    pub var_x: f64,
    /// Variance of y \[m²\].
    pub var_y: f64,
    /// Variance of the heading \[rad²\].
    pub var_heading: f64,
    /// Covariance of x and y \[m²\].
    pub cov_xy: f64,
    /// Covariance of x and the heading \[m rad\].
    pub cov_x_heading: f64,
    /// Covariance of y and the heading \[m rad\].
    pub cov_y_heading: f64,
}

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
    let (start, initial) = match config.initial_pose {
        Some(pose) => (0, pose),
        // The same sample `Dataset::first_valid_truth` gives, with its index.
        None => (0..dataset.n_samples())
            .find_map(|k| dataset.truth(k).map(|pose| (k, pose)))
            .ok_or(ReplayError::NoInitialPose)?,
    };
    let landmarks: Vec<Landmark> = dataset
        .landmarks()
        .iter()
        .enumerate()
        .map(|(id, position)| Landmark {
            id,
            position: *position,
            range_var: config.noise.r_var[id],
            bearing_var: config.noise.b_var[id],
        })
        .collect();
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
        nis_all: metrics.nis_all,
    })
}

/// Flag, then dataset, then scenario, for a scalar variance.
fn pick_scalar(
    name: &str,
    flag: Option<f64>,
    dataset: Option<f64>,
    scenario: f64,
) -> Result<(f64, NoiseSource), ConfigError> {
    let (value, source, key) = match (flag, dataset) {
        (Some(value), _) => (value, NoiseSource::Flag, flag_key(name)),
        (None, Some(value)) => (value, NoiseSource::Dataset, dataset_key(name)),
        (None, None) => (scenario, NoiseSource::Scenario, format!("estimator.{name}")),
    };
    check_variance(&key, value)?;
    Ok((value, source))
}

/// Flag, then dataset, then scenario, for a per-landmark variance.
fn pick_list(
    name: &str,
    flag: Option<&PerLandmark>,
    dataset: Option<&[f64]>,
    scenario: &PerLandmark,
    n_landmarks: usize,
) -> Result<(Vec<f64>, NoiseSource), ConfigError> {
    if let Some(flag) = flag {
        return Ok((
            flag.resolve(&flag_key(name), n_landmarks)?,
            NoiseSource::Flag,
        ));
    }
    if let Some(values) = dataset {
        let list = PerLandmark::Each(values.to_vec());
        return Ok((
            list.resolve(&dataset_key(name), n_landmarks)?,
            NoiseSource::Dataset,
        ));
    }
    Ok((
        scenario.resolve(&format!("estimator.{name}"), n_landmarks)?,
        NoiseSource::Scenario,
    ))
}

fn flag_key(name: &str) -> String {
    format!("--{}", name.replace('_', "-"))
}

fn dataset_key(name: &str) -> String {
    format!("`{name}` in the dataset")
}

fn validate(dataset: &Dataset, config: &ReplayConfig) -> Result<(), ConfigError> {
    let n_landmarks = dataset.n_landmarks();
    if n_landmarks == 0 {
        return Err(ConfigError::NoLandmarks);
    }
    check_variance("noise.v_var", config.noise.v_var)?;
    check_variance("noise.om_var", config.noise.om_var)?;
    PerLandmark::Each(config.noise.r_var.clone()).resolve("noise.r_var", n_landmarks)?;
    PerLandmark::Each(config.noise.b_var.clone()).resolve("noise.b_var", n_landmarks)?;
    check_gate("gate", &config.gate)?;
    let p0 = &config.initial_covariance;
    let spd = p0.iter().all(|x| x.is_finite())
        && (p0 - p0.transpose()).abs().max() <= 1e-12 * p0.abs().max()
        && p0.cholesky().is_some();
    if !spd {
        return Err(ConfigError::Invalid {
            key: "initial_covariance".into(),
            requirement: "a finite symmetric positive definite matrix",
            got: format!("{:?}", p0.as_slice()),
        });
    }
    if !config.lidar_offset_m.is_finite() {
        return Err(ConfigError::Invalid {
            key: "lidar_offset_m".into(),
            requirement: "finite",
            got: config.lidar_offset_m.to_string(),
        });
    }
    if let Some(max) = config.max_range_m
        && (max.is_nan() || max <= 0.0)
    {
        return Err(ConfigError::Invalid {
            key: "max_range_m".into(),
            requirement: "> 0 (or not set)",
            got: max.to_string(),
        });
    }
    Ok(())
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
        match ekf.correct(&observation, &landmarks[j]) {
            CorrectionOutcome::Accepted { nis } => {
                metrics.nis_sum += nis;
                metrics.nis_count += 1;
                metrics.nis_all_sum += nis;
                metrics.nis_all_count += 1;
                metrics.nis_all.push(nis);
            }
            CorrectionOutcome::Gated { nis } => {
                metrics.nis_all_sum += nis;
                metrics.nis_all_count += 1;
                metrics.nis_all.push(nis);
            }
            CorrectionOutcome::Invalid => {}
        }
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
    nis_all: Vec<f64>,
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
