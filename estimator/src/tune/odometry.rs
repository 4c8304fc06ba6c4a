//! Step 3 of [`crate::tune`]: the odometry noise identified from the truth,
//! [`OdometryNoise`].
//!
//! # Step 3: odometry noise
//!
//! The odometry noise is model error (MRCLAM's odometry is the velocity *command*).
//! Over non-overlapping windows of `odometry_window_s`, the odometry is dead-reckoned
//! from the true pose at the window's start and compared with the true pose at its
//! end (Thrun, Burgard & Fox 2005, sec. 5.4: the motion error relative to the start
//! pose): along-track error `e_s` \[m\], the difference of the distances covered
//! (chords, so that a heading error does not leak into it at first order), and heading
//! error `e_θ` \[rad\].
//! The EKF adds `Δt² v_var` of along-track variance per step, `T Δt v_var` over a window
//! of length `T`, so `v_var = σ_s² / (T Δt)` and `om_var = σ_θ² / (T Δt)`, with σ the
//! robust scale `1.4826 MAD` (Rousseeuw & Croux 1993; 50 % breakdown) about the median
//! (the bias, reported). A window of about a second averages out the differencing
//! noise of the Vicon (per 50 Hz step it is as large as the motion) and captures the
//! short-term correlation of the command error; the per-step figures are reported too.

use geometry::wrap_angle;
use nalgebra::Vector3;
use serde::Serialize;

use super::robust::{median, robust_sigma};
use super::{TuneError, TuneOptions};
use crate::dataset::Dataset;
use crate::ekf::{Odometry, motion_model};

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

/// Step 3 of the module doc.
pub(crate) fn identify_odometry(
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
