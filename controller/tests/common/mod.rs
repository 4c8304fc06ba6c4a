//! Closed-loop harness shared by the controller's integration tests: the
//! follower, fed the TRUE pose, drives a `sim::unicycle::Unicycle`.

#![allow(dead_code)] // each test binary uses a different part of the harness

use controller::{ControllerConfig, Guidance, Law, PathFollower, TrackingMetrics, TrackingSummary};
use geometry::Pose;
use planner::Path;
use sim::unicycle::Unicycle;

/// The seed's time step [s].
pub const DT_S: f64 = 0.01;

/// A closed-loop run.
pub struct Run {
    /// Every update, in order (the last one is `finished` unless the run timed out).
    pub guidance: Vec<Guidance>,
    /// Tracking measures of the run.
    pub summary: TrackingSummary,
}

impl Run {
    /// Largest |cross-track error| over the updates after `from_s_m` of progress.
    pub fn cte_max_after(&self, from_s_m: f64) -> f64 {
        self.guidance
            .iter()
            .filter(|g| g.progress_m >= from_s_m)
            .map(|g| g.cross_track_m.abs())
            .fold(0.0, f64::max)
    }

    /// The last update.
    pub fn last(&self) -> &Guidance {
        self.guidance.last().expect("a run has at least one update")
    }
}

/// Drives from `start` at `speed_mps` until finished or `max_time_s`.
pub fn drive(
    path: &Path,
    config: &ControllerConfig,
    start: Pose,
    speed_mps: f64,
    max_time_s: f64,
) -> Run {
    drive_sliding(path, config, start, speed_mps, max_time_s, 0.0)
}

/// As [`drive`], but the robot slides at a constant body sideslip `sideslip_rad`: it moves
/// along the course `heading + sideslip_rad` while it yaws at the commanded rate.
pub fn drive_sliding(
    path: &Path,
    config: &ControllerConfig,
    start: Pose,
    speed_mps: f64,
    max_time_s: f64,
    sideslip_rad: f64,
) -> Run {
    let mut follower = PathFollower::new(path.clone(), config).expect("valid config and path");
    let mut metrics = TrackingMetrics::new(path);
    let mut robot = Unicycle::new(start);
    let mut guidance = Vec::new();
    let n_steps = (max_time_s / DT_S).ceil() as usize;
    for _ in 0..n_steps {
        let g = follower.update(robot.pose, speed_mps);
        metrics.record(DT_S, &g);
        guidance.push(g);
        if g.finished {
            break;
        }
        if sideslip_rad == 0.0 {
            robot.step(g.command.v_mps, g.command.omega_radps, DT_S);
        } else {
            // The unicycle moves along its heading: step it along the course, then put
            // the heading back the sideslip behind.
            let heading = robot.pose.heading;
            robot.pose.heading = heading + sideslip_rad;
            robot.step(g.command.v_mps, g.command.omega_radps, DT_S);
            robot.pose.heading = geometry::wrap_angle(robot.pose.heading - sideslip_rad);
        }
    }
    Run {
        guidance,
        summary: metrics.summary(),
    }
}

/// The default configuration with `law`.
pub fn config(law: Law) -> ControllerConfig {
    ControllerConfig {
        law,
        ..ControllerConfig::default()
    }
}

/// Both laws.
pub const LAWS: [Law; 2] = [Law::Carrot, Law::Nlgl];
