//! `bikeloop run [FILE]`: the mission closed loop, then `summary.json` in the output folder.
//!
//! By default one process per node over the bus (`launch::launcher::run_multi_process`);
//! `--in-process` composes the same node logic in this process (`mission::run_in_process`).
//! Both give the same figures and the same trajectory hash. Exit 0 when every waypoint was
//! reached, 1 when the mission failed, 2 for bad input, 3 when a node died.

use std::process::ExitCode;
use std::time::Instant;

use anyhow::Context;
use serde::Serialize;

use crate::cli::{Format, RunArgs};
use crate::exit::{self, Internal};
use crate::output::print_stdout;
use runtime::mission::{run_in_process, run_in_process_observed};
use runtime::node::EndReason;
use runtime::preflight::{RunMode, preflight};
use runtime::scenario::Scenario;
use runtime::scoring::MissionOutcome;

/// Runs `bikeloop run`.
pub fn run(args: &RunArgs) -> anyhow::Result<ExitCode> {
    let (mut scenario, source) = Scenario::load_or_seed(args.scenario.as_deref())?;
    // Everything that can be refused is refused here, before any folder or process exists.
    add_faults(&mut scenario, &args.faults)?;
    let mode = if args.in_process {
        RunMode::InProcess
    } else {
        RunMode::MultiProcess
    };
    check_flags(args)?;
    preflight(&scenario, mode).with_context(|| source.to_string())?;
    let out_dir = crate::output::run_folder(args.out.as_deref(), &scenario.name, args.force)?;

    let started = Instant::now();
    let (outcome, processes) = if args.in_process {
        let outcome = if args.no_record && args.connect.is_none() {
            run_in_process(&scenario)
        } else {
            let target = record::Target {
                file: (!args.no_record).then(|| out_dir.join("recording.rrd")),
                connect: args.connect.clone(),
            };
            let mut recorder =
                record::MissionRecorder::open(&scenario, &target, &in_process_id(&scenario))?;
            let outcome = run_in_process_observed(&scenario, &mut recorder);
            // The run's own error first: a recorder error ends the run too, and closing
            // then reports it again.
            let closed = recorder.close();
            outcome.and_then(|outcome| closed.map(|()| outcome))
        };
        (outcome.with_context(|| format!("running {source}"))?, None)
    } else {
        let run_id = match &args.run_id {
            Some(id) => id.clone(),
            None => crate::launch::launcher::new_run_id(),
        };
        let options = crate::launch::launcher::LaunchOptions {
            run_id: run_id.clone(),
            external: args.external.iter().map(|role| role.0).collect(),
            startup_timeout: std::time::Duration::from_secs_f64(args.startup_timeout_s),
            realtime_speed: args.realtime.then_some(args.speed),
            record: !args.no_record,
            connect: args.connect.clone(),
            cpu_placement: Default::default(),
        };
        let launched = crate::launch::launcher::run_multi_process(&scenario, &out_dir, &options)
            .map_err(
                |err| match err.downcast::<crate::launch::launcher::LaunchError>() {
                    Ok(crate::launch::launcher::LaunchError::Interrupted) => {
                        anyhow::Error::new(exit::Interrupted)
                    }
                    Ok(died) => anyhow::Error::new(exit::NodeDied(died.to_string())),
                    Err(other) => other.context(format!("running {source} (run id {run_id})")),
                },
            )?;
        let processes = Processes {
            loop_wall_time_s: launched.loop_wall_time_s,
            loop_real_time_factor: launched.outcome.sim_time_s
                / launched.loop_wall_time_s.max(f64::MIN_POSITIVE),
            realtime: launched.realtime,
            run_id: launched.run_id,
            nodes: launched.nodes,
        };
        (launched.outcome, Some(processes))
    };
    let wall_time_s = started.elapsed().as_secs_f64();

    let summary = Summary {
        scenario: scenario.name.clone(),
        seed: scenario.seed,
        mode: if processes.is_some() {
            "multi-process"
        } else {
            "in-process"
        },
        recording: (!args.no_record).then(|| out_dir.join("recording.rrd").display().to_string()),
        recording_id: (!args.no_record || args.connect.is_some()).then(|| {
            processes
                .as_ref()
                .map_or_else(|| in_process_id(&scenario), |p| p.run_id.clone())
        }),
        processes,
        notes: scenario.warnings(),
        completed: outcome.end_reason == EndReason::Completed,
        wall_time_s,
        real_time_factor: outcome.sim_time_s / wall_time_s.max(f64::MIN_POSITIVE),
        outcome: &outcome,
    };
    if summary.processes.is_none() {
        // In multi-process runs the sim node writes the log itself.
        crate::output::write_logs(&out_dir, &outcome)?;
    }
    let json = serde_json::to_string_pretty(&summary)?;
    let summary_path = out_dir.join("summary.json");
    std::fs::write(&summary_path, format!("{json}\n"))
        .map_err(|err| Internal(format!("cannot write {}: {err}", summary_path.display())))?;
    match args.format {
        Format::Json => print_stdout(&format!("{json}\n"))?,
        Format::Table => print_stdout(&summary.table(&summary_path))?,
    }
    Ok(if summary.completed {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(exit::MISSION_FAILED)
    })
}

/// Appends the `--fault` SPECs to the scenario's schedule ([`preflight`] then checks the
/// whole schedule for the run's mode).
fn add_faults(scenario: &mut Scenario, specs: &[String]) -> anyhow::Result<()> {
    for spec in specs {
        let fault = faults::parse_spec(spec).map_err(|err| {
            anyhow::anyhow!("--fault {spec}: {err} (`bikeloop faults` lists every kind)")
        })?;
        scenario.faults.faults.push(fault);
    }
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

/// The multi-process part of `summary.json`.
#[derive(Debug, Serialize)]
struct Processes {
    run_id: String,
    /// The sim loop alone, Start to Finished, without process start-up [s].
    loop_wall_time_s: f64,
    /// Sim time over that loop time.
    loop_real_time_factor: f64,
    #[serde(skip_serializing_if = "Option::is_none")]
    realtime: Option<shell::RealtimeStats>,
    nodes: Vec<crate::launch::launcher::NodeSummary>,
}

/// `summary.json`.
#[derive(Debug, Serialize)]
struct Summary<'a> {
    scenario: String,
    seed: u64,
    mode: &'static str,
    /// The Rerun recording written (`null` with --no-record).
    recording: Option<String>,
    /// Its recording id (the run id when multi-process).
    #[serde(skip_serializing_if = "Option::is_none")]
    recording_id: Option<String>,
    #[serde(flatten, skip_serializing_if = "Option::is_none")]
    processes: Option<Processes>,
    /// What the scenario's check found worth knowing but not wrong (e.g. no lateral
    /// acceleration margin on the arcs); `bikeloop check` and `plan` print them as warnings.
    notes: Vec<String>,
    completed: bool,
    wall_time_s: f64,
    real_time_factor: f64,
    #[serde(flatten)]
    outcome: &'a MissionOutcome,
}

impl Summary<'_> {
    fn table(&self, path: &std::path::Path) -> String {
        use std::fmt::Write as _;
        let o = self.outcome;
        let mut out = String::new();
        let _ = writeln!(
            out,
            "mission `{}` (seed {}, {}): {} - {} of {} waypoints in {:.2} s sim time",
            self.scenario,
            self.seed,
            self.mode,
            if self.completed {
                "completed"
            } else {
                "FAILED"
            },
            o.waypoints_reached,
            o.waypoints_total,
            o.sim_time_s
        );
        let _ = writeln!(out, "  ended: {:?}", o.end_reason);
        for w in &o.waypoints {
            let _ = writeln!(
                out,
                "  waypoint {}: t {:.2} s, position error {:.3} m, heading error {:.2} deg",
                w.waypoint, w.time_s, w.position_error_m, w.heading_error_deg
            );
        }
        let e = &o.estimator;
        let _ = writeln!(
            out,
            "  EKF: RMSE x {:.3} m, y {:.3} m, heading {:.4} rad; max position error {:.3} m; NEES {:.2} (3 if consistent), NIS {:.2} ({:.3} if consistent under the gate); {} updates ({} inflated by the soft gate), {} gated, {} invalid",
            e.rmse_x_m,
            e.rmse_y_m,
            e.rmse_heading_rad,
            e.max_position_error_m,
            e.nees_mean,
            e.nis_mean,
            e.nis_consistent_mean,
            e.updates,
            e.inflated,
            e.gated,
            e.rejected_invalid
        );
        let c = &o.controller;
        let _ = writeln!(
            out,
            "  tracking (true pose): cross-track RMS {:.3} m, max {:.3} m; control effort {:.1}",
            c.cte_rms_m, c.cte_max_m, c.control_effort
        );
        let slip = &o.slip;
        let _ = writeln!(
            out,
            "  tyres: max slip angle front {:.1} deg, rear {:.1} deg; max slip ratio rear {:.3}; min mu {:.2}; {:.2} s on low friction",
            slip.max_abs_slip_angle_rad[0].to_degrees(),
            slip.max_abs_slip_angle_rad[1].to_degrees(),
            slip.max_abs_slip_ratio_rear,
            slip.min_mu[0].min(slip.min_mu[1]),
            slip.time_on_low_friction_s
        );
        let _ = writeln!(
            out,
            "  dead reckoning from the same odometry: final error {:.3} m, max {:.3} m",
            o.odometry_only_final_error_m, o.odometry_only_max_error_m
        );
        if o.replans > 0 || o.reinitialisations > 0 {
            let _ = writeln!(
                out,
                "  recovery: {} re-plan(s); the EKF re-initialised itself from the lidar {} time(s)",
                o.replans, o.reinitialisations
            );
        }
        for f in &o.faults {
            let e = &f.effects;
            let recovered = f.recovered_after_s.map_or_else(
                || "not recovered".to_owned(),
                |s| format!("recovered after {s:.2} s"),
            );
            let rmse = f
                .position_rmse_in_window_m
                .map_or_else(|| "n/a".to_owned(), |v| format!("{v:.3} m"));
            let _ = writeln!(
                out,
                "  fault {} `{}`: in window {} gated / {} accepted, position RMSE {rmse}; max error {:.3} m, {recovered}",
                f.index, f.spec, f.gated_in_window, f.updates_in_window, f.max_position_error_m
            );
            let mut did = Vec::new();
            for (n, what) in [
                (e.scans_dropped, "scans dropped"),
                (e.observations_removed, "observations removed"),
                (e.observations_corrupted, "observations corrupted"),
                (e.spurious_added, "spurious observations"),
                (e.odometry_samples_altered, "odometry samples altered"),
                (e.samples_frozen, "samples frozen"),
                (e.samples_delayed, "samples delayed"),
                (e.messages_dropped, "messages dropped"),
                (e.messages_delayed, "messages delayed"),
                (f.braked_ticks, "ticks braking for a stale estimate"),
            ] {
                if n > 0 {
                    did.push(format!("{n} {what}"));
                }
            }
            if let Some(d) = f.detected_after_s {
                did.push(format!("divergence detected {d:.2} s after the start"));
            }
            if let Some(r) = f.reinitialised_after_s {
                did.push(format!("EKF re-initialised {r:.2} s after the start"));
            }
            if !did.is_empty() {
                let _ = writeln!(out, "      {}", did.join(", "));
            }
        }
        let _ = writeln!(
            out,
            "  wall time {:.3} s, {:.0}x real time; trajectory hash {}",
            self.wall_time_s, self.real_time_factor, o.trajectory_hash
        );
        if let Some(processes) = &self.processes {
            let _ = writeln!(
                out,
                "  processes (run id {}): the lockstep loop took {:.3} s, {:.0}x real time; the rest was start-up",
                processes.run_id, processes.loop_wall_time_s, processes.loop_real_time_factor
            );
            for node in &processes.nodes {
                let dropped: u64 = node.topics.values().map(|c| c.dropped).sum();
                let rejected: u64 = node.topics.values().map(|c| c.rejected).sum();
                let exit = node
                    .exit
                    .map_or_else(|| "external".to_owned(), |e| e.to_string());
                let _ = writeln!(
                    out,
                    "    {:<10} {exit}; {dropped} dropped, {rejected} rejected",
                    node.name
                );
            }
            if let Some(rt) = &processes.realtime {
                let _ = writeln!(
                    out,
                    "  real time x{}: sensor-to-command latency p50 {:.3} ms, p99 {:.3} ms; {} deadline misses, {} late ticks",
                    rt.speed,
                    rt.latency_p50_ms,
                    rt.latency_p99_ms,
                    rt.deadline_misses,
                    rt.late_ticks
                );
            }
        }
        for note in &self.notes {
            let _ = writeln!(out, "  note: {note}");
        }
        let _ = writeln!(out, "  wrote {}", path.display());
        if let Some(recording) = &self.recording {
            let _ = writeln!(
                out,
                "  recording: {recording} (open it with `rerun {recording}`)"
            );
        }
        out
    }
}
