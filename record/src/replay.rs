//! The recording of `bikeloop replay`, with a layout of its own
//! ([`super::blueprint::replay_blueprint`]): the dataset's landmarks and the true and
//! estimated trajectories; per sample the estimation error with its ±3σ bounds and the
//! NEES with its band; the NIS of the accepted observations (a running mean) against its
//! band under the gate; per landmark, how many observations the gate rejected and inflated
//! so far; and the replay's summary in the text log, with what NEES and NIS say together
//! when they disagree, and each divergence and re-initialisation of the estimator at its
//! sample. The `tick` timeline is the sample index, `sim_time` the dataset's time.

use estimator::{Dataset, ObservationFate, ReplayReport};
use geometry::{Pose, wrap_angle};
use rerun::{Color, LineStrips2D, Points2D, RecordingStream, TextLogLevel};

use super::columns::{Column, Point, point, series};
use super::nis_band::NisBands;
use super::sim::error_styles;
use super::world::{ESTIMATE, TRUTH, colour, faded};

/// Accepted observations in the running mean of `plots/nis`.
pub const NIS_WINDOW: usize = 20;

/// The NEES band: two-sided, this much probability inside (one draw of χ²(3)).
const NEES_BAND: f64 = 0.95;

/// Records a finished replay in bulk.
pub fn record_replay(
    rec: &RecordingStream,
    dataset: &Dataset,
    report: &ReplayReport,
) -> anyhow::Result<()> {
    log_styles(rec, dataset)?;
    record_trajectories(rec, dataset, report)?;
    record_nis(rec, dataset, report)?;
    record_gated(rec, dataset, report)?;
    let t0 = dataset.t_s().first().copied().unwrap_or(0.0);
    super::text(
        rec,
        "replay",
        0,
        t0,
        TextLogLevel::INFO,
        summary_line(report),
    )?;
    if let Some(meaning) = &report.consistency {
        super::text(rec, "replay", 0, t0, TextLogLevel::WARN, meaning.clone())?;
    }
    for event in &report.events {
        super::text(
            rec,
            "replay",
            event.sample as u64,
            event.t,
            TextLogLevel::WARN,
            format!("estimator: {}", event.kind.describe()),
        )?;
    }
    Ok(())
}

fn log_styles(rec: &RecordingStream, dataset: &Dataset) -> anyhow::Result<()> {
    let landmarks = dataset.landmarks();
    rec.log_static(
        "world/landmarks",
        &Points2D::new(landmarks.iter().map(|l| point(l.x, l.y)))
            .with_radii([0.1])
            .with_colors([Color::from_rgb(250, 190, 0)])
            .with_labels((1..=landmarks.len()).map(|j| format!("L{j}"))),
    )?;
    error_series_styles(rec, "plots/")?;
    series(
        rec,
        "plots/nis",
        &[
            (
                format!("NIS (mean of the last {NIS_WINDOW} accepted)"),
                [40, 110, 230],
            ),
            (
                "95% band, lower (under the gate)".to_owned(),
                [230, 200, 80],
            ),
            (
                "95% band, upper (under the gate)".to_owned(),
                [230, 200, 80],
            ),
            ("consistent mean (under the gate)".to_owned(), [40, 160, 40]),
        ],
    )?;
    for j in 1..=landmarks.len() {
        series(
            rec,
            &format!("plots/gated/L{j}"),
            &[
                (format!("L{j} gated so far"), [220, 60, 60]),
                (format!("L{j} inflated so far"), [230, 150, 40]),
            ],
        )?;
    }
    Ok(())
}

const AXES: [&str; 3] = ["x", "y", "heading"];

/// The names and colours of `{prefix}error/*` and `{prefix}nees`.
fn error_series_styles(rec: &RecordingStream, prefix: &str) -> anyhow::Result<()> {
    for (k, axis) in AXES.iter().enumerate() {
        let unit = if k == 2 { "rad" } else { "m" };
        series(
            rec,
            &format!("{prefix}error/{axis}"),
            &error_styles(axis, unit),
        )?;
    }
    series(
        rec,
        &format!("{prefix}nees"),
        &[
            ("NEES", [40, 110, 230]),
            ("χ²(3) 2.5%", [120, 120, 120]),
            ("χ²(3) 97.5%", [120, 120, 120]),
        ],
    )
}

/// Records a tune's scored part: the replay with the tuned noise as [`record_replay`] does
/// (`after`), and the same samples replayed with the baseline noise (`before`) as
/// `plots/before/error/*` and `plots/before/nees`, with both summaries in the log.
pub fn record_tune(
    rec: &RecordingStream,
    dataset: &Dataset,
    before: &ReplayReport,
    after: &ReplayReport,
) -> anyhow::Result<()> {
    record_replay(rec, dataset, after)?;
    error_series_styles(rec, "plots/before/")?;
    record_errors(rec, dataset, before, "plots/before/")?;
    let t0 = dataset.t_s().first().copied().unwrap_or(0.0);
    for (label, report) in [
        ("before (baseline noise)", before),
        ("after (tuned noise)", after),
    ] {
        super::text(
            rec,
            "tune",
            0,
            t0,
            TextLogLevel::INFO,
            format!("tune, {label}: {}", summary_line(report)),
        )?;
    }
    Ok(())
}

/// The world's trajectories, the errors with ±3σ and the NEES, one row per sample.
fn record_trajectories(
    rec: &RecordingStream,
    dataset: &Dataset,
    report: &ReplayReport,
) -> anyhow::Result<()> {
    record_errors(rec, dataset, report, "plots/")?;
    let mut estimate = Column::<Point>::new("world/robot/estimate/position");
    let mut truth = Column::<Point>::new("world/robot/truth/position");
    let mut truth_trail = Vec::new();
    let mut estimate_trail = Vec::new();
    for (k, e) in report.trajectory.iter().enumerate() {
        let tick = k as u64;
        estimate.push(tick, e.t, Point(point(e.x, e.y)));
        estimate_trail.push(point(e.x, e.y));
        if let Some(pose) = dataset.truth(k) {
            truth.push(tick, e.t, Point(point(pose.x, pose.y)));
            truth_trail.push(point(pose.x, pose.y));
        }
    }
    estimate.flush(rec)?;
    truth.flush(rec)?;
    // The whole paths faint, for context: a long dataset's are a tangle. The layout shows the
    // last minutes of positions bright (`blueprint::replay_layout`).
    rec.log_static(
        "world/robot/truth/trail",
        &LineStrips2D::new([truth_trail])
            .with_colors([faded(TRUTH, 35)])
            .with_radii([0.01]),
    )?;
    rec.log_static(
        "world/robot/estimate/trail",
        &LineStrips2D::new([estimate_trail])
            .with_colors([faded(ESTIMATE, 35)])
            .with_radii([0.01]),
    )?;
    for (path, rgba) in [
        ("world/robot/truth/position", TRUTH),
        ("world/robot/estimate/position", ESTIMATE),
    ] {
        rec.log_static(
            path,
            &Points2D::update_fields()
                .with_colors([colour(rgba)])
                .with_radii([0.02]),
        )?;
    }
    Ok(())
}

/// `{prefix}error/{x,y,heading}` (the error, +3σ, −3σ) and `{prefix}nees` (NEES and its
/// band) at every sample with truth.
fn record_errors(
    rec: &RecordingStream,
    dataset: &Dataset,
    report: &ReplayReport,
    prefix: &str,
) -> anyhow::Result<()> {
    let mut error: [Column<[f64; 3]>; 3] = AXES.map(|a| Column::new(format!("{prefix}error/{a}")));
    let mut nees = Column::<[f64; 3]>::new(format!("{prefix}nees"));
    let (nees_low, nees_high) =
        estimator::chi_square::sum_band(3.0, 1, NEES_BAND).unwrap_or((f64::NAN, f64::NAN));
    for (k, e) in report.trajectory.iter().enumerate() {
        let tick = k as u64;
        let Some(pose) = dataset.truth(k) else {
            continue;
        };
        let estimated = e.pose();
        let err = errors(estimated, pose);
        let sigma = [e.var_x, e.var_y, e.var_heading].map(|v| v.max(0.0).sqrt());
        for a in 0..3 {
            error[a].push(tick, e.t, [err[a], 3.0 * sigma[a], -3.0 * sigma[a]]);
        }
        if let Some(value) = estimator::nees(estimated, &e.covariance(), pose) {
            nees.push(tick, e.t, [value, nees_low, nees_high]);
        }
    }
    for error in &mut error {
        error.flush(rec)?;
    }
    nees.flush(rec)
}

/// The running mean of the last [`NIS_WINDOW`] accepted observations' NIS, at each sample
/// that had one, with the band of such a mean under the replay's gate and the mean a
/// consistent filter has there.
fn record_nis(
    rec: &RecordingStream,
    dataset: &Dataset,
    report: &ReplayReport,
) -> anyhow::Result<()> {
    let t = dataset.t_s();
    let mut bands = NisBands::new(report.gate.rejection_threshold());
    let expected = bands.expected_mean();
    let mut column = Column::<[f64; 4]>::new("plots/nis");
    let mut window = std::collections::VecDeque::with_capacity(NIS_WINDOW);
    let accepted = report
        .observations
        .iter()
        .filter(|o| o.fate != ObservationFate::Gated);
    let mut last_sample = None;
    for observation in accepted {
        if window.len() == NIS_WINDOW {
            window.pop_front();
        }
        window.push_back(observation.nis);
        let sample = observation.sample;
        // One row per sample: the last observation of the sample writes it.
        if last_sample == Some(sample) {
            continue;
        }
        last_sample = Some(sample);
        let (low, high) = bands.band(window.len());
        let mean = window.iter().sum::<f64>() / window.len() as f64;
        column.push(sample as u64, t[sample], [mean, low, high, expected]);
    }
    column.flush(rec)
}

/// Per landmark, how many of its observations were gated and inflated up to each sample
/// that had one.
fn record_gated(
    rec: &RecordingStream,
    dataset: &Dataset,
    report: &ReplayReport,
) -> anyhow::Result<()> {
    let t = dataset.t_s();
    let n = dataset.n_landmarks();
    let mut columns: Vec<Column<[f64; 2]>> = (1..=n)
        .map(|j| Column::new(format!("plots/gated/L{j}")))
        .collect();
    let mut counts = vec![[0.0_f64; 2]; n];
    for observation in &report.observations {
        let j = observation.landmark;
        let Some(count) = counts.get_mut(j) else {
            continue;
        };
        match observation.fate {
            ObservationFate::Gated => count[0] += 1.0,
            ObservationFate::Inflated => count[1] += 1.0,
            ObservationFate::Accepted => {}
        }
        columns[j].push(observation.sample as u64, t[observation.sample], *count);
    }
    for column in &mut columns {
        column.flush(rec)?;
    }
    Ok(())
}

/// The replay's figures in one line, for the text log.
fn summary_line(report: &ReplayReport) -> String {
    let figure = |value: Option<f64>, digits: usize| {
        value.map_or_else(|| "n/a".to_owned(), |v| format!("{v:.digits$}"))
    };
    let nis = report.nis_verdict.map_or_else(
        || "NIS n/a".to_owned(),
        |v| {
            format!(
                "NIS {} (mean {:.3}, band [{:.3}, {:.3}] under the gate)",
                v.verdict, v.mean_nis, v.band.0, v.band.1
            )
        },
    );
    format!(
        "replay: {} steps, {} updates ({} inflated), {} gated; RMSE x {} m, y {} m, heading {} rad; NEES mean {}; {nis}; {} re-initialisations",
        report.steps,
        report.updates,
        report.inflated,
        report.gated,
        figure(report.rmse_x_m, 3),
        figure(report.rmse_y_m, 3),
        figure(report.rmse_heading_rad, 3),
        figure(report.nees_mean, 2),
        report.reinitialisations,
    )
}

fn errors(estimate: Pose, truth: Pose) -> [f64; 3] {
    [
        estimate.x - truth.x,
        estimate.y - truth.y,
        wrap_angle(estimate.heading - truth.heading),
    ]
}
