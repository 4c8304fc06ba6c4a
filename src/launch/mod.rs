//! The multi-process launcher: spawns one process per node from this executable, waits
//! until all are ready, supervises them, and stops the run cleanly when one dies.

pub mod launcher;
pub mod supervisor;
mod watch;
