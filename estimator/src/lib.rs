//! EKF localisation against known landmarks (to be written).
#![warn(missing_docs)]
