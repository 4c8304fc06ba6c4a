//! The sim's part of the recording: the static world, the truth (body, heading, trail),
//! the lidar beams, the tyres, what the scorer computes from truth and estimate
//! (estimation error with its ±3σ bounds, the true cross-track error, dead reckoning), and
//! the command the sim applied (v and ω, the lateral acceleration it asks for beside the
//! true one). Only the sim sees the truth, and it sees the command whoever the controller
//! is, so in a multi-process run these come from the sim node.

use geometry::{Point as WorldPoint, Pose};
use rerun::{Color, LineStrips2D, Points2D, RecordingStream, TextLogLevel};

use super::Recorder as _;
use super::columns::{Arrow, Column, Point, Strips, point, series};
use super::{FlushClock, GEOMETRY_EVERY_TICKS, set_time, text};
use runtime::node::{Estimate, SensorFrame, Steering};
use runtime::scenario::Scenario;
use runtime::scoring::{MissionOutcome, TickScore};

/// Control ticks between trail updates (1 s at 50 Hz).
const TRAIL_EVERY_TICKS: u64 = 50;
/// Beams drawn per scan at most (every k-th beam).
const MAX_BEAMS_DRAWN: usize = 60;

/// Records the sim node's entities.
pub struct SimRecorder {
    rec: RecordingStream,
    lidar: sim::Lidar,
    body_m: [f64; 2],
    dt_s: f64,
    physics_rate_hz: f64,
    flush: FlushClock,
    trail: Vec<[f32; 2]>,
    dead_reckoning_trail: Vec<[f32; 2]>,
    truth_position: Column<Point>,
    truth_heading: Column<Arrow>,
    truth_body: Column<Strips>,
    beams: Column<Strips>,
    /// Per axis: the error, +3σ, −3σ.
    error: [Column<[f64; 3]>; 3],
    cross_track: Column<[f64; 1]>,
    /// The applied command: v, ω.
    command: Column<[f64; 2]>,
    /// v·ω of the applied command, the true speed × yaw rate, +limit, −limit.
    lateral: Column<[f64; 4]>,
    limit_mps2: f64,
    /// Front, rear.
    slip_ratio: Column<[f64; 2]>,
    slip_angle_deg: Column<[f64; 2]>,
    mu: Column<[f64; 2]>,
    started: bool,
    /// Each fault with its 0/1 "active" series and whether it was active last tick.
    faults: Vec<(faults::FaultConfig, Column<[f64; 1]>, bool)>,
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
                ("limit", [220, 60, 60]),
                ("-limit", [220, 60, 60]),
            ],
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
                .with_colors([Color::from_rgb(240, 240, 240)])
                .with_radii([0.12]),
        )?;
        rec.log_static(
            "world/robot/truth/position",
            &Points2D::update_fields()
                .with_colors([Color::from_rgb(240, 240, 240)])
                .with_radii([0.15]),
        )?;
        rec.log_static(
            "world/lidar/beams",
            &LineStrips2D::update_fields()
                .with_colors([Color::from_unmultiplied_rgba(255, 80, 80, 60)])
                .with_radii([0.02]),
        )?;
        let mut fault_series = Vec::new();
        for (index, fault) in scenario.faults.faults.iter().enumerate() {
            let path = format!("plots/faults/{index}-{}", fault.kind.name());
            series(
                &rec,
                &path,
                &[(format!("fault {index}: {fault}"), [220, 60, 160])],
            )?;
            fault_series.push((*fault, Column::new(path), false));
        }
        let vehicle = &scenario.sim.vehicle;
        Ok(Self {
            lidar: sim::Lidar::new(scenario.sim.lidar, &scenario.sim.landmarks, 0),
            body_m: [vehicle.length_m, vehicle.width_m],
            dt_s: 1.0 / scenario.sim.control_rate_hz,
            physics_rate_hz: scenario.sim.physics_rate_hz,
            flush: FlushClock::default(),
            trail: Vec::new(),
            dead_reckoning_trail: Vec::new(),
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
            started: false,
            faults: fault_series,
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
        }
        if frame.scan.is_some() {
            self.beams
                .push(tick, t, Strips(self.beam_strips(truth, &frame.beams_m)));
        }
        for (index, (fault, series, was_active)) in self.faults.iter_mut().enumerate() {
            // Instantaneous faults show as one tick at 1.
            let active = fault.is_active(t)
                || (fault.start_s == fault.end_s
                    && fault.starts_in(t - 0.5 * self.dt_s, t + 0.5 * self.dt_s));
            series.push(tick, t, [if active { 1.0 } else { 0.0 }]);
            if active != *was_active {
                *was_active = active;
                let what = if active { "starts" } else { "ends" };
                text(
                    &self.rec,
                    "faults",
                    tick,
                    t,
                    TextLogLevel::WARN,
                    format!("fault {index} {what}: {fault}"),
                )?;
            }
        }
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
                self.limit_mps2,
                -self.limit_mps2,
            ],
        );
        let tyres = &frame.truth;
        self.slip_ratio.push(tick, t, tyres.slip_ratio);
        self.slip_angle_deg
            .push(tick, t, tyres.slip_angle_rad.map(f64::to_degrees));
        self.mu.push(tick, t, tyres.mu);
        if self.flush.count().is_multiple_of(TRAIL_EVERY_TICKS) {
            self.trail.push(point(truth.x, truth.y));
            let dr = score.dead_reckoning;
            self.dead_reckoning_trail.push(point(dr.x, dr.y));
            set_time(&self.rec, tick, t);
            self.rec.log(
                "world/robot/truth/trail",
                &LineStrips2D::new([self.trail.clone()])
                    .with_colors([Color::from_rgb(200, 200, 200)])
                    .with_radii([0.35]),
            )?;
            self.rec.log(
                "world/robot/dead_reckoning/trail",
                &LineStrips2D::new([self.dead_reckoning_trail.clone()])
                    .with_colors([Color::from_rgb(170, 110, 40)])
                    .with_radii([0.25])
                    .with_labels(["dead reckoning"]),
            )?;
        }
        if self.flush.tick() {
            self.flush_columns()?;
        }
        Ok(())
    }

    /// The end of the run: the waypoint passages and the verdict, at their sim times.
    pub fn finish(&mut self, outcome: &MissionOutcome) -> anyhow::Result<()> {
        for w in &outcome.waypoints {
            text(
                &self.rec,
                "sim",
                (w.time_s * self.physics_rate_hz).round() as u64,
                w.time_s,
                TextLogLevel::INFO,
                format!(
                    "referee: waypoint {} reached, {:.2} m and {:.1} deg off",
                    w.waypoint, w.position_error_m, w.heading_error_deg
                ),
            )?;
        }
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
        for (_, series, _) in &mut self.faults {
            series.flush(rec)?;
        }
        Ok(())
    }
}

/// An arrow of `length_m` along the pose's heading.
pub fn heading_arrow(pose: Pose, length_m: f64) -> Arrow {
    Arrow {
        origin: point(pose.x, pose.y),
        vector: point(length_m * pose.heading.cos(), length_m * pose.heading.sin()),
    }
}

/// The static world: landmarks with labels, walls, friction patches coloured by μ.
fn log_world(rec: &RecordingStream, scenario: &Scenario) -> anyhow::Result<()> {
    let landmarks = &scenario.sim.landmarks;
    rec.log_static(
        "world/landmarks",
        &Points2D::new(landmarks.iter().map(|l| point(l.x, l.y)))
            .with_radii(landmarks.iter().map(|l| l.radius_m.max(0.2) as f32))
            .with_colors([Color::from_rgb(250, 190, 0)])
            .with_labels((1..=landmarks.len()).map(|j| format!("L{j}"))),
    )?;
    let walls: Vec<Vec<[f32; 2]>> = scenario
        .sim
        .walls
        .iter()
        .map(|w| rectangle(w.centre_m, w.half_extents_m, w.angle_deg.to_radians()))
        .collect();
    if !walls.is_empty() {
        rec.log_static(
            "world/walls",
            &LineStrips2D::new(walls)
                .with_colors([Color::from_rgb(90, 90, 90)])
                .with_radii([0.15]),
        )?;
    }
    let field = sim::FrictionField::from_config(&scenario.sim.friction);
    let patches = field.patches();
    if !patches.is_empty() {
        let outlines = patches.iter().map(|p| match p {
            sim::FrictionPatch::Rectangle {
                centre,
                half_extents_m,
                angle_rad,
                ..
            } => rectangle([centre.x, centre.y], *half_extents_m, *angle_rad),
            sim::FrictionPatch::Polygon { vertices, .. } => vertices
                .iter()
                .chain(vertices.first())
                .map(|v| point(v.x, v.y))
                .collect(),
        });
        rec.log_static(
            "world/friction",
            &LineStrips2D::new(outlines.collect::<Vec<_>>())
                .with_colors(patches.iter().map(|p| mu_colour(p.mu())))
                .with_radii([0.25])
                .with_labels(patches.iter().map(|p| format!("μ {:.2}", p.mu()))),
        )?;
    }
    Ok(())
}

/// `[x_min, x_max, y_min, y_max]` around the mission: the start, the waypoints and the
/// landmarks, with a margin (dead reckoning may drift beyond: it is not what a reviewer
/// looks at first).
pub fn mission_bounds(scenario: &Scenario) -> [f64; 4] {
    let start = scenario.mission.start.to_pose();
    let points = std::iter::once((start.x, start.y))
        .chain(scenario.mission.waypoints.iter().map(|w| {
            let p = w.to_pose();
            (p.x, p.y)
        }))
        .chain(scenario.sim.landmarks.iter().map(|l| (l.x, l.y)));
    let mut b = [
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    ];
    for (x, y) in points {
        b = [b[0].min(x), b[1].max(x), b[2].min(y), b[3].max(y)];
    }
    let margin = 0.08 * (b[1] - b[0]).max(b[3] - b[2]) + 5.0;
    [b[0] - margin, b[1] + margin, b[2] - margin, b[3] + margin]
}

/// Blue for ice, through grey, to brown for grip.
fn mu_colour(mu: f64) -> Color {
    let g = (mu / 1.0).clamp(0.0, 1.0);
    Color::from_rgb(
        (60.0 + 110.0 * g) as u8,
        (140.0 - 20.0 * g) as u8,
        (230.0 - 180.0 * g) as u8,
    )
}

fn rectangle(centre: [f64; 2], half: [f64; 2], angle_rad: f64) -> Vec<[f32; 2]> {
    let pose = Pose::new(centre[0], centre[1], angle_rad);
    let [hx, hy] = half;
    [(hx, hy), (-hx, hy), (-hx, -hy), (hx, -hy), (hx, hy)]
        .iter()
        .map(|&(x, y)| {
            let p = pose.transform_point(WorldPoint::new(x, y));
            point(p.x, p.y)
        })
        .collect()
}
