//! Path following (to be written).
#![warn(missing_docs)]
