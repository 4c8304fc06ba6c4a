//! [`MemoryStage`]: the two sensor stages with memory, `stuck` and `latency`, written once
//! for both sensors over a [`Reading`] (a lidar scan that may be absent, or an odometry
//! sample).
//!
//! # Model
//!
//! - `stuck`: every reading in the window is the last reading that reached the stage
//!   before the window; a tick without a reading stays without; with no earlier reading,
//!   [`Reading::empty`] (an empty scan, zero odometry). Counted: `samples_frozen`, per
//!   reading replaced.
//! - `latency` N: the value delivered at tick k is the one that reached the stage at tick
//!   k − N (possibly "no scan"); before tick N there is none, [`Reading::nothing`] (no
//!   scan, zero odometry). At the window's end the output jumps back to the present.
//!   Counted: `samples_delayed`, per tick in the window.
//!
//! Both see every tick, in the window or not, so that their memory is of the ticks before
//! it. Where the stage sits in a sensor's pipeline is the sensor's action's.

use std::collections::VecDeque;

use estimator::{LandmarkObservation, Odometry};

use crate::fault_effects::FaultEffects;
use crate::fault_kind::FaultKind;
use crate::param_words::Sensor;

/// A sensor's value at one tick, as the stages with memory see it.
pub(crate) trait Reading: Clone {
    /// The sensor it comes from.
    const SENSOR: Sensor;
    /// False for a tick without a reading (no scan this tick).
    fn is_present(&self) -> bool;
    /// What a stuck sensor with nothing to repeat delivers.
    fn empty() -> Self;
    /// What a late sensor delivers before its first reading is old enough.
    fn nothing() -> Self;
}

/// A lidar scan; `None` is a tick without a scan.
impl Reading for Option<Vec<LandmarkObservation>> {
    const SENSOR: Sensor = Sensor::Lidar;

    fn is_present(&self) -> bool {
        self.is_some()
    }

    /// An empty scan: the sensor still delivers at its rate.
    fn empty() -> Self {
        Some(Vec::new())
    }

    /// No scan.
    fn nothing() -> Self {
        None
    }
}

/// An odometry sample, present at every tick.
impl Reading for Odometry {
    const SENSOR: Sensor = Sensor::Odometry;

    fn is_present(&self) -> bool {
        true
    }

    /// Zero speed and turn rate.
    fn empty() -> Self {
        Odometry::default()
    }

    /// Zero speed and turn rate.
    fn nothing() -> Self {
        Odometry::default()
    }
}

/// `stuck` or `latency` on one sensor, with its memory.
#[derive(Debug, Clone)]
pub(crate) enum MemoryStage<T> {
    /// `stuck`: repeats `last`.
    Stuck {
        /// The last reading before the window, once there is one.
        last: Option<T>,
    },
    /// `latency`: delivers the oldest of the last `ticks + 1` values.
    Latency {
        /// N \[control ticks\].
        ticks: usize,
        /// The values of the last `ticks + 1` ticks, oldest first.
        history: VecDeque<T>,
    },
}

impl<T: Reading> MemoryStage<T> {
    /// The stage of `kind` if it is `stuck` or `latency` of this reading's sensor.
    pub(crate) fn of(kind: &FaultKind) -> Option<Self> {
        match *kind {
            FaultKind::Stuck { sensor } if sensor == T::SENSOR => {
                Some(MemoryStage::Stuck { last: None })
            }
            FaultKind::Latency { sensor, ticks } if sensor == T::SENSOR => {
                Some(MemoryStage::Latency {
                    ticks: usize::try_from(ticks).unwrap_or(usize::MAX),
                    history: VecDeque::new(),
                })
            }
            _ => None,
        }
    }

    /// The value delivered at this tick; `active`: the tick is in the window.
    pub(crate) fn apply(&mut self, active: bool, value: T, effects: &mut FaultEffects) -> T {
        match self {
            MemoryStage::Stuck { last } => {
                if !active {
                    if value.is_present() {
                        *last = Some(value.clone());
                    }
                    return value;
                }
                if !value.is_present() {
                    return value;
                }
                effects.samples_frozen += 1;
                last.clone().unwrap_or_else(T::empty)
            }
            MemoryStage::Latency { ticks, history } => {
                let kept = ticks.saturating_add(1);
                history.push_back(value.clone());
                while history.len() > kept {
                    history.pop_front();
                }
                if !active {
                    return value;
                }
                effects.samples_delayed += 1;
                if history.len() == kept {
                    history.front().cloned().unwrap_or_else(T::nothing)
                } else {
                    T::nothing()
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::spec::parse_spec;
    use crate::unit_draw::unit_draw;

    type Scan = Vec<LandmarkObservation>;

    /// One tick of a test stream: in the window or not, and both sensors' readings.
    #[derive(Debug, Clone)]
    struct Tick {
        active: bool,
        scan: Option<Scan>,
        odometry: Odometry,
    }

    /// Windows switching on and off at random ticks, scans now and then of 0 to 3
    /// observations, odometry changing every tick.
    fn stream(seed: u64) -> Vec<Tick> {
        let mut active = false;
        (0..400u64)
            .map(|tick| {
                if unit_draw(seed, 0, tick, 0) < 0.05 {
                    active = !active;
                }
                let scan = (unit_draw(seed, 0, tick, 1) < 0.4).then(|| {
                    let n = (unit_draw(seed, 0, tick, 2) * 4.0) as usize;
                    (0..n)
                        .map(|id| LandmarkObservation {
                            landmark_id: id,
                            range_m: tick as f64 + id as f64 * 0.1,
                            bearing_rad: unit_draw(seed, 0, tick, 3),
                        })
                        .collect()
                });
                let odometry = Odometry {
                    v_mps: unit_draw(seed, 0, tick, 4),
                    omega_radps: tick as f64,
                };
                Tick {
                    active,
                    scan,
                    odometry,
                }
            })
            .collect()
    }

    /// The module doc's `stuck`, from the whole stream: at tick k in the window, the
    /// last reading at a tick before k outside the window (a tick without one stays so).
    fn stuck_model<T: Reading>(active: &[bool], readings: &[T], k: usize) -> T {
        if !active[k] || !readings[k].is_present() {
            return readings[k].clone();
        }
        (0..k)
            .rev()
            .find(|&j| !active[j] && readings[j].is_present())
            .map_or_else(T::empty, |j| readings[j].clone())
    }

    /// The module doc's `latency` N: at tick k in the window, the reading of tick k − N.
    fn latency_model<T: Reading>(active: &[bool], readings: &[T], k: usize, n: usize) -> T {
        match k.checked_sub(n) {
            _ if !active[k] => readings[k].clone(),
            Some(then) => readings[then].clone(),
            None => T::nothing(),
        }
    }

    /// Runs `spec`'s stage of `T`'s sensor over `readings` against the model; returns the
    /// counters.
    fn check_against_model<T: Reading + PartialEq + std::fmt::Debug>(
        spec: &str,
        active: &[bool],
        readings: &[T],
    ) -> FaultEffects {
        let kind = parse_spec(spec)
            .unwrap_or_else(|e| panic!("{spec}: {e}"))
            .kind;
        let mut stage = MemoryStage::<T>::of(&kind).unwrap_or_else(|| panic!("{spec}"));
        let mut effects = FaultEffects::default();
        for k in 0..readings.len() {
            let expected = match kind {
                FaultKind::Latency { ticks, .. } => {
                    latency_model(active, readings, k, ticks as usize)
                }
                _ => stuck_model(active, readings, k),
            };
            let got = stage.apply(active[k], readings[k].clone(), &mut effects);
            assert_eq!(got, expected, "{spec}: tick {k}");
        }
        effects
    }

    #[test]
    fn one_stage_serves_both_sensors_as_the_model_says() {
        for seed in 0..20 {
            let ticks = stream(seed);
            let active: Vec<bool> = ticks.iter().map(|t| t.active).collect();
            let scans: Vec<Option<Scan>> = ticks.iter().map(|t| t.scan.clone()).collect();
            let odometry: Vec<Odometry> = ticks.iter().map(|t| t.odometry).collect();
            let in_window = active.iter().filter(|a| **a).count() as u64;
            let scans_in_window = ticks
                .iter()
                .filter(|t| t.active && t.scan.is_some())
                .count() as u64;

            let lidar = check_against_model("stuck@0..1:sensor=lidar", &active, &scans);
            assert_eq!(lidar.samples_frozen, scans_in_window, "seed {seed}");
            let odo = check_against_model("stuck@0..1:sensor=odometry", &active, &odometry);
            assert_eq!(odo.samples_frozen, in_window, "seed {seed}");
            for n in [1, 2, 5, 17, 1000] {
                let lidar_spec = format!("latency@0..1:sensor=lidar,ticks={n}");
                let odometry_spec = format!("latency@0..1:sensor=odometry,ticks={n}");
                for effects in [
                    check_against_model(&lidar_spec, &active, &scans),
                    check_against_model(&odometry_spec, &active, &odometry),
                ] {
                    assert_eq!(effects.samples_delayed, in_window, "ticks={n}, seed {seed}");
                    assert_eq!(effects.samples_frozen, 0, "ticks={n}, seed {seed}");
                }
            }
        }
    }

    #[test]
    fn with_nothing_to_repeat_a_stuck_sensor_delivers_an_empty_reading() {
        let mut effects = FaultEffects::default();
        let kind = |spec: &str| parse_spec(spec).unwrap().kind;
        let mut lidar = MemoryStage::<Option<Scan>>::of(&kind("stuck@0..1:sensor=lidar")).unwrap();
        assert_eq!(lidar.apply(true, None, &mut effects), None);
        assert_eq!(lidar.apply(true, Some(vec![]), &mut effects), Some(vec![]));
        let mut odometry =
            MemoryStage::<Odometry>::of(&kind("stuck@0..1:sensor=odometry")).unwrap();
        let moving = Odometry {
            v_mps: 1.0,
            omega_radps: 0.1,
        };
        assert_eq!(
            odometry.apply(true, moving, &mut effects),
            Odometry::default()
        );
        assert_eq!(effects.samples_frozen, 2);
    }

    #[test]
    fn only_its_own_sensor_and_kinds_make_a_stage() {
        let kind = |spec: &str| parse_spec(spec).unwrap().kind;
        for (spec, lidar, odometry) in [
            ("stuck@1..2:sensor=lidar", true, false),
            ("stuck@1..2:sensor=odometry", false, true),
            ("latency@1..2:sensor=lidar", true, false),
            ("latency@1..2:sensor=odometry", false, true),
            ("noise-scale@1..2:sensor=lidar", false, false),
            ("delay@1..2:topic=lidar", false, false),
        ] {
            let kind = kind(spec);
            assert_eq!(
                MemoryStage::<Option<Scan>>::of(&kind).is_some(),
                lidar,
                "{spec}"
            );
            assert_eq!(
                MemoryStage::<Odometry>::of(&kind).is_some(),
                odometry,
                "{spec}"
            );
        }
    }
}
