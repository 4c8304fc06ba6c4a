//! Path planning for bikeloop: shortest Dubins paths between poses and mission paths
//! through waypoints with headings.
//!
//! Pure core: no IO, no logging, no clock. The node shell (a later issue) and the
//! CLI call it.
#![warn(missing_docs)]

pub mod path;

pub use path::{Path, Segment};
