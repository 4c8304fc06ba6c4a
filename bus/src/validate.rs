//! [`Validate`]: the check every received message passes before it may reach a core, and
//! [`InvalidMessage`], what a failed check names. The transport runs it on every receive
//! and every send; each message's rules are in `checks.rs`.

/// Checks a received message before it may reach a core.
///
/// Rules: every `f64` is finite; every count is within its array bound (only the first
/// `count` entries of an array are checked, the rest is ignored); every enum code and
/// 0/1 flag is known. `_pad` fields are ignored.
pub trait Validate {
    /// `Ok(())` if the message may be handed to a core, otherwise the first violation.
    fn validate(&self) -> Result<(), InvalidMessage>;
}

/// Why a message failed [`Validate::validate`]. Field paths are written like
/// `LidarScan.observations[3].range_m`.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum InvalidMessage {
    /// A number the cores use is NaN or infinite.
    #[error("{message}.{field} must be finite (got {value})")]
    NonFinite {
        /// The message type, e.g. `"PoseEstimate"`.
        message: &'static str,
        /// The field path inside the message.
        field: String,
        /// The offending value.
        value: f64,
    },
    /// A count exceeds the capacity of the array it counts.
    #[error("{message}.{field} must be <= {max} (got {value})")]
    CountOutOfRange {
        /// The message type.
        message: &'static str,
        /// The count field.
        field: &'static str,
        /// The offending count.
        value: u64,
        /// The array capacity.
        max: u64,
    },
    /// A valid message the receiver did not expect: a stamp out of place (not the tick a
    /// lockstep receiver waits for, ahead of the sim, far too old, its sim time not its
    /// tick's), or a control message from a sender that may not send it.
    #[error("{message} stamped tick {tick}: {why}")]
    Unexpected {
        /// The message type.
        message: &'static str,
        /// Its `stamp.tick`.
        tick: u64,
        /// What the receiver expected.
        why: String,
    },
    /// An enum code or flag has a value outside its known set.
    #[error("{message}.{field} has unknown code {value} (allowed: {allowed})")]
    UnknownCode {
        /// The message type.
        message: &'static str,
        /// The code field.
        field: String,
        /// The offending code.
        value: i64,
        /// The allowed codes, for the error text.
        allowed: &'static str,
    },
}
