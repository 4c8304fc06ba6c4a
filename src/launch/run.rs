//! `bikeloop run` without `--in-process`: one OS process per node, in lockstep over the bus.
//!
//! The launcher spawns `bikeloop node <kind>` for each node from its own executable (except
//! `--external` ones, which the user starts), waits until every node said Ready, says
//! Start, and then watches its children and their heartbeats. The sim node scores the run
//! as it goes (it alone sees the truth, and lockstep makes that lossless) with the same
//! `Scorer` as the in-process run. When the sim says Finished the launcher says Stop and
//! collects the nodes' reports. When a node dies or stops answering, it says Stop, gives
//! the others 1 s, kills what is left, and fails naming the node. The run's shared memory
//! is removed at the end in every case.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

use anyhow::{Context, bail};
use bikeloop::scenario::Scenario;
use bikeloop::scoring::MissionOutcome;
use bus::{Bus, ControlKind, NodeId, RunControl, Subscriber, Topic};
use serde::Serialize;

use super::supervisor::{ChildExit, Supervisor};
use crate::cli::NodeKind;
use crate::cmd::node::{NodeReport, PortCounters, RealtimeStats};

/// How long the launcher waits for every node to be ready.
const STARTUP_TIMEOUT: Duration = Duration::from_secs(30);
/// How long it waits for an `--external` node.
const EXTERNAL_STARTUP_TIMEOUT: Duration = Duration::from_secs(300);
/// A node that sent nothing for this long counts as hung.
const HUNG_AFTER: Duration = Duration::from_secs(3);
/// How long nodes get to exit after a failure's Stop before they are killed.
const STOP_GRACE: Duration = Duration::from_secs(1);
/// How long nodes get after the normal end (the sim writes its log then).
const FINISH_GRACE: Duration = Duration::from_secs(10);

/// The nodes of a run, in start order.
pub const NODES: [NodeKind; 4] = [
    NodeKind::Planner,
    NodeKind::Controller,
    NodeKind::Estimator,
    NodeKind::Sim,
];

/// How to launch a run.
#[derive(Debug, Clone)]
pub struct LaunchOptions {
    /// The run id.
    pub run_id: String,
    /// Nodes the user starts.
    pub external: Vec<NodeKind>,
    /// `Some(speed)`: real-time mode at that speed.
    pub realtime_speed: Option<f64>,
    /// Record the run: each node writes its part, merged into `recording.rrd` at the end.
    pub record: bool,
    /// Also stream every node's part to a running viewer at this URL.
    pub connect: Option<String>,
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
    /// Its message counters.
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

/// Why a multi-process run failed.
#[derive(Debug, thiserror::Error)]
pub enum LaunchError {
    /// A node exited, was killed or stopped answering before the run ended.
    #[error("node {node} {how}; the run was stopped")]
    NodeDied {
        /// The node.
        node: String,
        /// What happened to it.
        how: String,
    },
    /// SIGINT or SIGTERM reached the launcher.
    #[error("interrupted; the run was stopped and its nodes ended")]
    Interrupted,
}

/// Set by SIGINT/SIGTERM: the launcher then stops the run cleanly instead of dying with
/// its nodes and leaving the run's shared memory behind.
static INTERRUPTED: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

extern "C" fn on_interrupt(_signal: libc::c_int) {
    INTERRUPTED.store(true, std::sync::atomic::Ordering::SeqCst);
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
    INTERRUPTED.load(std::sync::atomic::Ordering::SeqCst)
}

/// A fresh run id: letters, digits and '-', unique on this machine.
pub fn new_run_id() -> String {
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.subsec_nanos());
    format!("r{}-{:08x}", std::process::id(), nanos)
}

fn kind_name(kind: NodeKind) -> &'static str {
    match kind {
        NodeKind::Sim => "sim",
        NodeKind::Estimator => "estimator",
        NodeKind::Planner => "planner",
        NodeKind::Controller => "controller",
    }
}

fn node_id(kind: NodeKind) -> NodeId {
    match kind {
        NodeKind::Sim => NodeId::Sim,
        NodeKind::Estimator => NodeId::Estimator,
        NodeKind::Planner => NodeId::Planner,
        NodeKind::Controller => NodeId::Controller,
    }
}

/// The launcher's view of the bus: run control only.
struct Watch {
    control_out: bus::Publisher<RunControl>,
    control_in: Subscriber<RunControl>,
}

impl Watch {
    fn stop(&mut self) {
        let _ = self
            .control_out
            .send(RunControl::new(ControlKind::Stop, NodeId::Launcher, 0, 0));
    }

    /// Says Stop, gives the nodes [`STOP_GRACE`], kills the rest: the failure path.
    fn fail(&mut self, supervisor: &mut Supervisor, node: &str, how: String) -> anyhow::Error {
        self.stop();
        supervisor.stop_all(STOP_GRACE);
        LaunchError::NodeDied {
            node: node.to_owned(),
            how,
        }
        .into()
    }
}

/// Runs the mission with one process per node.
pub fn run_multi_process(
    scenario: &Scenario,
    out_dir: &Path,
    options: &LaunchOptions,
) -> anyhow::Result<LaunchOutcome> {
    let run_id = options.run_id.as_str();
    install_interrupt_handler();
    // Leftovers of an earlier crashed run with this id must not break this one.
    bus::remove_run_resources(run_id).context("removing leftovers of an earlier run")?;
    let result = launch(scenario, out_dir, options);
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

/// Where node `name` writes its part of the recording.
fn part_path(out_dir: &Path, name: &str) -> PathBuf {
    out_dir.join("parts").join(format!("{name}.rrd"))
}

/// Merges the nodes' parts into `recording.rrd` and removes them.
fn merge_recording(out_dir: &Path) -> anyhow::Result<()> {
    let parts: Vec<PathBuf> = NODES
        .iter()
        .map(|k| part_path(out_dir, kind_name(*k)))
        .collect();
    let out = out_dir.join("recording.rrd");
    let report = crate::record::merge_parts(&parts, &out)
        .with_context(|| format!("merging the nodes' recordings into {}", out.display()))?;
    for (part, why) in &report.truncated {
        eprintln!(
            "warning: the recording part {} ends early ({why}); {} keeps what it holds",
            part.display(),
            out.display()
        );
    }
    for part in &report.missing {
        eprintln!(
            "warning: no recording part {} (its node never recorded)",
            part.display()
        );
    }
    if report.truncated.is_empty() {
        let _ = std::fs::remove_dir_all(out_dir.join("parts"));
    }
    Ok(())
}

fn launch(
    scenario: &Scenario,
    out_dir: &Path,
    options: &LaunchOptions,
) -> anyhow::Result<LaunchOutcome> {
    let run_id = options.run_id.as_str();
    let external = options.external.as_slice();
    let scenario_path = out_dir.join("scenario.toml");
    std::fs::write(
        &scenario_path,
        toml::to_string(scenario).context("serialising the scenario")?,
    )
    .with_context(|| format!("writing {}", scenario_path.display()))?;

    let bus = Bus::open(run_id, "launcher").context("opening the run's bus")?;
    let mut watch = Watch {
        control_out: bus.publisher(Topic::RunControl)?,
        control_in: bus.subscriber(Topic::RunControl)?,
    };

    let exe = std::env::current_exe().context("finding the bikeloop executable")?;
    if options.record {
        let parts = out_dir.join("parts");
        let _ = std::fs::remove_dir_all(&parts);
        std::fs::create_dir_all(&parts)
            .with_context(|| format!("cannot create {}", parts.display()))?;
    }
    let mut supervisor = Supervisor::default();
    let mut reports: BTreeMap<&'static str, PathBuf> = BTreeMap::new();
    for kind in NODES {
        let name = kind_name(kind);
        let report = out_dir.join(format!("node-{name}.json"));
        let _ = std::fs::remove_file(&report);
        let mut args = vec![
            "node".to_owned(),
            name.to_owned(),
            "--run-id".to_owned(),
            run_id.to_owned(),
        ];
        args.extend(["--scenario".to_owned(), scenario_path.display().to_string()]);
        args.extend(["--report".to_owned(), report.display().to_string()]);
        if let (NodeKind::Sim, Some(speed)) = (kind, options.realtime_speed) {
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
        reports.insert(name, report);
        if external.contains(&kind) {
            eprintln!(
                "waiting for the external {name} node: start it with\n  bikeloop {}",
                args.join(" ")
            );
            continue;
        }
        let mut command = Command::new(&exe);
        command
            .args(&args)
            .stdin(std::process::Stdio::null())
            .stdout(std::process::Stdio::null());
        supervisor
            .spawn(name, command)
            .with_context(|| format!("starting the {name} node"))?;
    }

    // Startup: every node Ready.
    let timeout = if external.is_empty() {
        STARTUP_TIMEOUT
    } else {
        EXTERNAL_STARTUP_TIMEOUT
    };
    let deadline = Instant::now() + timeout;
    let mut ready: BTreeSet<u32> = BTreeSet::new();
    while ready.len() < NODES.len() {
        if interrupted() {
            watch.fail(&mut supervisor, "launcher", "interrupted".to_owned());
            return Err(LaunchError::Interrupted.into());
        }
        if let Some((name, exit)) = supervisor.poll().into_iter().next() {
            return Err(watch.fail(
                &mut supervisor,
                &name,
                format!("exited during startup ({exit})"),
            ));
        }
        while let Some(message) = watch.control_in.try_recv()? {
            if message.control_kind() == Ok(ControlKind::Ready) {
                ready.insert(message.node);
            }
        }
        if Instant::now() > deadline {
            let missing: Vec<&str> = NODES
                .iter()
                .filter(|k| !ready.contains(&node_id(**k).code()))
                .map(|k| kind_name(*k))
                .collect();
            return Err(watch.fail(
                &mut supervisor,
                &missing.join(", "),
                format!("did not become ready within {timeout:?}"),
            ));
        }
        bus::wait_any(&[&watch.control_in], Duration::from_millis(20))?;
    }
    watch
        .control_out
        .send(RunControl::new(ControlKind::Start, NodeId::Launcher, 0, 0))?;

    // The run: watch the children and the heartbeats until the sim says Finished.
    let mut last_heard: BTreeMap<u32, Instant> = NODES
        .iter()
        .map(|k| (node_id(*k).code(), Instant::now()))
        .collect();
    loop {
        if interrupted() {
            watch.fail(&mut supervisor, "launcher", "interrupted".to_owned());
            return Err(LaunchError::Interrupted.into());
        }
        if let Some((name, exit)) = supervisor.poll().into_iter().next() {
            return Err(watch.fail(&mut supervisor, &name, format!("died ({exit})")));
        }
        let mut finished = false;
        while let Some(message) = watch.control_in.try_recv()? {
            if let Some(heard) = last_heard.get_mut(&message.node) {
                *heard = Instant::now();
            }
            finished |= message.control_kind() == Ok(ControlKind::Finished);
        }
        if finished {
            break;
        }
        if let Some((node, _)) = last_heard.iter().find(|(_, t)| t.elapsed() > HUNG_AFTER) {
            let name = NodeId::from_code(*node).map_or("unknown", |n| n.name());
            return Err(watch.fail(
                &mut supervisor,
                name,
                format!("stopped answering (nothing for {HUNG_AFTER:?})"),
            ));
        }
        bus::wait_any(&[&watch.control_in], Duration::from_millis(50))?;
    }

    watch.stop();
    // The sim scores and writes the log after Stop: give it time.
    let killed = supervisor.stop_all(FINISH_GRACE);
    if !killed.is_empty() {
        eprintln!(
            "warning: node(s) {} did not exit within {FINISH_GRACE:?} of Stop and were killed",
            killed.join(", ")
        );
    }
    let node_reports = reports_read(&reports);
    let sim_report = node_reports.get("sim");
    let Some(mut outcome) = sim_report.and_then(|r| r.outcome.clone()) else {
        bail!("the sim node ended without its report (see its messages above)");
    };
    // The bus faults act at the receivers: add what they did there.
    for report in node_reports.values() {
        bikeloop::fault::add_effects(&mut outcome.faults, &report.fault_effects);
    }
    let realtime = sim_report
        .and_then(|r| r.sim.as_ref())
        .and_then(|v| v.realtime.clone());
    let loop_wall_time_s = sim_report
        .and_then(|r| r.sim.as_ref())
        .map_or(f64::NAN, |v| v.loop_wall_time_s);
    Ok(LaunchOutcome {
        outcome,
        realtime,
        loop_wall_time_s,
        nodes: summarise(&supervisor, &node_reports, external),
        run_id: run_id.to_owned(),
    })
}

fn reports_read(paths: &BTreeMap<&'static str, PathBuf>) -> BTreeMap<String, NodeReport> {
    paths
        .iter()
        .filter_map(|(name, path)| {
            let text = std::fs::read_to_string(path).ok()?;
            let report = serde_json::from_str(&text).ok()?;
            Some(((*name).to_owned(), report))
        })
        .collect()
}

fn summarise(
    supervisor: &Supervisor,
    reports: &BTreeMap<String, NodeReport>,
    external: &[NodeKind],
) -> Vec<NodeSummary> {
    NODES
        .iter()
        .map(|kind| {
            let name = kind_name(*kind);
            let child = supervisor.children().iter().find(|c| c.name == name);
            NodeSummary {
                name: name.to_owned(),
                pid: child.map(|c| c.pid()),
                exit: if external.contains(kind) {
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
