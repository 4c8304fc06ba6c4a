//! What a replay measured: [`ReplayReport`] (serialised as the report's JSON), the
//! fractions within 3σ ([`Within3Sigma`]), the estimate at every recorded sample
//! ([`EstimateRecord`], the trajectory the caller writes), what became of every
//! observation ([`ObservationRecord`], for the recording) and the estimator's divergences
//! and re-initialisations ([`ReplayEvent`]).

use geometry::Pose;
use nalgebra::Matrix3;
use serde::Serialize;

use super::ResolvedNoise;
use crate::consistency::NisVerdict;
use crate::ekf::Gate;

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
    /// Samples with valid truth (the x and y figures are over these).
    pub truth_samples: u64,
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
    /// Samples with truth whose true heading is a glitch ([`crate::truth_glitches`]): left
    /// out of the heading figures and the NEES, scored for x and y.
    pub heading_glitches: u64,
    /// Mean NIS of accepted observations (2 dof: 2 for a consistent filter without a
    /// hard gate, the truncated mean under one; see `nis_verdict`).
    pub nis_mean: Option<f64>,
    /// Mean NIS of every usable observation, gated ones included (2 if consistent).
    pub nis_mean_all: Option<f64>,
    /// The one-run NIS test of the accepted observations under this gate.
    pub nis_verdict: Option<NisVerdict>,
    /// Mean NEES over valid-truth samples (3 dof: 3 for a consistent filter).
    pub nees_mean: Option<f64>,
    /// What NEES and NIS say together, in words, when they disagree
    /// ([`crate::consistency::what_disagreement_means`]).
    pub consistency: Option<String>,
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
    /// Steps whose odometry the recorded filter had lost and held (`odometry_held`).
    pub odometry_held: u64,
    /// Times the divergence monitor declared the filter diverged.
    pub divergences: u64,
    /// Times the filter was re-initialised from one scan after a divergence.
    pub reinitialisations: u64,
    /// Relocalisation fixes refused as untrustworthy.
    pub fixes_refused: u64,
    /// Each divergence, re-initialisation, refused fix and stand-down, in order.
    pub events: Vec<ReplayEvent>,
    /// The noise the replay used.
    pub noise: ResolvedNoise,
    /// The gate: a probability, or `"off"`.
    pub gate: Gate,
    /// The estimate at every recorded sample (not serialised).
    #[serde(skip)]
    pub trajectory: Vec<EstimateRecord>,
    /// Every usable observation, gated ones included, in the order fused (not
    /// serialised; their NIS is what `nis_mean_all` averages).
    #[serde(skip)]
    pub observations: Vec<ObservationRecord>,
}

/// Something the estimator did at one sample besides predicting and correcting.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ReplayEvent {
    /// The sample (0-based row of the dataset).
    pub sample: usize,
    /// Its time \[s\].
    pub t: f64,
    /// What happened.
    pub kind: ReplayEventKind,
}

/// What a [`ReplayEvent`] was.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ReplayEventKind {
    /// The divergence monitor declared divergence.
    DivergenceDeclared,
    /// The filter restarted from a pose fixed by this sample's scan.
    Reinitialised,
    /// A fix from this sample's scan was refused as untrustworthy.
    FixRefused,
    /// The divergence was withdrawn: the filter found its way back by itself.
    StoodDown,
}

impl ReplayEventKind {
    /// In words, for tables and logs.
    pub fn describe(self) -> &'static str {
        match self {
            Self::DivergenceDeclared => "divergence declared",
            Self::Reinitialised => "re-initialised from the scan",
            Self::FixRefused => "relocalisation fix refused",
            Self::StoodDown => "divergence withdrawn (the filter recovered by itself)",
        }
    }
}

/// One usable observation as the replay fused it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ObservationRecord {
    /// The sample (row of the dataset) it belongs to.
    pub sample: usize,
    /// The landmark's 0-based column.
    pub landmark: usize,
    /// Its NIS before any inflation.
    pub nis: f64,
    /// What the gate did with it.
    pub fate: ObservationFate,
}

/// What the gate did with an observation.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ObservationFate {
    /// Fused as it was.
    Accepted,
    /// Fused with an inflated covariance (the soft gate).
    Inflated,
    /// Rejected.
    Gated,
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

impl EstimateRecord {
    /// The estimated pose.
    pub fn pose(&self) -> Pose {
        Pose::new(self.x, self.y, self.heading)
    }

    /// The covariance of (x, y, heading).
    pub fn covariance(&self) -> Matrix3<f64> {
        Matrix3::new(
            self.var_x,
            self.cov_xy,
            self.cov_x_heading,
            self.cov_xy,
            self.var_y,
            self.cov_y_heading,
            self.cov_x_heading,
            self.cov_y_heading,
            self.var_heading,
        )
    }
}
