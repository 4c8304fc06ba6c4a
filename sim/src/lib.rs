//! The simulated world of bikeloop, and the only crate that knows rapier.
//!
//! [`SimWorld`] is a top-down rapier2d world (zero gravity): the robot is a dynamic box
//! on a floor with a friction field ([`FrictionField`]), among fixed landmark posts and
//! walls it really collides with. The robot is a bicycle: a driven rear wheel with a
//! speed-controlled, torque-limited motor and a spin state ([`driven_wheel`]), a steered
//! front wheel ([`steering`]), and magic-formula tyres at both contacts ([`tyre`]), so slip
//! comes from the physics, not from added noise. Its sensors are a ray-casting [`Lidar`]
//! (raw beams + landmark range/bearing with known correspondence) and wheel odometry
//! (encoder speed + gyro yaw rate, [`odometry`]), each noise source seeded on its own
//! stream ([`noise`]). [`SimConfig`] is the scenario's `[sim]` section; its defaults are
//! the seed scenario ([`seed_scenario`]).
//!
//! The crate also holds the kinematic [`unicycle::Unicycle`], which the controller's
//! tests drive in closed loop.
//!
//! Data flow per physics tick (see [`world`]): command → tyre forces → physics → sensors.
//! The runner reads odometry at the control rate and scans at the lidar rate.
//!
//! Deliberately absent: IO, logging, clocks and threads (a pure core); the mission runner,
//! the CLI and the bus message types, which build on this API elsewhere.
#![warn(missing_docs)]

pub mod config;
pub mod drive_command;
pub mod driven_wheel;
pub mod error;
pub mod friction_field;
pub mod ground_truth;
mod landmark_config;
pub mod lidar;
pub mod noise;
pub mod odometry;
mod rapier_ray_caster;
pub mod seed_scenario;
pub mod sim_error;
pub mod steering;
pub mod tyre;
pub mod unicycle;
pub mod world;

pub use config::{
    FrictionConfig, LandmarkConfig, LidarConfig, MAX_PHYSICS_RATE_HZ, OdometryConfig, PatchConfig,
    SimConfig, VehicleConfig, WallConfig,
};
pub use drive_command::DriveCommand;
pub use driven_wheel::MotorConfig;
pub use error::{ConfigError, MAX_MU, MAX_NOISE_VARIANCE, PHYSICAL_MAGNITUDES};
pub use friction_field::{
    FrictionField, FrictionOverride, FrictionPatch, OverrideEffect, ScaleWindow,
};
pub use ground_truth::{AxleTruth, FRONT_AXLE, GroundTruth, REAR_AXLE, Velocity};
pub use lidar::{LandmarkReading, Lidar, LidarScan, MIN_RANGE_M};
pub use odometry::WheelOdometry;
pub use sim_error::SimError;
pub use steering::SteeringConfig;
pub use tyre::TyreModel;
pub use world::SimWorld;
