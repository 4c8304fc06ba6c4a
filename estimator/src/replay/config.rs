//! The settings of a replay: [`ReplayConfig`], the noise it uses ([`ResolvedNoise`])
//! and where each value came from ([`NoiseOverrides`], [`NoiseSource`],
//! [`NoiseSources`]), with the precedence rule [`ResolvedNoise::resolve`] (flags, then a
//! scenario the user named, then the dataset, then the built-in scenario), and the check
//! of a configuration against the dataset before a replay starts.

use geometry::Pose;
use serde::Serialize;

use crate::config::{ConfigError, EstimatorConfig, PerLandmark, check_variance};
use crate::dataset::{Dataset, DatasetNoise};
use crate::ekf::{Gate, Landmark};

/// Everything a replay needs besides the dataset.
#[derive(Debug, Clone, PartialEq)]
pub struct ReplayConfig {
    /// Start pose; `None` starts where the dataset says its filter started
    /// ([`Dataset::initial_estimate`], a run's log), else at the first valid true pose of
    /// the dataset that is no heading glitch; without either that is
    /// [`ReplayError::NoInitialPose`](super::ReplayError::NoInitialPose), so a caller
    /// checks [`Dataset::has_valid_truth`] and passes e.g. the scenario's start instead.
    pub initial_pose: Option<Pose>,
    /// The filter: a scenario's `[estimator]` section, with the noise resolved into it
    /// ([`ResolvedNoise::apply`]: one range and bearing variance per landmark of the
    /// dataset) and the lidar offset `d` the dataset has. It is the filter of
    /// `bikeloop run` ([`crate::localiser::Localiser`]): P0, gate, divergence and
    /// re-initialisation, odometry scale, range model, odometry delay, correlated noise.
    pub filter: EstimatorConfig,
    /// Ignore observations farther than this \[m\], if set.
    pub max_range_m: Option<f64>,
}

impl ReplayConfig {
    /// `filter` with `noise` resolved into it, started as [`ReplayConfig::initial_pose`]
    /// `None` says, every observation used.
    pub fn new(filter: &EstimatorConfig, noise: &ResolvedNoise) -> Self {
        Self {
            initial_pose: None,
            filter: noise.apply(filter),
            max_range_m: None,
        }
    }

    /// The EKF alone (no odometry-scale state, no divergence monitor) with `noise`, P0 =
    /// diag(`p0_diagonal`), `gate` and the lidar `lidar_offset_m` ahead of the centre: the
    /// replay before issue 29, for studies of the filter itself.
    pub fn plain(
        noise: &ResolvedNoise,
        p0_diagonal: [f64; 3],
        gate: Gate,
        lidar_offset_m: f64,
    ) -> Self {
        let mut filter = EstimatorConfig {
            initial_covariance: p0_diagonal,
            gate,
            lidar_offset_m,
            ..EstimatorConfig::default()
        };
        filter.odometry_scale.estimate = false;
        filter.divergence.enabled = false;
        Self::new(&filter, noise)
    }

    /// This replay with `gate`.
    pub fn with_gate(&self, gate: Gate) -> Self {
        let mut config = self.clone();
        config.filter.gate = gate;
        config
    }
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

    /// `filter` with this noise: `v_var`, `om_var`, and `r_var`, `b_var` one per landmark.
    pub fn apply(&self, filter: &EstimatorConfig) -> EstimatorConfig {
        EstimatorConfig {
            v_var: self.v_var,
            om_var: self.om_var,
            r_var: PerLandmark::Each(self.r_var.clone()),
            b_var: PerLandmark::Each(self.b_var.clone()),
            ..filter.clone()
        }
    }

    /// The noise of `filter` for `n_landmarks` landmarks (a list of another length gives
    /// its first value to every landmark; [`ReplayConfig`]'s check refuses one).
    pub fn of(filter: &EstimatorConfig, n_landmarks: usize) -> Self {
        let expand = |list: &PerLandmark| match list {
            PerLandmark::All(value) => vec![*value; n_landmarks],
            PerLandmark::Each(values) if values.len() == n_landmarks => values.clone(),
            PerLandmark::Each(values) => {
                vec![values.first().copied().unwrap_or(f64::NAN); n_landmarks]
            }
        };
        Self {
            v_var: filter.v_var,
            om_var: filter.om_var,
            r_var: expand(&filter.r_var),
            b_var: expand(&filter.b_var),
        }
    }

    /// The filter's map: `dataset`'s landmarks with this noise's range and bearing
    /// variances (one per landmark, as [`ResolvedNoise::resolve`] checked), landmark `j + 1`
    /// with id `j + 1`.
    pub(crate) fn landmarks(&self, dataset: &Dataset) -> Vec<Landmark> {
        dataset
            .landmarks()
            .iter()
            .enumerate()
            .map(|(j, position)| Landmark {
                id: j + 1,
                position: *position,
                range_var: self.r_var[j],
                bearing_var: self.b_var[j],
            })
            .collect()
    }

    /// Picks each variance by precedence, strongest first: the flags; a scenario the
    /// user named (`scenario_named`: `--scenario FILE`, whose `[estimator]` section is
    /// meant for this replay); the dataset's variables; the built-in scenario's section.
    /// Records where each came from. Every value is validated, and a per-landmark list must
    /// have `n_landmarks` values (the error says how to fix it). `n_landmarks == 0` is
    /// [`ConfigError::NoLandmarks`]: a replay needs a landmark.
    pub fn resolve(
        flags: &NoiseOverrides,
        dataset: &DatasetNoise,
        scenario: &EstimatorConfig,
        scenario_named: bool,
        n_landmarks: usize,
    ) -> Result<(ResolvedNoise, NoiseSources), ConfigError> {
        if n_landmarks == 0 {
            return Err(ConfigError::NoLandmarks);
        }
        // A named scenario is stronger than the file: the dataset's variables then count
        // only where the flags do not speak and the scenario does not either (never).
        let empty = DatasetNoise::default();
        let dataset = if scenario_named { &empty } else { dataset };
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

/// Flag, then dataset, then scenario, for a scalar variance (a named scenario comes in as
/// the dataset-less case of [`ResolvedNoise::resolve`]).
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
    let filter = &config.filter;
    filter.validate()?;
    filter.landmark_noise(n_landmarks)?;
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
