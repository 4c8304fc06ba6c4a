//! The bus around each node's step: what turns `runtime`'s node logic into a process of a
//! multi-process run, and what an outside Rust node uses to take a built-in node's place.
//!
//! | file | owns |
//! |---|---|
//! | `protocol.rs` | the protocol's version, timeouts and periods, [`StopReason`] |
//! | `contract.rs` | the whole protocol as data for outside programs (`bikeloop bus schema`) |
//! | `session.rs` | [`Session`]: handshake, Start, lockstep waits, heartbeats, Stop, process faults |
//! | `join.rs` | waiting for a run that is not live yet, and saying so |
//! | `stamps.rs` | [`StampRules`]: what a receiver expects of its inputs' stamps |
//! | `sim.rs`, `estimator.rs`, `controller.rs`, `planner.rs` | one process loop per role |
//! | `convert.rs` | node values <-> bus messages, bit for bit |
//! | `report.rs` | [`NodeReport`], what a node tells the launcher at its end |
//!
//! It knows iceoryx2 only through `bus`, and nothing of the recorder: a loop shows what it
//! does to a `runtime::observer::Observer`.
#![warn(missing_docs)]

pub mod contract;
mod controller;
pub mod convert;
mod estimator;
mod join;
mod planner;
pub mod protocol;
pub mod report;
mod session;
mod sim;
pub mod stamps;

pub use controller::serve_controller;
pub use estimator::serve_estimator;
pub use planner::serve_planner;
pub use protocol::StopReason;
pub use report::{NodeReport, PortCounters, RealtimeStats, SimVerdict};
pub use session::{Attach, Session, Waited};
pub use sim::{serve_sim, serve_sim_realtime};
pub use stamps::StampRules;
