//! Path following for bikeloop: turns a pose estimate and a [`planner::Path`] of
//! lines and arcs into a speed and yaw-rate [`Command`], with carrot chasing or the
//! nonlinear guidance law (NLGL), as compared by Sujit, Saripalli & Sousa, "Unmanned
//! Aerial Vehicle Path Following", IEEE Control Systems Magazine 34(1), 2014.
//!
//! - [`PathFollower`] (`follower.rs`): active segment by progress along the path,
//!   cross-track error, saturation; dispatches to the law chosen in [`ControllerConfig`].
//! - `carrot.rs` (Algorithms 1 and 2) and `nlgl.rs` (Park, Deyst & How 2004):
//!   the two laws, private strategies behind [`Law`]; their module docs give the equations.
//! - `course.rs`: the angle both laws measure from, the course (direction of the
//!   velocity) read from the track of the estimates, or the body heading when slow or
//!   sliding.
//! - [`TrackingMetrics`] (`metrics.rs`): cross-track RMS/max, control effort and
//!   waypoint passage errors of a run.
//!
//! Pure core: no IO, no logging, no clock, no threads. It deliberately does not
//! plan (that is `planner`), integrate the vehicle (`sim`) or estimate (`estimator`);
//! the controller sees the world only through the estimate it is given.
#![warn(missing_docs)]

mod carrot;
mod config;
mod course;
mod error;
mod follower;
mod guidance;
mod metrics;
mod nlgl;
mod projection;

pub use config::{ControllerConfig, Law};
pub use error::ConfigError;
pub use follower::PathFollower;
pub use guidance::{Command, Guidance};
pub use metrics::{TrackingMetrics, TrackingSummary, WaypointPassage};
