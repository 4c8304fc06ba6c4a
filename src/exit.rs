//! Exit codes shared by every subcommand, and the mapping from errors to them.
//!
//! | code | meaning |
//! |---|---|
//! | 0 | success |
//! | 1 | the mission ran but did not complete (`bikeloop run`), also when the sim's or the estimator's state became non-finite |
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

/// Every error is bad input unless it is marked [`Internal`] or [`NodeDied`], or is a run
/// whose state became non-finite (the mission ran and did not complete).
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
    } else if err
        .chain()
        .any(|cause| cause.is::<sim::SimError>() || cause.is::<runtime::node::EstimatorError>())
    {
        MISSION_FAILED
    } else {
        BAD_INPUT
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A run whose sim or estimator state became non-finite failed (1), whatever context
    /// wraps it; other errors keep their codes.
    #[test]
    fn a_non_finite_state_is_a_failed_mission() {
        let sim = anyhow::Error::new(sim::SimError::NonFinite {
            quantity: "rear wheel spin [rad/s]",
            value: f64::NAN,
            tick: 8,
            time_s: 0.04,
        })
        .context("running the built-in seed scenario");
        let estimator = anyhow::Error::new(runtime::node::EstimatorError::NonFinite {
            quantity: "odometry speed [m/s]",
            value: f64::INFINITY,
            tick: 8,
            time_s: 0.04,
        })
        .context("node estimator");
        for err in [sim, estimator] {
            assert_eq!(classify(&err), ExitCode::from(MISSION_FAILED), "{err:#}");
        }
        assert_eq!(
            classify(&anyhow::anyhow!("a bad key")),
            ExitCode::from(BAD_INPUT)
        );
    }
}
