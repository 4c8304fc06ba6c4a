//! The input fuzzing (issue 27), each input through what `bikeloop check` and
//! `bikeloop run --in-process` do with it ([`harness::judge`]): it must be refused with an
//! error that names the edited key or parameter, or run (cut to a few seconds) to its end
//! without a panic, a hang, an error or a non-finite figure.
//!
//! - `scenario_values`: every number of `scenarios/seed.toml`, set to each fuzz value;
//! - `vehicle`: every key of `[sim.vehicle]`, likewise and at the ends of its range;
//! - `world_shapes`: the numbers of a wall and two friction patches;
//! - `fault_specs`: every fault kind's parameters and times, as `--fault` SPECs;
//! - `combined`: several of those at once, drawn by proptest from a fixed seed.
//!
//! About 3,500 inputs, a few seconds in all. `BIKELOOP_FUZZ_RUN_S=200` runs whole missions
//! instead (minutes). The flags are fuzzed through the binary's parser (`src/cli.rs`) and,
//! at the ends of their ranges, through the binary (`tests/system/flag_fuzz.rs`).

mod combined;
mod fault_specs;
mod harness;
mod scenario_values;
mod vehicle;
mod world_shapes;
