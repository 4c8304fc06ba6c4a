//! The multi-process launcher: takes the run id, starts one process per node (the
//! built-in ones, your programs, or waits for yours), waits until all are ready,
//! supervises them, and ends the run in order however it ends.
//!
//! | file | owns |
//! |---|---|
//! | `launcher.rs` | [`launcher::run_multi_process`]: the run from its lock to its cleanup |
//! | `spawn.rs` | who takes each role, the command and environment that start it, its log |
//! | `handshake.rs` | every node Ready, then Start; who is at fault when one is missing |
//! | `watch.rs` | the run's control traffic, heartbeats, and what counts as a node failing |
//! | `ending.rs` | Stop, grace, the reports read back, the merge |
//! | `options.rs`, `outcome.rs` | [`launcher::LaunchOptions`]; [`launcher::LaunchOutcome`] with [`launcher::RunEnd`] |
//! | `supervisor.rs` | child processes: process groups, reapers, exit times, kill |
//! | `nodes.rs` | the roles in start order |
//! | `cpu_placement.rs` | the bench's CPU-pinning experiment |

pub mod cpu_placement;
mod ending;
mod handshake;
pub mod launcher;
mod nodes;
mod options;
mod outcome;
mod spawn;
pub mod supervisor;
mod watch;
