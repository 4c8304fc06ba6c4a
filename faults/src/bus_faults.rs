//! [`BusFaults`]: the decisions of the schedule's bus faults (`drop`, `delay`) for one
//! message, and their counters.
//!
//! # Model
//!
//! A message on `topic` published at control tick k and sim time t is
//!
//! - dropped when some active `drop` fault i on that topic has
//!   `unit_draw(seed, i, k, 0) < probability` (stateless, so the publisher in its own
//!   process and the in-process runner decide the same; several `drop` faults on one
//!   topic drop independently, the count goes to the first that drops);
//! - otherwise delivered `Σ ticks` control ticks late over the active `delay` faults on
//!   that topic (0 when none is active).
//!
//! Windows are `[start_s, end_s)`. The shell holds the delayed messages and does the
//! dropping; this file decides and counts, nothing else.

use crate::fault_effects::FaultEffects;
use crate::fault_kind::FaultKind;
use crate::fault_schedule::FaultSchedule;
use crate::param_words::BusTopic;
use crate::unit_draw::unit_draw;

/// What to do with one message.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Delivery {
    /// Do not deliver it.
    Dropped,
    /// Deliver it this many control ticks late (0 = now).
    Deliver {
        /// Delay \[control ticks\].
        delay_ticks: u64,
    },
}

/// The schedule's bus faults with their counters.
#[derive(Debug, Clone)]
pub struct BusFaults {
    seed: u64,
    faults: Vec<BusFault>,
}

#[derive(Debug, Clone)]
struct BusFault {
    index: usize,
    start_s: f64,
    end_s: f64,
    topic: BusTopic,
    action: BusAction,
    effects: FaultEffects,
}

#[derive(Debug, Clone, Copy)]
enum BusAction {
    Drop { probability: f64 },
    Delay { ticks: u64 },
}

impl BusFault {
    fn acts_on(&self, topic: BusTopic, time_s: f64) -> bool {
        self.topic == topic && self.start_s <= time_s && time_s < self.end_s
    }

    fn drops(&self, seed: u64, tick: u64) -> bool {
        match self.action {
            BusAction::Drop { probability } => unit_draw(seed, self.index, tick, 0) < probability,
            BusAction::Delay { .. } => false,
        }
    }

    fn delay_ticks(&self) -> u64 {
        match self.action {
            BusAction::Delay { ticks } => ticks,
            BusAction::Drop { .. } => 0,
        }
    }
}

impl BusFaults {
    /// The bus faults of `schedule` (other groups are ignored), drawing from `seed`.
    pub fn new(schedule: &FaultSchedule, seed: u64) -> Self {
        let faults = schedule
            .faults
            .iter()
            .enumerate()
            .filter_map(|(index, fault)| {
                let (topic, action) = match fault.kind {
                    FaultKind::Drop { topic, probability } => {
                        (topic, BusAction::Drop { probability })
                    }
                    FaultKind::Delay { topic, ticks } => (topic, BusAction::Delay { ticks }),
                    _ => return None,
                };
                Some(BusFault {
                    index,
                    start_s: fault.start_s,
                    end_s: fault.end_s,
                    topic,
                    action,
                    effects: FaultEffects::default(),
                })
            })
            .collect();
        Self { seed, faults }
    }

    /// True when the message on `topic` of tick `tick` at `time_s` is dropped.
    /// Pure: the same answer every time it is asked.
    pub fn drops(&self, topic: BusTopic, tick: u64, time_s: f64) -> bool {
        self.faults
            .iter()
            .any(|f| f.acts_on(topic, time_s) && f.drops(self.seed, tick))
    }

    /// The delay of messages on `topic` at `time_s` \[control ticks\] (0 = none).
    pub fn delay_ticks(&self, topic: BusTopic, time_s: f64) -> u64 {
        self.faults
            .iter()
            .filter(|f| f.acts_on(topic, time_s))
            .map(BusFault::delay_ticks)
            .fold(0, u64::saturating_add)
    }

    /// [`Self::drops`] and [`Self::delay_ticks`] for one message, counted in the effects.
    /// Call once per message published.
    pub fn apply(&mut self, topic: BusTopic, tick: u64, time_s: f64) -> Delivery {
        let seed = self.seed;
        let mut dropped = false;
        for fault in self.faults.iter_mut().filter(|f| f.acts_on(topic, time_s)) {
            fault.effects.messages_in_window += 1;
            if !dropped && fault.drops(seed, tick) {
                fault.effects.messages_dropped += 1;
                dropped = true;
            }
        }
        if dropped {
            return Delivery::Dropped;
        }
        let mut delay_ticks = 0u64;
        for fault in self.faults.iter_mut().filter(|f| f.acts_on(topic, time_s)) {
            if let BusAction::Delay { ticks } = fault.action {
                fault.effects.messages_delayed += 1;
                delay_ticks = delay_ticks.saturating_add(ticks);
            }
        }
        Delivery::Deliver { delay_ticks }
    }

    /// What each bus fault did so far, by schedule index, in index order.
    pub fn effects(&self) -> Vec<(usize, FaultEffects)> {
        self.faults.iter().map(|f| (f.index, f.effects)).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::spec::parse_spec;

    fn bus(specs: &[&str], seed: u64) -> BusFaults {
        let schedule = FaultSchedule::new(specs.iter().map(|s| parse_spec(s).unwrap()).collect());
        BusFaults::new(&schedule, seed)
    }

    fn time(tick: u64) -> f64 {
        tick as f64 / 50.0
    }

    #[test]
    fn drop_at_p_0_2_drops_about_a_fifth_of_one_topic_in_the_window() {
        let mut f = bus(&["drop@0..1000:topic=odometry,probability=0.2"], 9);
        let mut dropped = 0u64;
        for tick in 0..10_000 {
            let pure = f.drops(BusTopic::Odometry, tick, time(tick));
            let applied = f.apply(BusTopic::Odometry, tick, time(tick));
            assert_eq!(applied == Delivery::Dropped, pure, "tick {tick}");
            dropped += u64::from(pure);
            assert!(!f.drops(BusTopic::Lidar, tick, time(tick)));
        }
        let fraction = dropped as f64 / 10_000.0;
        assert!((fraction - 0.2).abs() <= 0.015, "drop fraction {fraction}");
        let (index, effects) = f.effects()[0];
        assert_eq!(index, 0);
        assert_eq!(effects.messages_dropped, dropped);
        assert_eq!(effects.messages_in_window, 10_000);
    }

    #[test]
    fn nothing_is_dropped_outside_the_half_open_window() {
        let f = bus(&["drop@10..20:topic=command,probability=1"], 9);
        assert!(!f.drops(BusTopic::Command, 499, 9.98));
        assert!(f.drops(BusTopic::Command, 500, 10.0));
        assert!(f.drops(BusTopic::Command, 999, 19.98));
        assert!(!f.drops(BusTopic::Command, 1000, 20.0));
    }

    #[test]
    fn two_drops_on_one_topic_are_independent() {
        let f = bus(
            &[
                "drop@0..1000:topic=lidar,probability=0.5",
                "drop@0..1000:topic=lidar,probability=0.5",
            ],
            4,
        );
        let dropped = (0..10_000)
            .filter(|&k| f.drops(BusTopic::Lidar, k, time(k)))
            .count();
        // 1 - 0.5 · 0.5 = 0.75 if independent (0.5 if they drew the same numbers).
        let fraction = dropped as f64 / 10_000.0;
        assert!((fraction - 0.75).abs() < 0.015, "{fraction}");
    }

    #[test]
    fn delays_add_up_while_active_and_are_counted() {
        let mut f = bus(
            &[
                "delay@10..20:topic=estimate,ticks=3",
                "delay@15..30:topic=estimate,ticks=2",
                "drop@0..100:topic=estimate,probability=0.5",
            ],
            1,
        );
        assert_eq!(f.delay_ticks(BusTopic::Estimate, 9.99), 0);
        assert_eq!(f.delay_ticks(BusTopic::Estimate, 10.0), 3);
        assert_eq!(f.delay_ticks(BusTopic::Estimate, 15.0), 5);
        assert_eq!(f.delay_ticks(BusTopic::Estimate, 20.0), 2);
        assert_eq!(f.delay_ticks(BusTopic::Command, 15.0), 0);
        let mut delivered = 0;
        for tick in 750..800 {
            match f.apply(BusTopic::Estimate, tick, time(tick)) {
                Delivery::Dropped => {}
                Delivery::Deliver { delay_ticks } => {
                    assert_eq!(delay_ticks, 5);
                    delivered += 1;
                }
            }
        }
        let effects = f.effects();
        assert_eq!(effects[0].1.messages_delayed, delivered);
        assert_eq!(effects[1].1.messages_delayed, delivered);
        assert_eq!(effects[2].1.messages_dropped, 50 - delivered);
        assert!(delivered > 10 && delivered < 40, "{delivered}");
    }

    #[test]
    fn decisions_depend_on_seed_and_tick_only() {
        let a = bus(&["drop@0..1000:topic=odometry,probability=0.3"], 77);
        let b = bus(&["drop@0..1000:topic=odometry,probability=0.3"], 77);
        let c = bus(&["drop@0..1000:topic=odometry,probability=0.3"], 78);
        let forward: Vec<bool> = (0..2000)
            .map(|k| a.drops(BusTopic::Odometry, k, time(k)))
            .collect();
        let mut backward: Vec<bool> = (0..2000)
            .rev()
            .map(|k| b.drops(BusTopic::Odometry, k, time(k)))
            .collect();
        backward.reverse();
        assert_eq!(forward, backward);
        let other: Vec<bool> = (0..2000)
            .map(|k| c.drops(BusTopic::Odometry, k, time(k)))
            .collect();
        assert_ne!(forward, other);
    }
}
