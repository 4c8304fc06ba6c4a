//! Step 4 of [`crate::tune`]: the range and bearing noise of every landmark identified
//! from the truth, [`LandmarkNoise`].
//!
//! # Step 4: range and bearing noise per landmark
//!
//! Residual `z - h(x_true)` (bearing wrapped) of every observation at a valid,
//! non-glitch truth sample: bias = median, σ = the 90 % quantile of `|residual - bias|`
//! over Φ⁻¹(0.95) = 1.645 (σ for Gaussian noise; unmoved by up to 10 % of gross
//! outliers, such as MRCLAM's 1-4 % of ranges off by more than 0.5 m; unlike 1.4826
//! MAD, also reported, it follows the shoulders of a core heavier-tailed than a
//! Gaussian: MRCLAM's bearing residuals have their 75 % quantile at 2.05 MAD-σ, a
//! Gaussian at 1.15), outlier fraction = share beyond
//! `outlier_sigmas` σ (0.27 % for Gaussian noise at 3σ). `R = σ²` before step 5:
//! outliers do not inflate it (they are the gate's business) and neither do biases
//! (the filter has no bias state, so a bias is reported, not absorbed: see its size
//! against σ; subtracting the tuning half's biases did not help the held-out half of
//! MRCLAM, they drift). A landmark with fewer than [`MIN_OBSERVATIONS`] observations
//! gets the pooled value of all landmarks.

use geometry::wrap_angle;
use nalgebra::Vector3;
use serde::Serialize;

use super::robust::{median, robust_sigma};
use super::{TuneError, TuneOptions};
use crate::dataset::Dataset;

/// Fewer observations of a landmark than this, and it gets the pooled noise.
pub const MIN_OBSERVATIONS: usize = 20;

/// The quantile of `|residual - bias|` the measurement σ is read from (module doc, step 4).
pub const SIGMA_QUANTILE: f64 = 0.9;

/// `Φ⁻¹(0.95)`: the 90 % quantile of `|x|` for a standard Gaussian.
const SIGMA_QUANTILE_Z: f64 = 1.644_853_626_951_472;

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

/// Step 4 of the module doc.
pub(crate) fn identify_landmarks(
    dataset: &Dataset,
    part: std::ops::Range<usize>,
    glitches: &[bool],
    options: &TuneOptions,
) -> Result<Vec<LandmarkNoise>, TuneError> {
    let l = dataset.n_landmarks();
    let range_model = options.filter.range.model();
    let d = options.filter.lidar_offset_m;
    let mut residuals: Vec<Vec<(f64, f64)>> = vec![Vec::new(); l];
    for k in part {
        let Some(truth) = dataset.truth(k).filter(|_| !glitches[k]) else {
            continue;
        };
        let state = Vector3::new(truth.x, truth.y, truth.heading);
        for (j, range_m, bearing_rad) in dataset.observations(k) {
            if options.max_range_m.is_some_and(|max| range_m > max) {
                continue;
            }
            let Some((expected, _)) = range_model.measure(&state, dataset.landmarks()[j], d) else {
                continue;
            };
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
