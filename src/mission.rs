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
//!
//! A [`MissionObserver`] sees every path and every tick as it happens (the recorder is
//! one); it cannot change the run.
//!
//! Bus faults act where the multi-process run receives each message (`BusLink`), in the
//! same order: odometry and scan at the estimator, the estimate at the controller, the
//! command at the sim.

use estimator::{CorrectionOutcome, LandmarkObservation};
use planner::{MissionPlan, Path};

use crate::fault::{BusLink, fault_seed};
use crate::node::{
    ControllerNode, Estimate, EstimatorNode, PlannerNode, SensorFrame, SimNode, Steering,
};
use crate::scenario::Scenario;
use crate::scoring::{MissionOutcome, Scorer, TickScore};
use faults::BusTopic;

/// Everything the nodes said at one control tick.
#[derive(Debug, Clone, Copy)]
pub struct TickView<'a> {
    /// The sim's frame (truth included).
    pub frame: &'a SensorFrame,
    /// The estimator's output.
    pub estimate: &'a Estimate,
    /// What the estimator did with each observation of this tick's scan (`None`: no scan).
    pub corrections: Option<&'a [(LandmarkObservation, CorrectionOutcome)]>,
    /// The command the controller gave.
    pub commanded: &'a Steering,
    /// The command the sim applied (differs from `commanded` only under bus faults).
    pub steering: &'a Steering,
    /// What the scorer made of it.
    pub score: &'a TickScore,
    /// The controller brakes because its newest estimate is too old
    /// (`controller.stale_estimate_s`).
    pub braking: bool,
}

/// Watches a mission run in process. Errors end the run.
pub trait MissionObserver {
    /// A path the controller follows from now on: version 0 before the first tick, then
    /// each re-plan at the tick that asked for it.
    fn path(&mut self, path: &Path, version: u64, tick: u64, time_s: f64) -> anyhow::Result<()>;
    /// One control tick, after the controller answered and the scorer recorded it.
    fn tick(&mut self, view: &TickView<'_>) -> anyhow::Result<()>;
    /// The run is over.
    fn finish(&mut self, outcome: &MissionOutcome) -> anyhow::Result<()>;
}

/// Observes nothing.
pub struct NoObserver;

impl MissionObserver for NoObserver {
    fn path(&mut self, _: &Path, _: u64, _: u64, _: f64) -> anyhow::Result<()> {
        Ok(())
    }
    fn tick(&mut self, _: &TickView<'_>) -> anyhow::Result<()> {
        Ok(())
    }
    fn finish(&mut self, _: &MissionOutcome) -> anyhow::Result<()> {
        Ok(())
    }
}

/// Runs the scenario's mission to its end in lockstep.
pub fn run_in_process(scenario: &Scenario) -> anyhow::Result<MissionOutcome> {
    run_in_process_observed(scenario, &mut NoObserver)
}

/// Runs the scenario's mission to its end in lockstep, showing `observer` every step.
pub fn run_in_process_observed(
    scenario: &Scenario,
    observer: &mut dyn MissionObserver,
) -> anyhow::Result<MissionOutcome> {
    let mut planner = PlannerNode::new(scenario);
    let path = MissionPlan::plan(&scenario.mission, &scenario.planner)?.path();
    observer.path(&path, 0, 0, 0.0)?;
    let mut sim = SimNode::new(scenario)?;
    let mut estimator = EstimatorNode::new(scenario)?;
    let mut controller = ControllerNode::new(scenario, path.clone())?;
    let mut scorer = Scorer::new(scenario, path, estimator.landmarks().to_vec())?;
    let mut links = Links::new(scenario);
    let mut latest_estimate: Option<Estimate> = None;
    let mut applied: Option<Steering> = None;

    let (end_reason, final_truth) = loop {
        let frame = sim.sense();
        let (tick, time_s) = (frame.tick, frame.time_s);
        let odometry = links.odometry.pass(tick, time_s, frame.odometry);
        let scan = frame
            .scan
            .clone()
            .and_then(|scan| links.scan.pass(tick, time_s, scan));
        let estimate = estimator.update(tick, time_s, odometry.as_ref(), scan.as_deref());
        if let Some(delivered) = links.estimate.pass(tick, time_s, estimate) {
            latest_estimate = Some(delivered);
        }
        let mut steering = controller.command(tick, time_s, latest_estimate.as_ref());
        if let Some(latest) = latest_estimate.filter(|_| !controller.is_braking())
            && let Some(request) = controller.replan_request(&latest, &steering)
        {
            let (path, version) = planner.replan(&request)?;
            // Stamped with the estimate it starts from, as the planner node stamps it.
            observer.path(&path, version, latest.tick, latest.time_s)?;
            controller.set_path(path.clone(), &request, latest.time_s)?;
            scorer.set_path(path, scenario)?;
            steering = controller.command(tick, time_s, Some(&latest));
        }
        // The sim acts on what reaches it: a lost command leaves the last one in force.
        let commanded = steering;
        let steering = match links.command.pass(tick, time_s, steering) {
            Some(delivered) => delivered,
            None => held_command(applied.as_ref(), tick),
        };
        applied = Some(steering);
        let score = scorer.record(&frame, &estimate, &steering);
        observer.tick(&TickView {
            frame: &frame,
            estimate: &estimate,
            corrections: estimator.corrections(),
            commanded: &commanded,
            steering: &steering,
            score: &score,
            braking: controller.is_braking(),
        })?;
        if let Some(end) = sim.act(&frame, &steering) {
            break (end, frame.truth.pose);
        }
    };
    let mut outcome = scorer.finish(scenario, &sim.report(end_reason), final_truth)?;
    links.add_effects(&mut outcome);
    observer.finish(&outcome)?;
    Ok(outcome)
}

/// The command in force when this tick's did not arrive: the last one, or standing still.
pub fn held_command(last: Option<&Steering>, tick: u64) -> Steering {
    match last {
        Some(last) => Steering { tick, ..*last },
        None => Steering {
            tick,
            v_mps: 0.0,
            omega_radps: 0.0,
            target: geometry::Point::new(0.0, 0.0),
            cross_track_m: 0.0,
            progress_m: 0.0,
            segment_idx: 0,
            finished: false,
        },
    }
}

/// The receiving ends of the four lockstep topics.
struct Links {
    odometry: BusLink<estimator::Odometry>,
    scan: BusLink<Vec<LandmarkObservation>>,
    estimate: BusLink<Estimate>,
    command: BusLink<Steering>,
}

impl Links {
    fn new(scenario: &Scenario) -> Self {
        let (s, seed) = (&scenario.faults, fault_seed(scenario));
        let k = crate::fault::ticks_per_control(scenario);
        Self {
            odometry: BusLink::new(s, seed, BusTopic::Odometry, k),
            scan: BusLink::new(s, seed, BusTopic::Lidar, k),
            estimate: BusLink::new(s, seed, BusTopic::Estimate, k),
            command: BusLink::new(s, seed, BusTopic::Command, k),
        }
    }

    /// Adds what the bus faults did at each receiver (a link counts only on its topic).
    fn add_effects(&self, outcome: &mut MissionOutcome) {
        for effects in [
            self.odometry.effects(),
            self.scan.effects(),
            self.estimate.effects(),
            self.command.effects(),
        ] {
            crate::fault::add_effects(&mut outcome.faults, &effects);
        }
    }
}
