//! `bikeloop run [FILE]`: the mission closed loop, then `summary.json` in the output folder.
//!
//! By default one process per node over the bus (`launch::launcher::run_multi_process`);
//! `--in-process` composes the same node logic in this process (`mission::run_in_process`).
//! Both give the same figures and the same trajectory hash. Every end writes
//! `summary.json` (`summary.rs`): exit 0 when every waypoint was reached, 1 when the
//! mission failed, 2 for bad input (nothing ran), 3 when a node died, hung or left, 4 when
//! an output could not be written, 130 when interrupted.

mod summary;

use std::process::ExitCode;
use std::time::Instant;

use anyhow::Context;

use crate::cli::{Format, RunArgs};
use crate::exit::{self, Internal};
use crate::launch::launcher::{LaunchOptions, RunEnd, new_run_id, run_multi_process};
use crate::output::print_stdout;
use runtime::mission::run_in_process_until;
use runtime::node::EndReason;
use runtime::outside_nodes::NodeChoice;
use runtime::preflight::{RunMode, preflight};
use runtime::scenario::Scenario;
use runtime::scoring::MissionOutcome;
use summary::{Processes, Summary};

/// Runs `bikeloop run`.
pub fn run(args: &RunArgs) -> anyhow::Result<ExitCode> {
    let (mut scenario, source) = Scenario::load_or_seed(args.scenario.as_deref())?;
    // Everything that can be refused is refused here, before any folder or process exists.
    add_faults(&mut scenario, &args.faults)?;
    apply_node_flags(&mut scenario, &args.nodes)?;
    if let Some(seed) = args.seed {
        scenario.seed = seed;
    }
    let mode = if args.in_process {
        RunMode::InProcess
    } else {
        RunMode::MultiProcess
    };
    check_flags(args)?;
    preflight(&scenario, mode).with_context(|| source.to_string())?;
    if !args.in_process {
        crate::launch::launcher::check_programs(&scenario).with_context(|| source.to_string())?;
    }
    let out_dir = crate::output::run_folder(args.out.as_deref(), &scenario.name, args.force)?;

    let started = Instant::now();
    let launched = if args.in_process {
        // Ctrl-C ends the run at the next tick, scored so far (the summary says so).
        crate::interrupt::install();
        let outcome = run_one_in_process(&scenario, args, &out_dir)
            .with_context(|| format!("running {source}"))?;
        Launched::in_process(outcome)
    } else {
        let run_id = args.run_id.clone().unwrap_or_else(new_run_id);
        let options = LaunchOptions {
            run_id: run_id.clone(),
            external: args.external.iter().map(|role| role.0).collect(),
            startup_timeout: std::time::Duration::from_secs_f64(args.startup_timeout_s),
            realtime_speed: args.realtime.then_some(args.speed),
            record: !args.no_record,
            connect: args.connect.clone(),
            cpu_placement: Default::default(),
        };
        let launched = run_multi_process(&scenario, &out_dir, &options)
            .with_context(|| format!("running {source} (run id {run_id})"))?;
        Launched::multi_process(launched)
    };
    let wall_time_s = started.elapsed().as_secs_f64();

    let outcome = launched.outcome.as_ref();
    let summary = Summary {
        scenario: scenario.name.clone(),
        seed: scenario.seed,
        mode: if launched.processes.is_some() {
            "multi-process"
        } else {
            "in-process"
        },
        recording: (!args.no_record && launched.recording_merged)
            .then(|| out_dir.join("recording.rrd").display().to_string()),
        recording_id: (!args.no_record || args.connect.is_some()).then(|| {
            launched
                .processes
                .as_ref()
                .map_or_else(|| in_process_id(&scenario), |p| p.run_id.clone())
        }),
        notes: scenario.warnings(),
        completed: launched.ended == RunEnd::Finished
            && outcome.is_some_and(|o| o.end_reason == EndReason::Completed),
        ended: launched.ended.clone(),
        wall_time_s,
        real_time_factor: outcome.map_or(0.0, |o| o.sim_time_s)
            / wall_time_s.max(f64::MIN_POSITIVE),
        processes: launched.processes,
        outcome,
    };
    if summary.processes.is_none()
        && let Some(outcome) = outcome
    {
        // In multi-process runs the sim node writes the log itself.
        crate::output::write_logs(&out_dir, outcome)?;
    }
    let json = serde_json::to_string_pretty(&summary)?;
    let summary_path = out_dir.join("summary.json");
    crate::output::write_atomically(&summary_path, format!("{json}\n").as_bytes())?;
    match args.format {
        Format::Json => print_stdout(&format!("{json}\n"))?,
        Format::Table => print_stdout(&summary.table(&summary_path))?,
    }
    if let Some(failed) = launched.output_failed {
        return Err(Internal(failed).into());
    }
    match &summary.ended {
        RunEnd::Finished => Ok(if summary.completed {
            ExitCode::SUCCESS
        } else {
            ExitCode::from(exit::MISSION_FAILED)
        }),
        RunEnd::Interrupted => {
            eprintln!(
                "interrupted: the run was stopped in order; {} has what ran",
                summary_path.display()
            );
            Ok(ExitCode::from(exit::INTERRUPTED))
        }
        ended => {
            eprintln!("error: {}", ended.message());
            if let Some(tail) = &launched.log_tail {
                eprintln!("{tail}");
            }
            eprintln!("{} has what ran up to then", summary_path.display());
            Ok(ExitCode::from(exit::NODE_DIED))
        }
    }
}

/// What either mode gives the summary.
struct Launched {
    ended: RunEnd,
    outcome: Option<MissionOutcome>,
    processes: Option<Processes>,
    log_tail: Option<String>,
    output_failed: Option<String>,
    recording_merged: bool,
}

impl Launched {
    fn in_process(outcome: MissionOutcome) -> Self {
        Self {
            ended: if outcome.end_reason == EndReason::Stopped {
                RunEnd::Interrupted
            } else {
                RunEnd::Finished
            },
            outcome: Some(outcome),
            processes: None,
            log_tail: None,
            output_failed: None,
            recording_merged: true,
        }
    }

    fn multi_process(launched: crate::launch::launcher::LaunchOutcome) -> Self {
        let sim_time_s = launched.outcome.as_ref().map_or(0.0, |o| o.sim_time_s);
        Self {
            processes: Some(Processes {
                loop_wall_time_s: launched.loop_wall_time_s,
                loop_real_time_factor: sim_time_s
                    / launched.loop_wall_time_s.max(f64::MIN_POSITIVE),
                realtime: launched.realtime,
                timings: launched.timings,
                run_id: launched.run_id,
                nodes: launched.nodes,
            }),
            ended: launched.ended,
            outcome: launched.outcome,
            log_tail: launched.log_tail,
            output_failed: launched.output_failed,
            recording_merged: launched.recording_merged,
        }
    }
}

/// The in-process run, recorded unless `--no-record` (and not streamed).
fn run_one_in_process(
    scenario: &Scenario,
    args: &RunArgs,
    out_dir: &std::path::Path,
) -> anyhow::Result<MissionOutcome> {
    let interrupted = || crate::interrupt::requested();
    if args.no_record && args.connect.is_none() {
        return run_in_process_until(scenario, &mut (), &interrupted);
    }
    let target = record::Target {
        file: (!args.no_record).then(|| out_dir.join("recording.rrd")),
        connect: args.connect.clone(),
    };
    let mut recorder = record::MissionRecorder::open(scenario, &target, &in_process_id(scenario))?;
    let outcome = run_in_process_until(scenario, &mut recorder, &interrupted);
    // The run's own error first: a recorder error ends the run too, and closing then
    // reports it again.
    let closed = recorder.close();
    outcome.and_then(|outcome| closed.map(|()| outcome))
}

/// Appends the `--fault` SPECs to the scenario's schedule ([`preflight`] then checks the
/// whole schedule for the run's mode).
fn add_faults(scenario: &mut Scenario, specs: &[String]) -> anyhow::Result<()> {
    for spec in specs {
        let fault = faults::parse_spec(spec).map_err(|err| {
            let err = err.to_string();
            // Said once: the unknown-kind error names `bikeloop faults` itself.
            let hint = if err.contains("`bikeloop faults`") {
                ""
            } else {
                " (`bikeloop faults` lists every kind)"
            };
            anyhow::anyhow!("--fault {spec}: {err}{hint}")
        })?;
        scenario.faults.faults.push(fault);
    }
    Ok(())
}

/// Applies the `--node ROLE=COMMAND` flags (at most one per role) to `[nodes]`.
fn apply_node_flags(scenario: &mut Scenario, flags: &[String]) -> anyhow::Result<()> {
    let cwd = std::env::current_dir().context("reading the current folder")?;
    let mut choices: Vec<(faults::Node, NodeChoice)> = Vec::new();
    for flag in flags {
        let (role, choice) =
            NodeChoice::parse(flag, &cwd).map_err(|why| anyhow::anyhow!("--node {why}"))?;
        // Named as the flag it came from, not as the scenario's `[nodes]`.
        if let NodeChoice::Program(program) = &choice {
            crate::launch::launcher::check_program(program)
                .map_err(|why| anyhow::anyhow!("--node {}: {why}", role.name()))?;
        }
        if choices.iter().any(|(r, _)| *r == role) {
            anyhow::bail!(
                "--node {}: given twice (one program per role in a run; `bikeloop sweep` \
                 compares several)",
                role.name()
            );
        }
        choices.push((role, choice));
    }
    scenario.nodes.apply(&choices);
    Ok(())
}

/// The flag combinations and values a run refuses.
fn check_flags(args: &RunArgs) -> anyhow::Result<()> {
    if args.in_process {
        if !args.external.is_empty() {
            anyhow::bail!("--external needs a multi-process run: drop --in-process");
        }
        if args.realtime {
            anyhow::bail!("--realtime needs a multi-process run: drop --in-process");
        }
        if args.run_id.is_some() {
            anyhow::bail!("--run-id names a multi-process run's bus: drop --in-process");
        }
    }
    if let Some(role) = args.external.iter().find(|r| r.0 == faults::Node::Sim) {
        anyhow::bail!(
            "--external {}: the sim cannot be replaced (it owns time and the truth)",
            role.0.name()
        );
    }
    if let Some(run_id) = &args.run_id {
        bus::run_prefix(run_id).map_err(|err| anyhow::anyhow!("--run-id: {err}"))?;
    }
    if let Some(url) = &args.connect {
        record::check_viewer_answers(url).with_context(|| format!("--connect {url}"))?;
    }
    Ok(())
}

/// The recording id of an in-process run: the same scenario and seed give the same id
/// (a multi-process run uses its run id).
fn in_process_id(scenario: &Scenario) -> String {
    let name: String = scenario
        .name
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' {
                c
            } else {
                '-'
            }
        })
        .collect();
    format!("bikeloop-{name}-{}", scenario.seed)
}
