//! [`FaultWatch`]: what each fault of the schedule did to a run, for `summary.json`.
//!
//! For each fault it watches the control ticks from the window's start on: the gated and
//! accepted observations inside the window, the position error inside it, the largest
//! error from the start until the estimate has recovered, and when that was: the first
//! time after the window's end (or the kidnap) from which the position error stays below
//! [`RECOVERED_BELOW_M`] for [`RECOVERED_FOR_S`]. After that first recovery it goes on
//! watching to the end of the run: each time the error is back at [`RECOVERED_BELOW_M`] or
//! more is a relapse, counted with its duration and largest error, and the last recovery is
//! reported beside the first (an estimate that recovers, relapses and never recovers again
//! has a first recovery and no last one). The counters of the sensor and bus stages
//! (`faults::FaultEffects`) are added by whoever ran them.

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
    /// Seconds from the window's end until the estimate had first recovered (see the module
    /// doc); 0 when it never left; `null` when it had not recovered by the end of the run.
    pub recovered_after_s: Option<f64>,
    /// Times the position error was back at [`RECOVERED_BELOW_M`] or more after a recovery.
    #[serde(default)]
    pub relapses: u64,
    /// Seconds the position error spent at [`RECOVERED_BELOW_M`] or more after the first
    /// recovery, over all relapses.
    #[serde(default)]
    pub relapsed_for_s: f64,
    /// Largest position error after the first recovery [m] (0 without one).
    #[serde(default)]
    pub max_error_after_recovery_m: f64,
    /// Seconds from the window's end until the estimate had recovered for the last time:
    /// `recovered_after_s` without a relapse; `null` when the last relapse lasted to the end
    /// of the run (or it never recovered).
    #[serde(default)]
    pub last_recovered_after_s: Option<f64>,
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
    /// Where the estimate stands against the recovery bound.
    recovery: Recovery,
    last_time_s: Option<f64>,
}

/// Where a fault's estimate stands, from the end of its window on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Recovery {
    /// Not recovered yet.
    Waiting,
    /// Below the bound for long enough.
    Recovered,
    /// Back at the bound or above after a recovery.
    Relapsed,
}

/// A change of a fault's recovery at one tick, for whoever records the run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum RecoveryEvent {
    /// The estimate recovered (the first time, or again after a relapse); the error has
    /// been below the bound since `since_s`.
    Recovered {
        /// Schedule index of the fault.
        fault: usize,
        /// When the error went below the bound for good [s].
        since_s: f64,
    },
    /// The error is back at the bound or above after a recovery.
    Relapsed {
        /// Schedule index of the fault.
        fault: usize,
        /// The position error now [m].
        error_m: f64,
    },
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
    /// command. Calls `on_event` for each fault whose recovery changed at this tick.
    pub fn record(
        &mut self,
        estimate: &Estimate,
        position_error_m: f64,
        steering: &Steering,
        mut on_event: impl FnMut(RecoveryEvent),
    ) {
        for watch in &mut self.watches {
            if let Some(event) = watch.record(estimate, position_error_m, steering) {
                on_event(event);
            }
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
                relapses: 0,
                relapsed_for_s: 0.0,
                max_error_after_recovery_m: 0.0,
                last_recovered_after_s: None,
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
            recovery: Recovery::Waiting,
            last_time_s: None,
        }
    }

    fn record(
        &mut self,
        estimate: &Estimate,
        error_m: f64,
        steering: &Steering,
    ) -> Option<RecoveryEvent> {
        let t = estimate.time_s;
        let dt_s = self.last_time_s.replace(t).map_or(0.0, |last| t - last);
        let o = &mut self.outcome;
        let (prev_gated, prev_updates, prev_reinit) = (
            self.prev_gated.replace(estimate.gated),
            self.prev_updates.replace(estimate.updates),
            self.prev_reinitialisations
                .replace(estimate.reinitialisations),
        );
        let prev_divergences = self.prev_divergences.replace(estimate.divergences);
        if t < o.start_s {
            return None;
        }
        if self.recovery != Recovery::Waiting {
            return self.after_recovery(t, dt_s, error_m);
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
            return None;
        }
        // After the window: recovered once below the bound for long enough.
        let since = self.below_long_enough(t, error_m)?;
        let o = &mut self.outcome;
        let after_s = (since - o.end_s).max(0.0);
        o.recovered_after_s = Some(after_s);
        o.last_recovered_after_s = Some(after_s);
        self.recovery = Recovery::Recovered;
        Some(RecoveryEvent::Recovered {
            fault: o.index,
            since_s: since,
        })
    }

    /// After the first recovery: relapses, their duration and largest error, and each
    /// recovery from one.
    fn after_recovery(&mut self, t: f64, dt_s: f64, error_m: f64) -> Option<RecoveryEvent> {
        let o = &mut self.outcome;
        let beyond = error_m.is_nan() || error_m >= RECOVERED_BELOW_M;
        if error_m.is_finite() {
            o.max_error_after_recovery_m = o.max_error_after_recovery_m.max(error_m);
        }
        match self.recovery {
            Recovery::Recovered if beyond => {
                self.recovery = Recovery::Relapsed;
                self.below_since_s = None;
                o.relapses += 1;
                o.last_recovered_after_s = None;
                Some(RecoveryEvent::Relapsed {
                    fault: o.index,
                    error_m,
                })
            }
            Recovery::Relapsed => {
                if beyond {
                    o.relapsed_for_s += dt_s;
                }
                let since = self.below_long_enough(t, error_m)?;
                let o = &mut self.outcome;
                o.last_recovered_after_s = Some((since - o.end_s).max(0.0));
                self.recovery = Recovery::Recovered;
                Some(RecoveryEvent::Recovered {
                    fault: o.index,
                    since_s: since,
                })
            }
            _ => None,
        }
    }

    /// `Some(since)` once the error has been below the bound since `since` for
    /// [`RECOVERED_FOR_S`].
    fn below_long_enough(&mut self, t: f64, error_m: f64) -> Option<f64> {
        if error_m.is_finite() && error_m < RECOVERED_BELOW_M {
            let since = *self.below_since_s.get_or_insert(t);
            (t - since >= RECOVERED_FOR_S).then_some(since)
        } else {
            self.below_since_s = None;
            None
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A watch of one fault over errors sampled every 0.1 s: `error(t)`.
    fn watched(
        spec: &str,
        until_s: f64,
        error: impl Fn(f64) -> f64,
    ) -> (FaultOutcome, Vec<RecoveryEvent>) {
        let schedule = FaultSchedule {
            faults: vec![faults::parse_spec(spec).expect("spec")],
        };
        let mut watch = FaultWatch::new(&schedule);
        let mut events = Vec::new();
        let steering = Steering::standstill(0, geometry::Point::new(0.0, 0.0));
        let mut k = 0;
        while f64::from(k) * 0.1 <= until_s + 1e-9 {
            let t = f64::from(k) * 0.1;
            let estimate = Estimate {
                time_s: t,
                ..Estimate::default()
            };
            watch.record(&estimate, error(t), &steering, |e| events.push(e));
            k += 1;
        }
        (watch.outcomes().remove(0), events)
    }

    #[test]
    fn a_relapse_after_the_first_recovery_is_counted_and_the_last_recovery_reported() {
        // Beyond 1 m in the window (1..2 s), below from 2 s (recovered at 3 s, 0 s after the
        // window), beyond again 4..5 s (a relapse), below from 5 s on (recovered at 6 s).
        let error = |t: f64| {
            if (1.0..2.0).contains(&t) || (4.0..5.0).contains(&t) {
                2.5
            } else {
                0.2
            }
        };
        let (o, events) = watched("ice@1..2:mu=0.2", 8.0, error);
        assert_eq!(o.recovered_after_s, Some(0.0));
        assert_eq!(o.relapses, 1);
        assert!(
            (o.relapsed_for_s - 0.9).abs() < 1e-9,
            "{}",
            o.relapsed_for_s
        );
        assert_eq!(o.max_error_after_recovery_m, 2.5);
        assert!((o.last_recovered_after_s.expect("last") - 3.0).abs() < 1e-9);
        assert_eq!(o.max_position_error_m, 2.5);
        let kinds: Vec<&str> = events
            .iter()
            .map(|e| match e {
                RecoveryEvent::Recovered { .. } => "recovered",
                RecoveryEvent::Relapsed { .. } => "relapsed",
            })
            .collect();
        assert_eq!(kinds, ["recovered", "relapsed", "recovered"]);
    }

    #[test]
    fn a_relapse_to_the_end_of_the_run_leaves_no_last_recovery() {
        let error = |t: f64| {
            if (1.0..2.0).contains(&t) || t >= 4.0 {
                3.0
            } else {
                0.1
            }
        };
        let (o, _) = watched("ice@1..2:mu=0.2", 6.0, error);
        assert_eq!(o.recovered_after_s, Some(0.0));
        assert_eq!(o.relapses, 1);
        assert_eq!(o.last_recovered_after_s, None);
        // Without a relapse, the last recovery is the first.
        let (o, _) = watched("ice@1..2:mu=0.2", 6.0, |t| if t < 2.0 { 3.0 } else { 0.1 });
        assert_eq!((o.relapses, o.relapsed_for_s), (0, 0.0));
        assert_eq!(o.last_recovered_after_s, o.recovered_after_s);
    }
}
