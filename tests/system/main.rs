//! System tests: drive the real `bikeloop` binary in a temporary directory, as a user would.
//!
//! One test binary for the whole system (ripgrep's layout). Each test runs the binary with
//! a timeout-free, bounded workload and checks exit codes, stdout and stderr.

mod harness;

mod check;
mod plan;
mod replay;
