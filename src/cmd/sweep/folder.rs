//! A sweep or shard folder on disk: `shard.json`, the locked `rows.jsonl` it appends to as
//! runs finish, and the checks that keep one sweep's folder from being written over by
//! another's (exit 2 before anything runs).
//!
//! [`SweepFolder::open`] creates the folder or takes up one left by an earlier, stopped
//! invocation of the same sweep and shard: it scans the rows (the `sweep` crate's
//! `RowScanner` says which are good), cuts off a torn last row and reports what is done.
//! The rows file is locked (`flock`, exclusive) while the sweep runs, so a second sweep into
//! the same folder is refused rather than interleaved; the merge takes a shared lock, so it
//! refuses a shard that is still running.

use std::fs::{File, OpenOptions};
use std::io::{BufRead, BufReader, Write};
use std::os::fd::AsRawFd;
use std::path::{Path, PathBuf};

use anyhow::Context;
use sweep::row_file::{RowEntry, encode_row};
use sweep::{ROWS_FILE, RowIndex, RowScanner, SHARD_FILE, ShardMeta, SweepPlan};

use crate::exit::Internal;
use crate::output::write_atomically;

/// The sweep's `sweep.json`, whose `fingerprint` says which sweep wrote the folder's results.
pub const SWEEP_JSON: &str = "sweep.json";

/// A folder this process appends rows to.
pub struct SweepFolder {
    /// The folder.
    pub dir: PathBuf,
    /// Its rows file, locked, opened for appending.
    rows: File,
    /// What the rows file held when it was opened.
    pub index: RowIndex,
}

impl SweepFolder {
    /// Opens (creating) the folder of `meta`'s shard: refuses a folder of another sweep or
    /// shard, or one another process is writing; resumes this sweep's rows.
    pub fn open(dir: &Path, meta: &ShardMeta, plan: &SweepPlan) -> anyhow::Result<SweepFolder> {
        std::fs::create_dir_all(dir).map_err(|err| {
            Internal(format!(
                "cannot create the output folder {}: {err}",
                dir.display()
            ))
        })?;
        let shard_path = dir.join(SHARD_FILE);
        let existing = read_meta(&shard_path)?;
        if let Some(existing) = &existing {
            if let Err(mismatch) = existing.same_sweep(meta) {
                anyhow::bail!(
                    "{} holds the rows of another sweep: {mismatch} (the folder's first, then \
                     this sweep's). Give this sweep another --out, or delete the folder to \
                     start over",
                    dir.display()
                );
            }
            if existing.shard != meta.shard {
                anyhow::bail!(
                    "{} holds shard {} of this sweep, not shard {}: give the sweep's \
                     folder as --out (shards go into shard-K-of-N/ inside it)",
                    dir.display(),
                    existing.shard,
                    meta.shard
                );
            }
        } else if dir.join(ROWS_FILE).exists() {
            anyhow::bail!(
                "{} has a {ROWS_FILE} but no {SHARD_FILE}: it is not a sweep folder this \
                 bikeloop can resume; use another --out, or delete the folder",
                dir.display()
            );
        }
        check_results(dir, &meta.fingerprint)?;
        if existing.is_none() {
            let text = serde_json::to_string_pretty(meta)?;
            write_atomically(&shard_path, format!("{text}\n").as_bytes())?;
        }

        let rows_path = dir.join(ROWS_FILE);
        let rows = OpenOptions::new()
            .read(true)
            .append(true)
            .create(true)
            .open(&rows_path)
            .map_err(|err| Internal(format!("cannot open {}: {err}", rows_path.display())))?;
        if !lock(&rows, &rows_path, libc::LOCK_EX)? {
            anyhow::bail!(
                "another `bikeloop sweep` is writing {} right now: wait for it to end, or \
                 give this one another --out",
                dir.display()
            );
        }
        let index = scan(&rows_path, &rows, plan, meta)?;
        if let Some(torn) = &index.torn {
            rows.set_len(index.valid_len).map_err(|err| {
                Internal(format!("cannot cut off {}: {err}", rows_path.display()))
            })?;
            eprintln!(
                "warning: {}: line {} was torn ({}, {} bytes): cut off, its run is done again",
                rows_path.display(),
                torn.line,
                torn.reason,
                torn.bytes
            );
        }
        Ok(SweepFolder {
            dir: dir.to_path_buf(),
            rows,
            index,
        })
    }

    /// Appends one finished run's row and flushes it to the disk, so that a kill loses no
    /// finished run.
    pub fn append(&mut self, record: &sweep::RunRecord) -> anyhow::Result<()> {
        let line = encode_row(record);
        self.rows
            .write_all(line.as_bytes())
            .and_then(|()| self.rows.sync_data())
            .map_err(|err| {
                Internal(format!(
                    "cannot append run {} to {}: {err}",
                    record.run,
                    self.rows_path().display()
                ))
            })?;
        // This process holds the lock: the line went to the end of what it knows.
        self.index.entries.push(RowEntry {
            run: record.run,
            offset: self.index.valid_len,
            len: line.len() as u64,
        });
        self.index.valid_len += line.len() as u64;
        Ok(())
    }

    /// Where each row the folder holds is, in run order.
    pub fn entries_in_run_order(&self) -> Vec<RowEntry> {
        let mut entries = self.index.entries.clone();
        entries.sort_by_key(|e| e.run);
        entries
    }

    /// The rows file opened again for reading the rows back.
    pub fn reader(&self) -> anyhow::Result<File> {
        File::open(self.rows_path()).map_err(|err| {
            Internal(format!("cannot read {}: {err}", self.rows_path().display())).into()
        })
    }

    /// The rows file.
    pub fn rows_path(&self) -> PathBuf {
        self.dir.join(ROWS_FILE)
    }
}

/// A shard folder given to the merge, its rows checked, its rows file locked shared.
pub struct ShardFolder {
    /// The folder as given.
    pub dir: PathBuf,
    /// Its `shard.json`.
    pub meta: ShardMeta,
    /// Its rows file (the lock lives as long as this).
    pub rows: File,
}

impl ShardFolder {
    /// Reads `dir/shard.json` and locks `dir/rows.jsonl` (shared): refuses a folder that is
    /// not a sweep folder or whose shard is still running.
    pub fn open(dir: &Path) -> anyhow::Result<ShardFolder> {
        let shard_path = dir.join(SHARD_FILE);
        let meta = read_meta(&shard_path)?.with_context(|| {
            format!(
                "{} is not a sweep or shard folder: it has no {SHARD_FILE} (give the \
                 shard-K-of-N folders that `bikeloop sweep --shard` wrote)",
                dir.display()
            )
        })?;
        let rows_path = dir.join(ROWS_FILE);
        let rows = File::open(&rows_path).with_context(|| {
            format!(
                "cannot read {} (a shard that never finished a run has an empty one)",
                rows_path.display()
            )
        })?;
        if !lock(&rows, &rows_path, libc::LOCK_SH)? {
            anyhow::bail!(
                "{} is still being written by a running shard: merge when it has ended",
                dir.display()
            );
        }
        Ok(ShardFolder {
            dir: dir.to_path_buf(),
            meta,
            rows,
        })
    }

    /// Scans its rows against `plan`.
    pub fn scan(&self, plan: &SweepPlan) -> anyhow::Result<RowIndex> {
        scan(&self.dir.join(ROWS_FILE), &self.rows, plan, &self.meta)
    }
}

/// Refuses to write the merged results of `meta`'s sweep into `dir` when it is the folder
/// of another sweep (its `shard.json`, its rows or its `sweep.json` say so).
pub fn check_target(dir: &Path, meta: &ShardMeta) -> anyhow::Result<()> {
    match read_meta(&dir.join(SHARD_FILE))? {
        Some(theirs) => {
            if let Err(mismatch) = theirs.same_sweep(meta) {
                anyhow::bail!(
                    "--out {} is the folder of another sweep: {mismatch} (the folder's first): \
                     merge into another folder",
                    dir.display()
                );
            }
        }
        None if dir.join(ROWS_FILE).exists() => anyhow::bail!(
            "--out {} has a {ROWS_FILE} but no {SHARD_FILE}: merge into another folder",
            dir.display()
        ),
        None => {}
    }
    check_results(dir, &meta.fingerprint)
}

/// Refuses a folder whose `sweep.json` another sweep wrote (or an older bikeloop, without a
/// fingerprint): writing our results there would lose theirs.
pub fn check_results(dir: &Path, fingerprint: &str) -> anyhow::Result<()> {
    let path = dir.join(SWEEP_JSON);
    let Ok(text) = std::fs::read_to_string(&path) else {
        return Ok(());
    };
    let theirs = serde_json::from_str::<serde_json::Value>(&text)
        .ok()
        .and_then(|json| json["fingerprint"].as_str().map(str::to_owned));
    match theirs {
        Some(theirs) if theirs == fingerprint => Ok(()),
        Some(theirs) => anyhow::bail!(
            "{} holds the results of another sweep (fingerprint {theirs}, this one is \
             {fingerprint}): give this sweep another --out, or delete the folder",
            dir.display()
        ),
        None => anyhow::bail!(
            "{} holds a sweep.json without a fingerprint (an older bikeloop, or not a sweep's): \
             give this sweep another --out, or delete the folder",
            dir.display()
        ),
    }
}

/// `shard.json` of a folder, `None` when there is none.
fn read_meta(path: &Path) -> anyhow::Result<Option<ShardMeta>> {
    match std::fs::read_to_string(path) {
        Ok(text) => serde_json::from_str(&text).map(Some).with_context(|| {
            format!(
                "{} is not a shard.json this bikeloop reads: move the folder away",
                path.display()
            )
        }),
        Err(err) if err.kind() == std::io::ErrorKind::NotFound => Ok(None),
        Err(err) => Err(Internal(format!("cannot read {}: {err}", path.display())).into()),
    }
}

/// Checks every line of an open rows file.
fn scan(path: &Path, file: &File, plan: &SweepPlan, meta: &ShardMeta) -> anyhow::Result<RowIndex> {
    let mut scanner = RowScanner::new(plan, meta.shard);
    let mut reader = BufReader::new(file);
    let mut line = Vec::new();
    loop {
        line.clear();
        let read = reader
            .read_until(b'\n', &mut line)
            .map_err(|err| Internal(format!("cannot read {}: {err}", path.display())))?;
        if read == 0 {
            break;
        }
        scanner
            .push(&line)
            .with_context(|| format!("{} cannot be used", path.display()))?;
    }
    Ok(scanner.finish())
}

/// `flock(kind | LOCK_NB)`: `false` when another process holds a conflicting lock. A
/// filesystem that has no locks (an NFS mount with `nolock`) is a warning, not an error:
/// the sweep goes on, only two sweeps into one folder would no longer be caught.
fn lock(file: &File, path: &Path, kind: libc::c_int) -> anyhow::Result<bool> {
    // SAFETY: flock on a descriptor this `File` owns; it only sets a lock on it.
    let result = unsafe { libc::flock(file.as_raw_fd(), kind | libc::LOCK_NB) };
    if result == 0 {
        return Ok(true);
    }
    let err = std::io::Error::last_os_error();
    if err.raw_os_error() == Some(libc::EWOULDBLOCK) {
        return Ok(false);
    }
    eprintln!(
        "warning: cannot lock {} ({err}): this filesystem has no file locks, so a second \
         sweep into the same folder would not be refused",
        path.display()
    );
    Ok(true)
}

/// Reads the line of `entry` from a rows file.
pub fn read_row(file: &File, path: &Path, entry: &RowEntry) -> anyhow::Result<Vec<u8>> {
    use std::os::unix::fs::FileExt;
    let mut line = vec![0u8; usize::try_from(entry.len).unwrap_or(0)];
    file.read_exact_at(&mut line, entry.offset)
        .map_err(|err| Internal(format!("cannot read {}: {err}", path.display())))?;
    Ok(line)
}
