//! [`LaunchError`]: how a multi-process run fails, for the launcher that returns it and the
//! watch that decides it.

/// Why a multi-process run failed.
#[derive(Debug, thiserror::Error)]
pub enum LaunchError {
    /// A node exited, was killed, stopped answering or broke the protocol before the run
    /// ended.
    #[error("node {node} {how}; the run was stopped")]
    NodeDied {
        /// The node ("external controller" for one the user started).
        node: String,
        /// What happened to it.
        how: String,
    },
    /// SIGINT or SIGTERM reached the launcher.
    #[error("interrupted; the run was stopped and its nodes ended")]
    Interrupted,
}
