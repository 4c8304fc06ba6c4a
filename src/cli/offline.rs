//! The arguments of the offline commands on recorded data: `bikeloop replay` and `bikeloop tune`.

use std::path::PathBuf;

use clap::Args;

use super::{Format, viewer_url};

pub(super) const REPLAY_AFTER_HELP: &str = "\
Datasets use the seed's variable names: t, v, om (N x 1), r, b (N x L; range 0 = not seen),
l (L x 2 landmark positions). Optional: x_true, y_true, th_true, true_valid (scoring), d (lidar
offset), v_var, om_var, r_var, b_var (noise). Several files are merged like MATLAB's
`load a; load b`: a later file's variable replaces an earlier one of the same name.

Noise precedence, strongest first: the --v-var/--om-var/--r-var/--b-var flags, then the
[estimator] section of --scenario FILE (a file you name is meant for this replay, e.g. one
`bikeloop tune --write` wrote), then the v_var/om_var/r_var/b_var variables in the dataset, then
the built-in seed scenario's section. The output echoes the noise actually used and where each
value came from (noise_sources). Everything else of the filter (P0, gate, divergence monitor and
re-initialisation, odometry scale, range model, odometry delay, correlated noise) is the
scenario's [estimator] section, as in `bikeloop run`: replaying a run's log.mat repeats the run's
estimate.

Example (the UTIAS MRCLAM robot in ../shared/data):
  bikeloop replay ../shared/data/mrclam2_robot1.mat --v-var 0.01 --om-var 0.25 --r-var 0.0225 --b-var 0.0025";

/// `bikeloop replay`.
#[derive(Debug, Args)]
pub struct ReplayArgs {
    /// MATLAB v5 .mat files, merged in order.
    #[arg(required = true, value_name = "FILE.mat")]
    pub datasets: Vec<PathBuf>,
    /// Scenario whose [estimator] section is the filter (P0, gate, divergence, model) and
    /// whose noise wins over the dataset's variables. Default: the seed scenario (whose noise
    /// does not).
    #[arg(long, value_name = "FILE")]
    pub scenario: Option<PathBuf>,
    /// Ignore measurements farther than this [m].
    #[arg(long, value_name = "M", allow_negative_numbers = true)]
    pub max_range: Option<f64>,
    /// Initial pose `x,y,heading_deg` (metres, degrees). Default: where the recorded filter
    /// started if the dataset says (`x_init`, `y_init`, `th_init`: a run's log), else the
    /// first valid true pose if it has one, else the scenario's start.
    #[arg(long, value_name = "X,Y,HEADING_DEG", allow_hyphen_values = true)]
    pub init: Option<String>,
    /// Chi-square gate: `off` (accept every measurement, as the seed), `inflate` (the soft
    /// adaptive gate, the default) or a hard gate's probability in (0, 1) such as 0.99.
    /// Default: the scenario's estimator.gate.
    #[arg(long, value_name = "off|inflate|PROB")]
    pub gate: Option<String>,
    /// Odometry speed variance [(m/s)^2].
    #[arg(long, value_name = "VAR", allow_negative_numbers = true)]
    pub v_var: Option<f64>,
    /// Odometry turn-rate variance [(rad/s)^2].
    #[arg(long, value_name = "VAR", allow_negative_numbers = true)]
    pub om_var: Option<f64>,
    /// Range variance [m^2]: one value for every landmark, or a comma-separated list, one per landmark.
    #[arg(long, value_name = "VAR[,VAR...]", allow_negative_numbers = true)]
    pub r_var: Option<String>,
    /// Bearing variance [rad^2]: one value, or a comma-separated list, one per landmark.
    #[arg(long, value_name = "VAR[,VAR...]", allow_negative_numbers = true)]
    pub b_var: Option<String>,
    /// Output format.
    #[arg(long, value_enum, default_value_t = Format::Table)]
    pub format: Format,
    /// Write the estimated trajectory (t, x, y, heading, variances) to this CSV file.
    #[arg(long, value_name = "estimates.csv")]
    pub out: Option<PathBuf>,
    /// Write the Rerun recording of the replay here. Default:
    /// a fresh runs/replay-<first dataset's name>/<n>/recording.rrd. An existing file is
    /// refused.
    #[arg(long, value_name = "FILE")]
    pub recording: Option<PathBuf>,
    /// Do not write the Rerun recording.
    #[arg(long, conflicts_with = "recording")]
    pub no_record: bool,
    /// Also stream the recording to a running Rerun viewer at this URL.
    #[arg(long, value_name = "URL", value_parser = viewer_url)]
    pub connect: Option<String>,
}

/// `bikeloop tune`.
#[derive(Debug, Args)]
#[command(after_help = "\
Baseline (\"before\") noise: what `bikeloop replay` uses without flags, strongest first the
[estimator] section of --scenario FILE, the variables v_var, om_var, r_var, b_var in the dataset
file, the built-in seed scenario's section. A per-landmark list in the scenario whose length is
not the dataset's landmark count is replaced by its mean for every landmark (a warning says so).
Every scored replay is the replay `bikeloop replay PART --scenario WRITTEN [--max-range M]` makes
of those samples: the scenario's filter (P0, gate, divergence monitor, odometry scale), started
at the part's first valid true pose, with the truth's heading glitches left out of the scores.

Each FILE is tuned on its own and gets its own report (the engine tunes one dataset; files are
not merged as `bikeloop replay` merges them). A dataset without truth gets the innovation-based
estimate of R (covariance matching, Q kept from the baseline), printed with its caveats.

--write FILE: the --scenario (or the seed scenario) with the tuned [estimator] section, for
`bikeloop replay DATA --scenario FILE` (whose noise then wins over the dataset's variables) and
`bikeloop run FILE`. r_var and b_var are written per landmark when the scenario's world has the
dataset's landmarks (same positions), else as one value each, and then they are tuned as one
value each, so that what is scored is what is written. A tuned value outside its physical bound
is reported as a model error (in the table, the JSON and a warning), and the file says so in its
header. An existing FILE is refused unless --force.

Example (the UTIAS MRCLAM robot in ../shared/data):
  bikeloop tune ../shared/data/mrclam2_robot1.mat --holdout 0.5 --write tuned.toml")]
pub struct TuneArgs {
    /// Recorded datasets (.mat or .csv, as `bikeloop replay` reads them); each is tuned on its own.
    #[arg(required = true, value_name = "FILE.mat")]
    pub datasets: Vec<PathBuf>,
    /// Fraction of each dataset, at its end, held out: tune on the first part, score before
    /// and after on the rest. In [0, 1); 0 tunes and scores on every sample (in-sample).
    #[arg(
        long,
        value_name = "FRACTION",
        default_value_t = 0.0,
        allow_negative_numbers = true
    )]
    pub holdout: f64,
    /// Ignore measurements farther than this [m], in the identification and in every
    /// replay, as `bikeloop replay --max-range` does (give both the same value).
    #[arg(long, value_name = "M", allow_negative_numbers = true)]
    pub max_range: Option<f64>,
    /// Replays at once while the noise is inflated to consistency (the slow step). Default:
    /// the available parallelism. What is tuned does not depend on it.
    #[arg(long, value_name = "N")]
    pub jobs: Option<usize>,
    /// Write the scenario with the tuned [estimator] section to this file (one dataset only).
    #[arg(long, value_name = "FILE")]
    pub write: Option<PathBuf>,
    /// Overwrite an existing --write FILE.
    #[arg(long, requires = "write")]
    pub force: bool,
    /// Scenario whose [estimator] section is the baseline and the base of --write.
    /// Default: the built-in seed scenario.
    #[arg(long, value_name = "FILE")]
    pub scenario: Option<PathBuf>,
    /// Write a Rerun recording of the scored part (the held-out samples, else all) replayed
    /// with the tuned noise, beside the same samples with the baseline noise (one dataset
    /// with truth only). Refuses an existing file.
    #[arg(long, value_name = "FILE.rrd")]
    pub recording: Option<PathBuf>,
    /// Output format.
    #[arg(long, value_enum, default_value_t = Format::Table)]
    pub format: Format,
}
