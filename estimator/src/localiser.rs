//! One step of the estimator as a run and a replay both take it: [`Localiser`], the EKF of
//! an `[estimator]` section with its landmark map, watched by the divergence monitor and
//! re-initialised from one scan when it has diverged; what one step did ([`StepEvents`]).
//!
//! `bikeloop run`'s estimator node (`runtime::node::EstimatorNode`, behind the bus faults
//! of its inputs) and `bikeloop replay` ([`crate::replay()`], one dataset row a step) call
//! the same [`Localiser::update`], so replaying a run's log repeats the run's estimate bit
//! for bit, divergences and re-initialisations included.
//!
//! # One step
//!
//! 1. **Odometry.** The odometry of the period just ended, or `None` when it was lost:
//!    then the last one is held (zero-order hold), and each held step adds more process
//!    noise than a fresh sample would ([`Ekf::predict_repeated`]: the held sample's error
//!    is one draw, so the covariance grows as for a fully correlated error). With an
//!    odometry delay ([`crate::model_config::OdometryModelConfig::delay_s`]) the filter predicts with
//!    the odometry of `delay_s` earlier: the robot follows its odometry (a real robot's
//!    velocity command) that late.
//! 2. **Predict** over the time since the previous step.
//! 3. **Correct** with each observation of the scan, in order. Landmark ids are 1-based
//!    (landmark `j + 1` of the map is index `j`); an unknown id is refused, not fused.
//!    Every outcome goes to the [`DivergenceMonitor`] (NIS persistently out of bounds).
//! 4. **Re-initialise.** Once divergence is declared, every scan is tried for a pose from
//!    the lidar alone ([`crate::relocalise()`]); a fix is taken only when it rests on at
//!    least `divergence.relocalise_min_landmarks` distinct landmarks of the map and its
//!    residual cost is plausible (below the 99 % quantile of χ²(2n − 3) for n
//!    observations: 2n residuals, 3 pose unknowns). Then the filter restarts from it with
//!    the fix's covariance.
//! 5. **Stand down.** When the filter finds its way back by itself (most observations of
//!    the monitor's window pass the gate again), the divergence is withdrawn instead.

use std::collections::VecDeque;

use geometry::{Point, Pose};

use crate::config::{ConfigError, EstimatorConfig};
use crate::divergence::DivergenceMonitor;
use crate::ekf::{
    ConsideredModel, CorrectionOutcome, Ekf, Landmark, LandmarkObservation, Odometry,
};

/// Probability under which a relocalisation's residual cost must lie.
const FIX_COST_PROBABILITY: f64 = 0.99;

/// Two times closer than this are the same instant (the odometry delay's look-up) \[s\].
const SAME_INSTANT_S: f64 = 1e-9;

/// What one [`Localiser::update`] did besides predicting and correcting.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct StepEvents {
    /// The divergence monitor declared divergence at this step.
    pub divergence_declared: bool,
    /// The filter was re-initialised from this step's scan.
    pub reinitialised: bool,
    /// A fix from this step's scan was refused as untrustworthy.
    pub fix_refused: bool,
    /// The divergence was withdrawn: the filter found its way back by itself.
    pub stood_down: bool,
}

/// The estimator of one run or replay: EKF, map, divergence monitor (module doc).
#[derive(Debug, Clone)]
pub struct Localiser {
    ekf: Ekf,
    landmarks: Vec<Landmark>,
    lidar_offset_m: f64,
    monitor: DivergenceMonitor,
    min_fix_landmarks: usize,
    min_window_observations: usize,
    last_time_s: Option<f64>,
    last_odometry: Odometry,
    odometry_held: u64,
    /// Steps in a row the last odometry has been held for (0 when this step's arrived).
    held_in_a_row: u64,
    delay: Option<Delay>,
    nis_sum: f64,
    nis_count: u64,
    corrections: Vec<(LandmarkObservation, CorrectionOutcome)>,
    had_scan: bool,
    fixes_refused: u64,
}

/// The odometry received so far, for a filter that predicts with the odometry of
/// `delay_s` ago: `(time received, odometry, steps it had been held for)`, oldest first.
#[derive(Debug, Clone)]
struct Delay {
    delay_s: f64,
    received: VecDeque<(f64, Odometry, u64)>,
}

impl Localiser {
    /// The filter `config` describes, started at `initial` with P0 = its
    /// `initial_covariance`, with landmark `j + 1` at `map[j]` (range and bearing noise
    /// from `config.r_var`, `config.b_var`).
    pub fn new(
        config: &EstimatorConfig,
        initial: Pose,
        map: &[Point],
    ) -> Result<Self, ConfigError> {
        let noise = config.landmark_noise(map.len())?;
        let landmarks = map
            .iter()
            .zip(noise)
            .enumerate()
            .map(|(j, (position, (range_var, bearing_var)))| Landmark {
                id: j + 1,
                position: *position,
                range_var,
                bearing_var,
            })
            .collect();
        let params = config.ekf_params();
        let mut ekf = Ekf::new(initial, config.initial_covariance_matrix(), params)
            .with_range_model(config.range.model())
            .with_turn_rate_scale(config.odometry.turn_rate_scale);
        if let Some(model) = config.odometry_scale.model() {
            ekf = ekf.with_odometry_scale(model);
        }
        let correlated = &config.correlated_noise;
        if correlated.is_on() {
            ekf = ekf.with_correlated_noise(ConsideredModel {
                range_var: correlated.range_std_m.powi(2),
                common_bearing_var: correlated.common_bearing_std_rad.powi(2),
                time_constant_s: correlated.time_constant_s,
            });
        }
        // Without a gate there is no "out of bounds": use the 99 % χ²(2) point.
        let nis_threshold = params
            .gate
            .threshold()
            .or_else(|| crate::chi_square::quantile(2.0, 0.99))
            .unwrap_or(f64::INFINITY);
        let divergence = config.divergence.clone();
        Ok(Self {
            ekf,
            landmarks,
            lidar_offset_m: params.lidar_offset_m,
            min_fix_landmarks: divergence.relocalise_min_landmarks,
            min_window_observations: divergence.min_observations,
            monitor: DivergenceMonitor::new(divergence, nis_threshold),
            last_time_s: None,
            last_odometry: Odometry {
                v_mps: 0.0,
                omega_radps: 0.0,
            },
            odometry_held: 0,
            held_in_a_row: 0,
            delay: (config.odometry.delay_s > 0.0).then(|| Delay {
                delay_s: config.odometry.delay_s,
                received: VecDeque::new(),
            }),
            nis_sum: 0.0,
            nis_count: 0,
            corrections: Vec::new(),
            had_scan: false,
            fixes_refused: 0,
        })
    }

    /// One step at `time_s` (module doc): predict since the previous step with `odometry`
    /// (`None`: lost, hold the last), correct with each observation of `scan` (in order),
    /// re-initialise from the scan when diverged. What happened besides is returned.
    pub fn update(
        &mut self,
        time_s: f64,
        odometry: Option<&Odometry>,
        scan: Option<&[LandmarkObservation]>,
    ) -> StepEvents {
        match odometry {
            Some(odometry) => {
                self.last_odometry = *odometry;
                self.held_in_a_row = 0;
            }
            None => {
                self.odometry_held += 1;
                self.held_in_a_row += 1;
            }
        }
        let (input, repeat) = match &mut self.delay {
            None => (self.last_odometry, self.held_in_a_row),
            Some(delay) => delay.input(time_s, self.last_odometry, self.held_in_a_row),
        };
        if let Some(last) = self.last_time_s {
            self.ekf.predict_repeated(&input, time_s - last, repeat);
        }
        self.last_time_s = Some(time_s);
        self.corrections.clear();
        self.had_scan = scan.is_some();
        let mut events = StepEvents::default();
        for observation in scan.unwrap_or(&[]) {
            let Some(landmark) = self.landmarks.get(observation.landmark_id.wrapping_sub(1)) else {
                self.corrections
                    .push((*observation, CorrectionOutcome::Invalid));
                continue;
            };
            let outcome = self.ekf.correct(observation, landmark);
            if let CorrectionOutcome::Accepted { nis, .. } = outcome {
                self.nis_sum += nis;
                self.nis_count += 1;
            }
            let was_diverged = self.monitor.is_diverged();
            self.monitor.observe(time_s, &outcome);
            events.divergence_declared |= !was_diverged && self.monitor.is_diverged();
            self.corrections.push((*observation, outcome));
        }
        if self.monitor.is_diverged()
            && let Some(scan) = scan
        {
            self.try_reinitialise(scan, &mut events);
        }
        // Diverged, but the filter found its way back without a fix (its observations pass
        // the gate again): stand down rather than re-initialise a good estimate later.
        if self.monitor.is_diverged() {
            let (n, out_of_bounds) = self.monitor.window_counts();
            if n >= self.min_window_observations && 2 * out_of_bounds < n {
                self.monitor.reset();
                events.stood_down = true;
            }
        }
        events
    }

    /// Re-initialises the filter from `scan` when the fix is trustworthy (module doc).
    fn try_reinitialise(&mut self, scan: &[LandmarkObservation], events: &mut StepEvents) {
        // Only landmarks on the map count: the fix cannot use the others.
        let mut ids: Vec<usize> = scan
            .iter()
            .map(|o| o.landmark_id)
            .filter(|id| self.landmarks.iter().any(|l| l.id == *id))
            .collect();
        ids.sort_unstable();
        ids.dedup();
        if ids.len() < self.min_fix_landmarks {
            return;
        }
        let fix = crate::relocalise(scan, &self.landmarks, self.lidar_offset_m)
            .filter(|fix| fix.is_plausible(FIX_COST_PROBABILITY));
        let Some(fix) = fix else {
            self.fixes_refused += 1;
            events.fix_refused = true;
            return;
        };
        let before = self.ekf.stats().reinitialisations;
        self.ekf.reinitialise(fix.pose, fix.covariance);
        if self.ekf.stats().reinitialisations > before {
            self.monitor.reset();
            events.reinitialised = true;
        } else {
            self.fixes_refused += 1;
            events.fix_refused = true;
        }
    }

    /// The filter.
    pub fn ekf(&self) -> &Ekf {
        &self.ekf
    }

    /// The time of the last step, `None` before the first \[s\].
    pub fn last_time_s(&self) -> Option<f64> {
        self.last_time_s
    }

    /// The odometry the last step received or held.
    pub fn last_odometry(&self) -> Odometry {
        self.last_odometry
    }

    /// The landmark map the filter uses (landmark `j + 1` at index `j`).
    pub fn landmarks(&self) -> &[Landmark] {
        &self.landmarks
    }

    /// What the last update did with each observation of its scan, in order; `None` when
    /// that update had no scan.
    pub fn corrections(&self) -> Option<&[(LandmarkObservation, CorrectionOutcome)]> {
        self.had_scan.then_some(self.corrections.as_slice())
    }

    /// Sum and count of the accepted observations' NIS (before any inflation).
    pub fn nis_sums(&self) -> (f64, u64) {
        (self.nis_sum, self.nis_count)
    }

    /// Steps whose odometry was lost and held.
    pub fn odometry_held(&self) -> u64 {
        self.odometry_held
    }

    /// Divergences declared so far.
    pub fn divergences(&self) -> u64 {
        self.monitor.declarations()
    }

    /// Relocalisation fixes refused as untrustworthy so far.
    pub fn fixes_refused(&self) -> u64 {
        self.fixes_refused
    }
}

impl Delay {
    /// Records the odometry received at `time_s` (`repeat` steps held) and returns the one
    /// to predict with now: the newest received at or before `time_s - delay_s`, else the
    /// oldest (before the first one the robot's input is not known).
    fn input(&mut self, time_s: f64, odometry: Odometry, repeat: u64) -> (Odometry, u64) {
        self.received.push_back((time_s, odometry, repeat));
        let due = time_s - self.delay_s + SAME_INSTANT_S;
        while self.received.len() > 1 && self.received[1].0 <= due {
            self.received.pop_front();
        }
        let (_, odometry, repeat) = self.received[0];
        (odometry, repeat)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn localiser(delay_s: f64) -> Localiser {
        let mut config = EstimatorConfig {
            r_var: crate::config::PerLandmark::All(0.01),
            ..EstimatorConfig::default()
        };
        config.odometry.delay_s = delay_s;
        config.odometry_scale.estimate = false;
        let map = [Point::new(10.0, 0.0), Point::new(0.0, 10.0)];
        Localiser::new(&config, Pose::new(0.0, 0.0, 0.0), &map).expect("a filter")
    }

    /// With a delay of 10 steps, the filter moves 10 steps after its odometry says go; a
    /// lost sample is held, as without a delay.
    #[test]
    fn a_delayed_odometry_moves_the_filter_that_many_steps_later() {
        let dt = 0.02;
        for (delay_s, first_move) in [(0.0, 20), (10.0 * dt, 30)] {
            let mut filter = localiser(delay_s);
            let mut moved_at = None;
            for k in 0..60 {
                // Standing still until step 20, then 1 m/s.
                let v_mps = if k >= 20 { 1.0 } else { 0.0 };
                let odometry = Odometry {
                    v_mps,
                    omega_radps: 0.0,
                };
                filter.update(k as f64 * dt, Some(&odometry), None);
                if moved_at.is_none() && filter.ekf().pose().x > 0.0 {
                    moved_at = Some(k);
                }
            }
            // Step k predicts with the odometry received at step k - delay.
            assert_eq!(moved_at, Some(first_move), "delay {delay_s} s");
        }
        let mut filter = localiser(0.1);
        let go = Odometry {
            v_mps: 1.0,
            omega_radps: 0.0,
        };
        for k in 0..20 {
            let odometry = (k % 3 != 0).then_some(go);
            filter.update(k as f64 * dt, odometry.as_ref(), None);
        }
        assert_eq!(filter.odometry_held(), 7);
    }
}
