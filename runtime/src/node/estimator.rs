//! The estimator node's logic: the estimator of the scenario's `[estimator]` section
//! ([`estimator::Localiser`]: the EKF, its divergence monitor and its re-initialisation
//! from one scan) fed with [`SensorFrame`](super::SensorFrame)s (never the truth in them)
//! through the bus faults of its inputs, giving an [`Estimate`] per control tick.
//!
//! The step itself is the estimator crate's, so that `bikeloop replay` of the run's log
//! takes the very same steps: this node adds the bus faults at its receiving ends (a lost
//! odometry message is held, see [`estimator::Localiser`]) and the [`Estimate`] it answers.

use estimator::{
    CorrectionOutcome, InitialError, Landmark, LandmarkObservation, Localiser, Odometry,
};
use geometry::{Pose, wrap_angle};
use sim::noise::{NoiseSource, gaussian};

use super::EstimatorStep;
use super::frame::Estimate;
use crate::fault::BusLink;
use crate::scenario::Scenario;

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
    /// (`None`: lost) and the scan, if any; the estimate of the tick.
    pub fn update(
        &mut self,
        tick: u64,
        time_s: f64,
        odometry: Option<&Odometry>,
        scan: Option<&[LandmarkObservation]>,
    ) -> Estimate {
        self.localiser.update(time_s, odometry, scan);
        self.estimate(tick, time_s)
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
    ) -> Estimate {
        let scan = scan.and_then(|scan| self.scan_link.pass(tick, time_s, scan));
        let odometry = self.odometry_link.pass(tick, time_s, odometry);
        self.update(tick, time_s, odometry.as_ref(), scan.as_deref())
    }

    /// What the EKF did with each observation of the last update's scan, in order; `None`
    /// when that update had no scan. For recording.
    fn corrections(&self) -> Option<&[(LandmarkObservation, CorrectionOutcome)]> {
        self.localiser.corrections()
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
