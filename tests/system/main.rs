//! System tests: drive the real `bikeloop` binary in a temporary directory, as a user would.
//!
//! One test binary for the whole system (ripgrep's layout). Each test runs the binary
//! under a deadline (`harness.rs`) and checks exit codes, stdout and stderr.

mod harness;

mod architecture;
mod bad_input;
mod check;
mod compare;
mod external;
mod faults;
mod flag_fuzz;
mod gallery;
mod multiprocess;
mod nothing_lost;
mod output;
mod own_node;
mod plan;
mod python;
mod readme;
mod recording;
mod replay;
mod run;
mod sweep;
mod sweep_shards;
mod tune;
