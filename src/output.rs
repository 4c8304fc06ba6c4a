//! Writing results to stdout and files without panicking: `print!` panics when stdout is
//! closed or full; these helpers return errors instead, and treat a closed pipe
//! (`bikeloop plan | head`) as the reader's choice, not a failure. Also the run's sensor
//! log files, which both run modes write.

use std::io::Write;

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

/// Writes the run's sensor log as `log.mat` and `log.csv` into `out_dir`.
pub fn write_logs(
    out_dir: &std::path::Path,
    outcome: &runtime::scoring::MissionOutcome,
) -> anyhow::Result<()> {
    let log_path = out_dir.join("log.mat");
    let log_file = std::fs::File::create(&log_path)
        .map_err(|err| Internal(format!("cannot create {}: {err}", log_path.display())))?;
    estimator::write_mat5(std::io::BufWriter::new(log_file), &outcome.log)
        .map_err(|err| Internal(format!("cannot write {}: {err}", log_path.display())))?;
    let log_dataset = estimator::Dataset::from_variables(&outcome.log, "log")
        .map_err(|err| Internal(format!("the run log is not a valid dataset: {err}")))?;
    let csv_path = out_dir.join("log.csv");
    let csv_file = std::fs::File::create(&csv_path)
        .map_err(|err| Internal(format!("cannot create {}: {err}", csv_path.display())))?;
    estimator::write_dataset_csv(csv_file, &log_dataset)
        .map_err(|err| Internal(format!("cannot write {}: {err}", csv_path.display())))?;
    Ok(())
}
