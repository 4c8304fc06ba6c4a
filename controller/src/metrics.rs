//! [`TrackingMetrics`]: accumulates how well a run followed its path, from the
//! stream of [`Guidance`] the follower produced, into a serialisable
//! [`TrackingSummary`]. It deliberately sees only what the follower saw (the
//! estimate, not ground truth): feed it the true pose to score the controller alone.
//!
//! # Measures (Sujit et al. 2014 compare laws by cross-track error and effort)
//!
//! ```text
//! cte_rms = √( Σ e_k² Δt_k / Σ Δt_k ),    cte_max = max |e_k|,    effort = Σ u_k² Δt_k
//! ```
//!
//! with `e_k` the signed cross-track error and `u_k` the commanded (saturated)
//! lateral acceleration of sample `k`, held for `Δt_k`. Samples with a non-finite
//! cross-track error (no usable estimate) are left out of `cte_*` but not of `effort`.
//!
//! A waypoint at path arc length `s_w` is passed when the progress reaches it.
//! The robot's pose at that instant is interpolated linearly between the two
//! samples whose progress brackets `s_w` (heading via the wrapped difference),
//! and compared with the path's pose at `s_w`:
//! position error = distance, heading error = `wrap(ψ − ψ_w)`.

use geometry::{Pose, wrap_angle};
use planner::Path;
use serde::Serialize;

use crate::guidance::Guidance;

/// A waypoint counts as passed once the progress is within this [m] of it
/// (absorbs round-off between the planner's leg lengths and the segment sum).
const PASS_TOLERANCE_M: f64 = 1e-6;

/// Accumulator of tracking measures over one run.
#[derive(Debug, Clone, PartialEq)]
pub struct TrackingMetrics {
    /// Each waypoint's arc length [m] and the path's pose there.
    waypoints: Vec<(f64, Pose)>,
    passages: Vec<WaypointPassage>,
    /// The previous sample's time [s], progress [m] and estimate.
    previous: Option<(f64, f64, Pose)>,
    time_s: f64,
    cte_time_s: f64,
    cte_squared_integral_m2s: f64,
    cte_max_m: f64,
    control_effort: f64,
}

/// The pass of one waypoint.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct WaypointPassage {
    /// Index of the waypoint in `Path::waypoint_s_m`.
    pub index: usize,
    /// The waypoint's arc length along the path [m].
    pub s_m: f64,
    /// Time of the pass [s] since the first recorded sample.
    pub time_s: f64,
    /// Distance from the robot to the waypoint at the pass [m].
    pub position_error_m: f64,
    /// Robot heading minus the path heading at the waypoint, wrapped to (-π, π] [rad].
    pub heading_error_rad: f64,
}

/// The measures of one run.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TrackingSummary {
    /// Total recorded time [s].
    pub duration_s: f64,
    /// Time-weighted RMS of the cross-track error [m].
    pub cte_rms_m: f64,
    /// Largest absolute cross-track error [m].
    pub cte_max_m: f64,
    /// Control effort ∫ u² dt [m²/s³].
    pub control_effort: f64,
    /// The waypoints passed so far, in order.
    pub waypoints: Vec<WaypointPassage>,
}

impl TrackingMetrics {
    /// An empty accumulator for a run along `path` (its `waypoint_s_m` are the waypoints).
    pub fn new(path: &Path) -> Self {
        let waypoints = path
            .waypoint_s_m
            .iter()
            .filter_map(|&s_m| path.pose_at(s_m).map(|pose| (s_m, pose)))
            .collect();
        Self {
            waypoints,
            passages: Vec::new(),
            previous: None,
            time_s: 0.0,
            cte_time_s: 0.0,
            cte_squared_integral_m2s: 0.0,
            cte_max_m: 0.0,
            control_effort: 0.0,
        }
    }

    /// Adds one follower update whose command is held for `dt_s` seconds.
    pub fn record(&mut self, dt_s: f64, guidance: &Guidance) {
        let cte_m = guidance.cross_track_m;
        if cte_m.is_finite() {
            self.cte_time_s += dt_s;
            self.cte_squared_integral_m2s += cte_m * cte_m * dt_s;
            self.cte_max_m = self.cte_max_m.max(cte_m.abs());
        }
        self.control_effort += guidance.lateral_accel_mps2 * guidance.lateral_accel_mps2 * dt_s;
        if guidance.estimate.is_finite() {
            self.record_passages(guidance.progress_m, guidance.estimate);
            self.previous = Some((self.time_s, guidance.progress_m, guidance.estimate));
        }
        self.time_s += dt_s;
    }

    /// The measures so far.
    pub fn summary(&self) -> TrackingSummary {
        let cte_rms_m = if self.cte_time_s > 0.0 {
            (self.cte_squared_integral_m2s / self.cte_time_s).sqrt()
        } else {
            0.0
        };
        TrackingSummary {
            duration_s: self.time_s,
            cte_rms_m,
            cte_max_m: self.cte_max_m,
            control_effort: self.control_effort,
            waypoints: self.passages.clone(),
        }
    }

    /// Records every waypoint that `progress_m` has reached since the previous sample.
    fn record_passages(&mut self, progress_m: f64, estimate: Pose) {
        while let Some(&(s_m, waypoint)) = self.waypoints.get(self.passages.len()) {
            if progress_m < s_m - PASS_TOLERANCE_M {
                break;
            }
            let (time_s, pose) = match self.previous {
                Some((previous_time_s, previous_progress_m, previous))
                    if progress_m > previous_progress_m =>
                {
                    let fraction = ((s_m - previous_progress_m)
                        / (progress_m - previous_progress_m))
                        .clamp(0.0, 1.0);
                    (
                        previous_time_s + fraction * (self.time_s - previous_time_s),
                        lerp(previous, estimate, fraction),
                    )
                }
                _ => (self.time_s, estimate),
            };
            self.passages.push(WaypointPassage {
                index: self.passages.len(),
                s_m,
                time_s,
                position_error_m: pose.position().distance_to(waypoint.position()),
                heading_error_rad: wrap_angle(pose.heading - waypoint.heading),
            });
        }
    }
}

/// The pose a `fraction` of the way from `from` to `to` (heading along the shorter turn).
fn lerp(from: Pose, to: Pose, fraction: f64) -> Pose {
    Pose::new(
        from.x + fraction * (to.x - from.x),
        from.y + fraction * (to.y - from.y),
        wrap_angle(from.heading + fraction * wrap_angle(to.heading - from.heading)),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::guidance::Command;
    use geometry::Point;
    use planner::Segment;

    fn guidance(progress_m: f64, estimate: Pose, cross_track_m: f64, u: f64) -> Guidance {
        Guidance {
            command: Command {
                v_mps: 1.0,
                omega_radps: u,
            },
            lateral_accel_mps2: u,
            saturated: false,
            target: Point::default(),
            cross_track_m,
            progress_m,
            segment_idx: 0,
            finished: false,
            estimate,
        }
    }

    fn line_path() -> Path {
        Path {
            segments: vec![Segment::line(Point::new(0.0, 0.0), Point::new(10.0, 0.0))],
            waypoint_s_m: vec![4.0, 10.0],
        }
    }

    #[test]
    fn rms_max_and_effort_are_time_weighted() {
        let mut metrics = TrackingMetrics::new(&line_path());
        // 1 s at e = 3, u = 2, then 3 s at e = −1, u = 0: RMS = √((9 + 3)/4) = √3.
        metrics.record(1.0, &guidance(0.0, Pose::new(0.0, 3.0, 0.0), 3.0, 2.0));
        metrics.record(3.0, &guidance(1.0, Pose::new(1.0, -1.0, 0.0), -1.0, 0.0));
        let summary = metrics.summary();
        assert!((summary.cte_rms_m - 3.0f64.sqrt()).abs() < 1e-12);
        assert_eq!(summary.cte_max_m, 3.0);
        assert!((summary.control_effort - 4.0).abs() < 1e-12);
        assert_eq!(summary.duration_s, 4.0);
        assert!(summary.waypoints.is_empty());
    }

    #[test]
    fn waypoint_pass_is_interpolated_between_samples() {
        let mut metrics = TrackingMetrics::new(&line_path());
        // Progress 3.5 → 4.5 brackets the waypoint at s = 4 halfway; the robot
        // moves from (3.5, 0.2) to (4.5, 0.4), heading from −10° to +30°.
        metrics.record(
            0.1,
            &guidance(3.5, Pose::from_degrees(3.5, 0.2, -10.0), 0.2, 0.0),
        );
        metrics.record(
            0.1,
            &guidance(4.5, Pose::from_degrees(4.5, 0.4, 30.0), 0.4, 0.0),
        );
        let summary = metrics.summary();
        assert_eq!(summary.waypoints.len(), 1);
        let pass = summary.waypoints[0];
        assert_eq!(pass.index, 0);
        assert!((pass.position_error_m - 0.3).abs() < 1e-12, "{pass:?}");
        assert!(
            (pass.heading_error_rad.to_degrees() - 10.0).abs() < 1e-9,
            "{pass:?}"
        );
        assert!((pass.time_s - 0.05).abs() < 1e-12, "{pass:?}");
    }

    #[test]
    fn heading_error_wraps_across_pi() {
        let path = Path {
            segments: vec![Segment::line(Point::new(0.0, 0.0), Point::new(-10.0, 0.0))],
            waypoint_s_m: vec![10.0],
        };
        let mut metrics = TrackingMetrics::new(&path);
        // Path heading 180°; robot −178° at the end: 2° error, not −358°.
        metrics.record(
            0.1,
            &guidance(10.0, Pose::from_degrees(-10.0, 0.0, -178.0), 0.0, 0.0),
        );
        let pass = metrics.summary().waypoints[0];
        assert!(
            (pass.heading_error_rad.to_degrees() - 2.0).abs() < 1e-9,
            "{pass:?}"
        );
    }

    #[test]
    fn several_waypoints_in_one_step_are_all_recorded_once() {
        let mut metrics = TrackingMetrics::new(&line_path());
        metrics.record(0.1, &guidance(0.0, Pose::new(0.0, 0.0, 0.0), 0.0, 0.0));
        metrics.record(0.1, &guidance(12.0, Pose::new(12.0, 0.0, 0.0), 0.0, 0.0));
        metrics.record(0.1, &guidance(13.0, Pose::new(13.0, 0.0, 0.0), 0.0, 0.0));
        let summary = metrics.summary();
        assert_eq!(summary.waypoints.len(), 2);
        assert!(summary.waypoints[0].position_error_m < 1e-12);
        assert!(summary.waypoints[1].position_error_m < 1e-12);
    }

    #[test]
    fn non_finite_cross_track_is_left_out_of_rms() {
        let mut metrics = TrackingMetrics::new(&line_path());
        metrics.record(1.0, &guidance(0.0, Pose::new(0.0, 2.0, 0.0), 2.0, 0.0));
        metrics.record(
            1.0,
            &guidance(0.0, Pose::new(f64::NAN, 0.0, 0.0), f64::NAN, 1.0),
        );
        let summary = metrics.summary();
        assert!((summary.cte_rms_m - 2.0).abs() < 1e-12);
        assert!((summary.control_effort - 1.0).abs() < 1e-12);
    }
}
