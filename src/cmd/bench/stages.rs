//! What one in-process control tick costs, stage by stage, next to the physics floor.
//!
//! One run of the mission is captured (every frame, estimate, command and path); then each
//! stage runs again alone over exactly those inputs, timed as a whole: the physics floor
//! (4 `SimWorld::step` a tick under a fixed command, no sensors), the physics under the
//! run's own commands, the sensors (odometry and lidar scans), the estimator, the
//! controller with its re-plans, and the scoring. What the sum misses of the whole tick is
//! the mission's glue (the bus-fault links, handing values over).

use std::time::Instant;

use planner::Path;
use runtime::node::{
    ControllerNode, ControllerReply, ControllerStep, Estimate, EstimatorNode, EstimatorStep,
    PlannerNode, PlannerStep, SensorFrame, Steering,
};
use runtime::observer::Observer;
use runtime::scenario::Scenario;
use runtime::scoring::{Scorer, TickScore};
use sim::{DriveCommand, SimWorld};

/// Seconds each stage took over the whole run.
#[derive(Debug, Clone, Copy, Default)]
pub struct Stages {
    /// The sim's physics steps under a fixed command, sensors off.
    pub physics_floor_s: f64,
    /// The physics steps under the run's commands.
    pub physics_s: f64,
    /// Odometry reads and lidar scans.
    pub sensors_s: f64,
    /// The EKF node.
    pub estimator_s: f64,
    /// The path follower node and its re-plans.
    pub controller_s: f64,
    /// The scorer.
    pub scoring_s: f64,
}

impl Stages {
    /// The stages of the in-process tick, as (name, seconds).
    pub fn of_the_tick(&self) -> [(&'static str, f64); 5] {
        [
            ("physics", self.physics_s),
            ("sensors (lidar, odometry)", self.sensors_s),
            ("estimator", self.estimator_s),
            ("controller", self.controller_s),
            ("scoring", self.scoring_s),
        ]
    }
}

/// Every input the stages need, from one in-process run.
#[derive(Default)]
struct Capture {
    frames: Vec<SensorFrame>,
    applied: Vec<Steering>,
    /// Each re-planned path with the tick that asked for it.
    paths: Vec<(u64, Path)>,
}

impl Observer for Capture {
    fn path(&mut self, path: &Path, version: u64, _tick: u64, _time_s: f64) -> anyhow::Result<()> {
        if version > 0 {
            let tick = self.frames.len() as u64;
            self.paths.push((tick, path.clone()));
        }
        Ok(())
    }

    fn sim_tick(
        &mut self,
        frame: &SensorFrame,
        _estimate: &Estimate,
        applied: &Steering,
        _score: &TickScore,
    ) -> anyhow::Result<()> {
        self.frames.push(frame.clone());
        self.applied.push(*applied);
        Ok(())
    }
}

/// Times every stage over one run of `scenario`.
pub fn measure(scenario: &Scenario) -> anyhow::Result<Stages> {
    let mut capture = Capture::default();
    runtime::mission::run_in_process_observed(scenario, &mut capture)?;
    let ticks = capture.frames.len();
    let steps_per_tick = scenario.sim.steps_per_control();
    let start = scenario.mission.start.to_pose();
    let mut stages = Stages::default();

    let mut world = SimWorld::new(&scenario.sim, start, scenario.seed)?;
    world.set_command(DriveCommand {
        v_mps: scenario.mission.speed,
        omega_radps: 0.0,
    });
    let started = Instant::now();
    for _ in 0..ticks as u64 * steps_per_tick {
        world.step()?;
    }
    stages.physics_floor_s = started.elapsed().as_secs_f64();

    let mut world = SimWorld::new(&scenario.sim, start, scenario.seed)?;
    for applied in &capture.applied {
        let started = Instant::now();
        let _ = world.read_odometry();
        if world.is_scan_tick() {
            let _ = world.scan_lidar();
        }
        let sensed = Instant::now();
        world.set_command(DriveCommand {
            v_mps: applied.v_mps,
            omega_radps: applied.omega_radps,
        });
        for _ in 0..steps_per_tick {
            world.step()?;
        }
        stages.sensors_s += (sensed - started).as_secs_f64();
        stages.physics_s += sensed.elapsed().as_secs_f64();
    }

    let mut estimator = EstimatorNode::new(scenario)?;
    let mut estimates = Vec::with_capacity(ticks);
    let started = Instant::now();
    for frame in &capture.frames {
        estimates.push(estimator.step(
            frame.tick,
            frame.time_s,
            frame.odometry,
            frame.scan.clone(),
        )?);
    }
    stages.estimator_s = started.elapsed().as_secs_f64();

    let mut planner = PlannerNode::new(scenario)?;
    let mission_path = planner.mission_path()?;
    let mut controller = ControllerNode::new(scenario, mission_path.clone())?;
    let started = Instant::now();
    for (frame, estimate) in capture.frames.iter().zip(&estimates) {
        if let ControllerReply::Replan(request) =
            controller.step(frame.tick, frame.time_s, *estimate)
        {
            let path = planner.replan(&request)?;
            controller.replanned(path)?;
        }
    }
    stages.controller_s = started.elapsed().as_secs_f64();

    let mut scorer = Scorer::new(scenario, mission_path)?;
    let mut replans = capture.paths.iter().peekable();
    let started = Instant::now();
    for (k, ((frame, estimate), applied)) in capture
        .frames
        .iter()
        .zip(&estimates)
        .zip(&capture.applied)
        .enumerate()
    {
        while let Some((_, path)) = replans.next_if(|(tick, _)| *tick as usize == k) {
            scorer.set_path(path.clone())?;
        }
        let _ = scorer.record(frame, estimate, applied);
    }
    stages.scoring_s = started.elapsed().as_secs_f64();
    Ok(stages)
}
