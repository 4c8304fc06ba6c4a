//! Step 4.4 of [`crate::tune`](mod@crate::tune): the checks of the errors the filter does not model,
//! [`RemainingErrors`]: the landmark map against what the scans imply, a time offset
//! between the scans and the truth, and the truth's own heading against the robot's
//! direction of travel. They are reported, not written: each says how large an error of
//! that kind the data shows, so that a filter that still misses both NEES and NIS can be
//! told which one stops it.
//!
//! # Step 4.4: what the filter does not model
//!
//! - **Map.** For each landmark with 20 or more observations, the position that explains
//!   its residuals best: one Gauss-Newton step of `Σ Hₗᵀ W Hₗ Δl = Σ Hₗᵀ W e` from the
//!   surveyed position (`Hₗ = ∂h/∂l`, `W` the inverse of the pooled robust variances, the
//!   residuals clipped at 3 robust σ). The median and largest `|Δl|` are reported: a map
//!   error is a correlated error that never decays.
//! - **Time offset.** The bearing residuals against the rate of the true bearing: a scan
//!   taken `δ` before its time stamp has `e_b ≈ -δ ḃ`, so `δ = -Σ e_b ḃ / Σ ḃ²` (the
//!   residuals clipped as above; `ḃ` by central differences of the truth).
//! - **Truth heading.** Over windows of about a second in which the robot drives straight
//!   (the true heading turns by less than 0.05 rad and the robot covers 5 cm or more),
//!   the median of the direction of travel minus the true heading: the offset of the
//!   truth's heading axis from the robot's, which no filter can see (the filter's heading
//!   is the direction it drives in and its sensor's axis).

use geometry::wrap_angle;
use nalgebra::{Matrix2, Vector2, Vector3};
use serde::Serialize;

use super::measurement::{MIN_OBSERVATIONS, Residual};
use super::robust::{median, robust_sigma};
use super::{TuneOptions, glitch_free};
use crate::dataset::Dataset;
use crate::model::RangeModel;

/// Straight windows turn less than this \[rad\].
const STRAIGHT_RAD: f64 = 0.05;

/// Straight windows cover at least this \[m\].
const STRAIGHT_MIN_M: f64 = 0.05;

/// What step 4.4 found.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RemainingErrors {
    /// Per landmark with enough observations: the offset `Δl` of the position its scans
    /// imply from the surveyed one \[m\] (landmark 1 first; `None` for too few).
    pub map_offsets_m: Vec<Option<[f64; 2]>>,
    /// The median of `|Δl|` over those landmarks \[m\].
    pub map_offset_median_m: f64,
    /// The largest `|Δl|` \[m\] and its landmark (1-based).
    pub map_offset_max: (f64, usize),
    /// How much earlier than their time stamps the scans were taken \[s\].
    pub scan_time_offset_s: f64,
    /// Median direction of travel minus true heading on straight windows \[rad\].
    pub truth_heading_offset_rad: f64,
    /// Straight windows it is the median of.
    pub straight_windows: usize,
}

/// Step 4.4 of the module doc, with `range_model` for the scans and `residuals` under it.
pub(crate) fn remaining_errors(
    dataset: &Dataset,
    part: std::ops::Range<usize>,
    glitches: &[bool],
    options: &TuneOptions,
    range_model: RangeModel,
    residuals: &[Residual],
) -> RemainingErrors {
    let d = options.filter.lidar_offset_m;
    let mut range: Vec<f64> = residuals.iter().map(|r| r.range_m).collect();
    let mut bearing: Vec<f64> = residuals.iter().map(|r| r.bearing_rad).collect();
    let (centre_r, centre_b) = (median(&mut range.clone()), median(&mut bearing.clone()));
    let sigma_r = robust_sigma(&mut range).max(1e-6);
    let sigma_b = robust_sigma(&mut bearing).max(1e-6);
    let clip =
        |e: f64, centre: f64, sigma: f64| centre + (e - centre).clamp(-3.0 * sigma, 3.0 * sigma);
    let w = Matrix2::new(
        1.0 / (sigma_r * sigma_r),
        0.0,
        0.0,
        1.0 / (sigma_b * sigma_b),
    );
    let l = dataset.n_landmarks();
    let mut normal = vec![(Matrix2::<f64>::zeros(), Vector2::<f64>::zeros(), 0_usize); l];
    let mut rate_sums = (0.0, 0.0);
    let t = dataset.t_s();
    let bearing_at = |k: usize, j: usize| {
        let truth = dataset.truth(k).filter(|_| !glitches[k])?;
        let state = Vector3::new(truth.x, truth.y, truth.heading);
        range_model
            .measure(&state, dataset.landmarks()[j], d)
            .map(|(z, _)| z[1])
    };
    for r in residuals {
        let Some(truth) = dataset.truth(r.k) else {
            continue;
        };
        let state = Vector3::new(truth.x, truth.y, truth.heading);
        let Some((_, h)) = range_model.measure(&state, dataset.landmarks()[r.j], d) else {
            continue;
        };
        // h depends on the landmark through the sensor-to-landmark vector: ∂h/∂l = -∂h/∂(x, y).
        let h_l = -h.fixed_view::<2, 2>(0, 0).into_owned();
        let e = Vector2::new(
            clip(r.range_m, centre_r, sigma_r),
            clip(r.bearing_rad, centre_b, sigma_b),
        );
        let entry = &mut normal[r.j];
        entry.0 += h_l.transpose() * w * h_l;
        entry.1 += h_l.transpose() * w * e;
        entry.2 += 1;
        if r.k > part.start
            && r.k + 1 < part.end
            && let (Some(before), Some(after)) =
                (bearing_at(r.k - 1, r.j), bearing_at(r.k + 1, r.j))
        {
            let rate = wrap_angle(after - before) / (t[r.k + 1] - t[r.k - 1]);
            let e_b = clip(r.bearing_rad, centre_b, sigma_b) - centre_b;
            rate_sums.0 += e_b * rate;
            rate_sums.1 += rate * rate;
        }
    }
    let map_offsets_m: Vec<Option<[f64; 2]>> = normal
        .iter()
        .map(|(a, b, n)| {
            if *n < MIN_OBSERVATIONS {
                return None;
            }
            let delta = a.try_inverse()? * b;
            delta
                .iter()
                .all(|v| v.is_finite())
                .then(|| [delta[0], delta[1]])
        })
        .collect();
    let mut sizes: Vec<(f64, usize)> = map_offsets_m
        .iter()
        .enumerate()
        .filter_map(|(j, o)| o.map(|[x, y]| (x.hypot(y), j + 1)))
        .collect();
    let map_offset_max = sizes
        .iter()
        .copied()
        .fold((0.0, 0), |best, s| if s.0 > best.0 { s } else { best });
    let map_offset_median_m = median(&mut sizes.iter_mut().map(|s| s.0).collect::<Vec<_>>());
    let (straight, straight_windows) = straight_heading_offset(dataset, part, glitches, options);
    RemainingErrors {
        map_offsets_m,
        map_offset_median_m,
        map_offset_max,
        scan_time_offset_s: if rate_sums.1 > 0.0 {
            -rate_sums.0 / rate_sums.1
        } else {
            0.0
        },
        truth_heading_offset_rad: straight,
        straight_windows,
    }
}

/// The median direction of travel minus true heading over straight windows of
/// `options.odometry_window_s`, and how many there were.
fn straight_heading_offset(
    dataset: &Dataset,
    part: std::ops::Range<usize>,
    glitches: &[bool],
    options: &TuneOptions,
) -> (f64, usize) {
    let t = dataset.t_s();
    let dt = (t[part.end - 1] - t[part.start]) / (part.len().max(2) - 1) as f64;
    let steps = ((options.odometry_window_s / dt).round() as usize).max(1);
    let mut offsets = Vec::new();
    let mut start = part.start;
    while start + steps < part.end {
        let end = start + steps;
        if let (Some(from), Some(to)) = (
            glitch_free(dataset, glitches, start),
            glitch_free(dataset, glitches, end),
        ) {
            let turned = wrap_angle(to.heading - from.heading);
            let (dx, dy) = (to.x - from.x, to.y - from.y);
            if turned.abs() < STRAIGHT_RAD && dx.hypot(dy) >= STRAIGHT_MIN_M {
                let heading = from.heading + 0.5 * turned;
                offsets.push(wrap_angle(dy.atan2(dx) - heading));
            }
        }
        start = end;
    }
    let n = offsets.len();
    (if n > 0 { median(&mut offsets) } else { 0.0 }, n)
}
