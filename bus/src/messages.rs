//! The wire types of bikeloop: every message that crosses a process boundary, its
//! [`Validate`] rules and the [`Message`] trait that ties a type to its default [`Topic`].
//!
//! Every type is `#[repr(C)]`, 8-byte aligned, without implicit padding (explicit `_pad`
//! fields instead), made only of `u32`/`i32`/`u64`/`f32`/`f64` and fixed-size arrays of
//! them, so that *every* bit pattern is a valid value: a buggy or foreign writer (Python
//! ctypes, a C program) can produce wrong numbers but never undefined behaviour. Enumerations
//! are carried as raw `u32` codes and decoded with checked helpers. The byte layouts are
//! documented in the crate docs and enforced at compile time by `assert_layout!` below: a
//! layout change that forgets to update the offsets does not compile, and must also bump
//! the `/vN` suffix of the type's `type_name` (iceoryx2 matches types by that name, size
//! and alignment only, never by fields).
//!
//! Numbers are `f64`, so the multi-process run hands the cores the very same bits as the
//! in-process run.
//!
//! This file deliberately knows nothing of the transport (see `transport.rs`) nor of the
//! core types (`sim`, `estimator`, `planner`, `controller`): converting between those and
//! these messages is the node shells' job.

use core::fmt::Debug;
use core::mem::{offset_of, size_of};

use iceoryx2::prelude::ZeroCopySend;

use crate::topic::Topic;

/// Capacity of [`LidarScan::observations`].
pub const MAX_OBSERVATIONS: usize = 32;
/// Capacity of [`Path::segments`].
pub const MAX_SEGMENTS: usize = 128;
/// Capacity of [`Path::waypoint_s_m`].
pub const MAX_WAYPOINTS: usize = 32;

/// A bikeloop message: a plain-old-data type with a [`Stamp`] first, published on
/// [`Message::TOPIC`] by default.
pub trait Message: Debug + Copy + ZeroCopySend + Validate + 'static {
    /// The topic this type is normally published on.
    const TOPIC: Topic;
    /// The stamp every message starts with.
    fn stamp(&self) -> &Stamp;
    /// Mutable access to the stamp (the publisher sets `seq`).
    fn stamp_mut(&mut self) -> &mut Stamp;
}

/// Checks a received message before it may reach a core.
///
/// Rules: every `f64` is finite; every count is within its array bound (only the first
/// `count` entries of an array are checked, the rest is ignored); every enum code and
/// 0/1 flag is known. `_pad` fields are ignored.
pub trait Validate {
    /// `Ok(())` if the message may be handed to a core, otherwise the first violation.
    fn validate(&self) -> Result<(), InvalidMessage>;
}

/// Why a message failed [`Validate::validate`]. Field paths are written like
/// `LidarScan.observations[3].range_m`.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum InvalidMessage {
    /// A number the cores use is NaN or infinite.
    #[error("{message}.{field} must be finite (got {value})")]
    NonFinite {
        /// The message type, e.g. `"PoseEstimate"`.
        message: &'static str,
        /// The field path inside the message.
        field: String,
        /// The offending value.
        value: f64,
    },
    /// A count exceeds the capacity of the array it counts.
    #[error("{message}.{field} must be <= {max} (got {value})")]
    CountOutOfRange {
        /// The message type.
        message: &'static str,
        /// The count field.
        field: &'static str,
        /// The offending count.
        value: u64,
        /// The array capacity.
        max: u64,
    },
    /// An enum code or flag has a value outside its known set.
    #[error("{message}.{field} has unknown code {value} (allowed: {allowed})")]
    UnknownCode {
        /// The message type.
        message: &'static str,
        /// The code field.
        field: String,
        /// The offending code.
        value: i64,
        /// The allowed codes, for the error text.
        allowed: &'static str,
    },
}

/// The header of every message.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("bikeloop::Stamp/v1")]
pub struct Stamp {
    /// Sim physics tick the message refers to.
    pub tick: u64,
    /// Sim time of that tick [s].
    pub sim_time_s: f64,
    /// Per-publisher sequence number, starting at 0; set by `Publisher::send`.
    /// Gaps at a subscriber are counted as drops.
    pub seq: u64,
}

impl Stamp {
    /// A stamp for `tick` at `sim_time_s`, with `seq` 0 (the publisher sets it).
    pub const fn new(tick: u64, sim_time_s: f64) -> Self {
        Self {
            tick,
            sim_time_s,
            seq: 0,
        }
    }

    /// All fields zero.
    pub const fn zeroed() -> Self {
        Self::new(0, 0.0)
    }
}

/// Wheel odometry: measured forward speed and yaw rate.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("bikeloop::Odometry/v1")]
pub struct Odometry {
    /// Header.
    pub stamp: Stamp,
    /// Forward speed [m/s].
    pub v_mps: f64,
    /// Yaw rate [rad/s].
    pub omega_radps: f64,
    /// 1 = a [`LidarScan`] with the same tick was published just before this message, 0 = none.
    pub scan_follows: u32,
    /// Padding, write 0.
    pub _pad: u32,
}

/// One landmark observation in the robot frame.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("bikeloop::Observation/v1")]
pub struct Observation {
    /// Landmark identifier (index into the scenario's landmark list).
    pub landmark_id: u32,
    /// Padding, write 0.
    pub _pad: u32,
    /// Measured range [m].
    pub range_m: f64,
    /// Measured bearing [rad], robot frame, counter-clockwise from the heading.
    pub bearing_rad: f64,
}

/// A lidar scan: the landmark observations the estimator uses. (The raw beams stay in the
/// sim, which records them; v1 carried them, unused, at 4.9 KB a scan.)
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("bikeloop::LidarScan/v2")]
pub struct LidarScan {
    /// Header.
    pub stamp: Stamp,
    /// Number of valid entries in `observations` (<= [`MAX_OBSERVATIONS`]).
    pub n_observations: u32,
    /// Padding, write 0.
    pub _pad: u32,
    /// Landmark observations, in the sim's order; entries past `n_observations` are ignored.
    pub observations: [Observation; MAX_OBSERVATIONS],
}

/// The estimator's pose estimate with its covariance and cumulative counters.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("bikeloop::PoseEstimate/v2")]
pub struct PoseEstimate {
    /// Header.
    pub stamp: Stamp,
    /// Estimated x [m], world frame.
    pub x_m: f64,
    /// Estimated y [m], world frame.
    pub y_m: f64,
    /// Estimated heading [rad], world frame.
    pub heading_rad: f64,
    /// Covariance of (x, y, heading), row-major 3x3.
    pub covariance: [f64; 9],
    /// Accepted landmark updates so far.
    pub updates: u64,
    /// Observations rejected by the chi-square gate so far.
    pub gated: u64,
    /// Observations rejected as invalid so far.
    pub rejected_invalid: u64,
    /// Sum of the normalised innovation squared of accepted updates.
    pub nis_sum: f64,
    /// Number of terms in `nis_sum`.
    pub nis_count: u64,
    /// Times the estimator re-initialised itself from the lidar after a divergence.
    pub reinitialisations: u64,
    /// Times the estimator declared itself diverged (NIS persistently out of bounds).
    pub divergences: u64,
}

/// [`PathSegment::kind`] of a straight line.
pub const SEGMENT_LINE: u32 = 0;
/// [`PathSegment::kind`] of a circular arc.
pub const SEGMENT_ARC: u32 = 1;

/// One segment of a [`Path`].
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("bikeloop::PathSegment/v1")]
pub struct PathSegment {
    /// [`SEGMENT_LINE`] or [`SEGMENT_ARC`].
    pub kind: u32,
    /// Padding, write 0.
    pub _pad: u32,
    /// Line: start x, start y, end x, end y [m], 0, 0.
    /// Arc: centre x, centre y, radius [m], start angle [rad], sweep [rad] (> 0 counter-clockwise), 0.
    pub a: [f64; 6],
}

/// The planned path (latched: a late subscriber receives the last one).
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("bikeloop::Path/v1")]
pub struct Path {
    /// Header.
    pub stamp: Stamp,
    /// Plan version, incremented by every re-plan.
    pub version: u64,
    /// Number of valid entries in `segments` (<= [`MAX_SEGMENTS`]).
    pub n_segments: u32,
    /// Number of valid entries in `waypoint_s_m` (<= [`MAX_WAYPOINTS`]).
    pub n_waypoints: u32,
    /// Segments in path order; entries past `n_segments` are ignored.
    pub segments: [PathSegment; MAX_SEGMENTS],
    /// Arc length [m] from the path start at which each mission waypoint is reached.
    pub waypoint_s_m: [f64; MAX_WAYPOINTS],
}

/// The controller's command and its tracking state.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("bikeloop::Command/v1")]
pub struct Command {
    /// Header; `stamp.tick` is the tick of the estimate the command answers.
    pub stamp: Stamp,
    /// Commanded forward speed [m/s].
    pub v_mps: f64,
    /// Commanded yaw rate [rad/s].
    pub omega_radps: f64,
    /// Current target point x [m], world frame.
    pub target_x_m: f64,
    /// Current target point y [m], world frame.
    pub target_y_m: f64,
    /// Signed cross-track error [m].
    pub cross_track_m: f64,
    /// Progress along the path [m].
    pub progress_m: f64,
    /// Index of the segment being followed (< [`MAX_SEGMENTS`]).
    pub segment_idx: u32,
    /// 1 = the end of the path is reached, 0 = not yet.
    pub finished: u32,
}

/// The controller asks the planner for a new path from a pose through the mission
/// waypoints not reached yet. The planner answers with a [`Path`] whose `stamp.tick` is
/// this request's and whose `version` is one more than the last.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("bikeloop::ReplanRequest/v1")]
pub struct ReplanRequest {
    /// Header; `tick` and `sim_time_s` are those of the estimate the re-plan starts from.
    pub stamp: Stamp,
    /// Start of the new path: x [m], world frame.
    pub x_m: f64,
    /// Start of the new path: y [m], world frame.
    pub y_m: f64,
    /// Start heading [rad], world frame, counter-clockwise from the x axis.
    pub heading_rad: f64,
    /// Index (0-based) of the first mission waypoint the new path must pass.
    pub next_waypoint: u32,
    /// Padding, write 0.
    pub _pad: u32,
}

/// What a [`RunControl`] message says.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[repr(u32)]
pub enum ControlKind {
    /// A node has created all its ports and is ready for tick 0.
    Ready = 1,
    /// The launcher starts the run (all nodes were ready).
    Start = 2,
    /// Stop now and exit cleanly (`code` may carry a reason).
    Stop = 3,
    /// Liveness beat (`value` = a counter).
    Heartbeat = 4,
    /// The sim ended the run (`code` = the end reason, `value` = the trajectory hash).
    Finished = 5,
}

/// Which process a [`RunControl`] message comes from (or is about).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[repr(u32)]
pub enum NodeId {
    /// The supervising `bikeloop run` process.
    Launcher = 0,
    /// The simulator.
    Sim = 1,
    /// The estimator.
    Estimator = 2,
    /// The planner.
    Planner = 3,
    /// The controller.
    Controller = 4,
}

/// Run supervision: ready/start/stop handshakes, heartbeats, the end of the run.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("bikeloop::RunControl/v2")]
pub struct RunControl {
    /// Header.
    pub stamp: Stamp,
    /// A [`ControlKind`] code.
    pub kind: u32,
    /// A [`NodeId`] code: the sender (or, for a launcher's Stop, the node it is about).
    pub node: u32,
    /// Kind-specific code (exit status, reason).
    pub code: i32,
    /// Padding, write 0.
    pub _pad: u32,
    /// Kind-specific value (heartbeat counter, path version).
    pub value: u64,
}

impl ControlKind {
    /// Every kind, in code order.
    pub const ALL: [ControlKind; 5] = [
        ControlKind::Ready,
        ControlKind::Start,
        ControlKind::Stop,
        ControlKind::Heartbeat,
        ControlKind::Finished,
    ];

    /// The wire code.
    pub const fn code(self) -> u32 {
        self as u32
    }

    /// The kind of a wire code, `None` if unknown.
    pub fn from_code(code: u32) -> Option<Self> {
        Self::ALL.into_iter().find(|k| k.code() == code)
    }
}

impl NodeId {
    /// Every node id, in code order.
    pub const ALL: [NodeId; 5] = [
        NodeId::Launcher,
        NodeId::Sim,
        NodeId::Estimator,
        NodeId::Planner,
        NodeId::Controller,
    ];

    /// The wire code.
    pub const fn code(self) -> u32 {
        self as u32
    }

    /// The node of a wire code, `None` if unknown.
    pub fn from_code(code: u32) -> Option<Self> {
        Self::ALL.into_iter().find(|n| n.code() == code)
    }

    /// Lower-case name, as used for node names and logs (`"sim"`, `"estimator"`, ...).
    pub const fn name(self) -> &'static str {
        match self {
            NodeId::Launcher => "launcher",
            NodeId::Sim => "sim",
            NodeId::Estimator => "estimator",
            NodeId::Planner => "planner",
            NodeId::Controller => "controller",
        }
    }
}

impl TryFrom<u32> for ControlKind {
    type Error = InvalidMessage;
    fn try_from(code: u32) -> Result<Self, InvalidMessage> {
        Self::from_code(code).ok_or_else(|| unknown_code("kind", code, CONTROL_KINDS))
    }
}

impl TryFrom<u32> for NodeId {
    type Error = InvalidMessage;
    fn try_from(code: u32) -> Result<Self, InvalidMessage> {
        Self::from_code(code).ok_or_else(|| unknown_code("node", code, NODE_IDS))
    }
}

const CONTROL_KINDS: &str = "1 Ready, 2 Start, 3 Stop, 4 Heartbeat, 5 Finished";
const NODE_IDS: &str = "0 Launcher, 1 Sim, 2 Estimator, 3 Planner, 4 Controller";

fn unknown_code(field: &str, code: u32, allowed: &'static str) -> InvalidMessage {
    InvalidMessage::UnknownCode {
        message: "RunControl",
        field: field.to_owned(),
        value: i64::from(code),
        allowed,
    }
}

impl RunControl {
    /// A control message with a zero stamp (set `stamp` if the tick matters).
    pub const fn new(kind: ControlKind, node: NodeId, code: i32, value: u64) -> Self {
        Self {
            stamp: Stamp::zeroed(),
            kind: kind.code(),
            node: node.code(),
            code,
            _pad: 0,
            value,
        }
    }

    /// The decoded [`ControlKind`]; unknown codes are an [`InvalidMessage`].
    pub fn control_kind(&self) -> Result<ControlKind, InvalidMessage> {
        ControlKind::try_from(self.kind)
    }

    /// The decoded [`NodeId`]; unknown codes are an [`InvalidMessage`].
    pub fn node_id(&self) -> Result<NodeId, InvalidMessage> {
        NodeId::try_from(self.node)
    }

    /// All fields zero (kind 0 is not a valid kind: fill it in).
    pub const fn zeroed() -> Self {
        Self {
            stamp: Stamp::zeroed(),
            kind: 0,
            node: 0,
            code: 0,
            _pad: 0,
            value: 0,
        }
    }
}

impl Odometry {
    /// All fields zero.
    pub const fn zeroed() -> Self {
        Self {
            stamp: Stamp::zeroed(),
            v_mps: 0.0,
            omega_radps: 0.0,
            scan_follows: 0,
            _pad: 0,
        }
    }
}

impl Observation {
    /// All fields zero.
    pub const fn zeroed() -> Self {
        Self {
            landmark_id: 0,
            _pad: 0,
            range_m: 0.0,
            bearing_rad: 0.0,
        }
    }
}

impl LidarScan {
    /// All fields zero (no observations).
    pub const fn zeroed() -> Self {
        Self {
            stamp: Stamp::zeroed(),
            n_observations: 0,
            _pad: 0,
            observations: [Observation::zeroed(); MAX_OBSERVATIONS],
        }
    }

    /// The valid observations (`n_observations` clamped to the capacity).
    pub fn observations(&self) -> &[Observation] {
        &self.observations[..clamp_count(self.n_observations, MAX_OBSERVATIONS)]
    }
}

impl PoseEstimate {
    /// All fields zero.
    pub const fn zeroed() -> Self {
        Self {
            stamp: Stamp::zeroed(),
            x_m: 0.0,
            y_m: 0.0,
            heading_rad: 0.0,
            covariance: [0.0; 9],
            updates: 0,
            gated: 0,
            rejected_invalid: 0,
            nis_sum: 0.0,
            nis_count: 0,
            reinitialisations: 0,
            divergences: 0,
        }
    }
}

impl PathSegment {
    /// All fields zero (a degenerate line at the origin).
    pub const fn zeroed() -> Self {
        Self {
            kind: SEGMENT_LINE,
            _pad: 0,
            a: [0.0; 6],
        }
    }
}

impl Path {
    /// All fields zero (no segments, no waypoints).
    pub const fn zeroed() -> Self {
        Self {
            stamp: Stamp::zeroed(),
            version: 0,
            n_segments: 0,
            n_waypoints: 0,
            segments: [PathSegment::zeroed(); MAX_SEGMENTS],
            waypoint_s_m: [0.0; MAX_WAYPOINTS],
        }
    }

    /// The valid segments (`n_segments` clamped to the capacity).
    pub fn segments(&self) -> &[PathSegment] {
        &self.segments[..clamp_count(self.n_segments, MAX_SEGMENTS)]
    }

    /// The valid waypoint arc lengths (`n_waypoints` clamped to the capacity).
    pub fn waypoints_s_m(&self) -> &[f64] {
        &self.waypoint_s_m[..clamp_count(self.n_waypoints, MAX_WAYPOINTS)]
    }
}

impl Command {
    /// All fields zero.
    pub const fn zeroed() -> Self {
        Self {
            stamp: Stamp::zeroed(),
            v_mps: 0.0,
            omega_radps: 0.0,
            target_x_m: 0.0,
            target_y_m: 0.0,
            cross_track_m: 0.0,
            progress_m: 0.0,
            segment_idx: 0,
            finished: 0,
        }
    }
}

impl ReplanRequest {
    /// All fields zero.
    pub const fn zeroed() -> Self {
        Self {
            stamp: Stamp::zeroed(),
            x_m: 0.0,
            y_m: 0.0,
            heading_rad: 0.0,
            next_waypoint: 0,
            _pad: 0,
        }
    }
}

// ---------------------------------------------------------------------------------------
// Validation
// ---------------------------------------------------------------------------------------

impl Validate for Stamp {
    fn validate(&self) -> Result<(), InvalidMessage> {
        Check("Stamp").finite("sim_time_s", self.sim_time_s)
    }
}

impl Validate for Odometry {
    fn validate(&self) -> Result<(), InvalidMessage> {
        let c = Check("Odometry");
        c.stamp(&self.stamp)?;
        c.finite("v_mps", self.v_mps)?;
        c.finite("omega_radps", self.omega_radps)?;
        c.flag("scan_follows", self.scan_follows)
    }
}

impl Validate for LidarScan {
    fn validate(&self) -> Result<(), InvalidMessage> {
        let c = Check("LidarScan");
        c.stamp(&self.stamp)?;
        c.count("n_observations", self.n_observations, MAX_OBSERVATIONS)?;
        for (i, o) in self.observations().iter().enumerate() {
            c.finite_with(|| format!("observations[{i}].range_m"), o.range_m)?;
            c.finite_with(|| format!("observations[{i}].bearing_rad"), o.bearing_rad)?;
        }
        Ok(())
    }
}

impl Validate for PoseEstimate {
    fn validate(&self) -> Result<(), InvalidMessage> {
        let c = Check("PoseEstimate");
        c.stamp(&self.stamp)?;
        c.finite("x_m", self.x_m)?;
        c.finite("y_m", self.y_m)?;
        c.finite("heading_rad", self.heading_rad)?;
        for (i, &p) in self.covariance.iter().enumerate() {
            c.finite_with(|| format!("covariance[{i}]"), p)?;
        }
        c.finite("nis_sum", self.nis_sum)
    }
}

impl Validate for Path {
    fn validate(&self) -> Result<(), InvalidMessage> {
        let c = Check("Path");
        c.stamp(&self.stamp)?;
        c.count("n_segments", self.n_segments, MAX_SEGMENTS)?;
        c.count("n_waypoints", self.n_waypoints, MAX_WAYPOINTS)?;
        for (i, s) in self.segments().iter().enumerate() {
            if s.kind != SEGMENT_LINE && s.kind != SEGMENT_ARC {
                return Err(InvalidMessage::UnknownCode {
                    message: c.0,
                    field: format!("segments[{i}].kind"),
                    value: i64::from(s.kind),
                    allowed: "0 line, 1 arc",
                });
            }
            for (j, &a) in s.a.iter().enumerate() {
                c.finite_with(|| format!("segments[{i}].a[{j}]"), a)?;
            }
        }
        for (i, &s) in self.waypoints_s_m().iter().enumerate() {
            c.finite_with(|| format!("waypoint_s_m[{i}]"), s)?;
        }
        Ok(())
    }
}

impl Validate for Command {
    fn validate(&self) -> Result<(), InvalidMessage> {
        let c = Check("Command");
        c.stamp(&self.stamp)?;
        c.finite("v_mps", self.v_mps)?;
        c.finite("omega_radps", self.omega_radps)?;
        c.finite("target_x_m", self.target_x_m)?;
        c.finite("target_y_m", self.target_y_m)?;
        c.finite("cross_track_m", self.cross_track_m)?;
        c.finite("progress_m", self.progress_m)?;
        if self.segment_idx as usize >= MAX_SEGMENTS {
            return Err(InvalidMessage::CountOutOfRange {
                message: c.0,
                field: "segment_idx",
                value: u64::from(self.segment_idx),
                max: MAX_SEGMENTS as u64 - 1,
            });
        }
        c.flag("finished", self.finished)
    }
}

impl Validate for ReplanRequest {
    fn validate(&self) -> Result<(), InvalidMessage> {
        let c = Check("ReplanRequest");
        c.stamp(&self.stamp)?;
        c.finite("x_m", self.x_m)?;
        c.finite("y_m", self.y_m)?;
        c.finite("heading_rad", self.heading_rad)?;
        c.count("next_waypoint", self.next_waypoint, MAX_WAYPOINTS - 1)
    }
}

impl Validate for RunControl {
    fn validate(&self) -> Result<(), InvalidMessage> {
        Check("RunControl").stamp(&self.stamp)?;
        self.control_kind()?;
        self.node_id()?;
        Ok(())
    }
}

/// Validation helpers that name the message type in every error.
struct Check(&'static str);

impl Check {
    fn stamp(&self, stamp: &Stamp) -> Result<(), InvalidMessage> {
        self.finite("stamp.sim_time_s", stamp.sim_time_s)
    }

    fn finite(&self, field: &str, value: f64) -> Result<(), InvalidMessage> {
        self.finite_with(|| field.to_owned(), value)
    }

    /// Like `finite`, but the field path is only built on failure.
    fn finite_with(
        &self,
        field: impl FnOnce() -> String,
        value: f64,
    ) -> Result<(), InvalidMessage> {
        if value.is_finite() {
            Ok(())
        } else {
            Err(InvalidMessage::NonFinite {
                message: self.0,
                field: field(),
                value,
            })
        }
    }

    fn count(&self, field: &'static str, value: u32, max: usize) -> Result<(), InvalidMessage> {
        if value as usize <= max {
            Ok(())
        } else {
            Err(InvalidMessage::CountOutOfRange {
                message: self.0,
                field,
                value: u64::from(value),
                max: max as u64,
            })
        }
    }

    fn flag(&self, field: &str, value: u32) -> Result<(), InvalidMessage> {
        if value <= 1 {
            Ok(())
        } else {
            Err(InvalidMessage::UnknownCode {
                message: self.0,
                field: field.to_owned(),
                value: i64::from(value),
                allowed: "0, 1",
            })
        }
    }
}

fn clamp_count(count: u32, capacity: usize) -> usize {
    (count as usize).min(capacity)
}

// ---------------------------------------------------------------------------------------
// Message impls and compile-time layout checks
// ---------------------------------------------------------------------------------------

macro_rules! impl_message {
    ($($t:ident => $topic:ident),+ $(,)?) => {$(
        impl Message for $t {
            const TOPIC: Topic = Topic::$topic;
            fn stamp(&self) -> &Stamp {
                &self.stamp
            }
            fn stamp_mut(&mut self) -> &mut Stamp {
                &mut self.stamp
            }
        }
    )+};
}

impl_message! {
    Odometry => Odometry,
    LidarScan => LidarScan,
    PoseEstimate => PoseEstimate,
    Path => Path,
    Command => Command,
    ReplanRequest => ReplanRequest,
    RunControl => RunControl,
}

/// Asserts at compile time: size, 8-byte alignment, every field's offset, and that the
/// field sizes add up to the type's size (so there is no implicit padding anywhere).
macro_rules! assert_layout {
    ($t:ty, size $size:expr; $($field:ident: $fty:ty = $off:expr),+ $(,)?) => {
        const _: () = {
            assert!(size_of::<$t>() == $size);
            assert!(core::mem::align_of::<$t>() == 8);
            $(assert!(offset_of!($t, $field) == $off);)+
            assert!(0 $(+ size_of::<$fty>())+ == size_of::<$t>());
        };
    };
}

assert_layout!(Stamp, size 24; tick: u64 = 0, sim_time_s: f64 = 8, seq: u64 = 16);
assert_layout!(Odometry, size 48;
    stamp: Stamp = 0, v_mps: f64 = 24, omega_radps: f64 = 32, scan_follows: u32 = 40, _pad: u32 = 44);
assert_layout!(Observation, size 24;
    landmark_id: u32 = 0, _pad: u32 = 4, range_m: f64 = 8, bearing_rad: f64 = 16);
assert_layout!(LidarScan, size 800;
    stamp: Stamp = 0, n_observations: u32 = 24, _pad: u32 = 28,
    observations: [Observation; MAX_OBSERVATIONS] = 32);
assert_layout!(PoseEstimate, size 176;
    stamp: Stamp = 0, x_m: f64 = 24, y_m: f64 = 32, heading_rad: f64 = 40,
    covariance: [f64; 9] = 48, updates: u64 = 120, gated: u64 = 128,
    rejected_invalid: u64 = 136, nis_sum: f64 = 144, nis_count: u64 = 152,
    reinitialisations: u64 = 160, divergences: u64 = 168);
assert_layout!(PathSegment, size 56; kind: u32 = 0, _pad: u32 = 4, a: [f64; 6] = 8);
assert_layout!(Path, size 7464;
    stamp: Stamp = 0, version: u64 = 24, n_segments: u32 = 32, n_waypoints: u32 = 36,
    segments: [PathSegment; MAX_SEGMENTS] = 40, waypoint_s_m: [f64; MAX_WAYPOINTS] = 7208);
assert_layout!(Command, size 80;
    stamp: Stamp = 0, v_mps: f64 = 24, omega_radps: f64 = 32, target_x_m: f64 = 40,
    target_y_m: f64 = 48, cross_track_m: f64 = 56, progress_m: f64 = 64,
    segment_idx: u32 = 72, finished: u32 = 76);
assert_layout!(ReplanRequest, size 56;
    stamp: Stamp = 0, x_m: f64 = 24, y_m: f64 = 32, heading_rad: f64 = 40,
    next_waypoint: u32 = 48, _pad: u32 = 52);
assert_layout!(RunControl, size 48;
    stamp: Stamp = 0, kind: u32 = 24, node: u32 = 28, code: i32 = 32, _pad: u32 = 36,
    value: u64 = 40);
