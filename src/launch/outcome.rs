//! What a multi-process run gives back, however it ended: [`LaunchOutcome`], with
//! [`RunEnd`] (how it ended), the figures, each node's [`NodeSummary`] and the
//! [`Timings`] of its phases.

use std::collections::BTreeMap;

use runtime::scoring::MissionOutcome;
use serde::Serialize;
use shell::{PortCounters, RealtimeStats};

use super::supervisor::ChildExit;

/// How a multi-process run ended (`summary.json`'s `ended`).
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "how", rename_all = "snake_case")]
pub enum RunEnd {
    /// The sim said Finished: the mission ran to its end (whether it succeeded is
    /// `completed`).
    Finished,
    /// A node died, hung, left or broke the protocol after Start.
    NodeFailed {
        /// The node, as messages name it (`controller`, `external controller`, ...).
        node: String,
        /// What happened to it.
        what: String,
    },
    /// Not every node became ready: the run never started.
    StartupFailed {
        /// The node(s) at fault.
        node: String,
        /// What happened.
        what: String,
    },
    /// SIGINT or SIGTERM reached the launcher; it stopped the run in order.
    Interrupted,
}

impl RunEnd {
    /// One line for the user.
    pub fn message(&self) -> String {
        match self {
            RunEnd::Finished => "the run finished".to_owned(),
            RunEnd::NodeFailed { node, what } | RunEnd::StartupFailed { node, what } => {
                format!("node {node} {what}; the run was stopped")
            }
            RunEnd::Interrupted => {
                "interrupted: the run was stopped and its nodes ended".to_owned()
            }
        }
    }
}

/// One node's line in `summary.json`.
#[derive(Debug, Clone, Serialize)]
pub struct NodeSummary {
    /// Node name (`launcher` for the launcher's own line).
    pub name: String,
    /// Who took the role: `builtin`, `external`, or your program's command line.
    pub taken_by: String,
    /// Process id (`null` for an external node).
    pub pid: Option<u32>,
    /// How it ended (`null` for an external node and the launcher).
    pub exit: Option<ChildExit>,
    /// Its message counters (from its report; empty when it wrote none).
    pub topics: BTreeMap<String, PortCounters>,
}

/// Where a multi-process run's wall time went [s], phase by phase (`bikeloop bench`).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct Timings {
    /// Taking the run id, removing leftovers, creating the run's services, writing the
    /// scenario.
    pub prepare_s: f64,
    /// Starting the node processes.
    pub spawn_s: f64,
    /// From the last spawn to Start (the nodes' own start-up and the handshake).
    pub handshake_s: f64,
    /// From Start to the sim's Finished (or the failure).
    pub run_s: f64,
    /// From Finished to every node gone and its report read.
    pub stop_s: f64,
    /// Removing the run's shared memory.
    pub cleanup_s: f64,
    /// Merging the recording parts.
    pub merge_s: f64,
}

/// What a multi-process run gives back, however it ended.
pub struct LaunchOutcome {
    /// How it ended.
    pub ended: RunEnd,
    /// The figures, as in-process (up to the last scored tick when it was stopped;
    /// `None` when the sim left no report).
    pub outcome: Option<MissionOutcome>,
    /// Real-time figures of the sim (real-time mode only).
    pub realtime: Option<RealtimeStats>,
    /// Wall time of the sim's loop, Start to Finished, without process start-up [s].
    pub loop_wall_time_s: f64,
    /// The nodes.
    pub nodes: Vec<NodeSummary>,
    /// The run id.
    pub run_id: String,
    /// Where the wall time went.
    pub timings: Timings,
    /// The end of the failed program's log, to print with the failure.
    pub log_tail: Option<String>,
    /// A node that could not write its output (exit 4).
    pub output_failed: Option<String>,
    /// Whether `recording.rrd` was written (when recording).
    pub recording_merged: bool,
}
