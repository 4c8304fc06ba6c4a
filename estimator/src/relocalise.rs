//! Global re-initialisation of the pose from one scan of range-bearing observations
//! of known landmarks: [`relocalise`] and its result [`Relocalisation`].
//!
//! It deliberately does not decide *when* to relocalise (that is
//! [`crate::divergence::DivergenceMonitor`]) nor touch the filter (the caller hands
//! the result to [`crate::ekf::Ekf::reinitialise`]); it has no prior: the old,
//! diverged estimate is not used.
//!
//! # Method
//!
//! Known correspondences (the observation's landmark id). Measurement model as in
//! [`crate::ekf`]: `h(x) = [ |l - s|, wrap(atan2(l - s) - θ) ]` with the lidar at
//! `s = (x + d cos θ, y + d sin θ)`.
//!
//! 1. **Candidates by trilateration.** For every pair of observations `i, j` of
//!    landmarks at different positions, the sensor lies on both range circles
//!    `|s - l_i| = r_i`, `|s - l_j| = r_j`. With `D = |l_j - l_i|`,
//!    `a = (r_i² - r_j² + D²) / (2D)`, `h² = r_i² - a²`, the intersections are
//!    `s = l_i + a e ± h e⊥` (`e` the unit vector from `l_i` to `l_j`); when noise makes
//!    the circles miss (`h² < 0`), `h = 0` is used (the closest point). Given `s`,
//!    each observation gives the heading `θ_k = wrap(atan2(l_k - s) - b_k)`; their
//!    circular mean weighted by `1 / bearing_var` is the candidate heading, and the
//!    robot centre is `s - d (cos θ, sin θ)`. This is the classic two-circle
//!    trilateration with bearing disambiguation (landmark-based localisation as in
//!    Siegwart, Nourbakhsh & Scaramuzza, *Introduction to Autonomous Mobile Robots*,
//!    2nd ed., MIT Press 2011, ch. 5).
//! 2. **Refinement by Gauss-Newton** on the weighted least squares over all
//!    observations, from every candidate (Nocedal & Wright, *Numerical Optimization*,
//!    2nd ed., Springer 2006, sec. 10.3):
//!    ```text
//!    residual  e_k = [ r_k - r̂_k,  wrap(b_k - b̂_k) ],   W_k = diag(1/range_var, 1/bearing_var)
//!    cost      c(x) = Σ e_kᵀ W_k e_k
//!    step      δ = (Σ H_kᵀ W_k H_k)⁻¹ Σ H_kᵀ W_k e_k,   x ← x + δ (θ wrapped)
//!    ```
//!    with `H_k` = [`crate::ekf::jacobian_h`]. The refined candidate of least cost wins
//!    (the bearings break the mirror ambiguity of each pair).
//! 3. **Covariance** `(Σ H_kᵀ W_k H_k)⁻¹` at the solution (the Cramér-Rao / Laplace
//!    approximation of the least-squares estimate).
//!
//! `None` when fewer than two distinct landmark positions are usable, or when the
//! information matrix is singular or ill-conditioned (reciprocal condition number
//! below 1e-12) at the solution.

use geometry::{Point, Pose, wrap_angle};
use nalgebra::{Matrix2, Matrix3, Vector2, Vector3};

use crate::ekf::{Landmark, LandmarkObservation, jacobian_h, measurement_model};

/// A pose recovered from one scan.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Relocalisation {
    /// The least-squares pose (heading in (-π, π]).
    pub pose: Pose,
    /// Its covariance `(Jᵀ R⁻¹ J)⁻¹`, order `[x, y, θ]`.
    pub covariance: Matrix3<f64>,
    /// Weighted sum of squared residuals at the pose; for correct data about
    /// χ²(2n - 3) with `n` observations (a caller may reject a large one).
    pub cost: f64,
    /// Observations used.
    pub n_observations: usize,
}

impl Relocalisation {
    /// Whether the residual cost is plausible for correct data: at most the `probability`
    /// quantile of χ²(2n - 3). A fix from a misassociated or corrupted scan has a large
    /// cost and fails; with fewer than 2 observations (no dof left) it is never plausible.
    pub fn is_plausible(&self, probability: f64) -> bool {
        let dof = 2.0 * self.n_observations as f64 - 3.0;
        crate::chi_square::quantile(dof, probability).is_some_and(|limit| self.cost <= limit)
    }
}

/// Solves for the pose from `observations` of `landmarks` (matched by id) seen by a
/// lidar `lidar_offset_m` ahead of the robot centre; see the module doc.
///
/// Observations with no landmark of their id, non-finite or non-positive ranges, or
/// landmarks with non-positive variances are skipped.
pub fn relocalise(
    observations: &[LandmarkObservation],
    landmarks: &[Landmark],
    lidar_offset_m: f64,
) -> Option<Relocalisation> {
    let matched = usable_pairs(observations, landmarks);
    if !lidar_offset_m.is_finite() || !has_two_distinct_positions(&matched) {
        return None;
    }
    let best = candidates(&matched, lidar_offset_m)
        .into_iter()
        .filter_map(|start| gauss_newton(start, &matched, lidar_offset_m))
        .filter_map(|state| cost(&state, &matched, lidar_offset_m).map(|c| (state, c)))
        .min_by(|a, b| a.1.total_cmp(&b.1))?;
    let (state, cost) = best;
    let (information, _) = normal_equations(&state, &matched, lidar_offset_m)?;
    let covariance = covariance_from_information(&information)?;
    Some(Relocalisation {
        pose: Pose::new(state[0], state[1], wrap_angle(state[2])),
        covariance,
        cost,
        n_observations: matched.len(),
    })
}

/// One observation with the landmark it is of.
type Matched = (LandmarkObservation, Landmark);

const GAUSS_NEWTON_ITERATIONS: usize = 30;
const STEP_TOLERANCE: f64 = 1e-12;
const MIN_RECIPROCAL_CONDITION: f64 = 1e-12;

fn usable_pairs(observations: &[LandmarkObservation], landmarks: &[Landmark]) -> Vec<Matched> {
    observations
        .iter()
        .filter(|o| o.range_m.is_finite() && o.range_m > 0.0 && o.bearing_rad.is_finite())
        .filter_map(|o| {
            landmarks
                .iter()
                .find(|l| l.id == o.landmark_id)
                .filter(|l| {
                    l.position.is_finite()
                        && l.range_var.is_finite()
                        && l.bearing_var.is_finite()
                        && l.range_var > 0.0
                        && l.bearing_var > 0.0
                })
                .map(|l| (*o, *l))
        })
        .collect()
}

fn has_two_distinct_positions(matched: &[Matched]) -> bool {
    matched.iter().any(|(_, a)| {
        matched
            .iter()
            .any(|(_, b)| a.position.distance_to(b.position) > 0.0)
    })
}

/// Step 1: trilaterated sensor positions of every pair, each with its mean heading,
/// as robot-centre states.
fn candidates(matched: &[Matched], lidar_offset_m: f64) -> Vec<Vector3<f64>> {
    let mut out = Vec::new();
    for (i, (oi, li)) in matched.iter().enumerate() {
        for (oj, lj) in &matched[i + 1..] {
            for sensor in circle_intersections(li.position, oi.range_m, lj.position, oj.range_m) {
                let Some(heading) = mean_heading(sensor, matched) else {
                    continue;
                };
                let (sin, cos) = heading.sin_cos();
                out.push(Vector3::new(
                    sensor.x - lidar_offset_m * cos,
                    sensor.y - lidar_offset_m * sin,
                    heading,
                ));
            }
        }
    }
    out
}

/// The (one or two) points at distance `r1` from `c1` and `r2` from `c2`; the closest
/// point on the centre line when the circles miss; none for coincident centres.
fn circle_intersections(c1: Point, r1: f64, c2: Point, r2: f64) -> Vec<Point> {
    let (ex, ey) = (c2.x - c1.x, c2.y - c1.y);
    let distance = ex.hypot(ey);
    if distance.is_nan() || distance <= 0.0 {
        return Vec::new();
    }
    let (ux, uy) = (ex / distance, ey / distance);
    let a = (r1 * r1 - r2 * r2 + distance * distance) / (2.0 * distance);
    let h = (r1 * r1 - a * a).max(0.0).sqrt();
    let foot = Point::new(c1.x + a * ux, c1.y + a * uy);
    let first = Point::new(foot.x - h * uy, foot.y + h * ux);
    if h > 0.0 {
        vec![first, Point::new(foot.x + h * uy, foot.y - h * ux)]
    } else {
        vec![first]
    }
}

/// Circular mean of `atan2(l - s) - b` over all observations, weighted by
/// `1 / bearing_var`; `None` when the directions cancel out.
fn mean_heading(sensor: Point, matched: &[Matched]) -> Option<f64> {
    let (mut sum_sin, mut sum_cos) = (0.0, 0.0);
    for (o, l) in matched {
        let heading = wrap_angle(sensor.bearing_to(l.position) - o.bearing_rad);
        let weight = 1.0 / l.bearing_var;
        sum_sin += weight * heading.sin();
        sum_cos += weight * heading.cos();
    }
    (sum_sin.hypot(sum_cos) > 0.0).then(|| sum_sin.atan2(sum_cos))
}

/// Step 2: Gauss-Newton from `start`; `None` if a step cannot be taken.
fn gauss_newton(start: Vector3<f64>, matched: &[Matched], d: f64) -> Option<Vector3<f64>> {
    let mut state = start;
    for _ in 0..GAUSS_NEWTON_ITERATIONS {
        let (information, gradient) = normal_equations(&state, matched, d)?;
        let step = information.cholesky()?.solve(&gradient);
        if !step.iter().all(|v| v.is_finite()) {
            return None;
        }
        state += step;
        state[2] = wrap_angle(state[2]);
        if step.norm() < STEP_TOLERANCE {
            break;
        }
    }
    Some(state)
}

/// `(Σ Hᵀ W H, Σ Hᵀ W e)` at `state`; `None` if some `H` is undefined.
fn normal_equations(
    state: &Vector3<f64>,
    matched: &[Matched],
    d: f64,
) -> Option<(Matrix3<f64>, Vector3<f64>)> {
    let mut information = Matrix3::zeros();
    let mut gradient = Vector3::zeros();
    for (o, l) in matched {
        let h = jacobian_h(state, l.position, d)?;
        let w = weight(l);
        let e = residual(state, o, l, d);
        information += h.transpose() * w * h;
        gradient += h.transpose() * w * e;
    }
    Some((information, gradient))
}

/// The weighted sum of squared residuals `Σ eᵀ W e`; `None` if not finite.
fn cost(state: &Vector3<f64>, matched: &[Matched], d: f64) -> Option<f64> {
    let total: f64 = matched
        .iter()
        .map(|(o, l)| {
            let e = residual(state, o, l, d);
            (e.transpose() * weight(l) * e)[0]
        })
        .sum();
    total.is_finite().then_some(total)
}

fn residual(state: &Vector3<f64>, o: &LandmarkObservation, l: &Landmark, d: f64) -> Vector2<f64> {
    let predicted = measurement_model(state, l.position, d);
    Vector2::new(
        o.range_m - predicted[0],
        wrap_angle(o.bearing_rad - predicted[1]),
    )
}

fn weight(l: &Landmark) -> Matrix2<f64> {
    Matrix2::new(1.0 / l.range_var, 0.0, 0.0, 1.0 / l.bearing_var)
}

/// Step 3: `information⁻¹`, refused when singular or ill-conditioned.
fn covariance_from_information(information: &Matrix3<f64>) -> Option<Matrix3<f64>> {
    let symmetric = (information + information.transpose()) * 0.5;
    let eigenvalues = symmetric.symmetric_eigenvalues();
    let (min, max) = (eigenvalues.min(), eigenvalues.max());
    if !(min > 0.0 && max.is_finite() && min / max >= MIN_RECIPROCAL_CONDITION) {
        return None;
    }
    let covariance = symmetric.cholesky()?.inverse();
    let covariance = (covariance + covariance.transpose()) * 0.5;
    covariance
        .iter()
        .all(|v| v.is_finite())
        .then_some(covariance)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_fix_is_plausible_up_to_the_chi_square_quantile_of_2n_minus_3_dof() {
        let fix = |cost: f64, n_observations: usize| Relocalisation {
            pose: Pose::new(0.0, 0.0, 0.0),
            covariance: Matrix3::identity(),
            cost,
            n_observations,
        };
        // χ²(3) at 0.99 is 11.345 (tables): 3 observations leave 3 dof.
        assert!(fix(11.3, 3).is_plausible(0.99));
        assert!(!fix(11.4, 3).is_plausible(0.99));
        // One observation leaves no dof: never plausible, whatever the cost.
        assert!(!fix(0.0, 1).is_plausible(0.99));
    }

    #[test]
    fn two_circles_meet_in_two_mirror_points() {
        let points = circle_intersections(Point::new(0.0, 0.0), 5.0, Point::new(8.0, 0.0), 5.0);
        assert_eq!(points.len(), 2);
        assert!((points[0].x - 4.0).abs() < 1e-12 && (points[0].y - 3.0).abs() < 1e-12);
        assert!((points[1].x - 4.0).abs() < 1e-12 && (points[1].y + 3.0).abs() < 1e-12);
        // Missing circles: the closest point on the centre line.
        let miss = circle_intersections(Point::new(0.0, 0.0), 1.0, Point::new(8.0, 0.0), 1.0);
        assert_eq!(miss.len(), 1);
        assert!((miss[0].x - 4.0).abs() < 1e-12 && miss[0].y.abs() < 1e-12);
        assert!(
            circle_intersections(Point::new(1.0, 1.0), 1.0, Point::new(1.0, 1.0), 2.0).is_empty()
        );
    }
}
