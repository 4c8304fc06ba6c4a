//! The analytic Jacobians G, V and H against central finite differences of the
//! model functions, with and without a lidar offset, at several poses including
//! headings next to ±π (where the bearing difference must be wrapped).

use std::f64::consts::PI;

use estimator::{Odometry, jacobian_g, jacobian_h, jacobian_v, measurement_model, motion_model};
use geometry::{Point, wrap_angle};
use nalgebra::{Vector2, Vector3};

const STEP: f64 = 1e-6;
const TOL: f64 = 1e-6;

fn poses() -> Vec<Vector3<f64>> {
    vec![
        Vector3::new(0.0, 0.0, 0.0),
        Vector3::new(1.5, -2.0, 0.7),
        Vector3::new(-3.0, 4.0, -2.2),
        Vector3::new(2.0, 1.0, PI - 1e-4),
        Vector3::new(2.0, 1.0, -PI + 1e-4),
        Vector3::new(-1.0, -1.0, PI),
    ]
}

/// State difference with the heading component wrapped.
fn state_diff(a: &Vector3<f64>, b: &Vector3<f64>) -> Vector3<f64> {
    Vector3::new(a[0] - b[0], a[1] - b[1], wrap_angle(a[2] - b[2]))
}

fn measurement_diff(a: &Vector2<f64>, b: &Vector2<f64>) -> Vector2<f64> {
    Vector2::new(a[0] - b[0], wrap_angle(a[1] - b[1]))
}

#[test]
fn jacobian_g_matches_finite_differences() {
    let odometry = Odometry {
        v_mps: 1.3,
        omega_radps: -0.4,
    };
    let dt = 0.1;
    for state in poses() {
        let g = jacobian_g(&state, &odometry, dt);
        for i in 0..3 {
            let mut e = Vector3::zeros();
            e[i] = STEP;
            let column = state_diff(
                &motion_model(&(state + e), &odometry, dt),
                &motion_model(&(state - e), &odometry, dt),
            ) / (2.0 * STEP);
            for row in 0..3 {
                assert!(
                    (g[(row, i)] - column[row]).abs() < TOL,
                    "G[{row},{i}] at {state:?}: analytic {} numeric {}",
                    g[(row, i)],
                    column[row]
                );
            }
        }
    }
}

#[test]
fn jacobian_v_matches_finite_differences() {
    let dt = 0.2;
    for state in poses() {
        let v = jacobian_v(&state, dt);
        let u = [0.8, 0.3];
        for i in 0..2 {
            let mut plus = u;
            let mut minus = u;
            plus[i] += STEP;
            minus[i] -= STEP;
            let f = |u: [f64; 2]| {
                motion_model(
                    &state,
                    &Odometry {
                        v_mps: u[0],
                        omega_radps: u[1],
                    },
                    dt,
                )
            };
            let column = state_diff(&f(plus), &f(minus)) / (2.0 * STEP);
            for row in 0..3 {
                assert!(
                    (v[(row, i)] - column[row]).abs() < TOL,
                    "V[{row},{i}] at {state:?}: analytic {} numeric {}",
                    v[(row, i)],
                    column[row]
                );
            }
        }
    }
}

#[test]
fn jacobian_h_matches_finite_differences_with_and_without_offset() {
    let landmarks = [
        Point::new(5.0, 3.0),
        Point::new(-4.0, -6.0),
        Point::new(10.0, 1.0 + 1e-3),
    ];
    for d in [0.0, 0.3] {
        for state in poses() {
            for landmark in landmarks {
                let h = jacobian_h(&state, landmark, d).expect("defined away from the landmark");
                for i in 0..3 {
                    let mut e = Vector3::zeros();
                    e[i] = STEP;
                    let column = measurement_diff(
                        &measurement_model(&(state + e), landmark, d),
                        &measurement_model(&(state - e), landmark, d),
                    ) / (2.0 * STEP);
                    for row in 0..2 {
                        assert!(
                            (h[(row, i)] - column[row]).abs() < TOL,
                            "H[{row},{i}] d={d} at {state:?} landmark {landmark:?}: analytic {} numeric {}",
                            h[(row, i)],
                            column[row]
                        );
                    }
                }
            }
        }
    }
}

#[test]
fn jacobian_h_offset_terms_are_not_trivial() {
    // With d = 0 the heading column is [0, -1]; with d = 0.3 it must differ, so the
    // finite-difference test above really exercises the offset terms.
    let state = Vector3::new(1.0, 2.0, 0.4);
    let landmark = Point::new(4.0, 6.0);
    let h0 = jacobian_h(&state, landmark, 0.0).unwrap();
    let hd = jacobian_h(&state, landmark, 0.3).unwrap();
    assert_eq!(h0[(0, 2)], 0.0);
    assert_eq!(h0[(1, 2)], -1.0);
    assert!(
        (hd[(0, 2)]).abs() > 1e-3 && (hd[(1, 2)] + 1.0).abs() > 1e-3,
        "{hd}"
    );
}
