//! The settings of a replay: [`ReplayConfig`], the noise it uses ([`ResolvedNoise`])
//! and where each value came from ([`NoiseOverrides`], [`NoiseSource`],
//! [`NoiseSources`]), with the precedence rule [`ResolvedNoise::resolve`] (flags, then
//! the dataset, then the scenario), and the check of a configuration against the
//! dataset before a replay starts.

use geometry::Pose;
use nalgebra::Matrix3;
use serde::Serialize;

use crate::config::{ConfigError, EstimatorConfig, PerLandmark, check_gate, check_variance};
use crate::dataset::{Dataset, DatasetNoise};
use crate::ekf::{Gate, Landmark};

/// Everything a replay needs besides the dataset.
#[derive(Debug, Clone, PartialEq)]
pub struct ReplayConfig {
    /// Start pose; `None` starts where the dataset says its filter started
    /// ([`Dataset::initial_estimate`], a run's log), else at the first valid true pose of
    /// the dataset ([`Dataset::first_valid_truth`]); without either that is
    /// [`ReplayError::NoInitialPose`](super::ReplayError::NoInitialPose) when it has
    /// none, so a caller checks [`Dataset::has_valid_truth`] and passes e.g. the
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
    /// The same range variance `r_var` and bearing variance `b_var` for each of
    /// `n_landmarks` landmarks, with odometry variances `v_var` and `om_var`.
    pub fn uniform(v_var: f64, om_var: f64, r_var: f64, b_var: f64, n_landmarks: usize) -> Self {
        Self {
            v_var,
            om_var,
            r_var: vec![r_var; n_landmarks],
            b_var: vec![b_var; n_landmarks],
        }
    }

    /// The filter's map: `dataset`'s landmarks with this noise's range and bearing
    /// variances (one per landmark, as [`ResolvedNoise::resolve`] checked).
    pub(crate) fn landmarks(&self, dataset: &Dataset) -> Vec<Landmark> {
        dataset
            .landmarks()
            .iter()
            .enumerate()
            .map(|(id, position)| Landmark {
                id,
                position: *position,
                range_var: self.r_var[id],
                bearing_var: self.b_var[id],
            })
            .collect()
    }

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

pub(crate) fn validate(dataset: &Dataset, config: &ReplayConfig) -> Result<(), ConfigError> {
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
