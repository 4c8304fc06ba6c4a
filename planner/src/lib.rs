//! Path planning for bikeloop: shortest Dubins paths between poses ([`dubins`]),
//! missions through waypoints with headings and their configuration sections
//! ([`mission`]), the lateral-acceleration check of a turn radius at a speed
//! ([`lateral_margin`]), and the [`Path`]/[`Segment`] contract handed to the
//! controller ([`path`]).
//!
//! Pure core: no IO, no logging, no clock. It does not follow paths (the
//! controller does), read files (`runtime`'s scenario deserializes the sections), or
//! avoid obstacles. `runtime`'s planner node (a process of its own through
//! `shell::serve_planner`) and the CLI (`bikeloop plan`) call it.
#![warn(missing_docs)]

pub mod dubins;
pub mod error;
pub mod lateral_margin;
pub mod mission;
pub mod path;

pub use dubins::{DubinsPath, Steer, Word};
pub use error::{ConfigError, PlanError};
pub use lateral_margin::{LateralMargin, lateral_accel_margin};
pub use mission::{MissionConfig, MissionPlan, PlannerConfig, PoseConfig};
pub use path::{Arc, Path, Segment};
