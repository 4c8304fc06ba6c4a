//! The controller's part of the recording: the carrot (or virtual target), the commanded
//! v and ω, the lateral acceleration v·ω against the configured limit, the cross-track
//! error of the estimate, and in its text log re-plans and the stretches it brakes for want
//! of a fresh estimate (the estimate timed out: `controller.stale_estimate_s`).

use rerun::{Color, Points2D, RecordingStream, TextLogLevel};

use super::Recorder as _;
use super::columns::{Column, Point, point, series};
use super::{FlushClock, text};
use runtime::node::Steering;
use runtime::scenario::Scenario;

/// Records the controller node's entities.
pub struct ControllerRecorder {
    rec: RecordingStream,
    limit_mps2: f64,
    stale_estimate_s: f64,
    flush: FlushClock,
    finished: bool,
    braking: bool,
    carrot: Column<Point>,
    /// v, ω.
    command: Column<[f64; 2]>,
    /// v·ω, +limit, −limit.
    lateral: Column<[f64; 3]>,
    cross_track: Column<[f64; 1]>,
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
        series(
            &rec,
            "plots/command",
            &[("v [m/s]", [40, 110, 230]), ("ω [rad/s]", [230, 140, 30])],
        )?;
        series(
            &rec,
            "plots/lateral_accel",
            &[
                ("v·ω [m/s²]", [40, 110, 230]),
                ("limit", [220, 60, 60]),
                ("-limit", [220, 60, 60]),
            ],
        )?;
        series(
            &rec,
            "plots/cross_track/estimate",
            &[("cross-track of the estimate [m]", [40, 110, 230])],
        )?;
        Ok(Self {
            rec,
            limit_mps2: scenario.controller.max_lateral_accel,
            stale_estimate_s: scenario.controller.stale_estimate_s,
            flush: FlushClock::default(),
            finished: false,
            braking: false,
            carrot: Column::new("world/controller/carrot"),
            command: Column::new("plots/command"),
            lateral: Column::new("plots/lateral_accel"),
            cross_track: Column::new("plots/cross_track/estimate"),
        })
    }

    /// One control tick: the command the controller gave at `tick` (`time_s`), and whether
    /// it brakes for want of a fresh estimate.
    pub fn tick(
        &mut self,
        tick: u64,
        t: f64,
        steering: &Steering,
        braking: bool,
    ) -> anyhow::Result<()> {
        if braking != self.braking {
            self.braking = braking;
            let (level, message) = if braking {
                (
                    TextLogLevel::WARN,
                    format!(
                        "controller: no estimate newer than {} s, braking to a stop",
                        self.stale_estimate_s
                    ),
                )
            } else {
                (
                    TextLogLevel::INFO,
                    "controller: a fresh estimate again, moving on".to_owned(),
                )
            };
            text(&self.rec, "controller", tick, t, level, message)?;
        }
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
        self.command
            .push(tick, t, [steering.v_mps, steering.omega_radps]);
        self.lateral.push(
            tick,
            t,
            [
                steering.v_mps * steering.omega_radps,
                self.limit_mps2,
                -self.limit_mps2,
            ],
        );
        self.cross_track.push(tick, t, [steering.cross_track_m]);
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
}

impl super::Recorder for ControllerRecorder {
    fn stream(&self) -> &RecordingStream {
        &self.rec
    }

    fn flush_columns(&mut self) -> anyhow::Result<()> {
        let rec = &self.rec;
        self.carrot.flush(rec)?;
        self.command.flush(rec)?;
        self.lateral.flush(rec)?;
        self.cross_track.flush(rec)
    }
}
