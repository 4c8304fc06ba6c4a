//! [`FaultWatch`]: what each fault of the schedule did to a run, for `summary.json`.
//!
//! For each fault it watches the control ticks from the window's start on: the gated and
//! accepted observations inside the window, the position error inside it, the largest
//! error from the start until the estimate has recovered, and when that was: the first
//! time after the window's end (or the kidnap) from which the position error stays below
//! [`RECOVERED_BELOW_M`] for [`RECOVERED_FOR_S`]. The counters of the sensor and bus
//! stages (`faults::FaultEffects`) are added by whoever ran them.

use faults::{FaultConfig, FaultEffects, FaultSchedule, ParamValue};
use serde::{Deserialize, Serialize};

use crate::node::{Estimate, Steering};

/// The estimate has recovered when its position error is below this [m] ...
pub const RECOVERED_BELOW_M: f64 = 1.0;
/// ... for this long [s].
pub const RECOVERED_FOR_S: f64 = 1.0;

/// One fault's line in `summary.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FaultOutcome {
    /// Index in the schedule (the scenario's faults first, then `--fault`s).
    pub index: usize,
    /// The fault as a `--fault` SPEC.
    pub spec: String,
    /// Its kind.
    pub kind: String,
    /// Window start [s].
    pub start_s: f64,
    /// Window end [s] (= start for instantaneous kinds).
    pub end_s: f64,
    /// Its parameters.
    pub params: std::collections::BTreeMap<String, String>,
    /// What the sensor and bus stages did (counters).
    pub effects: FaultEffects,
    /// Observations the EKF gated inside the window.
    pub gated_in_window: u64,
    /// Observations it accepted inside the window.
    pub updates_in_window: u64,
    /// Control ticks inside the window.
    pub ticks_in_window: u64,
    /// RMS position error inside the window [m] (`null`: no tick inside).
    pub position_rmse_in_window_m: Option<f64>,
    /// Largest position error from the start until recovery (or the end of the run) [m].
    pub max_position_error_m: f64,
    /// Seconds from the window's end until the estimate had recovered (see the module
    /// doc); 0 when it never left; `null` when it had not recovered by the end of the run.
    pub recovered_after_s: Option<f64>,
    /// Seconds from the start until the estimator declared itself diverged (`null`: it
    /// did not).
    pub detected_after_s: Option<f64>,
    /// Seconds from the start until the estimator re-initialised itself (`null`: it did
    /// not).
    pub reinitialised_after_s: Option<f64>,
    /// Control ticks from the start until recovery in which the robot was held still
    /// before the end of the path (the applied command had v = 0): braking for a stale
    /// estimate, or a lost first command.
    pub braked_ticks: u64,
}

/// Watches every fault of a schedule over the ticks of a run.
#[derive(Debug, Clone)]
pub struct FaultWatch {
    watches: Vec<Watch>,
}

#[derive(Debug, Clone)]
struct Watch {
    outcome: FaultOutcome,
    sum_sq_error: f64,
    prev_gated: Option<u64>,
    prev_updates: Option<u64>,
    prev_reinitialisations: Option<u64>,
    prev_divergences: Option<u64>,
    below_since_s: Option<f64>,
    done: bool,
}

impl FaultWatch {
    /// A watch for each fault of `schedule`.
    pub fn new(schedule: &FaultSchedule) -> Self {
        Self {
            watches: schedule
                .faults
                .iter()
                .enumerate()
                .map(|(index, fault)| Watch::new(index, fault))
                .collect(),
        }
    }

    /// One control tick: the estimate, its position error against the truth, and the
    /// command.
    pub fn record(&mut self, estimate: &Estimate, position_error_m: f64, steering: &Steering) {
        for watch in &mut self.watches {
            watch.record(estimate, position_error_m, steering);
        }
    }

    /// The outcomes so far.
    pub fn outcomes(&self) -> Vec<FaultOutcome> {
        self.watches.iter().map(|w| w.outcome.clone()).collect()
    }
}

/// Adds stage counters to the outcomes, by schedule index.
pub fn add_effects(outcomes: &mut [FaultOutcome], effects: &[(usize, FaultEffects)]) {
    for (index, effect) in effects {
        if let Some(outcome) = outcomes.iter_mut().find(|o| o.index == *index) {
            outcome.effects.add(effect);
        }
    }
}

impl Watch {
    fn new(index: usize, fault: &FaultConfig) -> Self {
        let params = fault
            .kind
            .params()
            .into_iter()
            .map(|(name, value): (&str, ParamValue)| (name.to_owned(), value.to_string()))
            .collect();
        Self {
            outcome: FaultOutcome {
                index,
                spec: fault.to_string(),
                kind: fault.kind.name().to_owned(),
                start_s: fault.start_s,
                end_s: fault.end_s,
                params,
                effects: FaultEffects::default(),
                gated_in_window: 0,
                updates_in_window: 0,
                ticks_in_window: 0,
                position_rmse_in_window_m: None,
                max_position_error_m: 0.0,
                recovered_after_s: None,
                detected_after_s: None,
                reinitialised_after_s: None,
                braked_ticks: 0,
            },
            sum_sq_error: 0.0,
            prev_gated: None,
            prev_updates: None,
            prev_reinitialisations: None,
            prev_divergences: None,
            below_since_s: None,
            done: false,
        }
    }

    fn record(&mut self, estimate: &Estimate, error_m: f64, steering: &Steering) {
        let t = estimate.time_s;
        let o = &mut self.outcome;
        let (prev_gated, prev_updates, prev_reinit) = (
            self.prev_gated.replace(estimate.gated),
            self.prev_updates.replace(estimate.updates),
            self.prev_reinitialisations
                .replace(estimate.reinitialisations),
        );
        let prev_divergences = self.prev_divergences.replace(estimate.divergences);
        if t < o.start_s || self.done {
            return;
        }
        let in_window = t < o.end_s;
        if in_window {
            o.ticks_in_window += 1;
            o.gated_in_window += estimate
                .gated
                .saturating_sub(prev_gated.unwrap_or(estimate.gated));
            o.updates_in_window += estimate
                .updates
                .saturating_sub(prev_updates.unwrap_or(estimate.updates));
            self.sum_sq_error += error_m * error_m;
            o.position_rmse_in_window_m =
                Some((self.sum_sq_error / o.ticks_in_window as f64).sqrt());
        }
        if o.detected_after_s.is_none()
            && prev_divergences.is_some_and(|p| estimate.divergences > p)
        {
            o.detected_after_s = Some(t - o.start_s);
        }
        if o.reinitialised_after_s.is_none()
            && prev_reinit.is_some_and(|p| estimate.reinitialisations > p)
        {
            o.reinitialised_after_s = Some(t - o.start_s);
        }
        if steering.v_mps == 0.0 && !steering.finished {
            o.braked_ticks += 1;
        }
        if error_m.is_finite() {
            o.max_position_error_m = o.max_position_error_m.max(error_m);
        }
        if in_window {
            return;
        }
        // After the window: recovered once below the bound for long enough.
        if error_m.is_finite() && error_m < RECOVERED_BELOW_M {
            let since = *self.below_since_s.get_or_insert(t);
            if t - since >= RECOVERED_FOR_S {
                o.recovered_after_s = Some((since - o.end_s).max(0.0));
                self.done = true;
            }
        } else {
            self.below_since_s = None;
        }
    }
}
