//! [`SegmentProjection`]: where the robot is relative to one path segment - its
//! arc-length position along it, its signed cross-track error and its distance to
//! the segment. Shared by the [`crate::PathFollower`] (segment switching, progress)
//! and the NLGL virtual target. It deliberately knows nothing of guidance laws.
//!
//! # Model
//!
//! Line from `a` to `b`, unit direction `t = (b − a)/|b − a|`, robot `p`:
//!
//! ```text
//! along = (p − a) · t,     cross = t × (p − a)   (z component: left of the line > 0)
//! ```
//!
//! Arc about centre `c`, radius `ρ`, start polar angle `θ₀`, turn direction
//! `σ = sign(sweep)` (+1 left): with the robot's polar angle `θ = atan2(p − c)`,
//!
//! ```text
//! along = ρ · wrap(σ (θ − θ₀)),     cross = σ (ρ − |p − c|)
//! ```
//!
//! (left of a left arc is towards its centre). An arc may sweep more than π, where
//! `wrap` is ambiguous, so the follower passes the previous `along` of the active
//! arc and the angle is unwrapped continuously from it instead.

use geometry::{Point, wrap_angle};
use planner::Segment;

/// Segments shorter than this [m] count as zero-length (they are skipped).
pub(crate) const ZERO_LENGTH_M: f64 = 1e-9;

/// The robot relative to one segment.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct SegmentProjection {
    /// Arc length [m] from the segment's start to the robot's foot point; negative
    /// before the start, beyond the length after the end (not clamped).
    pub(crate) along_m: f64,
    /// Signed cross-track error [m], left of the direction of travel positive.
    pub(crate) cross_track_m: f64,
    /// Distance [m] from the robot to the nearest point of the finite segment.
    pub(crate) distance_m: f64,
}

/// Projects `robot` onto `segment`. For an arc, `previous_along_m` (the last
/// projection on the same arc) makes the polar angle continuous across ±π;
/// `None` takes the angle in (−π, π] about the arc's start.
pub(crate) fn project(
    segment: &Segment,
    robot: Point,
    previous_along_m: Option<f64>,
) -> SegmentProjection {
    match *segment {
        Segment::Line { start, end } => project_on_line(start, end, robot),
        Segment::Arc(arc) => {
            let (centre, radius_m, turn) = (arc.centre, arc.radius_m, arc.turn());
            let raw_angle_rad = wrap_angle(turn * (centre.bearing_to(robot) - arc.start_angle_rad));
            let angle_rad = match previous_along_m {
                Some(previous_m) => {
                    let previous_rad = previous_m / radius_m;
                    previous_rad + wrap_angle(raw_angle_rad - previous_rad)
                }
                None => raw_angle_rad,
            };
            let along_m = angle_rad * radius_m;
            let range_m = centre.distance_to(robot);
            let distance_m = if (0.0..=segment.length_m()).contains(&along_m) {
                (range_m - radius_m).abs()
            } else {
                robot
                    .distance_to(segment.start_pose().position())
                    .min(robot.distance_to(segment.end_pose().position()))
            };
            SegmentProjection {
                along_m,
                cross_track_m: turn * (radius_m - range_m),
                distance_m,
            }
        }
    }
}

/// Projection on the line from `start` to `end` (a zero-length line is its start point).
fn project_on_line(start: Point, end: Point, robot: Point) -> SegmentProjection {
    let length_m = start.distance_to(end);
    if length_m <= ZERO_LENGTH_M {
        return SegmentProjection {
            along_m: 0.0,
            cross_track_m: 0.0,
            distance_m: robot.distance_to(start),
        };
    }
    let (tx, ty) = ((end.x - start.x) / length_m, (end.y - start.y) / length_m);
    let (rx, ry) = (robot.x - start.x, robot.y - start.y);
    let along_m = rx * tx + ry * ty;
    let clamped_m = along_m.clamp(0.0, length_m);
    let foot = Point::new(start.x + clamped_m * tx, start.y + clamped_m * ty);
    SegmentProjection {
        along_m,
        cross_track_m: tx * ry - ty * rx,
        distance_m: robot.distance_to(foot),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::{FRAC_PI_2, PI};

    #[test]
    fn line_heading_minus_x_measures_along_and_left() {
        // Heading −x, left of travel is −y.
        let line = Segment::line(Point::new(100.0, 0.0), Point::new(50.0, 0.0));
        let p = project(&line, Point::new(70.0, -2.0), None);
        assert!((p.along_m - 30.0).abs() < 1e-12);
        assert!((p.cross_track_m - 2.0).abs() < 1e-12);
        assert!((p.distance_m - 2.0).abs() < 1e-12);
        let behind = project(&line, Point::new(103.0, 4.0), None);
        assert!((behind.along_m + 3.0).abs() < 1e-12);
        assert!((behind.distance_m - 5.0).abs() < 1e-12);
    }

    #[test]
    fn left_arc_inside_is_left() {
        let arc = Segment::arc(Point::new(0.0, 0.0), 10.0, -FRAC_PI_2, PI);
        // Polar angle 0 is a quarter turn (5π m) into the arc; 9 m from the centre is 1 m inside.
        let p = project(&arc, Point::new(9.0, 0.0), None);
        assert!((p.along_m - 5.0 * PI).abs() < 1e-12);
        assert!((p.cross_track_m - 1.0).abs() < 1e-12);
        assert!((p.distance_m - 1.0).abs() < 1e-12);
    }

    #[test]
    fn right_arc_inside_is_right() {
        let arc = Segment::arc(Point::new(0.0, 0.0), 10.0, FRAC_PI_2, -PI);
        let p = project(&arc, Point::new(8.0, 0.0), None);
        assert!((p.along_m - 5.0 * PI).abs() < 1e-12);
        assert!((p.cross_track_m + 2.0).abs() < 1e-12);
    }

    #[test]
    fn long_arc_is_unwrapped_from_the_previous_projection() {
        // A 1.75-turn left arc; the robot at polar angle −π/2 + 1.5π = π, i.e. 1.5π rad in.
        let arc = Segment::arc(Point::new(0.0, 0.0), 1.0, -FRAC_PI_2, 1.75 * PI);
        let robot = Point::new(-1.0, 1e-9);
        let fresh = project(&arc, robot, None);
        assert!(
            (fresh.along_m + 0.5 * PI).abs() < 1e-6,
            "fresh wraps to −π/2: {fresh:?}"
        );
        let tracked = project(&arc, robot, Some(1.4 * PI));
        assert!((tracked.along_m - 1.5 * PI).abs() < 1e-6, "{tracked:?}");
    }
}
