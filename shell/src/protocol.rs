//! The node protocol's numbers, in one place: its version, every timeout and period, and
//! what a Stop says. `docs/protocol.md` explains them; the launcher, the node processes,
//! the Python package (`python/bikeloop`, which reads them from `bikeloop bus schema`) and
//! the tests all take them from here.

use std::time::Duration;

/// The node protocol's version, sent in every Ready (`RunControl.code`). Bump it whenever
/// the handshake, the lockstep contract or the meaning of a field changes; the launcher
/// refuses a node that speaks another version.
pub const PROTOCOL_VERSION: u32 = 2;

/// How long the launcher waits, from spawning, for every node's Ready (the default of
/// `bikeloop run --startup-timeout`). Generous: a Python node's imports can take seconds.
pub const STARTUP_TIMEOUT: Duration = Duration::from_secs(60);
/// The longest `--startup-timeout` the launcher takes: a day.
pub const MAX_STARTUP_TIMEOUT: Duration = Duration::from_secs(86_400);
/// The real-time pacing speeds (sim seconds per wall-clock second) that `bikeloop run
/// --realtime --speed` and the sim node's `--realtime-speed` take.
pub const REALTIME_SPEEDS: std::ops::RangeInclusive<f64> = 0.001..=1000.0;
/// How often a node repeats Ready until Start.
pub const READY_PERIOD: Duration = Duration::from_millis(100);
/// How often every participant (launcher included) sends a Heartbeat after Start.
pub const HEARTBEAT_PERIOD: Duration = Duration::from_millis(200);
/// A participant that sent nothing on `run_control` for this long counts as hung: the
/// launcher stops the run (exit 3); a node whose launcher fell silent exits.
pub const HUNG_AFTER: Duration = Duration::from_secs(3);
/// How long a lockstep node waits for its next input before it gives up naming the node
/// that did not answer.
pub const LOCKSTEP_TIMEOUT: Duration = Duration::from_secs(30);
/// How long the nodes get to exit after a failure's Stop before the launcher kills them.
pub const STOP_GRACE: Duration = Duration::from_secs(1);
/// How long the nodes get to exit after the normal end's Stop (the sim writes its log).
pub const FINISH_GRACE: Duration = Duration::from_secs(10);
/// How long the sim stays after Finished for the launcher's Stop before it exits anyway.
pub const FINISHED_LINGER: Duration = Duration::from_secs(5);
/// How long one blocking wait of a node's loop lasts before it looks at Stop again.
pub const WAIT_SLICE: Duration = Duration::from_millis(10);

/// The environment the launcher gives every node process it starts (its own nodes and
/// your programs, `[nodes.ROLE]` / `--node`): name and meaning. `bikeloop.Node.from_env()`
/// and `bikeloop node` read it; an `--external` node gets the same values printed.
pub const ENVIRONMENT: [(&str, &str); 8] = [
    (
        "BIKELOOP_RUN_ID",
        "the run id: join the run's bus under the prefix bikeloop_<run id>_",
    ),
    (
        "BIKELOOP_ROLE",
        "the role to take: sim, estimator, planner or controller",
    ),
    (
        "BIKELOOP_SCENARIO",
        "the run's scenario file (TOML), as the launcher wrote it into the run folder",
    ),
    (
        "BIKELOOP_REPORT",
        "where to write the node's report (JSON) after Stop, before exiting",
    ),
    ("BIKELOOP_RUN_DIR", "the run's output folder"),
    (
        "BIKELOOP_RECORD",
        "where to write the node's part of the run's Rerun recording (.rrd, recording id = \
         run id); unset: the run is not recorded",
    ),
    (
        "BIKELOOP_CONNECT",
        "a live Rerun viewer to stream the part to as well (best effort); unset: none",
    ),
    (
        "BIKELOOP_PROTOCOL_VERSION",
        "the protocol version the launcher speaks (say it in Ready)",
    ),
];

/// Where the launcher of run `<run_id>` holds its lock (`bus::RunLock`): a node can tell
/// from it whether its run is live.
pub const RUN_LOCK: &str = "/dev/shm/bikeloop-<uid>/runs/<run_id>.lock";

/// iceoryx2's `global.root_path` for every run (`bus::runs_root`): every participant sets
/// it, with the run's prefix, on iceoryx2's built-in default configuration.
pub const ICEORYX2_ROOT: &str = "/dev/shm/bikeloop-<uid>/";

/// The environment variable named `name` in [`ENVIRONMENT`] (a typo is a test failure,
/// not a silent miss).
pub fn env_name(name: &'static str) -> &'static str {
    debug_assert!(ENVIRONMENT.iter().any(|(n, _)| *n == name), "{name}");
    name
}

bus::code_enum! {
    /// Why the launcher says Stop (`RunControl.code` of a Stop; `value` is the code of the node
    /// it is about, or 0).
    pub enum StopReason: i32 {
        /// The sim said Finished: the run is over (whether the mission succeeded is in the
        /// summary, not here).
        Finished = 0 "finished",
        /// A node exited, died, stopped answering or broke the protocol (`value` names it).
        NodeFailed = 1 "node_failed",
        /// The launcher was interrupted (SIGINT or SIGTERM).
        Interrupted = 2 "interrupted",
        /// Not every node became ready in time (`value` names the first missing one).
        StartupFailed = 3 "startup_failed",
    }
}

/// The wire id of a node role.
pub fn node_id(role: faults::Node) -> bus::NodeId {
    match role {
        faults::Node::Sim => bus::NodeId::Sim,
        faults::Node::Estimator => bus::NodeId::Estimator,
        faults::Node::Planner => bus::NodeId::Planner,
        faults::Node::Controller => bus::NodeId::Controller,
    }
}

/// The role of a wire id (`None` for the launcher).
pub fn role_of(id: bus::NodeId) -> Option<faults::Node> {
    match id {
        bus::NodeId::Launcher => None,
        bus::NodeId::Sim => Some(faults::Node::Sim),
        bus::NodeId::Estimator => Some(faults::Node::Estimator),
        bus::NodeId::Planner => Some(faults::Node::Planner),
        bus::NodeId::Controller => Some(faults::Node::Controller),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stop_reasons_round_trip_their_codes() {
        for reason in StopReason::ALL {
            assert_eq!(StopReason::from_code(reason.code()), Some(reason));
        }
        assert_eq!(StopReason::from_code(99), None);
    }

    #[test]
    fn every_role_has_a_wire_id_and_back() {
        for role in [
            faults::Node::Sim,
            faults::Node::Estimator,
            faults::Node::Planner,
            faults::Node::Controller,
        ] {
            assert_eq!(role_of(node_id(role)), Some(role));
        }
        assert_eq!(role_of(bus::NodeId::Launcher), None);
    }

    #[test]
    fn a_node_notices_a_silent_launcher_well_before_its_lockstep_timeout() {
        // The ordering the docs promise: heartbeats several times per hang window, the
        // grace after a failure shorter than the hang window.
        assert!(HEARTBEAT_PERIOD * 5 <= HUNG_AFTER);
        assert!(STOP_GRACE < HUNG_AFTER && HUNG_AFTER < LOCKSTEP_TIMEOUT);
        assert!(WAIT_SLICE < STOP_GRACE);
    }
}
