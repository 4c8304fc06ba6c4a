//! `bikeloop sweep [FILE] --set KEY=V1,V2,... --seeds A..B`: the shell around
//! `sweep`. It reads the scenario, has the library build and validate every run
//! (exit 2 naming the key before anything runs), runs them on a pool of `--jobs` threads
//! (in-process, or each through the multi-process launcher), shows a progress bar with an
//! ETA on stderr, and writes `sweep.csv`, `sweep.json` and `sweep.svg`.
//!
//! Each finished run's row is appended to the folder's `rows.jsonl` and flushed at once
//! (`folder.rs`), and the results are written from that file at the end (`finalise.rs`), so
//! rows stream to disk and a killed sweep keeps what it finished: run again, it does only
//! the runs not done. `--shard K/N|auto` runs one slice of the grid into
//! `<out>/shard-K-of-N/`; `bikeloop sweep merge` (`merge.rs`) joins the slices; `--emit`
//! (`emit.rs`) prints the job files for Slurm or Kubernetes. This file reads the
//! scheduler's variables; the slicing, the fingerprints and the checks are the library's.
//!
//! A run that returns an error or panics (caught with `catch_unwind`) becomes a row with its
//! error. SIGINT/SIGTERM stop dispatching new runs; the running ones finish, what is done is
//! written with `interrupted: true`, and the exit code is 130. The statistics, the rows and
//! the plot are the library's; nothing here computes a figure.

mod emit;
mod finalise;
mod folder;
mod merge;

use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::time::Instant;

use anyhow::Context;
use indicatif::{ProgressBar, ProgressStyle};
use runtime::mission::run_in_process;
use runtime::preflight::{RunMode, preflight};
use runtime::scenario::{SEED_SCENARIO_TOML, Source};
use sweep::row_file::remaining;
use sweep::{
    RunRecord, RunSpec, SeedRange, Shard, ShardMeta, SweepInputs, SweepPlan, SweepSummary,
    plot_key, table,
};

use crate::cli::{Format, SweepAction, SweepArgs};
use crate::exit;
use crate::launch::launcher::RunEnd;
use crate::output::{copy_to_stdout, print_stdout};
use finalise::{Results, RowsSource, write_results};
use folder::SweepFolder;

/// The version every shard's fingerprint includes.
const VERSION: &str = env!("CARGO_PKG_VERSION");

fn interrupted() -> bool {
    crate::interrupt::requested()
}

/// Runs `bikeloop sweep` (or `bikeloop sweep merge`).
pub fn run(args: &SweepArgs) -> anyhow::Result<ExitCode> {
    if let Some(SweepAction::Merge(merge_args)) = &args.action {
        return merge::run(merge_args);
    }
    let inputs = read_inputs(args)?;
    let plan = inputs.plan()?;
    // A program of your own runs in its own process: such a sweep is multi-process.
    let multi_process = args.multi_process
        || plan
            .settings
            .iter()
            .any(|setting| !setting.scenario.nodes.is_empty());
    let mode = if multi_process {
        RunMode::MultiProcess
    } else {
        RunMode::InProcess
    };
    let scenario_folder = scenario_folder(args)?;
    for (index, setting) in plan.settings.iter().enumerate() {
        preflight(&setting.scenario, mode)
            .with_context(|| format!("setting {}", plan.label(index)))?;
        let mut scenario = setting.scenario.clone();
        scenario.nodes.resolve(&scenario_folder);
        crate::launch::launcher::check_programs(&scenario)
            .with_context(|| format!("setting {}", plan.label(index)))?;
    }
    let plot_index = plot_key(&plan, args.plot_x.as_deref())?;
    let jobs = match args.jobs {
        Some(0) => anyhow::bail!("--jobs must be >= 1 (got 0)"),
        Some(n) => n,
        None => std::thread::available_parallelism().map_or(1, std::num::NonZero::get),
    };
    let name = scenario_name(&plan);
    let sweep_dir = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("runs").join(format!("sweep-{name}")));
    if let Some(scheduler) = args.emit {
        return emit::run(args, scheduler, &inputs, &plan, &sweep_dir);
    }
    let shard = shard_of(args)?;
    let folder_dir = match args.shard {
        Some(_) => sweep_dir.join(shard.folder_name()),
        None => sweep_dir,
    };
    let meta = ShardMeta::new(&inputs, &plan, shard, VERSION);
    let mut folder = SweepFolder::open(&folder_dir, &meta, &plan)?;
    // What `run` puts in its summary's notes (e.g. the seed's zero lateral margin): a
    // property of the scenario, not a fault of this command, so a note, not a warning.
    if let Some(setting) = plan.settings.first() {
        for note in setting.scenario.warnings() {
            eprintln!("note: {note}");
        }
    }

    crate::interrupt::install();
    let shard_runs = shard.runs(&plan);
    let to_do = remaining(&shard_runs, &folder.index);
    let resumed = shard_runs.len() - to_do.len();
    if resumed > 0 {
        eprintln!(
            "resuming {}: {resumed} of its {} runs are done, {} to go",
            folder_dir.display(),
            shard_runs.len(),
            to_do.len()
        );
    }
    let progress = if args.format == Format::Json {
        ProgressBar::hidden()
    } else {
        // indicatif hides the bar itself when stderr is not a terminal.
        ProgressBar::new(shard_runs.len() as u64)
    };
    progress.set_style(
        ProgressStyle::with_template(
            "[{elapsed_precise}] {wide_bar} {pos}/{len} runs, ETA {eta} {msg}",
        )
        .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    progress.set_position(resumed as u64);
    progress.reset_eta();
    let started = Instant::now();
    let executed = if multi_process {
        let runs_dir = folder_dir.join("runs");
        execute(
            &to_do,
            jobs,
            &progress,
            |spec| run_multi_process(&plan, spec, &runs_dir, &scenario_folder),
            |record| folder.append(&record),
        )
    } else {
        execute(
            &to_do,
            jobs,
            &progress,
            |spec| Some(run_one_in_process(&plan, spec)),
            |record| folder.append(&record),
        )
    };
    progress.finish_and_clear();
    executed?;
    let wall_time_s = started.elapsed().as_secs_f64();
    let order: Vec<(usize, sweep::row_file::RowEntry)> = folder
        .entries_in_run_order()
        .into_iter()
        .map(|e| (0, e))
        .collect();
    let runs_done = order.len();
    let was_interrupted = interrupted() || runs_done < shard_runs.len();

    let mode = if multi_process {
        "multi-process"
    } else {
        "in-process"
    };
    let source = inputs.source.to_string();
    let summary = SweepSummary {
        scenario: &name,
        source: &source,
        mode,
        keys: &plan.keys,
        seeds: meta.seeds,
        jobs: Some(jobs),
        shard: args.shard.as_ref().map(|_| shard),
        shards_merged: None,
        fingerprint: &meta.fingerprint,
        runs_planned: shard_runs.len(),
        runs_done,
        runs_resumed: resumed,
        runs_failed: 0,
        interrupted: was_interrupted,
        wall_time_s,
        run_time_s: 0.0,
        plot: None,
        aggregates: &[],
    };
    let rows_file = folder.reader()?;
    let sources = [RowsSource {
        path: folder.rows_path(),
        file: &rows_file,
    }];
    let results = write_results(&folder_dir, &plan, plot_index, &order, &sources, summary)?;

    let mut title = format!(
        "sweep `{name}` ({mode} mode): {runs_done} of {} runs",
        shard_runs.len()
    );
    if args.shard.is_some() {
        title.push_str(&format!(" of shard {shard}"));
    }
    title.push_str(&format!(
        " in {wall_time_s:.1} s on {jobs} jobs{}{}",
        if resumed > 0 {
            format!(" ({resumed} done before)")
        } else {
            String::new()
        },
        if was_interrupted {
            " - INTERRUPTED"
        } else {
            ""
        }
    ));
    report(args.format, &title, &results)?;
    if was_interrupted {
        eprintln!(
            "interrupted: wrote the {runs_done} runs that were done; run the same command \
             again to do the rest"
        );
        return Ok(ExitCode::from(exit::INTERRUPTED));
    }
    Ok(ExitCode::SUCCESS)
}

/// The scenario's text and source, the flags as given, the seeds.
fn read_inputs(args: &SweepArgs) -> anyhow::Result<SweepInputs> {
    let (scenario_toml, source) = match &args.scenario {
        Some(path) => (
            std::fs::read_to_string(path)
                .with_context(|| format!("cannot read scenario {}", path.display()))?,
            Source::File(path.clone()),
        ),
        None => (SEED_SCENARIO_TOML.to_owned(), Source::BuiltIn),
    };
    let seeds = args
        .seeds
        .as_deref()
        .context("--seeds A..B is required (seeds A to B-1)")?;
    Ok(SweepInputs {
        scenario_toml,
        source,
        sets: args.set.clone(),
        seeds: SeedRange::parse(seeds)?,
        plot_x: args.plot_x.clone(),
        nodes: args.nodes.clone(),
        nodes_cwd: std::env::current_dir().context("reading the current folder")?,
    })
}

/// The folder `[nodes.*]` commands of the scenario file are relative to (the current
/// folder for the built-in scenario).
fn scenario_folder(args: &SweepArgs) -> anyhow::Result<PathBuf> {
    let folder = match args.scenario.as_ref().and_then(|path| path.parent()) {
        Some(parent) if !parent.as_os_str().is_empty() => parent.to_path_buf(),
        _ => PathBuf::from("."),
    };
    std::path::absolute(&folder)
        .with_context(|| format!("cannot make {} absolute", folder.display()))
}

fn scenario_name(plan: &SweepPlan) -> String {
    plan.settings
        .first()
        .map_or_else(|| "scenario".to_owned(), |s| s.scenario.name.clone())
}

/// The slice this invocation runs: `--shard K/N`, `--shard auto` (the scheduler's
/// variables), or the whole grid.
fn shard_of(args: &SweepArgs) -> anyhow::Result<Shard> {
    match args.shard.as_deref() {
        None => {
            if let Some(n) = args.shards {
                anyhow::bail!(
                    "--shards {n} goes with --emit (the job files' shard count) or with \
                     --shard auto (a Kubernetes Indexed Job's N); to run one slice give \
                     --shard K/{n}"
                );
            }
            Ok(Shard::WHOLE)
        }
        Some("auto") => Ok(Shard::from_env(
            |name| std::env::var(name).ok(),
            args.shards,
        )?),
        Some(text) => {
            let shard = Shard::parse(text)?;
            if let Some(n) = args.shards.filter(|&n| n != shard.count) {
                anyhow::bail!("--shards {n} disagrees with --shard {text}: drop --shards");
            }
            Ok(shard)
        }
    }
}

/// Prints the table or the whole `sweep.json`.
fn report(format: Format, title: &str, results: &Results) -> anyhow::Result<()> {
    match format {
        Format::Json => copy_to_stdout(&results.json_path),
        Format::Table => {
            let mut text = format!("{title}\n");
            text.push_str(&table(&results.aggregates));
            if results.runs_failed > 0 {
                text.push_str(&format!(
                    "{} runs failed with an error (their rows say why)\n",
                    results.runs_failed
                ));
            }
            text.push_str(&format!("wrote {}", results.csv_path.display()));
            text.push_str(&format!(", {}", results.json_path.display()));
            if let Some(path) = &results.plot_path {
                text.push_str(&format!(", {}", path.display()));
            }
            text.push('\n');
            print_stdout(&text)
        }
    }
}

/// Runs `run_one` over `runs` on `jobs` threads (an atomic index hands out the next run),
/// until all are done, an interrupt stops dispatching, or `sink` fails. Each row goes to
/// `sink` (on this thread) as soon as its run ends: in completion order. `None` from
/// `run_one` is a run that was interrupted itself (not a row). Returns the rows sunk, or
/// the sink's first error once the running runs have ended.
fn execute<F, S>(
    runs: &[RunSpec],
    jobs: usize,
    progress: &ProgressBar,
    run_one: F,
    mut sink: S,
) -> anyhow::Result<usize>
where
    F: Fn(&RunSpec) -> Option<RunRecord> + Sync,
    S: FnMut(RunRecord) -> anyhow::Result<()>,
{
    let next = AtomicUsize::new(0);
    let stop = AtomicBool::new(false);
    let (sender, receiver) = std::sync::mpsc::channel::<Option<RunRecord>>();
    let mut sunk = 0usize;
    let mut failure: Option<anyhow::Error> = None;
    std::thread::scope(|scope| {
        for _ in 0..jobs.clamp(1, runs.len().max(1)) {
            let sender = sender.clone();
            let (next, stop, run_one) = (&next, &stop, &run_one);
            scope.spawn(move || {
                while !interrupted() && !stop.load(Ordering::SeqCst) {
                    let Some(spec) = runs.get(next.fetch_add(1, Ordering::SeqCst)) else {
                        break;
                    };
                    if sender.send(run_one(spec)).is_err() {
                        break;
                    }
                }
            });
        }
        drop(sender);
        let (mut failed, mut told) = (0usize, false);
        for record in receiver {
            progress.inc(1);
            if let Some(record) = record {
                if failure.is_some() {
                    continue;
                }
                if record.error.is_some() {
                    failed += 1;
                    progress.set_message(format!("({failed} failed)"));
                }
                match sink(record) {
                    Ok(()) => sunk += 1,
                    Err(err) => {
                        stop.store(true, Ordering::SeqCst);
                        failure = Some(err);
                    }
                }
            }
            if interrupted() && !told {
                told = true;
                progress.println(
                    "interrupted: waiting for the running runs, then writing what is done",
                );
            }
        }
    });
    match failure {
        Some(err) => Err(err),
        None => Ok(sunk),
    }
}

/// One run in this process; an error or a panic is the row's error.
fn run_one_in_process(plan: &SweepPlan, spec: &RunSpec) -> RunRecord {
    guarded(plan, spec, |scenario| {
        run_in_process(scenario).map_err(|err| format!("{err:#}"))
    })
}

/// Times `body` on the run's scenario and turns its result, or its panic, into the row.
fn guarded<F>(plan: &SweepPlan, spec: &RunSpec, body: F) -> RunRecord
where
    F: FnOnce(&runtime::scenario::Scenario) -> Result<runtime::scoring::MissionOutcome, String>,
{
    let started = Instant::now();
    let result = match plan.scenario(spec) {
        Some(scenario) => match catch_unwind(AssertUnwindSafe(|| body(&scenario))) {
            Ok(result) => result,
            Err(payload) => Err(format!("panicked: {}", panic_message(payload.as_ref()))),
        },
        None => Err("no such setting".to_owned()),
    };
    RunRecord::new(plan, spec, result, started.elapsed().as_secs_f64())
}

/// One run through the launcher, with its own run id and folder (`[nodes.*]` commands of
/// the scenario file run relative to `scenario_folder`). `None` when an interrupt stopped
/// it (it is then not a row, and dispatching stops).
fn run_multi_process(
    plan: &SweepPlan,
    spec: &RunSpec,
    runs_dir: &Path,
    scenario_folder: &Path,
) -> Option<RunRecord> {
    let run_dir = runs_dir.join(format!("{:04}-seed{}", spec.index, spec.seed));
    let mut stopped = false;
    let record = guarded(plan, spec, |scenario| {
        let mut scenario = scenario.clone();
        scenario.nodes.resolve(scenario_folder);
        let scenario = &scenario;
        std::fs::create_dir_all(&run_dir)
            .map_err(|err| format!("cannot create {}: {err}", run_dir.display()))?;
        let options = crate::launch::launcher::LaunchOptions {
            run_id: format!("sw{}-{}", std::process::id(), spec.index),
            external: Vec::new(),
            startup_timeout: shell::protocol::STARTUP_TIMEOUT,
            realtime_speed: None,
            record: false,
            connect: None,
            cpu_placement: Default::default(),
        };
        match crate::launch::launcher::run_multi_process(scenario, &run_dir, &options) {
            Ok(launched) => match launched.ended {
                RunEnd::Finished => launched
                    .outcome
                    .ok_or_else(|| "the sim node left no report".to_owned()),
                RunEnd::Interrupted => {
                    stopped = true;
                    Err(RunEnd::Interrupted.message())
                }
                ended => Err(ended.message()),
            },
            Err(err) => Err(format!("{err:#}")),
        }
    });
    if stopped {
        // The launcher saw the interrupt (the flag is the process's one): stop here too.
        return None;
    }
    Some(record)
}

fn panic_message(payload: &(dyn std::any::Any + Send)) -> String {
    if let Some(text) = payload.downcast_ref::<&str>() {
        (*text).to_owned()
    } else if let Some(text) = payload.downcast_ref::<String>() {
        text.clone()
    } else {
        "(no message)".to_owned()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use sweep::SetArg;

    fn plan() -> SweepPlan {
        let sets = [SetArg::parse("controller.gain=1,2").expect("flag")];
        SweepPlan::new(
            SEED_SCENARIO_TOML,
            &Source::BuiltIn,
            &sets,
            &SeedRange::parse("0..3").expect("seeds"),
        )
        .expect("plan")
    }

    #[test]
    fn errors_and_panics_become_rows_and_each_row_is_sunk_once() {
        let plan = plan();
        let runs = plan.runs();
        let mut records = Vec::new();
        let sunk = execute(
            &runs,
            3,
            &ProgressBar::hidden(),
            |spec| {
                Some(guarded(&plan, spec, |scenario| match spec.index {
                    1 => panic!("boom in run 1"),
                    4 => Err(format!("planner refused seed {}", scenario.seed)),
                    _ => Err("ok".to_owned()),
                }))
            },
            |record| {
                records.push(record);
                Ok(())
            },
        )
        .expect("execute");
        assert_eq!(sunk, 6);
        records.sort_by_key(|r| r.run);
        assert_eq!(
            records.iter().map(|r| r.run).collect::<Vec<_>>(),
            vec![0, 1, 2, 3, 4, 5]
        );
        assert_eq!(records[1].error.as_deref(), Some("panicked: boom in run 1"));
        assert_eq!(records[4].error.as_deref(), Some("planner refused seed 1"));
        assert_eq!(records[4].setting, 1);
        assert!(records.iter().all(|r| !r.completed && r.metrics.is_none()));
    }

    #[test]
    fn a_sink_that_fails_stops_the_sweep_with_its_error() {
        let plan = plan();
        let runs = plan.runs();
        let result = execute(
            &runs,
            1,
            &ProgressBar::hidden(),
            |spec| Some(guarded(&plan, spec, |_| Err("ok".to_owned()))),
            |record| {
                if record.run == 2 {
                    anyhow::bail!("disk full at run {}", record.run)
                }
                Ok(())
            },
        );
        let message = format!("{:#}", result.expect_err("the sink failed"));
        assert_eq!(message, "disk full at run 2");
    }
}
