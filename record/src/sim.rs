//! The sim's part of the recording: the static world, the truth (body, heading, trail),
//! the lidar beams, the tyres, what the scorer computes from truth and estimate
//! (estimation error with its ±3σ bounds, the true cross-track error, dead reckoning), and
//! the command the sim applied (v and ω, the lateral acceleration it asks for beside the
//! true one), the segment from the true to the estimated position, and through `marks.rs`
//! the fault windows, the estimator's decisions and the recoveries. Only the sim sees the
//! truth, and it sees the command whoever the controller is, so in a multi-process run these
//! come from the sim node. It also sends the run's layout, name and properties.

use geometry::{Point as WorldPoint, Pose};
use rerun::{Color, LineStrips2D, Points2D, RecordingStream, TextLogLevel};

use super::Recorder as _;
use super::columns::{Arrow, Column, Point, Strips, point, series};
use super::marks::Marks;
use super::world::{DEAD_RECKONING, ERROR, TRUTH, colour, faded, log_world, mission_bounds};
use super::{FlushClock, GEOMETRY_EVERY_TICKS, set_time, text};
use runtime::node::{Estimate, SensorFrame, Steering};
use runtime::scenario::Scenario;
use runtime::scoring::{MissionOutcome, TickScore};

/// `controller.max_lateral_accel` and its negative, at the run's first and last tick.
const LATERAL_LIMIT: &str = "plots/lateral_accel/limit";
/// Control ticks between trail updates (1 s at 50 Hz).
const TRAIL_EVERY_TICKS: u64 = 50;
/// A true pose this much further than the last tick's [m] jumped (a kidnap): the robot
/// covers 0.1 m a tick at the seed's 5 m/s.
const JUMP_M: f64 = 2.0;
/// Beams drawn per scan at most (every k-th beam).
const MAX_BEAMS_DRAWN: usize = 60;

/// Records the sim node's entities.
pub struct SimRecorder {
    rec: RecordingStream,
    lidar: sim::Lidar,
    body_m: [f64; 2],
    flush: FlushClock,
    /// The true path so far, a stretch per jump.
    trail: Vec<Vec<[f32; 2]>>,
    dead_reckoning_trail: Vec<[f32; 2]>,
    /// The trails and dead reckoning's position, once a second, sent in bulk like the rest.
    trail_rows: Column<Strips>,
    dead_reckoning_rows: Column<Strips>,
    dead_reckoning_position: Column<Point>,
    truth_position: Column<Point>,
    truth_heading: Column<Arrow>,
    truth_body: Column<Strips>,
    beams: Column<Strips>,
    /// Per axis: the error, +3σ, −3σ.
    error: [Column<[f64; 3]>; 3],
    cross_track: Column<[f64; 1]>,
    /// The applied command: v, ω.
    command: Column<[f64; 2]>,
    /// v·ω of the applied command, the true speed × yaw rate (the limits are
    /// `plots/lateral_accel/limit`, two rows: the run's first tick and its last).
    lateral: Column<[f64; 2]>,
    limit_mps2: f64,
    /// Front, rear.
    slip_ratio: Column<[f64; 2]>,
    slip_angle_deg: Column<[f64; 2]>,
    mu: Column<[f64; 2]>,
    /// From the true to the estimated position.
    error_segment: Column<Strips>,
    started: bool,
    marks: Marks,
    /// The last true position on the trail, to break it where the robot jumped (a kidnap).
    last_truth: Option<Pose>,
}

const AXES: [&str; 3] = ["x", "y", "heading"];

/// The series of `plots/error/<axis>`: the error and its ±3σ bounds.
pub fn error_styles(axis: &str, unit: &str) -> [(String, [u8; 3]); 3] {
    [
        (format!("{axis} error [{unit}]"), [220, 60, 60]),
        ("+3σ".to_owned(), [120, 120, 120]),
        ("-3σ".to_owned(), [120, 120, 120]),
    ]
}

impl SimRecorder {
    /// Logs the static world of `scenario` and the plot styles.
    pub fn new(rec: RecordingStream, scenario: &Scenario) -> anyhow::Result<Self> {
        super::blueprint_writer::send(
            &rec,
            &super::blueprint::run_layout(mission_bounds(scenario)),
            super::columns::SIM_TIME,
        )?;
        super::properties::send_scenario(&rec, scenario)?;
        log_world(&rec, scenario)?;
        for (k, axis) in AXES.iter().enumerate() {
            let unit = if k == 2 { "rad" } else { "m" };
            series(
                &rec,
                &format!("plots/error/{axis}"),
                &error_styles(axis, unit),
            )?;
        }
        series(
            &rec,
            "plots/cross_track/truth",
            &[("true cross-track [m]", [40, 160, 40])],
        )?;
        series(
            &rec,
            "plots/command",
            &[("v [m/s]", [40, 110, 230]), ("ω [rad/s]", [230, 140, 30])],
        )?;
        series(
            &rec,
            "plots/lateral_accel",
            &[
                ("commanded v·ω [m/s²]", [40, 110, 230]),
                ("true speed × yaw rate [m/s²]", [40, 160, 40]),
            ],
        )?;
        series(
            &rec,
            LATERAL_LIMIT,
            &[("limit", [220, 60, 60]), ("-limit", [220, 60, 60])],
        )?;
        for (plot, what, unit) in [
            ("slip_ratio", "slip ratio", ""),
            ("slip_angle", "slip angle", " [deg]"),
            ("mu", "μ", ""),
        ] {
            series(
                &rec,
                &format!("plots/tyres/{plot}"),
                &[
                    (format!("{what} front{unit}"), [60, 120, 220]),
                    (format!("{what} rear{unit}"), [230, 140, 30]),
                ],
            )?;
        }
        rec.log_static(
            "world/robot/truth/body",
            &LineStrips2D::update_fields()
                .with_colors([colour(TRUTH)])
                .with_radii([0.12]),
        )?;
        rec.log_static(
            "world/robot/truth/position",
            &Points2D::update_fields()
                .with_colors([colour(TRUTH)])
                .with_radii([0.45]),
        )?;
        // The true trail, and dead reckoning's, dim and labelled at its end only.
        rec.log_static(
            "world/robot/truth/trail",
            &LineStrips2D::update_fields()
                .with_colors([faded(TRUTH, 200)])
                .with_radii([0.3]),
        )?;
        rec.log_static(
            "world/robot/dead_reckoning/trail",
            &LineStrips2D::update_fields()
                .with_colors([colour(DEAD_RECKONING)])
                .with_radii([0.15]),
        )?;
        rec.log_static(
            "world/robot/dead_reckoning/position",
            &Points2D::update_fields()
                .with_colors([colour(DEAD_RECKONING)])
                .with_radii([0.4])
                .with_labels(["dead reckoning"]),
        )?;
        rec.log_static(
            "world/robot/error",
            &LineStrips2D::update_fields()
                .with_colors([colour(ERROR)])
                .with_radii([0.12]),
        )?;
        rec.log_static(
            "world/lidar/beams",
            &LineStrips2D::update_fields()
                .with_colors([Color::from_unmultiplied_rgba(255, 80, 80, 60)])
                .with_radii([0.02]),
        )?;
        let vehicle = &scenario.sim.vehicle;
        Ok(Self {
            lidar: sim::Lidar::new(scenario.sim.lidar, &scenario.sim.landmarks, 0),
            body_m: [vehicle.length_m, vehicle.width_m],
            flush: FlushClock::default(),
            trail: Vec::new(),
            dead_reckoning_trail: Vec::new(),
            trail_rows: Column::new("world/robot/truth/trail"),
            dead_reckoning_rows: Column::new("world/robot/dead_reckoning/trail"),
            dead_reckoning_position: Column::new("world/robot/dead_reckoning/position"),
            truth_position: Column::new("world/robot/truth/position"),
            truth_heading: Column::new("world/robot/truth/heading"),
            truth_body: Column::new("world/robot/truth/body"),
            beams: Column::new("world/lidar/beams"),
            error: AXES.map(|a| Column::new(format!("plots/error/{a}"))),
            cross_track: Column::new("plots/cross_track/truth"),
            command: Column::new("plots/command"),
            lateral: Column::new("plots/lateral_accel"),
            limit_mps2: scenario.controller.max_lateral_accel,
            slip_ratio: Column::new("plots/tyres/slip_ratio"),
            slip_angle_deg: Column::new("plots/tyres/slip_angle"),
            mu: Column::new("plots/tyres/mu"),
            error_segment: Column::new("world/robot/error"),
            started: false,
            marks: Marks::new(rec.clone(), scenario)?,
            last_truth: None,
            rec,
        })
    }

    /// One control tick: the frame, the estimate scored against it, the command applied
    /// and the score.
    pub fn tick(
        &mut self,
        frame: &SensorFrame,
        estimate: &Estimate,
        applied: &Steering,
        score: &TickScore,
    ) -> anyhow::Result<()> {
        let (tick, t) = (frame.tick, frame.time_s);
        if !self.started {
            self.started = true;
            self.log_limit(tick, t)?;
            text(
                &self.rec,
                "sim",
                tick,
                t,
                TextLogLevel::INFO,
                "sim: mission started",
            )?;
        }
        let truth = frame.truth.pose;
        self.truth_position
            .push(tick, t, Point(point(truth.x, truth.y)));
        if self.flush.count().is_multiple_of(GEOMETRY_EVERY_TICKS) {
            self.truth_heading.push(tick, t, heading_arrow(truth, 2.0));
            self.truth_body
                .push(tick, t, Strips(vec![self.body_outline(truth)]));
            let at = estimate.pose;
            self.error_segment.push(
                tick,
                t,
                Strips(vec![vec![point(truth.x, truth.y), point(at.x, at.y)]]),
            );
        }
        if frame.scan.is_some() {
            self.beams
                .push(tick, t, Strips(self.beam_strips(truth, &frame.beams_m)));
        }
        self.marks
            .tick(tick, t, truth, estimate, score.error, applied)?;
        let sigma = [
            estimate.covariance[0].max(0.0).sqrt(),
            estimate.covariance[4].max(0.0).sqrt(),
            estimate.covariance[8].max(0.0).sqrt(),
        ];
        for (k, sigma) in sigma.iter().enumerate() {
            self.error[k].push(tick, t, [score.error[k], 3.0 * sigma, -3.0 * sigma]);
        }
        self.cross_track.push(tick, t, [score.truth_cross_track_m]);
        self.command
            .push(tick, t, [applied.v_mps, applied.omega_radps]);
        let [vx, vy] = frame.truth.velocity_mps;
        self.lateral.push(
            tick,
            t,
            [
                applied.v_mps * applied.omega_radps,
                vx.hypot(vy) * frame.truth.yaw_rate_radps,
            ],
        );
        let tyres = &frame.truth;
        self.slip_ratio.push(tick, t, tyres.slip_ratio);
        self.slip_angle_deg
            .push(tick, t, tyres.slip_angle_rad.map(f64::to_degrees));
        self.mu.push(tick, t, tyres.mu);
        // A jump of the true pose (a kidnap) starts a new stretch of trail, so that it is not
        // drawn as a detour.
        let jumped = self
            .last_truth
            .replace(truth)
            .is_some_and(|last| last.position().distance_to(truth.position()) > JUMP_M);
        if jumped {
            self.trail.push(vec![point(truth.x, truth.y)]);
        }
        if self.flush.count().is_multiple_of(TRAIL_EVERY_TICKS) || jumped {
            match self.trail.last_mut() {
                Some(stretch) => stretch.push(point(truth.x, truth.y)),
                None => self.trail.push(vec![point(truth.x, truth.y)]),
            }
            let dr = point(score.dead_reckoning.x, score.dead_reckoning.y);
            self.dead_reckoning_trail.push(dr);
            self.trail_rows.push(tick, t, Strips(self.trail.clone()));
            self.dead_reckoning_rows
                .push(tick, t, Strips(vec![self.dead_reckoning_trail.clone()]));
            self.dead_reckoning_position.push(tick, t, Point(dr));
        }
        if self.flush.tick() {
            self.flush_columns()?;
        }
        Ok(())
    }

    /// The end of the run: the waypoint passages, the windows still open, the verdict, and
    /// the summary's figures as the recording's properties.
    pub fn finish(&mut self, outcome: &MissionOutcome) -> anyhow::Result<()> {
        self.marks.finish(outcome)?;
        self.log_limit(outcome.ticks, outcome.sim_time_s)?;
        super::properties::send_summary(&self.rec, outcome)?;
        let level: &str = if outcome.waypoints_reached == outcome.waypoints_total {
            TextLogLevel::INFO
        } else {
            TextLogLevel::WARN
        };
        text(
            &self.rec,
            "sim",
            outcome.ticks,
            outcome.sim_time_s,
            level,
            format!(
                "sim: run ended ({:?}), {} of {} waypoints",
                outcome.end_reason, outcome.waypoints_reached, outcome.waypoints_total
            ),
        )
    }

    /// The lateral acceleration limit at one end of the run (a constant: two rows draw it).
    fn log_limit(&self, tick: u64, t: f64) -> anyhow::Result<()> {
        set_time(&self.rec, tick, t);
        self.rec.log(
            LATERAL_LIMIT,
            &rerun::Scalars::new([self.limit_mps2, -self.limit_mps2]),
        )?;
        Ok(())
    }

    fn body_outline(&self, pose: Pose) -> Vec<[f32; 2]> {
        let [l, w] = [self.body_m[0] / 2.0, self.body_m[1] / 2.0];
        [
            (l, w),
            (-l, w),
            (-l, -w),
            (l, -w),
            (l + 0.4 * l, 0.0),
            (l, w),
        ]
        .iter()
        .map(|&(x, y)| {
            let p = pose.transform_point(WorldPoint::new(x, y));
            point(p.x, p.y)
        })
        .collect()
    }

    fn beam_strips(&self, pose: Pose, beams_m: &[f64]) -> Vec<Vec<[f32; 2]>> {
        let origin = self.lidar.world_from_lidar(pose);
        let step = beams_m.len().div_ceil(MAX_BEAMS_DRAWN).max(1);
        beams_m
            .iter()
            .enumerate()
            .step_by(step)
            .filter(|(_, r)| r.is_finite())
            .map(|(i, r)| {
                let angle = origin.heading + self.lidar.beam_angle_rad(i);
                vec![
                    point(origin.x, origin.y),
                    point(origin.x + r * angle.cos(), origin.y + r * angle.sin()),
                ]
            })
            .collect()
    }
}

impl super::Recorder for SimRecorder {
    fn stream(&self) -> &RecordingStream {
        &self.rec
    }

    fn flush_columns(&mut self) -> anyhow::Result<()> {
        let rec = &self.rec;
        self.truth_position.flush(rec)?;
        self.truth_heading.flush(rec)?;
        self.truth_body.flush(rec)?;
        self.beams.flush(rec)?;
        for error in &mut self.error {
            error.flush(rec)?;
        }
        self.cross_track.flush(rec)?;
        self.command.flush(rec)?;
        self.lateral.flush(rec)?;
        self.slip_ratio.flush(rec)?;
        self.slip_angle_deg.flush(rec)?;
        self.mu.flush(rec)?;
        self.error_segment.flush(rec)?;
        self.trail_rows.flush(rec)?;
        self.dead_reckoning_rows.flush(rec)?;
        self.dead_reckoning_position.flush(rec)?;
        self.marks.flush()
    }
}

/// An arrow of `length_m` along the pose's heading.
pub fn heading_arrow(pose: Pose, length_m: f64) -> Arrow {
    Arrow {
        origin: point(pose.x, pose.y),
        vector: point(length_m * pose.heading.cos(), length_m * pose.heading.sin()),
    }
}
