//! The estimator node's logic: the estimator of the scenario's `[estimator]` section
//! ([`estimator::Localiser`]: the EKF, its divergence monitor and its re-initialisation
//! from one scan) fed with [`SensorFrame`](super::SensorFrame)s (never the truth in them)
//! through the bus faults of its inputs, giving an [`Estimate`] per control tick.
//!
//! The step itself is the estimator crate's, so that `bikeloop replay` of the run's log
//! takes the very same steps: this node adds the bus faults at its receiving ends (a lost
//! odometry message is held, see [`estimator::Localiser`]) and the [`Estimate`] it answers.
//!
//! A non-finite input or estimate ends the run ([`EstimatorError`], naming the quantity and
//! the tick) rather than being passed on. The EKF itself refuses non-finite odometry (it
//! counts it and keeps its state), so without this an in-process run would hold a broken
//! sensor silently; over the bus, a non-finite message never arrives (the transport rejects
//! and counts it), so there the check only guards the estimate this node sends.

use estimator::{InitialError, Landmark, LandmarkObservation, Localiser, Odometry};
use geometry::{Pose, wrap_angle};
use sim::noise::{NoiseSource, gaussian};

use super::frame::Estimate;
use super::{Corrections, EstimatorStep};
use crate::fault::BusLink;
use crate::scenario::Scenario;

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

/// The estimator node: the scenario's [`Localiser`], behind the bus faults on its inputs.
pub struct EstimatorNode {
    localiser: Localiser,
    odometry_link: BusLink<Odometry>,
    scan_link: BusLink<Vec<LandmarkObservation>>,
}

impl EstimatorNode {
    /// The estimator of `scenario`, started at the mission start (plus the drawn initial
    /// error, [`initial_estimate`]), with the scenario's landmark map.
    pub fn new(scenario: &Scenario) -> anyhow::Result<Self> {
        let map: Vec<geometry::Point> = scenario
            .sim
            .landmarks
            .iter()
            .map(|l| geometry::Point::new(l.x, l.y))
            .collect();
        let localiser = Localiser::new(&scenario.estimator, initial_estimate(scenario), &map)?;
        Ok(Self {
            localiser,
            odometry_link: crate::fault::bus_link(scenario, faults::BusTopic::Odometry),
            scan_link: crate::fault::bus_link(scenario, faults::BusTopic::Lidar),
        })
    }

    /// One control tick: [`Localiser::update`] with the odometry of the period just ended
    /// (`None`: lost) and the scan, if any; the estimate of the tick. Fails on a non-finite
    /// time or odometry, or when the estimate would be non-finite (module doc); a
    /// non-finite observation is the EKF's to refuse and count.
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
        let refused = self.localiser.ekf().stats().invalid_predictions;
        let last_time_s = self.localiser.last_time_s();
        self.localiser.update(time_s, odometry, scan);
        if self.localiser.ekf().stats().invalid_predictions > refused {
            let held = self.localiser.last_odometry();
            return Err(EstimatorError::PredictionNonFinite {
                tick,
                time_s,
                v_mps: held.v_mps,
                omega_radps: held.omega_radps,
                dt_s: last_time_s.map_or(0.0, |last| time_s - last),
            });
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

    fn estimate(&self, tick: u64, time_s: f64) -> Estimate {
        let ekf = self.localiser.ekf();
        let covariance = ekf.covariance();
        let stats = ekf.stats();
        let (nis_sum, nis_count) = self.localiser.nis_sums();
        Estimate {
            tick,
            time_s,
            pose: ekf.pose(),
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
            nis_sum,
            nis_count,
            reinitialisations: stats.reinitialisations,
            divergences: self.localiser.divergences(),
            inflated: stats.inflated,
        }
    }

    /// Ticks whose odometry was lost and held, divergences declared, and relocalisation
    /// fixes refused as untrustworthy.
    pub fn counters(&self) -> (u64, u64, u64) {
        (
            self.localiser.odometry_held(),
            self.localiser.divergences(),
            self.localiser.fixes_refused(),
        )
    }

    /// The landmark map the EKF uses.
    pub fn landmarks(&self) -> &[Landmark] {
        self.localiser.landmarks()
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
            scan: self.localiser.corrections(),
            odometry_scale: self.localiser.ekf().odometry_scale(),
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
        let mut scenario = seed_with(InitialError::Zero, 1);
        // Past the scenario's checks, which refuse it when loading.
        scenario.estimator.initial_covariance[1] = f64::NAN;
        let mut node = EstimatorNode::new(&scenario).expect("node");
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
