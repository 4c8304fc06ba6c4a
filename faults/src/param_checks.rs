//! The validation rules the kind table ([`crate::fault_kind`]) names, each returning a
//! [`Violation`] (which parameter, and why): range checks of one parameter (`finite`,
//! `positive`, ...), cross-parameter checks (`moves_the_robot`) and checks against the
//! scenario (`known_landmark`, `multi_process`, ...).
//!
//! The messages are the user's: they say what is allowed and what was given. Which rule
//! applies to which parameter is the table's; the window's rules are
//! [`crate::FaultConfig::validate`]'s and [`crate::FaultSchedule::validate`]'s.

use crate::param_words::Sensor;
use crate::scenario_facts::ScenarioFacts;

/// Largest accepted `ticks` of `latency` and `delay` (20 s at 50 Hz): bounds the queues.
pub const MAX_DELAY_TICKS: u64 = 1000;
/// Largest |offset| of a `kidnap` \[m\]: far beyond any robot's world, and small enough that
/// the physics stays finite.
pub const MAX_KIDNAP_OFFSET_M: f64 = 1e6;
/// Largest |heading change| of a `kidnap` \[deg\]: a turn either way.
pub const MAX_KIDNAP_TURN_DEG: f64 = 360.0;
/// Largest `noise-scale` factor and `odometry-scale` scale: beyond them a reading is
/// noise or speed alone, and at the extremes no longer a finite number.
pub const MAX_SENSOR_FACTOR: f64 = 1000.0;
/// Largest |bias| of `odometry-bias` \[m/s\]: 200 times the seed's speed. At 1e308 the
/// filter's prediction overflowed.
pub const MAX_SPEED_BIAS_MPS: f64 = 1000.0;
/// Largest friction coefficient of `patch` and `ice`: the floor's own limit, `sim::MAX_MU`
/// (a runtime test holds the two equal). At 1e308 the tyre forces became NaN.
pub const MAX_MU: f64 = 10.0;

/// A parameter that is out of range: which one and why (made a
/// [`crate::FaultError`] by the caller).
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Violation {
    pub(crate) param: &'static str,
    pub(crate) reason: String,
}

/// Ok when `holds`, else a violation of `param` saying `reason()`.
fn require(
    holds: bool,
    param: &'static str,
    reason: impl FnOnce() -> String,
) -> Result<(), Violation> {
    if holds {
        Ok(())
    } else {
        Err(Violation {
            param,
            reason: reason(),
        })
    }
}

/// Any finite number.
pub(crate) fn finite(param: &'static str, value: f64) -> Result<(), Violation> {
    require(value.is_finite(), param, || {
        format!("must be finite (got {value})")
    })
}

/// A finite number > 0.
pub(crate) fn positive(param: &'static str, value: f64) -> Result<(), Violation> {
    require(value.is_finite() && value > 0.0, param, || {
        format!("must be finite and > 0 (got {value})")
    })
}

/// A finite number other than 0 (an offset of 0 would do nothing).
pub(crate) fn non_zero(param: &'static str, value: f64) -> Result<(), Violation> {
    require(value.is_finite() && value != 0.0, param, || {
        format!("must be finite and non-zero (got {value}); 0 would do nothing")
    })
}

/// A probability in (0, 1].
pub(crate) fn unit_probability(param: &'static str, value: f64) -> Result<(), Violation> {
    require(value > 0.0 && value <= 1.0, param, || {
        format!("must be in (0, 1] (got {value}); 0 would do nothing")
    })
}

/// A friction coefficient in (0, [`MAX_MU`]].
pub(crate) fn friction_mu(param: &'static str, mu: f64) -> Result<(), Violation> {
    require(mu > 0.0 && mu <= MAX_MU, param, || {
        format!("must be > 0 and <= {MAX_MU} (got {mu})")
    })
}

/// A friction multiplier in (0, 1): a fault only ever takes grip away.
pub(crate) fn friction_scale(param: &'static str, scale: f64) -> Result<(), Violation> {
    require(scale > 0.0 && scale < 1.0, param, || {
        format!("must be in (0, 1) (got {scale}); 1 would do nothing")
    })
}

/// A bearing offset: non-zero and less than half a turn either way \[deg\].
pub(crate) fn bearing_bias(param: &'static str, bias_deg: f64) -> Result<(), Violation> {
    non_zero(param, bias_deg)?;
    require(bias_deg.abs() < 180.0, param, || {
        format!("must be in (-180, 180) (got {bias_deg})")
    })
}

/// A `kidnap` offset: |value| <= [`MAX_KIDNAP_OFFSET_M`] \[m\].
pub(crate) fn kidnap_offset(param: &'static str, value_m: f64) -> Result<(), Violation> {
    require(value_m.abs() <= MAX_KIDNAP_OFFSET_M, param, || {
        format!("must be in [-{MAX_KIDNAP_OFFSET_M}, {MAX_KIDNAP_OFFSET_M}] m (got {value_m})")
    })
}

/// A `kidnap` heading change: |value| <= [`MAX_KIDNAP_TURN_DEG`] \[deg\].
pub(crate) fn kidnap_turn(param: &'static str, value_deg: f64) -> Result<(), Violation> {
    require(value_deg.abs() <= MAX_KIDNAP_TURN_DEG, param, || {
        format!("must be in [-{MAX_KIDNAP_TURN_DEG}, {MAX_KIDNAP_TURN_DEG}] deg (got {value_deg})")
    })
}

/// A noise factor: total std over nominal std, > 1 and <= [`MAX_SENSOR_FACTOR`].
pub(crate) fn noise_factor(param: &'static str, factor: f64) -> Result<(), Violation> {
    require(factor > 1.0 && factor <= MAX_SENSOR_FACTOR, param, || {
        format!("must be > 1 and <= {MAX_SENSOR_FACTOR} (got {factor}); 1 would do nothing")
    })
}

/// A speed multiplier: > 0, <= [`MAX_SENSOR_FACTOR`] and not 1.
pub(crate) fn speed_scale(param: &'static str, scale: f64) -> Result<(), Violation> {
    require(scale > 0.0 && scale <= MAX_SENSOR_FACTOR, param, || {
        format!("must be > 0 and <= {MAX_SENSOR_FACTOR} (got {scale})")
    })?;
    require(scale != 1.0, param, || {
        "must not be 1 (a scale of 1 would do nothing)".to_owned()
    })
}

/// A speed offset: non-zero and |value| <= [`MAX_SPEED_BIAS_MPS`] \[m/s\].
pub(crate) fn speed_bias(param: &'static str, bias_mps: f64) -> Result<(), Violation> {
    non_zero(param, bias_mps)?;
    require(bias_mps.abs() <= MAX_SPEED_BIAS_MPS, param, || {
        format!("must be in [-{MAX_SPEED_BIAS_MPS}, {MAX_SPEED_BIAS_MPS}] m/s (got {bias_mps})")
    })
}

/// A delay in [1, [`MAX_DELAY_TICKS`]] control ticks.
pub(crate) fn delay_ticks(param: &'static str, ticks: u64) -> Result<(), Violation> {
    require((1..=MAX_DELAY_TICKS).contains(&ticks), param, || {
        format!("must be in [1, {MAX_DELAY_TICKS}] (got {ticks})")
    })
}

/// `kidnap`: at least one of the offsets is not 0.
pub(crate) fn moves_the_robot(dx_m: f64, dy_m: f64, dheading_deg: f64) -> Result<(), Violation> {
    let moves = dx_m != 0.0 || dy_m != 0.0 || dheading_deg != 0.0;
    require(moves, "dx_m, dy_m and dheading_deg", || {
        "are all 0: the kidnap would not move the robot".to_owned()
    })
}

/// `landmark-missing`: the landmark exists in the scenario.
pub(crate) fn known_landmark(facts: &ScenarioFacts, id: usize) -> Result<(), Violation> {
    require(facts.landmark_ids.contains(&id), "id", || {
        format!(
            "must be one of the scenario's landmark ids {:?} (got {id})",
            facts.landmark_ids
        )
    })
}

/// `ghost`: at least two distinct landmarks to swap ids between.
pub(crate) fn two_landmarks(facts: &ScenarioFacts) -> Result<(), Violation> {
    let distinct = distinct_count(&facts.landmark_ids);
    require(distinct >= 2, "kind", || {
        format!(
            "ghost needs at least 2 landmarks to swap ids between (the scenario has {distinct})"
        )
    })
}

/// `noise-scale`: the sensor has nominal noise to scale.
pub(crate) fn noisy_sensor(facts: &ScenarioFacts, sensor: Sensor) -> Result<(), Violation> {
    let nominal = &facts.nominal;
    let has_noise = match sensor {
        Sensor::Lidar => nominal.range_std_m > 0.0 || nominal.bearing_std_rad > 0.0,
        Sensor::Odometry => nominal.v_std_mps > 0.0 || nominal.omega_std_radps > 0.0,
    };
    require(has_noise, "sensor", || {
        format!(
            "{} has zero nominal noise in this scenario: scaling it would do nothing",
            sensor.name()
        )
    })
}

/// `kill`, `hang`: one process per node, so that one node can die or hang on its own.
pub(crate) fn multi_process(facts: &ScenarioFacts) -> Result<(), Violation> {
    require(facts.multi_process, "node", || {
        "needs a multi-process run (one process per node); this run is in one process, \
         where no node can be killed or hang on its own"
            .to_owned()
    })
}

fn distinct_count(ids: &[usize]) -> usize {
    let mut ids = ids.to_vec();
    ids.sort_unstable();
    ids.dedup();
    ids.len()
}
