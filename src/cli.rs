//! Raw command-line flags (clap derive). No IO here: each subcommand module turns
//! these into a validated configuration before anything runs. The `///` docs are the
//! `--help` text.

use std::path::PathBuf;

use clap::{Args, Parser, Subcommand, ValueEnum};

mod offline;
mod sweep;

use offline::REPLAY_AFTER_HELP;
pub use offline::{ReplayArgs, TuneArgs};
use sweep::SWEEP_AFTER_HELP;
pub use sweep::{Scheduler, SweepAction, SweepArgs, SweepMergeArgs};

/// Closed-loop simulation of a landmark-localising bicycle robot: plan Dubins missions,
/// follow them, localise with an EKF, and replay recorded datasets.
#[derive(Debug, Parser)]
#[command(name = "bikeloop", version, propagate_version = true)]
#[command(
    after_help = "Exit codes: 0 success, 1 mission failed, 2 bad input (scenario, dataset, flags).\n\
Start with `bikeloop plan` (the built-in seed mission) or `bikeloop scenario print > my.toml`;\n\
`bikeloop scenario list` names the other shipped worlds."
)]
pub struct Cli {
    /// The subcommand to run.
    #[command(subcommand)]
    pub command: Command,
}

/// Subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Run the mission closed loop (sim, EKF, planner, controller) and write summary.json.
    Run(RunArgs),
    /// Plan the mission's Dubins path and print it leg by leg.
    Plan(PlanArgs),
    /// Run one node of a multi-process run (started by `bikeloop run`, or by you with --external).
    Node(NodeArgs),
    /// Measure the seed mission in process and multi-process, next to the raw bus round trip.
    Bench(BenchArgs),
    /// Helper process of `bikeloop bench` (forwards messages for the raw round trip).
    #[command(hide = true)]
    BenchRelay(BenchRelayArgs),
    /// Validate scenario files: every key, type and range; exit 2 naming the first bad key.
    Check(CheckArgs),
    /// Work with scenario files: `scenario list` names the shipped worlds, `scenario print
    /// [NAME]` writes one (default: the built-in seed mission).
    Scenario(ScenarioArgs),
    /// Run the EKF offline over recorded .mat datasets and score it against the truth.
    #[command(after_help = REPLAY_AFTER_HELP)]
    Replay(ReplayArgs),
    /// Run the mission over a grid of settings x seeds; write sweep.csv, sweep.json, a plot.
    #[command(after_help = SWEEP_AFTER_HELP)]
    Sweep(SweepArgs),
    /// Identify the EKF's noise from recorded .mat datasets with truth; print the [estimator]
    /// section and a before/after table, optionally write a scenario file with it.
    Tune(TuneArgs),
    /// The node protocol for outside programs: message layouts, topics, codes, timeouts
    /// (`bikeloop bus schema`; docs/protocol.md explains it).
    Bus(BusArgs),
    /// List every fault kind you can inject (`[[faults]]` or `run --fault SPEC`), with its
    /// parameters and an example.
    Faults(FaultsArgs),
    /// Remove what dead runs left in shared memory (a killed run or sweep), and list the
    /// runs that are live.
    Clean(CleanArgs),
    /// Compare runs side by side: their summary figures with the differences, and with
    /// --out one Rerun recording that overlays them (trails, errors with ±3σ, NIS,
    /// cross-track, each run's fault windows).
    #[command(after_help = COMPARE_AFTER_HELP)]
    Compare(CompareArgs),
}

const COMPARE_AFTER_HELP: &str = "\
Each RUN is a run's folder (with summary.json and, for --out, recording.rrd), as `bikeloop run`
writes it. The runs are aligned by sim time. Differences are each run's figure minus the first
run's.

Example:
  bikeloop run --in-process --out runs/a
  bikeloop run --in-process --fault ice@30..40:mu=0.2 --out runs/b
  bikeloop compare runs/a runs/b --out compare.rrd && rerun compare.rrd";

/// `bikeloop compare`.
#[derive(Debug, Args)]
pub struct CompareArgs {
    /// Two or more run folders (each with summary.json; recording.rrd too for --out).
    #[arg(required = true, num_args = 2.., value_name = "RUN")]
    pub runs: Vec<PathBuf>,
    /// Write one Rerun recording of all the runs here, each under /runs/<label>/. An
    /// existing file is refused.
    #[arg(long, value_name = "FILE.rrd")]
    pub out: Option<PathBuf>,
    /// The runs' labels, comma-separated, one per RUN (letters, digits, '-' and '_').
    /// Default: the folders' names (with their parent's when two are alike).
    #[arg(long, value_name = "A,B,...", value_delimiter = ',')]
    pub labels: Vec<String>,
    /// Output format.
    #[arg(long, value_enum, default_value_t = Format::Table)]
    pub format: Format,
}

/// `bikeloop clean`.
#[derive(Debug, Args)]
pub struct CleanArgs {
    /// Only list what would be removed.
    #[arg(long)]
    pub dry_run: bool,
}

/// `bikeloop bus`.
#[derive(Debug, Args)]
pub struct BusArgs {
    /// What to do.
    #[command(subcommand)]
    pub action: BusAction,
}

/// `bikeloop bus ...` actions.
#[derive(Debug, Subcommand)]
pub enum BusAction {
    /// Print the protocol: version, layout hash, every message's fields with offsets,
    /// types and docs, the topics, the control codes and every timeout.
    Schema {
        /// `json` (what the Python package checks itself against) or `markdown` (the
        /// tables of docs/protocol.md).
        #[arg(long, value_enum, default_value_t = SchemaFormat::Json)]
        format: SchemaFormat,
    },
}

/// Output format of `bikeloop bus schema`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum SchemaFormat {
    /// One JSON document.
    Json,
    /// Markdown tables.
    Markdown,
}

/// `bikeloop faults`.
#[derive(Debug, Args)]
pub struct FaultsArgs {
    /// Output format.
    #[arg(long, value_enum, default_value_t = Format::Table)]
    pub format: Format,
}

/// Output format for commands that print results.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Format {
    /// Human-readable table.
    Table,
    /// One JSON document on stdout.
    Json,
}

/// `bikeloop run`.
#[derive(Debug, Args)]
pub struct RunArgs {
    /// Scenario file (TOML). Default: the built-in seed mission.
    pub scenario: Option<PathBuf>,
    /// Compose every node in this one process, in lockstep, instead of one OS process per
    /// node over shared memory. Same results, faster.
    #[arg(long)]
    pub in_process: bool,
    /// Run id (letters, digits, '-'; at most 32): names the run's shared-memory resources.
    /// Default: a fresh one. Two runs at once need different ids.
    #[arg(long, value_name = "ID")]
    pub run_id: Option<String>,
    /// Pace the sim to the wall clock instead of lockstep: it does not wait for commands, and
    /// the nodes act on the latest data, as on a real robot. The summary reports the
    /// sensor-to-command latency and the deadline misses. Multi-process only.
    #[arg(long)]
    pub realtime: bool,
    /// With --realtime: sim seconds per wall-clock second, from 0.001 to 1000.
    #[arg(long, value_name = "X", default_value_t = 1.0, requires = "realtime", value_parser = realtime_speed)]
    pub speed: f64,
    /// Do not spawn this node; wait for one you start yourself with `bikeloop node ...`
    /// (your own estimator or controller). Repeatable.
    #[arg(long, value_enum, value_name = "NODE")]
    pub external: Vec<RoleArg>,
    /// Start a program of your own in a built-in node's place: ROLE=COMMAND, e.g.
    /// `controller='python3 stanley.py --gain 2.5'` (split like a shell, no expansion; run
    /// in the current folder), or ROLE=builtin for the built-in node whatever the
    /// scenario's `[nodes.ROLE]` says. The launcher starts and supervises it like its own
    /// nodes, with the run's BIKELOOP_* environment (docs/protocol.md); its output goes
    /// to nodes/ROLE.log in the run folder. Repeatable, once per role.
    #[arg(long = "node", value_name = "ROLE=COMMAND")]
    pub nodes: Vec<String>,
    /// The seed of every noise source of the run, instead of the scenario's `seed`: a whole
    /// number from 0 to 18446744073709551615.
    #[arg(long, value_name = "N", allow_negative_numbers = true, value_parser = seed)]
    pub seed: Option<u64>,
    /// How long every node (an external one included) has to join and say Ready [s], from
    /// 0.001 to 86400 (a day).
    #[arg(long = "startup-timeout", value_name = "SECONDS", default_value_t = shell::protocol::STARTUP_TIMEOUT.as_secs_f64(), value_parser = startup_timeout_s)]
    pub startup_timeout_s: f64,
    /// Output folder (summary.json, recording.rrd, log.mat, log.csv). Default: a fresh
    /// runs/<scenario name>/<n>/ per run, with runs/<scenario name>/latest pointing at it.
    /// A DIR that already holds files is refused unless --force.
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Write into an --out folder that already holds files, over those of the same names.
    #[arg(long, requires = "out")]
    pub force: bool,
    /// Do not write the Rerun recording (`recording.rrd` in the output folder).
    #[arg(long)]
    pub no_record: bool,
    /// Also stream the recording live to a running Rerun viewer, e.g.
    /// `rerun+http://127.0.0.1:9876/proxy` (start one with `rerun`).
    #[arg(long, value_name = "URL", value_parser = viewer_url)]
    pub connect: Option<String>,
    /// Inject a fault, after the scenario's `[[faults]]`: KIND@START..END[:k=v,...] with
    /// times in sim seconds, e.g. `lidar-dropout@20..25`, `ice@30..40:mu=0.2`,
    /// `kidnap@30:dx_m=5`. Repeatable. `bikeloop faults` lists every kind.
    #[arg(long = "fault", value_name = "SPEC")]
    pub faults: Vec<String>,
    /// Output format of the summary on stdout.
    #[arg(long, value_enum, default_value_t = Format::Table)]
    pub format: Format,
}

/// A node of a run on the command line: `sim`, `estimator`, `planner` or `controller`
/// (the roles are `faults::Node`; this only adds their help texts).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RoleArg(pub faults::Node);

impl ValueEnum for RoleArg {
    fn value_variants<'a>() -> &'a [Self] {
        &[
            RoleArg(faults::Node::Sim),
            RoleArg(faults::Node::Estimator),
            RoleArg(faults::Node::Planner),
            RoleArg(faults::Node::Controller),
        ]
    }

    fn to_possible_value(&self) -> Option<clap::builder::PossibleValue> {
        let help = match self.0 {
            faults::Node::Sim => "The physics world: owns time, publishes odometry and scans",
            faults::Node::Estimator => "The EKF: odometry + scans in, pose estimates out",
            faults::Node::Planner => "The Dubins planner: the mission path (latched), re-plans",
            faults::Node::Controller => "The path follower: pose estimates in, commands out",
        };
        Some(clap::builder::PossibleValue::new(self.0.name()).help(help))
    }
}

/// `bikeloop node`.
#[derive(Debug, Args)]
pub struct NodeArgs {
    /// Which node to run.
    #[arg(value_enum, value_name = "NODE")]
    pub role: RoleArg,
    /// The run to join (the launcher prints it; letters, digits and '-').
    #[arg(long, env = "BIKELOOP_RUN_ID")]
    pub run_id: String,
    /// The run's scenario file (the launcher writes it into the run's output folder).
    #[arg(long, value_name = "FILE", env = "BIKELOOP_SCENARIO")]
    pub scenario: PathBuf,
    /// Write this node's final report (message counters, the sim's verdict) here as JSON.
    #[arg(long, value_name = "FILE", env = "BIKELOOP_REPORT")]
    pub report: Option<PathBuf>,
    /// Sim only: pace to the wall clock at this many sim seconds per second (0.001 to
    /// 1000), and do not wait for commands (real-time mode).
    #[arg(long, value_name = "X", value_parser = realtime_speed)]
    pub realtime_speed: Option<f64>,
    /// Record this node's entities into this Rerun file (its part of the run's recording;
    /// the run id is the recording id).
    #[arg(long, value_name = "FILE", env = "BIKELOOP_RECORD")]
    pub record: Option<PathBuf>,
    /// Also stream this node's part to a running Rerun viewer at this URL.
    #[arg(long, value_name = "URL", value_parser = viewer_url, env = "BIKELOOP_CONNECT")]
    pub connect: Option<String>,
}

/// `bikeloop bench`.
#[derive(Debug, Args)]
pub struct BenchArgs {
    /// Scenario file. Default: the built-in seed mission.
    pub scenario: Option<PathBuf>,
    /// Runs per mode; the median is reported.
    #[arg(long, default_value_t = 5)]
    pub runs: usize,
    /// Raw bus round trips to time.
    #[arg(long, default_value_t = 10_000)]
    pub round_trips: usize,
    /// Only the in-process figures (with and without recording): a few seconds.
    #[arg(long)]
    pub in_process_only: bool,
    /// Also time the multi-process lockstep loop with the node processes pinned to CPUs,
    /// for each placement of the experiment (unpinned, sim+estimator | controller+planner,
    /// ...), `--runs` times each, interleaved.
    #[arg(long, conflicts_with = "in_process_only")]
    pub cpu_placements: bool,
}

/// `bikeloop bench-relay`.
#[derive(Debug, Args)]
pub struct BenchRelayArgs {
    /// The bench's run id.
    #[arg(long)]
    pub run_id: String,
    /// `estimator` (odometry -> estimate) or `controller` (estimate -> command).
    #[arg(long)]
    pub hop: String,
    /// Messages to forward before exiting.
    #[arg(long)]
    pub count: usize,
}

/// `bikeloop plan`.
#[derive(Debug, Args)]
pub struct PlanArgs {
    /// Scenario file (TOML). Default: the built-in seed mission.
    pub scenario: Option<PathBuf>,
    /// Output format.
    #[arg(long, value_enum, default_value_t = Format::Table)]
    pub format: Format,
    /// Also draw the world as an SVG picture into FILE: friction patches, walls, posts,
    /// waypoints with their headings and the planned path, coloured by how many posts the
    /// lidar sees from it. An existing FILE is refused unless --force.
    #[arg(long, value_name = "FILE")]
    pub svg: Option<PathBuf>,
    /// With --svg: write over an existing FILE.
    #[arg(long, requires = "svg")]
    pub force: bool,
}

/// `bikeloop check`.
#[derive(Debug, Args)]
pub struct CheckArgs {
    /// Scenario files to validate.
    #[arg(required = true)]
    pub scenarios: Vec<PathBuf>,
}

/// `bikeloop scenario`.
#[derive(Debug, Args)]
pub struct ScenarioArgs {
    /// What to do.
    #[command(subcommand)]
    pub action: ScenarioAction,
}

/// `bikeloop scenario ...` actions.
#[derive(Debug, Subcommand)]
pub enum ScenarioAction {
    /// Write a shipped scenario (default: the built-in seed mission) to stdout, to copy and
    /// edit: `bikeloop scenario print warehouse > my.toml`.
    Print {
        /// Which one (`bikeloop scenario list` names them all). Default: seed.
        #[arg(value_name = "NAME", default_value = "seed")]
        name: String,
    },
    /// Name every shipped scenario (the gallery), with what it exercises and its size.
    List {
        /// Output format.
        #[arg(long, value_enum, default_value_t = Format::Table)]
        format: Format,
    },
}

/// A real-time pacing speed, within [`shell::protocol::REALTIME_SPEEDS`].
fn realtime_speed(text: &str) -> Result<f64, String> {
    let speeds = shell::protocol::REALTIME_SPEEDS;
    let speed: f64 = text.parse().map_err(|_| "not a number".to_owned())?;
    if speeds.contains(&speed) {
        Ok(speed)
    } else {
        Err(format!(
            "must be from {} to {} sim seconds per wall-clock second",
            speeds.start(),
            speeds.end()
        ))
    }
}

/// The shortest `--startup-timeout` [s]. Far less than a node takes to start, but not 0: 1e-300 s
/// passed as "more than 0" and became a timeout of 0 ns.
const MIN_STARTUP_TIMEOUT_S: f64 = 0.001;

/// A startup timeout [s]: from [`MIN_STARTUP_TIMEOUT_S`] to
/// [`shell::protocol::MAX_STARTUP_TIMEOUT`].
fn startup_timeout_s(text: &str) -> Result<f64, String> {
    let max_s = shell::protocol::MAX_STARTUP_TIMEOUT.as_secs_f64();
    let seconds: f64 = text.parse().map_err(|_| "not a number".to_owned())?;
    if (MIN_STARTUP_TIMEOUT_S..=max_s).contains(&seconds) {
        Ok(seconds)
    } else {
        Err(format!("must be from {MIN_STARTUP_TIMEOUT_S} to {max_s} s"))
    }
}

/// A seed: a whole number from 0 to `u64::MAX` (a negative one is named as such, not taken
/// for a flag).
fn seed(text: &str) -> Result<u64, String> {
    text.parse().map_err(|_| {
        format!(
            "a seed is a whole number from 0 to {}, not `{text}`",
            u64::MAX
        )
    })
}

/// A running Rerun viewer's URL ([`record::viewer_uri`]).
fn viewer_url(text: &str) -> Result<String, String> {
    record::viewer_uri(text)
        .map(|_| text.to_owned())
        .map_err(|err| format!("{err:#}"))
}

#[cfg(test)]
mod tests {
    use clap::{CommandFactory, Parser};

    use super::{Cli, Command};

    /// The help line of `bikeloop SUBCOMMAND --FLAG`.
    fn help_of(subcommand: &str, flag: &str) -> String {
        let cli = Cli::command();
        let sub = cli.find_subcommand(subcommand).expect("subcommand");
        let arg = sub.get_arguments().find(|a| a.get_long() == Some(flag));
        arg.and_then(|a| a.get_help()).expect("help").to_string()
    }

    /// The limits the help lines state are the ones the parsers apply.
    #[test]
    fn the_flag_limits_are_what_the_help_lines_say() {
        let speeds = shell::protocol::REALTIME_SPEEDS;
        let speeds = format!("{} to {}", speeds.start(), speeds.end());
        let max_s = shell::protocol::MAX_STARTUP_TIMEOUT.as_secs_f64();
        let cases = [
            ("run", "speed", speeds.clone()),
            ("node", "realtime-speed", speeds),
            (
                "run",
                "startup-timeout",
                format!("from {} to {max_s}", super::MIN_STARTUP_TIMEOUT_S),
            ),
        ];
        for (subcommand, flag, limit) in cases {
            let help = help_of(subcommand, flag);
            assert!(
                help.contains(&limit),
                "{subcommand} --{flag}: {help:?} lacks {limit:?}"
            );
        }
    }

    /// Regression (a new user's `--seed -1`): clap took `-1` for a flag and suggested
    /// `-- -1`, which would be read as the scenario file. It is a value, refused as one.
    #[test]
    fn a_negative_seed_is_refused_as_a_seed() {
        let err = Cli::try_parse_from(["bikeloop", "run", "--seed", "-1"]).expect_err("-1");
        let text = err.to_string();
        assert!(text.contains("a seed is a whole number from 0"), "{text}");
        assert!(!text.contains("-- -1"), "{text}");
        let ok = Cli::try_parse_from(["bikeloop", "run", "--seed", "7"]).expect("7");
        assert!(matches!(ok.command, Command::Run(args) if args.seed == Some(7)));
    }

    /// The values the flag fuzzing sets (those of the scenario fuzzing,
    /// `runtime/tests/fuzz`, as command-line text, and the ends of the flags' ranges).
    const FUZZ_VALUES: &[&str] = &[
        "0",
        "-1",
        "1e308",
        "-1e308",
        "nan",
        "NaN",
        "inf",
        "-inf",
        "1e-300",
        "9223372036854775808",
        "x",
        "",
        "1",
        "0.001",
        "0.000999",
        "1000",
        "1000.001",
        "86400",
        "86400.001",
    ];

    /// The flag fuzzing (issue 27): each value-taking flag of `run` and `node` set to each
    /// fuzz value is refused by the parser (a usage error: exit 2, naming the flag, or the
    /// value when it starts with '-' and is taken for a flag), or
    /// parses to a value within the limits its help states, which the run then turns into a
    /// non-zero `Duration` without a panic. Regressions: 1e308 s panicked converting to a
    /// Duration; 1e-300 s passed and became a 0 ns startup timeout.
    #[test]
    fn fuzzed_flag_values_are_refused_or_within_their_limits() {
        let speeds = shell::protocol::REALTIME_SPEEDS;
        let max_s = shell::protocol::MAX_STARTUP_TIMEOUT.as_secs_f64();
        let node = ["node", "sim", "--run-id", "r", "--scenario", "s.toml"];
        let mut findings = Vec::new();
        for value in FUZZ_VALUES {
            let cases: [(Vec<&str>, &str); 6] = [
                (vec!["run", "--realtime", "--speed", value], "--speed"),
                (vec!["run", "--seed", value], "--seed"),
                (vec!["run", "--startup-timeout", value], "--startup-timeout"),
                (
                    [&node[..], &["--realtime-speed", value]].concat(),
                    "--realtime-speed",
                ),
                (vec!["run", "--format", value], "--format"),
                (vec!["run", "--external", value], "--external"),
            ];
            for (args, flag) in cases {
                let line = format!("bikeloop {}", args.join(" "));
                let parsed = std::panic::catch_unwind(|| {
                    Cli::try_parse_from(std::iter::once("bikeloop").chain(args.iter().copied()))
                });
                let problem = match parsed {
                    Err(_) => Some("the parser panicked".to_owned()),
                    Ok(Err(err)) if err.exit_code() != 2 => {
                        Some(format!("exit {}", err.exit_code()))
                    }
                    Ok(Err(err)) => {
                        let message = err.to_string();
                        // A value starting with '-' is taken for a flag: the error names it.
                        let taken_for_a_flag = value.starts_with('-')
                            && message.contains(&format!("unexpected argument '{}", &value[..2]));
                        (!message.contains(flag) && !taken_for_a_flag)
                            .then(|| format!("refused without naming {flag}: {message}"))
                    }
                    Ok(Ok(cli)) => match cli.command {
                        Command::Run(run) => {
                            let timeout = std::panic::catch_unwind(|| {
                                std::time::Duration::from_secs_f64(run.startup_timeout_s)
                            });
                            if !speeds.contains(&run.speed) {
                                Some(format!("speed {} accepted", run.speed))
                            } else if !timeout.is_ok_and(|t| {
                                t >= std::time::Duration::from_millis(1) && t.as_secs_f64() <= max_s
                            }) {
                                Some(format!(
                                    "startup timeout {} s accepted",
                                    run.startup_timeout_s
                                ))
                            } else {
                                None
                            }
                        }
                        Command::Node(node) => node
                            .realtime_speed
                            .filter(|speed| !speeds.contains(speed))
                            .map(|speed| format!("speed {speed} accepted")),
                        _ => Some("another subcommand".to_owned()),
                    },
                };
                if let Some(problem) = problem {
                    findings.push(format!("{line}: {problem}"));
                }
            }
        }
        assert!(findings.is_empty(), "{}", findings.join("\n"));
    }

    /// `--node ROLE=COMMAND` with each fuzz value, and with malformed and well-formed
    /// ROLE=COMMAND texts, through the parser `run` uses: refused with a message, or a
    /// role and a program, never a panic.
    #[test]
    fn fuzzed_node_flags_are_refused_or_parsed() {
        let forms = [
            "=",
            "controller=",
            "=python3 x.py",
            "controller=builtin",
            "sim=python3 x.py",
            "estimator='unterminated",
            "planner=a b 'c d'",
            "controller= \u{0} ",
            "controller=python3 x.py=y",
        ];
        let cwd = std::path::Path::new(".");
        for value in FUZZ_VALUES.iter().chain(&forms) {
            let cli = Cli::try_parse_from(["bikeloop", "run", "--node", value]);
            let parsed =
                std::panic::catch_unwind(|| runtime::outside_nodes::NodeChoice::parse(value, cwd));
            match parsed {
                Err(_) => panic!("--node {value:?}: the parser panicked"),
                Ok(Err(why)) => assert!(!why.is_empty(), "--node {value:?}: an empty message"),
                Ok(Ok(_)) => assert!(cli.is_ok(), "--node {value:?}"),
            }
        }
    }
}
