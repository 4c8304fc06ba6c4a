//! The `bikeloop` library: what the command line and the benchmarks share.
//!
//! - [`scenario`]: the scenario file, composed of the member crates' sections.
//! - [`node`]: what each node does at one control tick, without the bus.
//! - [`scoring`]: the figures of a run, from the values the nodes exchange.
//! - [`convert`]: node values <-> bus messages, bit for bit.
//! - [`fault`]: the fault schedule applied to a run, the same in both modes.
//! - [`mission`]: the whole mission in one process, in lockstep (the nodes composed).
//! - [`sweep`]: parameter sweeps: the run grid, rows, aggregates, consistency tests, the plot.
//!
//! The binary (`src/main.rs`, `src/cli.rs`, `src/cmd/`) parses flags, calls these and
//! writes files. Nothing here reads the clock or does IO.
#![warn(missing_docs)]

pub mod convert;
pub mod fault;
pub mod mission;
pub mod node;
pub mod scenario;
pub mod scoring;
pub mod sweep;
