//! The values that pass between nodes at one control tick, and the bus messages they map
//! to field for field (`shell::convert`): a [`SensorFrame`]'s odometry and scan to
//! `bus::Odometry` and `bus::LidarScan`, an [`Estimate`] to `bus::PoseEstimate`, a
//! [`Steering`] to `bus::Command`. A frame's truth and raw beams have no message: they stay
//! in the sim, for scoring and recording.

use estimator::{LandmarkObservation, Odometry};
use geometry::{Point, Pose};

/// The truth at a control tick: for scoring and recording only, never for the estimator or
/// the controller.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TruthSample {
    /// True pose.
    pub pose: Pose,
    /// True velocity in the world frame [m/s].
    pub velocity_mps: [f64; 2],
    /// True yaw rate [rad/s].
    pub yaw_rate_radps: f64,
    /// Slip ratio per axle (0 front, 1 rear).
    pub slip_ratio: [f64; 2],
    /// Slip angle per axle [rad].
    pub slip_angle_rad: [f64; 2],
    /// Friction coefficient under each axle.
    pub mu: [f64; 2],
}

/// What the sim hands out at one control tick.
#[derive(Debug, Clone, PartialEq)]
pub struct SensorFrame {
    /// Sim physics tick.
    pub tick: u64,
    /// Sim time [s].
    pub time_s: f64,
    /// Wheel odometry of the period that ended at this tick.
    pub odometry: Odometry,
    /// Landmark observations when a lidar scan was due at this tick.
    pub scan: Option<Vec<LandmarkObservation>>,
    /// Raw lidar ranges of that scan [m] (recording only).
    pub beams_m: Vec<f64>,
    /// The truth at this tick.
    pub truth: TruthSample,
}

/// The estimator's output at one control tick, with its cumulative counters (`default()`:
/// tick 0 at the origin, every number zero).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Estimate {
    /// Sim tick of the frame this estimate used.
    pub tick: u64,
    /// Sim time of that frame [s].
    pub time_s: f64,
    /// Estimated pose.
    pub pose: Pose,
    /// Covariance of (x, y, heading), row-major.
    pub covariance: [f64; 9],
    /// Observations accepted so far.
    pub updates: u64,
    /// Observations rejected by the gate so far.
    pub gated: u64,
    /// Observations refused as invalid so far.
    pub rejected_invalid: u64,
    /// Sum of the NIS of accepted observations so far.
    pub nis_sum: f64,
    /// Number of NIS values in that sum.
    pub nis_count: u64,
    /// Times the estimator re-initialised itself from the lidar so far.
    pub reinitialisations: u64,
    /// Times it declared itself diverged so far.
    pub divergences: u64,
    /// Of the accepted observations so far, those a soft gate inflated.
    pub inflated: u64,
}

/// The controller's output at one control tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Steering {
    /// Sim tick of the estimate this command answers.
    pub tick: u64,
    /// Commanded forward speed [m/s].
    pub v_mps: f64,
    /// Commanded turn rate [rad/s].
    pub omega_radps: f64,
    /// The carrot / virtual target the law steered to.
    pub target: Point,
    /// Cross-track error of the estimate [m] (left of the path positive).
    pub cross_track_m: f64,
    /// Progress along the path [m].
    pub progress_m: f64,
    /// Active path segment.
    pub segment_idx: u32,
    /// The follower reached the end of the path.
    pub finished: bool,
}

impl Steering {
    /// Standing still at tick `tick`: v = 0, ω = 0, aiming at `target`, every guidance
    /// field zero (finite: the bus refuses NaN).
    pub fn standstill(tick: u64, target: Point) -> Self {
        Self {
            tick,
            v_mps: 0.0,
            omega_radps: 0.0,
            target,
            cross_track_m: 0.0,
            progress_m: 0.0,
            segment_idx: 0,
            finished: false,
        }
    }

    /// The command in force at `tick` when that tick's did not arrive: `last` again, or
    /// standing still when there was none.
    pub fn held(last: Option<&Steering>, tick: u64) -> Self {
        match last {
            Some(last) => Steering { tick, ..*last },
            None => Steering::standstill(tick, Point::new(0.0, 0.0)),
        }
    }
}
