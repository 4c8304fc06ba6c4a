//! The multi-process launcher: spawns one process per node from this executable, waits
//! until all are ready, supervises them, and stops the run cleanly when one dies.

pub mod cpu_placement;
mod error;
pub mod launcher;
mod nodes;
pub mod supervisor;
mod watch;
