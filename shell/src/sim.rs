//! The sim's process loop. Lockstep: at each control tick publish the scan (when due) and
//! the odometry, wait for the tick's Command and PoseEstimate, then score, judge and step.
//! Real time: pace the ticks to the wall clock and act on whatever command arrived last.
//! Either way the sim ends the run with Finished and scores it; when the launcher says
//! Stop first (a node failed, the run was interrupted) it scores what it ran, so the
//! summary still has the figures up to the last scored tick. It also publishes the
//! referee's count of passed waypoints (`mission_status`), before the sensors of the tick
//! after each passage. Inputs whose stamps are out of place are rejected and counted
//! (`stamps.rs`).

use std::collections::VecDeque;
use std::time::{Duration, Instant};

use bus::{Publisher, Subscriber, Topic};
use runtime::node::{EndReason, Estimate, SensorFrame, SimNode, Steering};
use runtime::observer::Observer;
use runtime::scenario::Scenario;

use crate::convert;
use crate::protocol::{FINISHED_LINGER, WAIT_SLICE};
use crate::report::{NodeReport, RealtimeStats, SimVerdict};
use crate::session::{Session, Waited, warn_first_rejection};
use crate::stamps::StampRules;

/// The sim's ports.
struct Ports {
    scan_out: Publisher<bus::LidarScan>,
    odometry_out: Publisher<bus::Odometry>,
    status_out: Publisher<bus::MissionStatus>,
    command_in: Subscriber<bus::Command>,
    estimate_in: Subscriber<bus::PoseEstimate>,
    path_in: Subscriber<bus::Path>,
    /// Waypoints passed, as last published.
    passed: Option<usize>,
}

impl Ports {
    /// Subscribers first, then publishers (the handshake's order).
    fn open(session: &Session) -> anyhow::Result<Self> {
        let bus = session.bus();
        let command_in = bus.subscriber(Topic::Command)?;
        let estimate_in = bus.subscriber(Topic::PoseEstimate)?;
        let path_in = bus.subscriber(Topic::Path)?;
        Ok(Self {
            scan_out: bus.publisher(Topic::LidarScan)?,
            odometry_out: bus.publisher(Topic::Odometry)?,
            status_out: bus.publisher(Topic::MissionStatus)?,
            command_in,
            estimate_in,
            path_in,
            passed: None,
        })
    }

    /// The handshake, then the mission path (latched) to score against: the sim node, or
    /// `None` when the launcher said Stop first.
    fn join(&mut self, session: &Session, scenario: &Scenario) -> anyhow::Result<Option<SimNode>> {
        if let Waited::Stopped = session.handshake(
            &mut [
                &mut self.command_in,
                &mut self.estimate_in,
                &mut self.path_in,
            ],
            &mut || Ok(()),
        )? {
            return Ok(None);
        }
        match session.wait_for(&mut self.path_in, "mission path", "planner", |p| {
            Ok(p.version == 0)
        })? {
            Waited::Got(path) => Ok(Some(SimNode::new(
                scenario,
                convert::path_from_message(&path),
            )?)),
            Waited::Stopped => Ok(None),
        }
    }

    /// Publishes the referee's count when it changed (stamped with `judged`, the tick it
    /// was judged at), then the frame's scan (when due), then its odometry.
    fn publish(
        &mut self,
        node: &SimNode,
        judged: bus::Stamp,
        frame: &SensorFrame,
    ) -> anyhow::Result<()> {
        let (passed, total) = node.waypoints_passed();
        if self.passed != Some(passed) {
            self.status_out.send(bus::MissionStatus::new(
                judged,
                u32::try_from(passed).unwrap_or(u32::MAX),
                u32::try_from(total).unwrap_or(u32::MAX),
            ))?;
            self.passed = Some(passed);
        }
        let (scan, odometry) = convert::frame_to_messages(frame)?;
        if let Some(scan) = scan {
            self.scan_out.send(scan)?;
        }
        self.odometry_out.send(odometry)?;
        Ok(())
    }

    /// A re-plan reached the controller before its command: score against the new path.
    fn take_paths(&mut self, node: &mut SimNode) -> anyhow::Result<()> {
        while let Some(path) = self.path_in.try_recv()? {
            if path.version > 0 {
                node.set_path(convert::path_from_message(&path))?;
            }
        }
        Ok(())
    }

    fn report(&self, session: &Session) -> NodeReport {
        NodeReport::default()
            .with_control(session)
            .with_output(&self.scan_out)
            .with_output(&self.odometry_out)
            .with_output(&self.status_out)
            .with_input(&self.command_in)
            .with_input(&self.estimate_in)
            .with_input(&self.path_in)
    }
}

/// Runs the sim of `scenario` in lockstep until the run ends (or Stop).
pub fn serve_sim(
    session: &mut Session,
    scenario: &Scenario,
    observer: &mut dyn Observer,
) -> anyhow::Result<NodeReport> {
    let mut ports = Ports::open(session)?;
    let Some(mut node) = ports.join(session, scenario)? else {
        return Ok(ports.report(session));
    };
    let rules = StampRules::new(scenario);
    let started = Instant::now();
    let mut frame = node.sense();
    session.advance(frame.time_s, observer);
    ports.publish(&node, stamp_of(&frame), &frame)?;
    let end = loop {
        let tick = frame.tick;
        let command =
            match session.wait_for(&mut ports.command_in, "command", "controller", |c| {
                rules.exactly(&c.stamp, tick).map(|()| true)
            })? {
                Waited::Got(command) => convert::steering_from_message(&command),
                Waited::Stopped => {
                    return stopped(session, node, ports, started, None, observer);
                }
            };
        // The estimate the command answered was published before it.
        let estimate =
            match session.wait_for(&mut ports.estimate_in, "pose estimate", "estimator", |e| {
                rules.exactly(&e.stamp, tick).map(|()| true)
            })? {
                Waited::Got(estimate) => convert::estimate_from_message(&estimate),
                Waited::Stopped => {
                    return stopped(session, node, ports, started, None, observer);
                }
            };
        ports.take_paths(&mut node)?;
        let steering = node.receive_command(&frame, command);
        let end = node.judge_and_advance(&frame, &steering)?;
        // Hand out the next tick's sensors first; score and record this one while the
        // other nodes work on them.
        let next = match end {
            None => {
                let next = node.sense();
                session.advance(next.time_s, observer);
                ports.publish(&node, stamp_of(&frame), &next)?;
                Ok(next)
            }
            Some(end) => Err(end),
        };
        let score = node.score(&frame, &estimate, &steering);
        observer.sim_tick(&frame, &estimate, &steering, &score)?;
        match next {
            Ok(next) => frame = next,
            Err(end) => break end,
        }
    };
    let loop_wall_time_s = started.elapsed().as_secs_f64();
    finish(session, node, ports, end, loop_wall_time_s, None, observer)
}

/// The stamp of `frame`'s tick.
fn stamp_of(frame: &SensorFrame) -> bus::Stamp {
    bus::Stamp::new(frame.tick, frame.time_s)
}

/// Runs the sim of `scenario` paced to the wall clock at `speed` sim seconds per second:
/// it does not wait for commands, and acts on the latest one in force.
pub fn serve_sim_realtime(
    session: &mut Session,
    scenario: &Scenario,
    speed: f64,
    observer: &mut dyn Observer,
) -> anyhow::Result<NodeReport> {
    let mut ports = Ports::open(session)?;
    let Some(mut node) = ports.join(session, scenario)? else {
        return Ok(ports.report(session));
    };
    let rules = StampRules::new(scenario);
    let mut judged = bus::Stamp::zeroed();
    let control_period_s = 1.0 / scenario.sim.control_rate_hz;
    let wall_start = Instant::now();
    let mut latest_estimate: Option<Estimate> = None;
    let mut published_at: VecDeque<(u64, Instant)> = VecDeque::new();
    let mut latencies_ms: Vec<f64> = Vec::new();
    let mut steering = Steering::standstill(0, scenario.mission.start.to_pose().position());
    let (mut deadline_misses, mut late_ticks) = (0u64, 0u64);
    let mut answered_previous = true;
    let end = loop {
        let frame = node.sense();
        session.stepped();
        session.advance(frame.time_s, observer);
        // Pace: this tick is due at its sim time divided by the speed.
        let due = wall_start + Duration::from_secs_f64(frame.time_s / speed);
        if Instant::now() > due + Duration::from_millis(5) {
            late_ticks += 1;
        }
        if !answered_previous {
            deadline_misses += 1;
        }
        ports.publish(&node, judged, &frame)?;
        judged = stamp_of(&frame);
        published_at.push_back((frame.tick, Instant::now()));
        if published_at.len() > 64 {
            published_at.pop_front();
        }
        answered_previous = false;
        // Until the next tick is due, take whatever commands arrive; act on the latest.
        let next_due =
            wall_start + Duration::from_secs_f64((frame.time_s + control_period_s) / speed);
        loop {
            while let Some(command) = ports.command_in.try_recv()? {
                if let Err(why) = rules.recent(&command.stamp, frame.tick) {
                    ports.command_in.reject_unexpected(&command, why);
                    continue;
                }
                if let Some((_, at)) = published_at
                    .iter()
                    .find(|(tick, _)| *tick == command.stamp.tick)
                {
                    latencies_ms.push(at.elapsed().as_secs_f64() * 1e3);
                }
                answered_previous |= command.stamp.tick == frame.tick;
                steering = node.receive_command(&frame, convert::steering_from_message(&command));
            }
            warn_first_rejection(session.id(), "command", &mut ports.command_in);
            if let Waited::Stopped = session.check()? {
                let realtime =
                    realtime_stats(speed, &mut latencies_ms, deadline_misses, late_ticks);
                return stopped(session, node, ports, wall_start, Some(realtime), observer);
            }
            let left = next_due.saturating_duration_since(Instant::now());
            if left.is_zero() {
                break;
            }
            bus::wait_any(&[&ports.command_in], left.min(WAIT_SLICE))?;
        }
        // Score the tick with whatever the estimator last said (real time: it may lag).
        while let Some(estimate) = ports.estimate_in.try_recv()? {
            match rules.recent(&estimate.stamp, frame.tick) {
                Ok(()) => latest_estimate = Some(convert::estimate_from_message(&estimate)),
                Err(why) => ports.estimate_in.reject_unexpected(&estimate, why),
            }
        }
        warn_first_rejection(session.id(), "pose estimate", &mut ports.estimate_in);
        ports.take_paths(&mut node)?;
        let done = node.score_and_act(&frame, latest_estimate.as_ref(), &steering)?;
        if let (Some(estimate), Some(score)) = (&latest_estimate, &done.score) {
            observer.sim_tick(&frame, estimate, &done.steering, score)?;
        }
        if let Some(end) = done.end {
            break end;
        }
    };
    let loop_wall_time_s = wall_start.elapsed().as_secs_f64();
    let realtime = realtime_stats(speed, &mut latencies_ms, deadline_misses, late_ticks);
    finish(
        session,
        node,
        ports,
        end,
        loop_wall_time_s,
        Some(realtime),
        observer,
    )
}

/// The real-time figures of the latencies measured so far.
fn realtime_stats(
    speed: f64,
    latencies_ms: &mut [f64],
    deadline_misses: u64,
    late_ticks: u64,
) -> RealtimeStats {
    latencies_ms.sort_by(f64::total_cmp);
    let percentile = |p: f64| {
        if latencies_ms.is_empty() {
            f64::NAN
        } else {
            latencies_ms[((latencies_ms.len() - 1) as f64 * p).round() as usize]
        }
    };
    RealtimeStats {
        speed,
        commands: latencies_ms.len() as u64,
        latency_p50_ms: percentile(0.5),
        latency_p99_ms: percentile(0.99),
        deadline_misses,
        late_ticks,
    }
}

/// The launcher said Stop before the run's end (a node failed, or the run was
/// interrupted): scores what ran, up to the last scored tick, and reports it with the end
/// reason `stopped`.
fn stopped(
    session: &mut Session,
    node: SimNode,
    ports: Ports,
    started: Instant,
    realtime: Option<RealtimeStats>,
    observer: &mut dyn Observer,
) -> anyhow::Result<NodeReport> {
    let loop_wall_time_s = started.elapsed().as_secs_f64();
    let end = EndReason::Stopped;
    score_and_report(
        session,
        node,
        ports,
        end,
        loop_wall_time_s,
        realtime,
        observer,
    )
}

/// Says Finished, waits for Stop, scores, and reports.
fn finish(
    session: &mut Session,
    node: SimNode,
    ports: Ports,
    end: EndReason,
    loop_wall_time_s: f64,
    realtime: Option<RealtimeStats>,
    observer: &mut dyn Observer,
) -> anyhow::Result<NodeReport> {
    let report = node.report(end);
    let stamp = bus::Stamp::new(report.ticks, report.sim_time_s);
    session.finish_run(stamp, end.code(), report.trajectory_hash, FINISHED_LINGER)?;
    score_and_report(
        session,
        node,
        ports,
        end,
        loop_wall_time_s,
        realtime,
        observer,
    )
}

/// Scores the run as it ended (`end`), hands the outcome to `observer` and builds the
/// sim's report: the one ending both [`finish`] and [`stopped`] share.
fn score_and_report(
    session: &mut Session,
    node: SimNode,
    ports: Ports,
    end: EndReason,
    loop_wall_time_s: f64,
    realtime: Option<RealtimeStats>,
    observer: &mut dyn Observer,
) -> anyhow::Result<NodeReport> {
    let report = node.report(end);
    let outcome = node.finish(end)?;
    observer.finish(&outcome)?;
    Ok(NodeReport {
        sim: Some(SimVerdict {
            loop_wall_time_s,
            realtime,
            end_reason: end.code(),
            ticks: report.ticks,
            sim_time_s: report.sim_time_s,
            trajectory_hash: report.trajectory_hash,
        }),
        ..ports.report(session)
    }
    .with_outcome(outcome))
}
