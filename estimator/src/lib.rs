//! EKF localisation of the bikeloop robot against known landmarks, online and over
//! recorded datasets.
//!
//! The crate owns:
//! - [`ekf`]: the extended Kalman filter (Euler unicycle prediction, range-bearing
//!   correction with a lidar offset, Joseph form, NIS/NEES), which re-exports the parts
//!   it is built from:
//!   - [`model`]: its inputs, the motion and measurement models and their Jacobians;
//!   - [`gate`]: the chi-square outlier gate (hard, soft or off, optionally adaptive);
//!   - [`ekf_stats`]: its counters, in total and per landmark;
//! - [`chi_square`]: the chi-square arithmetic of the project (quantiles, truncated
//!   moments under a gate, consistency bands);
//! - [`consistency`]: the consistency verdicts (NIS of a run, Monte-Carlo NEES/NIS);
//! - [`truth_glitches`]: the glitches of a dataset's true heading, left out of scores;
//! - [`tune`](mod@tune): noise identification from a dataset with truth (and from innovations
//!   without it), scored on a held-out part;
//! - [`divergence`]: the NIS monitor that declares the filter diverged (kidnapping,
//!   spin-out);
//! - [`relocalise`](mod@relocalise): the pose from one scan of known landmarks, to
//!   re-initialise a diverged filter;
//! - [`localiser`]: one step of the estimator as a run and a replay take it (the EKF,
//!   the divergence monitor, re-initialisation from one scan, held odometry);
//! - [`config`]: the scenario's `[estimator]` section, and [`model_config`] its parts
//!   beyond white noise (the range model, the odometry's delay and turn-rate scale, the
//!   correlated measurement errors);
//! - [`dataset`]: recorded runs in the seed's `.mat` layout (`t, v, om, r, b, l`, …);
//! - [`dataset_csv`]: the same runs as CSV (`bikeloop dataset v1`, e.g. the simulator's
//!   `log.csv`), written and read back bit-exactly, mergeable with `.mat` files;
//! - [`mat5`]: a small MAT v5 writer for fixtures and converted logs (and, privately,
//!   a structural check of MAT files run before the `matfile` reader);
//! - [`replay`](mod@replay): the offline replay of a dataset through the filter, with metrics.
//!
//! It knows nothing of IPC, logging, or files other than `.mat` and `.csv` datasets;
//! it reads no clock and starts no threads.
#![warn(missing_docs)]

pub mod chi_square;
pub mod config;
mod config_error;
pub mod consistency;
pub mod dataset;
pub mod dataset_csv;
pub mod divergence;
pub mod ekf;
pub mod ekf_stats;
pub mod gate;
mod limits;
pub mod localiser;
pub mod mat5;
mod mat_scan;
mod mat_v5;
pub mod model;
pub mod model_config;
pub mod relocalise;
pub mod replay;
pub mod truth_glitches;
pub mod tune;

pub use config::{ConfigError, EstimatorConfig, InitialError, OdometryScaleConfig, PerLandmark};
pub use consistency::{
    MonteCarloVerdict, NisVerdict, Verdict, monte_carlo_verdict, monte_carlo_verdict_of_sums,
    nees_verdict, nis_verdict,
};
pub use dataset::{Dataset, DatasetError, DatasetNoise};
pub use dataset_csv::{read_dataset_csv, variables_from_csv, write_dataset_csv};
pub use divergence::{DivergenceConfig, DivergenceMonitor, DivergenceStatus};
pub use ekf::{
    ConsideredModel, CorrectionOutcome, Ekf, EkfParams, EkfStats, Gate, GateDecision, Landmark,
    LandmarkCounts, LandmarkObservation, Odometry, RangeKind, RangeModel, ScaleModel, jacobian_g,
    jacobian_h, jacobian_v, measurement_model, motion_model, nees,
};
pub use localiser::{Localiser, StepEvents};
pub use mat5::{Mat5Error, MatVariable, write_mat5};
pub use model_config::{CorrelatedNoiseConfig, OdometryModelConfig, RangeConfig};
pub use relocalise::{Relocalisation, relocalise};
pub use replay::{
    EstimateRecord, NoiseOverrides, NoiseSource, NoiseSources, ObservationFate, ObservationRecord,
    ReplayConfig, ReplayError, ReplayEvent, ReplayEventKind, ReplayReport, ResolvedNoise,
    Within3Sigma, replay,
};
pub use truth_glitches::heading_glitches;
pub use tune::{
    Candidate, Inflation, InnovationEstimate, InnovationNoise, LandmarkNoise, OdometryNoise,
    RoundRunner, Score, TuneError, TuneOptions, TuneReport, estimate_from_innovations, in_order,
    tune, tune_with,
};
