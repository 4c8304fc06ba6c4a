//! Step 6 of [`crate::tune`](mod@crate::tune): every tuned quantity against the bound physics puts on it,
//! [`BoundCheck`]. A value beyond its bound is not noise but a model error the filter
//! absorbs (the project's issue 29 found a tune that reached NEES 4 with a speed σ of
//! 15 m/s for a robot that drives below 1 m/s); it is reported as such, never written
//! silently.
//!
//! # Step 6: physical bounds
//!
//! | quantity | bound | why |
//! |---|---|---|
//! | `v_var` | the distance error it implies over 1 s, `√(v_var Δt · 1 s)`, at most the largest odometry speed × 1 s | white speed noise cannot move the robot farther than it drives |
//! | `om_var` | the heading error over 1 s, `√(om_var Δt · 1 s)`, at most the largest odometry turn rate × 1 s | likewise for the turn |
//! | `r_var` (+ correlated) | σ at most a quarter of the median range | a range that uncertain is no measurement |
//! | `b_var` (+ correlated) | σ at most a quarter of the spread of the bearings seen (the field of view) | likewise |
//! | Q inflation α | within [1, 100] | below 1 the filter claims less odometry noise than the truth shows; beyond 100 the identified noise explains less than 1 % of what the filter needs: the rest is a model error |
//! | R inflation β | within [1, 100] | likewise for the measurements |
//! | tuning-part NEES with α at 100 | at most 3 × 1.05 | NEES 3 out of reach within the bound on Q: the odometry model misses an error |
//! | range scale | within [0.8, 1.25] | a sensor's range calibration |
//! | range offset | at most a tenth of the median range | likewise |
//! | odometry delay | below the largest tried ([`super::odometry::MAX_DELAY_S`]) | at the end of the search the delay is not found |
//! | turn-rate scale | within [0.5, 2] | a turn-rate calibration |
//! | correlation time | within [2 Δt, a tenth of the tuning part] | shorter is white; longer is not identifiable from the data |

use serde::Serialize;

/// One quantity against its bound.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BoundCheck {
    /// What is checked, e.g. `v_var`.
    pub quantity: &'static str,
    /// The value checked (in the unit of `bound`).
    pub value: f64,
    /// The allowed interval `[low, high]`.
    pub bound: (f64, f64),
    /// What the value means, with its unit.
    pub meaning: &'static str,
    /// Inside the bound.
    pub within: bool,
}

impl BoundCheck {
    /// `value` against `[low, high]`.
    pub fn new(
        quantity: &'static str,
        value: f64,
        bound: (f64, f64),
        meaning: &'static str,
    ) -> Self {
        Self {
            quantity,
            value,
            bound,
            meaning,
            within: value.is_finite() && value >= bound.0 && value <= bound.1,
        }
    }

    /// The line that reports a value beyond its bound as a model error.
    pub fn model_error(&self) -> Option<String> {
        (!self.within).then(|| {
            format!(
                "model error: {} = {:.4e} ({}) is outside its physical bound [{:.4e}, {:.4e}]; \
                 the filter absorbs in it an error its model does not have",
                self.quantity, self.value, self.meaning, self.bound.0, self.bound.1
            )
        })
    }
}

/// What the bounds of the module doc depend on in the data.
#[derive(Debug, Clone, Copy)]
pub(crate) struct DataScales {
    /// The time step \[s\].
    pub(crate) dt_s: f64,
    /// The largest |odometry speed| \[m/s\] and |turn rate| \[rad/s\].
    pub(crate) max_speed_mps: f64,
    pub(crate) max_turn_radps: f64,
    /// The median observed range \[m\] and the spread of the observed bearings \[rad\].
    pub(crate) median_range_m: f64,
    pub(crate) bearing_spread_rad: f64,
    /// The tuning part's length \[s\].
    pub(crate) duration_s: f64,
}

/// The tuned quantities of step 6.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Tuned {
    pub(crate) v_var: f64,
    pub(crate) om_var: f64,
    pub(crate) range_sigma_m: f64,
    pub(crate) bearing_sigma_rad: f64,
    pub(crate) process_inflation: f64,
    pub(crate) measurement_inflation: f64,
    pub(crate) range_scale: f64,
    pub(crate) range_offset_m: f64,
    pub(crate) delay_s: f64,
    pub(crate) turn_rate_scale: f64,
    /// `None` without a correlated part.
    pub(crate) time_constant_s: Option<f64>,
    /// The tuning part's mean NEES with the tuned filter.
    pub(crate) tuning_nees: f64,
}

/// Step 6 of the module doc.
pub(crate) fn check(tuned: &Tuned, data: &DataScales) -> Vec<BoundCheck> {
    let per_second = |var: f64| (var * data.dt_s).sqrt();
    let mut checks = vec![
        BoundCheck::new(
            "v_var",
            per_second(tuned.v_var),
            (0.0, data.max_speed_mps),
            "the distance error over 1 s it implies, m",
        ),
        BoundCheck::new(
            "om_var",
            per_second(tuned.om_var),
            (0.0, data.max_turn_radps),
            "the heading error over 1 s it implies, rad",
        ),
        BoundCheck::new(
            "r_var",
            tuned.range_sigma_m,
            (0.0, 0.25 * data.median_range_m),
            "the range σ with its correlated part, m",
        ),
        BoundCheck::new(
            "b_var",
            tuned.bearing_sigma_rad,
            (0.0, 0.25 * data.bearing_spread_rad),
            "the bearing σ with its correlated part, rad",
        ),
        BoundCheck::new(
            "Q inflation",
            tuned.process_inflation,
            (1.0, super::inflation::MAX_PROCESS_INFLATION),
            "α, the identified odometry noise's multiplier",
        ),
        BoundCheck::new(
            "R inflation",
            tuned.measurement_inflation,
            (1.0, super::inflation::MAX_PROCESS_INFLATION),
            "β, the identified measurement noise's multiplier",
        ),
        BoundCheck::new(
            "range.scale",
            tuned.range_scale,
            (0.8, 1.25),
            "the range's calibration scale",
        ),
        BoundCheck::new(
            "range.offset_m",
            tuned.range_offset_m.abs(),
            (0.0, 0.1 * data.median_range_m),
            "the range's calibration offset, |m|",
        ),
        BoundCheck::new(
            "odometry.delay_s",
            tuned.delay_s,
            (0.0, super::odometry::MAX_DELAY_S - 0.5 * data.dt_s),
            "how late the robot follows its odometry, s",
        ),
        BoundCheck::new(
            "odometry.turn_rate_scale",
            tuned.turn_rate_scale,
            (0.5, 2.0),
            "the turn per unit of odometry turn",
        ),
    ];
    if tuned.process_inflation >= super::inflation::MAX_PROCESS_INFLATION {
        checks.push(BoundCheck::new(
            "tuning-part NEES at the Q bound",
            tuned.tuning_nees,
            (0.0, 3.0 * 1.05),
            "the mean NEES of the tuning part with Q at its bound",
        ));
    }
    if let Some(tau) = tuned.time_constant_s {
        checks.push(BoundCheck::new(
            "correlated_noise.time_constant_s",
            tau,
            (2.0 * data.dt_s, 0.1 * data.duration_s),
            "the correlation time of the measurement errors, s",
        ));
    }
    checks
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tuned() -> Tuned {
        Tuned {
            v_var: 0.02,
            om_var: 0.1,
            range_sigma_m: 0.04,
            bearing_sigma_rad: 0.03,
            process_inflation: 8.0,
            measurement_inflation: 1.0,
            range_scale: 1.01,
            range_offset_m: 0.05,
            delay_s: 0.2,
            turn_rate_scale: 0.93,
            time_constant_s: Some(11.0),
            tuning_nees: 3.0,
        }
    }

    fn data() -> DataScales {
        DataScales {
            dt_s: 0.02,
            max_speed_mps: 0.09,
            max_turn_radps: 0.57,
            median_range_m: 3.3,
            bearing_spread_rad: 1.0,
            duration_s: 950.0,
        }
    }

    /// Issue 29's other dataset: a speed variance of 237 (m/s)² for a robot below 1 m/s
    /// reached NEES 4 and was written silently. It is a model error here.
    #[test]
    fn an_impossible_speed_variance_is_a_model_error() {
        assert!(check(&tuned(), &data()).iter().all(|c| c.within));
        let absurd = Tuned {
            v_var: 237.0,
            ..tuned()
        };
        let checks = check(&absurd, &data());
        let errors: Vec<String> = checks.iter().filter_map(BoundCheck::model_error).collect();
        assert_eq!(errors.len(), 1, "{errors:?}");
        assert!(errors[0].starts_with("model error: v_var"), "{}", errors[0]);
        // NEES out of reach with Q at its bound is one too.
        let at_bound = Tuned {
            process_inflation: super::super::inflation::MAX_PROCESS_INFLATION,
            tuning_nees: 4.4,
            ..tuned()
        };
        let errors: Vec<String> = check(&at_bound, &data())
            .iter()
            .filter_map(BoundCheck::model_error)
            .collect();
        assert_eq!(errors.len(), 1, "{errors:?}");
        assert!(errors[0].contains("NEES"), "{}", errors[0]);
    }
}
