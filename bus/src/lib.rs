//! Message types and topic names shared by all bikeloop nodes.
//!
//! Placeholder until the multi-process issue: the iceoryx2 transport, the
//! `#[repr(C)]` message layouts and the run-scoped topic names land here. Only this
//! crate will know iceoryx2; the cores never depend on it.
#![warn(missing_docs)]

/// Application name used as the prefix of every run-scoped service name.
pub const APPLICATION: &str = "bikeloop";
