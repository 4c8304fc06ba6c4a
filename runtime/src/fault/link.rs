//! [`BusLink`]: the bus faults at the receiving end of one topic.

use std::collections::VecDeque;

use faults::{BusFaults, BusTopic, Delivery, FaultEffects, FaultSchedule, MAX_DELAY_TICKS};

/// One receiver's view of a topic under the schedule's `drop` and `delay` faults. Feed it
/// every message in order; it answers what the receiver gets. A `delay` of N ticks hands
/// out the newest message at least N control ticks old (on the lidar topic, at 10 Hz,
/// that is the scan of N control ticks ago or older).
/// The decisions are stateless draws keyed on the tick, so the in-process run and each
/// node process of a multi-process run decide alike.
#[derive(Debug, Clone)]
pub struct BusLink<T> {
    faults: BusFaults,
    topic: BusTopic,
    /// Physics ticks per control tick (delays are in control ticks).
    ticks_per_control: u64,
    /// Messages that got through the drops, by sim tick, newest last; kept only when a
    /// `delay` fault acts on this topic (without one no message is ever handed out late).
    history: VecDeque<(u64, T)>,
    keeps_history: bool,
    lost: u64,
}

impl<T: Clone> BusLink<T> {
    /// The link of `topic` under `schedule`, drawing from `seed`, with messages stamped
    /// in physics ticks, `ticks_per_control` of them a control tick.
    pub fn new(
        schedule: &FaultSchedule,
        seed: u64,
        topic: BusTopic,
        ticks_per_control: u64,
    ) -> Self {
        let keeps_history = schedule.faults.iter().any(
            |fault| matches!(fault.kind, faults::FaultKind::Delay { topic: t, .. } if t == topic),
        );
        Self {
            faults: BusFaults::new(schedule, seed),
            topic,
            ticks_per_control: ticks_per_control.max(1),
            history: VecDeque::new(),
            keeps_history,
            lost: 0,
        }
    }

    /// The message of `tick` at `time_s` arrives: `Some` what the receiver gets now (this
    /// message, or an older one when delayed), `None` when nothing gets through (dropped,
    /// or delayed with nothing old enough yet).
    pub fn pass(&mut self, tick: u64, time_s: f64, message: T) -> Option<T> {
        let delivered = match self.faults.apply(self.topic, tick, time_s) {
            Delivery::Dropped => None,
            Delivery::Deliver { delay_ticks: 0 } => {
                if self.keeps_history {
                    self.history.push_back((tick, message.clone()));
                }
                Some(message)
            }
            Delivery::Deliver { delay_ticks } => {
                self.history.push_back((tick, message));
                let due = tick.checked_sub(delay_ticks.saturating_mul(self.ticks_per_control));
                due.and_then(|due| {
                    self.history
                        .iter()
                        .rev()
                        .find(|(t, _)| *t <= due)
                        .map(|(_, m)| m.clone())
                })
            }
        };
        while self.history.len() as u64 > MAX_DELAY_TICKS + 1 {
            self.history.pop_front();
        }
        if delivered.is_none() {
            self.lost += 1;
        }
        delivered
    }

    /// Arrivals that gave the receiver nothing.
    pub fn lost(&self) -> u64 {
        self.lost
    }

    /// What each bus fault on any topic did at this receiver, by schedule index.
    pub fn effects(&self) -> Vec<(usize, FaultEffects)> {
        self.faults.effects()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn schedule(specs: &[&str]) -> FaultSchedule {
        FaultSchedule::new(
            specs
                .iter()
                .map(|s| faults::parse_spec(s).expect("spec"))
                .collect(),
        )
    }

    /// Messages `0..n` through `link`, message `k` sent at physics tick `k * ticks_apart`
    /// and at `k * apart_s` seconds; what came out at each.
    fn pass_all(
        link: &mut BusLink<u64>,
        n: u64,
        ticks_apart: u64,
        apart_s: f64,
    ) -> Vec<Option<u64>> {
        (0..n)
            .map(|k| link.pass(k * ticks_apart, k as f64 * apart_s, k))
            .collect()
    }

    #[test]
    fn without_faults_every_message_passes_unchanged() {
        let mut link = BusLink::new(&schedule(&[]), 1, BusTopic::Odometry, 4);
        let got = pass_all(&mut link, 100, 4, 0.02);
        assert_eq!(got, (0..100).map(Some).collect::<Vec<_>>());
        assert_eq!(link.lost(), 0);
    }

    #[test]
    fn drops_act_only_on_their_topic_and_window_at_about_their_rate() {
        let s = schedule(&["drop@10..30:topic=odometry,probability=0.2"]);
        let mut odometry = BusLink::new(&s, 7, BusTopic::Odometry, 4);
        let mut lidar = BusLink::new(&s, 7, BusTopic::Lidar, 4);
        let (mut lost_in, mut lost_out) = (0, 0);
        for k in 0..2500u64 {
            let t = k as f64 * 0.02;
            let got = odometry.pass(k * 4, t, k);
            assert_eq!(lidar.pass(k * 4, t, k), Some(k));
            match got {
                None if (10.0..30.0).contains(&t) => lost_in += 1,
                None => lost_out += 1,
                Some(v) => assert_eq!(v, k),
            }
        }
        assert_eq!(lost_out, 0);
        // 1000 ticks in the window at p = 0.2: 200 ± 4σ (σ = 12.6).
        assert!((150..=250).contains(&lost_in), "{lost_in}");
        assert_eq!(odometry.effects()[0].1.messages_dropped, lost_in);
    }

    #[test]
    fn a_delay_on_a_slower_topic_counts_control_ticks_not_messages() {
        // Scans every 5th control tick (20 physics ticks), delayed 5 control ticks: each
        // scan comes out one scan late.
        let s = schedule(&["delay@0..10:topic=lidar,ticks=5"]);
        let mut link = BusLink::new(&s, 3, BusTopic::Lidar, 4);
        let got = pass_all(&mut link, 20, 20, 0.1);
        assert_eq!(got[0], None, "nothing old enough yet");
        assert_eq!(got[1], Some(0));
        assert_eq!(got[7], Some(6));
    }

    #[test]
    fn a_delay_hands_out_the_message_n_ticks_old() {
        let s = schedule(&["delay@1..2:topic=estimate,ticks=5"]);
        // 4 physics ticks a control tick: the message of control tick k has tick 4k.
        let mut link = BusLink::new(&s, 3, BusTopic::Estimate, 4);
        let got = pass_all(&mut link, 150, 4, 0.02);
        // Before 1 s: on time; inside: 5 ticks late; after 2 s: on time again.
        assert_eq!(got[49], Some(49));
        assert_eq!(got[50], Some(45));
        assert_eq!(got[99], Some(94));
        assert_eq!(got[100], Some(100));
    }
}
