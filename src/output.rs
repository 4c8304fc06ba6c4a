//! Writing results to stdout and files without panicking: `print!` panics when stdout is
//! closed or full; these helpers return errors instead, and treat a closed pipe
//! (`bikeloop plan | head`) as the reader's choice, not a failure. Also the run's sensor
//! log files, which both run modes write, and files written whole through a rename.

use std::io::Write;
use std::path::{Path, PathBuf};

use crate::exit::Internal;

/// Writes `text` to stdout. A broken pipe is not an error; other failures are
/// [`Internal`] (exit code 4).
pub fn print_stdout(text: &str) -> anyhow::Result<()> {
    let mut stdout = std::io::stdout().lock();
    match stdout
        .write_all(text.as_bytes())
        .and_then(|()| stdout.flush())
    {
        Ok(()) => Ok(()),
        Err(err) if err.kind() == std::io::ErrorKind::BrokenPipe => Ok(()),
        Err(err) => Err(Internal(format!("cannot write to stdout: {err}")).into()),
    }
}

/// Copies the file at `path` to stdout, a buffer at a time (a large `sweep.json` need not
/// fit in memory). A broken pipe is not an error; other failures are [`Internal`].
pub fn copy_to_stdout(path: &std::path::Path) -> anyhow::Result<()> {
    let mut file = std::fs::File::open(path)
        .map_err(|err| Internal(format!("cannot read back {}: {err}", path.display())))?;
    let mut stdout = std::io::stdout().lock();
    match std::io::copy(&mut file, &mut stdout).and_then(|_| stdout.flush()) {
        Ok(()) => Ok(()),
        Err(err) if err.kind() == std::io::ErrorKind::BrokenPipe => Ok(()),
        Err(err) => {
            Err(Internal(format!("cannot copy {} to stdout: {err}", path.display())).into())
        }
    }
}

/// Writes the run's sensor log as `log.mat` and `log.csv` into `out_dir`, each whole or
/// not at all (see [`write_through`]).
pub fn write_logs(
    out_dir: &std::path::Path,
    outcome: &runtime::scoring::MissionOutcome,
) -> anyhow::Result<()> {
    // A run that ended before its first scored tick (a real-time run at high speed can end
    // before any estimate reached the sim) has no samples: no log, rather than a dataset no
    // reader accepts (regression: it was exit 4, "`t` in log is empty").
    let samples = outcome
        .log
        .iter()
        .find(|variable| variable.name == "t")
        .map_or(0, |t| t.rows * t.cols);
    if samples == 0 {
        tracing::warn!(
            "the run ended before its first scored control tick: no sensor log (log.mat, \
             log.csv) is written"
        );
        return Ok(());
    }
    write_through(&out_dir.join("log.mat"), |file| {
        let mut buffered = std::io::BufWriter::new(file);
        estimator::write_mat5(&mut buffered, &outcome.log)
            .map_err(|err| std::io::Error::other(err.to_string()))?;
        buffered.flush()
    })?;
    let log_dataset = estimator::Dataset::from_variables(&outcome.log, "log")
        .map_err(|err| Internal(format!("the run log is not a valid dataset: {err}")))?;
    write_through(&out_dir.join("log.csv"), |file| {
        let mut buffered = std::io::BufWriter::new(file);
        estimator::write_dataset_csv(&mut buffered, &log_dataset)?;
        buffered.flush()
    })
}

/// Writes `path` with `write` into a temporary file beside it, then renames it into
/// place: a full disk or any other error leaves no file under `path` (and removes the
/// temporary one) and is [`Internal`] (exit 4), naming the file. (No `fsync`: the threat
/// is a failed write or a killed process, which the rename covers, not a power cut; ext4
/// and tmpfs report a full disk at `write` already, and an fsync costs 3-4 ms a file on
/// this project's VM disk.)
pub fn write_through(
    path: &Path,
    write: impl FnOnce(&mut std::fs::File) -> std::io::Result<()>,
) -> anyhow::Result<()> {
    let temporary = temporary_path(path);
    let result = std::fs::File::create(&temporary).and_then(|mut file| {
        write(&mut file)?;
        drop(file);
        std::fs::rename(&temporary, path)
    });
    result.map_err(|err| {
        let _ = std::fs::remove_file(&temporary);
        Internal(format!("cannot write {}: {err}", path.display())).into()
    })
}

/// The folder a run writes into, made before the run starts; no run overwrites another.
///
/// Without `--out`: a new numbered folder `runs/<name>/<n>` (1, 2, ...: one more than the
/// highest there, made with `create_dir`, so two runs started at once get two folders),
/// and `runs/<name>/latest` pointed at it (a relative symlink, replaced atomically). With
/// `--out DIR`: DIR is used if it is missing or empty; a DIR with files in it is refused
/// (bad input) unless `force`, which writes over the files of the same names.
pub fn run_folder(
    out: Option<&std::path::Path>,
    scenario_name: &str,
    force: bool,
) -> anyhow::Result<std::path::PathBuf> {
    use anyhow::Context;
    if let Some(dir) = out {
        let has_files = match std::fs::read_dir(dir) {
            Ok(mut entries) => entries.next().is_some(),
            Err(err) if err.kind() == std::io::ErrorKind::NotFound => false,
            Err(err) if dir.is_file() => {
                anyhow::bail!("--out {}: is a file, not a folder ({err})", dir.display())
            }
            Err(err) => anyhow::bail!("--out {}: cannot read the folder: {err}", dir.display()),
        };
        if has_files && !force {
            anyhow::bail!(
                "--out {}: the folder already holds files (an earlier run's?); choose another folder, \
                 add --force to write over them, or leave out --out for a fresh runs/{scenario_name}/<n>/",
                dir.display()
            );
        }
        std::fs::create_dir_all(dir)
            .map_err(|err| Internal(format!("cannot create {}: {err}", dir.display())))?;
        return Ok(dir.to_path_buf());
    }
    let parent = std::path::Path::new("runs").join(scenario_name);
    std::fs::create_dir_all(&parent)
        .map_err(|err| Internal(format!("cannot create {}: {err}", parent.display())))?;
    let highest = std::fs::read_dir(&parent)
        .with_context(|| format!("reading {}", parent.display()))
        .map_err(|err| Internal(format!("{err:#}")))?
        .filter_map(|entry| entry.ok()?.file_name().to_str()?.parse::<u64>().ok())
        .max()
        .unwrap_or(0);
    let mut number = highest + 1;
    let dir = loop {
        let dir = parent.join(number.to_string());
        match std::fs::create_dir(&dir) {
            Ok(()) => break dir,
            Err(err) if err.kind() == std::io::ErrorKind::AlreadyExists => number += 1,
            Err(err) => {
                return Err(Internal(format!("cannot create {}: {err}", dir.display())).into());
            }
        }
    };
    point_latest(&parent, &number.to_string());
    Ok(dir)
}

/// Points `parent/latest` at `target` (relative), replacing the link in one rename. A
/// filesystem without symlinks just has no `latest`; the run goes on.
fn point_latest(parent: &std::path::Path, target: &str) {
    #[cfg(unix)]
    {
        let temporary = parent.join(format!(".latest-{}", std::process::id()));
        let _ = std::fs::remove_file(&temporary);
        if std::os::unix::fs::symlink(target, &temporary).is_ok()
            && std::fs::rename(&temporary, parent.join("latest")).is_err()
        {
            let _ = std::fs::remove_file(&temporary);
        }
    }
}

/// Writes `path` through a temporary file and a rename, so that no reader sees half of it;
/// on failure the temporary file is removed again.
pub fn write_atomically(path: &Path, bytes: &[u8]) -> anyhow::Result<()> {
    write_through(path, |file| file.write_all(bytes))
}

/// `FILE.tmp` beside `FILE`: where a file is written before it is renamed into place.
pub fn temporary_path(path: &Path) -> PathBuf {
    let mut name = path.file_name().unwrap_or_default().to_os_string();
    name.push(".tmp");
    path.with_file_name(name)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn regression_a_failed_atomic_write_leaves_no_temporary_file() {
        // A temporary file left behind would make the folder non-empty, and a later `--out`
        // into it is refused.
        let dir = tempfile::tempdir().expect("tempdir");
        let target = dir.path().join("scenario.toml");
        std::fs::create_dir(&target).expect("a folder where the file should go");
        std::fs::write(target.join("inside"), "x").expect("make it non-empty");
        let error = write_atomically(&target, b"text").expect_err("cannot rename over a folder");
        assert!(error.to_string().contains("cannot write"), "{error}");
        assert!(
            !temporary_path(&target).exists(),
            "the temporary file is gone"
        );
    }

    #[test]
    fn an_atomic_write_replaces_the_file_whole() {
        let dir = tempfile::tempdir().expect("tempdir");
        let target = dir.path().join("scenario.toml");
        std::fs::write(&target, "old").expect("write");
        write_atomically(&target, b"new").expect("write atomically");
        assert_eq!(std::fs::read_to_string(&target).expect("read"), "new");
        assert!(!temporary_path(&target).exists());
    }
}
