//! The end of a multi-process run, however it ends ([`RunEnd`]): Stop to every node with
//! its reason, a grace to exit (long after the normal end: the sim scores and writes its
//! logs; short after a failure), then SIGKILL to what is left; the reports the nodes wrote
//! are read back into the run's figures. After a failure the sim still scores what ran,
//! so the summary has the figures up to the last scored tick unless the sim itself died.

use std::collections::BTreeMap;
use std::path::Path;
use std::time::{Duration, Instant};

use runtime::scoring::MissionOutcome;
use shell::protocol::{FINISH_GRACE, HEARTBEAT_PERIOD, STOP_GRACE, StopReason, role_of};
use shell::{NodeReport, PortCounters, RealtimeStats};

use super::outcome::{NodeSummary, RunEnd};
use super::spawn::{NodePlan, Taker};
use super::supervisor::{ChildExit, Supervisor};
use super::watch::{Failure, Watch};

/// The end of a run stopped for `failure`.
pub(super) fn run_end_of(failure: &Failure) -> RunEnd {
    match failure.reason {
        StopReason::Interrupted => RunEnd::Interrupted,
        StopReason::StartupFailed => RunEnd::StartupFailed {
            node: failure.node.clone(),
            what: failure.what.clone(),
        },
        StopReason::Finished | StopReason::NodeFailed => RunEnd::NodeFailed {
            node: failure.node.clone(),
            what: failure.what.clone(),
        },
    }
}

/// What the nodes left at the end.
pub(super) struct Collected {
    pub(super) outcome: Option<MissionOutcome>,
    pub(super) realtime: Option<RealtimeStats>,
    pub(super) loop_wall_time_s: f64,
    pub(super) nodes: Vec<NodeSummary>,
    /// A node that exited with code 4 (it could not write its output), and how.
    pub(super) output_failed: Option<String>,
}

/// Says Stop (`failure`'s reason, or `finished`), gives the nodes their grace, kills the
/// rest, and reads what they reported.
pub(super) fn stop_and_collect(
    watch: &mut Watch,
    supervisor: &mut Supervisor,
    failure: Option<&Failure>,
) -> Collected {
    let grace = match failure {
        None => {
            watch.stop(StopReason::Finished, None);
            FINISH_GRACE
        }
        Some(f) => {
            watch.stop(f.reason, f.role);
            STOP_GRACE
        }
    };
    let killed = supervisor.stop_all(grace);
    if !killed.is_empty() {
        tracing::warn!(
            "node(s) {} did not exit within {grace:?} of Stop and were killed",
            killed.join(", ")
        );
    }
    await_external_reports(watch, grace);
    let reports: BTreeMap<&str, NodeReport> = watch
        .plans
        .iter()
        .filter_map(|p| NodeReport::read(&p.report).map(|r| (p.role.name(), r)))
        .collect();
    let sim = reports.get("sim");
    let mut outcome = sim.and_then(NodeReport::full_outcome);
    // The bus faults act at the receivers: add what they did there.
    if let Some(outcome) = &mut outcome {
        for (name, report) in &reports {
            if *name != "sim" {
                runtime::fault::add_effects(&mut outcome.faults, &report.fault_effects);
            }
        }
    }
    if failure.is_none() {
        warn_of_nodes_that_ended_badly(watch, supervisor, &reports);
    }
    let verdict = sim.and_then(|r| r.sim.as_ref());
    let output_failed = supervisor
        .children()
        .iter()
        .find(|c| c.exit() == ChildExit::Code(crate::exit::INTERNAL.into()))
        .map(|c| {
            format!(
                "node {} could not write its output (exit code {}; its message is above)",
                c.name,
                crate::exit::INTERNAL
            )
        });
    Collected {
        outcome,
        realtime: verdict.and_then(|v| v.realtime.clone()),
        loop_wall_time_s: verdict.map_or(f64::NAN, |v| v.loop_wall_time_s),
        nodes: summarise(watch, supervisor, &reports),
        output_failed,
    }
}

/// After a run that finished: a node that then exited with an error or left no report
/// (e.g. a program of yours that could not write it) is named, with the last lines of its
/// log. The run's figures stand (the sim scored it), so its exit does not change.
fn warn_of_nodes_that_ended_badly(
    watch: &Watch,
    supervisor: &Supervisor,
    reports: &BTreeMap<&str, NodeReport>,
) {
    for plan in watch.plans {
        let name = plan.role.name();
        let exit = supervisor
            .children()
            .iter()
            .find(|c| c.name == name)
            .map(|c| c.exit());
        let how = match exit {
            // Code 4 is said by `output_failed` (the run's exit 4).
            Some(ChildExit::Code(code)) if code == i32::from(crate::exit::INTERNAL) => continue,
            Some(ChildExit::Code(code)) if code != 0 => format!("exited with code {code}"),
            Some(ChildExit::Signal(signal)) => format!("was killed by signal {signal}"),
            _ if plan.taker != Taker::External && !reports.contains_key(name) => {
                "left no report".to_owned()
            }
            _ => continue,
        };
        let tail = watch
            .log_tail(Some(plan.role))
            .map(|lines| format!("; {lines}"))
            .unwrap_or_default();
        tracing::warn!(
            "node {} {how} after the run's end (its report is missing or incomplete){tail}",
            watch.label(plan.role)
        );
    }
}

/// After Stop: gives each external node until it has written its report (the path the
/// launcher printed) or fallen silent (it exited without one), within `grace`.
fn await_external_reports(watch: &mut Watch, grace: Duration) {
    let deadline = Instant::now() + grace;
    let externals: Vec<&NodePlan> = watch
        .plans
        .iter()
        .filter(|p| p.taker == Taker::External)
        .collect();
    if externals.is_empty() {
        return;
    }
    let mut heard = watch.last_heard.clone();
    let pending = |heard: &[(faults::Node, Instant)]| {
        externals.iter().any(|plan| {
            let alive = heard
                .iter()
                .any(|(r, t)| *r == plan.role && t.elapsed() < 3 * HEARTBEAT_PERIOD);
            !plan.report.exists() && alive
        })
    };
    while pending(&heard) && Instant::now() < deadline {
        while let Ok(Some(message)) = watch.control_in.try_recv() {
            if let Some(role) = message.node_id().ok().and_then(role_of)
                && let Some((_, t)) = heard.iter_mut().find(|(r, _)| *r == role)
            {
                *t = Instant::now();
            }
        }
        let _ = bus::wait_any(&[&watch.control_in], Duration::from_millis(20));
    }
}

/// One line per node for `summary.json`, and the launcher's own run-control counters.
fn summarise(
    watch: &Watch,
    supervisor: &Supervisor,
    reports: &BTreeMap<&str, NodeReport>,
) -> Vec<NodeSummary> {
    let mut nodes: Vec<NodeSummary> = watch
        .plans
        .iter()
        .map(|plan| {
            let name = plan.role.name();
            let child = supervisor.children().iter().find(|c| c.name == name);
            NodeSummary {
                name: name.to_owned(),
                taken_by: match &plan.taker {
                    Taker::Builtin => "builtin".to_owned(),
                    Taker::Program(program) => program.display(),
                    Taker::External => "external".to_owned(),
                },
                pid: child.map(|c| c.pid()),
                exit: child.map(|c| c.exit()),
                topics: reports
                    .get(name)
                    .map(|r| r.topics.clone())
                    .unwrap_or_default(),
            }
        })
        .collect();
    nodes.push(NodeSummary {
        name: "launcher".to_owned(),
        taken_by: "builtin".to_owned(),
        pid: Some(std::process::id()),
        exit: None,
        topics: BTreeMap::from([(
            format!("{} (in)", bus::Topic::RunControl.service_name()),
            PortCounters::from(watch.control_in.counters()),
        )]),
    });
    nodes
}

/// What became of the merged recording.
pub(super) struct Merged {
    /// `recording.rrd` is written.
    pub(super) written: bool,
    /// It could not be written (e.g. the disk is full): the run's exit is 4, naming it.
    pub(super) write_failed: Option<String>,
}

/// Merges the nodes' parts into `recording.rrd`; a failure costs the run nothing but the
/// merged file (a warning says why; the parts stay), and a write error is the run's exit 4.
pub(super) fn merge_recording(out_dir: &Path, plans: &[NodePlan]) -> Merged {
    // The sim's part first: the merge keeps the first part's layout and recording id, and
    // the sim's are the run's (regression: the parts went in start order, planner first).
    let sim_first = plans
        .iter()
        .filter(|p| p.role == faults::Node::Sim)
        .chain(plans.iter().filter(|p| p.role != faults::Node::Sim));
    let parts: Vec<std::path::PathBuf> = sim_first.filter_map(|p| p.part.clone()).collect();
    let out = out_dir.join("recording.rrd");
    match record::merge_parts(&parts, &out) {
        Ok(report) => {
            // Every part not merged as it is says so (regression: a part left out whole,
            // e.g. with `sim_time` as a timestamp, was dropped without a word).
            for line in report.warnings(&out) {
                tracing::warn!("{line}");
            }
            if report.truncated.is_empty() && report.skipped.is_empty() {
                let _ = std::fs::remove_dir_all(out_dir.join("parts"));
            }
            Merged {
                written: true,
                write_failed: None,
            }
        }
        Err(err) => {
            tracing::warn!(
                "could not merge the nodes' recordings into {}: {err:#} (the parts stay in {})",
                out.display(),
                out_dir.join("parts").display()
            );
            let write_failed = err
                .chain()
                .any(|cause| cause.is::<record::WriteError>())
                .then(|| format!("{err:#}"));
            Merged {
                written: false,
                write_failed,
            }
        }
    }
}
