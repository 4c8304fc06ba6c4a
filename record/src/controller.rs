//! The built-in controller's part of the recording: what only it knows. The carrot (or
//! virtual target), the cross-track error of the estimate it steers by, and in its text log
//! re-plans and the stretches it brakes for want of a fresh estimate (the estimate timed
//! out: `controller.stale_estimate_s`). The command itself and the lateral acceleration are
//! the sim's to record (`sim.rs`): they are there whoever the controller is.

use rerun::{Points2D, RecordingStream, TextLogLevel};

use super::Recorder as _;
use super::columns::{Column, Point, point, series};
use super::world::{CARROT, colour};
use super::{FlushClock, text};
use runtime::node::Steering;
use runtime::scenario::Scenario;

/// Records the controller node's entities.
pub struct ControllerRecorder {
    rec: RecordingStream,
    stale_estimate_s: f64,
    flush: FlushClock,
    finished: bool,
    braking: bool,
    carrot: Column<Point>,
    cross_track: Column<[f64; 1]>,
}

impl ControllerRecorder {
    /// Logs the styles of the controller's entities.
    pub fn new(rec: RecordingStream, scenario: &Scenario) -> anyhow::Result<Self> {
        rec.log_static(
            "world/controller/carrot",
            &Points2D::update_fields()
                .with_colors([colour(CARROT)])
                .with_radii([0.3]),
        )?;
        series(
            &rec,
            "plots/cross_track/estimate",
            &[("cross-track of the estimate [m]", [40, 110, 230])],
        )?;
        Ok(Self {
            rec,
            stale_estimate_s: scenario.controller.stale_estimate_s,
            flush: FlushClock::default(),
            finished: false,
            braking: false,
            carrot: Column::new("world/controller/carrot"),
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
        self.cross_track.flush(rec)
    }
}
