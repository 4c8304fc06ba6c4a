//! The referee: waypoints reached in order, and when the run ends. It sees only the truth at
//! control ticks and the controller's `finished` flag, so the sim node (which must decide in
//! lockstep) and the scorer (which reports) reach the same verdict from the same data.

use geometry::{Pose, wrap_angle};
use serde::{Deserialize, Serialize};

/// How long the robot may stand still before the run counts as stuck [s].
const STUCK_AFTER_S: f64 = 5.0;
/// Speed below which the robot counts as standing still [m/s].
const STUCK_SPEED_MPS: f64 = 0.05;
/// No stuck verdict before this sim time [s] (the robot starts at rest).
const STUCK_GRACE_S: f64 = 1.0;

/// Why a run ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum EndReason {
    /// Every waypoint was reached in order.
    Completed,
    /// The follower reached the end of the path without reaching every waypoint.
    PathEnded,
    /// `sim.time_limit_s` passed.
    TimeLimit,
    /// The robot stood still for too long.
    Stuck,
    /// The launcher stopped the run before its end (a node died, hung or left, or the
    /// run was interrupted); the figures are those up to the last scored tick. Never the
    /// code of a Finished: only the sim's report and the summary carry it.
    Stopped,
}

impl EndReason {
    /// Every end reason, in code order.
    pub const ALL: [EndReason; 5] = [
        EndReason::Completed,
        EndReason::PathEnded,
        EndReason::TimeLimit,
        EndReason::Stuck,
        EndReason::Stopped,
    ];

    /// The snake-case name (as in `summary.json`).
    pub const fn name(self) -> &'static str {
        match self {
            EndReason::Completed => "completed",
            EndReason::PathEnded => "path_ended",
            EndReason::TimeLimit => "time_limit",
            EndReason::Stuck => "stuck",
            EndReason::Stopped => "stopped",
        }
    }

    /// A stable code for the bus (`RunControl::code`).
    pub fn code(self) -> i32 {
        match self {
            EndReason::Completed => 0,
            EndReason::PathEnded => 1,
            EndReason::TimeLimit => 2,
            EndReason::Stuck => 3,
            EndReason::Stopped => 4,
        }
    }

    /// The inverse of [`EndReason::code`].
    pub fn from_code(code: i32) -> Option<EndReason> {
        Self::ALL.into_iter().find(|r| r.code() == code)
    }
}

/// One waypoint passage.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct WaypointReached {
    /// 1-based waypoint number.
    pub waypoint: usize,
    /// Sim time of the closest approach [s].
    pub time_s: f64,
    /// Closest distance of the true pose to the waypoint [m].
    pub position_error_m: f64,
    /// True heading minus the waypoint heading at the closest approach, wrapped [deg].
    pub heading_error_deg: f64,
}

/// Tracks waypoint passages and decides when the run ends.
#[derive(Debug, Clone)]
pub struct Referee {
    waypoints: Vec<Pose>,
    radius_m: f64,
    next: usize,
    closest: Option<(f64, Pose, f64)>,
    reached: Vec<WaypointReached>,
    still_since_s: Option<f64>,
}

impl Referee {
    /// A referee for `waypoints`, each reached within `radius_m`.
    pub fn new(waypoints: Vec<Pose>, radius_m: f64) -> Self {
        Self {
            waypoints,
            radius_m,
            next: 0,
            closest: None,
            reached: Vec::new(),
            still_since_s: None,
        }
    }

    /// Judges the truth at one control tick; `Some` when the run ends here.
    /// A waypoint is reached when the robot comes within the radius; the passage is its
    /// closest approach, recorded when the robot leaves the radius again.
    pub fn judge(
        &mut self,
        time_s: f64,
        truth: Pose,
        speed_mps: f64,
        path_finished: bool,
    ) -> Option<EndReason> {
        if let Some(waypoint) = self.waypoints.get(self.next).copied() {
            let distance = truth.position().distance_to(waypoint.position());
            if distance <= self.radius_m {
                if self.closest.is_none_or(|(d, _, _)| distance < d) {
                    self.closest = Some((distance, truth, time_s));
                }
            } else if let Some((d, pose, at_s)) = self.closest.take() {
                self.reached.push(WaypointReached {
                    waypoint: self.next + 1,
                    time_s: at_s,
                    position_error_m: d,
                    heading_error_deg: wrap_angle(pose.heading - waypoint.heading).to_degrees(),
                });
                self.next += 1;
            }
        }
        if self.next == self.waypoints.len() {
            return Some(EndReason::Completed);
        }
        if path_finished && self.closest.is_none() {
            return Some(EndReason::PathEnded);
        }
        if speed_mps < STUCK_SPEED_MPS && time_s > STUCK_GRACE_S {
            let since = *self.still_since_s.get_or_insert(time_s);
            if time_s - since > STUCK_AFTER_S {
                return Some(EndReason::Stuck);
            }
        } else {
            self.still_since_s = None;
        }
        None
    }

    /// Passages so far.
    pub fn reached(&self) -> &[WaypointReached] {
        &self.reached
    }

    /// Waypoints passed so far: the next one to pass has this 0-based index.
    pub fn passed(&self) -> usize {
        self.next
    }

    /// Number of waypoints in the mission.
    pub fn total(&self) -> usize {
        self.waypoints.len()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn passage_is_the_closest_approach_and_in_order() {
        let mut referee = Referee::new(
            vec![Pose::new(10.0, 0.0, 0.0), Pose::new(20.0, 0.0, 0.0)],
            1.0,
        );
        // Passing the second waypoint first does not count.
        assert_eq!(
            referee.judge(0.0, Pose::new(20.0, 0.0, 0.0), 1.0, false),
            None
        );
        assert!(referee.reached().is_empty());
        for (i, x) in [9.5, 9.9, 10.2, 10.8, 11.5].iter().enumerate() {
            assert_eq!(
                referee.judge(i as f64, Pose::new(*x, 0.1, 0.05), 1.0, false),
                None
            );
        }
        let pass = &referee.reached()[0];
        assert_eq!(pass.waypoint, 1);
        assert!(
            (pass.position_error_m - 0.1f64.hypot(0.1)).abs() < 1e-12,
            "{pass:?}"
        );
        assert_eq!(pass.time_s, 1.0);
        assert!((pass.heading_error_deg - 0.05f64.to_degrees()).abs() < 1e-9);
    }

    #[test]
    fn completes_path_end_and_stuck() {
        let mut referee = Referee::new(vec![Pose::new(1.0, 0.0, 0.0)], 0.5);
        assert_eq!(
            referee.judge(0.0, Pose::new(1.0, 0.0, 0.0), 1.0, false),
            None
        );
        assert_eq!(
            referee.judge(0.1, Pose::new(2.0, 0.0, 0.0), 1.0, false),
            Some(EndReason::Completed)
        );

        let mut referee = Referee::new(vec![Pose::new(50.0, 0.0, 0.0)], 0.5);
        assert_eq!(
            referee.judge(2.0, Pose::new(0.0, 0.0, 0.0), 1.0, true),
            Some(EndReason::PathEnded)
        );

        let mut referee = Referee::new(vec![Pose::new(50.0, 0.0, 0.0)], 0.5);
        assert_eq!(referee.judge(2.0, Pose::default(), 0.0, false), None);
        assert_eq!(referee.judge(7.0, Pose::default(), 0.0, false), None);
        assert_eq!(
            referee.judge(7.01, Pose::default(), 0.0, false),
            Some(EndReason::Stuck)
        );
    }

    #[test]
    fn end_reason_codes_round_trip() {
        for reason in [
            EndReason::Completed,
            EndReason::PathEnded,
            EndReason::TimeLimit,
            EndReason::Stuck,
        ] {
            assert_eq!(EndReason::from_code(reason.code()), Some(reason));
        }
        assert_eq!(EndReason::from_code(99), None);
    }
}
