//! The geometric path that the planner hands to the controller: a chain of
//! straight [`Segment::Line`]s and circular [`Segment::Arc`]s, parametrised by arc
//! length `s` [m] from the start of the path.
//!
//! This is the planner's output contract. It knows nothing about how a path was
//! found (Dubins, or a hand-written test path) nor about how it is followed.

use geometry::{Point, Pose, wrap_angle};

/// One piece of a path.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Segment {
    /// A straight line from `start` to `end`.
    Line {
        /// First point [m].
        start: Point,
        /// Last point [m].
        end: Point,
    },
    /// A circular arc.
    Arc(Arc),
}

/// A circular arc about `centre`, the turning piece of a path.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Arc {
    /// Centre of the turning circle [m].
    pub centre: Point,
    /// Radius [m], > 0.
    pub radius_m: f64,
    /// Polar angle of the arc's first point as seen from `centre` [rad].
    pub start_angle_rad: f64,
    /// Signed swept angle [rad]: positive turns left (counter-clockwise),
    /// negative turns right. May exceed π in magnitude (up to 2π).
    pub sweep_rad: f64,
}

impl Arc {
    /// The sense of the turn: +1 left (counter-clockwise), −1 right.
    pub fn turn(&self) -> f64 {
        self.sweep_rad.signum()
    }

    /// Length of the arc [m].
    pub fn length_m(&self) -> f64 {
        self.radius_m * self.sweep_rad.abs()
    }

    /// Pose at arc length `s_m` (not clamped) from the arc's first point, heading along
    /// the direction of travel.
    fn pose_at(&self, s_m: f64) -> Pose {
        let turn = self.turn();
        let angle = self.start_angle_rad + turn * s_m / self.radius_m;
        let p = self.centre.offset(angle, self.radius_m);
        Pose::new(
            p.x,
            p.y,
            wrap_angle(angle + turn * std::f64::consts::FRAC_PI_2),
        )
    }
}

impl Segment {
    /// The line from `start` to `end`.
    pub fn line(start: Point, end: Point) -> Segment {
        Segment::Line { start, end }
    }

    /// The arc about `centre` of `radius_m` that starts at polar angle `start_angle_rad`
    /// and sweeps `sweep_rad` (positive: a left turn); see [`Arc`].
    pub fn arc(centre: Point, radius_m: f64, start_angle_rad: f64, sweep_rad: f64) -> Segment {
        Segment::Arc(Arc {
            centre,
            radius_m,
            start_angle_rad,
            sweep_rad,
        })
    }

    /// Length of the segment [m].
    pub fn length_m(&self) -> f64 {
        match *self {
            Segment::Line { start, end } => start.distance_to(end),
            Segment::Arc(arc) => arc.length_m(),
        }
    }

    /// Pose at arc length `s_m` from the segment's start, clamped to [0, length].
    /// The heading is the direction of travel.
    pub fn pose_at(&self, s_m: f64) -> Pose {
        let s_m = s_m.clamp(0.0, self.length_m());
        match *self {
            Segment::Line { start, end } => {
                let heading = start.bearing_to(end);
                let p = start.offset(heading, s_m);
                Pose::new(p.x, p.y, heading)
            }
            Segment::Arc(arc) => arc.pose_at(s_m),
        }
    }

    /// First pose of the segment.
    pub fn start_pose(&self) -> Pose {
        self.pose_at(0.0)
    }

    /// Last pose of the segment.
    pub fn end_pose(&self) -> Pose {
        self.pose_at(self.length_m())
    }

    /// Signed curvature [1/m]: 0 on lines, +1/ρ on left arcs, −1/ρ on right arcs.
    pub fn curvature(&self) -> f64 {
        match *self {
            Segment::Line { .. } => 0.0,
            Segment::Arc(arc) => arc.turn() / arc.radius_m,
        }
    }
}

/// A path: segments joined end to end, with the arc length at which each
/// waypoint is reached.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Path {
    /// The segments in travel order. Zero-length segments are allowed.
    pub segments: Vec<Segment>,
    /// Arc length [m] from the path start at which each waypoint lies, in order.
    pub waypoint_s_m: Vec<f64>,
}

impl Path {
    /// Total length [m].
    pub fn length_m(&self) -> f64 {
        self.segments.iter().map(Segment::length_m).sum()
    }

    /// Pose at arc length `s_m` from the path start, clamped to the path.
    /// `None` for an empty path.
    pub fn pose_at(&self, s_m: f64) -> Option<Pose> {
        let mut remaining = s_m.max(0.0);
        let last = self.segments.last()?;
        for segment in &self.segments {
            let length = segment.length_m();
            if remaining <= length {
                return Some(segment.pose_at(remaining));
            }
            remaining -= length;
        }
        Some(last.end_pose())
    }

    /// Poses every `step_m` metres along the path, always including the final pose.
    pub fn sample(&self, step_m: f64) -> Vec<Pose> {
        let total = self.length_m();
        let mut poses = Vec::new();
        if self.segments.is_empty() || step_m.is_nan() || step_m <= 0.0 {
            return poses;
        }
        let n_steps = (total / step_m).floor() as usize;
        for i in 0..=n_steps {
            if let Some(p) = self.pose_at(i as f64 * step_m) {
                poses.push(p);
            }
        }
        if n_steps as f64 * step_m < total
            && let Some(p) = self.pose_at(total)
        {
            poses.push(p);
        }
        poses
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::{FRAC_PI_2, PI};

    #[test]
    fn left_arc_heading_is_tangent() {
        let arc = Segment::arc(Point::new(0.0, 0.0), 2.0, -FRAC_PI_2, PI);
        let start = arc.start_pose();
        assert!((start.x - 0.0).abs() < 1e-12 && (start.y + 2.0).abs() < 1e-12);
        assert!(start.heading.abs() < 1e-12);
        let end = arc.end_pose();
        assert!((end.y - 2.0).abs() < 1e-12);
        assert!((wrap_angle(end.heading - PI)).abs() < 1e-12);
        assert!((arc.length_m() - 2.0 * PI).abs() < 1e-12);
    }

    #[test]
    fn right_arc_turns_clockwise() {
        let arc = Segment::arc(Point::new(0.0, 0.0), 1.0, FRAC_PI_2, -FRAC_PI_2);
        assert!(arc.start_pose().heading.abs() < 1e-12);
        let end = arc.end_pose();
        assert!((end.x - 1.0).abs() < 1e-12 && end.y.abs() < 1e-12);
        assert!((end.heading + FRAC_PI_2).abs() < 1e-12);
        assert!(arc.curvature() < 0.0);
    }

    #[test]
    fn sample_includes_endpoint() {
        let path = Path {
            segments: vec![Segment::line(Point::new(0.0, 0.0), Point::new(1.05, 0.0))],
            waypoint_s_m: vec![1.05],
        };
        let samples = path.sample(0.5);
        assert_eq!(samples.len(), 4);
        assert!((samples.last().map(|p| p.x).unwrap_or(0.0) - 1.05).abs() < 1e-12);
    }
}
