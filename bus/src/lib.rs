//! bikeloop's wire messages and their iceoryx2 transport. Only this crate knows iceoryx2:
//! the cores (`sim`, `estimator`, `planner`, `controller`) never depend on it, and the node
//! shells in the `shell` crate convert core values to and from these messages.
//!
//! **The protocol is specified in `docs/protocol.md`**: joining a run, the node's life
//! (Ready, Start, heartbeats, Stop), the lockstep contract, every topic with its type,
//! publishers, readers and QoS, and every message's fields (offset, type, unit, frame,
//! sign). Its reference tables are printed from the code by `bikeloop bus schema` (the
//! layouts and topics from this crate, the timeouts from `shell::protocol`; `--format json`
//! also lists each topic's full [`Qos`]), so they are not repeated here.
//!
//! | file | owns |
//! |---|---|
//! | `messages.rs` | the `#[repr(C)]` wire types and [`Message`] |
//! | `wire.rs` | the `wire!` macro that declares them and describes their layout |
//! | `schema.rs` | [`schema`] (every wire type in order), [`layout_hash`], [`Topic::message`] |
//! | `control.rs` | [`ControlKind`] and [`NodeId`], the codes a [`RunControl`] carries |
//! | `code_enum.rs` | the `code_enum!` macro that declares such a code enum as one table |
//! | `validate.rs` | [`Validate`], [`InvalidMessage`] |
//! | `checks.rs` | each message's [`Validate`] rules |
//! | `topic.rs` | [`Topic`], its [`Qos`] (one function for every process), [`run_prefix`], [`run_config`] |
//! | `service.rs` | opening a topic's iceoryx2 services with its QoS |
//! | `run_services.rs` | [`RunServices`]: the launcher creates all of a run's services, with its limits |
//! | `transport.rs` | [`Bus`], [`Publisher`], [`Subscriber`], [`wait_any`], [`TopicCounters`] |
//! | `cleanup.rs` | [`remove_run_resources`], [`remove_stale_runs`], [`leftover_files`], [`alive_nodes`] |
//! | `run_lock.rs` | [`RunLock`]: one run per id, and the [`live_runs`] |
//! | `error.rs` | [`BusError`] |
//!
//! # Using it
//!
//! ```no_run
//! use std::time::Duration;
//! use bus::{Bus, Command, Odometry, Stamp, Topic};
//! # fn main() -> Result<(), bus::BusError> {
//! let bus = Bus::open("run-1", "sim")?;              // one per process
//! let mut odo = bus.publisher::<Odometry>(Topic::Odometry)?;
//! let mut cmd = bus.subscriber::<Command>(Topic::Command)?;
//! let mut m = Odometry::zeroed();
//! m.stamp = Stamp::new(0, 0.0);
//! odo.send(m)?;                                      // sets stamp.seq, wakes subscribers
//! let reply = cmd.recv_timeout(Duration::from_secs(1))?; // sleeps, no busy spin
//! # let _ = reply; Ok(()) }
//! ```
//!
//! # Design points
//!
//! - **Lossless lockstep.** A sample sent before a subscriber exists is lost to it (except
//!   the latched `path`), so a node creates its subscribers first, waits for its inputs'
//!   publishers ([`Subscriber::wait_for_publisher`]) and only then says Ready. In lockstep
//!   at most one sample per topic is in flight, far below the queue length, so nothing is
//!   overwritten: `tests/process.rs` moves 10,000 ticks across two processes with 0 drops.
//! - **Publishers never block.** Every topic has safe overflow on ([`Topic::qos`]): a full
//!   queue overwrites its oldest sample, which the subscriber counts as a `seq` gap
//!   ([`TopicCounters::dropped`]). Every received sample passes [`Validate`] or is counted
//!   as rejected.
//! - **Isolation.** A run id becomes the iceoryx2 prefix `bikeloop_<run_id>_`, so runs
//!   never see each other, and [`remove_run_resources`] can delete what a killed run left
//!   (see `topic.rs` and `cleanup.rs`).
//! - **Signals.** The bus disables iceoryx2's signal handling and builds no `WaitSet`, so
//!   SIGTERM and SIGINT keep their default action (see `transport.rs`).
#![warn(missing_docs)]

mod checks;
mod cleanup;
mod code_enum;
mod control;
mod error;
mod messages;
mod run_lock;
mod run_services;
mod schema;
mod service;
mod topic;
mod transport;
mod validate;
pub mod wire;

pub use cleanup::{
    CleanupReport, alive_nodes, leftover_files, remove_run_resources, remove_stale_runs,
    run_ids_with_files,
};
pub use control::{ControlKind, NodeId};
pub use error::BusError;
pub use messages::{
    Command, LidarScan, MAX_OBSERVATIONS, MAX_SEGMENTS, MAX_WAYPOINTS, Message, MissionStatus,
    Observation, Odometry, Path, PathSegment, PoseEstimate, ReplanRequest, RunControl, SEGMENT_ARC,
    SEGMENT_LINE, Stamp,
};
pub use run_lock::{RunLock, is_live, live_runs, lock_dir, lock_path};
pub use run_services::RunServices;
pub use schema::{layout_hash, schema};
pub use topic::{MAX_RUN_ID_LEN, Qos, Topic, run_config, run_prefix, runs_root};
pub use transport::{Bus, Publisher, Rejection, Subscriber, TopicCounters, Wakeable, wait_any};
pub use validate::{InvalidMessage, Validate};

/// Application name: the start of every run's iceoryx2 prefix (`bikeloop_<run_id>_`).
pub const APPLICATION: &str = "bikeloop";
