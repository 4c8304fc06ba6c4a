//! Step 3 of [`crate::tune`](mod@crate::tune): the odometry identified from the truth, [`OdometryNoise`]:
//! how late the robot follows it, how much it turns per unit of it, and its noise.
//!
//! # Step 3: odometry
//!
//! The odometry error is model error (MRCLAM's odometry is the velocity *command*).
//! Over non-overlapping windows of `odometry_window_s`, the odometry is dead-reckoned
//! from the true pose at the window's start and compared with the true pose at its
//! end (Thrun, Burgard & Fox 2005, sec. 5.4: the motion error relative to the start
//! pose): along-track error `e_s` \[m\], the difference of the distances covered
//! (chords, so that a heading error does not leak into it at first order), and heading
//! error `e_θ` \[rad\].
//!
//! 1. **Delay.** A velocity command is followed late (the motor controllers' latency).
//!    The delay `τ` is the one of `0, Δt, …, `[`MAX_DELAY_S`] that dead-reckons the
//!    windows best: the smallest sum of the robust spreads of `e_θ` and `e_s`, each
//!    relative to its spread without a delay. On MRCLAM robot 1: 0.2 s (the spread of
//!    the heading errors falls by a fifth).
//! 2. **Turn-rate scale.** With the delay, over the windows that clearly turn (by more
//!    than 3 robust σ of the heading errors), the sum of the true turns over the sum of the
//!    odometry's turns (`Σ ω Δt`), both in the turn's direction. Which turn picks the
//!    windows depends on which is noisy: a velocity command is exact (it holds its value
//!    for many steps), so the command picks them; a gyro's reading jitters from step to
//!    step, so the truth picks them. Picking by the noisy one, or fitting a slope on it,
//!    biases the scale towards 0. MRCLAM's robot turns about 7 % less than it is told.
//! 3. **Noise.** With both, the EKF adds `Δt² v_var` of along-track variance per step,
//!    `T Δt v_var` over a window of length `T`, so `v_var = σ_s² / (T Δt)` and
//!    `om_var = σ_θ² / (T Δt)`, with σ the robust scale `1.4826 MAD` (Rousseeuw & Croux
//!    1993; 50 % breakdown) about the median (the bias, reported). A window of about a
//!    second averages out the differencing noise of the Vicon (per 50 Hz step it is as
//!    large as the motion) and captures the short-term correlation of the command error;
//!    the per-step figures are reported too.

use geometry::wrap_angle;
use nalgebra::Vector3;
use serde::Serialize;

use super::robust::{median, robust_sigma};
use super::{TuneError, TuneOptions};
use crate::dataset::Dataset;
use crate::ekf::{Odometry, motion_model};

/// The longest odometry delay step 3 tries \[s\].
pub const MAX_DELAY_S: f64 = 1.0;

/// Fewest clearly turning windows step 3.2 needs for a turn-rate scale.
pub const MIN_TURNING_WINDOWS: usize = 20;

/// The odometry identified (its noise before the inflation α of step 5).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct OdometryNoise {
    /// Windows used.
    pub windows: usize,
    /// Windows left out (an end point without valid truth or on a heading glitch).
    pub windows_excluded: usize,
    /// Window length \[s\].
    pub window_s: f64,
    /// How late the robot follows the odometry \[s\] (step 3.1).
    pub delay_s: f64,
    /// Robust spread of the windows' heading errors without a delay and with it \[rad\].
    pub heading_sigma_undelayed_rad: f64,
    /// The same with the delay \[rad\].
    pub heading_sigma_delayed_rad: f64,
    /// The true turn per unit of odometry turn (step 3.2).
    pub turn_rate_scale: f64,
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
    /// The time step of the data (the median) \[s\].
    pub dt_s: f64,
}

/// How the odometry is applied in a dead-reckoning window.
#[derive(Debug, Clone, Copy)]
struct Applied {
    delay_steps: usize,
    turn_rate_scale: f64,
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
    let errors = |applied: Applied, steps: usize| {
        window_errors(dataset, part.clone(), glitches, steps, applied)
    };
    let plain = Applied {
        delay_steps: 0,
        turn_rate_scale: 1.0,
    };
    let spreads = |errors: &WindowErrors| {
        let pick = |i: usize| errors.errors.iter().map(|e| e[i]).collect::<Vec<f64>>();
        (robust_sigma(&mut pick(0)), robust_sigma(&mut pick(1)))
    };
    let undelayed = errors(plain, window_steps);
    if undelayed.errors.len() < 10 {
        return Err(TuneError::NoData {
            what: "odometry windows with valid truth",
        });
    }
    let (sigma_s0, sigma_h0) = spreads(&undelayed);
    // 3.1: the delay of the smallest relative spread (the first of equals).
    let max_delay = (MAX_DELAY_S / dt).round() as usize;
    let relative = |delay_steps: usize| {
        let (s, h) = spreads(&errors(
            Applied {
                delay_steps,
                ..plain
            },
            window_steps,
        ));
        s / sigma_s0.max(f64::MIN_POSITIVE) + h / sigma_h0.max(f64::MIN_POSITIVE)
    };
    let mut delay_steps = 0;
    let mut best = relative(0);
    for steps in 1..=max_delay {
        let cost = relative(steps);
        if cost < best {
            (best, delay_steps) = (cost, steps);
        }
    }
    // 3.2: the turn-rate scale with that delay.
    let delayed = Applied {
        delay_steps,
        ..plain
    };
    let jitter = odometry_noise_var(dataset, part.clone(), window_steps, dt);
    let turn_rate_scale = turn_rate_scale(&errors(delayed, window_steps), jitter);
    let applied = Applied {
        delay_steps,
        turn_rate_scale,
    };
    // 3.3: the noise with both.
    let per_window = errors(applied, window_steps);
    let per_step = errors(applied, 1);
    if per_window.errors.len() < 10 || per_step.errors.len() < 10 {
        return Err(TuneError::NoData {
            what: "odometry windows with valid truth",
        });
    }
    let window_s = window_steps as f64 * dt;
    let spread = |errors: &[[f64; 4]], length_s: f64| {
        let mut along: Vec<f64> = errors.iter().map(|e| e[0]).collect();
        let mut heading: Vec<f64> = errors.iter().map(|e| e[1]).collect();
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
        .filter(|e| (e[0] - bias_s).abs() > k * sigma_s || (e[1] - bias_h).abs() > k * sigma_h)
        .count();
    let floor = |var: f64| var.max(1e-12);
    Ok(OdometryNoise {
        windows: per_window.errors.len(),
        windows_excluded: per_window.excluded,
        window_s,
        delay_s: delay_steps as f64 * dt,
        heading_sigma_undelayed_rad: sigma_h0,
        heading_sigma_delayed_rad: spreads(&errors(delayed, window_steps)).1,
        turn_rate_scale,
        along_track_bias_m: bias_s,
        heading_bias_rad: bias_h,
        v_var: floor(sigma_s * sigma_s / scale),
        om_var: floor(sigma_h * sigma_h / scale),
        v_var_per_step: floor(step_s * step_s / step_scale),
        om_var_per_step: floor(step_h * step_h / step_scale),
        outlier_fraction: outliers as f64 / per_window.errors.len() as f64,
        dt_s: dt,
    })
}

/// The true turn per unit of odometry turn (module doc, step 3.2): over the windows that
/// clearly turn (by more than 3 robust σ of the windows' heading errors), the sum of the
/// true turns in the odometry's direction over the odometry's turns. Which turn picks the
/// windows depends on where the noise is: a velocity command is exact and the robot's
/// response noisy, so the command picks them; a gyro's reading is noisy, so the truth picks
/// them (picking by the noisy one would bias the scale towards 0). `odometry_noise_var` is
/// the odometry's own noise per window (from its step-to-step jitter): when it is at least
/// half the windows' heading error variance the odometry is the noisy one. 1 with fewer
/// than [`MIN_TURNING_WINDOWS`] such windows.
fn turn_rate_scale(errors: &WindowErrors, odometry_noise_var: f64) -> f64 {
    let mut heading_errors: Vec<f64> = errors.errors.iter().map(|e| e[1]).collect();
    let sigma = robust_sigma(&mut heading_errors);
    let by_truth = odometry_noise_var >= 0.5 * sigma * sigma;
    let turning: Vec<(f64, f64)> = errors
        .errors
        .iter()
        .filter(|e| (if by_truth { e[3] } else { e[2] }).abs() > 3.0 * sigma)
        .map(|e| (e[2], e[3]))
        .collect();
    if turning.len() < MIN_TURNING_WINDOWS {
        return 1.0;
    }
    let (odometry, truth) = turning
        .iter()
        .fold((0.0, 0.0), |(odometry, truth), (a, b)| {
            let direction = if by_truth { b.signum() } else { a.signum() };
            (odometry + a * direction, truth + b * direction)
        });
    let scale = truth / odometry;
    if scale.is_finite() && scale > 0.0 {
        scale
    } else {
        1.0
    }
}

/// The variance the odometry turn rate's own noise adds to the turn of a window of
/// `window_steps` steps of `dt`: its white noise's variance from the step-to-step
/// differences (`(1.4826 MAD)² / 2`), times `window_steps dt²`. About 0 for a velocity
/// command, which holds its value for many steps.
fn odometry_noise_var(
    dataset: &Dataset,
    part: std::ops::Range<usize>,
    window_steps: usize,
    dt: f64,
) -> f64 {
    let om = &dataset.omega_radps()[part];
    let mut differences: Vec<f64> = om.windows(2).map(|w| w[1] - w[0]).collect();
    let sigma = robust_sigma(&mut differences);
    0.5 * sigma * sigma * window_steps as f64 * dt * dt
}

/// Per window: along-track and heading errors of dead reckoning, the odometry's turn and
/// the true turn over it.
struct WindowErrors {
    errors: Vec<[f64; 4]>,
    excluded: usize,
}

fn window_errors(
    dataset: &Dataset,
    part: std::ops::Range<usize>,
    glitches: &[bool],
    window_steps: usize,
    applied: Applied,
) -> WindowErrors {
    let (t, v, om) = (dataset.t_s(), dataset.v_mps(), dataset.omega_radps());
    let clean = |k: usize| super::glitch_free(dataset, glitches, k);
    let mut errors = Vec::new();
    let mut excluded = 0;
    let mut start = part.start;
    while start + window_steps < part.end {
        let end = start + window_steps;
        match (clean(start), clean(end)) {
            (Some(from), Some(to)) => {
                let mut state = Vector3::new(from.x, from.y, from.heading);
                let mut turn = 0.0;
                for k in start..end {
                    let input = k.saturating_sub(applied.delay_steps);
                    let odometry = Odometry {
                        v_mps: v[input],
                        omega_radps: applied.turn_rate_scale * om[input],
                    };
                    turn += om[input] * (t[k + 1] - t[k]);
                    state = motion_model(&state, &odometry, t[k + 1] - t[k]);
                }
                // Distance covered (chord), so that a heading error does not leak into
                // the along-track error at first order.
                let chord = |x: f64, y: f64| (x - from.x).hypot(y - from.y);
                errors.push([
                    chord(state[0], state[1]) - chord(to.x, to.y),
                    wrap_angle(state[2] - to.heading),
                    turn,
                    wrap_angle(to.heading - from.heading),
                ]);
            }
            _ => excluded += 1,
        }
        start = end;
    }
    WindowErrors { errors, excluded }
}
