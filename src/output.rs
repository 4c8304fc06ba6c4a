//! Writing results to stdout and files without panicking: `print!` panics when stdout is
//! closed or full; these helpers return errors instead, and treat a closed pipe
//! (`bikeloop plan | head`) as the reader's choice, not a failure.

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
