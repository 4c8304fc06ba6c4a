//! The models the filter is built from: its inputs ([`Odometry`],
//! [`LandmarkObservation`], [`Landmark`]), the motion model with its Jacobians
//! ([`motion_model`], [`jacobian_g`], [`jacobian_v`]) and the measurement model with
//! its Jacobian ([`measurement_model`], [`jacobian_h`]). They are pure functions of
//! the state `x = [x, y, θ]ᵀ` of [`crate::ekf`], which uses them and re-exports them.
//!
//! # Prediction (motion model, Euler step of the unicycle)
//!
//! With odometry `u = [v, ω]ᵀ` held over `Δt`:
//!
//! ```text
//! x' = x + Δt v cos θ
//! y' = y + Δt v sin θ
//! θ' = wrap(θ + Δt ω)
//!
//!     ∂f/∂x = G = | 1  0  -Δt v sin θ |       ∂f/∂u = V = | Δt cos θ   0  |
//!                 | 0  1   Δt v cos θ |                   | Δt sin θ   0  |
//!                 | 0  0   1          |                   | 0          Δt |
//!
//! P' = G P Gᵀ + V Q Vᵀ,   Q = diag(v_var, om_var)
//! ```
//!
//! # Measurement model (lidar `d` metres ahead of the robot centre)
//!
//! ```text
//! s  = (x + d cos θ, y + d sin θ)            sensor position
//! Δx = l_x - s_x,  Δy = l_y - s_y,  q = Δx² + Δy²,  r = √q
//! h(x) = [ r, wrap(atan2(Δy, Δx) - θ) ]ᵀ     range [m], bearing [rad] relative to the heading
//! ```
//!
//! Jacobian (derived here; checked against central differences in the tests), using
//! `∂Δx/∂θ = d sin θ` and `∂Δy/∂θ = -d cos θ`:
//!
//! ```text
//!     | -Δx/r    -Δy/r    d (Δx sin θ - Δy cos θ)/r      |
//! H = |  Δy/q    -Δx/q   -d (Δx cos θ + Δy sin θ)/q - 1  |
//! ```
//!
//! With `d = 0` the last column is `[0, -1]ᵀ`. `H` is undefined when the sensor sits
//! on the landmark (`q = 0`); [`jacobian_h`] then returns `None`.
//!
//! # Range model ([`RangeModel`])
//!
//! A lidar measures the Euclidean range `r`. A camera that reads range from a landmark's
//! apparent size (a pinhole: size in the image = focal length × size / depth) measures
//! the *depth*, the distance along its axis, `z = Δx cos θ + Δy sin θ = r cos(bearing)`.
//! Either is calibrated by a scale and an offset:
//!
//! ```text
//! h_r(x) = s r + o        (euclidean)       ∂h_r/∂x = s [-Δx/r, -Δy/r, d (Δx sin θ - Δy cos θ)/r]
//! h_r(x) = s z + o        (depth)           ∂h_r/∂x = s [-cos θ, -sin θ, Δy cos θ - Δx sin θ]
//! ```
//!
//! (the sensor offset `d` drops out of the depth's heading derivative: turning moves the
//! sensor along the axis's normal). The default, euclidean with `s = 1`, `o = 0`, is the
//! model above unchanged.

use geometry::{Point, wrap_angle};
use nalgebra::{Matrix2x3, Matrix3, Matrix3x2, Vector2, Vector3};

/// Odometry held constant over one prediction step.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Odometry {
    /// Forward speed \[m/s\].
    pub v_mps: f64,
    /// Turn rate \[rad/s\], counter-clockwise positive.
    pub omega_radps: f64,
}

/// One range-bearing observation of a known landmark.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LandmarkObservation {
    /// Which landmark was seen (must equal [`Landmark::id`] of the landmark passed with it).
    pub landmark_id: usize,
    /// Range from the lidar to the landmark \[m\].
    pub range_m: f64,
    /// Bearing of the landmark relative to the robot heading \[rad\].
    pub bearing_rad: f64,
}

/// A landmark of the map with the noise of observations of it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Landmark {
    /// Identifier; in datasets the 0-based column of `r`/`b` (landmark 1 is id 0).
    pub id: usize,
    /// Position in the world frame \[m\].
    pub position: Point,
    /// Range noise variance \[m²\].
    pub range_var: f64,
    /// Bearing noise variance \[rad²\].
    pub bearing_var: f64,
}

/// What a range measurement is the distance along (module doc, "Range model").
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum RangeKind {
    /// The straight-line distance from the sensor to the landmark (a lidar).
    #[default]
    Euclidean,
    /// The distance along the sensor's forward axis (a camera's range from apparent size).
    Depth,
}

/// The range a sensor reports: `scale × distance + offset_m`, the distance of `kind`
/// (module doc, "Range model").
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RangeModel {
    /// Which distance.
    pub kind: RangeKind,
    /// Multiplies the distance \[-\].
    pub scale: f64,
    /// Added to it \[m\].
    pub offset_m: f64,
}

impl Default for RangeModel {
    /// The Euclidean range as it is.
    fn default() -> Self {
        Self {
            kind: RangeKind::Euclidean,
            scale: 1.0,
            offset_m: 0.0,
        }
    }
}

impl RangeModel {
    /// Whether this is the Euclidean range itself (the filter then uses [`measurement_model`]
    /// and [`jacobian_h`] unchanged).
    pub fn is_identity(&self) -> bool {
        *self == Self::default()
    }

    /// `h(x)` and `H` of [`measurement_model`] and [`jacobian_h`] with the range of this model.
    pub fn measure(
        &self,
        state: &Vector3<f64>,
        landmark: Point,
        lidar_offset_m: f64,
    ) -> Option<(Vector2<f64>, Matrix2x3<f64>)> {
        let mut h = jacobian_h(state, landmark, lidar_offset_m)?;
        let mut z = measurement_model(state, landmark, lidar_offset_m);
        if self.is_identity() {
            return Some((z, h));
        }
        let distance = match self.kind {
            RangeKind::Euclidean => z[0],
            RangeKind::Depth => {
                let (dx, dy) = sensor_to_landmark(state, landmark, lidar_offset_m);
                let (sin, cos) = state[2].sin_cos();
                h[(0, 0)] = -cos;
                h[(0, 1)] = -sin;
                h[(0, 2)] = dy * cos - dx * sin;
                dx * cos + dy * sin
            }
        };
        z[0] = self.scale * distance + self.offset_m;
        for column in 0..3 {
            h[(0, column)] *= self.scale;
        }
        Some((z, h))
    }
}

/// The Euler unicycle step `f(x, u)`: see the module doc. Heading wrapped.
pub fn motion_model(state: &Vector3<f64>, odometry: &Odometry, dt_s: f64) -> Vector3<f64> {
    let (sin, cos) = state[2].sin_cos();
    Vector3::new(
        state[0] + dt_s * odometry.v_mps * cos,
        state[1] + dt_s * odometry.v_mps * sin,
        wrap_angle(state[2] + dt_s * odometry.omega_radps),
    )
}

/// `G = ∂f/∂x` of [`motion_model`] at `state`.
pub fn jacobian_g(state: &Vector3<f64>, odometry: &Odometry, dt_s: f64) -> Matrix3<f64> {
    let (sin, cos) = state[2].sin_cos();
    let step = dt_s * odometry.v_mps;
    Matrix3::new(1.0, 0.0, -step * sin, 0.0, 1.0, step * cos, 0.0, 0.0, 1.0)
}

/// `V = ∂f/∂u` of [`motion_model`] at `state` (u = [v, ω]).
pub fn jacobian_v(state: &Vector3<f64>, dt_s: f64) -> Matrix3x2<f64> {
    let (sin, cos) = state[2].sin_cos();
    Matrix3x2::new(dt_s * cos, 0.0, dt_s * sin, 0.0, 0.0, dt_s)
}

/// `h(x) = [range, bearing]` of `landmark` seen by a lidar `lidar_offset_m` ahead of
/// the robot centre; bearing relative to the heading, wrapped to (-π, π].
pub fn measurement_model(
    state: &Vector3<f64>,
    landmark: Point,
    lidar_offset_m: f64,
) -> Vector2<f64> {
    let (dx, dy) = sensor_to_landmark(state, landmark, lidar_offset_m);
    Vector2::new(dx.hypot(dy), wrap_angle(dy.atan2(dx) - state[2]))
}

/// `H = ∂h/∂x` of [`measurement_model`] (2×3, including the lidar-offset terms);
/// `None` when the sensor is on the landmark, where `H` is undefined.
pub fn jacobian_h(
    state: &Vector3<f64>,
    landmark: Point,
    lidar_offset_m: f64,
) -> Option<Matrix2x3<f64>> {
    let (dx, dy) = sensor_to_landmark(state, landmark, lidar_offset_m);
    let q = dx * dx + dy * dy;
    if !q.is_finite() || q <= 0.0 {
        return None;
    }
    let r = q.sqrt();
    let d = lidar_offset_m;
    let (sin, cos) = state[2].sin_cos();
    Some(Matrix2x3::new(
        -dx / r,
        -dy / r,
        d * (dx * sin - dy * cos) / r,
        dy / q,
        -dx / q,
        -d * (dx * cos + dy * sin) / q - 1.0,
    ))
}

/// Vector from the lidar to the landmark in the world frame, `(Δx, Δy)`.
fn sensor_to_landmark(state: &Vector3<f64>, landmark: Point, lidar_offset_m: f64) -> (f64, f64) {
    let (sin, cos) = state[2].sin_cos();
    let sensor_x = state[0] + lidar_offset_m * cos;
    let sensor_y = state[1] + lidar_offset_m * sin;
    (landmark.x - sensor_x, landmark.y - sensor_y)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn measurement_model_with_offset() {
        // Robot at origin facing +y, lidar 1 m ahead at (0, 1); landmark at (1, 1):
        // range 1, world direction 0, bearing relative to heading -π/2.
        let state = Vector3::new(0.0, 0.0, std::f64::consts::FRAC_PI_2);
        let z = measurement_model(&state, Point::new(1.0, 1.0), 1.0);
        assert!((z[0] - 1.0).abs() < 1e-12);
        assert!((z[1] + std::f64::consts::FRAC_PI_2).abs() < 1e-12);
    }

    /// The depth model's range row against central differences, and its value against
    /// `r cos(bearing)`.
    #[test]
    fn depth_range_and_its_jacobian() {
        let model = RangeModel {
            kind: RangeKind::Depth,
            scale: 1.02,
            offset_m: 0.05,
        };
        let landmark = Point::new(3.0, 2.0);
        let state = Vector3::new(0.4, -0.3, 0.35);
        let d = 0.2;
        let (z, h) = model.measure(&state, landmark, d).unwrap();
        let plain = measurement_model(&state, landmark, d);
        let depth = plain[0] * plain[1].cos();
        assert!((z[0] - (1.02 * depth + 0.05)).abs() < 1e-12);
        assert_eq!(z[1], plain[1]);
        let eps = 1e-6;
        for column in 0..3 {
            let mut up = state;
            let mut down = state;
            up[column] += eps;
            down[column] -= eps;
            let numeric = (model.measure(&up, landmark, d).unwrap().0[0]
                - model.measure(&down, landmark, d).unwrap().0[0])
                / (2.0 * eps);
            assert!(
                (numeric - h[(0, column)]).abs() < 1e-7,
                "column {column}: {numeric} vs {}",
                h[(0, column)]
            );
        }
        assert!(RangeModel::default().is_identity());
        assert!(!model.is_identity());
    }

    #[test]
    fn jacobian_h_undefined_on_the_landmark() {
        let state = Vector3::new(2.0, 3.0, 0.0);
        assert!(jacobian_h(&state, Point::new(2.0, 3.0), 0.0).is_none());
    }
}
