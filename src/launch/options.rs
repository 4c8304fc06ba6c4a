//! [`LaunchOptions`]: how the launcher is to run a multi-process run (from `bikeloop run`'s
//! flags, the sweep, the bench).

use std::time::Duration;

use super::cpu_placement::CpuPlacement;

/// How to launch a run.
#[derive(Debug, Clone)]
pub struct LaunchOptions {
    /// The run id.
    pub run_id: String,
    /// Nodes the user starts.
    pub external: Vec<faults::Node>,
    /// How long every node has to say Ready.
    pub startup_timeout: Duration,
    /// `Some(speed)`: real-time mode at that speed.
    pub realtime_speed: Option<f64>,
    /// Record the run: each node writes its part, merged into `recording.rrd` at the end.
    pub record: bool,
    /// Also stream every node's part to a running viewer at this URL.
    pub connect: Option<String>,
    /// CPUs to pin the node processes to (`cpu_placement::EXPERIMENT`); none by default.
    pub cpu_placement: CpuPlacement,
}
