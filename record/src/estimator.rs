//! The estimator's part of the recording: the estimated pose with its trail and its 3σ
//! covariance ellipse, the landmark observations of each scan (accepted, inflated by the
//! soft gate, gated, invalid, each in its colour) drawn from the estimated sensor, the NIS
//! of each scan with its χ² bounds, the observations inflated, gated and refused so far,
//! and the odometry-scale state with its ±3σ. Gated observations are also text-logged.

use estimator::CorrectionOutcome;
use geometry::Pose;
use rerun::{LineStrips2D, Points2D, RecordingStream, TextLogLevel};

use super::Recorder as _;
use super::columns::{Arrow, Column, Point, Strips, point, series};
use super::nis_band::NisBands;
use super::sim::heading_arrow;
use super::world::{ACCEPTED, ESTIMATE, GATED, INFLATED, INVALID, colour, faded};
use super::{FlushClock, text};
use runtime::node::{Corrections, Estimate};
use runtime::scenario::Scenario;

/// Control ticks between trail updates (1 s at 50 Hz).
const TRAIL_EVERY_TICKS: u64 = 50;
/// Points on the covariance ellipse.
const ELLIPSE_POINTS: usize = 36;

/// Records the estimator node's entities.
pub struct EstimatorRecorder {
    rec: RecordingStream,
    lidar_offset_m: f64,
    /// Landmarks on the map (ids 1..=n).
    n_landmarks: usize,
    flush: FlushClock,
    position: Column<Point>,
    heading: Column<Arrow>,
    covariance: Column<Strips>,
    accepted: Column<Strips>,
    inflated: Column<Strips>,
    gated: Column<Strips>,
    invalid: Column<Strips>,
    /// Inflated, gated and refused so far, at each scan.
    counts: Column<[f64; 3]>,
    /// The odometry scale, +3σ, −3σ.
    scale: Column<[f64; 3]>,
    /// The estimated path so far, a stretch per re-initialisation (the estimate jumps).
    trail: Vec<Vec<[f32; 2]>>,
    trail_rows: Column<Strips>,
    reinitialisations: u64,
    /// The scan's mean NIS, the band's lower and upper bound.
    nis: Column<[f64; 3]>,
    /// The band of a scan's mean NIS under the scenario's gate.
    nis_bands: NisBands,
}

impl EstimatorRecorder {
    /// Logs the styles of the estimator's entities.
    pub fn new(rec: RecordingStream, scenario: &Scenario) -> anyhow::Result<Self> {
        for (path, rgba, radius) in [
            ("world/robot/estimate/covariance", ESTIMATE, 0.05),
            ("world/lidar/accepted", ACCEPTED, 0.06),
            ("world/lidar/inflated", INFLATED, 0.08),
            ("world/lidar/gated", GATED, 0.08),
            ("world/lidar/invalid", INVALID, 0.08),
        ] {
            rec.log_static(
                path,
                &LineStrips2D::update_fields()
                    .with_colors([colour(rgba)])
                    .with_radii([radius]),
            )?;
        }
        rec.log_static(
            "world/robot/estimate/trail",
            &LineStrips2D::update_fields()
                .with_colors([faded(ESTIMATE, 230)])
                .with_radii([0.12]),
        )?;
        rec.log_static(
            "world/robot/estimate/position",
            &Points2D::update_fields()
                .with_colors([colour(ESTIMATE)])
                .with_radii([0.35]),
        )?;
        series(
            &rec,
            "plots/observations",
            &[
                ("inflated so far (soft gate)", [0, 215, 215]),
                ("gated so far", [255, 90, 40]),
                ("refused so far", [160, 60, 200]),
            ],
        )?;
        series(
            &rec,
            "plots/odometry_scale",
            &[
                ("odometry scale", [70, 150, 255]),
                ("+3σ", [120, 120, 120]),
                ("-3σ", [120, 120, 120]),
            ],
        )?;
        series(
            &rec,
            "plots/nis",
            &[
                ("NIS (mean of the scan)", [40, 110, 230]),
                ("95% band, lower (under the gate)", [230, 200, 80]),
                ("95% band, upper (under the gate)", [230, 200, 80]),
            ],
        )?;
        Ok(Self {
            rec,
            lidar_offset_m: scenario.sim.lidar.offset_m,
            n_landmarks: scenario.sim.landmarks.len(),
            flush: FlushClock::default(),
            position: Column::new("world/robot/estimate/position"),
            heading: Column::new("world/robot/estimate/heading"),
            covariance: Column::new("world/robot/estimate/covariance"),
            accepted: Column::new("world/lidar/accepted"),
            inflated: Column::new("world/lidar/inflated"),
            gated: Column::new("world/lidar/gated"),
            invalid: Column::new("world/lidar/invalid"),
            counts: Column::new("plots/observations"),
            scale: Column::new("plots/odometry_scale"),
            trail: Vec::new(),
            trail_rows: Column::new("world/robot/estimate/trail"),
            reinitialisations: 0,
            nis: Column::new("plots/nis"),
            nis_bands: NisBands::new(scenario.estimator.gate.rejection_threshold()),
        })
    }

    /// One control tick: the estimate and what its corrections did (on scan ticks, each
    /// observation; the odometry-scale state).
    pub fn tick(
        &mut self,
        estimate: &Estimate,
        corrections: Corrections<'_>,
    ) -> anyhow::Result<()> {
        let (tick, t) = (estimate.tick, estimate.time_s);
        if self.flush.count() == 0 {
            text(
                &self.rec,
                "estimator",
                tick,
                t,
                TextLogLevel::INFO,
                "estimator: EKF started at the mission start",
            )?;
        }
        let pose = estimate.pose;
        self.position.push(tick, t, Point(point(pose.x, pose.y)));
        if self
            .flush
            .count()
            .is_multiple_of(super::GEOMETRY_EVERY_TICKS)
        {
            self.heading.push(tick, t, heading_arrow(pose, 2.0));
            self.covariance
                .push(tick, t, Strips(ellipse_3sigma(pose, &estimate.covariance)));
            if let Some((scale, sigma)) = corrections.odometry_scale {
                self.scale
                    .push(tick, t, [scale, scale + 3.0 * sigma, scale - 3.0 * sigma]);
            }
        }
        self.trail_tick(estimate);
        if let Some(corrections) = corrections.scan {
            let sensor = pose.transform_point(geometry::Point::new(self.lidar_offset_m, 0.0));
            let mut rays: [Vec<Vec<[f32; 2]>>; 4] = Default::default();
            let mut nis_accepted = Vec::new();
            for (observation, outcome) in corrections {
                let angle = pose.heading + observation.bearing_rad;
                let ray = vec![
                    point(sensor.x, sensor.y),
                    point(
                        sensor.x + observation.range_m * angle.cos(),
                        sensor.y + observation.range_m * angle.sin(),
                    ),
                ];
                let warning = match outcome {
                    CorrectionOutcome::Accepted { nis, inflated } => {
                        nis_accepted.push(*nis);
                        rays[usize::from(*inflated)].push(ray);
                        None
                    }
                    CorrectionOutcome::Gated { nis } => {
                        rays[2].push(ray);
                        Some(format!(
                            "estimator: gated L{} (NIS {nis:.1}; range {:.2} m, bearing {:.1} deg)",
                            observation.landmark_id,
                            observation.range_m,
                            observation.bearing_rad.to_degrees()
                        ))
                    }
                    CorrectionOutcome::Invalid => {
                        rays[3].push(ray);
                        let known = (1..=self.n_landmarks).contains(&observation.landmark_id);
                        Some(format!(
                            "estimator: refused an observation of L{}{}",
                            observation.landmark_id,
                            if known { "" } else { " (not on the map)" }
                        ))
                    }
                };
                if let Some(warning) = warning {
                    text(&self.rec, "estimator", tick, t, TextLogLevel::WARN, warning)?;
                }
            }
            let [accepted, inflated, gated, invalid] = rays;
            self.accepted.push(tick, t, Strips(accepted));
            self.inflated.push(tick, t, Strips(inflated));
            self.gated.push(tick, t, Strips(gated));
            self.invalid.push(tick, t, Strips(invalid));
            self.counts.push(
                tick,
                t,
                [
                    estimate.inflated as f64,
                    estimate.gated as f64,
                    estimate.rejected_invalid as f64,
                ],
            );
            if !nis_accepted.is_empty() {
                let count = nis_accepted.len();
                let mean = nis_accepted.iter().sum::<f64>() / count as f64;
                let (lower, upper) = self.nis_bands.band(count);
                self.nis.push(tick, t, [mean, lower, upper]);
            }
        }
        if self.flush.tick() {
            self.flush_columns()?;
        }
        Ok(())
    }
}

impl EstimatorRecorder {
    /// The estimated path, once a second; a re-initialisation starts a new stretch (the
    /// estimate jumps there: it is not a path the robot drove).
    fn trail_tick(&mut self, estimate: &Estimate) {
        let (tick, t, pose) = (estimate.tick, estimate.time_s, estimate.pose);
        let jumped = estimate.reinitialisations > self.reinitialisations;
        self.reinitialisations = estimate.reinitialisations;
        if jumped || self.trail.is_empty() {
            self.trail.push(Vec::new());
        }
        if !(jumped || self.flush.count().is_multiple_of(TRAIL_EVERY_TICKS)) {
            return;
        }
        if let Some(stretch) = self.trail.last_mut() {
            stretch.push(point(pose.x, pose.y));
        }
        let stretches = self.trail.iter().filter(|s| s.len() > 1).cloned();
        self.trail_rows.push(tick, t, Strips(stretches.collect()));
    }
}

impl super::Recorder for EstimatorRecorder {
    fn stream(&self) -> &RecordingStream {
        &self.rec
    }

    fn flush_columns(&mut self) -> anyhow::Result<()> {
        let rec = &self.rec;
        self.position.flush(rec)?;
        self.heading.flush(rec)?;
        self.covariance.flush(rec)?;
        self.accepted.flush(rec)?;
        self.inflated.flush(rec)?;
        self.gated.flush(rec)?;
        self.invalid.flush(rec)?;
        self.counts.flush(rec)?;
        self.scale.flush(rec)?;
        self.trail_rows.flush(rec)?;
        self.nis.flush(rec)
    }
}

/// The 3σ ellipse of the position block of a row-major (x, y, heading) covariance, as a
/// closed line strip around the estimate. Empty when the block is not a covariance.
pub fn ellipse_3sigma(pose: Pose, covariance: &[f64; 9]) -> Vec<Vec<[f32; 2]>> {
    let (a, b, d) = (covariance[0], covariance[1], covariance[4]);
    // Eigen-decomposition of [[a, b], [b, d]].
    let mean = 0.5 * (a + d);
    let radius = (0.25 * (a - d) * (a - d) + b * b).sqrt();
    let (l1, l2) = (mean + radius, mean - radius);
    if !(l1.is_finite() && l2 >= 0.0) {
        return Vec::new();
    }
    let phi = 0.5 * (2.0 * b).atan2(a - d);
    let (s1, s2) = (3.0 * l1.sqrt(), 3.0 * l2.sqrt());
    let strip = (0..=ELLIPSE_POINTS)
        .map(|k| {
            let theta = std::f64::consts::TAU * k as f64 / ELLIPSE_POINTS as f64;
            let (u, v) = (s1 * theta.cos(), s2 * theta.sin());
            point(
                pose.x + u * phi.cos() - v * phi.sin(),
                pose.y + u * phi.sin() + v * phi.cos(),
            )
        })
        .collect();
    vec![strip]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_ellipse_of_a_diagonal_covariance_has_3_sigma_half_axes() {
        let pose = Pose::new(10.0, 20.0, 0.3);
        let strips = ellipse_3sigma(pose, &[4.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.1]);
        let strip = &strips[0];
        // θ = 0 lies on the major axis (σx = 2): 6 m along x; θ = 90° on the minor: 3 m.
        assert!((strip[0][0] - 16.0).abs() < 1e-4 && (strip[0][1] - 20.0).abs() < 1e-4);
        let quarter = strip[ELLIPSE_POINTS / 4];
        assert!((quarter[0] - 10.0).abs() < 1e-4 && (quarter[1] - 23.0).abs() < 1e-4);
    }

    #[test]
    fn a_correlated_covariance_tilts_the_ellipse_by_45_degrees() {
        // [[2, 1], [1, 2]]: eigenvalues 3 and 1, major axis along (1, 1).
        let strips = ellipse_3sigma(
            Pose::new(0.0, 0.0, 0.0),
            &[2.0, 1.0, 0.0, 1.0, 2.0, 0.0, 0.0, 0.0, 1.0],
        );
        let p = strips[0][0];
        let major = 3.0 * 3.0_f32.sqrt() / 2.0_f32.sqrt();
        assert!(
            (p[0] - major).abs() < 1e-4 && (p[1] - major).abs() < 1e-4,
            "{p:?}"
        );
    }

    #[test]
    fn a_negative_or_nan_covariance_draws_nothing() {
        let pose = Pose::new(0.0, 0.0, 0.0);
        assert!(ellipse_3sigma(pose, &[-1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]).is_empty());
        assert!(ellipse_3sigma(pose, &[f64::NAN; 9]).is_empty());
    }
}
