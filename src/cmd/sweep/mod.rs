//! `bikeloop sweep [FILE] --set KEY=V1,V2,... --seeds A..B`: the shell around
//! `sweep`. It reads the scenario, has the library build and validate every run
//! (exit 2 naming the key before anything runs), runs them on a pool of `--jobs` threads
//! (in-process, or each through the multi-process launcher), shows a progress bar with an
//! ETA on stderr, and writes `sweep.csv`, `sweep.json` and `sweep.svg`.
//!
//! A run that returns an error or panics (caught with `catch_unwind`) becomes a row with its
//! error. SIGINT/SIGTERM stop dispatching new runs; the running ones finish, what is done is
//! written with `interrupted: true`, and the exit code is 130. The statistics, the rows and
//! the plot are the library's; nothing here computes a figure.

use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::time::Instant;

use anyhow::Context;
use indicatif::{ProgressBar, ProgressStyle};
use runtime::mission::run_in_process;
use runtime::scenario::{SEED_SCENARIO_TOML, Source};
use serde::Serialize;
use sweep::{
    RunRecord, RunSpec, SeedRange, SetArg, SettingAggregate, SweepPlan, aggregate, csv, plot_key,
    plot_svg, table,
};

use crate::cli::{Format, SweepArgs};
use crate::exit::{self, Internal};
use crate::output::print_stdout;

/// Set by SIGINT/SIGTERM: stop dispatching new runs.
static INTERRUPTED: AtomicBool = AtomicBool::new(false);

extern "C" fn on_interrupt(_signal: libc::c_int) {
    INTERRUPTED.store(true, Ordering::SeqCst);
}

fn install_interrupt_handler() {
    let handler = on_interrupt as extern "C" fn(libc::c_int) as libc::sighandler_t;
    // SAFETY: the handler only stores to an atomic, which is async-signal-safe.
    unsafe {
        libc::signal(libc::SIGINT, handler);
        libc::signal(libc::SIGTERM, handler);
    }
}

fn interrupted() -> bool {
    INTERRUPTED.load(Ordering::SeqCst)
}

/// Runs `bikeloop sweep`.
pub fn run(args: &SweepArgs) -> anyhow::Result<ExitCode> {
    let (text, source) = match &args.scenario {
        Some(path) => (
            std::fs::read_to_string(path)
                .with_context(|| format!("cannot read scenario {}", path.display()))?,
            Source::File(path.clone()),
        ),
        None => (SEED_SCENARIO_TOML.to_owned(), Source::BuiltIn),
    };
    let sets = args
        .set
        .iter()
        .map(|arg| SetArg::parse(arg))
        .collect::<Result<Vec<_>, _>>()?;
    let seeds = SeedRange::parse(&args.seeds)?;
    let plan = SweepPlan::new(&text, &source, &sets, &seeds)?;
    let plot_index = plot_key(&plan, args.plot_x.as_deref())?;
    let jobs = match args.jobs {
        Some(0) => anyhow::bail!("--jobs must be >= 1 (got 0)"),
        Some(n) => n,
        None => std::thread::available_parallelism().map_or(1, std::num::NonZero::get),
    };
    let name = plan
        .settings
        .first()
        .map_or_else(|| "scenario".to_owned(), |s| s.scenario.name.clone());
    let out_dir = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("runs").join(format!("sweep-{name}")));
    std::fs::create_dir_all(&out_dir).map_err(|err| {
        Internal(format!(
            "cannot create the output folder {}: {err}",
            out_dir.display()
        ))
    })?;
    if let Some(setting) = plan.settings.first() {
        for warning in setting.scenario.warnings() {
            eprintln!("warning: {warning}");
        }
    }

    install_interrupt_handler();
    let runs = plan.runs();
    let progress = if args.format == Format::Json {
        ProgressBar::hidden()
    } else {
        // indicatif hides the bar itself when stderr is not a terminal.
        ProgressBar::new(runs.len() as u64)
    };
    progress.set_style(
        ProgressStyle::with_template(
            "[{elapsed_precise}] {wide_bar} {pos}/{len} runs, ETA {eta} {msg}",
        )
        .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let started = Instant::now();
    let records = if args.multi_process {
        let runs_dir = out_dir.join("runs");
        execute(&runs, jobs, &progress, |spec| {
            run_multi_process(&plan, spec, &runs_dir)
        })
    } else {
        execute(&runs, jobs, &progress, |spec| {
            Some(run_one_in_process(&plan, spec))
        })
    };
    progress.finish_and_clear();
    let wall_time_s = started.elapsed().as_secs_f64();
    let was_interrupted = interrupted() || records.len() < runs.len();

    let aggregates = aggregate(&plan, &records);
    let csv_path = out_dir.join("sweep.csv");
    write(&csv_path, &csv(&plan, &records))?;
    let plot_path = match plot_index {
        Some(index) if !aggregates.is_empty() => {
            let title = format!(
                "{name}: cross-track RMS vs {} ({} seeds)",
                plan.keys[index],
                plan.seeds.len()
            );
            match plot_svg(&plan, &aggregates, index, &title) {
                Ok(svg) => {
                    let path = out_dir.join("sweep.svg");
                    write(&path, &svg)?;
                    Some(path)
                }
                Err(err) => {
                    eprintln!("warning: no plot: {err}");
                    None
                }
            }
        }
        _ => None,
    };
    let document = SweepDocument {
        scenario: &name,
        source: source.to_string(),
        mode: if args.multi_process {
            "multi-process"
        } else {
            "in-process"
        },
        keys: &plan.keys,
        seeds: [seeds.0.start, seeds.0.end],
        jobs,
        runs_planned: runs.len(),
        runs_done: records.len(),
        runs_failed: records.iter().filter(|r| r.error.is_some()).count(),
        interrupted: was_interrupted,
        wall_time_s,
        plot: plot_path.as_ref().map(|p| p.display().to_string()),
        aggregates: &aggregates,
        runs: &records,
    };
    let json = serde_json::to_string_pretty(&document)?;
    let json_path = out_dir.join("sweep.json");
    write(&json_path, &format!("{json}\n"))?;

    match args.format {
        Format::Json => print_stdout(&format!("{json}\n"))?,
        Format::Table => {
            let mut text = format!(
                "sweep `{name}` ({} mode): {} of {} runs in {:.1} s on {jobs} jobs{}\n",
                document.mode,
                records.len(),
                runs.len(),
                wall_time_s,
                if was_interrupted {
                    " - INTERRUPTED"
                } else {
                    ""
                }
            );
            text.push_str(&table(&aggregates));
            text.push_str(&format!("wrote {}", csv_path.display()));
            text.push_str(&format!(", {}", json_path.display()));
            if let Some(path) = &plot_path {
                text.push_str(&format!(", {}", path.display()));
            }
            text.push('\n');
            print_stdout(&text)?;
        }
    }
    if was_interrupted {
        eprintln!(
            "interrupted: wrote the {} runs that were done",
            records.len()
        );
        return Ok(ExitCode::from(exit::INTERRUPTED));
    }
    Ok(ExitCode::SUCCESS)
}

/// `sweep.json`.
#[derive(Serialize)]
struct SweepDocument<'a> {
    scenario: &'a str,
    source: String,
    mode: &'static str,
    keys: &'a [String],
    /// `[A, B)`.
    seeds: [u64; 2],
    jobs: usize,
    runs_planned: usize,
    runs_done: usize,
    runs_failed: usize,
    interrupted: bool,
    wall_time_s: f64,
    plot: Option<String>,
    aggregates: &'a [SettingAggregate],
    runs: &'a [RunRecord],
}

/// Runs `run_one` over `runs` on `jobs` threads (an atomic index hands out the next run),
/// until all are done or an interrupt stops dispatching. `None` from `run_one` is a run
/// that was interrupted itself (not a row). The rows come back in plan order.
fn execute<F>(runs: &[RunSpec], jobs: usize, progress: &ProgressBar, run_one: F) -> Vec<RunRecord>
where
    F: Fn(&RunSpec) -> Option<RunRecord> + Sync,
{
    let next = AtomicUsize::new(0);
    let (sender, receiver) = std::sync::mpsc::channel::<Option<RunRecord>>();
    let mut records = Vec::with_capacity(runs.len());
    std::thread::scope(|scope| {
        for _ in 0..jobs.clamp(1, runs.len().max(1)) {
            let sender = sender.clone();
            let (next, run_one) = (&next, &run_one);
            scope.spawn(move || {
                while !interrupted() {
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
                if record.error.is_some() {
                    failed += 1;
                    progress.set_message(format!("({failed} failed)"));
                }
                records.push(record);
            }
            if interrupted() && !told {
                told = true;
                progress.println(
                    "interrupted: waiting for the running runs, then writing what is done",
                );
            }
        }
    });
    records.sort_by_key(|r| r.run);
    records
}

/// One run in this process; an error or a panic is the row's error.
fn run_one_in_process(plan: &SweepPlan, spec: &RunSpec) -> RunRecord {
    guarded(plan, spec, |scenario| {
        // Process faults cannot happen in one process: refuse them rather than ignore them.
        runtime::fault::validate(scenario, false)?;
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

/// One run through the launcher, with its own run id and folder. `None` when an interrupt
/// stopped it (it is then not a row, and dispatching stops).
fn run_multi_process(plan: &SweepPlan, spec: &RunSpec, runs_dir: &Path) -> Option<RunRecord> {
    let run_dir = runs_dir.join(format!("{:04}-seed{}", spec.index, spec.seed));
    let mut stopped = false;
    let record = guarded(plan, spec, |scenario| {
        std::fs::create_dir_all(&run_dir)
            .map_err(|err| format!("cannot create {}: {err}", run_dir.display()))?;
        let options = crate::launch::launcher::LaunchOptions {
            run_id: format!("sw{}-{}", std::process::id(), spec.index),
            external: Vec::new(),
            startup_timeout: shell::protocol::STARTUP_TIMEOUT,
            realtime_speed: None,
            record: false,
            connect: None,
        };
        match crate::launch::launcher::run_multi_process(scenario, &run_dir, &options) {
            Ok(launched) => Ok(launched.outcome),
            Err(err) => {
                if matches!(
                    err.downcast_ref::<crate::launch::launcher::LaunchError>(),
                    Some(crate::launch::launcher::LaunchError::Interrupted)
                ) {
                    stopped = true;
                }
                Err(format!("{err:#}"))
            }
        }
    });
    if stopped {
        // The launcher's own handler caught the signal; stop dispatching here too.
        INTERRUPTED.store(true, Ordering::SeqCst);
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

fn write(path: &Path, text: &str) -> anyhow::Result<()> {
    std::fs::write(path, text)
        .map_err(|err| Internal(format!("cannot write {}: {err}", path.display())).into())
}

#[cfg(test)]
mod tests {
    use super::*;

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
    fn errors_and_panics_become_rows_and_the_pool_keeps_order() {
        let plan = plan();
        let runs = plan.runs();
        let records = execute(&runs, 3, &ProgressBar::hidden(), |spec| {
            Some(guarded(&plan, spec, |scenario| match spec.index {
                1 => panic!("boom in run 1"),
                4 => Err(format!("planner refused seed {}", scenario.seed)),
                _ => Err("ok".to_owned()),
            }))
        });
        assert_eq!(records.len(), 6);
        assert_eq!(
            records.iter().map(|r| r.run).collect::<Vec<_>>(),
            vec![0, 1, 2, 3, 4, 5]
        );
        assert_eq!(records[1].error.as_deref(), Some("panicked: boom in run 1"));
        assert_eq!(records[4].error.as_deref(), Some("planner refused seed 1"));
        assert_eq!(records[4].setting, 1);
        assert!(records.iter().all(|r| !r.completed && r.metrics.is_none()));
    }
}
