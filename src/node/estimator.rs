//! The estimator node's logic: the EKF fed with [`SensorFrame`]s (never the truth in them),
//! giving an [`Estimate`] per control tick.

use estimator::{CorrectionOutcome, Ekf, Landmark, LandmarkObservation, Odometry};
use geometry::Point;

use super::frame::Estimate;
use crate::scenario::Scenario;

/// The estimator node: EKF plus the landmark map.
pub struct EstimatorNode {
    ekf: Ekf,
    landmarks: Vec<Landmark>,
    last_time_s: Option<f64>,
    nis_sum: f64,
    nis_count: u64,
}

impl EstimatorNode {
    /// The EKF of `scenario`, started at the mission start, with the scenario's landmark map.
    pub fn new(scenario: &Scenario) -> anyhow::Result<Self> {
        let noise = scenario
            .estimator
            .landmark_noise(scenario.sim.landmarks.len())?;
        let landmarks = scenario
            .sim
            .landmarks
            .iter()
            .zip(noise)
            .enumerate()
            .map(|(j, (l, (range_var, bearing_var)))| Landmark {
                id: j + 1,
                position: Point::new(l.x, l.y),
                range_var,
                bearing_var,
            })
            .collect();
        let ekf = Ekf::new(
            scenario.mission.start.to_pose(),
            scenario.estimator.initial_covariance_matrix(),
            scenario.estimator.ekf_params(),
        );
        Ok(Self {
            ekf,
            landmarks,
            last_time_s: None,
            nis_sum: 0.0,
            nis_count: 0,
        })
    }

    /// One control tick: predict over the time since the previous frame with its odometry,
    /// correct with each observation of the scan (in order), and return the estimate.
    pub fn update(
        &mut self,
        tick: u64,
        time_s: f64,
        odometry: &Odometry,
        scan: Option<&[LandmarkObservation]>,
    ) -> Estimate {
        if let Some(last) = self.last_time_s {
            self.ekf.predict(odometry, time_s - last);
        }
        self.last_time_s = Some(time_s);
        for observation in scan.unwrap_or(&[]) {
            // Landmark ids are 1-based; an unknown id is refused by the EKF's counters.
            let Some(landmark) = self.landmarks.get(observation.landmark_id.wrapping_sub(1)) else {
                continue;
            };
            if let CorrectionOutcome::Accepted { nis } = self.ekf.correct(observation, landmark) {
                self.nis_sum += nis;
                self.nis_count += 1;
            }
        }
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
        }
    }

    /// The landmark map the EKF uses.
    pub fn landmarks(&self) -> &[Landmark] {
        &self.landmarks
    }
}
