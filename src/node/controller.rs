//! The controller node's logic: the path follower fed with [`Estimate`]s, giving a
//! [`Steering`] per control tick.

use controller::PathFollower;
use planner::Path;

use super::frame::{Estimate, Steering};
use crate::scenario::Scenario;

/// The controller node: a path follower at the mission speed.
pub struct ControllerNode {
    follower: PathFollower,
    speed_mps: f64,
}

impl ControllerNode {
    /// A follower of `path` with the scenario's law.
    pub fn new(scenario: &Scenario, path: Path) -> anyhow::Result<Self> {
        Ok(Self {
            follower: PathFollower::new(path, &scenario.controller)?,
            speed_mps: scenario.mission.speed,
        })
    }

    /// The command for one estimate.
    pub fn update(&mut self, estimate: &Estimate) -> Steering {
        let guidance = self.follower.update(estimate.pose, self.speed_mps);
        Steering {
            tick: estimate.tick,
            v_mps: guidance.command.v_mps,
            omega_radps: guidance.command.omega_radps,
            target: guidance.target,
            cross_track_m: guidance.cross_track_m,
            progress_m: guidance.progress_m,
            segment_idx: u32::try_from(guidance.segment_idx).unwrap_or(u32::MAX),
            finished: guidance.finished,
        }
    }
}
