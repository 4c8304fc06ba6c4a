//! The simulated world of bikeloop. For now it holds only the kinematic
//! [`unicycle::Unicycle`], which the controller's tests drive in closed loop.
//!
//! Deliberately absent (for now): physics, tyres and sensors. The rapier-based
//! `SimWorld` arrives in a later issue; this crate will then be the only one that
//! knows rapier.
#![warn(missing_docs)]

pub mod unicycle;
