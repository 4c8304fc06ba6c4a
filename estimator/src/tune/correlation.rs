//! Step 4.3 of [`crate::tune`](mod@crate::tune): how long the measurement errors persist, and what they
//! share, [`Correlation`].
//!
//! # Step 4.3: errors that persist
//!
//! The residuals `z - h(x_true)`, standardised (the median of all off, divided by their
//! robust σ, clipped at ±3 so that an outlier does not dominate a product; not by each
//! landmark's own, whose lasting bias is an error that persists too), are correlated over
//! pairs of observations `Δt` apart: `ρ(Δt) = Σ eᵢ eⱼ / √(Σ eᵢ² Σ eⱼ²)` over the pairs
//! whose lag falls in a bin ([`LAG_BINS_S`]): for the range, pairs of observations of one
//! landmark; for the bearing, pairs of observations of two different landmarks (at the
//! same sample too). A white error has `ρ = 0` at every lag; a first-order Gauss-Markov
//! error of share `f` of the variance has `ρ(Δt) = f exp(-Δt/τ)`. `f` (range and bearing
//! each) and a common `τ` are fitted by least squares over the bins with 30 pairs or more:
//! `τ` on a log grid from 0.2 to 200 s, `f` in closed form for each. The filter then takes
//! `f σ²` as the correlated error (each landmark's range error; one bearing error for all
//! landmarks, [`crate::model_config::CorrelatedNoiseConfig`]) and `(1 - f) σ²` as the white.
//!
//! On MRCLAM robot 1, with the depth range of step 4.1: the range errors of one landmark
//! are correlated 0.6 for observations 0.2-0.5 s apart and still 0.4 at 2-5 s, but not
//! across landmarks (|ρ| < 0.05); the bearing errors of *different* landmarks seen at the
//! same sample are correlated 0.92, 0.6 a second apart: the bearing error is one error for
//! all landmarks at once, a heading error the measurements cannot tell from a true one
//! (the camera's yaw against the truth's heading axis, wandering by a few hundredths of a
//! radian). A filter that takes it as white per landmark follows it with its heading while
//! its `P` shrinks: NEES too large, NIS too small, and no `Q` or `R` fixes both.

use serde::Serialize;

use super::measurement::Residual;
use super::robust::{median, robust_sigma};

/// The lag bins of the correlation \[s\]: `[0, 0.1)` (in effect the same sample), `[0.1,
/// 0.5)`, …, `[20, 40)`.
pub const LAG_BINS_S: [f64; 9] = [0.0, 0.1, 0.5, 1.0, 2.0, 5.0, 10.0, 20.0, 40.0];

/// Fewest pairs a bin needs to enter the fit.
const MIN_PAIRS: usize = 30;

/// Shares below this count as white noise (no correlated part).
pub const MIN_SHARE: f64 = 0.1;

/// The residuals' correlation over time and the Gauss-Markov fit of step 4.3.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Correlation {
    /// Share of the range error's variance that persists at each landmark (0 when below
    /// [`MIN_SHARE`]).
    pub range_share: f64,
    /// Share of the bearing error's variance all landmarks share and that persists.
    pub bearing_share: f64,
    /// Their correlation time \[s\].
    pub time_constant_s: f64,
    /// Per lag bin: `(lag bin's start [s], ρ range (one landmark), pairs, ρ bearing (two
    /// landmarks), pairs)`.
    pub bins: Vec<(f64, f64, usize, f64, usize)>,
}

/// Step 4.3 of the module doc; `t` the dataset's times.
pub(crate) fn correlation(residuals: &[Residual], t: &[f64]) -> Correlation {
    // `residuals` are in sample order, so each observation's partners follow it.
    // Standardised by the pooled median and robust σ, not each landmark's own: a landmark's
    // lasting bias (a map error) is an error that persists too.
    let standard = |pick: fn(&Residual) -> f64| {
        let mut values: Vec<f64> = residuals.iter().map(pick).collect();
        let centre = median(&mut values.clone());
        let sigma = robust_sigma(&mut values).max(f64::MIN_POSITIVE);
        move |r: &Residual| ((pick(r) - centre) / sigma).clamp(-3.0, 3.0)
    };
    let (range_of, bearing_of) = (standard(|r| r.range_m), standard(|r| r.bearing_rad));
    let observations: Vec<(f64, usize, f64, f64)> = residuals
        .iter()
        .map(|r| (t[r.k], r.j, range_of(r), bearing_of(r)))
        .collect();
    let bins = LAG_BINS_S.len() - 1;
    let bin_of = |lag: f64| (0..bins).find(|&b| lag >= LAG_BINS_S[b] && lag < LAG_BINS_S[b + 1]);
    // Per bin and channel: Σ lag, Σ eᵢeⱼ, Σ eᵢ², Σ eⱼ², pairs.
    let mut range = vec![[0.0_f64; 5]; bins];
    let mut bearing = vec![[0.0_f64; 5]; bins];
    for (i, a) in observations.iter().enumerate() {
        for b in &observations[i + 1..] {
            let lag = b.0 - a.0;
            let Some(bin) = bin_of(lag) else {
                break;
            };
            let (sums, x, y) = if a.1 == b.1 {
                (&mut range[bin], a.2, b.2)
            } else {
                (&mut bearing[bin], a.3, b.3)
            };
            sums[0] += lag;
            sums[1] += x * y;
            sums[2] += x * x;
            sums[3] += y * y;
            sums[4] += 1.0;
        }
    }
    let rho = |s: &[f64; 5]| {
        if s[2] > 0.0 && s[3] > 0.0 {
            s[1] / (s[2] * s[3]).sqrt()
        } else {
            0.0
        }
    };
    let table: Vec<(f64, f64, usize, f64, usize)> = (0..bins)
        .map(|b| {
            (
                LAG_BINS_S[b],
                rho(&range[b]),
                range[b][4] as usize,
                rho(&bearing[b]),
                bearing[b][4] as usize,
            )
        })
        .filter(|bin| bin.2 + bin.4 > 0)
        .collect();
    // `(mean lag, ρ)` of the bins with enough pairs, per channel.
    let points = |sums: &[[f64; 5]]| -> Vec<(f64, f64)> {
        sums.iter()
            .filter(|s| s[4] >= MIN_PAIRS as f64)
            .map(|s| (s[0] / s[4], rho(s)))
            .collect()
    };
    let (range_points, bearing_points) = (points(&range), points(&bearing));
    // f for one τ in closed form, clamped to [0, 1], and the squared error.
    let share = |tau: f64, points: &[(f64, f64)]| {
        let (gy, gg) = points.iter().fold((0.0, 0.0), |(gy, gg), (lag, rho)| {
            let g = (-lag / tau).exp();
            (gy + g * rho, gg + g * g)
        });
        let f = if gg > 0.0 {
            (gy / gg).clamp(0.0, 1.0)
        } else {
            0.0
        };
        let error: f64 = points
            .iter()
            .map(|(lag, rho)| (rho - f * (-lag / tau).exp()).powi(2))
            .sum();
        (f, error)
    };
    let mut best = (f64::INFINITY, 0.0, 0.0, 10.0);
    for i in 0..=60 {
        let tau = 0.2 * 1000_f64.powf(i as f64 / 60.0);
        let (f_r, e_r) = share(tau, &range_points);
        let (f_b, e_b) = share(tau, &bearing_points);
        if e_r + e_b < best.0 {
            best = (e_r + e_b, f_r, f_b, tau);
        }
    }
    let (_, range_share, bearing_share, time_constant_s) = best;
    let or_white = |f: f64| if f < MIN_SHARE { 0.0 } else { f };
    Correlation {
        range_share: or_white(range_share),
        bearing_share: or_white(bearing_share),
        time_constant_s,
        bins: table,
    }
}
