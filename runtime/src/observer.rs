//! [`Observer`]: what a run shows to whoever watches it (the recorder), node by node, as it
//! happens. An observer cannot change the run; its errors end it.
//!
//! In process one observer sees every node; in a multi-process run each node process
//! shows its own part to its own observer (the planner its paths, the controller its
//! commands and re-plans, the estimator its estimates, the sim its ticks and the outcome).

use planner::Path;

use crate::node::{Corrections, Estimate, SensorFrame, Steering};
use crate::scoring::{MissionOutcome, TickScore};

/// Watches a run. Every method does nothing by default.
pub trait Observer {
    /// A path to follow from now on: version 0 before the first tick, then each re-plan,
    /// stamped with the estimate it starts from.
    fn path(
        &mut self,
        _path: &Path,
        _version: u64,
        _tick: u64,
        _time_s: f64,
    ) -> anyhow::Result<()> {
        Ok(())
    }

    /// The estimator's output at one tick, with what its corrections did (each observation
    /// of the scan, the odometry-scale state).
    fn estimate(
        &mut self,
        _estimate: &Estimate,
        _corrections: Corrections<'_>,
    ) -> anyhow::Result<()> {
        Ok(())
    }

    /// The controller's command at one tick, and whether it brakes for a stale estimate.
    fn command(
        &mut self,
        _tick: u64,
        _time_s: f64,
        _commanded: &Steering,
        _braking: bool,
    ) -> anyhow::Result<()> {
        Ok(())
    }

    /// The sim's view of one scored tick: the frame, the estimate it scored, the command it
    /// applied and the score.
    fn sim_tick(
        &mut self,
        _frame: &SensorFrame,
        _estimate: &Estimate,
        _applied: &Steering,
        _score: &TickScore,
    ) -> anyhow::Result<()> {
        Ok(())
    }

    /// The run is over.
    fn finish(&mut self, _outcome: &MissionOutcome) -> anyhow::Result<()> {
        Ok(())
    }

    /// Write out whatever is buffered now (a process fault is about to kill or stall the
    /// node).
    fn flush_now(&mut self) -> anyhow::Result<()> {
        Ok(())
    }
}

/// Observes nothing.
impl Observer for () {}
