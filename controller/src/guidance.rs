//! [`Guidance`], what the [`crate::PathFollower`] hands back each update, and the
//! [`Command`] in it. Plain data: it deliberately has no behaviour and no serde
//! (it is not an IPC type; the node converts it to a bus message).

use geometry::{Point, Pose};

/// The motion command for the vehicle.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Command {
    /// Forward speed [m/s] (the speed passed to the follower, never negative).
    pub v_mps: f64,
    /// Yaw-rate command [rad/s], `ω = u / v` (0 when v = 0).
    pub omega_radps: f64,
}

/// One update of the path follower.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Guidance {
    /// The command to apply until the next update.
    pub command: Command,
    /// Commanded lateral acceleration u [m/s²] AFTER saturation to ±u_max
    /// (`command.omega_radps · v`); 0 once finished.
    pub lateral_accel_mps2: f64,
    /// True when the law asked for more than u_max and was clipped.
    pub saturated: bool,
    /// The carrot (carrot chasing) or the virtual target (NLGL) [m]; the path's
    /// end point once finished.
    pub target: Point,
    /// Signed cross-track error [m] to the active segment, left of the path
    /// positive (NaN when the estimate was not finite).
    pub cross_track_m: f64,
    /// Along-track progress s [m] from the path start: the active segment's start
    /// plus the robot's projection on it (never before that start; past the
    /// path's length once finished).
    pub progress_m: f64,
    /// Index of the active segment in `Path::segments`.
    pub segment_idx: usize,
    /// True once the progress has reached the end of the path. The command then
    /// keeps the current heading (ω = 0); stopping is the caller's decision.
    pub finished: bool,
    /// The pose estimate this guidance was computed from.
    pub estimate: Pose,
}
