//! [`NodeReport`]: what a node process tells the launcher when it ends, as a JSON file
//! (`bikeloop node ... --report FILE`). Its layout is part of the node protocol
//! (`docs/protocol.md`); an outside node may write one too, or none.

use std::collections::BTreeMap;
use std::path::Path;

use anyhow::Context;
use bus::{Publisher, Subscriber, TopicCounters};
use serde::{Deserialize, Serialize};

/// Message counters of one port, as JSON.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct PortCounters {
    /// Messages sent (publisher).
    pub sent: u64,
    /// Valid messages received (subscriber).
    pub received: u64,
    /// Messages lost on the way (gaps in `seq`, per publisher).
    pub dropped: u64,
    /// Messages that failed validation and were not used.
    pub rejected: u64,
}

impl From<TopicCounters> for PortCounters {
    fn from(c: TopicCounters) -> Self {
        Self {
            sent: c.sent,
            received: c.received,
            dropped: c.dropped,
            rejected: c.rejected,
        }
    }
}

/// A node's final report. Every field may be missing in a file an outside node wrote.
#[derive(Debug, Default, Serialize, Deserialize)]
pub struct NodeReport {
    /// Per-port counters as this node saw them: `"<topic> (in)"` or `"<topic> (out)"`.
    #[serde(default)]
    pub topics: BTreeMap<String, PortCounters>,
    /// The sim's verdict: end reason code, ticks, sim time, trajectory hash (sim only).
    #[serde(default)]
    pub sim: Option<SimVerdict>,
    /// The run's figures, scored by the sim node (which alone sees the truth) in lockstep.
    #[serde(default)]
    pub outcome: Option<runtime::scoring::MissionOutcome>,
    /// What the bus faults did at this node's receiving ends, by schedule index.
    #[serde(default)]
    pub fault_effects: Vec<(usize, faults::FaultEffects)>,
    /// The sim's NEES at each control tick (`null` where undefined): the outcome does not
    /// carry it in JSON, and a sweep's Monte-Carlo NEES test needs it (sim only).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub nees_series: Vec<Option<f64>>,
}

impl NodeReport {
    /// The sim's report of `outcome`: with its NEES series.
    pub fn with_outcome(mut self, outcome: runtime::scoring::MissionOutcome) -> Self {
        self.nees_series = outcome
            .nees_series
            .iter()
            .map(|nees| nees.is_finite().then_some(*nees))
            .collect();
        self.outcome = Some(outcome);
        self
    }

    /// The outcome with its NEES series back in place (NaN where undefined).
    pub fn full_outcome(&self) -> Option<runtime::scoring::MissionOutcome> {
        let mut outcome = self.outcome.clone()?;
        outcome.nees_series = self
            .nees_series
            .iter()
            .map(|nees| nees.unwrap_or(f64::NAN))
            .collect();
        Some(outcome)
    }
}

impl NodeReport {
    /// Counts the port `subscriber` as `"<topic> (in)"`.
    pub fn with_input<T: bus::Message>(mut self, subscriber: &Subscriber<T>) -> Self {
        self.topics.insert(
            format!("{} (in)", subscriber.topic().service_name()),
            subscriber.counters().into(),
        );
        self
    }

    /// Counts the node's `run_control` port (its control thread's) as `"run_control (in)"`.
    pub fn with_control(mut self, session: &crate::Session) -> Self {
        self.topics.insert(
            format!("{} (in)", bus::Topic::RunControl.service_name()),
            session.control_counters().into(),
        );
        self
    }

    /// Counts the port `publisher` as `"<topic> (out)"`.
    pub fn with_output<T: bus::Message>(mut self, publisher: &Publisher<T>) -> Self {
        self.topics.insert(
            format!("{} (out)", publisher.topic().service_name()),
            publisher.counters().into(),
        );
        self
    }

    /// Writes the report as JSON to `path`, whole or not at all: into a temporary file
    /// beside it, then renamed (a launcher never reads half a report).
    pub fn write(&self, path: &Path) -> anyhow::Result<()> {
        let json = serde_json::to_string_pretty(self)?;
        let mut temporary = path.as_os_str().to_owned();
        temporary.push(".tmp");
        let temporary = std::path::PathBuf::from(temporary);
        std::fs::write(&temporary, json)
            .and_then(|()| std::fs::rename(&temporary, path))
            .inspect_err(|_| {
                let _ = std::fs::remove_file(&temporary);
            })
            .with_context(|| format!("writing {}", path.display()))
    }

    /// Reads a report; `None` when the file is missing or not a report.
    pub fn read(path: &Path) -> Option<Self> {
        let text = std::fs::read_to_string(path).ok()?;
        serde_json::from_str(&text).ok()
    }
}

/// Real-time figures of the sim node.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RealtimeStats {
    /// Sim seconds per wall-clock second.
    pub speed: f64,
    /// Commands that answered a published tick.
    pub commands: u64,
    /// Median time from publishing a tick's sensors to receiving its command [ms].
    pub latency_p50_ms: f64,
    /// 99th percentile of that latency [ms].
    pub latency_p99_ms: f64,
    /// Control ticks whose command had not arrived by the next control tick.
    pub deadline_misses: u64,
    /// Control ticks the sim reached late on the wall clock (the machine could not keep up).
    pub late_ticks: u64,
}

/// What the sim node knows at the end.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SimVerdict {
    /// Wall time of the sim loop from Start to Finished [s] (measurement only: nothing
    /// decides on it).
    pub loop_wall_time_s: f64,
    /// Real-time figures (`None` in lockstep).
    pub realtime: Option<RealtimeStats>,
    /// `EndReason::code`.
    pub end_reason: i32,
    /// Physics steps run.
    pub ticks: u64,
    /// Sim time at the end [s].
    pub sim_time_s: f64,
    /// Trajectory hash.
    pub trajectory_hash: u64,
}
