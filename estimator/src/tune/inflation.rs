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
//! The yardstick of that RMSE is the identified noise made consistent (γ = β_r = β_b = 1),
//! not the baseline, so that what is tuned depends on the data alone.
//! When the filter has the odometry-scale state, the scale's random walk with time is
//! process noise too: after the grid, its `walk_std` is taken from [`WALK_STDS`] (α
//! re-bisected for each) by the same rule, before the coordinate search. On MRCLAM the
//! velocity command's scale drifts (held-out y RMSE 0.093 m with no walk, 0.089 m with
//! 0.01/√s), and the simulated robot's does not (the seed scenario's 0).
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

/// The odometry scale's random walks with time tried by step 5 \[1/√s\] (the library
/// default 0.01 among them).
pub const WALK_STDS: [f64; 5] = [0.0, 0.003, 0.01, 0.03, 0.1];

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
    /// The odometry scale's `walk_std` \[1/√s\] chosen from [`WALK_STDS`]; `None` when the
    /// filter has no scale state.
    pub scale_walk_std: Option<f64>,
}

impl Inflation {
    /// `options` with the scale walk of this inflation (the filter it was scored as).
    pub fn options(&self, options: &TuneOptions) -> TuneOptions {
        let mut options = options.clone();
        if let (true, Some(walk_std)) =
            (options.filter.odometry_scale.estimate, self.scale_walk_std)
        {
            options.filter.odometry_scale.walk_std = walk_std;
        }
        options
    }
}

/// Step 5 of the module doc: for each `(β_r, β_b)` of a log grid (γ = 1), α by bisection
/// on log α for a tuning-part mean NEES of 3; the consistent setting with the smallest
/// RMSE on the tuning part (each axis relative to that of γ = β_r = β_b = 1) wins; then
/// the scale walk from [`WALK_STDS`] (with a scale state); then a coordinate search over
/// `(γ, β_r, β_b)` in steps of 4, 2 and √2, α re-bisected at every point.
pub(crate) fn choose_inflation(
    dataset: &Dataset,
    part: std::ops::Range<usize>,
    measured: &ResolvedNoise,
    options: &TuneOptions,
    run_round: RoundRunner<'_>,
) -> Result<(Inflation, Score), TuneError> {
    const TARGET_NEES: f64 = 3.0;
    let score_at = |inflation: Inflation| -> Result<Score, TuneError> {
        score_part(
            dataset,
            part.clone(),
            &scaled(measured, inflation),
            &inflation.options(options),
        )
    };
    // The consistent α for the other scales of `shape` (its `process` is ignored).
    let consistent = |shape: Inflation| -> Result<(Inflation, Score), TuneError> {
        let at = |log_alpha: f64| Inflation {
            process: log_alpha.exp(),
            ..shape
        };
        // NEES falls as Q grows; α in [e^-6, e^12] ≈ [0.0025, 1.6e5].
        let log_alpha = bisect(-6.0, 12.0, |a| Ok(score_at(at(a))?.nees_mean - TARGET_NEES))?;
        Ok((at(log_alpha), score_at(at(log_alpha))?))
    };
    // Each shape is bisected once (the grid, the walk ladder and the coordinate search
    // revisit some), the new shapes of one round by `run_round`; the rounds and the order of
    // comparison are those of the module doc, so the choice does not depend on how
    // `run_round` runs them.
    let mut found = std::collections::HashMap::new();
    let mut round = |shapes: &[Inflation]| -> Result<Vec<(Inflation, Score)>, TuneError> {
        let key = |shape: &Inflation| {
            [
                shape.turn_rate,
                shape.range,
                shape.bearing,
                shape.scale_walk_std.unwrap_or(f64::NAN),
            ]
            .map(f64::to_bits)
        };
        let mut new: Vec<Inflation> = Vec::new();
        for shape in shapes {
            if !found.contains_key(&key(shape)) && !new.iter().any(|n| key(n) == key(shape)) {
                new.push(*shape);
            }
        }
        let job = |index: usize| match new.get(index) {
            Some(&shape) => consistent(shape),
            None => Err(TuneError::NoData {
                what: "consistent setting",
            }),
        };
        for (shape, result) in new.iter().zip(run_round(new.len(), &job)) {
            found.insert(key(shape), result?);
        }
        shapes
            .iter()
            .map(|shape| {
                found.get(&key(shape)).copied().ok_or(TuneError::NoData {
                    what: "consistent setting",
                })
            })
            .collect()
    };
    let unit = Inflation {
        process: 1.0,
        turn_rate: 1.0,
        range: 1.0,
        bearing: 1.0,
        scale_walk_std: options
            .filter
            .odometry_scale
            .estimate
            .then_some(options.filter.odometry_scale.walk_std),
    };
    // Accuracy relative to the identified noise made consistent, every axis weighted
    // alike: a yardstick of the data alone, not of the baseline compared with later.
    let (_, reference) = round(&[unit])?.first().copied().ok_or(TuneError::NoData {
        what: "consistent setting",
    })?;
    let cost = |s: &Score| {
        s.rmse_x_m / reference.rmse_x_m
            + s.rmse_y_m / reference.rmse_y_m
            + s.rmse_heading_rad / reference.rmse_heading_rad
    };
    // The candidates of a round, in order: the first of the lowest cost wins.
    let consider = |best: &mut Option<(Inflation, Score)>, candidates: Vec<(Inflation, Score)>| {
        for candidate in candidates {
            if best
                .as_ref()
                .is_none_or(|(_, s)| cost(&candidate.1) < cost(s))
            {
                *best = Some(candidate);
            }
        }
    };
    let mut best: Option<(Inflation, Score)> = None;
    let grid: Vec<Inflation> = R_SCALES
        .into_iter()
        .flat_map(|range| {
            R_SCALES.into_iter().map(move |bearing| Inflation {
                range,
                bearing,
                ..unit
            })
        })
        .collect();
    consider(&mut best, round(&grid)?);
    let centre = |best: &Option<(Inflation, Score)>| {
        best.map(|(inflation, _)| inflation)
            .ok_or(TuneError::NoData {
                what: "consistent setting",
            })
    };
    if let Some(scale) = options.filter.odometry_scale.model() {
        let at = centre(&best)?;
        // A walk of 0 with no other scale noise would freeze the state (the config refuses it).
        let frozen = scale.initial_std == 0.0 && scale.speed_change_walk == 0.0;
        let ladder: Vec<Inflation> = WALK_STDS
            .into_iter()
            .filter(|&w| w > 0.0 || !frozen)
            .map(|walk_std| Inflation {
                scale_walk_std: Some(walk_std),
                ..at
            })
            .collect();
        consider(&mut best, round(&ladder)?);
    }
    for step in [4.0, 2.0, std::f64::consts::SQRT_2] {
        let at = centre(&best)?;
        let neighbours = [
            (step, 1.0, 1.0),
            (1.0 / step, 1.0, 1.0),
            (1.0, step, 1.0),
            (1.0, 1.0 / step, 1.0),
            (1.0, 1.0, step),
            (1.0, 1.0, 1.0 / step),
        ];
        let around: Vec<Inflation> = neighbours
            .into_iter()
            .map(|(turn_rate, range, bearing)| Inflation {
                turn_rate: at.turn_rate * turn_rate,
                range: at.range * range,
                bearing: at.bearing * bearing,
                ..at
            })
            .collect();
        consider(&mut best, round(&around)?);
    }
    best.ok_or(TuneError::NoData {
        what: "consistent setting",
    })
}

/// One candidate of step 5: its consistent inflation with its score, or why there is none.
pub type Candidate = Result<(Inflation, Score), TuneError>;

/// How step 5 runs a round of independent candidates: `run_round(count, job)` returns
/// `job(0)`, ..., `job(count - 1)` in that order, however it runs them (one after another:
/// [`in_order`]; the `bikeloop tune` command runs them on its cores). What is tuned does not
/// depend on it.
pub type RoundRunner<'a> =
    &'a (dyn Fn(usize, &(dyn Fn(usize) -> Candidate + Sync)) -> Vec<Candidate> + Sync);

/// The candidates of a round one after another, on this thread.
pub fn in_order(count: usize, job: &(dyn Fn(usize) -> Candidate + Sync)) -> Vec<Candidate> {
    (0..count).map(job).collect()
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
