//! bikeloop's message types and their iceoryx2 transport. Only this crate knows iceoryx2:
//! the cores (`sim`, `estimator`, `planner`, `controller`) never depend on it, and the node
//! shells in the root package convert core types to and from these messages.
//!
//! | file | owns |
//! |---|---|
//! | `messages.rs` | the `#[repr(C)]` wire types, [`Validate`], [`Message`] |
//! | `topic.rs` | [`Topic`], its [`Qos`] (one function for every process), [`run_config`] |
//! | `transport.rs` | [`Bus`], [`Publisher`], [`Subscriber`], [`wait_any`], [`TopicCounters`] |
//! | `cleanup.rs` | [`remove_run_resources`], [`leftover_files`] |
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
//! # Ready handshake (lossless lockstep)
//!
//! A sample sent before a subscriber exists is lost to it (except the Path history), and
//! a notification sent before a listener exists is lost too. So every node, in order:
//! 1. opens its [`Bus`] and creates **all its subscribers**, then its publishers;
//! 2. for every input topic, [`Subscriber::wait_for_publisher`] (this also
//!    [`attach`](Subscriber::attach)es);
//! 3. publishes `RunControl { kind: Ready, node: <itself> }`.
//!
//! The launcher creates its RunControl subscriber before spawning anyone, waits for Ready
//! from every node, then publishes Start; nobody publishes data before Start. In lockstep at
//! most one sample per topic is in flight, far below the queue length of 16, so nothing is
//! ever overwritten: `tests/process.rs` moves 10,000 ticks across two processes with 0 drops.
//! A node that dies is detected by the launcher (it is the parent process) and announced with
//! a `RunControl` Stop; a node waits for its input *or* RunControl with [`wait_any`].
//!
//! # Quality of service ([`Topic::qos`])
//!
//! | topic (service name) | history | queue | safe overflow | max pub / sub |
//! |---|---|---|---|---|
//! | `odometry`, `lidar_scan`, `pose_estimate`, `command`, `ground_truth` | 0 | 16 | yes | 2 / 8 |
//! | `path` | 1 (latched) | 4 | yes | 2 / 8 |
//! | `run_control` | 0 | 64 | yes | 8 / 8 |
//!
//! Safe overflow everywhere: a publisher **never blocks**. `RetryUntilDelivered` would hang
//! the sim on a dead or stuck subscriber; with safe overflow a full queue overwrites its
//! oldest sample, which the subscriber sees as a `seq` gap ([`TopicCounters::dropped`]), and
//! a slow reader in real-time mode gets the newest data. Each topic also has an event service
//! of the same name (iceoryx2 defaults) that publishers notify after every send. Subscribers
//! take the service's queue length, a borrow limit of 2 (they copy samples out at once).
//!
//! # Isolation
//!
//! Run id `R` (1 to 32 characters of `[A-Za-z0-9-]`) becomes the iceoryx2 prefix
//! `bikeloop_R_`; every file of the run starts with it:
//! `/dev/shm/bikeloop_R_<hash>_<id>.{data,dynamic,connection,event_mgmt}`,
//! `/dev/shm/bikeloop_R_<hash>_node.0_10_0.global_mgmt` (stays after a clean exit),
//! `/tmp/iceoryx2/services/bikeloop_R_<hash>.service`, `/tmp/iceoryx2/bikeloop_R_<id>.event`
//! (sockets), `/tmp/iceoryx2/nodes/bikeloop_R_<id>.node_monitor*` and
//! `/tmp/iceoryx2/nodes/<id>/bikeloop_R_*`. `_` is not allowed in run ids so that no
//! prefix is a prefix of another. The configuration is iceoryx2's built-in default plus the
//! prefix; `iceoryx2.toml` files are ignored so that all processes agree.
//!
//! # Signals
//!
//! The node uses `SignalHandlingMode::Disabled` and the bus builds no iceoryx2 `WaitSet`
//! ([`wait_any`] uses `ppoll` on the listener sockets): SIGTERM and SIGINT keep their default
//! action (tested: a node waiting in [`wait_any`] dies of SIGTERM). A `WaitSet` in iceoryx2's
//! default mode would only record the signal and the process would go on (checked by hand:
//! the same test then fails).
//! The launcher should stop nodes with a `RunControl` Stop and use SIGKILL as the last resort;
//! [`remove_run_resources`] then removes what the killed processes left.
//!
//! # Message layouts
//!
//! All types are `#[repr(C)]`, aligned to 8 bytes, without implicit padding, little-endian
//! (x86-64 / aarch64), and identified across processes and languages by their iceoryx2
//! `type_name` (plus size and alignment). Offsets and sizes are in bytes and checked at
//! compile time. Counts say how many array entries are valid; the rest is ignored.
//! Every message starts with a [`Stamp`]:
//!
//! **`Stamp`** (24, embedded): 0 `tick: u64` (sim physics tick) · 8 `sim_time_s: f64` ·
//! 16 `seq: u64` (per publisher, from 0; gaps = drops).
//!
//! **`bikeloop::Odometry/v1`** (48)
//!
//! | offset | field | type |
//! |---|---|---|
//! | 0 | stamp | Stamp |
//! | 24 | v_mps | f64 |
//! | 32 | omega_radps | f64 |
//! | 40 | scan_follows | u32 (1 = a LidarScan of the same tick was published just before) |
//! | 44 | _pad | u32 |
//!
//! **`bikeloop::LidarScan/v1`** (4920)
//!
//! | offset | field | type |
//! |---|---|---|
//! | 0 | stamp | Stamp |
//! | 24 | n_observations | u32 (<= 32) |
//! | 28 | n_beams | u32 (<= 1024) |
//! | 32 | angle_min_rad | f64 |
//! | 40 | angle_increment_rad | f64 |
//! | 48 | max_range_m | f64 |
//! | 56 | observations | 32 x Observation (24 each): 0 landmark_id u32 · 4 _pad u32 · 8 range_m f64 · 16 bearing_rad f64 |
//! | 824 | beams_m | 1024 x f32 (recording only; +inf = no return) |
//!
//! **`bikeloop::PoseEstimate/v2`** (176)
//!
//! | offset | field | type |
//! |---|---|---|
//! | 0 | stamp | Stamp |
//! | 24 / 32 / 40 | x_m / y_m / heading_rad | f64 |
//! | 48 | covariance | 9 x f64, row-major 3x3 over (x, y, heading) |
//! | 120 / 128 / 136 | updates / gated / rejected_invalid | u64 (cumulative) |
//! | 144 | nis_sum | f64 |
//! | 152 | nis_count | u64 |
//! | 160 / 168 | reinitialisations / divergences | u64 (cumulative; new in v2) |
//!
//! **`bikeloop::Path/v1`** (7464)
//!
//! | offset | field | type |
//! |---|---|---|
//! | 0 | stamp | Stamp |
//! | 24 | version | u64 |
//! | 32 | n_segments | u32 (<= 128) |
//! | 36 | n_waypoints | u32 (<= 32) |
//! | 40 | segments | 128 x PathSegment (56 each): 0 kind u32 (0 line, 1 arc) · 4 _pad u32 · 8 a: 6 x f64 |
//! | 7208 | waypoint_s_m | 32 x f64 |
//!
//! `a` of a line: start x, start y, end x, end y, 0, 0; of an arc: centre x, centre y,
//! radius_m, start_angle_rad, sweep_rad (> 0 counter-clockwise), 0.
//!
//! **`bikeloop::Command/v1`** (80)
//!
//! | offset | field | type |
//! |---|---|---|
//! | 0 | stamp | Stamp (tick = the tick the command answers) |
//! | 24 / 32 | v_mps / omega_radps | f64 |
//! | 40 / 48 | target_x_m / target_y_m | f64 |
//! | 56 / 64 | cross_track_m / progress_m | f64 |
//! | 72 | segment_idx | u32 (< 128) |
//! | 76 | finished | u32 (0 / 1) |
//!
//! **`bikeloop::GroundTruth/v1`** (120), recording and metrics only
//!
//! | offset | field | type |
//! |---|---|---|
//! | 0 | stamp | Stamp |
//! | 24 / 32 / 40 | x_m / y_m / heading_rad | f64 |
//! | 48 / 56 / 64 | vx_mps / vy_mps / yaw_rate_radps | f64 |
//! | 72 | slip_ratio | 2 x f64 (front, rear) |
//! | 88 | slip_angle_rad | 2 x f64 |
//! | 104 | mu | 2 x f64 |
//!
//! **`bikeloop::RunControl/v1`** (48)
//!
//! | offset | field | type |
//! |---|---|---|
//! | 0 | stamp | Stamp |
//! | 24 | kind | u32: 1 Ready, 2 Start, 3 Stop, 4 Heartbeat, 5 Finished, 6 ReplanRequest |
//! | 28 | node | u32: 0 Launcher, 1 Sim, 2 Estimator, 3 Planner, 4 Controller, 5 External |
//! | 32 | code | i32 |
//! | 36 | _pad | u32 |
//! | 40 | value | u64 |
//!
//! A Python reader uses `ctypes.Structure` with the same fields in the same order
//! (`c_uint64`, `c_double`, `c_uint32`, `c_int32`, `c_float`, nested structures and arrays),
//! a `type_name()` static method returning the name above, the iceoryx2 prefix from
//! [`run_prefix`], and opens (does not create) the services.
#![warn(missing_docs)]

mod cleanup;
mod control;
mod error;
mod messages;
mod topic;
mod transport;
mod validate;
pub mod wire;

pub use cleanup::{CleanupReport, alive_nodes, leftover_files, remove_run_resources};
pub use control::{ControlKind, NodeId};
pub use error::BusError;
pub use messages::{
    Command, LidarScan, MAX_OBSERVATIONS, MAX_SEGMENTS, MAX_WAYPOINTS, Message, Observation,
    Odometry, Path, PathSegment, PoseEstimate, ReplanRequest, RunControl, SEGMENT_ARC,
    SEGMENT_LINE, Stamp,
};
pub use topic::{MAX_RUN_ID_LEN, Qos, Topic, run_config, run_prefix};
pub use transport::{Bus, Publisher, Rejection, Subscriber, TopicCounters, Wakeable, wait_any};
pub use validate::{InvalidMessage, Validate};
pub use wire::{layout_hash, schema};

/// Application name: the start of every run's iceoryx2 prefix (`bikeloop_<run_id>_`).
pub const APPLICATION: &str = "bikeloop";
