//! Scoring a run from the streams the nodes exchange: truth, sensors, estimates and
//! commands at each control tick. The in-process runner and the multi-process launcher feed
//! the same [`Scorer`] with the same values, so their summaries agree.
//!
//! It also keeps the sensor log in the seed's dataset layout (`log.mat`, `log.csv`): the
//! odometry and the scans as the estimator received them, so that `bikeloop replay` of the
//! log repeats the run's estimator. The bus faults on the estimator's inputs are stateless
//! draws keyed on the tick (`crate::fault::BusLink`), so the scorer passes the sensors
//! through links of its own and gets what the estimator got, in either run mode.

use estimator::{Landmark, MatVariable, Odometry};
use geometry::{Pose, wrap_angle};
use planner::Path;
use serde::{Deserialize, Serialize};

use crate::node::{
    EndReason, Estimate, Referee, SensorFrame, SimReport, Steering, WaypointReached,
};
use crate::scenario::Scenario;

/// Estimator figures of a run.
#[derive(Debug, Clone, Serialize, Deserialize)]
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
    /// Mean NIS of accepted observations; a consistent filter has `nis_consistent_mean`.
    pub nis_mean: f64,
    /// The mean NIS of the accepted observations of a consistent filter under the
    /// scenario's gate: χ²(2) truncated at the gate's rejection threshold (2 without one,
    /// 1.907 under a hard 0.99 gate; `estimator::chi_square::truncated_moments`).
    #[serde(default = "untruncated_nis_mean")]
    pub nis_consistent_mean: f64,
    /// Observations rejected by the gate.
    pub gated: u64,
    /// Observations accepted.
    pub updates: u64,
    /// Observations refused as invalid.
    pub rejected_invalid: u64,
    /// Of the accepted observations, those a soft gate fused with an inflated innovation
    /// covariance (0 under a hard gate).
    #[serde(default)]
    pub inflated: u64,
}

/// The consistent mean NIS without a gate: of summaries written before the figure existed.
fn untruncated_nis_mean() -> f64 {
    2.0
}

/// Controller figures of a run, measured on the true pose.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct ControllerSummary {
    /// RMS of the true cross-track error [m].
    pub cte_rms_m: f64,
    /// Largest |true cross-track error| [m].
    pub cte_max_m: f64,
    /// Integral of the commanded lateral acceleration squared, ∫(v ω)² dt, over the
    /// commands the sim acted on (after bus faults, held commands included): the effort
    /// of the control law as Sujit et al. (2014) compare it, not the robot's physical
    /// response, which the tyres filter.
    pub control_effort: f64,
}

/// What the tyres went through (the truth at control ticks). Index 0 is the front axle,
/// 1 the rear (driven) axle.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
pub struct SlipSummary {
    /// Largest |slip angle| per axle [rad].
    pub max_abs_slip_angle_rad: [f64; 2],
    /// Largest |slip ratio| of the driven rear wheel (spin or lock) [-]. The front wheel
    /// rolls free: it has no drive torque, so no longitudinal slip to report.
    pub max_abs_slip_ratio_rear: f64,
    /// Lowest friction coefficient under each axle [-].
    pub min_mu: [f64; 2],
    /// Sim time with either axle on a surface below the floor's default μ [s].
    pub time_on_low_friction_s: f64,
}

/// Everything a run measured; `bikeloop run` adds mode, wall time and nodes, and writes it
/// as `summary.json`.
#[derive(Debug, Clone, Serialize, Deserialize)]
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
    /// FNV-1a 64 over the bits of the true pose after every physics step, hex.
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
    /// Re-plans the controller asked for (the robot was far off the path).
    pub replans: u64,
    /// Times the estimator re-initialised itself from the lidar after a divergence.
    pub reinitialisations: u64,
    /// What each injected fault did (empty without faults).
    pub faults: Vec<crate::fault::FaultOutcome>,
    /// The sensor log in the seed's dataset layout (written as `log.mat` and `log.csv`).
    #[serde(skip)]
    pub log: Vec<MatVariable>,
    /// NEES at each control tick (NaN where it is undefined), for Monte-Carlo consistency tests.
    #[serde(skip)]
    pub nees_series: Vec<f64>,
}

/// What [`Scorer::record`] scored at one control tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TickScore {
    /// Estimate minus truth: x [m], y [m], heading [rad] (wrapped).
    pub error: [f64; 3],
    /// Cross-track error of the true pose [m] (NaN when the follower has none).
    pub truth_cross_track_m: f64,
    /// Dead reckoning from the same odometry, with the EKF's motion model.
    pub dead_reckoning: Pose,
}

/// Accumulates the figures of a run, one control tick at a time. The waypoint passages
/// and the end come from the sim node's [`Referee`], handed over at [`Scorer::finish`].
pub struct Scorer {
    /// The same follower logic on the truth gives the true cross-track error.
    truth_follower: controller::PathFollower,
    controller: controller::ControllerConfig,
    speed_mps: f64,
    landmarks: Vec<Landmark>,
    log_noise: LogNoise,
    nis_consistent_mean: f64,
    default_mu: f64,
    sums: Sums,
    slip: SlipSummary,
    dead_reckoning: Option<Pose>,
    dead_reckoning_max_error_m: f64,
    last_time_s: Option<f64>,
    last_estimate: Option<Estimate>,
    log: RunLog,
    /// The estimator's receiving ends under the bus faults (`None` without any on them).
    estimator_inputs: Option<EstimatorInputs>,
    replans: u64,
    fault_watch: crate::fault::FaultWatch,
}

/// Links like the estimator's, so that the log holds what it received.
struct EstimatorInputs {
    odometry: crate::fault::BusLink<Odometry>,
    scan: crate::fault::BusLink<Vec<estimator::LandmarkObservation>>,
}

/// The most log rows a [`Scorer`] reserves before the run (22 minutes at 50 Hz); a longer
/// run's log grows as it goes.
const RESERVED_ROWS: usize = 1 << 16;
/// The most values a [`Scorer`] reserves before the run in each per-landmark log column (the
/// seed's six landmarks for [`RESERVED_ROWS`] rows; the landmark count has no limit).
const RESERVED_CELLS: usize = 6 << 16;

impl Scorer {
    /// A scorer for `scenario` following `path`, with the estimator's landmark map.
    pub fn new(scenario: &Scenario, path: Path) -> anyhow::Result<Self> {
        // One row a control tick, tick 0 and the last included, reserved up to
        // `RESERVED_ROWS`: the time limit only caps a mission, it may be far beyond its end.
        let rows = ((scenario.sim.time_limit_s * scenario.sim.control_rate_hz).ceil() as usize)
            .saturating_add(2)
            .min(RESERVED_ROWS);
        Ok(Self {
            truth_follower: controller::PathFollower::new(path, &scenario.controller)?,
            controller: scenario.controller.clone(),
            speed_mps: scenario.mission.speed,
            landmarks: scenario.landmarks()?,
            log_noise: LogNoise {
                lidar_offset_m: scenario.sim.lidar.offset_m,
                v_var: scenario.estimator.v_var,
                om_var: scenario.estimator.om_var,
                initial_estimate: crate::node::initial_estimate(scenario),
            },
            nis_consistent_mean: estimator::chi_square::truncated_moments(
                2.0,
                scenario.estimator.gate.rejection_threshold(),
            )
            .map_or(untruncated_nis_mean(), |moments| moments.mean),
            default_mu: scenario.sim.friction.default_mu,
            sums: Sums {
                nees_series: Vec::with_capacity(rows),
                ..Sums::default()
            },
            slip: SlipSummary {
                min_mu: [f64::INFINITY; 2],
                ..SlipSummary::default()
            },
            dead_reckoning: None,
            dead_reckoning_max_error_m: 0.0,
            last_time_s: None,
            last_estimate: None,
            log: RunLog::with_capacity(rows, scenario.sim.landmarks.len()),
            estimator_inputs: has_estimator_bus_faults(scenario).then(|| EstimatorInputs {
                odometry: crate::fault::bus_link(scenario, faults::BusTopic::Odometry),
                scan: crate::fault::bus_link(scenario, faults::BusTopic::Lidar),
            }),
            replans: 0,
            fault_watch: crate::fault::FaultWatch::new(&scenario.faults),
        })
    }

    /// Scores the true cross-track error against `path` from now on (after a re-plan).
    pub fn set_path(&mut self, path: Path) -> anyhow::Result<()> {
        self.truth_follower = controller::PathFollower::new(path, &self.controller)?;
        self.replans += 1;
        Ok(())
    }

    /// Records one control tick; returns what it scored at this tick (for recording).
    pub fn record(
        &mut self,
        frame: &SensorFrame,
        estimate: &Estimate,
        steering: &Steering,
    ) -> TickScore {
        let truth = frame.truth.pose;
        let dt_s = self.last_time_s.map_or(0.0, |last| frame.time_s - last);
        self.last_time_s = Some(frame.time_s);

        // The log: row k gets time, truth and observations; the odometry of the period that
        // ended now belongs to row k - 1 (a replay predicts row k with it). Both as the
        // estimator received them.
        let received = self.estimator_inputs.as_mut().map(|inputs| {
            let scan = frame
                .scan
                .clone()
                .and_then(|scan| inputs.scan.pass(frame.tick, frame.time_s, scan));
            let odometry = inputs
                .odometry
                .pass(frame.tick, frame.time_s, frame.odometry);
            (odometry, scan)
        });
        let (odometry, scan) = match &received {
            Some((odometry, scan)) => (odometry.as_ref(), scan.as_deref()),
            None => (Some(&frame.odometry), frame.scan.as_deref()),
        };
        self.log.start_row(frame.time_s, truth);
        if dt_s > 0.0 {
            self.log.set_previous_odometry(odometry);
        }
        self.log.scan(scan.unwrap_or(&[]));

        // Dead reckoning from the same odometry, with the EKF's motion model.
        let dead_reckoning = match self.dead_reckoning {
            None => truth_start(frame),
            Some(pose) => {
                let state = nalgebra::Vector3::new(pose.x, pose.y, pose.heading);
                let next = estimator::motion_model(&state, &frame.odometry, dt_s);
                Pose::new(next[0], next[1], next[2])
            }
        };
        self.dead_reckoning = Some(dead_reckoning);
        self.dead_reckoning_max_error_m = self
            .dead_reckoning_max_error_m
            .max(dead_reckoning.position().distance_to(truth.position()));

        let error = self.sums.record_estimate(estimate, truth);
        self.fault_watch
            .record(estimate, error[0].hypot(error[1]), steering, |_| {});
        let truth_guidance = self.truth_follower.update(truth, self.speed_mps);
        self.sums
            .record_tracking(truth_guidance.cross_track_m, steering, dt_s);
        self.record_slip(frame, dt_s);
        self.last_estimate = Some(*estimate);
        TickScore {
            error,
            truth_cross_track_m: truth_guidance.cross_track_m,
            dead_reckoning,
        }
    }

    fn record_slip(&mut self, frame: &SensorFrame, dt_s: f64) {
        let truth = &frame.truth;
        let mut on_low_friction = false;
        for axle in 0..2 {
            if truth.slip_angle_rad[axle].is_finite() {
                self.slip.max_abs_slip_angle_rad[axle] =
                    self.slip.max_abs_slip_angle_rad[axle].max(truth.slip_angle_rad[axle].abs());
            }
            self.slip.min_mu[axle] = self.slip.min_mu[axle].min(truth.mu[axle]);
            if axle == sim::REAR_AXLE && truth.slip_ratio[axle].is_finite() {
                self.slip.max_abs_slip_ratio_rear = self
                    .slip
                    .max_abs_slip_ratio_rear
                    .max(truth.slip_ratio[axle].abs());
            }
            on_low_friction |= truth.mu[axle] < self.default_mu;
        }
        if on_low_friction {
            self.slip.time_on_low_friction_s += dt_s;
        }
    }

    /// The run's figures, given the sim's report, its referee and the final truth.
    pub fn finish(
        self,
        report: &SimReport,
        referee: &Referee,
        final_truth: Pose,
    ) -> anyhow::Result<MissionOutcome> {
        let last = self.last_estimate;
        let sums = &self.sums;
        let reached = referee.reached().to_vec();
        Ok(MissionOutcome {
            end_reason: report.end_reason,
            waypoints_reached: reached.len(),
            waypoints_total: referee.total(),
            waypoints: reached,
            sim_time_s: report.sim_time_s,
            ticks: report.ticks,
            trajectory_hash: format!("{:016x}", report.trajectory_hash),
            estimator: EstimatorSummary {
                rmse_x_m: sums.rms(sums.err_x_sq),
                rmse_y_m: sums.rms(sums.err_y_sq),
                rmse_heading_rad: sums.rms(sums.err_heading_sq),
                max_position_error_m: sums.max_position_error_m,
                nees_mean: sums.nees_sum / sums.nees_count.max(1) as f64,
                nis_mean: last.map_or(0.0, |e| e.nis_sum / e.nis_count.max(1) as f64),
                nis_consistent_mean: self.nis_consistent_mean,
                gated: last.map_or(0, |e| e.gated),
                updates: last.map_or(0, |e| e.updates),
                rejected_invalid: last.map_or(0, |e| e.rejected_invalid),
                inflated: last.map_or(0, |e| e.inflated),
            },
            controller: ControllerSummary {
                cte_rms_m: (sums.cte_sq_dt / sums.tracked_s.max(f64::MIN_POSITIVE)).sqrt(),
                cte_max_m: sums.cte_max_m,
                control_effort: sums.effort,
            },
            odometry_only_final_error_m: self
                .dead_reckoning
                .map_or(0.0, |p| p.position().distance_to(final_truth.position())),
            odometry_only_max_error_m: self.dead_reckoning_max_error_m,
            slip: self.slip,
            replans: self.replans,
            reinitialisations: last.map_or(0, |e| e.reinitialisations),
            faults: {
                let mut faults = self.fault_watch.outcomes();
                crate::fault::add_effects(&mut faults, &report.sensor_effects);
                faults
            },
            nees_series: sums.nees_series.clone(),
            log: self.log.into_variables(&self.log_noise, &self.landmarks)?,
        })
    }
}

/// The sensor log in the seed's dataset layout, one row per control tick. Row k holds the
/// time, the landmark observations and the truth at tick k; `v[k]`, `om[k]` are the odometry
/// of the period from tick k to tick k + 1 (the replay predicts row k + 1 with them), so
/// replaying the log repeats the run's EKF step for step.
#[derive(Default)]
struct RunLog {
    n_landmarks: usize,
    t: Vec<f64>,
    v: Vec<f64>,
    om: Vec<f64>,
    /// Row-major, `n_landmarks` a row.
    r: Vec<f64>,
    b: Vec<f64>,
    x_true: Vec<f64>,
    y_true: Vec<f64>,
    th_true: Vec<f64>,
    /// 1 where the estimator lost the row's odometry and held the previous one.
    odometry_held: Vec<f64>,
    /// `[row, landmark, range, bearing]` (1-based) of every observation of the scans that do
    /// not fit one column per landmark (a landmark twice, or out of order: a `ghost`).
    irregular: Vec<Vec<f64>>,
    /// The odometry the estimator holds when one is lost.
    last_odometry: Odometry,
}

impl RunLog {
    /// A log of `n_landmarks` landmarks with room for `rows` rows (at most
    /// [`RESERVED_CELLS`] values in the per-landmark columns); a longer run's log grows.
    fn with_capacity(rows: usize, n_landmarks: usize) -> Self {
        let column = || Vec::with_capacity(rows);
        let cells = rows.saturating_mul(n_landmarks).min(RESERVED_CELLS);
        Self {
            n_landmarks,
            t: column(),
            v: column(),
            om: column(),
            r: Vec::with_capacity(cells),
            b: Vec::with_capacity(cells),
            x_true: column(),
            y_true: column(),
            th_true: column(),
            odometry_held: column(),
            irregular: Vec::new(),
            last_odometry: Odometry::default(),
        }
    }

    /// Starts row k (tick k): time, truth, and no observation yet (range 0 = not seen).
    fn start_row(&mut self, time_s: f64, truth: Pose) {
        self.t.push(time_s);
        self.v.push(0.0);
        self.om.push(0.0);
        self.odometry_held.push(0.0);
        self.r.resize(self.r.len() + self.n_landmarks, 0.0);
        self.b.resize(self.b.len() + self.n_landmarks, 0.0);
        self.x_true.push(truth.x);
        self.y_true.push(truth.y);
        self.th_true.push(truth.heading);
    }

    /// The odometry of the period that ended at the current row belongs to the row before;
    /// `None`: the estimator lost it and held the last one it had (logged with a 1 in
    /// `odometry_held`).
    fn set_previous_odometry(&mut self, odometry: Option<&Odometry>) {
        let n = self.v.len();
        if let Some(odometry) = odometry {
            self.last_odometry = *odometry;
        }
        if n >= 2 {
            self.v[n - 2] = self.last_odometry.v_mps;
            self.om[n - 2] = self.last_odometry.omega_radps;
            self.odometry_held[n - 2] = if odometry.is_some() { 0.0 } else { 1.0 };
        }
    }

    /// The current row's scan: one column per landmark, and the whole scan in order in the
    /// `scan` variable when it does not fit them (ids not strictly increasing).
    fn scan(&mut self, scan: &[estimator::LandmarkObservation]) {
        if self.t.is_empty() {
            return;
        }
        let in_order = scan
            .windows(2)
            .all(|pair| pair[0].landmark_id < pair[1].landmark_id);
        for observation in scan {
            let landmark_idx = observation.landmark_id.wrapping_sub(1);
            if landmark_idx < self.n_landmarks {
                let at = self.r.len() - self.n_landmarks + landmark_idx;
                self.r[at] = observation.range_m;
                self.b[at] = observation.bearing_rad;
            }
            if !in_order {
                self.irregular.push(vec![
                    self.t.len() as f64,
                    observation.landmark_id as f64,
                    observation.range_m,
                    observation.bearing_rad,
                ]);
            }
        }
    }

    fn into_variables(
        self,
        noise: &LogNoise,
        landmarks: &[Landmark],
    ) -> anyhow::Result<Vec<MatVariable>> {
        let (rows, n_landmarks) = (self.t.len(), self.n_landmarks);
        let l_rows: Vec<Vec<f64>> = landmarks
            .iter()
            .map(|l| vec![l.position.x, l.position.y])
            .collect();
        let held = self
            .odometry_held
            .contains(&1.0)
            .then(|| MatVariable::column("odometry_held", self.odometry_held));
        let irregular = match self.irregular.is_empty() {
            true => None,
            false => Some(MatVariable::from_rows("scan", 4, &self.irregular)?),
        };
        Ok(vec![
            MatVariable::column("t", self.t),
            MatVariable::column("v", self.v),
            MatVariable::column("om", self.om),
            MatVariable::from_row_major("r", rows, n_landmarks, self.r)?,
            MatVariable::from_row_major("b", rows, n_landmarks, self.b)?,
            MatVariable::from_rows("l", 2, &l_rows)?,
            MatVariable::column("x_true", self.x_true),
            MatVariable::column("y_true", self.y_true),
            MatVariable::column("th_true", self.th_true),
            MatVariable::scalar("d", noise.lidar_offset_m),
            MatVariable::scalar("x_init", noise.initial_estimate.x),
            MatVariable::scalar("y_init", noise.initial_estimate.y),
            MatVariable::scalar("th_init", noise.initial_estimate.heading),
            // The noise the run's EKF assumed, so a replay uses the same by default.
            MatVariable::scalar("v_var", noise.v_var),
            MatVariable::scalar("om_var", noise.om_var),
            MatVariable::column("r_var", landmarks.iter().map(|l| l.range_var).collect()),
            MatVariable::column("b_var", landmarks.iter().map(|l| l.bearing_var).collect()),
        ]
        .into_iter()
        .chain(held)
        .chain(irregular)
        .collect())
    }
}

/// What the log records of the run's set-up besides the landmarks.
struct LogNoise {
    lidar_offset_m: f64,
    v_var: f64,
    om_var: f64,
    /// Where the estimator started (the drawn initial error included), so that a replay
    /// of the log starts there too.
    initial_estimate: Pose,
}

/// Whether a bus fault acts on an estimator input (odometry or lidar).
fn has_estimator_bus_faults(scenario: &Scenario) -> bool {
    use faults::{BusTopic, FaultKind};
    scenario.faults.faults.iter().any(|fault| {
        matches!(
            fault.kind,
            FaultKind::Drop { topic, .. } | FaultKind::Delay { topic, .. }
                if matches!(topic, BusTopic::Odometry | BusTopic::Lidar)
        )
    })
}

fn truth_start(frame: &SensorFrame) -> Pose {
    frame.truth.pose
}

/// Running sums for the summary.
#[derive(Default)]
struct Sums {
    err_x_sq: f64,
    err_y_sq: f64,
    err_heading_sq: f64,
    n_estimates: u64,
    max_position_error_m: f64,
    nees_sum: f64,
    nees_count: u64,
    cte_sq_dt: f64,
    cte_max_m: f64,
    tracked_s: f64,
    effort: f64,
    nees_series: Vec<f64>,
}

impl Sums {
    fn record_estimate(&mut self, estimate: &Estimate, truth: Pose) -> [f64; 3] {
        let pose = estimate.pose;
        let (ex, ey) = (pose.x - truth.x, pose.y - truth.y);
        let eh = wrap_angle(pose.heading - truth.heading);
        self.err_x_sq += ex * ex;
        self.err_y_sq += ey * ey;
        self.err_heading_sq += eh * eh;
        self.n_estimates += 1;
        self.max_position_error_m = self.max_position_error_m.max(ex.hypot(ey));
        let covariance = nalgebra::Matrix3::from_row_slice(&estimate.covariance);
        if let Some(nees) = estimator::nees(pose, &covariance, truth) {
            self.nees_sum += nees;
            self.nees_count += 1;
            self.nees_series.push(nees);
        } else {
            self.nees_series.push(f64::NAN);
        }
        [ex, ey, eh]
    }

    fn record_tracking(&mut self, cross_track_m: f64, steering: &Steering, dt_s: f64) {
        if cross_track_m.is_finite() {
            self.cte_sq_dt += cross_track_m * cross_track_m * dt_s;
            self.cte_max_m = self.cte_max_m.max(cross_track_m.abs());
            self.tracked_s += dt_s;
        }
        let lateral_accel = steering.v_mps * steering.omega_radps;
        self.effort += lateral_accel * lateral_accel * dt_s;
    }

    fn rms(&self, sum_sq: f64) -> f64 {
        (sum_sq / self.n_estimates.max(1) as f64).sqrt()
    }
}
