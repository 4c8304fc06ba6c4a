//! [`GroundTruth`]: the robot's true state at one instant, as the physics has it, for
//! logging and for scoring the estimator (never an input to the robot's own software).
//!
//! Slip quantities follow [`crate::tyre`]: slip ratio `(ω r − vx) / max(|vx|, v_floor)`
//! (positive when driving; 0 for the free-rolling front wheel) and slip angle
//! `atan(vy / max(|vx|, v_floor))` (the contact velocity's direction relative to the wheel).
//!
//! Deliberately absent: anything noisy; sensors live in [`crate::odometry`] and [`crate::lidar`].

use geometry::{Point, Pose};

/// Index of the front axle in [`GroundTruth::axles`].
pub const FRONT_AXLE: usize = 0;
/// Index of the rear (driven) axle in [`GroundTruth::axles`].
pub const REAR_AXLE: usize = 1;

/// A planar velocity in the world frame.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Velocity {
    /// World x component [m/s].
    pub x_mps: f64,
    /// World y component [m/s].
    pub y_mps: f64,
}

/// The truth at one axle's contact point.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct AxleTruth {
    /// Contact point in the world frame [m].
    pub contact: Point,
    /// Longitudinal slip ratio [-] (see the module doc).
    pub slip_ratio: f64,
    /// Slip angle [rad] (see the module doc).
    pub slip_angle_rad: f64,
    /// Friction coefficient under the contact, all scales applied [-].
    pub mu: f64,
    /// Normal load [N].
    pub normal_load_n: f64,
    /// Tyre force along the wheel applied during the last step, rolling resistance included [N].
    pub longitudinal_force_n: f64,
    /// Tyre force across the wheel (to its left) applied during the last step [N].
    pub lateral_force_n: f64,
}

/// The robot's true state.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct GroundTruth {
    /// Physics tick.
    pub tick: u64,
    /// Simulated time [s].
    pub time_s: f64,
    /// Pose of the robot's reference point (centre of mass); heading in (−π, π].
    pub pose: Pose,
    /// Velocity of the reference point, world frame.
    pub velocity: Velocity,
    /// Velocity of the reference point along the heading [m/s].
    pub forward_speed_mps: f64,
    /// Velocity of the reference point across the heading, to the left [m/s].
    pub lateral_speed_mps: f64,
    /// Yaw rate [rad/s].
    pub yaw_rate_radps: f64,
    /// Body sideslip angle `atan2(lateral, forward)` at the reference point [rad] (0 at rest).
    pub sideslip_rad: f64,
    /// Front steer angle [rad].
    pub steer_rad: f64,
    /// Rear wheel spin rate [rad/s].
    pub wheel_speed_radps: f64,
    /// Rear wheel surface speed `ω r` [m/s] (what the encoder measures).
    pub wheel_surface_speed_mps: f64,
    /// Rear motor torque of the last step [N m].
    pub motor_torque_nm: f64,
    /// Per axle: [`FRONT_AXLE`], [`REAR_AXLE`].
    pub axles: [AxleTruth; 2],
    /// True when the body touches a wall or a post.
    pub in_contact: bool,
}
