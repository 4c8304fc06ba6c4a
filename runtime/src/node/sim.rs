//! The sim node's logic: owns the [`SimWorld`], the [`Referee`] and the [`Scorer`]; hands
//! out a [`SensorFrame`] at each control tick, takes the controller's [`Steering`] as it
//! arrives, judges and scores the tick, and steps the physics to the next control tick. It
//! owns time: nothing else advances it.
//!
//! It also carries out the schedule's slip faults (timed friction overrides), kidnaps
//! (during the physics step they fall in), sensor faults (on the frame, before anyone sees
//! it) and the bus faults on the command it receives (see `crate::fault`).
//!
//! Both run modes drive it the same way: [`SimNode::sense`], then [`SimNode::step`] with
//! the tick's command and estimate (lockstep), or [`SimNode::receive_command`] for each
//! command that arrives and [`SimNode::score_and_act`] when the tick is due (real time).
//! Stepping fails, ending the run, when the world's state becomes non-finite
//! ([`SimError`], naming the quantity and the tick).

use estimator::{LandmarkObservation, Odometry};
use faults::BusTopic;
use geometry::Pose;
use planner::Path;
use sim::{DriveCommand, SimError, SimWorld};

use super::frame::{Estimate, SensorFrame, Steering, TruthSample};
use super::referee::{EndReason, Referee};
use crate::fault::BusLink;
use crate::scenario::Scenario;
use crate::scoring::{MissionOutcome, Scorer, TickScore};

/// What the sim did with one control tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SimTick {
    /// The command the sim applied (differs from the controller's only under bus faults).
    pub steering: Steering,
    /// What the scorer made of the tick (`None`: no estimate to score yet, real time only).
    pub score: Option<TickScore>,
    /// `Some` when the run ended at this tick (then nothing was stepped).
    pub end: Option<EndReason>,
}

/// What the sim node knows at the end of a run.
#[derive(Debug, Clone, PartialEq)]
pub struct SimReport {
    /// Why the run ended.
    pub end_reason: EndReason,
    /// Physics steps run.
    pub ticks: u64,
    /// Sim time at the end [s].
    pub sim_time_s: f64,
    /// FNV-1a 64 over the bits of the true pose (x, y, heading) after every physics step.
    pub trajectory_hash: u64,
    /// What each sensor fault did, by schedule index.
    pub sensor_effects: Vec<(usize, faults::FaultEffects)>,
}

/// The sim node: world, referee, scorer, trajectory fingerprint.
pub struct SimNode {
    world: SimWorld,
    referee: Referee,
    scorer: Scorer,
    time_limit_s: f64,
    hash: Fnv1a,
    schedule: faults::FaultSchedule,
    sensor_faults: faults::SensorFaults,
    command_link: BusLink<Steering>,
    applied: Option<Steering>,
    final_truth: Pose,
}

impl SimNode {
    /// Builds the world of `scenario` with the robot at the mission start, scoring against
    /// `mission_path`, the planner's version 0 (in a multi-process run, as it came over the
    /// bus: the planner may be an outside one).
    pub fn new(scenario: &Scenario, mission_path: Path) -> anyhow::Result<Self> {
        let start = scenario.mission.start.to_pose();
        let mut world = SimWorld::new(&scenario.sim, start, scenario.seed)?;
        for o in crate::fault::friction_overrides(&scenario.faults) {
            world.add_friction_override(o)?;
        }
        Ok(Self {
            world,
            referee: Referee::new(
                scenario.mission.waypoint_poses(),
                scenario.mission.waypoint_radius,
            ),
            scorer: Scorer::new(scenario, mission_path)?,
            time_limit_s: scenario.sim.time_limit_s,
            hash: Fnv1a::new(),
            schedule: scenario.faults.clone(),
            sensor_faults: crate::fault::sensor_faults(scenario),
            command_link: crate::fault::bus_link(scenario, BusTopic::Command),
            applied: None,
            final_truth: start,
        })
    }

    /// The sensors at the current control tick: odometry of the period just ended, a lidar
    /// scan when one is due, and the truth.
    pub fn sense(&mut self) -> SensorFrame {
        let truth = self.world.ground_truth();
        let wheel = self.world.read_odometry();
        let (scan, beams_m) = if self.world.is_scan_tick() {
            let scan = self.world.scan_lidar();
            let observations = scan
                .observations
                .iter()
                .map(|r| LandmarkObservation {
                    landmark_id: r.landmark_id,
                    range_m: r.range_m,
                    bearing_rad: r.bearing_rad,
                })
                .collect();
            (Some(observations), scan.beams_m)
        } else {
            (None, Vec::new())
        };
        // The sensors as the faults leave them; called at every control tick.
        let odometry = self.sensor_faults.apply_odometry(
            truth.tick,
            truth.time_s,
            Odometry {
                v_mps: wheel.v_mps,
                omega_radps: wheel.omega_radps,
            },
        );
        // A faulty lidar still reports no range below its minimum (a negative bias).
        let scan = self
            .sensor_faults
            .apply_scan(truth.tick, truth.time_s, scan)
            .map(|mut observations| {
                for o in &mut observations {
                    o.range_m = o.range_m.max(sim::MIN_RANGE_M);
                }
                observations
            });
        SensorFrame {
            tick: truth.tick,
            time_s: truth.time_s,
            odometry,
            scan,
            beams_m,
            truth: TruthSample {
                pose: truth.pose,
                velocity_mps: [truth.velocity.x_mps, truth.velocity.y_mps],
                yaw_rate_radps: truth.yaw_rate_radps,
                slip_ratio: [truth.axles[0].slip_ratio, truth.axles[1].slip_ratio],
                slip_angle_rad: [truth.axles[0].slip_angle_rad, truth.axles[1].slip_angle_rad],
                mu: [truth.axles[0].mu, truth.axles[1].mu],
            },
        }
    }

    /// One lockstep control tick: the controller's `command` for `frame` arrives (through
    /// the bus faults on the command topic), the tick is scored against `estimate`, judged,
    /// and the physics stepped to the next control tick.
    pub fn step(
        &mut self,
        frame: &SensorFrame,
        command: Steering,
        estimate: &Estimate,
    ) -> Result<SimTick, SimError> {
        let steering = self.receive_command(frame, command);
        self.score_and_act(frame, Some(estimate), &steering)
    }

    /// A command for `frame`'s tick arrives: what the sim acts on, this command unless a
    /// bus fault lost or delayed it (then the last one in force, or standing still).
    pub fn receive_command(&mut self, frame: &SensorFrame, command: Steering) -> Steering {
        let steering = match self.command_link.pass(frame.tick, frame.time_s, command) {
            Some(delivered) => delivered,
            None => Steering::held(self.applied.as_ref(), frame.tick),
        };
        self.applied = Some(steering);
        steering
    }

    /// Scores the tick (when there is an estimate), judges it, applies `steering` and steps
    /// the physics to the next control tick. Nothing is stepped when the run ends here.
    pub fn score_and_act(
        &mut self,
        frame: &SensorFrame,
        estimate: Option<&Estimate>,
        steering: &Steering,
    ) -> Result<SimTick, SimError> {
        let score = estimate.map(|estimate| self.score(frame, estimate, steering));
        let end = self.judge_and_advance(frame, steering)?;
        Ok(SimTick {
            steering: *steering,
            score,
            end,
        })
    }

    /// Judges the tick on the truth and, unless the run ends here (`Some`), applies
    /// `steering` and steps the physics to the next control tick.
    pub fn judge_and_advance(
        &mut self,
        frame: &SensorFrame,
        steering: &Steering,
    ) -> Result<Option<EndReason>, SimError> {
        let speed = frame.truth.velocity_mps[0].hypot(frame.truth.velocity_mps[1]);
        match self
            .referee
            .judge(frame.time_s, frame.truth.pose, speed, steering.finished)
        {
            Some(end) => Ok(Some(end)),
            None => self.advance(steering),
        }
    }

    /// Scores the tick: what the run's figures make of `frame`, the `estimate` of its tick
    /// and the `steering` applied. Independent of the world's state, so the node process
    /// may score a tick after it has stepped to the next (off the lockstep's critical path).
    pub fn score(
        &mut self,
        frame: &SensorFrame,
        estimate: &Estimate,
        steering: &Steering,
    ) -> TickScore {
        self.final_truth = frame.truth.pose;
        self.scorer.record(frame, estimate, steering)
    }

    /// Waypoints the referee has counted as passed so far, and the mission's total.
    pub fn waypoints_passed(&self) -> (usize, usize) {
        (self.referee.passed(), self.referee.total())
    }

    /// Scores the true cross-track error against `path` from now on (after a re-plan).
    pub fn set_path(&mut self, path: Path) -> anyhow::Result<()> {
        self.scorer.set_path(path)
    }

    /// The run's figures, once it ended for `end_reason`.
    pub fn finish(self, end_reason: EndReason) -> anyhow::Result<MissionOutcome> {
        let report = self.report(end_reason);
        let mut outcome = self
            .scorer
            .finish(&report, &self.referee, self.final_truth)?;
        crate::fault::add_effects(&mut outcome.faults, &self.command_link.effects());
        Ok(outcome)
    }

    /// The report at the end of the run.
    pub fn report(&self, end_reason: EndReason) -> SimReport {
        SimReport {
            end_reason,
            ticks: self.world.tick(),
            sim_time_s: self.world.time_s(),
            trajectory_hash: self.hash.finish(),
            sensor_effects: self.sensor_faults.effects(),
        }
    }

    /// Applies the command and steps the physics to the next control tick; `Some` when the
    /// time limit ends the run first.
    fn advance(&mut self, steering: &Steering) -> Result<Option<EndReason>, SimError> {
        self.world.set_command(DriveCommand {
            v_mps: steering.v_mps,
            omega_radps: steering.omega_radps,
        });
        loop {
            if self.world.time_s() >= self.time_limit_s {
                return Ok(Some(EndReason::TimeLimit));
            }
            let before_s = self.world.time_s();
            self.world.step()?;
            self.kidnap_if_due(before_s, self.world.time_s());
            let pose = self.world.pose();
            self.hash.write_f64(pose.x);
            self.hash.write_f64(pose.y);
            self.hash.write_f64(pose.heading);
            if self.world.is_control_tick() {
                return Ok(None);
            }
        }
    }

    /// Moves the robot for every kidnap that starts in `[t0_s, t1_s)`.
    fn kidnap_if_due(&mut self, t0_s: f64, t1_s: f64) {
        let offsets: Vec<(f64, f64, f64)> = self
            .schedule
            .starting_in(t0_s, t1_s)
            .filter_map(|(_, fault)| match fault.kind {
                faults::FaultKind::Kidnap {
                    dx_m,
                    dy_m,
                    dheading_deg,
                } => Some((dx_m, dy_m, dheading_deg.to_radians())),
                _ => None,
            })
            .collect();
        for (dx, dy, dheading) in offsets {
            let pose = self.world.pose();
            // Validated offsets on a finite pose: the world refuses only non-finite poses.
            let _ = self.world.kidnap(geometry::Pose::new(
                pose.x + dx,
                pose.y + dy,
                pose.heading + dheading,
            ));
        }
    }
}

/// FNV-1a, 64 bit: a tiny, stable hash for the trajectory fingerprint.
struct Fnv1a(u64);

impl Fnv1a {
    fn new() -> Self {
        Self(0xcbf2_9ce4_8422_2325)
    }

    fn write_f64(&mut self, value: f64) {
        for byte in value.to_bits().to_le_bytes() {
            self.0 ^= u64::from(byte);
            self.0 = self.0.wrapping_mul(0x0000_0100_0000_01b3);
        }
    }

    fn finish(&self) -> u64 {
        self.0
    }
}
