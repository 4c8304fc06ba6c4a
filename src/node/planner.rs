//! The planner node's logic: the mission path, and re-plans from an estimate through the
//! waypoints not reached yet.

use geometry::Pose;
use planner::{MissionPlan, Path};

use crate::scenario::Scenario;

/// A re-plan the controller asks for.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReplanRequest {
    /// Plan from here (the current estimate).
    pub from: Pose,
    /// Index (0-based) of the first mission waypoint still to reach.
    pub next_waypoint: usize,
}

/// The planner node.
pub struct PlannerNode {
    waypoints: Vec<Pose>,
    turn_radius_m: f64,
    version: u64,
}

impl PlannerNode {
    /// The planner of `scenario`.
    pub fn new(scenario: &Scenario) -> Self {
        Self {
            waypoints: scenario
                .mission
                .waypoints
                .iter()
                .map(|w| w.to_pose())
                .collect(),
            turn_radius_m: scenario.planner.turn_radius,
            version: 0,
        }
    }

    /// The mission path (version 0).
    pub fn mission_path(&self, scenario: &Scenario) -> anyhow::Result<Path> {
        Ok(MissionPlan::plan(&scenario.mission, &scenario.planner)?.path())
    }

    /// A new path from `request.from` through the remaining waypoints; bumps the version.
    pub fn replan(&mut self, request: &ReplanRequest) -> anyhow::Result<(Path, u64)> {
        let rest = self.waypoints.get(request.next_waypoint..).unwrap_or(&[]);
        if rest.is_empty() {
            anyhow::bail!("re-plan requested with no waypoint left");
        }
        let poses: Vec<Pose> = std::iter::once(request.from)
            .chain(rest.iter().copied())
            .collect();
        let path = MissionPlan::through(&poses, self.turn_radius_m)?.path();
        self.version += 1;
        Ok((path, self.version))
    }
}
