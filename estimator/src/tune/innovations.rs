//! Noise identification without truth: the covariance-matching estimate of `R` from
//! the filter's innovations, [`estimate_from_innovations`] and its result
//! ([`InnovationEstimate`], [`InnovationNoise`]).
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
//! `R` (a mean-NIS equation with both free has a curve of solutions, noise-tuning notes
//! section b); linearisation error and biases end up in `R`; and it runs without a
//! gate, since a gate would truncate the innovations it matches.

use geometry::{Pose, wrap_angle};
use nalgebra::{Matrix2, Vector2, Vector3};
use serde::Serialize;

use super::TuneError;
use super::measurement::MIN_OBSERVATIONS;
use super::robust::robust_sigma;
use crate::dataset::Dataset;
use crate::ekf::{Ekf, EkfParams, Gate, LandmarkObservation, Odometry};
use crate::replay::{ReplayConfig, ReplayError, ResolvedNoise};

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
    let mut noise = ResolvedNoise::of(&config.filter, l);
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

/// The innovation and predicted measurement covariance of one observation.
struct InnovationSample {
    nu: Vector2<f64>,
    hph: Matrix2<f64>,
}

struct InnovationPass {
    by_landmark: Vec<Vec<InnovationSample>>,
    nis_mean: Option<f64>,
}

/// One ungated run of the filter over `dataset` recording every innovation (the section's
/// filter otherwise: P0, range model, odometry model; no scale state or correlated noise,
/// whose covariance the subtraction does not know).
fn innovation_pass(
    dataset: &Dataset,
    config: &ReplayConfig,
    noise: &ResolvedNoise,
    initial: Pose,
) -> InnovationPass {
    let filter = &config.filter;
    let params = EkfParams {
        v_var: noise.v_var,
        om_var: noise.om_var,
        lidar_offset_m: filter.lidar_offset_m,
        gate: Gate::Off,
    };
    let range_model = filter.range.model();
    let landmarks = noise.landmarks(dataset);
    let mut ekf = Ekf::new(initial, filter.initial_covariance_matrix(), params)
        .with_range_model(range_model)
        .with_turn_rate_scale(filter.odometry.turn_rate_scale);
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
            if config.max_range_m.is_some_and(|max| range_m > max) {
                continue;
            }
            let pose = ekf.pose();
            let state = Vector3::new(pose.x, pose.y, pose.heading);
            let position = landmarks[j].position;
            let Some((expected, h)) = range_model.measure(&state, position, filter.lidar_offset_m)
            else {
                continue;
            };
            let nu = Vector2::new(range_m - expected[0], wrap_angle(bearing_rad - expected[1]));
            let hph = h * ekf.covariance() * h.transpose();
            let observation = LandmarkObservation {
                landmark_id: landmarks[j].id,
                range_m,
                bearing_rad,
            };
            if let crate::ekf::CorrectionOutcome::Accepted { nis, .. } =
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
