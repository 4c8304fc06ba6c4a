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
use crate::record;
use bikeloop::fault::{BusLink, ProcessFault, fault_seed, process_fault};
use faults::BusTopic;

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
    let target = record::Target {
        file: args.record.clone(),
        connect: args.connect.clone(),
    };
    // Each node records its own entities into its own part; the sim sends the blueprint.
    let recording = if target.is_off() {
        None
    } else {
        let role = if args.kind == NodeKind::Sim {
            record::Role::Primary
        } else {
            record::Role::Part
        };
        Some(record::open(&target, &args.run_id, role)?)
    };
    let rec = recording.clone();
    let result = match args.kind {
        NodeKind::Sim => match args.realtime_speed {
            None => run_sim(&mut shell, &scenario, rec),
            Some(speed) if speed.is_finite() && speed > 0.0 => {
                run_sim_realtime(&mut shell, &scenario, speed, rec)
            }
            Some(speed) => bail!("--realtime-speed must be a finite number > 0 (got {speed})"),
        },
        NodeKind::Estimator => run_estimator(&mut shell, &scenario, rec),
        NodeKind::Planner => run_planner(&mut shell, &scenario, rec),
        NodeKind::Controller => run_controller(&mut shell, &scenario, rec),
    };
    if let Some(recording) = recording {
        record::close(recording).with_context(|| format!("node {}", id.name()))?;
    }
    match result {
        Ok(report) => {
            shell.write_report(report)?;
            Ok(ExitCode::SUCCESS)
        }
        Err(err) => Err(err.context(format!("node {}", id.name()))),
    }
}

/// Estimates the planner keeps to re-plan from: 10 s at 100 Hz.
const RECENT_ESTIMATES: usize = 1000;

/// Carries out a process fault on this very process: `kill` dies by SIGKILL (no report:
/// as a crash would), `hang` stops answering for good (no messages, no heartbeats; in
/// lockstep the whole run waits, and the launcher's watchdog ends it). Both first call
/// `flush_recording` to write out what the node's recorder holds: the fault stands for a
/// crash or a stuck node, but the recording should still show the node up to its end (a
/// real crash loses what the recorder buffered, up to 20 s).
fn carry_out(
    fault: Option<ProcessFault>,
    node: &str,
    flush_recording: impl FnOnce() -> anyhow::Result<()>,
) {
    match fault {
        None => {}
        Some(ProcessFault::Kill) => {
            if let Err(err) = flush_recording() {
                eprintln!("{node}: cannot write out the recording before the kill: {err:#}");
            }
            eprintln!("{node}: fault injected: kill (SIGKILL to myself)");
            // SAFETY: raise has no memory-safety preconditions; SIGKILL cannot be caught.
            unsafe {
                libc::raise(libc::SIGKILL);
            }
        }
        Some(ProcessFault::Hang) => {
            if let Err(err) = flush_recording() {
                eprintln!("{node}: cannot write out the recording before the hang: {err:#}");
            }
            eprintln!("{node}: fault injected: hang (no more messages or heartbeats)");
            loop {
                std::thread::sleep(Duration::from_secs(1));
            }
        }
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
    /// What the bus faults did at this node's receiving ends, by schedule index.
    #[serde(default)]
    pub fault_effects: Vec<(usize, faults::FaultEffects)>,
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
    recorder: Option<record::SimRecorder>,
    command_link: BusLink<bikeloop::node::Steering>,
    applied: Option<bikeloop::node::Steering>,
    last_time_s: f64,
}

impl SimShell {
    /// Opens the ports and completes the handshake; `None` when stopped before Start.
    fn open(
        shell: &mut Shell,
        scenario: &Scenario,
        recording: Option<rerun::RecordingStream>,
    ) -> anyhow::Result<Option<Self>> {
        let recorder = match recording {
            Some(rec) => Some(record::SimRecorder::new(rec, scenario)?),
            None => None,
        };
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
            recorder,
            command_link: BusLink::new(
                &scenario.faults,
                fault_seed(scenario),
                BusTopic::Command,
                bikeloop::fault::ticks_per_control(scenario),
            ),
            applied: None,
            last_time_s: 0.0,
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

    /// Stopped before the end (another node failed): keep what was recorded so far.
    fn abandon(self) -> anyhow::Result<NodeReport> {
        if let Some(recorder) = self.recorder {
            recorder.close()?;
        }
        Ok(NodeReport::default())
    }

    /// The command the sim acts on: this tick's, unless a bus fault lost or delayed it
    /// (then the last one in force, as in process).
    fn receive_command(
        &mut self,
        frame: &bikeloop::node::SensorFrame,
        command: bikeloop::node::Steering,
    ) -> bikeloop::node::Steering {
        let steering = match self.command_link.pass(frame.tick, frame.time_s, command) {
            Some(delivered) => delivered,
            None => bikeloop::mission::held_command(self.applied.as_ref(), frame.tick),
        };
        self.applied = Some(steering);
        steering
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
        let score = self.scorer.record(frame, estimate, steering);
        if let Some(recorder) = &mut self.recorder {
            recorder.tick(frame, estimate, &score)?;
        }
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
        let mut outcome = self.scorer.finish(scenario, &report, self.final_truth)?;
        bikeloop::fault::add_effects(&mut outcome.faults, &self.command_link.effects());
        if let Some(mut recorder) = self.recorder {
            recorder.finish(&outcome)?;
            recorder.close()?;
        }
        shell.write_logs(&outcome)?;
        Ok(NodeReport {
            topics,
            outcome: Some(outcome),
            fault_effects: Vec::new(),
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

fn run_sim(
    shell: &mut Shell,
    scenario: &Scenario,
    recording: Option<rerun::RecordingStream>,
) -> anyhow::Result<NodeReport> {
    let Some(mut node) = SimShell::open(shell, scenario, recording)? else {
        return Ok(NodeReport::default());
    };
    let loop_started = Instant::now();
    let end = loop {
        let frame = node.sim.sense();
        carry_out(
            process_fault(
                &scenario.faults,
                faults::Node::Sim,
                node.last_time_s,
                frame.time_s,
            ),
            "sim",
            || node.recorder.as_mut().map_or(Ok(()), |r| r.flush_now()),
        );
        node.last_time_s = frame.time_s;
        node.publish(&frame)?;
        let tick = frame.tick;
        let command =
            match shell.wait_for(&mut node.command_in, "command", |c| c.stamp.tick == tick)? {
                Waited::Got(command) => command,
                Waited::Stopped => return node.abandon(),
            };
        // The estimate the command answered was published before it.
        let estimate = match shell.wait_for(&mut node.estimate_in, "pose estimate", |e| {
            e.stamp.tick == tick
        })? {
            Waited::Got(estimate) => convert::estimate_from_message(&estimate),
            Waited::Stopped => return node.abandon(),
        };
        let steering = node.receive_command(&frame, convert::steering_from_message(&command));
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
    recording: Option<rerun::RecordingStream>,
) -> anyhow::Result<NodeReport> {
    let Some(mut node) = SimShell::open(shell, scenario, recording)? else {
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
                steering = node.receive_command(&frame, convert::steering_from_message(&command));
            }
            if shell.stop_requested()? {
                return node.abandon();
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

fn run_estimator(
    shell: &mut Shell,
    scenario: &Scenario,
    recording: Option<rerun::RecordingStream>,
) -> anyhow::Result<NodeReport> {
    let mut estimator = EstimatorNode::new(scenario)?;
    let mut recorder = match recording {
        Some(rec) => Some(record::EstimatorRecorder::new(rec, scenario)?),
        None => None,
    };
    let mut odometry_in = shell.bus.subscriber::<bus::Odometry>(Topic::Odometry)?;
    let mut scan_in = shell.bus.subscriber::<bus::LidarScan>(Topic::LidarScan)?;
    let mut estimate_out = shell
        .bus
        .publisher::<bus::PoseEstimate>(Topic::PoseEstimate)?;
    let seed = fault_seed(scenario);
    let k = bikeloop::fault::ticks_per_control(scenario);
    let mut odometry_link = BusLink::new(&scenario.faults, seed, BusTopic::Odometry, k);
    let mut scan_link = BusLink::new(&scenario.faults, seed, BusTopic::Lidar, k);
    let mut last_time_s = 0.0;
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
        let (tick, time_s) = (odometry.stamp.tick, odometry.stamp.sim_time_s);
        carry_out(
            process_fault(
                &scenario.faults,
                faults::Node::Estimator,
                last_time_s,
                time_s,
            ),
            "estimator",
            || recorder.as_mut().map_or(Ok(()), |r| r.flush_now()),
        );
        last_time_s = time_s;
        let scan = if odometry.scan_follows != 0 {
            // The sim publishes the scan before the odometry of the same tick.
            match shell.wait_for(&mut scan_in, "lidar scan", |s| s.stamp.tick == tick)? {
                Waited::Got(scan) => {
                    scan_link.pass(tick, time_s, convert::observations_from_message(&scan))
                }
                Waited::Stopped => break,
            }
        } else {
            None
        };
        let odometry = odometry_link.pass(tick, time_s, convert::odometry_from_message(&odometry));
        let estimate = estimator.update(tick, time_s, odometry.as_ref(), scan.as_deref());
        estimate_out.send(convert::estimate_to_message(&estimate))?;
        if let Some(recorder) = &mut recorder {
            recorder.tick(&estimate, estimator.corrections())?;
        }
    }
    if let Some(recorder) = recorder {
        recorder.close()?;
    }
    let mut fault_effects = odometry_link.effects();
    fault_effects.extend(scan_link.effects());
    Ok(NodeReport {
        topics: [
            counters(&odometry_in),
            counters(&scan_in),
            sent(&estimate_out),
        ]
        .into(),
        fault_effects,
        ..NodeReport::default()
    })
}

/// Where the estimate a re-plan request names is.
#[derive(Debug, PartialEq)]
enum Lookup {
    /// In the planner's history.
    Found(bus::PoseEstimate),
    /// Not there, but newer ones are: it was dropped.
    Missed,
    /// Not arrived yet.
    NotYet,
}

/// Finds the estimate of `tick` among the `recent` ones (oldest first).
fn find_estimate(recent: &std::collections::VecDeque<bus::PoseEstimate>, tick: u64) -> Lookup {
    match recent.iter().rev().find(|e| e.stamp.tick == tick) {
        Some(estimate) => Lookup::Found(*estimate),
        None if recent.back().is_some_and(|e| e.stamp.tick > tick) => Lookup::Missed,
        None => Lookup::NotYet,
    }
}

fn run_planner(
    shell: &mut Shell,
    scenario: &Scenario,
    recording: Option<rerun::RecordingStream>,
) -> anyhow::Result<NodeReport> {
    let mut planner = PlannerNode::new(scenario);
    let mut path_out = shell.bus.publisher::<bus::Path>(Topic::Path)?;
    let mut estimate_in = shell
        .bus
        .subscriber::<bus::PoseEstimate>(Topic::PoseEstimate)?;
    let mut recorder = match recording {
        Some(rec) => Some(record::PlannerRecorder::new(rec, scenario)?),
        None => None,
    };
    let mission_path = planner.mission_path(scenario)?;
    if let Some(recorder) = &mut recorder {
        recorder.path(&mission_path, 0, 0, 0.0)?;
    }
    path_out.send(convert::path_to_message(&mission_path, 0, 0, 0.0)?)?;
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
    let mut last_time_s = 0.0;
    'serve: loop {
        while let Some(estimate) = estimate_in.try_recv()? {
            let time_s = estimate.stamp.sim_time_s;
            carry_out(
                process_fault(&scenario.faults, faults::Node::Planner, last_time_s, time_s),
                "planner",
                || recorder.as_mut().map_or(Ok(()), |r| r.flush_now()),
            );
            last_time_s = time_s;
            recent.push_back(estimate);
            // A re-plan starts from the controller's newest estimate, which a bus fault can
            // leave up to `controller.stale_estimate_s` (<= 10 s) old.
            if recent.len() > RECENT_ESTIMATES {
                recent.pop_front();
            }
        }
        while let Some(message) = shell.control_in.try_recv()? {
            match message.control_kind() {
                Ok(ControlKind::Stop) => break 'serve,
                Ok(ControlKind::ReplanRequest) => {
                    let tick = message.value;
                    let estimate = match find_estimate(&recent, tick) {
                        Lookup::Found(estimate) => estimate,
                        // Dropped while this process was not scheduled (a delayed estimate
                        // under a bus fault, on a loaded machine): waiting would stall the
                        // run, so say so instead.
                        Lookup::Missed => bail!(
                            "cannot re-plan from the estimate of tick {tick}: the planner \
                             missed it ({} estimates dropped so far; the machine is too \
                             loaded for this run)",
                            estimate_in.counters().dropped
                        ),
                        Lookup::NotYet => match shell.wait_for(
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
                    if let Some(recorder) = &mut recorder {
                        recorder.path(&path, version, tick, estimate.stamp.sim_time_s)?;
                    }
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

fn run_controller(
    shell: &mut Shell,
    scenario: &Scenario,
    recording: Option<rerun::RecordingStream>,
) -> anyhow::Result<NodeReport> {
    let mut recorder = match recording {
        Some(rec) => Some(record::ControllerRecorder::new(rec, scenario)?),
        None => None,
    };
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
    let mut estimate_link = BusLink::new(
        &scenario.faults,
        fault_seed(scenario),
        BusTopic::Estimate,
        bikeloop::fault::ticks_per_control(scenario),
    );
    let mut latest: Option<bikeloop::node::Estimate> = None;
    let mut last_time_s = 0.0;
    loop {
        let message = match shell.wait_for(&mut estimate_in, "pose estimate", |_| true)? {
            Waited::Got(estimate) => estimate,
            Waited::Stopped => break,
        };
        let (tick, time_s) = (message.stamp.tick, message.stamp.sim_time_s);
        carry_out(
            process_fault(
                &scenario.faults,
                faults::Node::Controller,
                last_time_s,
                time_s,
            ),
            "controller",
            || recorder.as_mut().map_or(Ok(()), |r| r.flush_now()),
        );
        last_time_s = time_s;
        if let Some(delivered) =
            estimate_link.pass(tick, time_s, convert::estimate_from_message(&message))
        {
            latest = Some(delivered);
        }
        let mut steering = controller.command(tick, time_s, latest.as_ref());
        if let Some(estimate) = latest.filter(|_| !controller.is_braking())
            && let Some(request) = controller.replan_request(&estimate, &steering)
        {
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
            if let Some(recorder) = &mut recorder {
                recorder.replanned(wanted, estimate.tick, estimate.time_s)?;
            }
            controller.set_path(convert::path_from_message(&path), &request, estimate.time_s)?;
            steering = controller.command(tick, time_s, Some(&estimate));
        }
        command_out.send(convert::steering_to_message(&steering, time_s))?;
        if let Some(recorder) = &mut recorder {
            recorder.tick(tick, time_s, &steering, controller.is_braking())?;
        }
    }
    if let Some(recorder) = recorder {
        recorder.close()?;
    }
    Ok(NodeReport {
        topics: [
            counters(&path_in),
            counters(&estimate_in),
            sent(&command_out),
        ]
        .into(),
        fault_effects: estimate_link.effects(),
        ..NodeReport::default()
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn estimates(ticks: &[u64]) -> std::collections::VecDeque<bus::PoseEstimate> {
        ticks
            .iter()
            .map(|&tick| {
                let mut e = bus::PoseEstimate::zeroed();
                e.stamp = bus::Stamp::new(tick, tick as f64 * 0.02);
                e
            })
            .collect()
    }

    #[test]
    fn a_replan_estimate_dropped_before_newer_ones_is_missed_not_awaited() {
        // Regression: the planner waited forever for an estimate its subscriber had dropped
        // (a delayed estimate under a bus fault, with the planner starved of CPU).
        let recent = estimates(&[100, 104, 108, 112]);
        assert!(matches!(find_estimate(&recent, 104), Lookup::Found(e) if e.stamp.tick == 104));
        assert_eq!(find_estimate(&recent, 96), Lookup::Missed);
        assert_eq!(find_estimate(&recent, 106), Lookup::Missed);
        assert_eq!(find_estimate(&recent, 116), Lookup::NotYet);
        assert_eq!(find_estimate(&estimates(&[]), 4), Lookup::NotYet);
    }
}
