//! `bikeloop node sim|estimator|planner|controller --run-id ID --scenario FILE`: one node
//! of a multi-process run. The node's step is `runtime::node`, its process loop and the
//! protocol are `shell`; this file only picks them, attaches the recorder and writes the
//! node's files (its report; the sim also the run's sensor log).

use std::process::ExitCode;

use anyhow::Context;
use runtime::node::{ControllerNode, EstimatorNode, PlannerNode};
use runtime::observer::Observer;
use runtime::scenario::Scenario;
use shell::{NodeReport, Session, StampRules};

use crate::cli::NodeArgs;

/// Runs one node process.
pub fn run(args: &NodeArgs) -> anyhow::Result<ExitCode> {
    let started = std::time::Instant::now();
    let ms = || started.elapsed().as_secs_f64() * 1e3;
    let (scenario, _) = Scenario::load_or_seed(Some(&args.scenario))?;
    tracing::debug!(node = args.role.0.name(), ms = ms(), "scenario read");
    let role = args.role.0;
    let name = role.name();
    let target = record::Target {
        file: args.record.clone(),
        connect: args.connect.clone(),
    };
    // Each node records its own entities into its own part; the sim sends the blueprint.
    let mut recorder = if target.is_off() {
        None
    } else {
        Some(record::NodeRecorder::open(
            role,
            &target,
            &args.run_id,
            &scenario,
        )?)
    };
    // SIGINT/SIGTERM end the node as a Stop would: report written, Leaving said.
    crate::interrupt::install();
    let mut session = Session::join(&args.run_id, role)?
        .with_faults(&scenario)
        .with_interrupt(crate::interrupt::exit_code);
    let observer: &mut dyn Observer = match &mut recorder {
        Some(recorder) => recorder,
        None => &mut (),
    };
    tracing::debug!(node = name, ms = ms(), "joined");
    let result = serve(&mut session, &scenario, args, observer);
    tracing::debug!(node = name, ms = ms(), "served");
    let closed = match recorder {
        Some(recorder) => recorder.close().with_context(|| format!("node {name}")),
        None => Ok(()),
    };
    let done = result
        .with_context(|| format!("node {name}"))
        .and_then(|report| closed.and_then(|()| write_files(args, &report)));
    let code = match (&done, session.interrupted()) {
        (_, Some(code)) => code,
        (Ok(()), None) => 0,
        (Err(err), None) => i32::from(crate::exit::code_of(err)),
    };
    // Tells the launcher how this node ends (sent as the session closes).
    session.leave(code);
    drop(session);
    done?;
    Ok(ExitCode::from(u8::try_from(code).unwrap_or(1)))
}

/// The role's loop with the built-in node.
fn serve(
    session: &mut Session,
    scenario: &Scenario,
    args: &NodeArgs,
    observer: &mut dyn Observer,
) -> anyhow::Result<NodeReport> {
    match args.role.0 {
        faults::Node::Sim => match args.realtime_speed {
            None => shell::serve_sim(session, scenario, observer),
            Some(speed) => shell::serve_sim_realtime(session, scenario, speed, observer),
        },
        faults::Node::Estimator => shell::serve_estimator(
            session,
            StampRules::new(scenario),
            &mut EstimatorNode::new(scenario)?,
            observer,
        ),
        faults::Node::Planner => shell::serve_planner(
            session,
            StampRules::new(scenario),
            &mut PlannerNode::new(scenario)?,
            observer,
        ),
        faults::Node::Controller => shell::serve_controller(
            session,
            StampRules::new(scenario),
            |path| ControllerNode::new(scenario, path),
            observer,
        ),
    }
}

/// The node's report, then (from the sim) the run's sensor log beside it: the small
/// report first, so that a full disk costs the logs, not the run's figures.
fn write_files(args: &NodeArgs, report: &NodeReport) -> anyhow::Result<()> {
    let Some(path) = &args.report else {
        return Ok(());
    };
    report
        .write(path)
        .map_err(|err| crate::exit::Internal(format!("{err:#}")))?;
    if let (Some(outcome), Some(dir)) = (&report.outcome, path.parent()) {
        crate::output::write_logs(dir, outcome)?;
    }
    Ok(())
}
