//! `bikeloop bench`: how fast the seed mission runs in process and as four processes, next
//! to the raw cost of the bus: a round trip over the same three hops
//! (sim -> estimator -> controller -> sim) with the same message types, measured here, in
//! the same invocation, on the same machine. It prints absolute figures and ratios.
//!
//! It also measures the floors the loop is judged against, in the same run: the physics
//! floor (the sim's steps alone, fixed command, no sensors) and each stage of the
//! in-process tick over the same run's inputs (`stages.rs`), the raw round trip
//! (`relay.rs`), and how many runs a second one and two threads get through (a sweep's
//! scaling).

mod multi;
mod relay;
mod stages;

use std::process::ExitCode;
use std::time::Instant;

use anyhow::{Context, bail};
use runtime::mission::{run_in_process, run_in_process_observed};
use runtime::scenario::Scenario;

use crate::cli::BenchArgs;
use crate::launch::cpu_placement::{CpuPlacement, EXPERIMENT, allowed_cpus};
use crate::launch::launcher::{LaunchOptions, new_run_id, run_multi_process};
use crate::output::print_stdout;

pub use relay::relay;

/// Runs `bikeloop bench`.
pub fn run(args: &BenchArgs) -> anyhow::Result<ExitCode> {
    let (scenario, _) = Scenario::load_or_seed(args.scenario.as_deref())?;
    if args.runs == 0 || args.round_trips == 0 {
        bail!("--runs and --round-trips must be at least 1");
    }
    let mut report = String::new();
    use std::fmt::Write as _;

    // In process, without and with recording to a file (the default of `bikeloop run`;
    // flush and footer included). The two are interleaved run by run, so that a slow spell
    // of the machine falls on both.
    let record_dir = tempfile_dir("recorded")?;
    let (mut in_process, mut recorded) = (Vec::new(), Vec::new());
    // Of the recorded runs: opening the stream (static world, blueprint), running the
    // mission with it (against the unrecorded run just before, pair by pair), and closing it
    // (the last flush, the writer catching up, the footer).
    let (mut opening, mut running, mut closing) = (Vec::new(), Vec::new(), Vec::new());
    let mut sim_time_s = 0.0;
    let mut ticks = 0;
    let mut recording_bytes = 0;
    for _ in 0..args.runs {
        let started = Instant::now();
        let outcome = run_in_process(&scenario)?;
        let unrecorded_s = started.elapsed().as_secs_f64();
        in_process.push(unrecorded_s);
        sim_time_s = outcome.sim_time_s;
        ticks = outcome.ticks;

        let file = record_dir.join("recording.rrd");
        let target = record::Target {
            file: Some(file.clone()),
            connect: None,
        };
        let started = Instant::now();
        let mut recorder = record::MissionRecorder::open(&scenario, &target, "bench")?;
        let opened_s = started.elapsed().as_secs_f64();
        run_in_process_observed(&scenario, &mut recorder)?;
        let ran_s = started.elapsed().as_secs_f64();
        recorder.close()?;
        let total_s = started.elapsed().as_secs_f64();
        recorded.push(total_s);
        opening.push(opened_s);
        running.push(ran_s - opened_s - unrecorded_s);
        closing.push(total_s - ran_s);
        recording_bytes = std::fs::metadata(&file).map_or(0, |m| m.len());
    }
    let control_ticks = (sim_time_s * scenario.sim.control_rate_hz).round().max(1.0);
    let in_process_s = median(&mut in_process);
    let recorded_s = median(&mut recorded);
    // What a longer mission would pay: the fixed cost of opening and closing the file, and
    // the cost per control tick while it runs.
    let running_extra_s = median(&mut running);
    let recording_line = format!(
        "in-process          {:>9.1} ms  {:+.1}%: open {:.1} ms and close {:.1} ms (the last flush and the footer), and while running {:+.1} us per control tick ({:+.1}%); file {:.1} MB",
        recorded_s * 1e3,
        (recorded_s / in_process_s - 1.0) * 100.0,
        median(&mut opening) * 1e3,
        median(&mut closing) * 1e3,
        running_extra_s / control_ticks * 1e6,
        running_extra_s / in_process_s * 100.0,
        recording_bytes as f64 / 1e6
    );
    let _ = writeln!(
        report,
        "bikeloop bench: mission `{}`, {sim_time_s:.2} s sim time, {ticks} physics steps, {control_ticks} control ticks; median of {} runs",
        scenario.name, args.runs
    );
    let in_process_per_tick_us = in_process_s / control_ticks * 1e6;
    let timing = Timing {
        sim_time_s,
        control_ticks,
    };
    let _ = writeln!(report, "{}", timing.line("  in-process", in_process_s));
    // The floors and stages, over the same inputs (stages.rs), median of the runs.
    let mut measured = Vec::with_capacity(args.runs);
    for _ in 0..args.runs {
        measured.push(stages::measure(&scenario)?);
    }
    let stage = |pick: fn(&stages::Stages) -> f64| {
        let mut values: Vec<f64> = measured.iter().map(pick).collect();
        median(&mut values)
    };
    let floor_s = stage(|s| s.physics_floor_s);
    let floor_per_tick_us = floor_s / control_ticks * 1e6;
    let _ = writeln!(
        report,
        "{} (the sim's steps alone: fixed command, no sensors)",
        timing.line("  physics floor", floor_s)
    );
    let _ = writeln!(
        report,
        "  in-process tick / physics floor: {:.2}",
        in_process_per_tick_us / floor_per_tick_us
    );
    let reference = measured.first().copied().unwrap_or_default();
    let mut split = Vec::new();
    let mut accounted_us = 0.0;
    for (k, (name, _)) in reference.of_the_tick().iter().enumerate() {
        let mut values: Vec<f64> = measured.iter().map(|s| s.of_the_tick()[k].1).collect();
        let us = median(&mut values) / control_ticks * 1e6;
        accounted_us += us;
        split.push(format!("{name} {us:.1}"));
    }
    let _ = writeln!(
        report,
        "  in-process tick by stage [us]: {}; the rest (links, hand-over) {:.1}",
        split.join(", "),
        in_process_per_tick_us - accounted_us
    );
    // The machine's speed drifts within seconds: one-thread and two-thread batches take
    // turns, and the ratio is the median of the pairs' ratios.
    let mut pairs = Vec::with_capacity(args.runs);
    for _ in 0..args.runs {
        pairs.push(sweep_scaling(&scenario, scaling_runs(args.runs))?);
    }
    let one = median(&mut pairs.iter().map(|p| p.0).collect::<Vec<_>>());
    let two = median(&mut pairs.iter().map(|p| p.1).collect::<Vec<_>>());
    let ratio = median(&mut pairs.iter().map(|p| p.1 / p.0).collect::<Vec<_>>());
    let _ = writeln!(
        report,
        "  sweep throughput: {one:.1} runs/s on 1 thread, {two:.1} runs/s on 2 threads \
         ({ratio:.2}x, the median of {} interleaved pairs of batches)",
        pairs.len()
    );

    if args.in_process_only {
        let _ = std::fs::remove_dir_all(&record_dir);
        let _ = writeln!(
            report,
            "  recording: with recording.rrd (budget: +15% of the run's wall time):\n    {recording_line}"
        );
        print_stdout(&report)?;
        return Ok(ExitCode::SUCCESS);
    }

    // Multi-process, lockstep, without and with every node recording its part (merged at
    // the end), interleaved the same way.
    let out_dir = tempfile_dir("plain")?;
    let multi = multi::medians(&scenario, &out_dir, &record_dir, args.runs)?;
    let _ = std::fs::remove_dir_all(&out_dir);
    let _ = std::fs::remove_dir_all(&record_dir);
    let multi_total_s = multi.total_s;
    let multi_loop_s = multi.loop_s;
    let multi_total_recorded_s = multi.total_recorded_s;
    let multi_loop_recorded_s = multi.loop_recorded_s;

    // The raw bus: three hops, same messages.
    let mut round_trips_us = relay::raw_round_trips(args.round_trips)?;
    round_trips_us.sort_by(f64::total_cmp);
    let rt_p50 = percentile(&round_trips_us, 0.5);
    let rt_p99 = percentile(&round_trips_us, 0.99);
    let per_tick_us = multi_loop_s / control_ticks * 1e6;

    let _ = writeln!(
        report,
        "{}",
        timing.line("  multi-process loop", multi_loop_s)
    );
    let _ = writeln!(
        report,
        "{} (the whole run: process start-up and handshake too)",
        timing.line("  multi-process total", multi_total_s)
    );
    let _ = writeln!(report, "{}", multi.overhead_line());
    let _ = writeln!(
        report,
        "  raw bus round trip (3 hops, {} trips): p50 {rt_p50:.1} us, p99 {rt_p99:.1} us",
        args.round_trips
    );
    let _ = writeln!(
        report,
        "  multi-process tick / (in-process tick + raw round trip): {:.2}",
        per_tick_us / (in_process_per_tick_us + rt_p50)
    );
    let _ = writeln!(
        report,
        "  recording: the figures above record nothing; with recording.rrd (budget: +15% of the run's wall time):"
    );
    let _ = writeln!(report, "    {recording_line}");
    let _ = writeln!(
        report,
        "    multi-process loop  {:>9.1} ms  {:+.1}%",
        multi_loop_recorded_s * 1e3,
        (multi_loop_recorded_s / multi_loop_s - 1.0) * 100.0
    );
    let _ = writeln!(
        report,
        "    multi-process total {:>9.1} ms  {:+.1}% (with the merge of the four parts)",
        multi_total_recorded_s * 1e3,
        (multi_total_recorded_s / multi_total_s - 1.0) * 100.0
    );
    if args.cpu_placements {
        let _ = writeln!(
            report,
            "  CPU placement of the node processes (the lockstep loop, median of {} runs each):",
            args.runs
        );
        for (placement, loop_s) in placement_medians(&scenario, args.runs)? {
            let _ = writeln!(
                report,
                "{}",
                timing.line(&format!("    {placement}"), loop_s)
            );
        }
    }
    print_stdout(&report)?;
    Ok(ExitCode::SUCCESS)
}

/// The mission a wall time is set against.
struct Timing {
    sim_time_s: f64,
    control_ticks: f64,
}

impl Timing {
    /// `label`, then the wall time, the real-time factor and the time per control tick.
    fn line(&self, label: &str, wall_s: f64) -> String {
        format!(
            "{label:<42} {:>9.1} ms  {:>8.0}x real time   {:>7.1} us per control tick",
            wall_s * 1e3,
            self.sim_time_s / wall_s,
            wall_s / self.control_ticks * 1e6
        )
    }
}

/// The median lockstep-loop wall time [s] of `runs` unrecorded multi-process runs under each
/// placement of the experiment this machine has the CPUs for, the placements interleaved run
/// by run so that a slow spell of the machine falls on all.
fn placement_medians(scenario: &Scenario, runs: usize) -> anyhow::Result<Vec<(&'static str, f64)>> {
    let cpus = allowed_cpus().context("reading the CPUs this process may use")?;
    let placements: Vec<CpuPlacement> = EXPERIMENT
        .into_iter()
        .filter(|p| p.slots_needed() <= cpus.len())
        .collect();
    let out_dir = tempfile_dir("placement")?;
    let mut times = vec![Vec::new(); placements.len()];
    for _ in 0..runs {
        for (placement, times) in placements.iter().zip(&mut times) {
            let options = LaunchOptions {
                run_id: new_run_id(),
                external: Vec::new(),
                startup_timeout: shell::protocol::STARTUP_TIMEOUT,
                realtime_speed: None,
                record: false,
                connect: None,
                cpu_placement: *placement,
            };
            let launched = run_multi_process(scenario, &out_dir, &options)?;
            times.push(launched.loop_wall_time_s);
        }
    }
    let _ = std::fs::remove_dir_all(&out_dir);
    Ok(placements
        .iter()
        .zip(&mut times)
        .map(|(placement, times)| (placement.name, median(times)))
        .collect())
}

/// Missions in each batch of the sweep-scaling figure for `--runs runs`: an even number, so
/// that the two threads get as many each, and at least 8.
fn scaling_runs(runs: usize) -> usize {
    2 * runs.max(4)
}

/// Runs the mission `runs` times on 1 thread and on 2 (seeds 0, 1, ..., the second
/// thread taking every other seed), as a sweep does: (runs/s on 1 thread, runs/s on 2).
fn sweep_scaling(scenario: &Scenario, runs: usize) -> anyhow::Result<(f64, f64)> {
    let with_seed = |seed: usize| Scenario {
        seed: seed as u64,
        ..scenario.clone()
    };
    let started = Instant::now();
    for seed in 0..runs {
        run_in_process(&with_seed(seed))?;
    }
    let one = runs as f64 / started.elapsed().as_secs_f64();
    let started = Instant::now();
    std::thread::scope(|scope| -> anyhow::Result<()> {
        let halves: Vec<_> = (0..2)
            .map(|half| {
                let with_seed = &with_seed;
                scope.spawn(move || -> anyhow::Result<()> {
                    for seed in (half..runs).step_by(2) {
                        run_in_process(&with_seed(seed))?;
                    }
                    Ok(())
                })
            })
            .collect();
        for half in halves {
            half.join()
                .map_err(|_| anyhow::anyhow!("a bench thread panicked"))??;
        }
        Ok(())
    })?;
    let two = runs as f64 / started.elapsed().as_secs_f64();
    Ok((one, two))
}

pub(super) fn median(values: &mut [f64]) -> f64 {
    values.sort_by(f64::total_cmp);
    percentile(values, 0.5)
}

fn percentile(sorted: &[f64], p: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    sorted[((sorted.len() - 1) as f64 * p).round() as usize]
}

fn tempfile_dir(what: &str) -> anyhow::Result<std::path::PathBuf> {
    let dir = std::env::temp_dir().join(format!("bikeloop-bench-{}-{what}", std::process::id()));
    std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
    Ok(dir)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Regression: with `--runs 5` the scaling ran 5 missions, 3 on one thread and 2 on
    /// the other, so two threads could not reach more than 5/3 = 1.67x of one.
    #[test]
    fn the_scaling_runs_split_evenly_over_two_threads() {
        for runs in 1..=12 {
            let total = scaling_runs(runs);
            let first = (0..total).step_by(2).count();
            let second = (1..total).step_by(2).count();
            assert_eq!(first, second, "--runs {runs}: {total} missions");
            assert!(total >= 8, "--runs {runs}: {total} missions");
        }
    }
}
