//! [`RunLock`]: one run per run id on this machine, and the list of the runs that are live.
//!
//! A launcher holds an exclusive `flock(2)` on `<lock dir>/<run id>.lock` for its run's
//! whole life ([`lock_dir`]: `/dev/shm/bikeloop-<uid>/runs`, mode 0700), taken before it
//! creates any of the run's iceoryx2 resources. The kernel releases the lock when the
//! process dies, however it dies, so:
//! - a second launcher with the same id fails at once, naming the process in the file
//!   (its pid and command line, written after locking);
//! - a run id whose lock is free has no launcher: its leftovers may be removed
//!   (`cleanup.rs`), and an outside node that joins it can say "no such run" at once;
//! - the lock files are the list of live runs ([`live_runs`]).
//!
//! The file is removed by its holder when the lock is dropped. Whoever locks a file checks
//! afterwards that the path still names the file it locked, so a lock taken on a file that
//! its last holder had just removed is never mistaken for the run's lock.
//!
//! The Python package (`python/bikeloop`) reads the same files; their place and content
//! are part of the node protocol (`docs/protocol.md`).

use std::fs::File;
use std::io::{Read, Write};
use std::os::fd::AsRawFd;
use std::os::unix::fs::{DirBuilderExt, MetadataExt, OpenOptionsExt};
use std::path::{Path, PathBuf};

use crate::error::BusError;
use crate::topic::run_prefix;

/// Where the run locks are: `runs/` in [`crate::runs_root`] (`/dev/shm/bikeloop-<uid>/runs`).
pub fn lock_dir() -> PathBuf {
    crate::topic::runs_root().join("runs")
}

/// The lock file of run `run_id`.
pub fn lock_path(run_id: &str) -> PathBuf {
    lock_dir().join(format!("{run_id}.lock"))
}

/// The exclusive lock on a run id, held for the run's life (see the module docs).
#[derive(Debug)]
pub struct RunLock {
    file: File,
    path: PathBuf,
}

impl RunLock {
    /// Takes run `run_id`, or fails with [`BusError::RunInUse`] naming the holder.
    pub fn acquire(run_id: &str) -> Result<RunLock, BusError> {
        run_prefix(run_id)?;
        let dir = lock_dir();
        for folder in [crate::topic::runs_root(), dir.clone()] {
            std::fs::DirBuilder::new()
                .recursive(true)
                .mode(0o700)
                .create(&folder)
                .map_err(|source| io("creating", &folder, source))?;
        }
        let path = lock_path(run_id);
        // A file removed by its holder between our open and our lock is not the lock:
        // try again with the new file (a few times at most; each try is one syscall).
        for _ in 0..8 {
            let mut file = std::fs::OpenOptions::new()
                .read(true)
                .write(true)
                .create(true)
                .truncate(false)
                .mode(0o600)
                .open(&path)
                .map_err(|source| io("opening", &path, source))?;
            // Someone testing whether the run is live holds the lock for a moment: look
            // again before calling the id taken.
            if !try_lock_patiently(&file) {
                let mut holder = String::new();
                let _ = file.read_to_string(&mut holder);
                let holder = holder.trim();
                return Err(BusError::RunInUse {
                    run_id: run_id.to_owned(),
                    holder: if holder.is_empty() {
                        "another process".to_owned()
                    } else {
                        holder.to_owned()
                    },
                });
            }
            if !same_file(&file, &path) {
                continue;
            }
            file.set_len(0)
                .and_then(|()| file.write_all(describe_me().as_bytes()))
                .map_err(|source| io("writing", &path, source))?;
            return Ok(RunLock { file, path });
        }
        Err(BusError::RunInUse {
            run_id: run_id.to_owned(),
            holder: "processes that keep replacing its lock file".to_owned(),
        })
    }

    /// The lock file.
    pub fn path(&self) -> &Path {
        &self.path
    }
}

impl Drop for RunLock {
    fn drop(&mut self) {
        // Remove the file while still holding the lock, so nobody locks a file that is
        // about to vanish without noticing (they check `same_file`).
        let _ = std::fs::remove_file(&self.path);
        let _ = &self.file;
    }
}

/// True when some process holds run `run_id`'s lock now.
pub fn is_live(run_id: &str) -> bool {
    match File::open(lock_path(run_id)) {
        Ok(file) => !try_lock(&file),
        Err(_) => false,
    }
}

/// The runs whose lock is held now, with what their lock file says of the holder (pid and
/// command line), sorted by run id.
pub fn live_runs() -> Vec<(String, String)> {
    let Ok(entries) = std::fs::read_dir(lock_dir()) else {
        return Vec::new();
    };
    let mut live: Vec<(String, String)> = entries
        .flatten()
        .filter_map(|entry| {
            let name = entry.file_name().to_string_lossy().into_owned();
            let run_id = name.strip_suffix(".lock")?.to_owned();
            let mut file = File::open(entry.path()).ok()?;
            if try_lock(&file) {
                return None;
            }
            let mut holder = String::new();
            let _ = file.read_to_string(&mut holder);
            Some((run_id, holder.trim().to_owned()))
        })
        .collect();
    live.sort();
    live
}

/// `flock(LOCK_EX | LOCK_NB)`: true when this open file now holds the lock. A lock taken
/// only to test is released when the file is closed.
fn try_lock(file: &File) -> bool {
    // SAFETY: flock on a valid, open descriptor has no memory-safety preconditions.
    unsafe { libc::flock(file.as_raw_fd(), libc::LOCK_EX | libc::LOCK_NB) == 0 }
}

/// [`try_lock`], tried again for up to 50 ms.
fn try_lock_patiently(file: &File) -> bool {
    for _ in 0..5 {
        if try_lock(file) {
            return true;
        }
        std::thread::sleep(std::time::Duration::from_millis(10));
    }
    try_lock(file)
}

/// True when `path` still names the open `file` (same device and inode).
fn same_file(file: &File, path: &Path) -> bool {
    match (file.metadata(), std::fs::metadata(path)) {
        (Ok(open), Ok(named)) => open.dev() == named.dev() && open.ino() == named.ino(),
        _ => false,
    }
}

/// What a lock file says: `pid <pid>: <command line>`.
fn describe_me() -> String {
    let command = std::fs::read("/proc/self/cmdline")
        .map(|bytes| {
            bytes
                .split(|b| *b == 0)
                .filter(|arg| !arg.is_empty())
                .map(|arg| String::from_utf8_lossy(arg).into_owned())
                .collect::<Vec<_>>()
                .join(" ")
        })
        .unwrap_or_default();
    format!("process {} ({command})\n", std::process::id())
}

fn io(action: &'static str, path: &Path, source: std::io::Error) -> BusError {
    BusError::Io {
        action,
        path: path.to_owned(),
        source,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn unique(tag: &str) -> String {
        format!("lk{}-{tag}", std::process::id())
    }

    #[test]
    fn a_second_lock_on_a_run_id_is_refused_naming_the_holder() {
        let run_id = unique("twice");
        let first = RunLock::acquire(&run_id).expect("first lock");
        assert!(is_live(&run_id));
        let err = RunLock::acquire(&run_id).expect_err("the id is in use");
        let text = err.to_string();
        assert!(
            text.contains(&format!("process {}", std::process::id())),
            "{text}"
        );
        assert!(live_runs().iter().any(|(id, _)| *id == run_id));
        drop(first);
        assert!(!is_live(&run_id));
        assert!(!lock_path(&run_id).exists(), "the holder removes its file");
        let again = RunLock::acquire(&run_id).expect("free again");
        drop(again);
    }

    #[test]
    fn a_stale_lock_file_of_a_dead_holder_does_not_block() {
        let run_id = unique("stale");
        std::fs::create_dir_all(lock_dir()).expect("dir");
        std::fs::write(lock_path(&run_id), "process 1 (gone)\n").expect("stale file");
        assert!(!is_live(&run_id));
        let lock = RunLock::acquire(&run_id).expect("a file nobody locks is free");
        drop(lock);
    }

    #[test]
    fn invalid_run_ids_are_refused_before_any_file() {
        assert!(matches!(
            RunLock::acquire("bad/id"),
            Err(BusError::InvalidRunId { .. })
        ));
    }
}
