//! The logic of each node, without the bus: what the sim, estimator and controller do at
//! one control tick, as plain structs driven step by step.
//!
//! The in-process runner (`mission.rs`) calls them directly; the node processes
//! (`bikeloop node ...`) call the very same code and only add the bus around it. The values
//! exchanged here ([`SensorFrame`], [`Estimate`], [`Steering`]) are exactly what the bus
//! messages carry (all `f64`), so both modes compute bit-identical runs.

mod controller;
mod estimator;
mod frame;
mod planner;
mod referee;
mod sim;

pub use controller::ControllerNode;
pub use estimator::EstimatorNode;
pub use frame::{Estimate, SensorFrame, Steering, TruthSample};
pub use planner::{PlannerNode, ReplanRequest};
pub use referee::{EndReason, Referee, WaypointReached};
pub use sim::{SimNode, SimReport};
