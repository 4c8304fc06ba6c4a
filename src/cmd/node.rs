//! `bikeloop node sim|estimator|planner|controller --run-id ID --scenario FILE`: one node
//! of a multi-process run. The node logic is `bikeloop::node`; this file only wires it to
//! the bus: the ready handshake, the lockstep waits, heartbeats, stop, and a final report.
//!
//! Protocol (lockstep): every node opens its ports, waits until each topic it reads has a
//! publisher and attaches, then says Ready (again every 100 ms) until the launcher says
//! Start. At each control tick the sim publishes the scan (when due), the odometry and the
//! truth, and waits for the Command stamped with that tick before it steps on; the
//! estimator answers each Odometry with a PoseEstimate, the controller each PoseEstimate
//! with a Command. The planner publishes the path (latched) and serves it to late joiners.
//! Any node ends on Stop; the sim ends the run with Finished. A node whose launcher is gone
//! exits (it also gets SIGKILL from the kernel, see `launch::supervisor`).

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::{Duration, Instant};

use anyhow::{Context, bail};
use bikeloop::convert;
use bikeloop::node::{ControllerNode, EstimatorNode, PlannerNode, ReplanRequest, SimNode};
use bikeloop::scenario::Scenario;
use bus::{Bus, ControlKind, NodeId, Publisher, RunControl, Subscriber, Topic, TopicCounters};
use serde::Serialize;

use crate::cli::{NodeArgs, NodeKind};

/// How long a node waits for the others at startup.
const STARTUP_TIMEOUT: Duration = Duration::from_secs(20);
/// How long one wait sleeps before the node checks control messages and its launcher.
const WAIT_SLICE: Duration = Duration::from_millis(100);
/// Heartbeat period.
const HEARTBEAT_PERIOD: Duration = Duration::from_millis(200);
/// How long a node waits for its lockstep input before it gives up.
const LOCKSTEP_TIMEOUT: Duration = Duration::from_secs(30);

/// Runs one node process.
pub fn run(args: &NodeArgs) -> anyhow::Result<ExitCode> {
    let (scenario, _) = Scenario::load_or_seed(Some(&args.scenario))?;
    let id = node_id(args.kind);
    let mut shell = Shell::open(&args.run_id, id, args.report.clone())?;
    let result = match args.kind {
        NodeKind::Sim => match args.realtime_speed {
            None => run_sim(&mut shell, &scenario),
            Some(speed) if speed.is_finite() && speed > 0.0 => {
                run_sim_realtime(&mut shell, &scenario, speed)
            }
            Some(speed) => bail!("--realtime-speed must be a finite number > 0 (got {speed})"),
        },
        NodeKind::Estimator => run_estimator(&mut shell, &scenario),
        NodeKind::Planner => run_planner(&mut shell, &scenario),
        NodeKind::Controller => run_controller(&mut shell, &scenario),
    };
    match result {
        Ok(report) => {
            shell.write_report(report)?;
            Ok(ExitCode::SUCCESS)
        }
        Err(err) => Err(err.context(format!("node {}", id.name()))),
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

/// What ended a wait.
enum Waited<T> {
    Got(T),
    Stopped,
}

/// Message counters of one port, as JSON.
#[derive(Debug, Clone, Copy, Default, Serialize, serde::Deserialize)]
pub struct PortCounters {
    /// Messages sent (publisher).
    pub sent: u64,
    /// Valid messages received (subscriber).
    pub received: u64,
    /// Messages lost on the way (gaps in `seq`).
    pub dropped: u64,
    /// Messages that failed validation and were not used.
    pub rejected: u64,
}

impl From<TopicCounters> for PortCounters {
    fn from(c: TopicCounters) -> Self {
        Self {
            sent: c.sent,
            received: c.received,
            dropped: c.dropped,
            rejected: c.rejected,
        }
    }
}

/// A node's final report, written as JSON for the launcher.
#[derive(Debug, Default, Serialize, serde::Deserialize)]
pub struct NodeReport {
    /// Per-port counters as this node saw them: `"<topic> (in)"` or `"<topic> (out)"`.
    pub topics: std::collections::BTreeMap<String, PortCounters>,
    /// The sim's verdict: end reason code, ticks, sim time, trajectory hash.
    pub sim: Option<SimVerdict>,
    /// The run's figures, scored by the sim node (which alone sees the truth) in lockstep.
    pub outcome: Option<bikeloop::scoring::MissionOutcome>,
}

/// Real-time figures of the sim node.
#[derive(Debug, Clone, Serialize, serde::Deserialize)]
pub struct RealtimeStats {
    /// Sim seconds per wall-clock second.
    pub speed: f64,
    /// Commands that answered a published tick.
    pub commands: u64,
    /// Median time from publishing a tick's sensors to receiving its command [ms].
    pub latency_p50_ms: f64,
    /// 99th percentile of that latency [ms].
    pub latency_p99_ms: f64,
    /// Control ticks whose command had not arrived by the next control tick.
    pub deadline_misses: u64,
    /// Control ticks the sim reached late on the wall clock (the machine could not keep up).
    pub late_ticks: u64,
}

/// What the sim node knows at the end.
#[derive(Debug, Serialize, serde::Deserialize)]
pub struct SimVerdict {
    /// Wall time of the sim loop from Start to Finished [s] (measurement only: nothing
    /// decides on it).
    pub loop_wall_time_s: f64,
    /// Real-time figures (`None` in lockstep).
    pub realtime: Option<RealtimeStats>,
    /// `EndReason::code`.
    pub end_reason: i32,
    /// Physics steps run.
    pub ticks: u64,
    /// Sim time at the end [s].
    pub sim_time_s: f64,
    /// Trajectory hash.
    pub trajectory_hash: u64,
}

/// The bus around one node: control in and out, heartbeats, the launcher watch.
struct Shell {
    bus: Bus,
    id: NodeId,
    control_out: Publisher<RunControl>,
    control_in: Subscriber<RunControl>,
    last_heartbeat: Instant,
    launcher_pid: u32,
    report_path: Option<PathBuf>,
}

impl Shell {
    fn open(run_id: &str, id: NodeId, report_path: Option<PathBuf>) -> anyhow::Result<Self> {
        let bus = Bus::open(run_id, id.name())
            .with_context(|| format!("opening the bus of run {run_id}"))?;
        let control_out = bus.publisher::<RunControl>(Topic::RunControl)?;
        let control_in = bus.subscriber::<RunControl>(Topic::RunControl)?;
        Ok(Self {
            bus,
            id,
            control_out,
            control_in,
            last_heartbeat: Instant::now(),
            launcher_pid: std::os::unix::process::parent_id(),
            report_path,
        })
    }

    fn say(&mut self, kind: ControlKind, code: i32, value: u64) -> anyhow::Result<()> {
        self.say_at(bus::Stamp::zeroed(), kind, code, value)
    }

    fn say_at(
        &mut self,
        stamp: bus::Stamp,
        kind: ControlKind,
        code: i32,
        value: u64,
    ) -> anyhow::Result<()> {
        let mut message = RunControl::new(kind, self.id, code, value);
        message.stamp = stamp;
        self.control_out.send(message)?;
        Ok(())
    }

    /// Drains control messages; true when the launcher said Stop.
    fn stop_requested(&mut self) -> anyhow::Result<bool> {
        let mut stop = false;
        while let Some(message) = self.control_in.try_recv()? {
            if message.control_kind() == Ok(ControlKind::Stop) {
                stop = true;
            }
        }
        if std::os::unix::process::parent_id() != self.launcher_pid {
            bail!("the launcher is gone");
        }
        Ok(stop)
    }

    fn heartbeat_if_due(&mut self) -> anyhow::Result<()> {
        if self.last_heartbeat.elapsed() >= HEARTBEAT_PERIOD {
            self.last_heartbeat = Instant::now();
            self.say(ControlKind::Heartbeat, 0, 0)?;
        }
        Ok(())
    }

    /// Waits until every input topic has a publisher (and attaches), then says Ready until Start.
    fn handshake(&mut self, inputs: &mut [&mut dyn Attach]) -> anyhow::Result<Waited<()>> {
        self.handshake_serving(inputs, &mut || Ok(()))
    }

    /// [`Shell::handshake`], calling `serve` between waits (the planner serves its latched
    /// path to late joiners while it waits for Start).
    fn handshake_serving(
        &mut self,
        inputs: &mut [&mut dyn Attach],
        serve: &mut dyn FnMut() -> anyhow::Result<()>,
    ) -> anyhow::Result<Waited<()>> {
        let deadline = Instant::now() + STARTUP_TIMEOUT;
        for input in inputs.iter_mut() {
            if !input.wait_for_publisher(deadline.saturating_duration_since(Instant::now()))? {
                bail!(
                    "no publisher on {} after {STARTUP_TIMEOUT:?}: is every node running?",
                    input.name()
                );
            }
        }
        let mut last_ready: Option<Instant> = None;
        loop {
            serve()?;
            if last_ready.is_none_or(|t| t.elapsed() >= Duration::from_millis(100)) {
                self.say(ControlKind::Ready, 0, 0)?;
                last_ready = Some(Instant::now());
            }
            if let Some(message) = self.control_in.recv_timeout(Duration::from_millis(50))? {
                match message.control_kind() {
                    Ok(ControlKind::Start) => return Ok(Waited::Got(())),
                    Ok(ControlKind::Stop) => return Ok(Waited::Stopped),
                    _ => {}
                }
            }
            if Instant::now() > deadline {
                bail!("no Start from the launcher after {STARTUP_TIMEOUT:?}");
            }
            if std::os::unix::process::parent_id() != self.launcher_pid {
                bail!("the launcher is gone");
            }
        }
    }

    /// The next message on `input` that `accept`s, while watching control and heartbeating.
    fn wait_for<T: bus::Message>(
        &mut self,
        input: &mut Subscriber<T>,
        what: &str,
        mut accept: impl FnMut(&T) -> bool,
    ) -> anyhow::Result<Waited<T>> {
        let deadline = Instant::now() + LOCKSTEP_TIMEOUT;
        loop {
            while let Some(message) = input.try_recv()? {
                if accept(&message) {
                    return Ok(Waited::Got(message));
                }
            }
            if let Some(rejection) = input.take_first_rejection() {
                eprintln!(
                    "warning: node {}: rejected an invalid {what}: {rejection:?} (further ones are counted)",
                    self.id.name()
                );
            }
            if self.stop_requested()? {
                return Ok(Waited::Stopped);
            }
            self.heartbeat_if_due()?;
            if Instant::now() > deadline {
                bail!("no {what} for {LOCKSTEP_TIMEOUT:?}");
            }
            input.recv_timeout_peek(WAIT_SLICE)?;
        }
    }

    /// The sim node writes the run's sensor log beside its report.
    fn write_logs(&self, outcome: &bikeloop::scoring::MissionOutcome) -> anyhow::Result<()> {
        if let Some(dir) = self
            .report_path
            .as_deref()
            .and_then(std::path::Path::parent)
        {
            crate::cmd::run::write_logs(dir, outcome)?;
        }
        Ok(())
    }

    fn write_report(&self, report: NodeReport) -> anyhow::Result<()> {
        if let Some(path) = &self.report_path {
            let json = serde_json::to_string_pretty(&report)?;
            std::fs::write(path, json).with_context(|| format!("writing {}", path.display()))?;
        }
        Ok(())
    }
}

/// The startup side of a subscriber, type-erased for the handshake.
trait Attach {
    fn wait_for_publisher(&mut self, timeout: Duration) -> anyhow::Result<bool>;
    fn name(&self) -> &'static str;
}

impl<T: bus::Message> Attach for Subscriber<T> {
    fn wait_for_publisher(&mut self, timeout: Duration) -> anyhow::Result<bool> {
        Ok(Subscriber::wait_for_publisher(self, timeout)?)
    }
    fn name(&self) -> &'static str {
        self.topic().service_name()
    }
}

/// Waits on a subscriber's listener without taking a message (the caller drains).
trait PeekWait {
    fn recv_timeout_peek(&self, timeout: Duration) -> anyhow::Result<()>;
}

impl<T: bus::Message> PeekWait for Subscriber<T> {
    fn recv_timeout_peek(&self, timeout: Duration) -> anyhow::Result<()> {
        bus::wait_any(&[self], timeout)?;
        Ok(())
    }
}

fn counters<T: bus::Message>(sub: &Subscriber<T>) -> (String, PortCounters) {
    (
        format!("{} (in)", sub.topic().service_name()),
        sub.counters().into(),
    )
}

fn sent<T: bus::Message>(publisher: &Publisher<T>) -> (String, PortCounters) {
    (
        format!("{} (out)", publisher.topic().service_name()),
        publisher.counters().into(),
    )
}

/// The scorer the sim node keeps (it alone sees the truth, so it scores in lockstep).
fn new_scorer(scenario: &Scenario) -> anyhow::Result<bikeloop::scoring::Scorer> {
    let path = planner::MissionPlan::plan(&scenario.mission, &scenario.planner)?.path();
    let landmarks = EstimatorNode::new(scenario)?.landmarks().to_vec();
    bikeloop::scoring::Scorer::new(scenario, path, landmarks)
}

/// The sim node's side of the bus and what it keeps: the world, the scorer, its ports.
/// Lockstep and real time share it and differ only in how they wait for commands.
struct SimShell {
    sim: SimNode,
    scorer: bikeloop::scoring::Scorer,
    scan_out: Publisher<bus::LidarScan>,
    odometry_out: Publisher<bus::Odometry>,
    truth_out: Publisher<bus::GroundTruth>,
    command_in: Subscriber<bus::Command>,
    estimate_in: Subscriber<bus::PoseEstimate>,
    path_in: Subscriber<bus::Path>,
    final_truth: geometry::Pose,
}

impl SimShell {
    /// Opens the ports and completes the handshake; `None` when stopped before Start.
    fn open(shell: &mut Shell, scenario: &Scenario) -> anyhow::Result<Option<Self>> {
        let mut node = Self {
            sim: SimNode::new(scenario)?,
            scorer: new_scorer(scenario)?,
            scan_out: shell.bus.publisher(Topic::LidarScan)?,
            odometry_out: shell.bus.publisher(Topic::Odometry)?,
            truth_out: shell.bus.publisher(Topic::GroundTruth)?,
            command_in: shell.bus.subscriber(Topic::Command)?,
            estimate_in: shell.bus.subscriber(Topic::PoseEstimate)?,
            path_in: shell.bus.subscriber(Topic::Path)?,
            final_truth: scenario.mission.start.to_pose(),
        };
        let inputs: &mut [&mut dyn Attach] = &mut [
            &mut node.command_in,
            &mut node.estimate_in,
            &mut node.path_in,
        ];
        Ok(match shell.handshake(inputs)? {
            Waited::Got(()) => Some(node),
            Waited::Stopped => None,
        })
    }

    /// Publishes the frame's scan (when due), odometry and truth, in that order.
    fn publish(&mut self, frame: &bikeloop::node::SensorFrame) -> anyhow::Result<()> {
        let (scan, odometry, truth) = convert::frame_to_messages(frame)?;
        if let Some(scan) = scan {
            self.scan_out.send(scan)?;
        }
        self.odometry_out.send(odometry)?;
        self.truth_out.send(truth)?;
        Ok(())
    }

    /// Scores the tick (against a re-planned path if one came) and steps the world.
    fn score_and_act(
        &mut self,
        scenario: &Scenario,
        frame: &bikeloop::node::SensorFrame,
        estimate: &bikeloop::node::Estimate,
        steering: &bikeloop::node::Steering,
    ) -> anyhow::Result<Option<bikeloop::node::EndReason>> {
        // A re-plan reached the controller before its command: score against the new path.
        while let Some(path) = self.path_in.try_recv()? {
            if path.version > 0 {
                self.scorer
                    .set_path(convert::path_from_message(&path), scenario)?;
            }
        }
        self.scorer.record(frame, estimate, steering);
        self.final_truth = frame.truth.pose;
        Ok(self.sim.act(frame, steering))
    }

    /// Says Finished, waits for Stop, scores, writes the log, and reports.
    fn finish(
        self,
        shell: &mut Shell,
        scenario: &Scenario,
        end: bikeloop::node::EndReason,
        loop_wall_time_s: f64,
        realtime: Option<RealtimeStats>,
    ) -> anyhow::Result<NodeReport> {
        let report = self.sim.report(end);
        let stamp = bus::Stamp::new(report.ticks, report.sim_time_s);
        shell.say_at(
            stamp,
            ControlKind::Finished,
            end.code(),
            report.trajectory_hash,
        )?;
        // Stay until the launcher says Stop, so nobody misses our last messages.
        let deadline = Instant::now() + Duration::from_secs(5);
        while !shell.stop_requested()? && Instant::now() < deadline {
            shell.heartbeat_if_due()?;
            shell.control_in.recv_timeout_peek(WAIT_SLICE)?;
        }
        let topics = [
            sent(&self.scan_out),
            sent(&self.odometry_out),
            sent(&self.truth_out),
            counters(&self.command_in),
            counters(&self.estimate_in),
            counters(&self.path_in),
        ]
        .into();
        let outcome = self.scorer.finish(scenario, &report, self.final_truth)?;
        shell.write_logs(&outcome)?;
        Ok(NodeReport {
            topics,
            outcome: Some(outcome),
            sim: Some(SimVerdict {
                loop_wall_time_s,
                realtime,
                end_reason: end.code(),
                ticks: report.ticks,
                sim_time_s: report.sim_time_s,
                trajectory_hash: report.trajectory_hash,
            }),
        })
    }
}

fn run_sim(shell: &mut Shell, scenario: &Scenario) -> anyhow::Result<NodeReport> {
    let Some(mut node) = SimShell::open(shell, scenario)? else {
        return Ok(NodeReport::default());
    };
    let loop_started = Instant::now();
    let end = loop {
        let frame = node.sim.sense();
        node.publish(&frame)?;
        let tick = frame.tick;
        let command =
            match shell.wait_for(&mut node.command_in, "command", |c| c.stamp.tick == tick)? {
                Waited::Got(command) => command,
                Waited::Stopped => return Ok(NodeReport::default()),
            };
        // The estimate the command answered was published before it.
        let estimate = match shell.wait_for(&mut node.estimate_in, "pose estimate", |e| {
            e.stamp.tick == tick
        })? {
            Waited::Got(estimate) => convert::estimate_from_message(&estimate),
            Waited::Stopped => return Ok(NodeReport::default()),
        };
        let steering = convert::steering_from_message(&command);
        if let Some(end) = node.score_and_act(scenario, &frame, &estimate, &steering)? {
            break end;
        }
    };
    let loop_wall_time_s = loop_started.elapsed().as_secs_f64();
    node.finish(shell, scenario, end, loop_wall_time_s, None)
}

fn run_sim_realtime(
    shell: &mut Shell,
    scenario: &Scenario,
    speed: f64,
) -> anyhow::Result<NodeReport> {
    let Some(mut node) = SimShell::open(shell, scenario)? else {
        return Ok(NodeReport::default());
    };
    let wall_start = Instant::now();
    let mut latest_estimate: Option<bikeloop::node::Estimate> = None;
    let mut published_at: std::collections::VecDeque<(u64, Instant)> =
        std::collections::VecDeque::new();
    let mut latencies_ms: Vec<f64> = Vec::new();
    let mut steering = bikeloop::node::Steering {
        tick: 0,
        v_mps: 0.0,
        omega_radps: 0.0,
        target: scenario.mission.start.to_pose().position(),
        cross_track_m: 0.0,
        progress_m: 0.0,
        segment_idx: 0,
        finished: false,
    };
    let (mut deadline_misses, mut late_ticks) = (0u64, 0u64);
    let mut answered_previous = true;
    let end = loop {
        let frame = node.sim.sense();
        // Pace: this tick is due at its sim time divided by the speed.
        let due = wall_start + Duration::from_secs_f64(frame.time_s / speed);
        if Instant::now() > due + Duration::from_millis(5) {
            late_ticks += 1;
        }
        if !answered_previous {
            deadline_misses += 1;
        }
        node.publish(&frame)?;
        published_at.push_back((frame.tick, Instant::now()));
        if published_at.len() > 64 {
            published_at.pop_front();
        }
        answered_previous = false;
        // Until the next tick is due, take whatever commands arrive; act on the latest.
        let next_due = wall_start
            + Duration::from_secs_f64((frame.time_s + 1.0 / scenario.sim.control_rate_hz) / speed);
        loop {
            while let Some(command) = node.command_in.try_recv()? {
                if let Some((_, at)) = published_at
                    .iter()
                    .find(|(tick, _)| *tick == command.stamp.tick)
                {
                    latencies_ms.push(at.elapsed().as_secs_f64() * 1e3);
                }
                answered_previous |= command.stamp.tick == frame.tick;
                steering = convert::steering_from_message(&command);
            }
            if shell.stop_requested()? {
                return Ok(NodeReport::default());
            }
            shell.heartbeat_if_due()?;
            let left = next_due.saturating_duration_since(Instant::now());
            if left.is_zero() {
                break;
            }
            node.command_in.recv_timeout_peek(left.min(WAIT_SLICE))?;
        }
        // Score the tick with whatever the estimator last said (real time: it may lag).
        while let Some(estimate) = node.estimate_in.try_recv()? {
            latest_estimate = Some(convert::estimate_from_message(&estimate));
        }
        let Some(estimate) = latest_estimate else {
            // Nothing to score yet: just step.
            if let Some(end) = node.sim.act(&frame, &steering) {
                break end;
            }
            continue;
        };
        if let Some(end) = node.score_and_act(scenario, &frame, &estimate, &steering)? {
            break end;
        }
    };
    let loop_wall_time_s = wall_start.elapsed().as_secs_f64();
    latencies_ms.sort_by(f64::total_cmp);
    let percentile = |p: f64| {
        if latencies_ms.is_empty() {
            f64::NAN
        } else {
            latencies_ms[((latencies_ms.len() - 1) as f64 * p).round() as usize]
        }
    };
    let realtime = RealtimeStats {
        speed,
        commands: latencies_ms.len() as u64,
        latency_p50_ms: percentile(0.5),
        latency_p99_ms: percentile(0.99),
        deadline_misses,
        late_ticks,
    };
    node.finish(shell, scenario, end, loop_wall_time_s, Some(realtime))
}

fn run_estimator(shell: &mut Shell, scenario: &Scenario) -> anyhow::Result<NodeReport> {
    let mut estimator = EstimatorNode::new(scenario)?;
    let mut odometry_in = shell.bus.subscriber::<bus::Odometry>(Topic::Odometry)?;
    let mut scan_in = shell.bus.subscriber::<bus::LidarScan>(Topic::LidarScan)?;
    let mut estimate_out = shell
        .bus
        .publisher::<bus::PoseEstimate>(Topic::PoseEstimate)?;
    if let Waited::Stopped =
        shell.handshake(&mut [&mut odometry_in as &mut dyn Attach, &mut scan_in])?
    {
        return Ok(NodeReport::default());
    }
    loop {
        let odometry = match shell.wait_for(&mut odometry_in, "odometry", |_| true)? {
            Waited::Got(odometry) => odometry,
            Waited::Stopped => break,
        };
        let tick = odometry.stamp.tick;
        let scan = if odometry.scan_follows != 0 {
            // The sim publishes the scan before the odometry of the same tick.
            match shell.wait_for(&mut scan_in, "lidar scan", |s| s.stamp.tick == tick)? {
                Waited::Got(scan) => Some(convert::observations_from_message(&scan)),
                Waited::Stopped => break,
            }
        } else {
            None
        };
        let estimate = estimator.update(
            tick,
            odometry.stamp.sim_time_s,
            &convert::odometry_from_message(&odometry),
            scan.as_deref(),
        );
        estimate_out.send(convert::estimate_to_message(&estimate))?;
    }
    Ok(NodeReport {
        topics: [
            counters(&odometry_in),
            counters(&scan_in),
            sent(&estimate_out),
        ]
        .into(),
        ..NodeReport::default()
    })
}

fn run_planner(shell: &mut Shell, scenario: &Scenario) -> anyhow::Result<NodeReport> {
    let mut planner = PlannerNode::new(scenario);
    let mut path_out = shell.bus.publisher::<bus::Path>(Topic::Path)?;
    let mut estimate_in = shell
        .bus
        .subscriber::<bus::PoseEstimate>(Topic::PoseEstimate)?;
    path_out.send(convert::path_to_message(
        &planner.mission_path(scenario)?,
        0,
        0,
        0.0,
    )?)?;
    if let Waited::Stopped = shell
        .handshake_serving(&mut [&mut estimate_in as &mut dyn Attach], &mut || {
            Ok(path_out.update_connections()?)
        })?
    {
        return Ok(NodeReport::default());
    }
    // Serve the latched path to late joiners; re-plan on request, from the estimate of the
    // tick the request names, until Stop.
    let mut recent: std::collections::VecDeque<bus::PoseEstimate> =
        std::collections::VecDeque::new();
    let mut replans = 0u64;
    'serve: loop {
        while let Some(estimate) = estimate_in.try_recv()? {
            recent.push_back(estimate);
            if recent.len() > 64 {
                recent.pop_front();
            }
        }
        while let Some(message) = shell.control_in.try_recv()? {
            match message.control_kind() {
                Ok(ControlKind::Stop) => break 'serve,
                Ok(ControlKind::ReplanRequest) => {
                    let tick = message.value;
                    let estimate = match recent.iter().rev().find(|e| e.stamp.tick == tick) {
                        Some(estimate) => *estimate,
                        None => match shell.wait_for(
                            &mut estimate_in,
                            "pose estimate to re-plan from",
                            |e| e.stamp.tick == tick,
                        )? {
                            Waited::Got(estimate) => estimate,
                            Waited::Stopped => break 'serve,
                        },
                    };
                    let request = ReplanRequest {
                        from: convert::estimate_from_message(&estimate).pose,
                        next_waypoint: usize::try_from(message.code).unwrap_or(usize::MAX),
                    };
                    let (path, version) = planner.replan(&request)?;
                    eprintln!(
                        "planner: re-plan {version} at tick {tick} from ({:.2}, {:.2}) through waypoint {} on",
                        request.from.x,
                        request.from.y,
                        request.next_waypoint + 1
                    );
                    path_out.send(convert::path_to_message(
                        &path,
                        version,
                        tick,
                        estimate.stamp.sim_time_s,
                    )?)?;
                    replans += 1;
                }
                _ => {}
            }
        }
        if std::os::unix::process::parent_id() != shell.launcher_pid {
            bail!("the launcher is gone");
        }
        path_out.update_connections()?;
        shell.heartbeat_if_due()?;
        bus::wait_any(&[&shell.control_in, &estimate_in], WAIT_SLICE)?;
    }
    let _ = replans;
    Ok(NodeReport {
        topics: [sent(&path_out), counters(&estimate_in)].into(),
        ..NodeReport::default()
    })
}

fn run_controller(shell: &mut Shell, scenario: &Scenario) -> anyhow::Result<NodeReport> {
    let mut path_in = shell.bus.subscriber::<bus::Path>(Topic::Path)?;
    let mut estimate_in = shell
        .bus
        .subscriber::<bus::PoseEstimate>(Topic::PoseEstimate)?;
    let mut command_out = shell.bus.publisher::<bus::Command>(Topic::Command)?;
    if !path_in.wait_for_publisher(STARTUP_TIMEOUT)? {
        bail!("no planner publishing the path after {STARTUP_TIMEOUT:?}");
    }
    let path = match shell.wait_for(&mut path_in, "path", |_| true)? {
        Waited::Got(path) => convert::path_from_message(&path),
        Waited::Stopped => return Ok(NodeReport::default()),
    };
    let mut controller = ControllerNode::new(scenario, path)?;
    if let Waited::Stopped = shell.handshake(&mut [&mut estimate_in as &mut dyn Attach])? {
        return Ok(NodeReport::default());
    }
    let mut path_version = 0u64;
    loop {
        let estimate = match shell.wait_for(&mut estimate_in, "pose estimate", |_| true)? {
            Waited::Got(estimate) => convert::estimate_from_message(&estimate),
            Waited::Stopped => break,
        };
        let mut steering = controller.update(&estimate);
        if let Some(request) = controller.replan_request(&estimate, &steering) {
            // Lockstep: the command waits for the new path, so both modes re-plan alike.
            let code = i32::try_from(request.next_waypoint).unwrap_or(i32::MAX);
            shell.say(ControlKind::ReplanRequest, code, estimate.tick)?;
            let wanted = path_version + 1;
            let path =
                match shell.wait_for(&mut path_in, "re-planned path", |p| p.version == wanted)? {
                    Waited::Got(path) => path,
                    Waited::Stopped => break,
                };
            path_version = wanted;
            controller.set_path(convert::path_from_message(&path), &request, estimate.time_s)?;
            steering = controller.update(&estimate);
        }
        command_out.send(convert::steering_to_message(&steering, estimate.time_s))?;
    }
    Ok(NodeReport {
        topics: [
            counters(&path_in),
            counters(&estimate_in),
            sent(&command_out),
        ]
        .into(),
        ..NodeReport::default()
    })
}
