//! [`Nlgl`]: the nonlinear guidance law of Park, Deyst & How, "A New Nonlinear
//! Guidance Logic for Trajectory Tracking", AIAA GNC 2004 (Sujit, Saripalli & Sousa
//! 2014, Algorithms 3 and 4 for lines and orbits). It owns the virtual target and
//! the lateral-acceleration command; the active segment, saturation and the
//! turn-rate command belong to the [`crate::PathFollower`].
//!
//! # Virtual target
//!
//! A circle of radius L1 about the robot `p` cuts the path ahead. On a line
//! `a + τ t` (unit `t`, robot projection `R`, cross-track `e`) the forward cut is
//!
//! ```text
//! τ = R + √(L1² − e²)                     (needs |e| ≤ L1)
//! ```
//!
//! and on an arc about `c` with radius `ρ`, at distance `d = |p − c|` from the centre,
//! the cut lies at polar angle `θ + σγ` ahead of the robot's polar angle `θ`:
//!
//! ```text
//! cos γ = (d² + ρ² − L1²) / (2 d ρ)       (needs |cos γ| ≤ 1)
//! ```
//!
//! The target is the cut farthest along the path among the segments that start
//! within 2 (L1 + |e|) of the robot's progress (so it cannot jump to a far part of
//! a path that loops back near the robot); a cut must lie on its segment, except on
//! the last one, which is extended. With no cut (the robot is more than L1 from the
//! path), the target is the point L1 further along the path than the robot's
//! closest point.
//!
//! # Guidance law
//!
//! ```text
//! η = wrap(atan2(target − p) − χ)         angle from the velocity to the line of sight
//! u = 2 v² sin η / L1                     lateral acceleration,  ω = u / v
//! ```
//!
//! χ is the course, the direction of the velocity vector, as Park, Deyst & How define η;
//! it differs from the body heading ψ by the sideslip. The follower passes the course it
//! reads from the track of the estimates, or ψ below 0.5 m/s, before the estimate has
//! moved 1 m, and in a slide (the `course` module gives the rule and why).
//!
//! On an orbit the velocity is tangent and the L1 chord makes `sin η = L1 / (2ρ)`, so
//! `u = v²/ρ`: NLGL tracks circles with no steady-state offset for any L1 < 2ρ, and
//! measured from χ it keeps that under a steady sideslip.
//!
//! # Linearised on a line
//!
//! With the cross-track error e (left of the line positive, |e| ≪ L1) and the course
//! relative to the line ε, small: the target is L1 ahead, so `η ≈ −(ε + e/L1)` and
//!
//! ```text
//! ė = v ε,   ë = v ε̇ = u ≈ −(2v²/L1) (ε + e/L1)   ⇒   ë + (2v/L1) ė + (2v²/L1²) e = 0
//! ω_n = √2 · v / L1,   ζ = 1/√2   (Park, Deyst & How's linear analysis)
//! ```

use geometry::{Point, Pose, wrap_angle};
use planner::{Path, Segment};

use crate::projection::{ZERO_LENGTH_M, project};

/// NLGL (a private strategy behind `Law::Nlgl`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Nlgl {
    /// Look-ahead distance L1 [m].
    pub(crate) lookahead_m: f64,
}

/// Where the robot is on the path, as the follower tracks it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct PathPosition {
    /// Index of the active segment.
    pub(crate) segment_idx: usize,
    /// Robot's arc length along the active segment [m] (continuous on arcs).
    pub(crate) along_m: f64,
    /// Robot's progress from the path start [m].
    pub(crate) progress_m: f64,
    /// Cross-track error on the active segment [m].
    pub(crate) cross_track_m: f64,
}

impl Nlgl {
    /// The virtual target for the robot at `robot` on `path`.
    pub(crate) fn virtual_target(
        &self,
        path: &Path,
        segment_start_s_m: &[f64],
        position: PathPosition,
        robot: Point,
    ) -> Point {
        let lookahead_m = self.lookahead_m;
        let window_end_m = position.progress_m + 2.0 * (lookahead_m + position.cross_track_m.abs());
        let last_idx = path.segments.len().saturating_sub(1);
        let mut target = None;
        for (idx, segment) in path.segments.iter().enumerate().skip(position.segment_idx) {
            if segment_start_s_m
                .get(idx)
                .is_some_and(|&s| s > window_end_m)
            {
                break;
            }
            if segment.length_m() <= ZERO_LENGTH_M {
                continue;
            }
            let along_m = if idx == position.segment_idx {
                position.along_m
            } else {
                project(segment, robot, None).along_m
            };
            if let Some(cut) = forward_cut(segment, robot, along_m, lookahead_m, idx == last_idx) {
                target = Some(cut);
            }
        }
        target.unwrap_or_else(|| {
            path.pose_at(position.progress_m + lookahead_m)
                .map_or(robot, Pose::position)
        })
    }

    /// `u = 2 v² sin η / L1` [m/s²] (unsaturated) towards `target`, for the robot at
    /// `robot` moving along the course `course_rad`.
    pub(crate) fn lateral_accel(
        &self,
        target: Point,
        robot: Point,
        course_rad: f64,
        speed_mps: f64,
    ) -> f64 {
        let eta_rad = wrap_angle(robot.bearing_to(target) - course_rad);
        2.0 * speed_mps * speed_mps * eta_rad.sin() / self.lookahead_m
    }
}

/// The forward cut of the circle of radius `lookahead_m` about `robot` with `segment`,
/// whose arc-length projection of the robot is `along_m`. `None` when the circle
/// misses the segment (or, unless `extended`, cuts it only beyond its end).
pub(crate) fn forward_cut(
    segment: &Segment,
    robot: Point,
    along_m: f64,
    lookahead_m: f64,
    extended: bool,
) -> Option<Point> {
    let length_m = segment.length_m();
    match *segment {
        Segment::Line { start, end } => {
            let cross_track_m = project(segment, robot, None).cross_track_m;
            let half_chord_sq = lookahead_m * lookahead_m - cross_track_m * cross_track_m;
            if half_chord_sq < 0.0 {
                return None;
            }
            let tau_m = along_m + half_chord_sq.sqrt();
            on_segment(tau_m, length_m, extended)
                .then(|| start.offset(start.bearing_to(end), tau_m))
        }
        Segment::Arc(arc) => {
            let (centre, radius_m) = (arc.centre, arc.radius_m);
            let range_m = centre.distance_to(robot);
            if range_m <= ZERO_LENGTH_M {
                return None;
            }
            let cos_gamma = (range_m * range_m + radius_m * radius_m - lookahead_m * lookahead_m)
                / (2.0 * range_m * radius_m);
            if !(-1.0..=1.0).contains(&cos_gamma) {
                return None;
            }
            let cut_angle_rad = along_m / radius_m + cos_gamma.acos();
            on_segment(cut_angle_rad * radius_m, length_m, extended)
                .then(|| centre.offset(arc.start_angle_rad + arc.turn() * cut_angle_rad, radius_m))
        }
    }
}

/// True when arc length `s_m` lies on a segment of `length_m` (or beyond it, if `extended`).
fn on_segment(s_m: f64, length_m: f64, extended: bool) -> bool {
    s_m >= 0.0 && (extended || s_m <= length_m)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::{FRAC_PI_2, PI};

    #[test]
    fn line_cut_is_l1_from_the_robot_and_ahead() {
        let line = Segment::line(Point::new(0.0, 0.0), Point::new(0.0, -100.0));
        // Heading −y; robot at (3, −20): along 20, 3 m off. Cut at along 20 + 4 with L1 = 5.
        let cut = forward_cut(&line, Point::new(3.0, -20.0), 20.0, 5.0, false).unwrap();
        assert!(
            cut.x.abs() < 1e-12 && (cut.y + 24.0).abs() < 1e-12,
            "{cut:?}"
        );
        assert!(forward_cut(&line, Point::new(6.0, -20.0), 20.0, 5.0, false).is_none());
        // Near the end the cut lies beyond it: only the extended (last) segment accepts it.
        assert!(forward_cut(&line, Point::new(0.0, -98.0), 98.0, 5.0, false).is_none());
        assert!(forward_cut(&line, Point::new(0.0, -98.0), 98.0, 5.0, true).is_some());
    }

    #[test]
    fn arc_cut_is_l1_from_the_robot_on_the_circle_ahead() {
        // A right turn, clockwise from the top.
        let arc = Segment::arc(Point::new(0.0, 0.0), 5.0, FRAC_PI_2, -PI);
        // Robot at the top, on the circle: the cut is at polar angle π/2 − γ,
        // where the chord L1 = 5 subtends γ = 2 asin(L1 / 2ρ) = π/3.
        let cut = forward_cut(&arc, Point::new(0.0, 5.0), 0.0, 5.0, false).unwrap();
        let expected = Point::new(0.0, 0.0).offset(FRAC_PI_2 - PI / 3.0, 5.0);
        assert!(cut.distance_to(expected) < 1e-12, "{cut:?} vs {expected:?}");
        assert!((cut.distance_to(Point::new(0.0, 5.0)) - 5.0).abs() < 1e-12);
    }

    #[test]
    fn orbit_command_is_v_squared_over_rho() {
        // On the orbit, η = γ/2 with sin η = L1/(2ρ), so u = v²/ρ whatever L1 < 2ρ.
        for lookahead_m in [1.0, 2.5, 5.0, 9.0] {
            let nlgl = Nlgl { lookahead_m };
            let arc = Segment::arc(Point::new(0.0, 0.0), 5.0, -FRAC_PI_2, PI);
            let robot = Pose::new(0.0, -5.0, 0.0);
            let target = forward_cut(&arc, robot.position(), 0.0, lookahead_m, false).unwrap();
            let u = nlgl.lateral_accel(target, robot.position(), robot.heading, 5.0);
            assert!((u - 5.0).abs() < 1e-12, "L1 {lookahead_m}: u = {u}");
        }
    }

    /// The virtual target (L1 = 5 m) for the robot at `robot`, projected on the first
    /// segment at `(along_m, cross_track_m)`.
    fn target_of(
        path: &Path,
        starts_m: &[f64],
        (along_m, cross_track_m): (f64, f64),
        robot: Point,
    ) -> Point {
        let position = PathPosition {
            segment_idx: 0,
            along_m,
            progress_m: along_m,
            cross_track_m,
        };
        Nlgl { lookahead_m: 5.0 }.virtual_target(path, starts_m, position, robot)
    }

    #[test]
    fn far_from_the_path_the_target_is_l1_along_from_the_closest_point() {
        let path = Path {
            segments: vec![Segment::line(Point::new(0.0, 0.0), Point::new(100.0, 0.0))],
            waypoint_s_m: vec![100.0],
        };
        let target = target_of(&path, &[0.0], (30.0, 20.0), Point::new(30.0, 20.0));
        assert!(
            (target.x - 35.0).abs() < 1e-12 && target.y.abs() < 1e-12,
            "{target:?}"
        );
    }

    #[test]
    fn near_a_corner_the_target_is_on_the_next_segment() {
        let path = Path {
            segments: vec![
                Segment::line(Point::new(0.0, 0.0), Point::new(10.0, 0.0)),
                Segment::line(Point::new(10.0, 0.0), Point::new(10.0, 10.0)),
            ],
            waypoint_s_m: vec![10.0, 20.0],
        };
        let target = target_of(&path, &[0.0, 10.0], (7.0, 0.0), Point::new(7.0, 0.0));
        // Circle of radius 5 about (7, 0) meets x = 10 at y = 4.
        assert!(
            (target.x - 10.0).abs() < 1e-12 && (target.y - 4.0).abs() < 1e-12,
            "{target:?}"
        );
    }
}
