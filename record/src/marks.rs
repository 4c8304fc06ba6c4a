//! [`Marks`]: what a reviewer looks for on the plots and in the world, recorded by the sim
//! (it sees the truth, the estimate's counters and the fault schedule in both run modes).
//!
//! - Each fault's window: a thick band on the zero line of every main plot
//!   (`plots/marks/fault/<index>-<kind>`, a point for a one-tick fault), its 0/1 series
//!   (`plots/faults/<index>-<kind>`), its start and end in `log/faults`, and in the world
//!   the stretch of the true path it acted on (`world/faults/<index>-<kind>`) or, for a
//!   kidnap, the jump from where the robot was to where it landed.
//! - The estimator's decisions, read off its counters: divergence declared, re-initialised
//!   from the lidar (with the position error before and after), as rows of `log/estimate`
//!   and marks.
//! - Each fault's recovery and relapses, by the summary's own rule (`runtime::fault`'s
//!   [`FaultWatch`]), as rows of `log/estimate` and marks.
//! - Each waypoint passage, at its time, as a log row and a mark.

use faults::FaultConfig;
use geometry::Pose;
use rerun::components::MarkerShape;
use rerun::{
    Arrows2D, LineStrips2D, RecordingStream, Scalars, SeriesLines, SeriesPoints, TextLogLevel,
};
use runtime::fault::{FaultWatch, RecoveryEvent};
use runtime::node::{Estimate, Steering};
use runtime::scenario::Scenario;
use runtime::scoring::MissionOutcome;

use super::columns::{Column, point, series};
use super::world::{FAULT, colour, faded};
use super::{set_time, text};

/// Every main plot includes these (`blueprint.rs`).
pub const MARKS: &str = "plots/marks";

/// The decision marks: (entity under [`MARKS`], legend, shape, RGB).
const DECISIONS: [(&str, &str, MarkerShape, [u8; 3]); 5] = [
    (
        "diverged",
        "divergence declared",
        MarkerShape::Cross,
        [255, 70, 70],
    ),
    (
        "reinitialised",
        "EKF re-initialised",
        MarkerShape::Diamond,
        [60, 220, 120],
    ),
    (
        "recovered",
        "recovered (< 1 m for 1 s)",
        MarkerShape::Up,
        [235, 235, 235],
    ),
    (
        "relapsed",
        "relapse (≥ 1 m again)",
        MarkerShape::Down,
        [255, 160, 40],
    ),
    (
        "waypoint",
        "waypoint reached",
        MarkerShape::Square,
        [220, 40, 140],
    ),
];

/// A fault as a plot's legend names it: short, its full SPEC is in `log/faults`.
fn legend(index: usize, fault: &FaultConfig) -> String {
    let kind = fault.kind.name();
    if fault.start_s == fault.end_s {
        format!("fault {index}: {kind} at {} s", fault.start_s)
    } else {
        format!("fault {index}: {kind} {}..{} s", fault.start_s, fault.end_s)
    }
}

/// Control ticks between updates of a fault's stretch of path (0.2 s at 50 Hz).
const STRETCH_EVERY_TICKS: u64 = 10;

/// One fault of the schedule, as it is marked.
struct FaultMark {
    index: usize,
    fault: FaultConfig,
    /// 0/1 each tick.
    flag: Column<[f64; 1]>,
    active: bool,
    /// The true path while the fault acts.
    stretch: Vec<[f32; 2]>,
}

/// The marks of one run.
pub struct Marks {
    rec: RecordingStream,
    faults: Vec<FaultMark>,
    watch: FaultWatch,
    dt_s: f64,
    physics_rate_hz: f64,
    ticks: u64,
    /// The last tick: its time, the true pose, the position error and the counters.
    last: Option<(f64, Pose, f64, Estimate)>,
}

impl Marks {
    /// The styles of every mark of `scenario`.
    pub fn new(rec: RecordingStream, scenario: &Scenario) -> anyhow::Result<Self> {
        for (name, legend, shape, [r, g, b]) in DECISIONS {
            rec.log_static(
                format!("{MARKS}/{name}"),
                &SeriesPoints::new()
                    .with_names([legend])
                    .with_markers([shape])
                    .with_colors([rerun::Color::from_rgb(r, g, b)])
                    .with_marker_sizes([6.0]),
            )?;
        }
        let mut faults = Vec::new();
        for (index, fault) in scenario.faults.faults.iter().enumerate() {
            let name = format!("{index}-{}", fault.kind.name());
            let legend = legend(index, fault);
            if fault.start_s == fault.end_s {
                rec.log_static(
                    format!("{MARKS}/fault/{name}"),
                    &SeriesPoints::new()
                        .with_names([legend.as_str()])
                        .with_markers([MarkerShape::Circle])
                        .with_colors([colour(FAULT)])
                        .with_marker_sizes([9.0]),
                )?;
            } else {
                rec.log_static(
                    format!("{MARKS}/fault/{name}"),
                    &SeriesLines::new()
                        .with_names([legend.as_str()])
                        .with_colors([faded(FAULT, 110)])
                        .with_widths([14.0]),
                )?;
            }
            series(
                &rec,
                &format!("plots/faults/{name}"),
                &[(legend.clone(), [220, 60, 160])],
            )?;
            faults.push(FaultMark {
                index,
                fault: *fault,
                flag: Column::new(format!("plots/faults/{name}")),
                active: false,
                stretch: Vec::new(),
            });
        }
        Ok(Self {
            rec,
            faults,
            watch: FaultWatch::new(&scenario.faults),
            dt_s: 1.0 / scenario.sim.control_rate_hz,
            physics_rate_hz: scenario.sim.physics_rate_hz,
            ticks: 0,
            last: None,
        })
    }

    /// One scored control tick: the truth, the estimate, its error and the command applied.
    pub fn tick(
        &mut self,
        tick: u64,
        t: f64,
        truth: Pose,
        estimate: &Estimate,
        error: [f64; 3],
        applied: &Steering,
    ) -> anyhow::Result<()> {
        self.ticks += 1;
        let error_m = error[0].hypot(error[1]);
        for k in 0..self.faults.len() {
            self.fault_tick(k, tick, t, truth)?;
        }
        if let Some((_, _, error_before_m, before)) = self.last {
            if estimate.divergences > before.divergences {
                self.mark(tick, t, "diverged")?;
                text(
                    &self.rec,
                    "estimate",
                    tick,
                    t,
                    TextLogLevel::WARN,
                    format!(
                        "estimator: divergence declared (NIS persistently out of bounds); position error {error_before_m:.2} m"
                    ),
                )?;
            }
            if estimate.reinitialisations > before.reinitialisations {
                self.mark(tick, t, "reinitialised")?;
                text(
                    &self.rec,
                    "estimate",
                    tick,
                    t,
                    TextLogLevel::WARN,
                    format!(
                        "estimator: re-initialised from the lidar; position error {error_before_m:.2} m before, {error_m:.2} m after"
                    ),
                )?;
            }
        }
        let mut events = Vec::new();
        self.watch
            .record(estimate, error_m, applied, |e| events.push(e));
        for event in events {
            self.recovery(tick, t, event)?;
        }
        self.last = Some((t, truth, error_m, *estimate));
        Ok(())
    }

    /// The end of the run: windows still open are closed at the last tick, and the
    /// waypoint passages are marked at their times.
    pub fn finish(&mut self, outcome: &MissionOutcome) -> anyhow::Result<()> {
        for k in 0..self.faults.len() {
            if self.faults[k].active {
                self.window_edge(k, outcome.ticks, outcome.sim_time_s)?;
            }
        }
        for w in &outcome.waypoints {
            let tick = (w.time_s * self.physics_rate_hz).round() as u64;
            self.mark(tick, w.time_s, "waypoint")?;
            text(
                &self.rec,
                "sim",
                tick,
                w.time_s,
                TextLogLevel::INFO,
                format!(
                    "referee: waypoint {} reached, {:.2} m and {:.1} deg off",
                    w.waypoint, w.position_error_m, w.heading_error_deg
                ),
            )?;
        }
        Ok(())
    }

    /// Sends the fault flags' buffered rows.
    pub fn flush(&mut self) -> anyhow::Result<()> {
        for fault in &mut self.faults {
            fault.flag.flush(&self.rec)?;
        }
        Ok(())
    }

    /// Fault `k` at this tick: its flag, its window's edges, its stretch or its jump.
    fn fault_tick(&mut self, k: usize, tick: u64, t: f64, truth: Pose) -> anyhow::Result<()> {
        let dt_s = self.dt_s;
        let instant = self.faults[k].fault.start_s == self.faults[k].fault.end_s;
        let fault = self.faults[k].fault;
        // An instantaneous fault shows as one tick at 1.
        let active =
            fault.is_active(t) || (instant && fault.starts_in(t - 0.5 * dt_s, t + 0.5 * dt_s));
        self.faults[k]
            .flag
            .push(tick, t, [if active { 1.0 } else { 0.0 }]);
        if active != self.faults[k].active {
            self.faults[k].active = active;
            let what = if active { "starts" } else { "ends" };
            text(
                &self.rec,
                "faults",
                tick,
                t,
                TextLogLevel::WARN,
                format!("fault {} {what}: {fault}", self.faults[k].index),
            )?;
            if active || !instant {
                self.window_edge(k, tick, t)?;
            }
        }
        if instant {
            // A kidnap moves the robot in the physics step it falls in: the jump is from the
            // last tick before it to the first after.
            if let (faults::FaultKind::Kidnap { .. }, Some((last_t, from, _, _))) =
                (fault.kind, self.last)
                && fault.starts_in(last_t, t)
            {
                self.jump(k, from, truth)?;
            }
            return Ok(());
        }
        if active
            && (self.ticks.is_multiple_of(STRETCH_EVERY_TICKS) || self.faults[k].stretch.is_empty())
        {
            self.faults[k].stretch.push(point(truth.x, truth.y));
            self.log_stretch(k, tick, t)?;
        }
        Ok(())
    }

    /// A point of fault `k`'s band (its start or end) on the zero line.
    fn window_edge(&mut self, k: usize, tick: u64, t: f64) -> anyhow::Result<()> {
        let name = format!(
            "{}-{}",
            self.faults[k].index,
            self.faults[k].fault.kind.name()
        );
        set_time(&self.rec, tick, t);
        self.rec
            .log(format!("{MARKS}/fault/{name}"), &Scalars::single(0.0))?;
        Ok(())
    }

    /// The true path fault `k` acted on so far, thick and faint, labelled at its start.
    fn log_stretch(&mut self, k: usize, tick: u64, t: f64) -> anyhow::Result<()> {
        let mark = &self.faults[k];
        set_time(&self.rec, tick, t);
        self.rec.log(
            format!("world/faults/{}-{}", mark.index, mark.fault.kind.name()),
            &LineStrips2D::new([mark.stretch.clone()])
                .with_colors([faded(FAULT, 120)])
                .with_radii([0.9])
                .with_labels([format!("fault {}: {}", mark.index, mark.fault.kind.name())]),
        )?;
        Ok(())
    }

    /// The kidnap of fault `k`: an arrow from where the robot was to where it landed.
    fn jump(&mut self, k: usize, from: Pose, to: Pose) -> anyhow::Result<()> {
        let mark = &self.faults[k];
        self.rec.log(
            format!("world/faults/{}-{}", mark.index, mark.fault.kind.name()),
            &Arrows2D::from_vectors([point(to.x - from.x, to.y - from.y)])
                .with_origins([point(from.x, from.y)])
                .with_colors([colour(FAULT)])
                .with_radii([0.25])
                .with_labels([format!("fault {}: kidnap", mark.index)]),
        )?;
        Ok(())
    }

    /// A decision mark on the zero line.
    fn mark(&self, tick: u64, t: f64, what: &str) -> anyhow::Result<()> {
        set_time(&self.rec, tick, t);
        self.rec
            .log(format!("{MARKS}/{what}"), &Scalars::single(0.0))?;
        Ok(())
    }

    /// A recovery or a relapse of a fault's estimate.
    fn recovery(&self, tick: u64, t: f64, event: RecoveryEvent) -> anyhow::Result<()> {
        let spec = |fault: usize| {
            self.faults
                .iter()
                .find(|m| m.index == fault)
                .map_or_else(String::new, |m| m.fault.to_string())
        };
        let (what, level, line) = match event {
            RecoveryEvent::Recovered { fault, since_s } => (
                "recovered",
                TextLogLevel::INFO,
                format!(
                    "fault {fault} `{}`: the estimate recovered (position error below 1 m since {since_s:.2} s)",
                    spec(fault)
                ),
            ),
            RecoveryEvent::Relapsed { fault, error_m } => (
                "relapsed",
                TextLogLevel::WARN,
                format!(
                    "fault {fault} `{}`: relapse, the position error is {error_m:.2} m again",
                    spec(fault)
                ),
            ),
        };
        self.mark(tick, t, what)?;
        text(&self.rec, "estimate", tick, t, level, line)
    }
}
