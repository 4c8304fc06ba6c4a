//! The simulated world (to be written).
#![warn(missing_docs)]
