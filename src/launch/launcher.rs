//! `bikeloop run` without `--in-process`: one OS process per node, in lockstep over the bus.
//!
//! The launcher spawns `bikeloop node <role>` for each node from its own executable (except
//! `--external` ones, which the user starts), waits until every node said Ready, says
//! Start, and then watches its children and the heartbeats. The sim node scores the run as
//! it goes (it alone sees the truth, and lockstep makes that lossless). When the sim says
//! Finished the launcher says Stop and collects the nodes' reports. When a node dies, stops
//! answering or breaks the protocol, it says Stop, gives the others [`STOP_GRACE`], kills
//! what is left, and fails naming the node. The run's shared memory is removed at the end
//! in every case. The protocol and its numbers: `docs/protocol.md`, `shell::protocol`.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

use anyhow::{Context, bail};
use bus::{Bus, ControlKind, Topic};
use runtime::scenario::Scenario;
use runtime::scoring::MissionOutcome;
use serde::Serialize;
use shell::protocol::{FINISH_GRACE, HUNG_AFTER, STOP_GRACE, StopReason, role_of};
use shell::{NodeReport, PortCounters, RealtimeStats};

use super::cpu_placement::{CpuPlacement, allowed_cpus, pin};
pub use super::error::LaunchError;
pub use super::nodes::NODES;
use super::supervisor::{ChildExit, Supervisor};
use super::watch::Watch;

/// How to launch a run.
#[derive(Debug, Clone)]
pub struct LaunchOptions {
    /// The run id.
    pub run_id: String,
    /// Nodes the user starts.
    pub external: Vec<faults::Node>,
    /// How long every node has to say Ready.
    pub startup_timeout: Duration,
    /// `Some(speed)`: real-time mode at that speed.
    pub realtime_speed: Option<f64>,
    /// Record the run: each node writes its part, merged into `recording.rrd` at the end.
    pub record: bool,
    /// Also stream every node's part to a running viewer at this URL.
    pub connect: Option<String>,
    /// CPUs to pin the node processes to (`cpu_placement::EXPERIMENT`); none by default.
    pub cpu_placement: CpuPlacement,
}

/// One node's line in `summary.json`.
#[derive(Debug, Clone, Serialize)]
pub struct NodeSummary {
    /// Node name.
    pub name: String,
    /// Process id (`null` for an external node).
    pub pid: Option<u32>,
    /// How it ended (`null` for an external node).
    pub exit: Option<ChildExit>,
    /// Its message counters (from its report; empty when it wrote none).
    pub topics: BTreeMap<String, PortCounters>,
}

/// What a multi-process run gives back.
pub struct LaunchOutcome {
    /// The figures, as in-process.
    pub outcome: MissionOutcome,
    /// Real-time figures of the sim (real-time mode only).
    pub realtime: Option<RealtimeStats>,
    /// Wall time of the sim's loop, Start to Finished, without process start-up [s].
    pub loop_wall_time_s: f64,
    /// The nodes.
    pub nodes: Vec<NodeSummary>,
    /// The run id.
    pub run_id: String,
}

/// A fresh run id: letters, digits and '-', unique on this machine.
pub fn new_run_id() -> String {
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.subsec_nanos());
    format!("r{}-{:08x}", std::process::id(), nanos)
}

/// Runs the mission with one process per node.
pub fn run_multi_process(
    scenario: &Scenario,
    out_dir: &Path,
    options: &LaunchOptions,
) -> anyhow::Result<LaunchOutcome> {
    let run_id = options.run_id.as_str();
    // Bad input never reaches a node process: the checks of every run, before any spawn.
    runtime::preflight::preflight(scenario, runtime::preflight::RunMode::MultiProcess)?;
    crate::interrupt::install();
    // Leftovers of an earlier crashed run with this id must not break this one.
    bus::remove_run_resources(run_id).context("removing leftovers of an earlier run")?;
    let result = launch(scenario, out_dir, options);
    if !options.external.is_empty() {
        end_outside_nodes(run_id, STOP_GRACE);
    }
    let cleanup = bus::remove_run_resources(run_id);
    // Merge what the nodes recorded, also after a failure: the recording shows the run up
    // to the moment it broke.
    let merged = if options.record {
        merge_recording(out_dir)
    } else {
        Ok(())
    };
    let outcome = result?;
    cleanup.context("removing the run's shared memory")?;
    merged?;
    Ok(outcome)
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

/// Where node `name` writes its part of the recording.
fn part_path(out_dir: &Path, name: &str) -> PathBuf {
    out_dir.join("parts").join(format!("{name}.rrd"))
}

/// Merges the nodes' parts into `recording.rrd` and removes them.
fn merge_recording(out_dir: &Path) -> anyhow::Result<()> {
    let parts: Vec<PathBuf> = NODES
        .iter()
        .map(|role| part_path(out_dir, role.name()))
        .collect();
    let out = out_dir.join("recording.rrd");
    let report = record::merge_parts(&parts, &out)
        .with_context(|| format!("merging the nodes' recordings into {}", out.display()))?;
    for (part, why) in &report.truncated {
        tracing::warn!(
            "the recording part {} ends early ({why}); {} keeps what it holds",
            part.display(),
            out.display()
        );
    }
    for part in &report.missing {
        tracing::warn!(
            "no recording part {} (its node never recorded)",
            part.display()
        );
    }
    if report.truncated.is_empty() {
        let _ = std::fs::remove_dir_all(out_dir.join("parts"));
    }
    Ok(())
}

/// The arguments of `bikeloop node ROLE` for this run.
fn node_args(
    role: faults::Node,
    scenario_path: &Path,
    report: &Path,
    out_dir: &Path,
    options: &LaunchOptions,
) -> Vec<String> {
    let name = role.name();
    let mut args = vec![
        "node".to_owned(),
        name.to_owned(),
        "--run-id".to_owned(),
        options.run_id.clone(),
        "--scenario".to_owned(),
        scenario_path.display().to_string(),
        "--report".to_owned(),
        report.display().to_string(),
    ];
    if let (faults::Node::Sim, Some(speed)) = (role, options.realtime_speed) {
        args.extend(["--realtime-speed".to_owned(), speed.to_string()]);
    }
    if options.record {
        args.extend([
            "--record".to_owned(),
            part_path(out_dir, name).display().to_string(),
        ]);
    }
    if let Some(url) = &options.connect {
        args.extend(["--connect".to_owned(), url.clone()]);
    }
    args
}

/// What the launcher prints for an `--external` node: how to start the built-in one by
/// hand, the Python example and the Rust example, each with this run's arguments.
fn external_hint(role: faults::Node, args: &[String], timeout: Duration) -> String {
    let name = role.name();
    let rest = args[2..].join(" ");
    let mut hint = format!(
        "waiting up to {timeout:?} for the external {name} node (docs/protocol.md); start one:\n  \
         bikeloop {}",
        args.join(" ")
    );
    if matches!(role, faults::Node::Controller | faults::Node::Estimator) {
        hint.push_str(&format!(
            "\n  .venv/bin/python examples/python/{name}.py {rest}"
        ));
    }
    if role == faults::Node::Controller {
        hint.push_str(&format!(
            "\n  cargo run --release -p pure-pursuit -- {rest}"
        ));
    }
    hint
}

fn launch(
    scenario: &Scenario,
    out_dir: &Path,
    options: &LaunchOptions,
) -> anyhow::Result<LaunchOutcome> {
    let run_id = options.run_id.as_str();
    let scenario_path = out_dir.join("scenario.toml");
    // Whole or not at all: a script may start its outside node the moment the file appears.
    let text = toml::to_string(scenario).context("serialising the scenario")?;
    crate::output::write_atomically(&scenario_path, text.as_bytes())?;

    let bus = Bus::open(run_id, "launcher").context("opening the run's bus")?;
    let mut watch = Watch {
        control_in: bus.subscriber(Topic::RunControl)?,
        control_out: bus.publisher(Topic::RunControl)?,
        external: options.external.clone(),
        next_beat: Instant::now(),
    };
    watch.beat_if_due();

    let exe = std::env::current_exe().context("finding the bikeloop executable")?;
    if options.record {
        let parts = out_dir.join("parts");
        let _ = std::fs::remove_dir_all(&parts);
        std::fs::create_dir_all(&parts)
            .with_context(|| format!("cannot create {}", parts.display()))?;
    }
    let mut supervisor = Supervisor::default();
    let mut reports: BTreeMap<&'static str, PathBuf> = BTreeMap::new();
    for role in NODES {
        let name = role.name();
        let report = out_dir.join(format!("node-{name}.json"));
        let _ = std::fs::remove_file(&report);
        let args = node_args(role, &scenario_path, &report, out_dir, options);
        reports.insert(name, report);
        if options.external.contains(&role) {
            eprintln!("{}", external_hint(role, &args, options.startup_timeout));
            continue;
        }
        let mut command = Command::new(&exe);
        command
            .args(&args)
            .stdin(std::process::Stdio::null())
            .stdout(std::process::Stdio::null());
        if let Some(slot) = options.cpu_placement.slot_of(role) {
            let cpus = allowed_cpus().context("reading the CPUs this process may use")?;
            let cpu = *cpus.get(slot).with_context(|| {
                format!(
                    "the placement {:?} needs {} CPUs, this process may use {}",
                    options.cpu_placement.name,
                    options.cpu_placement.slots_needed(),
                    cpus.len()
                )
            })?;
            pin(&mut command, cpu);
        }
        supervisor
            .spawn(name, command)
            .with_context(|| format!("starting the {name} node"))?;
    }

    // Startup: every node Ready.
    let deadline = Instant::now() + options.startup_timeout;
    let mut ready: Vec<faults::Node> = Vec::new();
    while ready.len() < NODES.len() {
        for message in watch.poll(
            &mut supervisor,
            StopReason::StartupFailed,
            "exited during startup",
        )? {
            if message.control_kind() == Ok(ControlKind::Ready)
                && let Some(role) = message.node_id().ok().and_then(role_of)
                && !ready.contains(&role)
            {
                ready.push(role);
            }
        }
        if Instant::now() > deadline {
            let missing: Vec<faults::Node> =
                NODES.into_iter().filter(|r| !ready.contains(r)).collect();
            let names: Vec<String> = missing.iter().map(|r| watch.label(*r)).collect();
            return Err(watch.fail(
                &mut supervisor,
                StopReason::StartupFailed,
                missing.first().copied(),
                names.join(", "),
                format!(
                    "sent no Ready within {:?} (the startup timeout, --startup-timeout)",
                    options.startup_timeout
                ),
            ));
        }
        watch.beat_if_due();
        bus::wait_any(&[&watch.control_in], Duration::from_millis(20))?;
    }
    watch.say(ControlKind::Start, 0, 0);
    tracing::info!(run_id, "every node is ready: Start");

    // The run: watch the children and the heartbeats until the sim says Finished.
    let mut last_heard: Vec<(faults::Node, Instant)> =
        NODES.iter().map(|role| (*role, Instant::now())).collect();
    loop {
        let mut finished = false;
        for message in watch.poll(&mut supervisor, StopReason::NodeFailed, "died")? {
            if let Some(role) = message.node_id().ok().and_then(role_of)
                && let Some((_, heard)) = last_heard.iter_mut().find(|(r, _)| *r == role)
            {
                *heard = Instant::now();
            }
            finished |= message.control_kind() == Ok(ControlKind::Finished);
        }
        if finished {
            break;
        }
        if let Some((role, _)) = last_heard.iter().find(|(_, t)| t.elapsed() > HUNG_AFTER) {
            let role = *role;
            return Err(watch.fail(
                &mut supervisor,
                StopReason::NodeFailed,
                Some(role),
                watch.label(role),
                format!("stopped answering (no heartbeat for {HUNG_AFTER:?})"),
            ));
        }
        watch.beat_if_due();
        bus::wait_any(&[&watch.control_in], Duration::from_millis(50))?;
    }

    watch.stop(StopReason::Finished, None);
    // The sim scores and writes the log after Stop: give it time.
    let killed = supervisor.stop_all(FINISH_GRACE);
    if !killed.is_empty() {
        tracing::warn!(
            "node(s) {} did not exit within {FINISH_GRACE:?} of Stop and were killed",
            killed.join(", ")
        );
    }
    watch.await_external_reports(&reports, &last_heard);
    let node_reports: BTreeMap<&str, NodeReport> = reports
        .iter()
        .filter_map(|(name, path)| NodeReport::read(path).map(|r| (*name, r)))
        .collect();
    let sim_report = node_reports.get("sim");
    let Some(mut outcome) = sim_report.and_then(|r| r.outcome.clone()) else {
        bail!("the sim node ended without its report (see its messages above)");
    };
    // The bus faults act at the receivers: add what they did there.
    for (name, report) in &node_reports {
        if *name != "sim" {
            runtime::fault::add_effects(&mut outcome.faults, &report.fault_effects);
        }
    }
    let verdict = sim_report.and_then(|r| r.sim.as_ref());
    Ok(LaunchOutcome {
        outcome,
        realtime: verdict.and_then(|v| v.realtime.clone()),
        loop_wall_time_s: verdict.map_or(f64::NAN, |v| v.loop_wall_time_s),
        nodes: summarise(&supervisor, &node_reports, &options.external),
        run_id: run_id.to_owned(),
    })
}

fn summarise(
    supervisor: &Supervisor,
    reports: &BTreeMap<&str, NodeReport>,
    external: &[faults::Node],
) -> Vec<NodeSummary> {
    NODES
        .iter()
        .map(|role| {
            let name = role.name();
            let child = supervisor.children().iter().find(|c| c.name == name);
            NodeSummary {
                name: name.to_owned(),
                pid: child.map(|c| c.pid()),
                exit: if external.contains(role) {
                    None
                } else {
                    child.map(|c| c.exit())
                },
                topics: reports
                    .get(name)
                    .map(|r| r.topics.clone())
                    .unwrap_or_default(),
            }
        })
        .collect()
}
