//! The whole mission in one process: the sim, estimator, planner and controller node
//! logic (`node`) composed in lockstep. No IO, no clock: the caller measures wall time and
//! writes files.
//!
//! At each control tick the sim hands out a [`crate::node::SensorFrame`] (odometry of the
//! period just ended, a lidar scan when due, the truth), the estimator turns it into an
//! estimate (it never reads the truth), the controller turns the estimate into a command,
//! the scorer records all of it, and the sim applies the command and steps the physics to
//! the next control tick. The multi-process launcher runs the very same node logic, one
//! process each, with the bus in between.

use planner::MissionPlan;

use crate::node::{ControllerNode, EstimatorNode, PlannerNode, SimNode};
use crate::scenario::Scenario;
use crate::scoring::{MissionOutcome, Scorer};

/// Runs the scenario's mission to its end in lockstep.
pub fn run_in_process(scenario: &Scenario) -> anyhow::Result<MissionOutcome> {
    let mut planner = PlannerNode::new(scenario);
    let path = MissionPlan::plan(&scenario.mission, &scenario.planner)?.path();
    let mut sim = SimNode::new(scenario)?;
    let mut estimator = EstimatorNode::new(scenario)?;
    let mut controller = ControllerNode::new(scenario, path.clone())?;
    let mut scorer = Scorer::new(scenario, path, estimator.landmarks().to_vec())?;

    let (end_reason, final_truth) = loop {
        let frame = sim.sense();
        let estimate = estimator.update(
            frame.tick,
            frame.time_s,
            &frame.odometry,
            frame.scan.as_deref(),
        );
        let mut steering = controller.update(&estimate);
        if let Some(request) = controller.replan_request(&estimate, &steering) {
            let (path, _version) = planner.replan(&request)?;
            controller.set_path(path.clone(), &request, estimate.time_s)?;
            scorer.set_path(path, scenario)?;
            steering = controller.update(&estimate);
        }
        scorer.record(&frame, &estimate, &steering);
        if let Some(end) = sim.act(&frame, &steering) {
            break (end, frame.truth.pose);
        }
    };
    scorer.finish(scenario, &sim.report(end_reason), final_truth)
}
