//! The logic of each node, without the bus: what the sim, estimator, planner and
//! controller do at one control tick, as plain structs driven step by step.
//!
//! The in-process mission (`crate::mission`) calls them directly; the node processes
//! (the `shell` crate) call the very same steps and only move values between them and the
//! bus. The values exchanged here ([`SensorFrame`], [`Estimate`], [`Steering`],
//! [`ReplanRequest`], `planner::Path`) are exactly what the bus messages carry (all `f64`),
//! so both modes compute bit-identical runs.
//!
//! The estimator, planner and controller are traits ([`EstimatorStep`], [`PlannerStep`],
//! [`ControllerStep`]) implemented by the built-in nodes; an outside Rust node implements
//! the same trait and is served over the bus by the same loop (`shell`). The sim is not
//! replaceable: it owns time and the truth.

mod controller;
mod estimator;
mod frame;
mod planner;
mod referee;
mod sim;

pub use controller::ControllerNode;
pub use estimator::{EstimatorError, EstimatorNode, initial_estimate};
pub use frame::{Estimate, SensorFrame, Steering, TruthSample};
pub use planner::{PlannerNode, ReplanRequest};
pub use referee::{EndReason, Referee, WaypointReached};
pub use sim::{SimNode, SimReport, SimTick};

use ::estimator::{CorrectionOutcome, LandmarkObservation, Odometry};
use ::planner::Path;

/// What an estimator does at one control tick.
pub trait EstimatorStep {
    /// The tick's odometry and, on scan ticks, its scan, as they reach the estimator; the
    /// estimate of this tick (stamped with `tick` and `time_s`), or why the run cannot go on.
    fn step(
        &mut self,
        tick: u64,
        time_s: f64,
        odometry: Odometry,
        scan: Option<Vec<LandmarkObservation>>,
    ) -> anyhow::Result<Estimate>;

    /// What the last step's corrections did, for recording: each observation of its scan
    /// and the odometry-scale state they left (an estimator that does not say leaves them
    /// `None`).
    fn corrections(&self) -> Corrections<'_> {
        Corrections::default()
    }

    /// What bus faults did at this estimator's receiving ends, by schedule index.
    fn fault_effects(&self) -> Vec<(usize, faults::FaultEffects)> {
        Vec::new()
    }
}

/// What an estimator's last step did with its inputs, beside the estimate (which the bus
/// carries): for recording only.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Corrections<'a> {
    /// What became of each observation of the step's scan, in order (`None`: no scan).
    pub scan: Option<&'a [(LandmarkObservation, CorrectionOutcome)]>,
    /// The estimated odometry scale and its standard deviation after the step (`None`: the
    /// scale is not estimated).
    pub odometry_scale: Option<(f64, f64)>,
}

/// What a planner does: the mission path first, then a path for each re-plan request.
pub trait PlannerStep {
    /// The mission path (version 0).
    fn mission_path(&mut self) -> anyhow::Result<Path>;
    /// A new path from `request.from` through the waypoints from `request.next_waypoint` on.
    fn replan(&mut self, request: &ReplanRequest) -> anyhow::Result<Path>;
}

/// The controller's answer to one tick's estimate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ControllerReply {
    /// The command of this tick.
    Command(Steering),
    /// A new path is needed first: the command comes from [`ControllerStep::replanned`].
    Replan(ReplanRequest),
}

/// What a controller does at one control tick. It follows the mission path it was built
/// with until a re-plan replaces it.
pub trait ControllerStep {
    /// The estimate of tick `tick` (sim time `time_s`) arrives: the command, or a request
    /// for a new path.
    fn step(&mut self, tick: u64, time_s: f64, estimate: Estimate) -> ControllerReply;
    /// The path asked for by the last [`ControllerReply::Replan`]: follow it from now on
    /// and give that tick's command.
    fn replanned(&mut self, path: Path) -> anyhow::Result<Steering>;
    /// True while the controller holds the robot because its estimate is stale (recording).
    fn is_braking(&self) -> bool {
        false
    }

    /// What bus faults did at this controller's receiving end, by schedule index.
    fn fault_effects(&self) -> Vec<(usize, faults::FaultEffects)> {
        Vec::new()
    }
}
