//! Joining a run that may not be there yet: a node started by hand (`bikeloop run
//! --external`, or before its launcher) waits until the run's launcher holds the run's
//! lock ([`wait_until_live`]), and says so, naming the runs that are live, when it does
//! not come.

use std::time::{Duration, Instant};

use anyhow::bail;
use bus::NodeId;

use crate::protocol::STARTUP_TIMEOUT;

/// How long a node waits for its run before it says so (it goes on waiting).
const SAY_NO_RUN_AFTER: Duration = Duration::from_secs(2);

/// Waits until the launcher of `run_id` holds the run's lock (`bus::RunLock`); says so
/// after [`SAY_NO_RUN_AFTER`], naming the runs that are live, and gives up after
/// [`STARTUP_TIMEOUT`].
pub(crate) fn wait_until_live(run_id: &str, id: NodeId) -> anyhow::Result<()> {
    let joined = Instant::now();
    let mut said = false;
    let live_ids = || {
        let ids: Vec<String> = bus::live_runs().into_iter().map(|(id, _)| id).collect();
        if ids.is_empty() {
            "none".to_owned()
        } else {
            ids.join(", ")
        }
    };
    while !bus::is_live(run_id) {
        if joined.elapsed() > STARTUP_TIMEOUT {
            bail!(
                "no bikeloop run with id {run_id:?} started within {STARTUP_TIMEOUT:?} (live \
                 runs: {})",
                live_ids()
            );
        }
        if !said && joined.elapsed() > SAY_NO_RUN_AFTER {
            tracing::warn!(
                node = id.name(),
                "no bikeloop run with id {run_id:?} is running (live runs: {}); waiting up to \
                 {STARTUP_TIMEOUT:?} for it to start",
                live_ids()
            );
            said = true;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    Ok(())
}

/// Polls `ready` every 2 ms for up to `timeout`.
pub(crate) fn wait_until(timeout: Duration, mut ready: impl FnMut() -> bool) -> bool {
    let deadline = Instant::now() + timeout;
    while !ready() {
        if Instant::now() > deadline {
            return false;
        }
        std::thread::sleep(Duration::from_millis(2));
    }
    true
}
