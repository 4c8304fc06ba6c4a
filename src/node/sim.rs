//! The sim node's logic: owns the [`SimWorld`] and the [`Referee`], hands out a
//! [`SensorFrame`] at each control tick, applies the controller's [`Steering`] and steps the
//! physics to the next control tick. It owns time: nothing else advances it.
//!
//! It also carries out the schedule's slip faults (timed friction overrides), kidnaps
//! (during the physics step they fall in) and sensor faults (on the frame, before anyone
//! sees it); see `crate::fault`.

use estimator::{LandmarkObservation, Odometry};
use sim::{DriveCommand, SimWorld};

use super::frame::{SensorFrame, Steering, TruthSample};
use super::referee::{EndReason, Referee};
use crate::scenario::Scenario;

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

/// The sim node: world, referee, trajectory fingerprint.
pub struct SimNode {
    world: SimWorld,
    referee: Referee,
    time_limit_s: f64,
    hash: Fnv1a,
    schedule: faults::FaultSchedule,
    sensor_faults: faults::SensorFaults,
}

impl SimNode {
    /// Builds the world of `scenario` with the robot at the mission start.
    pub fn new(scenario: &Scenario) -> anyhow::Result<Self> {
        let mut world = SimWorld::new(
            &scenario.sim,
            scenario.mission.start.to_pose(),
            scenario.seed,
        )?;
        for o in crate::fault::friction_overrides(&scenario.faults) {
            world.add_friction_override(o)?;
        }
        let waypoints = scenario
            .mission
            .waypoints
            .iter()
            .map(|w| w.to_pose())
            .collect();
        Ok(Self {
            world,
            referee: Referee::new(waypoints, scenario.mission.waypoint_radius),
            time_limit_s: scenario.sim.time_limit_s,
            hash: Fnv1a::new(),
            schedule: scenario.faults.clone(),
            sensor_faults: crate::fault::sensor_faults(scenario),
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

    /// Judges the current control tick, applies the command and steps the physics to the
    /// next control tick. `Some` when the run ends (then nothing is stepped).
    pub fn act(&mut self, frame: &SensorFrame, steering: &Steering) -> Option<EndReason> {
        let speed = frame.truth.velocity_mps[0].hypot(frame.truth.velocity_mps[1]);
        if let Some(end) =
            self.referee
                .judge(frame.time_s, frame.truth.pose, speed, steering.finished)
        {
            return Some(end);
        }
        self.world.set_command(DriveCommand {
            v_mps: steering.v_mps,
            omega_radps: steering.omega_radps,
        });
        loop {
            if self.world.time_s() >= self.time_limit_s {
                return Some(EndReason::TimeLimit);
            }
            let before_s = self.world.time_s();
            self.world.step();
            self.kidnap_if_due(before_s, self.world.time_s());
            let pose = self.world.ground_truth().pose;
            self.hash.write_f64(pose.x);
            self.hash.write_f64(pose.y);
            self.hash.write_f64(pose.heading);
            if self.world.is_control_tick() {
                return None;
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
            let pose = self.world.ground_truth().pose;
            // Validated offsets on a finite pose: the world refuses only non-finite poses.
            let _ = self.world.kidnap(geometry::Pose::new(
                pose.x + dx,
                pose.y + dy,
                pose.heading + dheading,
            ));
        }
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

    /// The referee's passages.
    pub fn referee(&self) -> &Referee {
        &self.referee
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
