//! [`preflight`]: every check a run makes before it starts, in one place.
//!
//! `bikeloop check`, `run` (both modes: the launcher calls it before it spawns a single
//! node), `sweep` (every setting) and `plan` call this one function, so that a scenario
//! `check` passes is one `run` starts, and a scenario `run` refuses is refused before
//! anything runs. It checks the scenario's sections and the cross-section rules
//! ([`Scenario::validate`]), the fault schedule for the run mode, and then builds every
//! node of the run once, exactly as a run does, and drops it: whatever a node would
//! refuse at start (a per-landmark noise list of the wrong length, a mission that cannot
//! be planned, a friction patch outside the world) is refused here.

use crate::node::{ControllerNode, EstimatorNode, PlannerNode, PlannerStep, SimNode};
use crate::scenario::Scenario;

/// How the run is to be composed: process faults (kill, hang) need node processes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RunMode {
    /// Every node in one process (`bikeloop run --in-process`, the sweep).
    InProcess,
    /// One process per node over the bus (`bikeloop run`).
    MultiProcess,
}

/// Refuses `scenario` for a run in `mode` with the message a user needs to fix it, or
/// says what the accepted mission looks like.
pub fn preflight(scenario: &Scenario, mode: RunMode) -> anyhow::Result<Preflight> {
    scenario.validate().map_err(anyhow::Error::msg)?;
    scenario
        .validate_faults(mode == RunMode::MultiProcess)
        .map_err(|message| {
            let hint = if mode == RunMode::InProcess && message.contains("multi-process") {
                " (drop --in-process)"
            } else {
                ""
            };
            anyhow::anyhow!("faults: {message}{hint}")
        })?;
    if mode == RunMode::InProcess
        && let Some(role) = crate::outside_nodes::REPLACEABLE
            .into_iter()
            .find(|role| scenario.nodes.get(*role).is_some())
    {
        anyhow::bail!(
            "[nodes.{0}]: a program of your own runs in its own process, so this needs a \
             multi-process run: drop --in-process (or give --node {0}=builtin)",
            role.name()
        );
    }
    let mut planner = PlannerNode::new(scenario)?;
    let path = planner.mission_path()?;
    EstimatorNode::new(scenario)?;
    ControllerNode::new(scenario, path.clone())?;
    SimNode::new(scenario, path.clone())?;
    Ok(Preflight {
        length_m: path.length_m(),
        segments: path.segments.len(),
    })
}

/// What [`preflight`] learnt about a scenario it accepted.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Preflight {
    /// Length of the planned mission path [m].
    pub length_m: f64,
    /// Its segments (lines and arcs).
    pub segments: usize,
}
