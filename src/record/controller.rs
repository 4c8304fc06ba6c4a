//! The controller's part of the recording: the carrot (or virtual target), the commanded
//! v and ω, the lateral acceleration v·ω against the configured limit, the cross-track
//! error of the estimate, and re-plans in its text log.

use rerun::{Color, Points2D, RecordingStream, TextLogLevel};

use super::columns::{Column, Point, point};
use super::sim::style;
use super::{FlushClock, text};
use bikeloop::node::Steering;
use bikeloop::scenario::Scenario;

/// Records the controller node's entities.
pub struct ControllerRecorder {
    rec: RecordingStream,
    limit_mps2: f64,
    flush: FlushClock,
    finished: bool,
    carrot: Column<Point>,
    v: Column<f64>,
    omega: Column<f64>,
    lateral: Column<f64>,
    limit_plus: Column<f64>,
    limit_minus: Column<f64>,
    cross_track: Column<f64>,
}

impl ControllerRecorder {
    /// Logs the styles of the controller's entities.
    pub fn new(rec: RecordingStream, scenario: &Scenario) -> anyhow::Result<Self> {
        rec.log_static(
            "world/controller/carrot",
            &Points2D::update_fields()
                .with_colors([Color::from_rgb(240, 120, 0)])
                .with_radii([0.3])
                .with_labels(["carrot"]),
        )?;
        style(&rec, "plots/command/v", "v [m/s]", [40, 110, 230])?;
        style(&rec, "plots/command/omega", "ω [rad/s]", [230, 140, 30])?;
        style(
            &rec,
            "plots/lateral_accel/value",
            "v·ω [m/s²]",
            [40, 110, 230],
        )?;
        style(
            &rec,
            "plots/lateral_accel/limit_plus",
            "limit",
            [220, 60, 60],
        )?;
        style(
            &rec,
            "plots/lateral_accel/limit_minus",
            "-limit",
            [220, 60, 60],
        )?;
        style(
            &rec,
            "plots/cross_track/estimate",
            "cross-track of the estimate [m]",
            [40, 110, 230],
        )?;
        Ok(Self {
            rec,
            limit_mps2: scenario.controller.max_lateral_accel,
            flush: FlushClock::default(),
            finished: false,
            carrot: Column::new("world/controller/carrot"),
            v: Column::new("plots/command/v"),
            omega: Column::new("plots/command/omega"),
            lateral: Column::new("plots/lateral_accel/value"),
            limit_plus: Column::new("plots/lateral_accel/limit_plus"),
            limit_minus: Column::new("plots/lateral_accel/limit_minus"),
            cross_track: Column::new("plots/cross_track/estimate"),
        })
    }

    /// One control tick: the command the controller gave at `tick` (`time_s`).
    pub fn tick(&mut self, tick: u64, t: f64, steering: &Steering) -> anyhow::Result<()> {
        if self.flush.count() == 0 {
            text(
                &self.rec,
                "controller",
                tick,
                t,
                TextLogLevel::INFO,
                "controller: following the mission path",
            )?;
        }
        if self
            .flush
            .count()
            .is_multiple_of(super::GEOMETRY_EVERY_TICKS)
        {
            self.carrot
                .push(tick, t, Point(point(steering.target.x, steering.target.y)));
        }
        self.v.push(tick, t, steering.v_mps);
        self.omega.push(tick, t, steering.omega_radps);
        self.lateral
            .push(tick, t, steering.v_mps * steering.omega_radps);
        self.limit_plus.push(tick, t, self.limit_mps2);
        self.limit_minus.push(tick, t, -self.limit_mps2);
        self.cross_track.push(tick, t, steering.cross_track_m);
        if steering.finished && !self.finished {
            self.finished = true;
            text(
                &self.rec,
                "controller",
                tick,
                t,
                TextLogLevel::INFO,
                "controller: end of the path",
            )?;
        }
        if self.flush.tick() {
            self.flush_columns()?;
        }
        Ok(())
    }

    /// The controller asked for path `version` at this tick.
    pub fn replanned(&mut self, version: u64, tick: u64, time_s: f64) -> anyhow::Result<()> {
        text(
            &self.rec,
            "controller",
            tick,
            time_s,
            TextLogLevel::WARN,
            format!("controller: far off the path, re-planned (path version {version})"),
        )
    }

    /// Flushes the buffers.
    pub fn close(mut self) -> anyhow::Result<()> {
        self.flush_columns()
    }

    fn flush_columns(&mut self) -> anyhow::Result<()> {
        let rec = &self.rec;
        self.carrot.flush(rec)?;
        self.v.flush(rec)?;
        self.omega.flush(rec)?;
        self.lateral.flush(rec)?;
        self.limit_plus.flush(rec)?;
        self.limit_minus.flush(rec)?;
        self.cross_track.flush(rec)
    }
}
