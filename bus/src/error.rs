//! [`BusError`], the one error type of the transport, topic and cleanup functions.
//!
//! iceoryx2's own error values are kept as text (`detail`) together with what the bus was
//! doing (`context`), so callers never need to name an iceoryx2 type. Validation failures
//! of messages have their own type, [`crate::InvalidMessage`].

use std::path::PathBuf;

use crate::validate::InvalidMessage;

/// Everything that can go wrong in the bus.
#[derive(Debug, thiserror::Error)]
pub enum BusError {
    /// The run id cannot be turned into an iceoryx2 prefix.
    #[error("invalid run id {run_id:?}: {reason}")]
    InvalidRunId {
        /// The rejected id.
        run_id: String,
        /// What is allowed.
        reason: String,
    },
    /// The node name is not a valid iceoryx2 node name.
    #[error("invalid node name {name:?}: {reason}")]
    InvalidNodeName {
        /// The rejected name.
        name: String,
        /// What went wrong.
        reason: String,
    },
    /// `Publisher::send` refused a message that would fail validation at the subscriber.
    #[error("refusing to send an invalid message: {0}")]
    InvalidMessage(#[from] InvalidMessage),
    /// An iceoryx2 call failed.
    #[error("{context}: {detail}")]
    Iceoryx {
        /// What the bus was doing, e.g. `opening service "odometry" (run "r1")`.
        context: String,
        /// iceoryx2's error, debug-formatted.
        detail: String,
    },
    /// A service of the run could not be created: it exists already.
    #[error("the run's service {topic:?} exists already ({detail})")]
    ServiceExists {
        /// The topic's service name.
        topic: &'static str,
        /// iceoryx2's error.
        detail: String,
    },
    /// Another process holds the run id.
    #[error(
        "run id {run_id:?} is in use by {holder}; choose another --run-id, or end that run \
         first (`bikeloop clean` lists and removes what dead runs left)"
    )]
    RunInUse {
        /// The run id.
        run_id: String,
        /// Who holds it: process id and command line, as far as known.
        holder: String,
    },
    /// Removing or listing leftover files failed.
    #[error("{action} {}: {source}", path.display())]
    Io {
        /// `"removing"` or `"listing"`.
        action: &'static str,
        /// The file or directory.
        path: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
}

impl BusError {
    /// An [`BusError::Iceoryx`] from any debug-printable iceoryx2 error.
    pub(crate) fn iceoryx(context: impl Into<String>, error: impl core::fmt::Debug) -> Self {
        BusError::Iceoryx {
            context: context.into(),
            detail: format!("{error:?}"),
        }
    }
}
