//! The estimator node's logic: the EKF fed with [`SensorFrame`]s (never the truth in them),
//! giving an [`Estimate`] per control tick.
//!
//! It also watches itself: every correction's outcome goes to a
//! [`estimator::DivergenceMonitor`] (NIS persistently out of bounds). Once divergence is
//! declared, every scan is tried for a re-initialisation from the lidar alone
//! ([`estimator::relocalise`]); a fix is taken only when it rests on at least
//! `estimator.divergence.relocalise_min_landmarks` distinct landmarks of the map (default
//! 2) and its residual cost is plausible (below the 99 % quantile of χ²(2n − 3) for n
//! observations: 2n residuals, 3 pose unknowns). Then the filter restarts from it with the
//! fix's covariance. When the filter finds its way back by itself (most observations pass
//! the gate again), the divergence is withdrawn instead.
//!
//! When the odometry of a tick is lost (a bus fault), the filter predicts with the last
//! odometry it has (zero-order hold). The held sample's noise is then one draw used several
//! times, so each held tick adds more process noise than a fresh sample would
//! ([`Ekf::predict_repeated`]): the covariance grows as for a fully correlated error.
//!
//! A non-finite input or estimate ends the run ([`EstimatorError`], naming the quantity and
//! the tick) rather than being passed on. The EKF itself refuses non-finite odometry (it
//! counts it and keeps its state), so without this an in-process run would hold a broken
//! sensor silently; over the bus, a non-finite message never arrives (the transport rejects
//! and counts it), so there the check only guards the estimate this node sends.

use estimator::{
    CorrectionOutcome, DivergenceMonitor, Ekf, InitialError, Landmark, LandmarkObservation,
    Odometry,
};
use geometry::{Pose, wrap_angle};
use sim::noise::{NoiseSource, gaussian};

use super::frame::Estimate;
use super::{Corrections, EstimatorStep};
use crate::fault::BusLink;
use crate::scenario::Scenario;

/// Probability under which a relocalisation's residual cost must lie.
const FIX_COST_PROBABILITY: f64 = 0.99;

/// Why the estimator node cannot go on.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum EstimatorError {
    /// An input or the estimate is NaN or infinite.
    #[error(
        "the estimator's {quantity} is non-finite at tick {tick} ({time_s} s of sim time): \
         it is {value}; the run cannot go on"
    )]
    NonFinite {
        /// What it is, with its unit, e.g. `odometry speed [m/s]`.
        quantity: &'static str,
        /// Its value (NaN or ±inf).
        value: f64,
        /// The control tick (a physics tick number, as stamped).
        tick: u64,
        /// That tick's sim time [s].
        time_s: f64,
    },
    /// The EKF refused a prediction from finite odometry: its pose or covariance would
    /// have become non-finite (it counts such a refusal and keeps its state).
    #[error(
        "the estimator's pose or covariance would become non-finite in the prediction to tick \
         {tick} ({time_s} s of sim time), from {v_mps} m/s and {omega_radps} rad/s over {dt_s} s; \
         the run cannot go on"
    )]
    PredictionNonFinite {
        /// The control tick predicted to.
        tick: u64,
        /// That tick's sim time [s].
        time_s: f64,
        /// The odometry speed predicted with [m/s].
        v_mps: f64,
        /// The odometry turn rate predicted with [rad/s].
        omega_radps: f64,
        /// The time predicted over [s].
        dt_s: f64,
    },
}

/// The first of `quantities` (name, value) that is not finite, as an
/// [`EstimatorError::NonFinite`] at `tick`.
fn first_non_finite(
    quantities: &[(&'static str, f64)],
    tick: u64,
    time_s: f64,
) -> Result<(), EstimatorError> {
    match quantities.iter().find(|(_, value)| !value.is_finite()) {
        None => Ok(()),
        Some(&(quantity, value)) => Err(EstimatorError::NonFinite {
            quantity,
            value,
            tick,
            time_s,
        }),
    }
}

/// Where the filter starts: the true start, plus one draw from N(0, P0) per axis (x, y,
/// heading, from the scenario seed's own stream) unless `estimator.initial_error = "zero"`.
pub fn initial_estimate(scenario: &Scenario) -> Pose {
    let start = scenario.mission.start.to_pose();
    match scenario.estimator.initial_error {
        InitialError::Zero => start,
        InitialError::Drawn => {
            let mut rng = NoiseSource::InitialEstimate.rng(scenario.seed);
            let [x_var, y_var, heading_var] = scenario.estimator.initial_covariance;
            let x = start.x + gaussian(&mut rng, x_var);
            let y = start.y + gaussian(&mut rng, y_var);
            let heading = wrap_angle(start.heading + gaussian(&mut rng, heading_var));
            Pose::new(x, y, heading)
        }
    }
}

/// The estimator node: EKF plus the landmark map, behind the bus faults on its inputs.
pub struct EstimatorNode {
    ekf: Ekf,
    odometry_link: BusLink<Odometry>,
    scan_link: BusLink<Vec<LandmarkObservation>>,
    landmarks: Vec<Landmark>,
    lidar_offset_m: f64,
    monitor: DivergenceMonitor,
    min_fix_landmarks: usize,
    min_window_observations: usize,
    last_time_s: Option<f64>,
    last_odometry: Odometry,
    odometry_held: u64,
    /// Ticks in a row the last odometry has been held for (0 when this tick's arrived).
    held_in_a_row: u64,
    nis_sum: f64,
    nis_count: u64,
    corrections: Vec<(LandmarkObservation, CorrectionOutcome)>,
    had_scan: bool,
    fixes_refused: u64,
}

impl EstimatorNode {
    /// The EKF of `scenario`, started at the mission start (plus the drawn initial error,
    /// [`initial_estimate`]), with the scenario's landmark map.
    pub fn new(scenario: &Scenario) -> anyhow::Result<Self> {
        let landmarks = scenario.landmarks()?;
        let params = scenario.estimator.ekf_params();
        let mut ekf = Ekf::new(
            initial_estimate(scenario),
            scenario.estimator.initial_covariance_matrix(),
            params,
        );
        if let Some(model) = scenario.estimator.odometry_scale.model() {
            ekf = ekf.with_odometry_scale(model);
        }
        // Without a gate there is no "out of bounds": use the 99 % χ²(2) point.
        let nis_threshold = params
            .gate
            .threshold()
            .or_else(|| estimator::chi_square::quantile(2.0, 0.99))
            .unwrap_or(f64::INFINITY);
        let divergence = scenario.estimator.divergence.clone();
        Ok(Self {
            ekf,
            odometry_link: crate::fault::bus_link(scenario, faults::BusTopic::Odometry),
            scan_link: crate::fault::bus_link(scenario, faults::BusTopic::Lidar),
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
            nis_sum: 0.0,
            nis_count: 0,
            corrections: Vec::new(),
            had_scan: false,
            fixes_refused: 0,
        })
    }

    /// One control tick: predict over the time since the previous frame with its odometry
    /// (`None`: lost, hold the last), correct with each observation of the scan (in order),
    /// re-initialise from the scan when diverged, and return the estimate. Fails on a
    /// non-finite time or odometry, or when the estimate would be non-finite (module doc);
    /// a non-finite observation is the EKF's to refuse and count.
    pub fn update(
        &mut self,
        tick: u64,
        time_s: f64,
        odometry: Option<&Odometry>,
        scan: Option<&[LandmarkObservation]>,
    ) -> Result<Estimate, EstimatorError> {
        let (v_mps, omega_radps) = odometry.map_or((0.0, 0.0), |o| (o.v_mps, o.omega_radps));
        first_non_finite(
            &[
                ("sim time [s]", time_s),
                ("odometry speed [m/s]", v_mps),
                ("odometry turn rate [rad/s]", omega_radps),
            ],
            tick,
            time_s,
        )?;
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
        if let Some(last) = self.last_time_s {
            let refused = self.ekf.stats().invalid_predictions;
            let (odometry, dt_s) = (self.last_odometry, time_s - last);
            self.ekf
                .predict_repeated(&odometry, dt_s, self.held_in_a_row);
            if self.ekf.stats().invalid_predictions > refused {
                return Err(EstimatorError::PredictionNonFinite {
                    tick,
                    time_s,
                    v_mps: odometry.v_mps,
                    omega_radps: odometry.omega_radps,
                    dt_s,
                });
            }
        }
        self.last_time_s = Some(time_s);
        self.corrections.clear();
        self.had_scan = scan.is_some();
        for observation in scan.unwrap_or(&[]) {
            // Landmark ids are 1-based; an unknown id is refused by the EKF's counters.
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
            self.monitor.observe(time_s, &outcome);
            self.corrections.push((*observation, outcome));
        }
        if self.monitor.is_diverged()
            && let Some(scan) = scan
        {
            self.try_reinitialise(scan);
        }
        // Diverged, but the filter found its way back without a fix (its observations pass
        // the gate again): stand down rather than re-initialise a good estimate later.
        if self.monitor.is_diverged() {
            let (n, out_of_bounds) = self.monitor.window_counts();
            if n >= self.min_window_observations && 2 * out_of_bounds < n {
                self.monitor.reset();
            }
        }
        let estimate = self.estimate(tick, time_s);
        let [xx, xy, xh, _, yy, yh, _, _, hh] = estimate.covariance;
        first_non_finite(
            &[
                ("pose estimate x [m]", estimate.pose.x),
                ("pose estimate y [m]", estimate.pose.y),
                ("pose estimate heading [rad]", estimate.pose.heading),
                ("covariance of x [m²]", xx),
                ("covariance of x and y [m²]", xy),
                ("covariance of x and heading [m rad]", xh),
                ("covariance of y [m²]", yy),
                ("covariance of y and heading [m rad]", yh),
                ("covariance of heading [rad²]", hh),
                ("NIS sum", estimate.nis_sum),
            ],
            tick,
            time_s,
        )?;
        Ok(estimate)
    }

    /// Re-initialises the filter from `scan` when the fix is trustworthy (module doc).
    fn try_reinitialise(&mut self, scan: &[LandmarkObservation]) {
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
        let Some(fix) = estimator::relocalise(scan, &self.landmarks, self.lidar_offset_m) else {
            self.fixes_refused += 1;
            return;
        };
        if !fix.is_plausible(FIX_COST_PROBABILITY) {
            self.fixes_refused += 1;
            return;
        }
        let before = self.ekf.stats().reinitialisations;
        self.ekf.reinitialise(fix.pose, fix.covariance);
        if self.ekf.stats().reinitialisations > before {
            self.monitor.reset();
        } else {
            self.fixes_refused += 1;
        }
    }

    fn estimate(&self, tick: u64, time_s: f64) -> Estimate {
        let covariance = self.ekf.covariance();
        let stats = self.ekf.stats();
        Estimate {
            tick,
            time_s,
            pose: self.ekf.pose(),
            covariance: [
                covariance[(0, 0)],
                covariance[(0, 1)],
                covariance[(0, 2)],
                covariance[(1, 0)],
                covariance[(1, 1)],
                covariance[(1, 2)],
                covariance[(2, 0)],
                covariance[(2, 1)],
                covariance[(2, 2)],
            ],
            updates: stats.updates,
            gated: stats.gated,
            rejected_invalid: stats.rejected_invalid,
            nis_sum: self.nis_sum,
            nis_count: self.nis_count,
            reinitialisations: stats.reinitialisations,
            divergences: self.monitor.declarations(),
            inflated: stats.inflated,
        }
    }

    /// Ticks whose odometry was lost and held, divergences declared, and relocalisation
    /// fixes refused as untrustworthy.
    pub fn counters(&self) -> (u64, u64, u64) {
        (
            self.odometry_held,
            self.monitor.declarations(),
            self.fixes_refused,
        )
    }

    /// The landmark map the EKF uses.
    pub fn landmarks(&self) -> &[Landmark] {
        &self.landmarks
    }
}

impl EstimatorStep for EstimatorNode {
    /// One control tick as it reaches the estimator: the tick's `odometry` and, on scan
    /// ticks, its `scan`, each through the bus faults on its topic; then [`Self::update`].
    fn step(
        &mut self,
        tick: u64,
        time_s: f64,
        odometry: Odometry,
        scan: Option<Vec<LandmarkObservation>>,
    ) -> anyhow::Result<Estimate> {
        let scan = scan.and_then(|scan| self.scan_link.pass(tick, time_s, scan));
        let odometry = self.odometry_link.pass(tick, time_s, odometry);
        Ok(self.update(tick, time_s, odometry.as_ref(), scan.as_deref())?)
    }

    /// What the EKF did with each observation of the last update's scan, in order (`None`
    /// when that update had no scan), and the odometry scale it estimates. For recording.
    fn corrections(&self) -> Corrections<'_> {
        Corrections {
            scan: self.had_scan.then_some(self.corrections.as_slice()),
            odometry_scale: self.ekf.odometry_scale(),
        }
    }

    /// What the bus faults did at this node's receiving ends, by schedule index.
    fn fault_effects(&self) -> Vec<(usize, faults::FaultEffects)> {
        let mut effects = self.odometry_link.effects();
        effects.extend(self.scan_link.effects());
        effects
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn seed_with(initial_error: InitialError, seed: u64) -> Scenario {
        let mut scenario = Scenario::seed().expect("seed scenario");
        scenario.estimator.initial_error = initial_error;
        scenario.seed = seed;
        scenario
    }

    const STILL: Odometry = Odometry {
        v_mps: 0.0,
        omega_radps: 0.0,
    };

    /// Regression: a non-finite odometry was counted by the EKF as an invalid prediction,
    /// and the run went on holding its estimate with nothing reported. Now the update fails,
    /// naming the quantity and the tick.
    #[test]
    fn a_non_finite_odometry_fails_the_update_naming_it_and_the_tick() {
        let scenario = seed_with(InitialError::Zero, 1);
        let cases = [
            ("odometry speed [m/s]", f64::NAN, 0.0),
            ("odometry turn rate [rad/s]", 1.0, f64::NEG_INFINITY),
        ];
        for (quantity, v_mps, omega_radps) in cases {
            let mut node = EstimatorNode::new(&scenario).expect("node");
            node.update(0, 0.0, Some(&STILL), None)
                .expect("a finite start");
            let odometry = Odometry { v_mps, omega_radps };
            let err = node
                .update(4, 0.02, Some(&odometry), None)
                .expect_err(quantity);
            assert!(
                matches!(err, EstimatorError::NonFinite { quantity: q, tick: 4, .. } if q == quantity),
                "{quantity}: {err:?}"
            );
            assert!(err.to_string().contains("at tick 4 (0.02 s"), "{err}");
        }
    }

    /// A covariance that became non-finite is not handed on as an estimate.
    #[test]
    fn a_non_finite_covariance_fails_the_update_naming_it() {
        let scenario = seed_with(InitialError::Zero, 1);
        let mut node = EstimatorNode::new(&scenario).expect("node");
        let mut covariance = scenario.estimator.initial_covariance_matrix();
        covariance[(1, 1)] = f64::NAN;
        node.ekf = Ekf::new(
            scenario.mission.start.to_pose(),
            covariance,
            scenario.estimator.ekf_params(),
        );
        let err = node
            .update(8, 0.04, Some(&STILL), None)
            .expect_err("a NaN covariance");
        assert!(
            matches!(
                err,
                EstimatorError::NonFinite {
                    quantity: "covariance of y [m²]",
                    tick: 8,
                    ..
                }
            ),
            "{err:?}"
        );
    }

    #[test]
    fn zero_initial_error_starts_at_the_true_start() {
        let scenario = seed_with(InitialError::Zero, 3);
        assert_eq!(
            initial_estimate(&scenario),
            scenario.mission.start.to_pose()
        );
    }

    /// The drawn start is reproducible per seed, differs between seeds, and over many
    /// seeds its error has the mean 0 and the variances of P0 (within 5 standard errors).
    #[test]
    fn drawn_initial_errors_follow_p0() {
        let n = 4000;
        let start = seed_with(InitialError::Drawn, 0).mission.start.to_pose();
        let p0 = seed_with(InitialError::Drawn, 0)
            .estimator
            .initial_covariance;
        assert_eq!(
            initial_estimate(&seed_with(InitialError::Drawn, 7)),
            initial_estimate(&seed_with(InitialError::Drawn, 7))
        );
        assert_ne!(
            initial_estimate(&seed_with(InitialError::Drawn, 7)),
            initial_estimate(&seed_with(InitialError::Drawn, 8))
        );
        let errors: Vec<[f64; 3]> = (0..n)
            .map(|seed| {
                let pose = initial_estimate(&seed_with(InitialError::Drawn, seed));
                [
                    pose.x - start.x,
                    pose.y - start.y,
                    wrap_angle(pose.heading - start.heading),
                ]
            })
            .collect();
        for axis in 0..3 {
            let var = p0[axis];
            let mean = errors.iter().map(|e| e[axis]).sum::<f64>() / n as f64;
            let mean_sq = errors.iter().map(|e| e[axis] * e[axis]).sum::<f64>() / n as f64;
            let n = n as f64;
            assert!(
                mean.abs() < 5.0 * (var / n).sqrt(),
                "axis {axis}: mean {mean}"
            );
            // The sample variance of a Gaussian has standard error var * sqrt(2 / n).
            assert!(
                (mean_sq - var).abs() < 5.0 * var * (2.0 / n).sqrt(),
                "axis {axis}: variance {mean_sq}, P0 says {var}"
            );
        }
    }
}
