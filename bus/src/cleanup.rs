//! Removing what a run leaves behind: [`remove_run_resources`] and [`leftover_files`],
//! [`remove_stale_runs`] for the leftovers of every dead run; and [`alive_nodes`], the
//! processes still in a run.
//!
//! A node that exits normally removes its own resources, but a `kill -9` leaves its node
//! files, ports and shared memory in place, and every prefix leaves one small
//! `<prefix>…global_mgmt` segment even after a clean exit. After a run (or after killing
//! everything), [`remove_run_resources`] first lets iceoryx2 remove the resources of the
//! run's dead nodes (`Node::list` + `DeadNodeView::blocking_remove_stale_resources`), then,
//! if no node of the run is alive any more, deletes every remaining file whose name starts
//! with the run's prefix in `/dev/shm` and anywhere under iceoryx2's root directory
//! (`bus::runs_root`, `/dev/shm/bikeloop-<uid>/`: `services/`, `nodes/` and the event
//! sockets).
//! Prefixes are never prefixes of each other (see `topic.rs`), so another run's files are
//! never touched.
//!
//! This file does not decide the prefix (`topic.rs`) and creates no ports.

use std::path::{Path, PathBuf};
use std::time::Duration;

use iceoryx2::node::NodeView;
use iceoryx2::prelude::{CallbackProgression, Node, NodeState, ipc};

use crate::error::BusError;
use crate::topic::{run_config, run_prefix};

/// Where POSIX shared memory objects appear as files on Linux.
const SHM_DIR: &str = "/dev/shm";

/// How long to wait for another process that is already cleaning up a dead node.
const CLEANUP_TIMEOUT: Duration = Duration::from_millis(500);

/// What [`remove_run_resources`] did.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct CleanupReport {
    /// Dead nodes whose resources iceoryx2 removed.
    pub dead_nodes_removed: usize,
    /// Dead nodes iceoryx2 could not clean up (permissions, another cleaner timed out).
    pub dead_nodes_failed: usize,
    /// Nodes of the run still alive; while any is, no files are deleted.
    pub alive_nodes: usize,
    /// Leftover files (and directories) deleted afterwards.
    pub files_removed: Vec<PathBuf>,
}

/// Removes everything run `run_id` left behind (see the module docs). Safe to call when
/// nothing is left, and idempotent.
pub fn remove_run_resources(run_id: &str) -> Result<CleanupReport, BusError> {
    let config = run_config(run_id)?;
    let mut report = CleanupReport::default();
    let mut dead = Vec::new();
    Node::<ipc::Service>::list(&config, |state| {
        match state {
            NodeState::Alive(_) => report.alive_nodes += 1,
            NodeState::Dead(view) => dead.push(view),
            // Neither provably alive nor dead: leave its files alone.
            NodeState::Inaccessible(_) | NodeState::Undefined(_) => report.alive_nodes += 1,
        }
        CallbackProgression::Continue
    })
    .map_err(|e| BusError::iceoryx(format!("listing the nodes of run {run_id:?}"), e))?;
    for view in dead {
        match view.blocking_remove_stale_resources(CLEANUP_TIMEOUT) {
            Ok(()) => report.dead_nodes_removed += 1,
            Err(_) => report.dead_nodes_failed += 1,
        }
    }
    if report.alive_nodes == 0 {
        for path in leftover_files(run_id) {
            remove_path(&path)?;
            report.files_removed.push(path);
        }
    }
    Ok(report)
}

/// Removes what dead runs of any id left behind: every run id that has files in
/// `/dev/shm` or under iceoryx2's root and whose [`crate::RunLock`] nobody holds goes
/// through [`remove_run_resources`] (which deletes nothing while a node of the run is
/// alive, e.g. one started by hand). Returns each id that was looked at with what was done.
/// A killed sweep or run leaves files under ids that are never used again; the next run or
/// sweep, or `bikeloop clean`, calls this.
pub fn remove_stale_runs() -> Result<Vec<(String, CleanupReport)>, BusError> {
    let mut done = Vec::new();
    for run_id in run_ids_with_files() {
        if crate::run_lock::is_live(&run_id) {
            continue;
        }
        let report = remove_run_resources(&run_id)?;
        done.push((run_id, report));
    }
    Ok(done)
}

/// Every run id that has a file in `/dev/shm` or under iceoryx2's root directory, sorted.
pub fn run_ids_with_files() -> Vec<String> {
    let marker = format!("{}_", crate::APPLICATION);
    let Ok(config) = run_config("x") else {
        return Vec::new();
    };
    let root = PathBuf::from(config.global.root_path().to_string());
    let mut found = Vec::new();
    collect_prefixed(Path::new(SHM_DIR), &marker, false, &mut found);
    collect_prefixed(&root, &marker, true, &mut found);
    let id_of = |name: &str| -> Option<String> {
        // Run ids have no '_': the id ends at the next one.
        let id = name.strip_prefix(&marker)?.split('_').next()?;
        run_prefix(id).is_ok().then(|| id.to_owned())
    };
    let mut ids: Vec<String> = Vec::new();
    for path in &found {
        let name = path.file_name().map(|n| n.to_string_lossy().into_owned());
        if let Some(id) = name.as_deref().and_then(id_of) {
            ids.push(id);
        } else if let Ok(entries) = std::fs::read_dir(path) {
            // A node's own directory, named by its bare id: its entries carry the prefix.
            ids.extend(
                entries
                    .flatten()
                    .filter_map(|e| id_of(&e.file_name().to_string_lossy())),
            );
        }
    }
    ids.sort();
    ids.dedup();
    ids
}

/// The alive iceoryx2 nodes of run `run_id`: their names and process ids (the launcher
/// ends outside nodes that outlive Stop with them).
pub fn alive_nodes(run_id: &str) -> Result<Vec<(String, u32)>, BusError> {
    let config = run_config(run_id)?;
    let mut alive = Vec::new();
    Node::<ipc::Service>::list(&config, |state| {
        if let NodeState::Alive(view) = state
            && let Ok(pid) = view.id().pid::<ipc::Service>()
        {
            let name = view
                .details()
                .as_ref()
                .map_or_else(String::new, |d| d.name().to_string());
            alive.push((name, u32::try_from(pid.value()).unwrap_or(0)));
        }
        CallbackProgression::Continue
    })
    .map_err(|e| BusError::iceoryx(format!("listing the nodes of run {run_id:?}"), e))?;
    Ok(alive)
}

/// Every file or directory in `/dev/shm` and under iceoryx2's root directory whose name
/// starts with the run's prefix (empty for an invalid run id). Directories are listed,
/// not their contents.
pub fn leftover_files(run_id: &str) -> Vec<PathBuf> {
    let (Ok(prefix), Ok(config)) = (run_prefix(run_id), run_config(run_id)) else {
        return Vec::new();
    };
    let mut found = Vec::new();
    collect_prefixed(Path::new(SHM_DIR), &prefix, false, &mut found);
    let root = PathBuf::from(config.global.root_path().to_string());
    collect_prefixed(&root, &prefix, true, &mut found);
    found.sort();
    found
}

/// Pushes the entries of `dir` named `prefix…`; with `recurse`, also looks inside the
/// other subdirectories.
fn collect_prefixed(dir: &Path, prefix: &str, recurse: bool, found: &mut Vec<PathBuf>) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for entry in entries.flatten() {
        let path = entry.path();
        let matches = entry.file_name().to_string_lossy().starts_with(prefix);
        let is_dir = entry.file_type().is_ok_and(|t| t.is_dir());
        if matches {
            found.push(path);
        } else if recurse && is_dir {
            // A node's own directory is named by its bare id, but everything in it
            // carries the prefix: take the whole directory then.
            let mut inside = Vec::new();
            collect_prefixed(&path, prefix, true, &mut inside);
            if !inside.is_empty() && only_prefixed_entries(&path, prefix) {
                found.push(path);
            } else {
                found.append(&mut inside);
            }
        }
    }
}

/// `true` if every direct entry of `dir` is named `prefix…`.
fn only_prefixed_entries(dir: &Path, prefix: &str) -> bool {
    std::fs::read_dir(dir).is_ok_and(|entries| {
        entries
            .flatten()
            .all(|e| e.file_name().to_string_lossy().starts_with(prefix))
    })
}

fn remove_path(path: &Path) -> Result<(), BusError> {
    let result = if path.is_dir() {
        std::fs::remove_dir_all(path)
    } else {
        std::fs::remove_file(path)
    };
    match result {
        Ok(()) => Ok(()),
        // Removed concurrently (e.g. by iceoryx2 itself): that is what we wanted.
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(()),
        Err(source) => Err(BusError::Io {
            action: "removing",
            path: path.to_owned(),
            source,
        }),
    }
}
