//! Conversions between the node logic's values (`node::SensorFrame`, `Estimate`, `Steering`,
//! `planner::Path`) and the bus messages. Every `f64` is copied as it is, so a value that
//! crosses the bus arrives bit-identical: the multi-process run computes what the
//! in-process run computes.

use estimator::{LandmarkObservation, Odometry};
use geometry::{Point, Pose};
use planner::{Path, Segment};

use runtime::node::{Estimate, ReplanRequest, SensorFrame, Steering};

/// Why a value does not fit its message.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum ConvertError {
    /// More entries than the message's fixed array holds.
    #[error("{what}: {got} entries, but the bus message holds at most {max} ({hint})")]
    TooMany {
        /// What overflowed.
        what: &'static str,
        /// How many there were.
        got: usize,
        /// The array size.
        max: usize,
        /// How to fix it.
        hint: &'static str,
    },
}

impl ConvertError {
    /// `Ok` when `got` entries fit an array of `max`, else [`ConvertError::TooMany`].
    fn check(what: &'static str, got: usize, max: usize, hint: &'static str) -> Result<(), Self> {
        if got > max {
            Err(ConvertError::TooMany {
                what,
                got,
                max,
                hint,
            })
        } else {
            Ok(())
        }
    }
}

fn stamp(tick: u64, time_s: f64) -> bus::Stamp {
    bus::Stamp::new(tick, time_s)
}

/// The sim's frame as the messages the sim node publishes: the scan first, when there is
/// one, then the odometry.
pub fn frame_to_messages(
    frame: &SensorFrame,
) -> Result<(Option<bus::LidarScan>, bus::Odometry), ConvertError> {
    let scan = match &frame.scan {
        None => None,
        Some(observations) => {
            ConvertError::check(
                "landmark observations in one scan",
                observations.len(),
                bus::MAX_OBSERVATIONS,
                "use fewer [[sim.landmarks]] or run --in-process",
            )?;
            let mut scan = bus::LidarScan::zeroed();
            scan.stamp = stamp(frame.tick, frame.time_s);
            scan.n_observations = observations.len() as u32;
            for (slot, observation) in scan.observations.iter_mut().zip(observations) {
                slot.landmark_id = u32::try_from(observation.landmark_id).unwrap_or(u32::MAX);
                slot.range_m = observation.range_m;
                slot.bearing_rad = observation.bearing_rad;
            }
            Some(scan)
        }
    };
    let mut odometry = bus::Odometry::zeroed();
    odometry.stamp = stamp(frame.tick, frame.time_s);
    odometry.v_mps = frame.odometry.v_mps;
    odometry.omega_radps = frame.odometry.omega_radps;
    odometry.scan_follows = u32::from(scan.is_some());
    Ok((scan, odometry))
}

/// The odometry message as the estimator's input.
pub fn odometry_from_message(message: &bus::Odometry) -> Odometry {
    Odometry {
        v_mps: message.v_mps,
        omega_radps: message.omega_radps,
    }
}

/// The scan message's observations, in order.
pub fn observations_from_message(message: &bus::LidarScan) -> Vec<LandmarkObservation> {
    message
        .observations()
        .iter()
        .map(|o| LandmarkObservation {
            landmark_id: o.landmark_id as usize,
            range_m: o.range_m,
            bearing_rad: o.bearing_rad,
        })
        .collect()
}

/// A re-plan request as its message.
pub fn replan_to_message(request: &ReplanRequest) -> bus::ReplanRequest {
    bus::ReplanRequest {
        stamp: stamp(request.tick, request.time_s),
        x_m: request.from.x,
        y_m: request.from.y,
        heading_rad: request.from.heading,
        next_waypoint: u32::try_from(request.next_waypoint).unwrap_or(u32::MAX),
        _pad: 0,
    }
}

/// The message as a re-plan request.
pub fn replan_from_message(message: &bus::ReplanRequest) -> ReplanRequest {
    ReplanRequest {
        tick: message.stamp.tick,
        time_s: message.stamp.sim_time_s,
        from: Pose::new(message.x_m, message.y_m, message.heading_rad),
        next_waypoint: message.next_waypoint as usize,
    }
}

/// An estimate as its message.
pub fn estimate_to_message(estimate: &Estimate) -> bus::PoseEstimate {
    let mut message = bus::PoseEstimate::zeroed();
    message.stamp = stamp(estimate.tick, estimate.time_s);
    message.x_m = estimate.pose.x;
    message.y_m = estimate.pose.y;
    message.heading_rad = estimate.pose.heading;
    message.covariance = estimate.covariance;
    message.updates = estimate.updates;
    message.gated = estimate.gated;
    message.rejected_invalid = estimate.rejected_invalid;
    message.nis_sum = estimate.nis_sum;
    message.nis_count = estimate.nis_count;
    message.reinitialisations = estimate.reinitialisations;
    message.divergences = estimate.divergences;
    message.inflated = estimate.inflated;
    message
}

/// The message as an estimate.
pub fn estimate_from_message(message: &bus::PoseEstimate) -> Estimate {
    Estimate {
        tick: message.stamp.tick,
        time_s: message.stamp.sim_time_s,
        pose: Pose::new(message.x_m, message.y_m, message.heading_rad),
        covariance: message.covariance,
        updates: message.updates,
        gated: message.gated,
        rejected_invalid: message.rejected_invalid,
        nis_sum: message.nis_sum,
        nis_count: message.nis_count,
        reinitialisations: message.reinitialisations,
        divergences: message.divergences,
        inflated: message.inflated,
    }
}

/// A command as its message.
pub fn steering_to_message(steering: &Steering, time_s: f64) -> bus::Command {
    bus::Command {
        stamp: stamp(steering.tick, time_s),
        v_mps: steering.v_mps,
        omega_radps: steering.omega_radps,
        target_x_m: steering.target.x,
        target_y_m: steering.target.y,
        cross_track_m: steering.cross_track_m,
        progress_m: steering.progress_m,
        segment_idx: steering.segment_idx,
        finished: u32::from(steering.finished),
    }
}

/// The message as a command.
pub fn steering_from_message(message: &bus::Command) -> Steering {
    Steering {
        tick: message.stamp.tick,
        v_mps: message.v_mps,
        omega_radps: message.omega_radps,
        target: Point::new(message.target_x_m, message.target_y_m),
        cross_track_m: message.cross_track_m,
        progress_m: message.progress_m,
        segment_idx: message.segment_idx,
        finished: message.finished != 0,
    }
}

/// A path as its message (`version` counts re-plans).
pub fn path_to_message(
    path: &Path,
    version: u64,
    tick: u64,
    time_s: f64,
) -> Result<bus::Path, ConvertError> {
    let hint = "use fewer waypoints or run --in-process";
    ConvertError::check(
        "path segments",
        path.segments.len(),
        bus::MAX_SEGMENTS,
        hint,
    )?;
    ConvertError::check(
        "waypoints",
        path.waypoint_s_m.len(),
        bus::MAX_WAYPOINTS,
        hint,
    )?;
    let mut message = bus::Path::zeroed();
    message.stamp = stamp(tick, time_s);
    message.version = version;
    message.n_segments = path.segments.len() as u32;
    message.n_waypoints = path.waypoint_s_m.len() as u32;
    for (slot, segment) in message.segments.iter_mut().zip(&path.segments) {
        *slot = match *segment {
            Segment::Line { start, end } => bus::PathSegment {
                kind: bus::SEGMENT_LINE,
                _pad: 0,
                a: [start.x, start.y, end.x, end.y, 0.0, 0.0],
            },
            Segment::Arc(arc) => bus::PathSegment {
                kind: bus::SEGMENT_ARC,
                _pad: 0,
                a: [
                    arc.centre.x,
                    arc.centre.y,
                    arc.radius_m,
                    arc.start_angle_rad,
                    arc.sweep_rad,
                    0.0,
                ],
            },
        };
    }
    for (slot, s) in message.waypoint_s_m.iter_mut().zip(&path.waypoint_s_m) {
        *slot = *s;
    }
    Ok(message)
}

/// The message as a path.
pub fn path_from_message(message: &bus::Path) -> Path {
    let segments = message
        .segments()
        .iter()
        .map(|s| match s.kind {
            bus::SEGMENT_ARC => Segment::arc(Point::new(s.a[0], s.a[1]), s.a[2], s.a[3], s.a[4]),
            _ => Segment::line(Point::new(s.a[0], s.a[1]), Point::new(s.a[2], s.a[3])),
        })
        .collect();
    Path {
        segments,
        waypoint_s_m: message.waypoints_s_m().to_vec(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use runtime::scenario::Scenario;

    #[test]
    fn the_seed_path_crosses_the_bus_bit_identical() {
        let scenario = Scenario::seed().expect("seed");
        let path = scenario.mission_path().expect("plan");
        let message = path_to_message(&path, 3, 0, 0.0).expect("fits");
        assert_eq!(message.version, 3);
        assert_eq!(path_from_message(&message), path);
    }

    #[test]
    fn frames_estimates_commands_and_requests_cross_the_bus_bit_identical() {
        use runtime::node::EstimatorStep;
        let scenario = Scenario::seed().expect("seed");
        let mut sim =
            runtime::node::SimNode::new(&scenario, scenario.mission_path().expect("plan"))
                .expect("sim");
        let mut estimator = runtime::node::EstimatorNode::new(&scenario).expect("estimator");
        let path = scenario.mission_path().expect("plan");
        let mut controller =
            runtime::node::ControllerNode::new(&scenario, path).expect("controller");
        let mut frames_with_scans = 0;
        for _ in 0..50 {
            let frame = sim.sense();
            let (scan, odometry) = frame_to_messages(&frame).expect("fits");
            assert_eq!(odometry_from_message(&odometry), frame.odometry);
            assert_eq!(scan.as_ref().map(observations_from_message), frame.scan);
            assert_eq!(
                (odometry.stamp.tick, odometry.stamp.sim_time_s.to_bits()),
                (frame.tick, frame.time_s.to_bits())
            );
            frames_with_scans += usize::from(scan.is_some());
            let estimate = estimator
                .step(frame.tick, frame.time_s, frame.odometry, frame.scan.clone())
                .expect("a finite estimate");
            assert_eq!(
                estimate_from_message(&estimate_to_message(&estimate)),
                estimate
            );
            let steering = controller.update(&estimate);
            assert_eq!(
                steering_from_message(&steering_to_message(&steering, frame.time_s)),
                steering
            );
            let request = ReplanRequest {
                tick: estimate.tick,
                time_s: estimate.time_s,
                from: estimate.pose,
                next_waypoint: 3,
            };
            assert_eq!(replan_from_message(&replan_to_message(&request)), request);
            if sim
                .step(&frame, steering, &estimate)
                .expect("a finite step")
                .end
                .is_some()
            {
                break;
            }
        }
        assert!(
            frames_with_scans >= 5,
            "scans at 10 Hz in 50 control ticks at 50 Hz"
        );
    }

    #[test]
    fn too_many_segments_is_an_error_naming_the_limit() {
        let line = Segment::line(Point::new(0.0, 0.0), Point::new(1.0, 0.0));
        let path = Path {
            segments: vec![line; bus::MAX_SEGMENTS + 1],
            waypoint_s_m: vec![],
        };
        let err = path_to_message(&path, 0, 0, 0.0).expect_err("too long");
        assert!(err.to_string().contains("path segments"), "{err}");
    }
}
