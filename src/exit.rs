//! Exit codes shared by every subcommand, and the mapping from errors to them.
//!
//! | code | meaning |
//! |---|---|
//! | 0 | success |
//! | 1 | the mission ran but did not complete (`bikeloop run`) |
//! | 2 | bad input: a scenario, a dataset or a flag is wrong; nothing ran |
//! | 3 | a node process died (multi-process runs) |
//! | 4 | the program could not do its own work (e.g. stdout or an output file could not be written) |
//! | 130 | interrupted (SIGINT/SIGTERM); a multi-process run was stopped cleanly first |

use std::process::ExitCode;

/// The mission ran but did not complete.
pub const MISSION_FAILED: u8 = 1;
/// Bad input: a scenario, a dataset or a flag was wrong. Nothing ran.
pub const BAD_INPUT: u8 = 2;
/// A node process died or stopped answering.
pub const NODE_DIED: u8 = 3;
/// Failure that is not the user's input.
pub const INTERNAL: u8 = 4;

/// Interrupted by SIGINT or SIGTERM.
pub const INTERRUPTED: u8 = 130;

/// Marks an interrupted run (exit code 130).
#[derive(Debug, thiserror::Error)]
#[error("interrupted: the run was stopped, its nodes ended and its shared memory removed")]
pub struct Interrupted;

/// Marks an error as a dead node (exit code 3).
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct NodeDied(pub String);

/// Marks an error as the program's own failure rather than bad input.
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct Internal(pub String);

/// Every error is bad input unless it is marked [`Internal`] or [`NodeDied`].
pub fn classify(err: &anyhow::Error) -> ExitCode {
    ExitCode::from(code_of(err))
}

/// The exit code of `err` as a number (see [`classify`]).
pub fn code_of(err: &anyhow::Error) -> u8 {
    if err.chain().any(|cause| cause.is::<Interrupted>()) {
        INTERRUPTED
    } else if err.chain().any(|cause| cause.is::<NodeDied>()) {
        NODE_DIED
    } else if err.chain().any(|cause| cause.is::<Internal>()) {
        INTERNAL
    } else {
        BAD_INPUT
    }
}
