//! Behaviour of the filter that the seed got wrong or never had: the wrapped bearing
//! innovation, the Joseph-form covariance staying positive definite, chi-square
//! gating and its counters.

use std::f64::consts::PI;

use estimator::{
    CorrectionOutcome, Ekf, EkfParams, Gate, Landmark, LandmarkObservation, Odometry, jacobian_g,
    jacobian_h, jacobian_v, measurement_model, motion_model,
};
use geometry::{Point, Pose};
use nalgebra::{Matrix2, Matrix3, Vector2, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn diag(a: f64, b: f64, c: f64) -> Matrix3<f64> {
    Matrix3::from_diagonal(&Vector3::new(a, b, c))
}

#[test]
fn regression_bearing_innovation_wrapped() {
    // Robot near (0, 0) heading just under +π (facing -x). A landmark behind-left
    // (at +x, slightly -y): predicted bearing π - 0.002, measured -π + 0.002. The
    // wrapped innovation is +0.004 rad; unwrapped it would be -2π + 0.004.
    let heading = PI - 0.001;
    let landmark_position = Point::new(10.0, -10.0 * 0.003f64.tan());
    let params = EkfParams {
        gate: Gate::Off,
        ..EkfParams::default()
    };
    let mut ekf = Ekf::new(Pose::new(0.0, 0.0, heading), diag(0.1, 0.1, 0.05), params);
    let state = Vector3::new(0.0, 0.0, heading);
    let predicted = measurement_model(&state, landmark_position, 0.0);
    assert!(
        (predicted[1] - (PI - 0.002)).abs() < 1e-9,
        "predicted bearing {}",
        predicted[1]
    );
    let landmark = Landmark {
        id: 0,
        position: landmark_position,
        range_var: 0.01,
        bearing_var: 0.01,
    };
    let observation = LandmarkObservation {
        landmark_id: 0,
        range_m: predicted[0],
        bearing_rad: -PI + 0.002,
    };
    let outcome = ekf.correct(&observation, &landmark);
    let CorrectionOutcome::Accepted { nis, inflated } = outcome else {
        panic!("expected an accepted update, got {outcome:?}");
    };
    assert!(!inflated, "a small NIS is fused as it is");
    let after = ekf.pose();
    let heading_change = geometry::wrap_angle(after.heading - heading);
    assert!(nis < 0.01, "nis {nis}: the innovation was not wrapped");
    assert!(
        heading_change.abs() < 0.005,
        "heading jumped by {heading_change}"
    );
    assert!(
        after.x.abs() < 0.01 && after.y.abs() < 0.01,
        "position jumped to {after:?}"
    );
    // And it moved the heading the right way: measured bearing is 0.004 rad more
    // counter-clockwise than predicted, so the heading estimate decreases.
    assert!(heading_change < 0.0, "{heading_change}");
}

/// A filter the SPD sequence below can drive: the crate's [`Ekf`] or the test's
/// short-form one.
trait Filter {
    fn predict(&mut self, odometry: &Odometry, dt_s: f64);
    fn correct(&mut self, observation: &LandmarkObservation, landmark: &Landmark);
    fn state(&self) -> Vector3<f64>;
    fn covariance(&self) -> Matrix3<f64>;
}

impl Filter for Ekf {
    fn predict(&mut self, odometry: &Odometry, dt_s: f64) {
        Ekf::predict(self, odometry, dt_s);
    }
    fn correct(&mut self, observation: &LandmarkObservation, landmark: &Landmark) {
        Ekf::correct(self, observation, landmark);
    }
    fn state(&self) -> Vector3<f64> {
        let pose = self.pose();
        Vector3::new(pose.x, pose.y, pose.heading)
    }
    fn covariance(&self) -> Matrix3<f64> {
        Ekf::covariance(self)
    }
}

/// The same EKF as the crate's (same models, same validity checks, same
/// symmetrisation), except the covariance update is the short form
/// `P <- (I - K H) P` instead of Joseph's. Written here, independently, as the
/// negative control of the SPD test.
struct ShortFormEkf {
    x: Vector3<f64>,
    p: Matrix3<f64>,
    params: EkfParams,
}

impl Filter for ShortFormEkf {
    fn predict(&mut self, odometry: &Odometry, dt_s: f64) {
        let g = jacobian_g(&self.x, odometry, dt_s);
        let v = jacobian_v(&self.x, dt_s);
        let q = Matrix2::new(self.params.v_var, 0.0, 0.0, self.params.om_var);
        let x = motion_model(&self.x, odometry, dt_s);
        let p = g * self.p * g.transpose() + v * q * v.transpose();
        let p = (p + p.transpose()) * 0.5;
        if x.iter().chain(p.iter()).all(|value| value.is_finite()) {
            self.x = x;
            self.p = p;
        }
    }
    fn correct(&mut self, observation: &LandmarkObservation, landmark: &Landmark) {
        let d = self.params.lidar_offset_m;
        let Some(h) = jacobian_h(&self.x, landmark.position, d) else {
            return;
        };
        let z = measurement_model(&self.x, landmark.position, d);
        let nu = Vector2::new(
            observation.range_m - z[0],
            geometry::wrap_angle(observation.bearing_rad - z[1]),
        );
        let r = Matrix2::new(landmark.range_var, 0.0, 0.0, landmark.bearing_var);
        let s = h * self.p * h.transpose() + r;
        let s = (s + s.transpose()) * 0.5;
        let Some(cholesky) = s.cholesky() else {
            return;
        };
        let k = self.p * h.transpose() * cholesky.inverse();
        let mut x = self.x + k * nu;
        x[2] = geometry::wrap_angle(x[2]);
        let p = (Matrix3::identity() - k * h) * self.p;
        let p = (p + p.transpose()) * 0.5;
        if x.iter().chain(p.iter()).all(|value| value.is_finite()) {
            self.x = x;
            self.p = p;
        }
    }
    fn state(&self) -> Vector3<f64> {
        self.x
    }
    fn covariance(&self) -> Matrix3<f64> {
        self.p
    }
}

const SPD_STEPS: usize = 10_000;

fn spd_params() -> EkfParams {
    EkfParams {
        v_var: 1e-4,
        om_var: 1e-4,
        lidar_offset_m: 0.2,
        gate: Gate::Off,
    }
}

/// Runs the seeded ill-conditioned sequence through `filter`; returns the first
/// step after which its covariance is not exactly symmetric or not positive
/// definite (with what was wrong), `None` if it stayed SPD throughout.
fn first_non_spd_step(filter: &mut impl Filter) -> Option<(usize, String)> {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let landmarks: Vec<Landmark> = (0..6)
        .map(|id| Landmark {
            id,
            position: Point::new(rng.random_range(-20.0..20.0), rng.random_range(-20.0..20.0)),
            // Down to 1e-14 against a prior of 1e4: with these, the short form
            // P = (I - KH)P (even symmetrised) loses definiteness (the negative
            // control below); the Joseph form does not.
            range_var: 10f64.powf(rng.random_range(-14.0..0.0)),
            bearing_var: 10f64.powf(rng.random_range(-14.0..0.0)),
        })
        .collect();
    for step in 0..SPD_STEPS {
        if rng.random_bool(0.5) {
            let odometry = Odometry {
                v_mps: rng.random_range(-2.0..2.0),
                omega_radps: rng.random_range(-1.0..1.0),
            };
            filter.predict(&odometry, rng.random_range(0.0..0.2));
        } else {
            let landmark = &landmarks[rng.random_range(0..landmarks.len())];
            let z = measurement_model(&filter.state(), landmark.position, 0.2);
            let observation = LandmarkObservation {
                landmark_id: landmark.id,
                range_m: (z[0] + rng.random_range(-0.5..0.5)).max(0.0),
                bearing_rad: z[1] + rng.random_range(-0.5..0.5),
            };
            filter.correct(&observation, landmark);
        }
        let p = filter.covariance();
        if p != p.transpose() {
            return Some((step, format!("not symmetric: {p}")));
        }
        if p.cholesky().is_none() {
            return Some((step, format!("not positive definite: {p}")));
        }
    }
    None
}

#[test]
fn joseph_form_keeps_covariance_symmetric_positive_definite() {
    let p0 = diag(1e4, 1e4, 1.0);
    let mut ekf = Ekf::new(Pose::new(0.0, 0.0, 0.0), p0, spd_params());
    if let Some((step, what)) = first_non_spd_step(&mut ekf) {
        panic!("Joseph form, step {step}: {what}");
    }
    let stats = ekf.stats();
    assert!(
        stats.updates > 4_000 && stats.predictions > 4_000,
        "{stats:?}"
    );
}

#[test]
fn regression_joseph_spd_test_fails_for_the_short_form() {
    // Negative control: the same sequence through the short-form update must be
    // caught, else the SPD test above could not tell the two forms apart.
    let mut short = ShortFormEkf {
        x: Vector3::zeros(),
        p: diag(1e4, 1e4, 1.0),
        params: spd_params(),
    };
    let failure = first_non_spd_step(&mut short);
    let Some((step, what)) = failure else {
        panic!(
            "the short form stayed SPD for {SPD_STEPS} steps: the test cannot tell it from Joseph's"
        );
    };
    assert!(
        step < SPD_STEPS / 10,
        "short form failed only at step {step}: {what}"
    );
}

#[test]
fn ten_sigma_outlier_is_gated_by_the_hard_gate_softened_by_default_and_accepted_without_gate() {
    let pose = Pose::new(1.0, 2.0, 0.3);
    let p0 = diag(0.04, 0.04, 0.01);
    let landmark = Landmark {
        id: 3,
        position: Point::new(6.0, 5.0),
        range_var: 0.01,
        bearing_var: 0.0025,
    };
    let state = Vector3::new(pose.x, pose.y, pose.heading);
    let z = measurement_model(&state, landmark.position, 0.0);
    let h = jacobian_h(&state, landmark.position, 0.0).unwrap();
    let s_rr = (h * p0 * h.transpose())[(0, 0)] + landmark.range_var;
    let outlier = LandmarkObservation {
        landmark_id: 3,
        range_m: z[0] + 10.0 * s_rr.sqrt(),
        bearing_rad: z[1],
    };
    let good = LandmarkObservation {
        landmark_id: 3,
        range_m: z[0] + 0.05,
        bearing_rad: z[1] - 0.02,
    };

    let hard = EkfParams {
        gate: Gate::Probability(0.99),
        ..EkfParams::default()
    };
    let mut gated = Ekf::new(pose, p0, hard);
    let outcome = gated.correct(&outlier, &landmark);
    let CorrectionOutcome::Gated { nis } = outcome else {
        panic!("expected gated, got {outcome:?}");
    };
    // Pure range innovation of 10 sigma of S_rr: NIS = 100 / (1 - rho^2) >= 100.
    assert!(nis >= 100.0 - 1e-6, "{nis}");
    assert_eq!(gated.pose(), pose);
    assert_eq!(gated.covariance(), p0);
    assert!(matches!(
        gated.correct(&good, &landmark),
        CorrectionOutcome::Accepted { .. }
    ));
    let stats = gated.stats();
    assert_eq!(
        (stats.gated, stats.updates, stats.rejected_invalid),
        (1, 1, 0)
    );
    assert_eq!(stats.landmark(3).gated, 1);
    assert_eq!(stats.landmark(3).updates, 1);
    assert_eq!(stats.landmark(0).gated, 0);

    let mut open = Ekf::new(
        pose,
        p0,
        EkfParams {
            gate: Gate::Off,
            ..EkfParams::default()
        },
    );
    let outcome = open.correct(&outlier, &landmark);
    let CorrectionOutcome::Accepted { nis: open_nis, .. } = outcome else {
        panic!("expected accepted with the gate off, got {outcome:?}");
    };
    assert!((open_nis - nis).abs() < 1e-9);
    assert!(
        open.pose() != pose,
        "accepting the outlier must move the estimate"
    );
    assert_eq!((open.stats().gated, open.stats().updates), (0, 1));

    // The default soft gate fuses it with S inflated by NIS / 9.21: the estimate moves
    // by 9.21 / NIS of the open filter's step, and the count says it was softened.
    let mut soft = Ekf::new(pose, p0, EkfParams::default());
    let outcome = soft.correct(&outlier, &landmark);
    assert_eq!(
        outcome,
        CorrectionOutcome::Accepted {
            nis,
            inflated: true
        }
    );
    let step = |ekf: &Ekf| Vector3::new(ekf.pose().x - pose.x, ekf.pose().y - pose.y, 0.0);
    let ratio = step(&soft).norm() / step(&open).norm();
    let expected = Gate::default().threshold().unwrap() / nis;
    assert!((ratio - expected).abs() < 1e-6, "{ratio} vs {expected}");
    // Inflating S by f is the update with R' = (f - 1) H P H' + f R: P shrinks less.
    assert!(soft.covariance()[(0, 0)] > open.covariance()[(0, 0)]);
    let stats = soft.stats();
    assert_eq!(
        (stats.updates, stats.inflated, stats.gated),
        (1, 1, 0),
        "{stats:?}"
    );
    assert_eq!(stats.landmark(3).inflated, 1);
    assert!(matches!(
        soft.correct(&good, &landmark),
        CorrectionOutcome::Accepted { .. }
    ));
    assert_eq!((soft.stats().updates, soft.stats().inflated), (2, 1));
}

#[test]
fn prediction_follows_the_unicycle_and_grows_covariance() {
    let mut ekf = Ekf::new(
        Pose::new(0.0, 0.0, PI / 2.0),
        diag(0.0, 0.0, 0.0),
        EkfParams::default(),
    );
    ekf.predict(
        &Odometry {
            v_mps: 2.0,
            omega_radps: 0.5,
        },
        0.1,
    );
    let pose = ekf.pose();
    assert!(
        (pose.x).abs() < 1e-12 && (pose.y - 0.2).abs() < 1e-12,
        "{pose:?}"
    );
    assert!((pose.heading - (PI / 2.0 + 0.05)).abs() < 1e-12);
    // P = V Q V^T with theta = pi/2: var_y = dt^2 v_var, var_heading = dt^2 om_var.
    let p = ekf.covariance();
    assert!((p[(1, 1)] - 0.01 * 0.01).abs() < 1e-15, "{p}");
    assert!((p[(2, 2)] - 0.01 * 0.25).abs() < 1e-15, "{p}");
    assert!(p[(0, 0)].abs() < 1e-15);
    assert_eq!(ekf.stats().predictions, 1);
}
