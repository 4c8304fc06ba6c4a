//! [`FaultError`]: everything that can be wrong with a fault before the run starts, from
//! a SPEC that does not parse to a fault the scenario cannot apply.
//!
//! Every message names the fault (its kind, and its index in the schedule once it has one)
//! and the parameter, and says what is allowed. This file only formats; the checks live
//! with the parsers and [`crate::FaultSchedule::validate`].

use thiserror::Error;

/// A fault that cannot be parsed or cannot be applied.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum FaultError {
    /// A `--fault` SPEC is not `KIND@START..END[:key=value,...]`.
    #[error(
        "fault spec `{spec}`: {reason}; expected KIND@START..END[:key=value,...] \
         (e.g. ice@30..40:mu=0.2) or KIND@TIME[:key=value,...] for kidnap and kill \
         (e.g. kill@12:node=estimator)"
    )]
    Syntax {
        /// The whole SPEC as given.
        spec: String,
        /// What is wrong with it.
        reason: String,
    },
    /// A `[[faults]]` table without a `kind` key.
    #[error("a fault has no `kind` (known kinds: {known})")]
    MissingKind {
        /// Every known kind, comma separated.
        known: String,
    },
    /// The kind is not in the catalogue.
    #[error("unknown fault kind `{kind}` (known kinds: {known}; `bikeloop faults` lists them)")]
    UnknownKind {
        /// The kind as given.
        kind: String,
        /// Every known kind, comma separated.
        known: String,
    },
    /// A parameter without a default was not given.
    #[error("fault {kind}: missing required parameter `{param}`")]
    MissingParameter {
        /// The fault's kind.
        kind: &'static str,
        /// The missing parameter.
        param: &'static str,
    },
    /// A key the kind does not have.
    #[error("fault {kind}: unknown parameter `{param}` (allowed: {allowed})")]
    UnknownParameter {
        /// The fault's kind.
        kind: &'static str,
        /// The key as given.
        param: String,
        /// The keys the kind accepts, comma separated.
        allowed: String,
    },
    /// A value of the wrong type (a word for a number, `1.5` for a count, an unknown word).
    #[error("fault {kind}: parameter `{param}` {reason}")]
    BadValue {
        /// The fault's kind.
        kind: &'static str,
        /// The parameter.
        param: String,
        /// What was expected and what was given.
        reason: String,
    },
    /// A well-typed value that is out of range, or that this run cannot apply.
    #[error("{}", invalid_message(*.index, .kind, .param, .reason))]
    Invalid {
        /// Position in the schedule (`faults[i]`), once known.
        index: Option<usize>,
        /// The fault's kind.
        kind: &'static str,
        /// The parameter at fault (`start_s`, `probability`, ...).
        param: &'static str,
        /// What is allowed and what was given, e.g. `must be in (0, 1] (got 1.5)`.
        reason: String,
    },
}

impl FaultError {
    /// The same error, located at `faults[index]` (only [`FaultError::Invalid`] carries it).
    pub fn at(self, index: usize) -> Self {
        match self {
            FaultError::Invalid {
                kind,
                param,
                reason,
                ..
            } => FaultError::Invalid {
                index: Some(index),
                kind,
                param,
                reason,
            },
            other => other,
        }
    }
}

/// `faults[2] (outliers): probability must be in (0, 1] (got 1.5)`, or
/// `fault outliers: ...` before the fault has a place in a schedule.
fn invalid_message(index: Option<usize>, kind: &str, param: &str, reason: &str) -> String {
    let label = match index {
        Some(index) => format!("faults[{index}] ({kind})"),
        None => format!("fault {kind}"),
    };
    format!("{label}: {param} {reason}")
}
