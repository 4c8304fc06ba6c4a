//! The recording of `bikeloop replay`: the dataset's landmarks, the true and estimated
//! trajectories, and the estimation error with its ±3σ bounds, one row per sample. The
//! `tick` timeline is the sample index; `sim_time` the dataset's time.

use estimator::{Dataset, ReplayReport};
use geometry::{Pose, wrap_angle};
use rerun::{Color, LineStrips2D, Points2D, RecordingStream};

use super::columns::{Column, Point, point, series};
use super::sim::error_styles;

/// Records a finished replay in bulk.
pub fn record_replay(
    rec: &RecordingStream,
    dataset: &Dataset,
    report: &ReplayReport,
) -> anyhow::Result<()> {
    let landmarks = dataset.landmarks();
    rec.log_static(
        "world/landmarks",
        &Points2D::new(landmarks.iter().map(|l| point(l.x, l.y)))
            .with_radii([0.1])
            .with_colors([Color::from_rgb(250, 190, 0)])
            .with_labels((1..=landmarks.len()).map(|j| format!("L{j}"))),
    )?;
    let axes = ["x", "y", "heading"];
    for (k, axis) in axes.iter().enumerate() {
        let unit = if k == 2 { "rad" } else { "m" };
        series(
            rec,
            &format!("plots/error/{axis}"),
            &error_styles(axis, unit),
        )?;
    }
    let mut estimate = Column::<Point>::new("world/robot/estimate/position");
    let mut truth = Column::<Point>::new("world/robot/truth/position");
    // Per axis: the error, +3σ, −3σ.
    let mut error: [Column<[f64; 3]>; 3] = axes.map(|a| Column::new(format!("plots/error/{a}")));
    let mut truth_trail = Vec::new();
    let mut estimate_trail = Vec::new();
    for (k, e) in report.trajectory.iter().enumerate() {
        let tick = k as u64;
        estimate.push(tick, e.t, Point(point(e.x, e.y)));
        estimate_trail.push(point(e.x, e.y));
        if let Some(pose) = dataset.truth(k) {
            truth.push(tick, e.t, Point(point(pose.x, pose.y)));
            truth_trail.push(point(pose.x, pose.y));
            let err = errors(Pose::new(e.x, e.y, e.heading), pose);
            let sigma = [e.var_x, e.var_y, e.var_heading].map(|v| v.max(0.0).sqrt());
            for a in 0..3 {
                error[a].push(tick, e.t, [err[a], 3.0 * sigma[a], -3.0 * sigma[a]]);
            }
        }
    }
    estimate.flush(rec)?;
    truth.flush(rec)?;
    for error in &mut error {
        error.flush(rec)?;
    }
    rec.log_static(
        "world/robot/truth/trail",
        &LineStrips2D::new([truth_trail]).with_colors([Color::from_rgb(30, 30, 30)]),
    )?;
    rec.log_static(
        "world/robot/estimate/trail",
        &LineStrips2D::new([estimate_trail]).with_colors([Color::from_rgb(40, 110, 230)]),
    )?;
    Ok(())
}

fn errors(estimate: Pose, truth: Pose) -> [f64; 3] {
    [
        estimate.x - truth.x,
        estimate.y - truth.y,
        wrap_angle(estimate.heading - truth.heading),
    ]
}
