//! The whole mission in one process: the sim, estimator, planner and controller steps
//! (`crate::node`) composed in lockstep. No IO, no clock: the caller measures wall time and
//! writes files.
//!
//! At each control tick the sim hands out a [`SensorFrame`] (odometry of the period just
//! ended, a lidar scan when due, the truth); the estimator turns its sensors into an
//! estimate (it never reads the truth); the controller turns the estimate into a command,
//! or first asks the planner for a new path; the sim scores the tick, applies the command
//! and steps the physics to the next control tick. The multi-process run moves the same
//! values between the same steps over the bus, in the same order, so it computes the same
//! run. Bus faults act inside the steps, where each message is received.

use crate::node::{
    ControllerNode, ControllerReply, ControllerStep, EstimatorNode, EstimatorStep, PlannerNode,
    PlannerStep, SensorFrame, SimNode,
};
use crate::observer::Observer;
use crate::scenario::Scenario;
use crate::scoring::MissionOutcome;

/// Runs the scenario's mission to its end in lockstep with the built-in nodes.
pub fn run_in_process(scenario: &Scenario) -> anyhow::Result<MissionOutcome> {
    run_in_process_observed(scenario, &mut ())
}

/// Runs the scenario's mission with the built-in nodes, showing `observer` every step.
pub fn run_in_process_observed(
    scenario: &Scenario,
    observer: &mut dyn Observer,
) -> anyhow::Result<MissionOutcome> {
    run_in_process_until(scenario, observer, &|| false)
}

/// Like [`run_in_process_observed`], but `stop` is asked before each control tick: once it
/// says so, the run ends there with [`crate::node::EndReason::Stopped`], scored up to the
/// last tick (the caller's Ctrl-C; the core reads no signal itself).
pub fn run_in_process_until(
    scenario: &Scenario,
    observer: &mut dyn Observer,
    stop: &dyn Fn() -> bool,
) -> anyhow::Result<MissionOutcome> {
    let mut planner = PlannerNode::new(scenario)?;
    let mut estimator = EstimatorNode::new(scenario)?;
    let mut controller = ControllerNode::new(scenario, planner.mission_path()?)?;
    run_with_until(
        scenario,
        &mut estimator,
        &mut planner,
        &mut controller,
        observer,
        stop,
    )
}

/// Runs the scenario's mission in lockstep with these estimator, planner and controller
/// steps (yours or the built-in ones), showing `observer` every step.
pub fn run_with(
    scenario: &Scenario,
    estimator: &mut dyn EstimatorStep,
    planner: &mut dyn PlannerStep,
    controller: &mut dyn ControllerStep,
    observer: &mut dyn Observer,
) -> anyhow::Result<MissionOutcome> {
    run_with_until(scenario, estimator, planner, controller, observer, &|| {
        false
    })
}

/// [`run_with`], ending early (`Stopped`) once `stop` says so (see
/// [`run_in_process_until`]).
pub fn run_with_until(
    scenario: &Scenario,
    estimator: &mut dyn EstimatorStep,
    planner: &mut dyn PlannerStep,
    controller: &mut dyn ControllerStep,
    observer: &mut dyn Observer,
    stop: &dyn Fn() -> bool,
) -> anyhow::Result<MissionOutcome> {
    let mission_path = planner.mission_path()?;
    observer.path(&mission_path, 0, 0, 0.0)?;
    let mut sim = SimNode::new(scenario, mission_path)?;
    let mut path_version = 0;
    let end = loop {
        if stop() {
            break crate::node::EndReason::Stopped;
        }
        let frame: SensorFrame = sim.sense();
        let (tick, time_s) = (frame.tick, frame.time_s);
        let estimate = estimator.step(tick, time_s, frame.odometry, frame.scan.clone())?;
        observer.estimate(&estimate, estimator.corrections())?;
        let commanded = match controller.step(tick, time_s, estimate) {
            ControllerReply::Command(steering) => steering,
            ControllerReply::Replan(request) => {
                let path = planner.replan(&request)?;
                path_version += 1;
                observer.path(&path, path_version, request.tick, request.time_s)?;
                sim.set_path(path.clone())?;
                controller.replanned(path)?
            }
        };
        observer.command(tick, time_s, &commanded, controller.is_braking())?;
        let done = sim.step(&frame, commanded, &estimate)?;
        if let Some(score) = &done.score {
            observer.sim_tick(&frame, &estimate, &done.steering, score)?;
        }
        if let Some(end) = done.end {
            break end;
        }
    };
    let mut outcome = sim.finish(end)?;
    for effects in [estimator.fault_effects(), controller.fault_effects()] {
        crate::fault::add_effects(&mut outcome.faults, &effects);
    }
    observer.finish(&outcome)?;
    Ok(outcome)
}
