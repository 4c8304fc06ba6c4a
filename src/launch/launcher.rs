//! `bikeloop run` without `--in-process`: one OS process per node, in lockstep over the bus.
//!
//! In order: take the run id ([`bus::RunLock`]: a second run with the same id is refused
//! at once, naming the holder) and remove what dead runs left; create every service of
//! the run with its limits (so only the run's own nodes can publish on it); write the
//! run's scenario; start the nodes (`spawn.rs`: built-in, yours, or `--external`); wait
//! for every Ready and say Start (`handshake.rs`); watch the children, the heartbeats and
//! the control messages until the sim says Finished or something fails (`watch.rs`); stop
//! every node and read their reports (`ending.rs`). However it ends, the run's shared
//! memory is removed, the recording merged, and a [`LaunchOutcome`] says how it ended,
//! with the figures up to the last scored tick. The protocol and its numbers:
//! `docs/protocol.md`, `shell::protocol`.

use std::path::Path;
use std::time::{Duration, Instant};

use anyhow::Context;
use bus::{Bus, ControlKind, Topic};
use runtime::scenario::Scenario;
use shell::protocol::{STOP_GRACE, StopReason};

use super::cpu_placement::{allowed_cpus, pin};
use super::ending::{merge_recording, run_end_of, stop_and_collect};
pub use super::options::LaunchOptions;
pub use super::outcome::{LaunchOutcome, NodeSummary, RunEnd, Timings};
use super::spawn::{NodePlan, RunContext, Taker};
pub use super::spawn::{check_program, check_programs};
use super::supervisor::Supervisor;
use super::watch::{Failure, Watch};

/// A fresh run id: letters, digits and '-', unique on this machine.
pub fn new_run_id() -> String {
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.subsec_nanos());
    format!("r{}-{:08x}", std::process::id(), nanos)
}

/// Runs the mission with one process per node. `Err` only when the run could not start
/// at all: bad input (a program that cannot start, a run id in use: exit 2) or the
/// launcher's own failure; every other end is in the [`LaunchOutcome`].
pub fn run_multi_process(
    scenario: &Scenario,
    out_dir: &Path,
    options: &LaunchOptions,
) -> anyhow::Result<LaunchOutcome> {
    let started = Instant::now();
    let run_id = options.run_id.as_str();
    // Bad input never reaches a node process: the checks of every run, before any spawn.
    runtime::preflight::preflight(scenario, runtime::preflight::RunMode::MultiProcess)?;
    super::spawn::check_programs(scenario)?;
    crate::interrupt::install();
    tracing::debug!(ms = ms(started), "checked");
    let lock = bus::RunLock::acquire(run_id)?;
    tracing::debug!(ms = ms(started), "locked");
    // What killed runs left, of any id (their locks are free), and of this one.
    if let Ok(removed) = bus::remove_stale_runs() {
        let ids: Vec<&str> = removed
            .iter()
            .filter(|(_, r)| !r.files_removed.is_empty())
            .map(|(id, _)| id.as_str())
            .collect();
        if !ids.is_empty() {
            tracing::info!("removed what dead runs left: {}", ids.join(", "));
        }
    }
    tracing::debug!(ms = ms(started), "stale runs removed");
    bus::remove_run_resources(run_id).context("removing leftovers of an earlier run")?;
    tracing::debug!(ms = ms(started), "own leftovers removed");
    let result = {
        let bus = Bus::open(run_id, "launcher").context("opening the run's bus")?;
        tracing::debug!(ms = ms(started), "bus open");
        let services = claim_services(&bus, run_id)?;
        tracing::debug!(ms = ms(started), "services created");
        launch(scenario, out_dir, options, &bus, &services, started)
    };
    if !options.external.is_empty() {
        end_outside_nodes(run_id, STOP_GRACE);
    }
    let cleaning = Instant::now();
    let cleanup = bus::remove_run_resources(run_id);
    drop(lock);
    let mut outcome = result?;
    outcome.timings.cleanup_s = cleaning.elapsed().as_secs_f64();
    cleanup.context("removing the run's shared memory")?;
    Ok(outcome)
}

/// Milliseconds since `since` (for the debug log of the phases).
fn ms(since: Instant) -> f64 {
    since.elapsed().as_secs_f64() * 1e3
}

/// Creates every service of the run (see [`Bus::create_run_services`]); a service that
/// exists belongs to a live process that joined this run id without its launcher.
fn claim_services(bus: &Bus, run_id: &str) -> anyhow::Result<bus::RunServices> {
    match bus.create_run_services() {
        Ok(services) => Ok(services),
        Err(err @ bus::BusError::ServiceExists { .. }) => {
            let me = std::process::id();
            let holders: Vec<String> = bus::alive_nodes(run_id)
                .unwrap_or_default()
                .into_iter()
                .filter(|(_, pid)| *pid != me)
                .map(|(name, pid)| format!("process {pid} (node {name:?})"))
                .collect();
            Err(bus::BusError::RunInUse {
                run_id: run_id.to_owned(),
                holder: if holders.is_empty() {
                    format!("another process ({err})")
                } else {
                    holders.join(", ")
                },
            }
            .into())
        }
        Err(err) => Err(err).context("creating the run's services"),
    }
}

fn launch(
    scenario: &Scenario,
    out_dir: &Path,
    options: &LaunchOptions,
    bus: &Bus,
    services: &bus::RunServices,
    started: Instant,
) -> anyhow::Result<LaunchOutcome> {
    let run_id = options.run_id.as_str();
    // Every path a node is given is absolute: a program of yours runs in its scenario's
    // folder, not the launcher's (regression: a relative run folder left it unable to write
    // its report and its recording part).
    let out_dir = &std::path::absolute(out_dir)
        .with_context(|| format!("cannot make {} an absolute path", out_dir.display()))?;
    let scenario_path = out_dir.join("scenario.toml");
    // Whole or not at all: a script may start its outside node the moment the file appears.
    let text = toml::to_string(scenario).context("serialising the scenario")?;
    crate::output::write_atomically(&scenario_path, text.as_bytes())?;
    if options.record {
        let parts = out_dir.join("parts");
        let _ = std::fs::remove_dir_all(&parts);
        std::fs::create_dir_all(&parts).map_err(|err| {
            crate::exit::Internal(format!("cannot create {}: {err}", parts.display()))
        })?;
    }
    let plans = super::spawn::plans(scenario, out_dir, options);
    for plan in &plans {
        let _ = std::fs::remove_file(&plan.report);
    }
    let mut watch = Watch::new(
        bus.publisher(Topic::RunControl)?,
        bus.subscriber(Topic::RunControl)?,
        &plans,
        out_dir,
        run_id,
    );
    watch.beat_if_due();
    let exe = std::env::current_exe().context("finding the bikeloop executable")?;
    let ctx = RunContext {
        exe: &exe,
        run_id,
        scenario_path: &scenario_path,
        out_dir,
        options,
    };
    let mut timings = Timings {
        prepare_s: started.elapsed().as_secs_f64(),
        ..Timings::default()
    };
    let spawning = Instant::now();
    let mut supervisor = Supervisor::default();
    for plan in &plans {
        spawn(plan, &ctx, &mut supervisor)?;
    }
    timings.spawn_s = spawning.elapsed().as_secs_f64();
    let handshaking = Instant::now();
    let mut failure = super::handshake::start(
        &mut watch,
        &mut supervisor,
        services,
        options.startup_timeout,
    )
    .err();
    timings.handshake_s = handshaking.elapsed().as_secs_f64();
    let running = Instant::now();
    if failure.is_none() {
        tracing::info!(run_id, "every node is ready: Start");
        failure = watch_run(&mut watch, &mut supervisor).err();
    }
    timings.run_s = running.elapsed().as_secs_f64();
    let stopping = Instant::now();
    let collected = stop_and_collect(&mut watch, &mut supervisor, failure.as_ref());
    timings.stop_s = stopping.elapsed().as_secs_f64();
    let merging = Instant::now();
    // Merged also after a failure: the recording shows the run up to the moment it broke.
    let merged = options.record.then(|| merge_recording(out_dir, &plans));
    let recording_merged = merged.as_ref().is_some_and(|m| m.written);
    let output_failed = collected
        .output_failed
        .or_else(|| merged.and_then(|m| m.write_failed));
    timings.merge_s = merging.elapsed().as_secs_f64();
    Ok(LaunchOutcome {
        ended: failure.as_ref().map_or(RunEnd::Finished, run_end_of),
        outcome: collected.outcome,
        realtime: collected.realtime,
        loop_wall_time_s: collected.loop_wall_time_s,
        nodes: collected.nodes,
        run_id: run_id.to_owned(),
        timings,
        // Read again now that the nodes have ended: a program's last words are in it.
        log_tail: failure.and_then(|f| watch.log_tail(f.role).or(f.log_tail)),
        output_failed,
        recording_merged,
    })
}

/// Starts `plan`'s node (or prints how to start an external one).
fn spawn(plan: &NodePlan, ctx: &RunContext, supervisor: &mut Supervisor) -> anyhow::Result<()> {
    let Some(mut command) = super::spawn::command(plan, ctx)? else {
        eprintln!("{}", super::spawn::external_hint(plan, ctx));
        return Ok(());
    };
    if let Some(slot) = ctx.options.cpu_placement.slot_of(plan.role) {
        let cpus = allowed_cpus().context("reading the CPUs this process may use")?;
        let cpu = *cpus.get(slot).with_context(|| {
            format!(
                "the placement {:?} needs {} CPUs, this process may use {}",
                ctx.options.cpu_placement.name,
                ctx.options.cpu_placement.slots_needed(),
                cpus.len()
            )
        })?;
        pin(&mut command, cpu);
    }
    let name = plan.role.name();
    supervisor.spawn(name, command).map(|_| ()).map_err(|err| {
        let what = match &plan.taker {
            Taker::Program(program) => format!("`{}`", program.display()),
            _ => "bikeloop node".to_owned(),
        };
        crate::exit::Internal(format!("cannot start the {name} node ({what}): {err}")).into()
    })
}

/// The run, from Start: watches the children, the heartbeats and the control messages
/// until the sim says Finished (`Ok`) or something fails.
fn watch_run(watch: &mut Watch, supervisor: &mut Supervisor) -> Result<(), Failure> {
    loop {
        let mut finished = false;
        for message in watch.poll(supervisor, StopReason::NodeFailed, "")? {
            finished |= message.control_kind() == Ok(ControlKind::Finished);
        }
        if finished {
            return Ok(());
        }
        if let Some(role) = watch.hung() {
            return Err(watch.failure(
                StopReason::NodeFailed,
                Some(role),
                format!(
                    "stopped answering (no heartbeat for {:?})",
                    shell::protocol::HUNG_AFTER
                ),
            ));
        }
        watch.beat_if_due();
        let _ = bus::wait_any(&[&watch.control_in], Duration::from_millis(20));
    }
}

/// After Stop: gives the run's outside nodes (`--external`) `grace` to exit, then kills
/// those still there (SIGKILL), so that every run ends and its shared memory can go. The
/// launcher's own children were ended already.
fn end_outside_nodes(run_id: &str, grace: Duration) {
    let me = std::process::id();
    let deadline = Instant::now() + grace;
    loop {
        let alive: Vec<(String, u32)> = bus::alive_nodes(run_id)
            .unwrap_or_default()
            .into_iter()
            .filter(|(_, pid)| *pid != me && *pid != 0)
            .collect();
        if alive.is_empty() {
            return;
        }
        if Instant::now() > deadline {
            let mut pids: Vec<u32> = alive.iter().map(|(_, pid)| *pid).collect();
            pids.sort_unstable();
            pids.dedup();
            for pid in pids {
                let names: Vec<&str> = alive
                    .iter()
                    .filter(|(_, p)| *p == pid)
                    .map(|(n, _)| n.as_str())
                    .collect();
                tracing::warn!(
                    "the outside node process {pid} ({}) did not exit within {grace:?} of Stop: killed",
                    names.join(", ")
                );
                // SAFETY: kill has no memory-safety preconditions.
                unsafe { libc::kill(pid as libc::pid_t, libc::SIGKILL) };
            }
            std::thread::sleep(Duration::from_millis(50));
            return;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}
