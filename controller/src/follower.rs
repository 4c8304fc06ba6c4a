//! [`PathFollower`]: the part of path following that carrot chasing and NLGL share.
//! It owns which segment of the [`planner::Path`] is active, the robot's signed
//! cross-track error and along-track progress, saturation and the turn-rate
//! command, and dispatches to the law chosen by [`crate::Law`]. It deliberately
//! does not integrate the vehicle, read a clock or know where the estimate comes from.
//!
//! # Segment switching, by progress along the path
//!
//! The robot `p` is projected on the active segment `k` (arc length `s_k(p)`,
//! see the `projection` module). The follower advances to the next segment when
//!
//! ```text
//! s_k(p) ≥ length_k                                        (passed the end), or
//! 0 < s_j(p) ≤ length_j  and  dist(p, seg_j) < dist(p, seg_k)   (cut a corner),
//! ```
//!
//! `j` being the next segment of non-zero length. Zero-length segments are
//! stepped over; the index never goes back. Nothing here compares coordinates
//! (the seed's `x < x_f` switching broke on lines heading −x).
//!
//! # Outputs
//!
//! ```text
//! progress s = s_start(k) + max(s_k(p), 0),    finished ⇔ k = last and s_k(p) ≥ length_k
//! u_sat = clamp(u, −u_max, u_max),              ω = u_sat / v
//! ```
//!
//! The law's `u` is measured from the pointing angle of the `course` module: the
//! course read from the track of the estimates this follower has seen, or the heading.

use geometry::{Point, Pose};
use planner::{Path, Segment};

use crate::carrot::CarrotChaser;
use crate::config::{ControllerConfig, Law};
use crate::course::CourseTracker;
use crate::error::ConfigError;
use crate::guidance::{Command, Guidance};
use crate::nlgl::{Nlgl, PathPosition};
use crate::projection::{SegmentProjection, ZERO_LENGTH_M, project};

/// Below this speed [m/s] the vehicle cannot turn: ω = 0.
const MIN_TURNING_SPEED_MPS: f64 = 1e-9;

/// Follows a [`Path`] with carrot chasing or NLGL.
#[derive(Debug, Clone, PartialEq)]
pub struct PathFollower {
    path: Path,
    /// Arc length from the path start to each segment's start [m].
    segment_start_s_m: Vec<f64>,
    strategy: Strategy,
    max_lateral_accel_mps2: f64,
    segment_idx: usize,
    /// The last projection on the active segment (None right after entering it).
    along_m: Option<f64>,
    /// Progress of the last finite estimate [m].
    progress_m: f64,
    /// The recent estimates, for the course the laws point with.
    course: CourseTracker,
}

/// The guidance law behind [`Law`].
#[derive(Debug, Clone, Copy, PartialEq)]
enum Strategy {
    Carrot(CarrotChaser),
    Nlgl(Nlgl),
}

impl PathFollower {
    /// A follower for `path`, starting on its first segment. Fails when `config`
    /// is invalid (see [`ControllerConfig::validate`]), the path is empty, or a
    /// segment is not finite (or an arc's radius is not > 0).
    pub fn new(path: Path, config: &ControllerConfig) -> Result<Self, ConfigError> {
        config.validate()?;
        if path.segments.is_empty() {
            return Err(ConfigError::EmptyPath);
        }
        for (index, segment) in path.segments.iter().enumerate() {
            check_segment(segment)
                .map_err(|reason| ConfigError::InvalidSegment { index, reason })?;
        }
        let segment_start_s_m = path
            .segments
            .iter()
            .scan(0.0, |s_m, segment| {
                let start_m = *s_m;
                *s_m += segment.length_m();
                Some(start_m)
            })
            .collect();
        let strategy = match config.law {
            Law::Carrot => Strategy::Carrot(CarrotChaser {
                carrot_distance_m: config.carrot_distance,
                lead_angle_rad: config.lead_angle_deg.to_radians(),
                gain: config.gain,
            }),
            Law::Nlgl => Strategy::Nlgl(Nlgl {
                lookahead_m: config.lookahead_m,
            }),
        };
        Ok(Self {
            path,
            segment_start_s_m,
            strategy,
            max_lateral_accel_mps2: config.max_lateral_accel,
            segment_idx: 0,
            along_m: None,
            progress_m: 0.0,
            course: CourseTracker::new(config.max_course_sideslip_deg.to_radians()),
        })
    }

    /// The path being followed.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Guidance for the robot at `estimate` moving forward at `speed_mps` [m/s]
    /// (negative or non-finite speeds count as 0). A non-finite estimate leaves
    /// the follower's state unchanged and commands ω = 0.
    pub fn update(&mut self, estimate: Pose, speed_mps: f64) -> Guidance {
        let speed_mps = if speed_mps.is_finite() {
            speed_mps.max(0.0)
        } else {
            0.0
        };
        if !estimate.is_finite() {
            return self.coast(estimate, speed_mps, f64::NAN, false);
        }
        let course_rad = self.course.update(estimate, speed_mps).angle_rad();
        let robot = estimate.position();
        self.advance(robot);
        let segment = self.path.segments[self.segment_idx];
        let projection = project(&segment, robot, self.along_m);
        self.along_m = Some(projection.along_m);
        self.progress_m = self.segment_start_s_m[self.segment_idx] + projection.along_m.max(0.0);
        let is_last = self.segment_idx + 1 == self.path.segments.len();
        if is_last && projection.along_m >= segment.length_m() {
            let cross_track_m = projection.cross_track_m;
            return self.coast(estimate, speed_mps, cross_track_m, true);
        }
        let (target, unsaturated_mps2) =
            self.steer(&segment, projection, robot, course_rad, speed_mps);
        let lateral_accel_mps2 =
            unsaturated_mps2.clamp(-self.max_lateral_accel_mps2, self.max_lateral_accel_mps2);
        let omega_radps = if speed_mps > MIN_TURNING_SPEED_MPS {
            lateral_accel_mps2 / speed_mps
        } else {
            0.0
        };
        Guidance {
            command: Command {
                v_mps: speed_mps,
                omega_radps,
            },
            lateral_accel_mps2,
            saturated: unsaturated_mps2.abs() > self.max_lateral_accel_mps2,
            target,
            cross_track_m: projection.cross_track_m,
            progress_m: self.progress_m,
            segment_idx: self.segment_idx,
            finished: false,
            estimate,
        }
    }

    /// Moves the active segment forward while the robot has passed its end or cut
    /// the corner to the next one (see the module doc); never backward.
    fn advance(&mut self, robot: Point) {
        let last_idx = self.path.segments.len() - 1;
        while self.segment_idx < last_idx {
            let current = &self.path.segments[self.segment_idx];
            let current_length_m = current.length_m();
            if current_length_m <= ZERO_LENGTH_M {
                self.enter(self.segment_idx + 1);
                continue;
            }
            let on_current = project(current, robot, self.along_m);
            if on_current.along_m >= current_length_m {
                self.enter(self.segment_idx + 1);
                continue;
            }
            let next = (self.segment_idx + 1..=last_idx)
                .find(|&idx| self.path.segments[idx].length_m() > ZERO_LENGTH_M);
            let Some(next_idx) = next else { break };
            let next_segment = &self.path.segments[next_idx];
            let on_next = project(next_segment, robot, None);
            let cut_corner = on_next.along_m > 0.0
                && on_next.along_m <= next_segment.length_m()
                && on_next.distance_m < on_current.distance_m;
            if !cut_corner {
                break;
            }
            self.enter(next_idx);
        }
    }

    /// Makes `idx` the active segment.
    fn enter(&mut self, idx: usize) {
        self.segment_idx = idx;
        self.along_m = None;
    }

    /// The active law's target and unsaturated lateral acceleration [m/s²] for the robot
    /// at `robot` moving along `course_rad` (the course, or the heading).
    fn steer(
        &self,
        segment: &Segment,
        projection: SegmentProjection,
        robot: Point,
        course_rad: f64,
        speed_mps: f64,
    ) -> (Point, f64) {
        match self.strategy {
            Strategy::Carrot(chaser) => {
                let command = chaser.steer(segment, robot, course_rad, speed_mps);
                (command.carrot, command.lateral_accel_mps2)
            }
            Strategy::Nlgl(nlgl) => {
                let position = PathPosition {
                    segment_idx: self.segment_idx,
                    along_m: projection.along_m,
                    progress_m: self.progress_m,
                    cross_track_m: projection.cross_track_m,
                };
                let target =
                    nlgl.virtual_target(&self.path, &self.segment_start_s_m, position, robot);
                (
                    target,
                    nlgl.lateral_accel(target, robot, course_rad, speed_mps),
                )
            }
        }
    }

    /// Guidance that keeps the heading (ω = 0): after the end, or without a usable estimate.
    fn coast(
        &self,
        estimate: Pose,
        speed_mps: f64,
        cross_track_m: f64,
        finished: bool,
    ) -> Guidance {
        let end = self
            .path
            .segments
            .last()
            .map_or(Point::default(), |s| s.end_pose().position());
        Guidance {
            command: Command {
                v_mps: speed_mps,
                omega_radps: 0.0,
            },
            lateral_accel_mps2: 0.0,
            saturated: false,
            target: end,
            cross_track_m,
            progress_m: self.progress_m,
            segment_idx: self.segment_idx,
            finished,
            estimate,
        }
    }
}

/// Why `segment` cannot be followed, if it cannot.
fn check_segment(segment: &Segment) -> Result<(), &'static str> {
    match *segment {
        Segment::Line { start, end } => {
            if start.is_finite() && end.is_finite() {
                Ok(())
            } else {
                Err("line end points must be finite")
            }
        }
        Segment::Arc(arc) => {
            if !(arc.centre.is_finite()
                && arc.start_angle_rad.is_finite()
                && arc.sweep_rad.is_finite())
            {
                Err("arc centre and angles must be finite")
            } else if !(arc.radius_m.is_finite() && arc.radius_m > 0.0) {
                Err("arc radius must be > 0 and finite")
            } else {
                Ok(())
            }
        }
    }
}
