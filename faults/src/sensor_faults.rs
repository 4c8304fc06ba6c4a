//! [`SensorFaults`]: the pure application of the schedule's sensor faults to the
//! odometry and lidar values of each control tick.
//!
//! # Model
//!
//! The sim shell calls [`SensorFaults::apply_odometry`] and [`SensorFaults::apply_scan`]
//! once per control tick, in tick order, in both run modes (every tick, also outside the
//! windows and on ticks without a scan: `stuck` and `latency` keep their memory from it).
//! Each fault is a stage; a value passes the active stages in this fixed order, faults of
//! the same stage in schedule order:
//!
//! ```text
//! lidar:    landmark-missing → range-bias, bearing-bias → noise-scale → outliers → ghost
//!           → stuck → latency → lidar-dropout
//! odometry: odometry-scale → odometry-bias, gyro-bias → noise-scale → stuck → latency
//! ```
//!
//! i.e. the readings are corrupted first, then the sensor freezes or lags, and a dropout
//! last so that nothing at all arrives in its window. Per stage:
//!
//! - `range-bias`: r + b; `bearing-bias`: wrap(β + b); `odometry-scale`: v·s;
//!   `odometry-bias`: v + b; `gyro-bias`: ω + b (exact; a negative range is left as is).
//! - `noise-scale`: x + σ₀·√(f² − 1)·z, z ~ N(0, 1), so the sensor's total std, with its
//!   nominal σ₀ already in x, is f·σ₀ (independent Gaussians add in variance).
//! - `outliers`: with probability p, r ← U·r_max (U uniform in \[0, 1)); id and bearing kept.
//! - `ghost`: with probability p per non-empty scan, a copy of one observation (uniformly
//!   chosen) is appended with another existing landmark's id (uniformly chosen).
//! - `stuck`: every value in the window is the last value that reached the stage before
//!   the window (a scan tick delivers the last pre-window scan, ticks without a scan stay
//!   without); with no earlier value, zero odometry / an empty scan.
//! - `latency` N: the value delivered at tick k is the one that reached the stage at tick
//!   k − N (for scans possibly "no scan"); before tick N there is none: zero odometry / no scan.
//!   At the window's end the output jumps back to the present (N ticks are never delivered).
//! - `lidar-dropout`: a scan becomes `None` (no scan this tick) and is counted, with its
//!   observations, in [`FaultEffects`]. `None` rather than an empty scan so that the
//!   estimator sees exactly what it sees between scans: nothing.
//!
//! Random decisions use [`unit_draw`](fn@crate::unit_draw)`(seed, fault_index, tick, sub_index)`, never a
//! stream, so they do not depend on call order or on the other faults. Per observation the
//! sub-index is `4·landmark_id + j` (j = 0..3), so a landmark's draws do not depend on its
//! place in the scan (two observations of one id in one scan share their draws).
//!
//! This file owns the pipelines: it makes the stages of the schedule's sensor faults,
//! orders them and passes each value through them. The stages are
//! [`LidarAction`] and [`OdometryAction`], with `stuck` and `latency` written once for
//! both sensors ([`crate::memory_stage::MemoryStage`]); a stage's window and counters are
//! [`SensorFault`]'s, the draws [`SensorDraws`]'.
//!
//! Slip, kidnap, bus and process faults are not applied here (see the crate doc).

use estimator::{LandmarkObservation, Odometry};

use crate::fault_effects::FaultEffects;
use crate::fault_schedule::FaultSchedule;
use crate::lidar_action::LidarAction;
use crate::nominal_noise::NominalNoise;
use crate::odometry_action::OdometryAction;
use crate::sensor_draws::SensorDraws;
use crate::sensor_fault::{SensorAction, SensorFault};

/// The schedule's sensor faults with their memory and counters.
#[derive(Debug, Clone)]
pub struct SensorFaults {
    draws: SensorDraws,
    /// Lidar stages, sorted by (stage, fault index).
    lidar: Vec<SensorFault<LidarAction>>,
    /// Odometry stages, sorted by (stage, fault index).
    odometry: Vec<SensorFault<OdometryAction>>,
}

impl SensorFaults {
    /// The sensor faults of `schedule` (other groups are ignored), drawing from `seed`.
    /// `nominal` is the sensors' own noise (for `noise-scale`), `landmark_ids` the map's
    /// ids (for `ghost`). The schedule should have passed [`FaultSchedule::validate`];
    /// an invalid one does not panic but may do nothing or produce NaN.
    pub fn new(
        schedule: &FaultSchedule,
        seed: u64,
        nominal: NominalNoise,
        landmark_ids: &[usize],
    ) -> Self {
        let mut lidar = Vec::new();
        let mut odometry = Vec::new();
        for (index, fault) in schedule.faults.iter().enumerate() {
            if let Some(action) = LidarAction::of(&fault.kind) {
                lidar.push(SensorFault::new(index, fault, action));
            } else if let Some(action) = OdometryAction::of(&fault.kind) {
                odometry.push(SensorFault::new(index, fault, action));
            }
        }
        lidar.sort_by_key(|f| (f.action.stage(), f.index));
        odometry.sort_by_key(|f| (f.action.stage(), f.index));
        Self {
            draws: SensorDraws::new(seed, nominal, landmark_ids),
            lidar,
            odometry,
        }
    }

    /// Overrides the nominal lidar noise of one landmark (the sim's posts can differ).
    pub fn with_landmark_noise(
        mut self,
        landmark_id: usize,
        range_std_m: f64,
        bearing_std_rad: f64,
    ) -> Self {
        self.draws
            .set_landmark_noise(landmark_id, range_std_m, bearing_std_rad);
        self
    }

    /// The odometry sample of control tick `tick` at sim time `time_s`, as the faulty
    /// sensor delivers it. Call once per tick, in order.
    pub fn apply_odometry(&mut self, tick: u64, time_s: f64, odometry: Odometry) -> Odometry {
        self.odometry.iter_mut().fold(odometry, |value, fault| {
            fault.apply(&self.draws, tick, time_s, value)
        })
    }

    /// The lidar scan of control tick `tick` (`None`: no scan this tick), as the faulty
    /// sensor delivers it. Call once per tick, in order, also on ticks without a scan.
    pub fn apply_scan(
        &mut self,
        tick: u64,
        time_s: f64,
        scan: Option<Vec<LandmarkObservation>>,
    ) -> Option<Vec<LandmarkObservation>> {
        self.lidar.iter_mut().fold(scan, |value, fault| {
            fault.apply(&self.draws, tick, time_s, value)
        })
    }

    /// What each sensor fault did so far, by schedule index, in index order.
    pub fn effects(&self) -> Vec<(usize, FaultEffects)> {
        let mut effects: Vec<(usize, FaultEffects)> = self
            .lidar
            .iter()
            .map(|f| (f.index, f.effects))
            .chain(self.odometry.iter().map(|f| (f.index, f.effects)))
            .collect();
        effects.sort_by_key(|(index, _)| *index);
        effects
    }
}

#[cfg(test)]
mod tests {
    use geometry::wrap_angle;

    use super::*;
    use crate::lidar_action::Scan;
    use crate::spec::parse_spec;
    use crate::test_support::{IDS, faults, full_scan, nominal, obs, odometry_at, scan_at, time};

    #[test]
    fn dropout_removes_every_scan_in_the_half_open_window_and_nothing_else() {
        let mut f = faults(&["lidar-dropout@20..25"], 1);
        for tick in 0..2000 {
            let out = f.apply_scan(tick, time(tick), scan_at(tick));
            if (20.0..25.0).contains(&time(tick)) {
                assert_eq!(out, None, "tick {tick}");
            } else {
                assert_eq!(out, scan_at(tick), "tick {tick}");
            }
        }
        // The edges: tick 1000 is t = 20 s (dropped), tick 1250 is t = 25 s (delivered).
        let mut edge = faults(&["lidar-dropout@20..25"], 1);
        assert_eq!(edge.apply_scan(1000, 20.0, Some(full_scan(0))), None);
        assert_eq!(
            edge.apply_scan(1250, 25.0, Some(full_scan(0))),
            Some(full_scan(0))
        );

        let effects = f.effects();
        assert_eq!(effects.len(), 1);
        let (index, e) = effects[0];
        assert_eq!(index, 0);
        assert_eq!(e.ticks_in_window, 250);
        assert_eq!(e.scans_dropped, 50);
        assert_eq!(e.observations_removed, 300);
        assert_eq!(e.observations_corrupted, 0);
    }

    #[test]
    fn outliers_replace_about_p_of_the_ranges_with_uniform_ones() {
        let mut f = faults(&["outliers@0..100:probability=0.1,max_range_m=30"], 7);
        let ids: Vec<usize> = (0..10).collect();
        let (mut total, mut replaced, mut sum_replaced) = (0usize, 0usize, 0.0);
        for tick in 0..1000u64 {
            let scan: Scan = ids
                .iter()
                .map(|&id| obs(id, 100.0 + id as f64, 0.3))
                .collect();
            let out = f.apply_scan(tick, time(tick), Some(scan.clone())).unwrap();
            assert_eq!(out.len(), scan.len());
            for (before, after) in scan.iter().zip(&out) {
                assert_eq!(after.landmark_id, before.landmark_id);
                assert_eq!(after.bearing_rad, before.bearing_rad);
                total += 1;
                if after.range_m != before.range_m {
                    assert!((0.0..30.0).contains(&after.range_m), "{}", after.range_m);
                    replaced += 1;
                    sum_replaced += after.range_m;
                }
            }
        }
        assert_eq!(total, 10_000);
        let fraction = replaced as f64 / total as f64;
        assert!(
            (fraction - 0.1).abs() <= 0.01,
            "outlier fraction {fraction}"
        );
        // Uniform on [0, 30): mean 15, std of the mean 8.66/√1000 ≈ 0.27.
        let mean = sum_replaced / replaced as f64;
        assert!((mean - 15.0).abs() < 1.1, "mean spurious range {mean}");
        assert_eq!(f.effects()[0].1.observations_corrupted, replaced as u64);
    }

    #[test]
    fn biases_are_exact_inside_the_window_and_absent_outside() {
        let mut f = faults(
            &[
                "range-bias@10..20:bias_m=0.5",
                "bearing-bias@10..20:bias_deg=5",
                "odometry-scale@10..20:scale=1.05",
                "odometry-bias@10..20:v_bias_mps=0.1",
                "gyro-bias@10..20:bias_radps=0.02",
            ],
            3,
        );
        let scan = vec![obs(0, 12.0, 0.25), obs(1, 7.5, 3.1)];
        let odo = Odometry {
            v_mps: 2.0,
            omega_radps: -0.4,
        };
        for (tick, t, inside) in [
            (499, 9.98, false),
            (500, 10.0, true),
            (999, 19.98, true),
            (1000, 20.0, false),
        ] {
            let out_scan = f.apply_scan(tick, t, Some(scan.clone())).unwrap();
            let out_odo = f.apply_odometry(tick, t, odo);
            if inside {
                let bias = 5f64.to_radians();
                assert_eq!(out_scan[0], obs(0, 12.0 + 0.5, 0.25 + bias));
                // 3.1 rad + 5 deg passes π and wraps to the negative side.
                assert_eq!(out_scan[1], obs(1, 7.5 + 0.5, wrap_angle(3.1 + bias)));
                assert!(out_scan[1].bearing_rad < 0.0);
                assert_eq!(out_odo.v_mps, 2.0 * 1.05 + 0.1);
                assert_eq!(out_odo.omega_radps, -0.4 + 0.02);
            } else {
                assert_eq!(out_scan, scan, "t = {t}");
                assert_eq!(out_odo, odo, "t = {t}");
            }
        }
        let effects = f.effects();
        assert_eq!(
            effects.iter().map(|(i, _)| *i).collect::<Vec<_>>(),
            [0, 1, 2, 3, 4]
        );
        assert_eq!(effects[0].1.observations_corrupted, 4);
        assert_eq!(effects[2].1.odometry_samples_altered, 2);
    }

    #[test]
    fn stuck_odometry_repeats_the_last_value_before_the_window() {
        let mut f = faults(&["stuck@10..15:sensor=odometry"], 0);
        for tick in 0..1000 {
            let out = f.apply_odometry(tick, time(tick), odometry_at(tick));
            let expected = if (500..750).contains(&tick) {
                odometry_at(499)
            } else {
                odometry_at(tick)
            };
            assert_eq!(out, expected, "tick {tick}");
        }
        assert_eq!(f.effects()[0].1.samples_frozen, 250);
    }

    #[test]
    fn stuck_lidar_repeats_the_last_scan_and_keeps_the_scan_rate() {
        let mut f = faults(&["stuck@10..15:sensor=lidar"], 0);
        for tick in 0..1000 {
            let out = f.apply_scan(tick, time(tick), scan_at(tick));
            if (500..750).contains(&tick) {
                // The last scan before 10 s was at tick 495.
                assert_eq!(out, scan_at(tick).map(|_| full_scan(495)), "tick {tick}");
            } else {
                assert_eq!(out, scan_at(tick), "tick {tick}");
            }
        }
        assert_eq!(f.effects()[0].1.samples_frozen, 50);
        // Stuck from the first tick: nothing to repeat, so empty scans.
        let mut from_start = faults(&["stuck@0..1:sensor=lidar"], 0);
        assert_eq!(from_start.apply_scan(0, 0.0, scan_at(0)), Some(vec![]));
        assert_eq!(
            from_start.apply_odometry(0, 0.0, odometry_at(0)),
            odometry_at(0)
        );
    }

    #[test]
    fn latency_shifts_the_values_by_n_ticks_inside_the_window() {
        let mut f = faults(
            &[
                "latency@10..20:sensor=odometry,ticks=5",
                "latency@10..20:sensor=lidar,ticks=3",
            ],
            0,
        );
        for tick in 0..1500 {
            let odo = f.apply_odometry(tick, time(tick), odometry_at(tick));
            let scan = f.apply_scan(tick, time(tick), scan_at(tick));
            if (500..1000).contains(&tick) {
                assert_eq!(odo, odometry_at(tick - 5), "tick {tick}");
                assert_eq!(scan, scan_at(tick - 3), "tick {tick}");
            } else {
                assert_eq!(odo, odometry_at(tick), "tick {tick}");
                assert_eq!(scan, scan_at(tick), "tick {tick}");
            }
        }
        let effects = f.effects();
        assert_eq!(effects[0].1.samples_delayed, 500);
        assert_eq!(effects[1].1.samples_delayed, 500);
        // From the very first tick there is nothing N ticks old yet.
        let mut early = faults(&["latency@0..1:sensor=odometry,ticks=2"], 0);
        let outs: Vec<Odometry> = (0..4)
            .map(|k| early.apply_odometry(k, time(k), odometry_at(k)))
            .collect();
        assert_eq!(
            outs,
            [
                Odometry::default(),
                Odometry::default(),
                odometry_at(0),
                odometry_at(1)
            ]
        );
    }

    #[test]
    fn landmark_missing_removes_only_that_landmark() {
        let mut f = faults(&["landmark-missing@0..10:id=2"], 0);
        let out = f.apply_scan(0, 0.0, Some(full_scan(0))).unwrap();
        let expected: Scan = full_scan(0)
            .into_iter()
            .filter(|o| o.landmark_id != 2)
            .collect();
        assert_eq!(out, expected);
        assert_eq!(out.len(), 5);
        assert_eq!(f.apply_scan(1, 0.02, None), None);
        assert_eq!(
            f.apply_scan(500, 10.0, Some(full_scan(0))),
            Some(full_scan(0))
        );
        assert_eq!(f.effects()[0].1.observations_removed, 1);
    }

    #[test]
    fn ghosts_carry_a_wrong_but_existing_id() {
        let mut always = faults(&["ghost@0..100:probability=1"], 11);
        for tick in 0..500u64 {
            // Scans of one to six landmarks.
            let scan: Scan = full_scan(tick)
                .into_iter()
                .take(1 + (tick % 6) as usize)
                .collect();
            let out = always
                .apply_scan(tick, time(tick), Some(scan.clone()))
                .unwrap();
            assert_eq!(out.len(), scan.len() + 1, "tick {tick}");
            assert_eq!(&out[..scan.len()], &scan[..]);
            let ghost = out[scan.len()];
            assert!(
                IDS.contains(&ghost.landmark_id),
                "ghost id {}",
                ghost.landmark_id
            );
            // A copy of a real observation, under another id.
            let original = scan
                .iter()
                .find(|o| o.range_m == ghost.range_m && o.bearing_rad == ghost.bearing_rad)
                .unwrap_or_else(|| panic!("tick {tick}: ghost {ghost:?} copies nothing"));
            assert_ne!(ghost.landmark_id, original.landmark_id, "tick {tick}");
        }
        assert_eq!(always.apply_scan(500, 10.0, Some(vec![])), Some(vec![]));
        assert_eq!(always.effects()[0].1.spurious_added, 500);

        let mut sometimes = faults(&["ghost@0..1000:probability=0.2"], 11);
        let ghosts = (0..5000u64)
            .filter(|&k| {
                sometimes
                    .apply_scan(k, time(k), Some(full_scan(k)))
                    .unwrap()
                    .len()
                    == 7
            })
            .count();
        // Binomial(5000, 0.2): std 0.0057.
        let fraction = ghosts as f64 / 5000.0;
        assert!((fraction - 0.2).abs() < 0.02, "ghost fraction {fraction}");
    }

    #[test]
    fn noise_scale_makes_the_total_std_factor_times_nominal() {
        let mut f = faults(
            &[
                "noise-scale@0..100:sensor=lidar,factor=3",
                "noise-scale@0..100:sensor=odometry,factor=2",
            ],
            5,
        );
        let (mut range_errors, mut bearing_errors) = (vec![], vec![]);
        let (mut v_errors, mut omega_errors) = (vec![], vec![]);
        for tick in 0..800u64 {
            // Noiseless inputs: what comes out is the extra noise alone.
            let scan = full_scan(tick);
            let out = f.apply_scan(tick, time(tick), Some(scan.clone())).unwrap();
            for (before, after) in scan.iter().zip(&out) {
                range_errors.push(after.range_m - before.range_m);
                bearing_errors.push(wrap_angle(after.bearing_rad - before.bearing_rad));
            }
            let odo = odometry_at(tick);
            let out = f.apply_odometry(tick, time(tick), odo);
            v_errors.push(out.v_mps - odo.v_mps);
            omega_errors.push(out.omega_radps - odo.omega_radps);
        }
        let std = |xs: &[f64]| {
            let n = xs.len() as f64;
            let mean = xs.iter().sum::<f64>() / n;
            (
                mean,
                (xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt(),
            )
        };
        // Extra std = nominal · √(f² − 1); with the nominal noise the total is f · nominal.
        for (name, errors, nominal, factor) in [
            ("range", &range_errors, 0.1, 3.0),
            ("bearing", &bearing_errors, 0.05, 3.0),
            ("v", &v_errors, 0.2, 2.0),
            ("omega", &omega_errors, 0.3, 2.0),
        ] {
            let (mean, extra) = std(errors);
            let expected = nominal * f64::sqrt(factor * factor - 1.0);
            // 4800 or 800 samples: the std estimate is within 2.5 % / 5 % (1 sigma).
            let tolerance = if errors.len() > 1000 { 0.06 } else { 0.12 };
            assert!(
                (extra / expected - 1.0).abs() < tolerance,
                "{name}: std {extra} vs {expected}"
            );
            assert!(
                mean.abs() < 4.0 * expected / (errors.len() as f64).sqrt(),
                "{name}: mean {mean}"
            );
            let total = (extra * extra + nominal * nominal).sqrt();
            assert!(
                (total / (factor * nominal) - 1.0).abs() < tolerance,
                "{name}: total {total}"
            );
        }
    }

    #[test]
    fn per_landmark_noise_overrides_the_nominal() {
        let schedule =
            FaultSchedule::new(vec![parse_spec("noise-scale@0..10:sensor=lidar").unwrap()]);
        let mut f =
            SensorFaults::new(&schedule, 1, nominal(), &IDS).with_landmark_noise(3, 0.0, 0.0);
        let out = f.apply_scan(0, 0.0, Some(full_scan(0))).unwrap();
        for (before, after) in full_scan(0).iter().zip(&out) {
            assert_eq!(
                after == before,
                before.landmark_id == 3,
                "{before:?} -> {after:?}"
            );
        }
    }

    #[test]
    fn stages_run_in_the_documented_order() {
        // Outliers come after the bias: a replaced range is not biased.
        let mut f = faults(
            &[
                "outliers@0..10:probability=1,max_range_m=1",
                "range-bias@0..10:bias_m=100",
            ],
            2,
        );
        let out = f.apply_scan(0, 0.0, Some(vec![obs(0, 5.0, 0.0)])).unwrap();
        assert!(out[0].range_m < 1.0, "{:?}", out[0]);
        // Stuck comes after the bias (listed first, still applied second): the bias window
        // covers the last tick before the stuck window, so the frozen value is biased.
        let mut g = faults(
            &[
                "stuck@1..2:sensor=odometry",
                "odometry-bias@0..2:v_bias_mps=1",
            ],
            2,
        );
        let before = g.apply_odometry(49, 0.98, odometry_at(49));
        assert_eq!(before.v_mps, odometry_at(49).v_mps + 1.0);
        assert_eq!(g.apply_odometry(50, 1.0, odometry_at(50)), before);
    }

    #[test]
    fn same_seed_same_output_different_seed_different_output_any_order() {
        let specs = [
            "outliers@0..100:probability=0.3",
            "noise-scale@0..100:sensor=lidar,factor=2",
            "ghost@0..100:probability=0.5",
            "noise-scale@0..100:sensor=odometry,factor=2",
        ];
        let run = |seed: u64| {
            let mut f = faults(&specs, seed);
            (0..300u64)
                .map(|k| {
                    (
                        f.apply_scan(k, time(k), scan_at(k)),
                        f.apply_odometry(k, time(k), odometry_at(k)),
                    )
                })
                .collect::<Vec<_>>()
        };
        let a = run(42);
        assert_eq!(a, run(42));
        let b = run(43);
        assert_ne!(a, b);
        let differing = a.iter().zip(&b).filter(|(x, y)| x != y).count();
        assert!(differing > 250, "only {differing} of 300 ticks differ");
        // Stateless: a fresh instance asked only about tick 250 agrees with the full run.
        let mut fresh = faults(&specs, 42);
        assert_eq!(fresh.apply_scan(250, time(250), scan_at(250)), a[250].0);
        assert_eq!(
            fresh.apply_odometry(250, time(250), odometry_at(250)),
            a[250].1
        );
    }

    #[test]
    fn faults_of_other_groups_are_ignored_and_effects_keep_schedule_indices() {
        let mut f = faults(
            &[
                "ice@0..10",
                "drop@0..10:topic=lidar",
                "lidar-dropout@0..10",
                "kill@5:node=sim",
            ],
            0,
        );
        assert_eq!(f.apply_odometry(0, 0.0, odometry_at(0)), odometry_at(0));
        assert_eq!(f.apply_scan(0, 0.0, scan_at(0)), None);
        let indices: Vec<usize> = f.effects().iter().map(|(i, _)| *i).collect();
        assert_eq!(indices, [2]);
    }
}
