//! Step 5 of [`crate::tune`]: the consistency-driven inflation of the identified noise,
//! [`Inflation`].
//!
//! # Step 5: consistency
//!
//! `Q = α diag(v_var, γ om_var)`, `R = diag(β_r σ_r², β_b σ_b²)`. For any
//! `(γ, β_r, β_b)`, α is chosen by bisection on `log α` so that the mean NEES (3 dof)
//! of a replay of the tuning part, glitch samples left out, is 3: the NEES cost of Chen
//! et al., "Weak in the NEES?" (FUSION 2018), `|log(mean NEES / n)|`, driven to 0. That
//! is one equation for four scales (the noise-tuning notes, section b), so among the
//! consistent settings the one with the smallest tuning-part RMSE (the sum over x, y
//! and heading of the RMSE relative to the baseline's) is taken: a 5 × 5 grid of
//! `(β_r, β_b)` in factors of 4 around 1, then a coordinate search over `(γ, β_r, β_b)`
//! in steps of 4, 2 and √2.
//! The scales absorb what the white-noise model misses. On MRCLAM that is a lot: the
//! residuals of consecutive observations of a landmark are correlated (lag-1
//! correlation about 0.95 for range and 0.8 for bearing), so a filter that treats them
//! as independent needs `R` far above their per-sample spread (β_r about 20), and the
//! command error is correlated over seconds (α about 25).

use serde::Serialize;

use super::score::{Score, score_part};
use super::{TuneError, TuneOptions};
use crate::dataset::Dataset;
use crate::replay::ResolvedNoise;

/// The scale factors of `R` tried by step 5 (range and bearing each), then refined.
pub const R_SCALES: [f64; 5] = [1.0 / 16.0, 0.25, 1.0, 4.0, 16.0];

/// The scales step 5 chose.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Inflation {
    /// α: `Q = α Q_measured`.
    pub process: f64,
    /// γ: the turn-rate variance is further multiplied by this (`om_var = α γ om_var_measured`).
    pub turn_rate: f64,
    /// `R_range = β_r σ_r²`.
    pub range: f64,
    /// `R_bearing = β_b σ_b²`.
    pub bearing: f64,
}

/// Step 5 of the module doc: for each `(β_r, β_b)` of a log grid (γ = 1), α by bisection
/// on log α for a tuning-part mean NEES of 3; the consistent setting with the smallest
/// RMSE on the tuning part (each axis relative to the baseline's) wins; then a coordinate
/// search over `(γ, β_r, β_b)` in steps of 4, 2 and √2, α re-bisected at every point.
pub(crate) fn choose_inflation(
    dataset: &Dataset,
    part: std::ops::Range<usize>,
    glitches: &[bool],
    measured: &ResolvedNoise,
    options: &TuneOptions,
) -> Result<(Inflation, Score), TuneError> {
    const TARGET_NEES: f64 = 3.0;
    let score_at = |inflation: Inflation| -> Result<Score, TuneError> {
        score_part(
            dataset,
            part.clone(),
            glitches,
            &scaled(measured, inflation),
            options,
        )
    };
    let consistent =
        |turn_rate: f64, range: f64, bearing: f64| -> Result<(Inflation, Score), TuneError> {
            let at = |log_alpha: f64| Inflation {
                process: log_alpha.exp(),
                turn_rate,
                range,
                bearing,
            };
            // NEES falls as Q grows; α in [e^-6, e^12] ≈ [0.0025, 1.6e5].
            let log_alpha = bisect(-6.0, 12.0, |a| Ok(score_at(at(a))?.nees_mean - TARGET_NEES))?;
            Ok((at(log_alpha), score_at(at(log_alpha))?))
        };
    // Accuracy relative to the baseline on the tuning part, every axis weighted alike.
    let baseline = score_part(dataset, part.clone(), glitches, &options.baseline, options)?;
    let cost = |s: &Score| {
        s.rmse_x_m / baseline.rmse_x_m
            + s.rmse_y_m / baseline.rmse_y_m
            + s.rmse_heading_rad / baseline.rmse_heading_rad
    };
    let better = |candidate: &(Inflation, Score), best: &Option<(Inflation, Score)>| {
        best.as_ref()
            .is_none_or(|(_, s)| cost(&candidate.1) < cost(s))
    };
    let mut best: Option<(Inflation, Score)> = None;
    for range in R_SCALES {
        for bearing in R_SCALES {
            let candidate = consistent(1.0, range, bearing)?;
            if better(&candidate, &best) {
                best = Some(candidate);
            }
        }
    }
    for step in [4.0, 2.0, std::f64::consts::SQRT_2] {
        let (centre, _) = best.ok_or(TuneError::NoData {
            what: "consistent setting",
        })?;
        let neighbours = [
            (step, 1.0, 1.0),
            (1.0 / step, 1.0, 1.0),
            (1.0, step, 1.0),
            (1.0, 1.0 / step, 1.0),
            (1.0, 1.0, step),
            (1.0, 1.0, 1.0 / step),
        ];
        for (turn_rate, range, bearing) in neighbours {
            let candidate = consistent(
                centre.turn_rate * turn_rate,
                centre.range * range,
                centre.bearing * bearing,
            )?;
            if better(&candidate, &best) {
                best = Some(candidate);
            }
        }
    }
    best.ok_or(TuneError::NoData {
        what: "consistent setting",
    })
}

/// `measured` scaled by `inflation`.
pub(crate) fn scaled(measured: &ResolvedNoise, inflation: Inflation) -> ResolvedNoise {
    ResolvedNoise {
        v_var: inflation.process * measured.v_var,
        om_var: inflation.process * inflation.turn_rate * measured.om_var,
        r_var: measured.r_var.iter().map(|v| inflation.range * v).collect(),
        b_var: measured
            .b_var
            .iter()
            .map(|v| inflation.bearing * v)
            .collect(),
    }
}

/// The root in `[low, high]` of a decreasing `excess` by 14 bisections (an end of the
/// interval when the sign does not change there): 18 / 2^14 ≈ 0.001 in log α.
fn bisect(
    mut low: f64,
    mut high: f64,
    excess: impl Fn(f64) -> Result<f64, TuneError>,
) -> Result<f64, TuneError> {
    if excess(low)? <= 0.0 {
        return Ok(low);
    }
    if excess(high)? >= 0.0 {
        return Ok(high);
    }
    for _ in 0..14 {
        let middle = 0.5 * (low + high);
        if excess(middle)? > 0.0 {
            low = middle;
        } else {
            high = middle;
        }
    }
    Ok(0.5 * (low + high))
}
