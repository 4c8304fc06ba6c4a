//! The arguments of `bikeloop sweep` and `bikeloop sweep merge`.

use std::path::PathBuf;

use clap::{Args, Subcommand, ValueEnum};

use super::Format;

pub(super) const SWEEP_AFTER_HELP: &str = "\
Example (the carrot-distance study):
  bikeloop sweep --set controller.carrot_distance=1,2,5,10,100 --set controller.gain=1,2,4 --seeds 0..10

Writes sweep.csv and sweep.json (one row per run) and, when a --set key has numbers, sweep.svg
(mean cross-track RMS against --plot-x, one line per combination of the other keys) into --out. Prints per setting: mean, std
and p95 of the figures, and the Monte-Carlo NEES/NIS consistency verdicts. A run that fails is a
row with its error. Ctrl-C stops dispatching, waits for the running runs and writes what is done
(exit 130). Exit 2 before anything runs when a key or value is bad.

Each run's row is appended to rows.jsonl in --out as it finishes: run the same sweep again and it
does only the runs not done (a folder of another sweep is refused, exit 2).

On a cluster (docs/cluster.md): --shard K/N runs the K-th of N slices of the grid into
<out>/shard-K-of-N/ (--shard auto: K and N from a Slurm job array or a Kubernetes Indexed Job);
`bikeloop sweep merge <out>/shard-* --out <out>` joins them into the files of the unsharded sweep;
--emit slurm|k8s --shards N prints the job files that do both.";

/// `bikeloop sweep`.
#[derive(Debug, Args)]
#[command(args_conflicts_with_subcommands = true, subcommand_negates_reqs = true)]
pub struct SweepArgs {
    /// `merge`: join shard folders (without it: run the sweep).
    #[command(subcommand)]
    pub action: Option<SweepAction>,
    /// Scenario file (TOML). Default: the built-in seed mission.
    pub scenario: Option<PathBuf>,
    /// A dotted scenario key and its values, e.g. `controller.gain=1,2,4` or
    /// `controller.law=carrot,nlgl`. Repeatable: the sweep runs the cartesian product.
    #[arg(long = "set", value_name = "KEY=V1,V2,...")]
    pub set: Vec<String>,
    /// Seeds: `A..B` is seeds A to B-1; a single number is one seed. Replaces the scenario's seed.
    #[arg(long, value_name = "A..B", required = true)]
    pub seeds: Option<String>,
    /// Runs at once. Default: the available parallelism.
    #[arg(long, value_name = "N")]
    pub jobs: Option<usize>,
    /// Run each mission as one process per node (the launcher) instead of in this process.
    /// Implied by --node and by a scenario with `[nodes.*]`.
    #[arg(long)]
    pub multi_process: bool,
    /// A program of your own in a node's place, as for `bikeloop run --node`: ROLE=COMMAND
    /// or ROLE=builtin. Given more than once for a role, the implementations are an axis
    /// of the grid (`sweep.csv` names each in its `nodes.ROLE` column), e.g.
    /// `--node controller=builtin --node controller='python3 stanley.py'`.
    #[arg(long = "node", value_name = "ROLE=COMMAND")]
    pub nodes: Vec<String>,
    /// Output folder. Default: runs/sweep-<scenario name>/.
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// The --set key on the plot's x axis. Default: the first key with numeric values.
    #[arg(long, value_name = "KEY")]
    pub plot_x: Option<String>,
    /// Output format of the aggregates on stdout (json: the whole sweep.json).
    #[arg(long, value_enum, default_value_t = Format::Table)]
    pub format: Format,
    /// Run only the K-th of N slices of the grid (K from 0; run i is in slice i mod N), into
    /// <out>/shard-K-of-N/. `auto`: K and N from the scheduler (SLURM_ARRAY_TASK_ID with
    /// SLURM_ARRAY_TASK_COUNT or _MIN/_MAX; JOB_COMPLETION_INDEX with --shards N).
    #[arg(long, value_name = "K/N|auto")]
    pub shard: Option<String>,
    /// N, the number of shards: for --emit, and for --shard auto in a Kubernetes Indexed Job
    /// (its JOB_COMPLETION_INDEX gives only K).
    #[arg(long, value_name = "N")]
    pub shards: Option<usize>,
    /// Print the job files that run this sweep as --shards N shards on a cluster and merge
    /// them when all succeeded (a bash script that submits them); runs nothing here.
    #[arg(long, value_enum, requires = "shards", conflicts_with = "shard")]
    pub emit: Option<Scheduler>,
}

/// `bikeloop sweep ...` actions.
#[derive(Debug, Subcommand)]
pub enum SweepAction {
    /// Join the folders of a sharded sweep into the unsharded sweep's sweep.csv (the same
    /// bytes), sweep.json and plot. Exit 2 naming the runs missing or given twice, or the
    /// folder of another sweep.
    Merge(SweepMergeArgs),
}

/// `bikeloop sweep merge`.
#[derive(Debug, Args)]
pub struct SweepMergeArgs {
    /// Shard folders (each with shard.json and rows.jsonl), e.g. `runs/study/shard-*`.
    #[arg(required = true, value_name = "DIR")]
    pub shards: Vec<PathBuf>,
    /// Where to write sweep.csv, sweep.json and sweep.svg (usually the shards' parent).
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// The --set key on the plot's x axis. Default: the shards' --plot-x.
    #[arg(long, value_name = "KEY")]
    pub plot_x: Option<String>,
    /// Output format of the aggregates on stdout (json: the whole sweep.json).
    #[arg(long, value_enum, default_value_t = Format::Table)]
    pub format: Format,
}

/// A cluster scheduler for `--emit`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Scheduler {
    /// A Slurm job array and a merge job with --dependency=afterok.
    Slurm,
    /// A Kubernetes Indexed Job and a merge Job.
    K8s,
}
