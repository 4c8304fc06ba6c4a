//! Parameter sweeps: the pure side of `bikeloop sweep`.
//!
//! A sweep is the cartesian product of `--set KEY=V1,V2,...` lists (each a dotted path into
//! the scenario's TOML tree) times a range of seeds. This module parses the flags
//! ([`SetArg`], [`SeedRange`]), builds and validates every scenario before anything runs
//! ([`SweepPlan`]), turns each run's outcome into a row ([`RunRecord`], CSV and JSON),
//! aggregates the rows per setting ([`SettingAggregate`], [`Aggregator`]), tests the EKF's
//! consistency over the Monte-Carlo runs of a setting ([`consistency`]) and draws the
//! sweep's plot ([`plot`]).
//!
//! For sweeps that outgrow one machine or one sitting: the grid's deterministic slices
//! ([`Shard`]), the folder's fingerprinted metadata ([`ShardMeta`], `shard.json`), the
//! append-only rows file and its checks for resuming ([`row_file`], `rows.jsonl`), merging
//! shard folders in run order ([`merge`]), `sweep.json` written in pieces ([`document`])
//! and the job files for Slurm and Kubernetes ([`emit`]).
//!
//! It deliberately does not run missions, spawn threads, read the clock, the environment or
//! files: the shell (`src/cmd/sweep/`) does that and hands the outcomes and bytes in.

pub mod aggregate;
pub mod consistency;
pub mod document;
pub mod emit;
pub mod merge;
pub mod plan;
pub mod plot;
pub mod record;
pub mod row_file;
pub mod set_arg;
pub mod shard;
pub mod shard_meta;

pub use aggregate::{Aggregator, SettingAggregate, Stats, aggregate, table};
pub use consistency::{NeesSums, NeesTest, NisTest, Verdict, nees_test, nis_test};
pub use document::SweepSummary;
pub use emit::JobSpec;
pub use merge::{MergeError, MergeInput, merge_order};
pub use plan::{RunSpec, SeedRange, Setting, SweepPlan};
pub use plot::{plot_key, plot_svg};
pub use record::{RunMetrics, RunRecord, csv, csv_header, csv_line};
pub use row_file::{ROWS_FILE, RowFileError, RowIndex, RowScanner};
pub use set_arg::{SetArg, SetValue};
pub use shard::Shard;
pub use shard_meta::{SHARD_FILE, ShardMeta, SweepInputs};

/// Why a sweep cannot start (bad flags or a bad scenario value): exit code 2, nothing ran.
#[derive(Debug, thiserror::Error)]
pub enum SweepError {
    /// A `--set` flag is malformed.
    #[error("--set {arg:?}: {message}")]
    SetSyntax {
        /// The flag's text.
        arg: String,
        /// What is wrong and what is allowed.
        message: String,
    },
    /// A `--set` value makes the scenario invalid (unknown key, wrong type, out of range).
    #[error("--set {key}={value}: {message}")]
    SetValue {
        /// The dotted key.
        key: String,
        /// The value's text.
        value: String,
        /// The scenario's error (it names the key too).
        message: String,
    },
    /// A combination of `--set` values makes the scenario invalid.
    #[error("the setting {setting}: {message}")]
    Combination {
        /// The setting's label.
        setting: String,
        /// The scenario's error.
        message: String,
    },
    /// `--seeds` is malformed.
    #[error("--seeds {arg:?}: {message}")]
    Seeds {
        /// The flag's text.
        arg: String,
        /// What is wrong.
        message: String,
    },
    /// The base scenario is not valid TOML.
    #[error("{0}")]
    Base(String),
    /// `--plot-x` names no numeric `--set` key.
    #[error("--plot-x {key}: {message}")]
    PlotKey {
        /// The key given.
        key: String,
        /// What is allowed.
        message: String,
    },
    /// The plot could not be drawn.
    #[error("cannot draw the plot: {0}")]
    Plot(String),
    /// `--shard`, `--shards` or the scheduler's variables are wrong.
    #[error("{arg}: {message}")]
    Shard {
        /// The flag or variable.
        arg: String,
        /// What is wrong and how to fix it.
        message: String,
    },
    /// The job files cannot be written for these flags.
    #[error("--emit: {message}")]
    Emit {
        /// What is wrong.
        message: String,
    },
}

/// Plans over the built-in seed scenario, for the tests of every module.
#[cfg(test)]
mod test_plans {
    use super::{SeedRange, SetArg, SweepPlan};
    use runtime::scenario::{SEED_SCENARIO_TOML, Source};

    /// The plan of `--set` flags `sets` and `--seeds seeds` over the seed scenario.
    pub(crate) fn seed_plan(sets: &[&str], seeds: &str) -> Result<SweepPlan, super::SweepError> {
        let sets: Vec<SetArg> = sets
            .iter()
            .map(|s| SetArg::parse(s).expect("flag"))
            .collect();
        SweepPlan::new(
            SEED_SCENARIO_TOML,
            &Source::BuiltIn,
            &sets,
            &SeedRange::parse(seeds).expect("seeds"),
        )
    }
}
