//! The mode-independent core of a bikeloop run: everything a run computes, without the bus,
//! the recorder or the clock.
//!
//! - [`scenario`]: the scenario file, composed of the member crates' sections.
//! - [`node`]: what each node does at one control tick.
//! - [`scoring`]: the figures of a run, from the values the nodes exchange.
//! - [`fault`]: the fault schedule applied to a run, the same in both modes.
//! - [`mission`]: the whole mission in one process, in lockstep (the nodes composed).
//! - [`observer`]: what a run shows to its recorder, node by node.
//! - [`preflight`]: every check a run makes before it starts, in one place.
//!
//! The node processes (`shell`) and the in-process mission call the very same node steps,
//! so both run modes compute bit-identical runs. Nothing here reads the clock, and the only
//! IO is [`scenario::Scenario::load_or_seed`] reading the scenario file it is given.
#![warn(missing_docs)]

pub mod fault;
pub mod mission;
pub mod node;
pub mod observer;
pub mod outside_nodes;
pub mod preflight;
pub mod scenario;
pub mod scoring;
