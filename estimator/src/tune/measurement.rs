//! Step 4 of [`crate::tune`](mod@crate::tune): what the range is ([`RangeFit`]) and the range and bearing
//! noise of every landmark ([`LandmarkNoise`]), identified from the truth.
//!
//! # Step 4: the range, and the noise per landmark
//!
//! 1. **What the range is.** The measured range against the true Euclidean distance and
//!    against the true depth (the distance along the sensor's axis, [`crate::model`],
//!    "Range model"), each calibrated as `scale × distance + offset` by a robust line; the
//!    kind with the smaller robust spread of its calibrated residuals is the sensor's. On
//!    MRCLAM the depth wins by far: the camera reads range from the apparent size of a
//!    landmark, which gives the depth, so an off-axis landmark reads short by `r (1 - cos
//!    b)` (12 % at the edge of the view); as a Euclidean range that is a systematic error
//!    of up to 0.8 m, which the previous tune took for noise (σ 0.084 m) and outliers.
//! 2. **Noise per landmark.** Residual `z - h(x_true)` (bearing wrapped, range from the
//!    model of 1) of every observation at a valid, non-glitch truth sample: bias =
//!    median, σ = the 90 % quantile of `|residual - bias|` over Φ⁻¹(0.95) = 1.645 (σ for
//!    Gaussian noise; unmoved by up to 10 % of gross outliers; unlike 1.4826 MAD, also
//!    reported, it follows the shoulders of a core heavier-tailed than a Gaussian),
//!    outlier fraction = share beyond `outlier_sigmas` σ (0.27 % for Gaussian noise at
//!    3σ). `R = σ²` before steps 4.3 and 5: outliers do not inflate it (they are the
//!    gate's business) and neither do biases (a bias is reported; one that persists is
//!    step 4.3's). A landmark with fewer than [`MIN_OBSERVATIONS`] observations, or every
//!    landmark when the written scenario has one value for all, gets the pooled value.

use geometry::wrap_angle;
use nalgebra::Vector3;
use serde::Serialize;

use super::robust::{median, robust_sigma};
use super::{TuneError, TuneOptions};
use crate::dataset::Dataset;
use crate::model::{RangeKind, RangeModel};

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

/// One observation's residual against the truth, `z - h(x_true)` (bearing wrapped).
#[derive(Debug, Clone, Copy)]
pub(crate) struct Residual {
    /// Sample.
    pub(crate) k: usize,
    /// Landmark column.
    pub(crate) j: usize,
    /// Range residual \[m\].
    pub(crate) range_m: f64,
    /// Bearing residual \[rad\].
    pub(crate) bearing_rad: f64,
}

/// The residuals of every observation of `part` at a valid, non-glitch truth sample
/// (within `options.max_range_m`), under `range_model`.
pub(crate) fn residuals(
    dataset: &Dataset,
    part: std::ops::Range<usize>,
    glitches: &[bool],
    options: &TuneOptions,
    range_model: RangeModel,
) -> Vec<Residual> {
    let d = options.filter.lidar_offset_m;
    let mut residuals = Vec::new();
    for k in part {
        let Some(truth) = super::glitch_free(dataset, glitches, k) else {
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
            residuals.push(Residual {
                k,
                j,
                range_m: range_m - expected[0],
                bearing_rad: wrap_angle(bearing_rad - expected[1]),
            });
        }
    }
    residuals
}

/// What the range is, as step 4.1 found it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct RangeFit {
    /// The distance the range follows better.
    pub kind: RangeKind,
    /// `range = scale × distance + offset_m`.
    pub scale: f64,
    /// \[m\].
    pub offset_m: f64,
    /// 1.4826 MAD of the range residuals with the Euclidean range, uncalibrated \[m\].
    pub sigma_euclidean_raw_m: f64,
    /// The same, calibrated (its own scale and offset) \[m\].
    pub sigma_euclidean_m: f64,
    /// The same with the depth, calibrated \[m\].
    pub sigma_depth_m: f64,
}

impl RangeFit {
    /// The range model of the fit.
    pub fn model(&self) -> RangeModel {
        RangeModel {
            kind: self.kind,
            scale: self.scale,
            offset_m: self.offset_m,
        }
    }
}

/// Step 4.1 of the module doc: for the Euclidean range and the depth, the calibration
/// `scale × distance + offset` by Huber's M-estimate (`c = 1.345` robust σ, iterated), and
/// the kind whose calibrated residuals have the smaller 1.4826 MAD.
pub(crate) fn identify_range(
    dataset: &Dataset,
    part: std::ops::Range<usize>,
    glitches: &[bool],
    options: &TuneOptions,
) -> Result<RangeFit, TuneError> {
    let spread = |kind: RangeKind, calibration: Option<(f64, f64)>| {
        let model = RangeModel {
            kind,
            scale: 1.0,
            offset_m: 0.0,
        };
        let found = residuals(dataset, part.clone(), glitches, options, model);
        // The distance is the measurement minus its residual.
        let pairs: Vec<(f64, f64)> = found
            .iter()
            .filter_map(|r| {
                let range = dataset.range_m(r.k, r.j)?;
                Some((range - r.range_m, range))
            })
            .collect();
        let (scale, offset) = calibration.unwrap_or_else(|| huber_line(&pairs));
        let mut calibrated: Vec<f64> = pairs
            .iter()
            .map(|(distance, range)| range - (scale * distance + offset))
            .collect();
        (scale, offset, robust_sigma(&mut calibrated), pairs.len())
    };
    let (_, _, raw, n) = spread(RangeKind::Euclidean, Some((1.0, 0.0)));
    if n < MIN_OBSERVATIONS {
        return Err(TuneError::NoData {
            what: "landmark observations at valid truth",
        });
    }
    let euclidean = spread(RangeKind::Euclidean, None);
    let depth = spread(RangeKind::Depth, None);
    let (kind, (scale, offset_m, _, _)) = if depth.2 < euclidean.2 {
        (RangeKind::Depth, depth)
    } else {
        (RangeKind::Euclidean, euclidean)
    };
    Ok(RangeFit {
        kind,
        scale,
        offset_m,
        sigma_euclidean_raw_m: raw,
        sigma_euclidean_m: euclidean.2,
        sigma_depth_m: depth.2,
    })
}

/// `y = a x + b` by Huber's M-estimate (iteratively reweighted least squares, `c = 1.345`
/// times the residuals' 1.4826 MAD; Huber 1964), from the least-squares line; `(1, 0)`
/// when the points do not fix a line.
fn huber_line(points: &[(f64, f64)]) -> (f64, f64) {
    const C: f64 = 1.345;
    let weighted = |weights: &[f64]| {
        let (mut sw, mut sx, mut sy, mut sxx, mut sxy) = (0.0, 0.0, 0.0, 0.0, 0.0);
        for ((x, y), w) in points.iter().zip(weights) {
            sw += w;
            sx += w * x;
            sy += w * y;
            sxx += w * x * x;
            sxy += w * x * y;
        }
        let det = sw * sxx - sx * sx;
        (det.abs() > f64::EPSILON * sw * sxx).then(|| {
            let a = (sw * sxy - sx * sy) / det;
            (a, (sy - a * sx) / sw)
        })
    };
    let mut weights = vec![1.0; points.len()];
    let Some(mut line) = weighted(&weights) else {
        return (1.0, 0.0);
    };
    for _ in 0..20 {
        let mut residuals: Vec<f64> = points
            .iter()
            .map(|(x, y)| y - line.0 * x - line.1)
            .collect();
        let scale = robust_sigma(&mut residuals.clone()).max(f64::MIN_POSITIVE);
        for (w, r) in weights.iter_mut().zip(&mut residuals) {
            let u = r.abs() / (C * scale);
            *w = if u <= 1.0 { 1.0 } else { 1.0 / u };
        }
        match weighted(&weights) {
            Some(next) => line = next,
            None => break,
        }
    }
    line
}

/// Step 4.2 of the module doc: each landmark's noise from its residuals (`pool`: one for
/// all, the observation-weighted pooled residuals).
pub(crate) fn identify_landmarks(
    dataset: &Dataset,
    found: &[Residual],
    options: &TuneOptions,
    pool: bool,
) -> Result<Vec<LandmarkNoise>, TuneError> {
    let l = dataset.n_landmarks();
    let mut residuals: Vec<Vec<(f64, f64)>> = vec![Vec::new(); l];
    for r in found {
        residuals[r.j].push((r.range_m, r.bearing_rad));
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
            let own = (!pool && values.len() >= MIN_OBSERVATIONS).then(|| channel_noise(values, k));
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
