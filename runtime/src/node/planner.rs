//! The planner node's logic: the mission path, and re-plans from a pose through the
//! waypoints not reached yet.

use geometry::Pose;
use planner::{MissionPlan, Path};

use super::PlannerStep;
use crate::scenario::Scenario;

/// A re-plan the controller asks for: plan from `from` through the mission waypoints from
/// `next_waypoint` on. Stamped with the estimate it starts from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReplanRequest {
    /// Sim tick of the estimate the re-plan starts from.
    pub tick: u64,
    /// Sim time of that estimate [s].
    pub time_s: f64,
    /// Plan from here (that estimate's pose).
    pub from: Pose,
    /// Index (0-based) of the first mission waypoint still to reach.
    pub next_waypoint: usize,
}

/// The planner node.
pub struct PlannerNode {
    mission_path: Path,
    waypoints: Vec<Pose>,
    turn_radius_m: f64,
}

impl PlannerNode {
    /// The planner of `scenario`; plans the mission path.
    pub fn new(scenario: &Scenario) -> anyhow::Result<Self> {
        Ok(Self {
            mission_path: scenario.mission_path()?,
            waypoints: scenario.mission.waypoint_poses(),
            turn_radius_m: scenario.planner.turn_radius,
        })
    }
}

impl PlannerStep for PlannerNode {
    fn mission_path(&mut self) -> anyhow::Result<Path> {
        Ok(self.mission_path.clone())
    }

    fn replan(&mut self, request: &ReplanRequest) -> anyhow::Result<Path> {
        let rest = self.waypoints.get(request.next_waypoint..).unwrap_or(&[]);
        if rest.is_empty() {
            anyhow::bail!("re-plan requested with no waypoint left");
        }
        let poses: Vec<Pose> = std::iter::once(request.from)
            .chain(rest.iter().copied())
            .collect();
        Ok(MissionPlan::through(&poses, self.turn_radius_m)?.path())
    }
}
