//! The running sums of a replay's figures ([`Metrics`]): errors against the truth (heading
//! glitches out of the heading and NEES sums), NIS of the observations, the trajectory,
//! every observation's fate and the filter's events, one step at a time.

use geometry::Pose;

use super::report::{
    EstimateRecord, ObservationFate, ObservationRecord, ReplayEvent, ReplayEventKind, Within3Sigma,
};
use crate::ekf::{CorrectionOutcome, nees};
use crate::localiser::{Localiser, StepEvents};

/// Running sums for the report (module doc).
#[derive(Debug, Default)]
pub(super) struct Metrics {
    /// Samples with valid truth, and of them those whose heading is scored.
    samples: u64,
    heading_samples: u64,
    sq: [f64; 3],
    max: [f64; 3],
    within: [u64; 3],
    nees_sum: f64,
    nees_count: u64,
    nis_sum: f64,
    nis_count: u64,
    nis_all_sum: f64,
    nis_all_count: u64,
    events: Vec<ReplayEvent>,
    pub(super) trajectory: Vec<EstimateRecord>,
    pub(super) observations: Vec<ObservationRecord>,
}

impl Metrics {
    /// Sums with room for `samples` estimates.
    pub(super) fn with_capacity(samples: usize) -> Self {
        Self {
            trajectory: Vec::with_capacity(samples),
            ..Self::default()
        }
    }

    /// What the filter did with one observation of sample `sample`, landmark column `j`.
    pub(super) fn observation(&mut self, sample: usize, j: usize, outcome: &CorrectionOutcome) {
        let Some((nis, fate)) = fate(outcome) else {
            return;
        };
        if let CorrectionOutcome::Accepted { .. } = outcome {
            self.nis_sum += nis;
            self.nis_count += 1;
        }
        self.nis_all_sum += nis;
        self.nis_all_count += 1;
        self.observations.push(ObservationRecord {
            sample,
            landmark: j,
            nis,
            fate,
        });
    }

    /// The events of the step at sample `sample`, time `t`.
    pub(super) fn events(&mut self, sample: usize, t: f64, events: &StepEvents) {
        for (happened, kind) in [
            (
                events.divergence_declared,
                ReplayEventKind::DivergenceDeclared,
            ),
            (events.reinitialised, ReplayEventKind::Reinitialised),
            (events.fix_refused, ReplayEventKind::FixRefused),
            (events.stood_down, ReplayEventKind::StoodDown),
        ] {
            if happened {
                self.events.push(ReplayEvent { sample, t, kind });
            }
        }
    }

    /// Adds the estimate at one sample (time `t`, its truth, whether the true heading is a
    /// glitch there) to the sums and the trajectory.
    pub(super) fn record(
        &mut self,
        localiser: &Localiser,
        t: f64,
        truth: Option<Pose>,
        glitch: bool,
    ) {
        let ekf = localiser.ekf();
        let pose = ekf.pose();
        let p = ekf.covariance();
        if let Some(truth) = truth {
            let error = errors(pose, truth).map(f64::abs);
            self.samples += 1;
            let scored = if glitch { 2 } else { 3 };
            for axis in 0..scored {
                self.sq[axis] += error[axis] * error[axis];
                self.max[axis] = self.max[axis].max(error[axis]);
                self.within[axis] += u64::from(error[axis] <= 3.0 * p[(axis, axis)].sqrt());
            }
            if !glitch {
                self.heading_samples += 1;
                if let Some(value) = nees(pose, &p, truth) {
                    self.nees_sum += value;
                    self.nees_count += 1;
                }
            }
        }
        self.trajectory.push(EstimateRecord {
            t,
            x: pose.x,
            y: pose.y,
            heading: pose.heading,
            var_x: p[(0, 0)],
            var_y: p[(1, 1)],
            var_heading: p[(2, 2)],
            cov_xy: p[(0, 1)],
            cov_x_heading: p[(0, 2)],
            cov_y_heading: p[(1, 2)],
        });
    }

    /// Samples scored on an axis (x, y: every sample with truth; heading: those that are
    /// no glitch).
    fn scored(&self, axis: usize) -> u64 {
        if axis == 2 {
            self.heading_samples
        } else {
            self.samples
        }
    }

    /// RMSE of `axis` (0 x, 1 y, 2 heading).
    pub(super) fn rmse(&self, axis: usize) -> Option<f64> {
        let n = self.scored(axis);
        (n > 0).then(|| (self.sq[axis] / n as f64).sqrt())
    }

    /// Largest |error| of `axis`.
    pub(super) fn max(&self, axis: usize) -> Option<f64> {
        (self.scored(axis) > 0).then_some(self.max[axis])
    }

    pub(super) fn within_3sigma(&self) -> Within3Sigma {
        let fraction = |axis: usize| {
            let n = self.scored(axis);
            (n > 0).then(|| self.within[axis] as f64 / n as f64)
        };
        Within3Sigma {
            x: fraction(0),
            y: fraction(1),
            heading: fraction(2),
        }
    }

    /// Samples with valid truth.
    pub(super) fn truth_samples(&self) -> u64 {
        self.samples
    }

    /// Samples with truth whose heading was left out as a glitch.
    pub(super) fn heading_glitches(&self) -> u64 {
        self.samples - self.heading_samples
    }

    pub(super) fn nees_mean(&self) -> Option<f64> {
        (self.nees_count > 0).then(|| self.nees_sum / self.nees_count as f64)
    }

    pub(super) fn nis_mean(&self) -> Option<f64> {
        (self.nis_count > 0).then(|| self.nis_sum / self.nis_count as f64)
    }

    pub(super) fn nis_count(&self) -> u64 {
        self.nis_count
    }

    pub(super) fn nis_mean_all(&self) -> Option<f64> {
        (self.nis_all_count > 0).then(|| self.nis_all_sum / self.nis_all_count as f64)
    }

    pub(super) fn events_list(&self) -> Vec<ReplayEvent> {
        self.events.clone()
    }
}

/// `pose`'s error against `truth`: x, y and the wrapped heading.
fn errors(pose: Pose, truth: Pose) -> [f64; 3] {
    [
        pose.x - truth.x,
        pose.y - truth.y,
        geometry::wrap_angle(pose.heading - truth.heading),
    ]
}

/// What became of an observation, from the filter's outcome (`None`: unusable).
fn fate(outcome: &CorrectionOutcome) -> Option<(f64, ObservationFate)> {
    match *outcome {
        CorrectionOutcome::Accepted {
            nis,
            inflated: true,
        } => Some((nis, ObservationFate::Inflated)),
        CorrectionOutcome::Accepted { nis, .. } => Some((nis, ObservationFate::Accepted)),
        CorrectionOutcome::Gated { nis } => Some((nis, ObservationFate::Gated)),
        CorrectionOutcome::Invalid => None,
    }
}
