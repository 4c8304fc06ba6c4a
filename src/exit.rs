//! Exit codes shared by every subcommand, and the mapping from errors to them.
//!
//! | code | meaning |
//! |---|---|
//! | 0 | success |
//! | 1 | the mission ran but did not complete (`bikeloop run`) |
//! | 2 | bad input: a scenario, a dataset or a flag is wrong; nothing ran |
//! | 3 | a node process died (multi-process runs) |
//! | 4 | the program could not do its own work (e.g. stdout or an output file could not be written) |

use std::process::ExitCode;

/// The mission ran but did not complete.
#[allow(dead_code)] // returned by `bikeloop run` (the sim issue)
pub const MISSION_FAILED: u8 = 1;
/// Bad input: a scenario, a dataset or a flag was wrong. Nothing ran.
pub const BAD_INPUT: u8 = 2;
/// Failure that is not the user's input.
pub const INTERNAL: u8 = 4;

/// Marks an error as the program's own failure rather than bad input.
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct Internal(pub String);

/// Every error is bad input unless it is marked [`Internal`].
pub fn classify(err: &anyhow::Error) -> ExitCode {
    if err.chain().any(|cause| cause.is::<Internal>()) {
        ExitCode::from(INTERNAL)
    } else {
        ExitCode::from(BAD_INPUT)
    }
}
