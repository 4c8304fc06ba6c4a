//! [`StampRules`]: what a receiver expects of the stamps on its inputs. A message whose
//! fields are valid but whose stamp is out of place is rejected and counted like an invalid
//! one (`bus::Subscriber::reject_unexpected`), never handed to a core: a buggy or stray
//! sender cannot steer the sim with a command for another tick, nor make the scores blame
//! the EKF with an estimate from nowhere.
//!
//! The rules (`docs/protocol.md`, "Security"):
//! - every stamp's `sim_time_s` is its tick's, `tick / physics_rate_hz` computed in `f64`
//!   (the sim's own clock, so a copied stamp matches bit for bit);
//! - every per-tick message is stamped with a control tick (a multiple of the physics
//!   ticks per control tick);
//! - lockstep: the input of tick k is stamped k ([`StampRules::exactly`]); a stream's
//!   ticks only grow ([`StampRules::after`]);
//! - real time, at the sim: not ahead of the sim's tick, and not older than
//!   [`MAX_AGE_S`] of sim time ([`StampRules::recent`]).

use bus::Stamp;

/// The oldest input a real-time sim still acts on [s of sim time]: far longer than any
/// queue holds at the control rate, far shorter than a run.
pub const MAX_AGE_S: f64 = 10.0;

/// The stamp rules of one run (its physics and control rates).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StampRules {
    physics_rate_hz: f64,
    ticks_per_control: u64,
}

impl StampRules {
    /// The rules for a run of `scenario` (its physics and control rates).
    pub fn new(scenario: &runtime::scenario::Scenario) -> Self {
        Self {
            physics_rate_hz: scenario.sim.physics_rate_hz,
            ticks_per_control: scenario.sim.steps_per_control().max(1),
        }
    }

    /// A per-tick message's stamp: a control tick, with its tick's sim time.
    pub fn control_tick(&self, stamp: &Stamp) -> Result<(), String> {
        if !stamp.tick.is_multiple_of(self.ticks_per_control) {
            return Err(format!(
                "not a control tick (a multiple of {})",
                self.ticks_per_control
            ));
        }
        self.time_of_tick(stamp)
    }

    /// Any stamp: its sim time is its tick's.
    pub fn time_of_tick(&self, stamp: &Stamp) -> Result<(), String> {
        let expected = stamp.tick as f64 / self.physics_rate_hz;
        if stamp.sim_time_s.to_bits() == expected.to_bits() {
            Ok(())
        } else {
            Err(format!(
                "sim_time_s {} is not its tick's ({expected} s)",
                stamp.sim_time_s
            ))
        }
    }

    /// Lockstep: the input of exactly `tick`.
    pub fn exactly(&self, stamp: &Stamp, tick: u64) -> Result<(), String> {
        if stamp.tick != tick {
            return Err(format!("expected tick {tick}"));
        }
        self.time_of_tick(stamp)
    }

    /// A stream's next message: a control tick after `last` (`None`: the first).
    pub fn after(&self, stamp: &Stamp, last: Option<u64>) -> Result<(), String> {
        if let Some(last) = last
            && stamp.tick <= last
        {
            return Err(format!("not after the last one (tick {last})"));
        }
        self.control_tick(stamp)
    }

    /// Real time, at the sim at `now_tick`: a control tick, not ahead, not too old.
    pub fn recent(&self, stamp: &Stamp, now_tick: u64) -> Result<(), String> {
        if stamp.tick > now_tick {
            return Err(format!("ahead of the sim (tick {now_tick})"));
        }
        let max_age_ticks = (MAX_AGE_S * self.physics_rate_hz) as u64;
        if now_tick - stamp.tick > max_age_ticks {
            return Err(format!(
                "more than {MAX_AGE_S} s older than the sim (tick {now_tick})"
            ));
        }
        self.control_tick(stamp)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rules() -> StampRules {
        StampRules::new(&runtime::scenario::Scenario::seed().expect("seed"))
    }

    fn stamp(tick: u64) -> Stamp {
        Stamp::new(tick, tick as f64 / 200.0)
    }

    #[test]
    fn a_copied_stamp_passes_every_rule() {
        let r = rules();
        assert_eq!(r.exactly(&stamp(8), 8), Ok(()));
        assert_eq!(r.after(&stamp(8), Some(4)), Ok(()));
        assert_eq!(r.after(&stamp(0), None), Ok(()));
        assert_eq!(r.recent(&stamp(8), 12), Ok(()));
    }

    #[test]
    fn impossible_stamps_are_refused() {
        let r = rules();
        // What a stray process sent in the probe: tick 2^64-1, sim time -1e300.
        let forged = Stamp::new(u64::MAX, -1e300);
        assert!(r.recent(&forged, 400).is_err());
        assert!(r.after(&forged, Some(4)).is_err());
        assert!(r.exactly(&stamp(12), 8).is_err());
        assert!(r.after(&stamp(4), Some(4)).is_err(), "ticks only grow");
        assert!(r.control_tick(&stamp(6)).is_err(), "not a control tick");
        assert!(r.time_of_tick(&Stamp::new(8, 0.04000001)).is_err());
        assert!(r.recent(&stamp(0), 200 * 11).is_err(), "too old");
        assert!(r.recent(&stamp(16), 12).is_err(), "ahead of the sim");
    }
}
