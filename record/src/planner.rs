//! The planner's part of the recording: the waypoints with their headings (static) and
//! each path version, coloured by leg, at the tick it was planned.

use ::planner::Path;
use rerun::{Arrows2D, Color, LineStrips2D, Points2D, RecordingStream, TextLogLevel};

use super::columns::point;
use super::world::{WAYPOINT, colour};
use super::{set_time, text};
use runtime::scenario::Scenario;

/// Path sample spacing [m].
const SAMPLE_STEP_M: f64 = 0.5;

/// Leg colours, in turn: muted, so that the path stays behind the truth, the estimate and
/// the fault marks (`world.rs`), and none of them violet (the faults' colour).
const LEG_COLOURS: [[u8; 3]; 6] = [
    [95, 125, 160],
    [95, 150, 105],
    [160, 145, 85],
    [90, 150, 165],
    [160, 115, 95],
    [135, 135, 135],
];

/// Records the planner node's entities.
pub struct PlannerRecorder {
    rec: RecordingStream,
}

impl PlannerRecorder {
    /// Logs the mission's waypoints.
    pub fn new(rec: RecordingStream, scenario: &Scenario) -> anyhow::Result<Self> {
        let waypoints: Vec<_> = scenario
            .mission
            .waypoints
            .iter()
            .map(|w| w.to_pose())
            .collect();
        rec.log_static(
            "world/plan/waypoints",
            &Points2D::new(waypoints.iter().map(|w| point(w.x, w.y)))
                .with_radii([0.4])
                .with_colors([colour(WAYPOINT)])
                .with_labels((1..=waypoints.len()).map(|k| format!("W{k}"))),
        )?;
        rec.log_static(
            "world/plan/waypoint_headings",
            &Arrows2D::from_vectors(
                waypoints
                    .iter()
                    .map(|w| point(4.0 * w.heading.cos(), 4.0 * w.heading.sin())),
            )
            .with_origins(waypoints.iter().map(|w| point(w.x, w.y)))
            .with_colors([colour(WAYPOINT)]),
        )?;
        Ok(Self { rec })
    }

    /// Path `version` (0: the mission path) planned at this tick.
    pub fn path(
        &mut self,
        path: &Path,
        version: u64,
        tick: u64,
        time_s: f64,
    ) -> anyhow::Result<()> {
        let legs = legs(path);
        set_time(&self.rec, tick, time_s);
        self.rec.log(
            "world/plan/path",
            &LineStrips2D::new(legs.iter().map(|(_, strip)| strip.clone()))
                .with_colors(legs.iter().map(|(leg, _)| {
                    let [r, g, b] = LEG_COLOURS[leg % LEG_COLOURS.len()];
                    Color::from_rgb(r, g, b)
                }))
                .with_radii([0.25]),
        )?;
        let what = if version == 0 {
            "planner: mission path".to_owned()
        } else {
            format!("planner: re-plan {version}")
        };
        text(
            &self.rec,
            "planner",
            tick,
            time_s,
            if version == 0 {
                TextLogLevel::INFO
            } else {
                TextLogLevel::WARN
            },
            format!(
                "{what}: {:.1} m, {} segments, {} legs",
                path.length_m(),
                path.segments.len(),
                path.waypoint_s_m.len()
            ),
        )
    }
}

impl super::Recorder for PlannerRecorder {
    fn stream(&self) -> &RecordingStream {
        &self.rec
    }

    /// Paths are logged as they come: nothing is buffered.
    fn flush_columns(&mut self) -> anyhow::Result<()> {
        Ok(())
    }
}

/// The path sampled and cut into legs (start to waypoint 1, waypoint 1 to 2, ...).
fn legs(path: &Path) -> Vec<(usize, Vec<[f32; 2]>)> {
    let mut legs: Vec<(usize, Vec<[f32; 2]>)> = Vec::new();
    let samples = path.sample(SAMPLE_STEP_M);
    let total = path.length_m();
    for (i, pose) in samples.iter().enumerate() {
        let s = (i as f64 * SAMPLE_STEP_M).min(total);
        let leg = path.waypoint_s_m.iter().filter(|w| **w < s).count();
        let p = point(pose.x, pose.y);
        match legs.last_mut() {
            Some((current, strip)) if *current == leg => strip.push(p),
            Some((_, strip)) => {
                // Close the previous leg at the boundary, then start the next one there.
                strip.push(p);
                legs.push((leg, vec![p]));
            }
            None => legs.push((leg, vec![p])),
        }
    }
    legs
}
