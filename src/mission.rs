//! The whole mission in one process: the sim, estimator, planner and controller cores
//! composed in lockstep. No IO, no clock: the caller measures wall time and writes files.
//!
//! Each physics step the sim advances 1/`physics_rate_hz`; at every control tick
//! (`control_rate_hz`) the runner hands the odometry of the period just ended (and a lidar
//! scan when one is due) to the EKF, the estimate to the path follower, and the follower's
//! command back to the sim. The follower sees only the estimate; the truth is used only
//! for scoring (a second follower on the truth measures the real cross-track error).

use estimator::{Ekf, Landmark, LandmarkObservation, MatVariable, Odometry};
use geometry::{Point, Pose, wrap_angle};
use planner::MissionPlan;
use serde::Serialize;
use sim::{DriveCommand, SimWorld};

use crate::scenario::Scenario;

/// How long the robot may stand still (true speed below [`STUCK_SPEED_MPS`]) before the run
/// counts as stuck [s].
const STUCK_AFTER_S: f64 = 5.0;
/// Speed below which the robot counts as standing still [m/s].
const STUCK_SPEED_MPS: f64 = 0.05;

/// Why a run ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum EndReason {
    /// Every waypoint was reached in order.
    Completed,
    /// The follower reached the end of the path without reaching every waypoint.
    PathEnded,
    /// `sim.time_limit_s` passed.
    TimeLimit,
    /// The robot stood still for too long.
    Stuck,
}

/// Estimator figures of a run.
#[derive(Debug, Clone, Serialize)]
pub struct EstimatorSummary {
    /// RMSE of x over control ticks [m].
    pub rmse_x_m: f64,
    /// RMSE of y [m].
    pub rmse_y_m: f64,
    /// RMSE of the wrapped heading error [rad].
    pub rmse_heading_rad: f64,
    /// Largest position error [m].
    pub max_position_error_m: f64,
    /// Mean NEES (3 for a consistent filter).
    pub nees_mean: f64,
    /// Mean NIS of accepted observations (2 for a consistent filter).
    pub nis_mean: f64,
    /// Observations rejected by the gate.
    pub gated: u64,
    /// Observations accepted.
    pub updates: u64,
}

/// Controller figures of a run, measured on the true pose.
#[derive(Debug, Clone, Serialize)]
pub struct ControllerSummary {
    /// RMS of the true cross-track error [m].
    pub cte_rms_m: f64,
    /// Largest |true cross-track error| [m].
    pub cte_max_m: f64,
    /// Integral of the applied lateral acceleration squared, ∫(v ω)² dt.
    pub control_effort: f64,
}

/// What the tyres went through (from the sim's ground truth, every physics step).
/// Index 0 is the front axle, 1 the rear (driven) axle.
#[derive(Debug, Clone, Default, Serialize)]
pub struct SlipSummary {
    /// Largest |slip angle| per axle [rad].
    pub max_abs_slip_angle_rad: [f64; 2],
    /// Largest |slip ratio| per axle (rear: wheel spin or lock) [-].
    pub max_abs_slip_ratio: [f64; 2],
    /// Lowest friction coefficient under each axle [-].
    pub min_mu: [f64; 2],
    /// Sim time with either axle on a surface below the floor's default μ [s].
    pub time_on_low_friction_s: f64,
}

impl SlipSummary {
    fn new() -> Self {
        Self {
            min_mu: [f64::INFINITY; 2],
            ..Self::default()
        }
    }

    fn record(&mut self, truth: &sim::GroundTruth, default_mu: f64, dt_s: f64) {
        let mut low = false;
        for (i, axle) in truth.axles.iter().enumerate() {
            if axle.slip_angle_rad.is_finite() {
                self.max_abs_slip_angle_rad[i] =
                    self.max_abs_slip_angle_rad[i].max(axle.slip_angle_rad.abs());
            }
            if axle.slip_ratio.is_finite() {
                self.max_abs_slip_ratio[i] = self.max_abs_slip_ratio[i].max(axle.slip_ratio.abs());
            }
            self.min_mu[i] = self.min_mu[i].min(axle.mu);
            low |= axle.mu < default_mu;
        }
        if low {
            self.time_on_low_friction_s += dt_s;
        }
    }
}

/// One waypoint passage.
#[derive(Debug, Clone, Serialize)]
pub struct WaypointReached {
    /// 1-based waypoint number.
    pub waypoint: usize,
    /// Sim time of the passage [s].
    pub time_s: f64,
    /// Closest distance of the true pose to the waypoint [m].
    pub position_error_m: f64,
    /// True heading minus the waypoint heading at the closest approach, wrapped [deg].
    pub heading_error_deg: f64,
}

/// Everything a run measured; `bikeloop run` adds the wall time and writes it as `summary.json`.
#[derive(Debug, Clone, Serialize)]
pub struct MissionOutcome {
    /// Why the run ended.
    pub end_reason: EndReason,
    /// Waypoints reached, in order.
    pub waypoints_reached: usize,
    /// Waypoints in the mission.
    pub waypoints_total: usize,
    /// Each passage.
    pub waypoints: Vec<WaypointReached>,
    /// Sim time at the end [s].
    pub sim_time_s: f64,
    /// Physics steps run.
    pub ticks: u64,
    /// FNV-1a 64 over the bits of the true pose (x, y, heading) after every physics step.
    pub trajectory_hash: String,
    /// Estimator figures.
    pub estimator: EstimatorSummary,
    /// Controller figures.
    pub controller: ControllerSummary,
    /// Final position error of dead reckoning from the same odometry [m].
    pub odometry_only_final_error_m: f64,
    /// Largest position error of that dead reckoning over the run [m].
    pub odometry_only_max_error_m: f64,
    /// Tyre slip and friction seen during the run.
    pub slip: SlipSummary,
    /// What the sensors gave and where the robot truly was, at every control tick, in the
    /// seed's dataset layout (`bikeloop run` writes it as `log.mat` and `log.csv`).
    #[serde(skip)]
    pub log: Vec<MatVariable>,
}

/// The sensor log in the seed's dataset layout, one row per control tick. Row k holds the
/// time, the landmark observations and the truth at tick k; `v[k]`, `om[k]` are the odometry
/// of the period from tick k to tick k + 1 (the replay predicts row k + 1 with them), so
/// replaying the log repeats the run's EKF step for step.
#[derive(Default)]
struct RunLog {
    t: Vec<f64>,
    v: Vec<f64>,
    om: Vec<f64>,
    r: Vec<Vec<f64>>,
    b: Vec<Vec<f64>>,
    x_true: Vec<f64>,
    y_true: Vec<f64>,
    th_true: Vec<f64>,
}

impl RunLog {
    /// Starts row k (tick k): time, truth, and no observation yet (range 0 = not seen).
    fn start_row(&mut self, time_s: f64, truth: Pose, n_landmarks: usize) {
        self.t.push(time_s);
        self.v.push(0.0);
        self.om.push(0.0);
        self.r.push(vec![0.0; n_landmarks]);
        self.b.push(vec![0.0; n_landmarks]);
        self.x_true.push(truth.x);
        self.y_true.push(truth.y);
        self.th_true.push(truth.heading);
    }

    /// The odometry of the period that ended at the current row belongs to the row before.
    fn set_previous_odometry(&mut self, odometry: &Odometry) {
        let n = self.v.len();
        if n >= 2 {
            self.v[n - 2] = odometry.v_mps;
            self.om[n - 2] = odometry.omega_radps;
        }
    }

    fn observe(&mut self, landmark_idx: usize, range_m: f64, bearing_rad: f64) {
        if let (Some(r), Some(b)) = (self.r.last_mut(), self.b.last_mut())
            && landmark_idx < r.len()
        {
            r[landmark_idx] = range_m;
            b[landmark_idx] = bearing_rad;
        }
    }

    fn into_variables(
        self,
        scenario: &Scenario,
        landmarks: &[Landmark],
    ) -> anyhow::Result<Vec<MatVariable>> {
        let n_landmarks = landmarks.len();
        let l_rows: Vec<Vec<f64>> = landmarks
            .iter()
            .map(|l| vec![l.position.x, l.position.y])
            .collect();
        Ok(vec![
            MatVariable::column("t", self.t),
            MatVariable::column("v", self.v),
            MatVariable::column("om", self.om),
            MatVariable::from_rows("r", n_landmarks, &self.r)?,
            MatVariable::from_rows("b", n_landmarks, &self.b)?,
            MatVariable::from_rows("l", 2, &l_rows)?,
            MatVariable::column("x_true", self.x_true),
            MatVariable::column("y_true", self.y_true),
            MatVariable::column("th_true", self.th_true),
            MatVariable::scalar("d", scenario.sim.lidar.offset_m),
            // The noise the run's EKF assumed, so a replay uses the same by default.
            MatVariable::scalar("v_var", scenario.estimator.v_var),
            MatVariable::scalar("om_var", scenario.estimator.om_var),
            MatVariable::column("r_var", landmarks.iter().map(|l| l.range_var).collect()),
            MatVariable::column("b_var", landmarks.iter().map(|l| l.bearing_var).collect()),
        ])
    }
}

/// Runs the scenario's mission to its end in lockstep.
pub fn run_in_process(scenario: &Scenario) -> anyhow::Result<MissionOutcome> {
    let plan = MissionPlan::plan(&scenario.mission, &scenario.planner)?;
    let path = plan.path();
    let start = scenario.mission.start.to_pose();
    let waypoints: Vec<Pose> = scenario
        .mission
        .waypoints
        .iter()
        .map(|w| w.to_pose())
        .collect();
    let speed_mps = scenario.mission.speed;

    let mut world = SimWorld::new(&scenario.sim, start, scenario.seed)?;
    let noise = scenario
        .estimator
        .landmark_noise(scenario.sim.landmarks.len())?;
    let landmarks: Vec<Landmark> = scenario
        .sim
        .landmarks
        .iter()
        .zip(noise)
        .enumerate()
        .map(|(j, (l, (range_var, bearing_var)))| Landmark {
            id: j + 1,
            position: Point::new(l.x, l.y),
            range_var,
            bearing_var,
        })
        .collect();
    let mut ekf = Ekf::new(
        start,
        scenario.estimator.initial_covariance_matrix(),
        scenario.estimator.ekf_params(),
    );
    let mut follower = controller::PathFollower::new(path.clone(), &scenario.controller)?;
    // Scoring only: the same follower logic on the truth gives the true cross-track error.
    let mut truth_follower = controller::PathFollower::new(path, &scenario.controller)?;

    let control_dt_s = 1.0 / scenario.sim.control_rate_hz;
    let mut dead_reckoning = start;
    let mut hash = Fnv1a::new();
    let mut scores = Scores::default();
    let mut next_waypoint = 0usize;
    let mut closest: Option<(f64, Pose, f64)> = None; // (distance, pose, time) to the next waypoint
    let mut reached = Vec::new();
    let mut still_since_s: Option<f64> = None;
    let mut log = RunLog::default();
    let mut slip = SlipSummary::new();
    let mut dead_reckoning_max_error_m: f64 = 0.0;

    let end_reason = loop {
        let truth = world.ground_truth();
        if world.is_control_tick() {
            let odometry = world.read_odometry();
            let odometry = Odometry {
                v_mps: odometry.v_mps,
                omega_radps: odometry.omega_radps,
            };
            log.start_row(truth.time_s, truth.pose, landmarks.len());
            if world.tick() > 0 {
                log.set_previous_odometry(&odometry);
                ekf.predict(&odometry, control_dt_s);
                let state = nalgebra::Vector3::new(
                    dead_reckoning.x,
                    dead_reckoning.y,
                    dead_reckoning.heading,
                );
                let next = estimator::motion_model(&state, &odometry, control_dt_s);
                dead_reckoning = Pose::new(next[0], next[1], next[2]);
                dead_reckoning_max_error_m = dead_reckoning_max_error_m
                    .max(dead_reckoning.position().distance_to(truth.pose.position()));
            }
            if world.is_scan_tick() {
                let scan = world.scan_lidar();
                for reading in &scan.observations {
                    let Some(landmark) = landmarks.get(reading.landmark_id.wrapping_sub(1)) else {
                        continue;
                    };
                    log.observe(
                        reading.landmark_id - 1,
                        reading.range_m,
                        reading.bearing_rad,
                    );
                    let observation = LandmarkObservation {
                        landmark_id: reading.landmark_id,
                        range_m: reading.range_m,
                        bearing_rad: reading.bearing_rad,
                    };
                    if let estimator::CorrectionOutcome::Accepted { nis } =
                        ekf.correct(&observation, landmark)
                    {
                        scores.nis_sum += nis;
                        scores.nis_count += 1;
                    }
                }
            }
            let estimate = ekf.pose();
            scores.record_estimate(estimate, &ekf.covariance(), truth.pose);
            let guidance = follower.update(estimate, speed_mps);
            let truth_guidance = truth_follower.update(truth.pose, speed_mps);
            scores.record_tracking(
                truth_guidance.cross_track_m,
                &guidance.command,
                control_dt_s,
            );
            world.set_command(DriveCommand {
                v_mps: guidance.command.v_mps,
                omega_radps: guidance.command.omega_radps,
            });

            // Waypoints: reached within the radius, in order; the passage is the closest approach.
            if let Some(waypoint) = waypoints.get(next_waypoint) {
                let distance = truth.pose.position().distance_to(waypoint.position());
                if distance <= scenario.mission.waypoint_radius {
                    if closest.is_none_or(|(d, _, _)| distance < d) {
                        closest = Some((distance, truth.pose, truth.time_s));
                    }
                } else if let Some((d, pose, time_s)) = closest.take() {
                    reached.push(WaypointReached {
                        waypoint: next_waypoint + 1,
                        time_s,
                        position_error_m: d,
                        heading_error_deg: wrap_angle(pose.heading - waypoint.heading).to_degrees(),
                    });
                    next_waypoint += 1;
                }
            }
            if next_waypoint == waypoints.len() {
                break EndReason::Completed;
            }
            if guidance.finished && closest.is_none() {
                break EndReason::PathEnded;
            }
            let speed = truth.velocity.x_mps.hypot(truth.velocity.y_mps);
            if speed < STUCK_SPEED_MPS && world.time_s() > 1.0 {
                let since = *still_since_s.get_or_insert(world.time_s());
                if world.time_s() - since > STUCK_AFTER_S {
                    break EndReason::Stuck;
                }
            } else {
                still_since_s = None;
            }
        }
        if world.time_s() >= scenario.sim.time_limit_s {
            break EndReason::TimeLimit;
        }
        world.step();
        let stepped = world.ground_truth();
        slip.record(&stepped, scenario.sim.friction.default_mu, world.dt_s());
        let pose = stepped.pose;
        hash.write_f64(pose.x);
        hash.write_f64(pose.y);
        hash.write_f64(pose.heading);
    };

    let truth = world.ground_truth();
    let stats = ekf.stats();
    Ok(MissionOutcome {
        end_reason,
        waypoints_reached: reached.len(),
        waypoints_total: waypoints.len(),
        waypoints: reached,
        sim_time_s: world.time_s(),
        ticks: world.tick(),
        trajectory_hash: format!("{:016x}", hash.finish()),
        estimator: EstimatorSummary {
            rmse_x_m: scores.rms(scores.err_x_sq),
            rmse_y_m: scores.rms(scores.err_y_sq),
            rmse_heading_rad: scores.rms(scores.err_heading_sq),
            max_position_error_m: scores.max_position_error_m,
            nees_mean: scores.nees_sum / scores.nees_count.max(1) as f64,
            nis_mean: scores.nis_sum / scores.nis_count.max(1) as f64,
            gated: stats.gated,
            updates: stats.updates,
        },
        controller: ControllerSummary {
            cte_rms_m: (scores.cte_sq_dt / scores.tracked_s.max(f64::MIN_POSITIVE)).sqrt(),
            cte_max_m: scores.cte_max_m,
            control_effort: scores.effort,
        },
        odometry_only_final_error_m: dead_reckoning.position().distance_to(truth.pose.position()),
        odometry_only_max_error_m: dead_reckoning_max_error_m,
        slip,
        log: log.into_variables(scenario, &landmarks)?,
    })
}

/// Running sums for the summary.
#[derive(Default)]
struct Scores {
    err_x_sq: f64,
    err_y_sq: f64,
    err_heading_sq: f64,
    n_estimates: u64,
    max_position_error_m: f64,
    nees_sum: f64,
    nees_count: u64,
    nis_sum: f64,
    nis_count: u64,
    cte_sq_dt: f64,
    cte_max_m: f64,
    tracked_s: f64,
    effort: f64,
}

impl Scores {
    fn record_estimate(
        &mut self,
        estimate: Pose,
        covariance: &nalgebra::Matrix3<f64>,
        truth: Pose,
    ) {
        let (ex, ey) = (estimate.x - truth.x, estimate.y - truth.y);
        let eh = wrap_angle(estimate.heading - truth.heading);
        self.err_x_sq += ex * ex;
        self.err_y_sq += ey * ey;
        self.err_heading_sq += eh * eh;
        self.n_estimates += 1;
        self.max_position_error_m = self.max_position_error_m.max(ex.hypot(ey));
        if let Some(nees) = estimator::nees(estimate, covariance, truth) {
            self.nees_sum += nees;
            self.nees_count += 1;
        }
    }

    fn record_tracking(&mut self, cross_track_m: f64, command: &controller::Command, dt_s: f64) {
        if cross_track_m.is_finite() {
            self.cte_sq_dt += cross_track_m * cross_track_m * dt_s;
            self.cte_max_m = self.cte_max_m.max(cross_track_m.abs());
            self.tracked_s += dt_s;
        }
        let lateral_accel = command.v_mps * command.omega_radps;
        self.effort += lateral_accel * lateral_accel * dt_s;
    }

    fn rms(&self, sum_sq: f64) -> f64 {
        (sum_sq / self.n_estimates.max(1) as f64).sqrt()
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
