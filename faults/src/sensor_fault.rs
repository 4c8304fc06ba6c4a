//! [`SensorFault`]: one sensor fault of the schedule as a stage of its sensor's pipeline:
//! the schedule index, the window and the counters, around an action
//! ([`SensorAction`]: [`crate::lidar_action::LidarAction`] or
//! [`crate::odometry_action::OdometryAction`]) that alters the value.
//!
//! This file decides whether the tick is in the window and counts it; what happens to the
//! value is the action's. The order of the stages is [`crate::SensorFaults`]'s.

use crate::fault_config::FaultConfig;
use crate::fault_effects::FaultEffects;
use crate::sensor_draws::SensorDraws;

/// What a stage knows about the tick it is applied at.
#[derive(Debug, Clone, Copy)]
pub(crate) struct StageTick<'a> {
    /// The draws and the map.
    pub(crate) draws: &'a SensorDraws,
    /// The fault's index in the schedule (the draws' `fault_index`).
    pub(crate) fault: usize,
    /// The control tick.
    pub(crate) tick: u64,
    /// True when the tick is in the fault's window.
    pub(crate) active: bool,
}

/// What one kind of sensor fault does to a value.
pub(crate) trait SensorAction {
    /// The value it alters: a scan (`None`: no scan this tick) or an odometry sample.
    type Value;

    /// Its place in the sensor's pipeline (lower first).
    fn stage(&self) -> u8;

    /// The value after this stage. Called on every tick, in the window or not (the
    /// stages with memory need every tick; the others pass the value on outside it).
    fn apply(
        &mut self,
        at: StageTick<'_>,
        value: Self::Value,
        effects: &mut FaultEffects,
    ) -> Self::Value;
}

/// One sensor fault with its window and counters.
#[derive(Debug, Clone)]
pub(crate) struct SensorFault<A> {
    /// Index in the schedule.
    pub(crate) index: usize,
    start_s: f64,
    end_s: f64,
    /// What it does.
    pub(crate) action: A,
    /// What it did so far.
    pub(crate) effects: FaultEffects,
}

impl<A: SensorAction> SensorFault<A> {
    /// Fault `index` of the schedule, `fault`, doing `action`.
    pub(crate) fn new(index: usize, fault: &FaultConfig, action: A) -> Self {
        Self {
            index,
            start_s: fault.start_s,
            end_s: fault.end_s,
            action,
            effects: FaultEffects::default(),
        }
    }

    /// The value of tick `tick` at `time_s` after this stage; counts the window's ticks.
    pub(crate) fn apply(
        &mut self,
        draws: &SensorDraws,
        tick: u64,
        time_s: f64,
        value: A::Value,
    ) -> A::Value {
        let active = self.start_s <= time_s && time_s < self.end_s;
        if active {
            self.effects.ticks_in_window += 1;
        }
        let at = StageTick {
            draws,
            fault: self.index,
            tick,
            active,
        };
        self.action.apply(at, value, &mut self.effects)
    }
}
