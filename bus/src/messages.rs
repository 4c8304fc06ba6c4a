//! The wire types of bikeloop: every message that crosses a process boundary, its
//! [`Validate`] rules and the [`Message`] trait that ties a type to its default [`Topic`].
//!
//! Every type is `#[repr(C)]`, 8-byte aligned, without implicit padding (explicit `_pad`
//! fields instead), made only of `u32`/`i32`/`u64`/`f32`/`f64` and fixed-size arrays of
//! them, so that *every* bit pattern is a valid value: a buggy or foreign writer (Python
//! ctypes, a C program) can produce wrong numbers but never undefined behaviour. Enumerations
//! are carried as raw `u32` codes and decoded with checked helpers (`control.rs`). Each type
//! is declared once with `wire!` (`wire.rs`), which also describes its layout for
//! `bikeloop bus schema` and checks at compile time that it has no implicit padding. A
//! layout change must bump the `/vN` suffix of the type's `type_name` (iceoryx2 matches
//! types by that name, size and alignment only, never by fields); the layout hash every
//! Ready carries changes with it, and `python/bikeloop/schema.json` must be regenerated.
//!
//! Numbers are `f64`, so the multi-process run hands the cores the very same bits as the
//! in-process run.
//!
//! This file deliberately knows nothing of the transport (see `transport.rs`) nor of the
//! core types (`sim`, `estimator`, `planner`, `controller`): converting between those and
//! these messages is the node shells' job.

use core::fmt::Debug;

use iceoryx2::prelude::ZeroCopySend;

use crate::validate::Validate;
use crate::wire::wire;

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

wire! {
    /// The header of every message.
    Stamp = "bikeloop::Stamp/v1" {
        /// Sim physics tick the message refers to.
        tick: u64,
        /// Sim time of that tick [s].
        sim_time_s: f64,
        /// Per-publisher sequence number, starting at 0; set by `Publisher::send`.
        /// Gaps at a subscriber are counted as drops.
        seq: u64,
    }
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

wire! {
    /// Wheel odometry: measured forward speed and yaw rate.
    Odometry = "bikeloop::Odometry/v1" {
        /// Header.
        stamp: Stamp,
        /// Forward speed [m/s].
        v_mps: f64,
        /// Yaw rate [rad/s].
        omega_radps: f64,
        /// 1 = a [`LidarScan`] with the same tick was published just before this message, 0 = none.
        scan_follows: u32,
        /// Padding, write 0.
        _pad: u32,
    }
}

wire! {
    /// One landmark observation in the robot frame.
    Observation = "bikeloop::Observation/v1" {
        /// Landmark id: 1-based position in the scenario's `[[sim.landmarks]]` list.
        landmark_id: u32,
        /// Padding, write 0.
        _pad: u32,
        /// Measured range from the lidar (`sim.lidar.offset_m` ahead of the robot's
        /// reference point along its heading) to the landmark's centre [m].
        range_m: f64,
        /// Measured bearing [rad] in (-π, π]: robot frame, counter-clockwise from the
        /// heading (left positive).
        bearing_rad: f64,
    }
}

wire! {
    /// A lidar scan: the landmark observations the estimator uses. (The raw beams stay in the
    /// sim, which records them; v1 carried them, unused, at 4.9 KB a scan.)
    LidarScan = "bikeloop::LidarScan/v2" {
        /// Header.
        stamp: Stamp,
        /// Number of valid entries in `observations` (<= [`MAX_OBSERVATIONS`]).
        n_observations: u32,
        /// Padding, write 0.
        _pad: u32,
        /// Landmark observations, in the sim's order; entries past `n_observations` are ignored.
        observations: [Observation; MAX_OBSERVATIONS],
    }
}

wire! {
    /// The estimator's pose estimate with its covariance and cumulative counters.
    PoseEstimate = "bikeloop::PoseEstimate/v3" {
        /// Header.
        stamp: Stamp,
        /// Estimated x of the robot's reference point [m], world frame.
        x_m: f64,
        /// Estimated y [m], world frame.
        y_m: f64,
        /// Estimated heading [rad], world frame, counter-clockwise from the x axis.
        heading_rad: f64,
        /// Covariance of (x, y, heading), row-major 3x3 [m², m·rad, rad²].
        covariance: [f64; 9],
        /// Accepted landmark updates so far.
        updates: u64,
        /// Observations rejected by the chi-square gate so far.
        gated: u64,
        /// Observations rejected as invalid so far.
        rejected_invalid: u64,
        /// Sum of the normalised innovation squared of accepted updates.
        nis_sum: f64,
        /// Number of terms in `nis_sum`.
        nis_count: u64,
        /// Times the estimator re-initialised itself from the lidar after a divergence.
        reinitialisations: u64,
        /// Times the estimator declared itself diverged (NIS persistently out of bounds).
        divergences: u64,
        /// Of the accepted updates so far, those a soft gate fused with an inflated
        /// innovation covariance (0 under a hard gate or none).
        inflated: u64,
    }
}

/// [`PathSegment::kind`] of a straight line.
pub const SEGMENT_LINE: u32 = 0;
/// [`PathSegment::kind`] of a circular arc.
pub const SEGMENT_ARC: u32 = 1;

wire! {
    /// One segment of a [`Path`].
    PathSegment = "bikeloop::PathSegment/v1" {
        /// [`SEGMENT_LINE`] or [`SEGMENT_ARC`].
        kind: u32,
        /// Padding, write 0.
        _pad: u32,
        /// Line: start x, start y, end x, end y [m] (world frame), 0, 0.
        /// Arc: centre x, centre y [m], radius [m] (> 0), start angle [rad] (the polar
        /// angle of the arc's first point seen from the centre, counter-clockwise from the
        /// world x axis), sweep [rad] (> 0 turns left, counter-clockwise; < 0 right; |sweep|
        /// up to 2π), 0.
        a: [f64; 6],
    }
}

wire! {
    /// The planned path (latched: a late subscriber receives the last one).
    Path = "bikeloop::Path/v1" {
        /// Header.
        stamp: Stamp,
        /// Plan version: 0 for the mission path, then one more for each re-plan.
        version: u64,
        /// Number of valid entries in `segments` (<= [`MAX_SEGMENTS`]).
        n_segments: u32,
        /// Number of valid entries in `waypoint_s_m` (<= [`MAX_WAYPOINTS`]).
        n_waypoints: u32,
        /// Segments in path order; entries past `n_segments` are ignored.
        segments: [PathSegment; MAX_SEGMENTS],
        /// Arc length [m] from the path's start at which each of its waypoints is
        /// reached (a re-planned path lists the mission waypoints it still passes).
        waypoint_s_m: [f64; MAX_WAYPOINTS],
    }
}

wire! {
    /// The controller's command and its tracking state.
    Command = "bikeloop::Command/v1" {
        /// Header; `tick` and `sim_time_s` are those of the estimate the command answers
        /// (in lockstep the sim waits for exactly that tick).
        stamp: Stamp,
        /// Commanded forward speed [m/s] (the sim applies it, as the rear wheel's speed
        /// target).
        v_mps: f64,
        /// Commanded yaw rate [rad/s], counter-clockwise positive (the sim steers for it).
        omega_radps: f64,
        /// The point the law steers to (carrot, virtual target) x [m], world frame:
        /// recording only.
        target_x_m: f64,
        /// Its y [m], world frame: recording only.
        target_y_m: f64,
        /// Cross-track error of the estimate [m], left of the direction of travel
        /// positive: recording only.
        cross_track_m: f64,
        /// Progress along the path [m]: recording only.
        progress_m: f64,
        /// Index of the segment being followed (< [`MAX_SEGMENTS`]): recording only.
        segment_idx: u32,
        /// 1 = the follower reached the end of the path; the sim's referee then ends the
        /// run (completed if every waypoint was passed, else path_ended). 0 = not yet.
        finished: u32,
    }
}

wire! {
    /// The controller asks the planner for a new path from a pose through the mission
    /// waypoints not reached yet. The planner answers with a [`Path`] whose `stamp.tick` is
    /// this request's and whose `version` is one more than the last.
    ReplanRequest = "bikeloop::ReplanRequest/v1" {
        /// Header; `tick` and `sim_time_s` are those of the estimate the re-plan starts from.
        stamp: Stamp,
        /// Start of the new path: x [m], world frame.
        x_m: f64,
        /// Start of the new path: y [m], world frame.
        y_m: f64,
        /// Start heading [rad], world frame, counter-clockwise from the x axis.
        heading_rad: f64,
        /// Index (0-based) of the first mission waypoint the new path must pass.
        next_waypoint: u32,
        /// Padding, write 0.
        _pad: u32,
    }
}

wire! {
    /// What the sim's referee has counted so far (latched: a late subscriber receives the
    /// last one). The sim publishes it once before tick 0's sensors and again at the tick
    /// at which a waypoint's passage is judged, before that tick's sensors, so a
    /// controller that drains it whenever a pose estimate arrives knows, deterministically,
    /// the waypoints passed up to that estimate's tick.
    MissionStatus = "bikeloop::MissionStatus/v1" {
        /// Header: the tick at which the referee judged the last passage (0 at the start).
        stamp: Stamp,
        /// Waypoints passed so far, in mission order: the next one to pass has this
        /// 0-based index (what a `ReplanRequest.next_waypoint` wants).
        waypoints_passed: u32,
        /// Waypoints in the mission.
        waypoints_total: u32,
    }
}

wire! {
    /// Run supervision: ready/start/stop handshakes, heartbeats, the end of the run.
    RunControl = "bikeloop::RunControl/v2" {
        /// Header.
        stamp: Stamp,
        /// A [`crate::ControlKind`] code.
        kind: u32,
        /// A [`crate::NodeId`] code: the sender. An outside node sends the id of the role
        /// it takes.
        node: u32,
        /// Ready: the protocol version; Stop: its reason; Finished: the end reason;
        /// Leaving: why the node leaves (the exit code it is about to exit with); else 0.
        code: i32,
        /// Padding, write 0.
        _pad: u32,
        /// Ready: the layout hash; Stop: the node it is about (0: none); Finished: the
        /// trajectory hash; Heartbeat: the sender's progress counter.
        value: u64,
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
            inflated: 0,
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

impl MissionStatus {
    /// `waypoints_passed` of `waypoints_total`, stamped with `stamp`.
    pub const fn new(stamp: Stamp, waypoints_passed: u32, waypoints_total: u32) -> Self {
        Self {
            stamp,
            waypoints_passed,
            waypoints_total,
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
// Message impls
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
    MissionStatus => MissionStatus,
    RunControl => RunControl,
}

pub(crate) fn clamp_count(count: u32, capacity: usize) -> usize {
    (count as usize).min(capacity)
}
