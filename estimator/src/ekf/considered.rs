//! Measurement errors that persist over seconds, carried as *considered* states of a
//! Schmidt-Kalman filter: [`ConsideredModel`] and the filter's cross-covariances with
//! them (`Considered`, kept by [`super::Ekf`]).
//!
//! # Why
//!
//! A filter that takes every observation's error as white averages repeated
//! observations as if their errors were independent: if they share an error (a camera's
//! range error where the landmark sits in the image; a bearing error common to every
//! landmark at once, which is a heading error the measurements cannot tell from a true
//! one), the estimate follows it, `P` shrinks below the real error (NEES too large) while
//! the innovations agree with the estimate (NIS small). Inflating `R` trades one for the
//! other and cannot fix both (the study in [`crate::tune`](mod@crate::tune)).
//!
//! # Model
//!
//! Each landmark `j` has a range error `e_j`, and all landmarks share one bearing error
//! `c`, each first-order Gauss-Markov with standard deviations `σ_r`, `σ_c` and time
//! constant `τ` (stationary, independent of each other and of the white noise `R`):
//! `e(t + Δt) = φ e(t) + w`, `φ = exp(-Δt/τ)`, `z_j = h_j(x) + [e_j, c]ᵀ + v`. Estimating
//! them is not worth it (they are weakly observable and the filter would chase them); the
//! Schmidt-Kalman filter (S. F. Schmidt, 1966; "consider" states, e.g. Brown & Hwang,
//! *Introduction to Random Signals and Applied Kalman Filtering*, 4th ed., 2012, sec. 9.2)
//! keeps their covariance and their cross-covariance with the estimated state `x` (pose,
//! and the odometry scale when estimated; 4 rows, the scale's zero without it), but never
//! updates them: their gain is zero. For an observation of landmark `j`, `C_j = [c_j, c_c]`
//! (4×2) holds the columns of `e_j` and `c`, `B = diag(σ_r², σ_c²)` their covariance:
//!
//! ```text
//! predict:  c ← φ G₄ c  for every column c               (B stays: φ² B + (1 - φ²) B = B)
//! correct (landmark j, H₄ = [H 0]):
//!   U  = P₄ H₄ᵀ + C_j                             cross-covariance of x and the innovation
//!   S  = H₄ P₄ H₄ᵀ + H₄ C_j + C_jᵀ H₄ᵀ + B + R
//!   K  = U (f S)⁻¹                                f: the soft gate's inflation (1 if none)
//!   P₄ ← (I - K H₄) P₄ (I - K H₄)ᵀ - (I - K H₄) C_j Kᵀ - K C_jᵀ (I - K H₄)ᵀ + K B Kᵀ + K R' Kᵀ
//!        with R' = (f - 1) S + R, so that the update sees f S (Chang's inflation)
//!   c ← (I - K H₄) c  for every column,  and then  c_j ← c_j - K₀ σ_r²,  c_c ← c_c - K₁ σ_c²
//! ```
//!
//! That is the Joseph form of the augmented filter with the considered rows of the gain
//! set to zero, so it holds for this suboptimal gain. A landmark not yet seen has `c_j = 0`
//! (its error owes nothing to the state), so columns are added as landmarks are first
//! seen. A re-initialisation clears every column: the new pose owes nothing to the old
//! one. With `σ_r = σ_c = 0` the filter is the plain one, and it is not built.

use std::collections::BTreeMap;

use geometry::wrap_angle;
use nalgebra::{Matrix2, Matrix2x4, Matrix3, Matrix4, Matrix4x2, Vector3, Vector4};

use super::{
    CorrectionOutcome, Ekf, GateDecision, Innovation, is_finite_matrix, is_finite_vector,
    symmetrise,
};

/// The correlated measurement errors (module doc).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ConsideredModel {
    /// Variance of each landmark's range error \[m²\].
    pub range_var: f64,
    /// Variance of the bearing error common to every landmark \[rad²\].
    pub common_bearing_var: f64,
    /// Their correlation time \[s\] (> 0).
    pub time_constant_s: f64,
}

/// The filter's side of the considered states: the model and the cross-covariance column
/// of each landmark's range error, by landmark id, and of the common bearing error.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct Considered {
    model: ConsideredModel,
    range: BTreeMap<usize, Vector4<f64>>,
    common_bearing: Vector4<f64>,
}

impl Considered {
    /// `None` for a model that says nothing (both variances 0) or a bad one.
    pub(super) fn new(model: ConsideredModel) -> Option<Self> {
        let ok = model.range_var.is_finite()
            && model.common_bearing_var.is_finite()
            && model.range_var >= 0.0
            && model.common_bearing_var >= 0.0
            && (model.range_var > 0.0 || model.common_bearing_var > 0.0)
            && model.time_constant_s.is_finite()
            && model.time_constant_s > 0.0;
        ok.then(|| Self {
            model,
            range: BTreeMap::new(),
            common_bearing: Vector4::zeros(),
        })
    }

    /// `B`.
    pub(super) fn bias_covariance(&self) -> Matrix2<f64> {
        Matrix2::new(
            self.model.range_var,
            0.0,
            0.0,
            self.model.common_bearing_var,
        )
    }

    /// `C_j` of landmark `id`: its range column (zero before it is first seen) and the
    /// common bearing column.
    pub(super) fn cross(&self, id: usize) -> Matrix4x2<f64> {
        let range = self.range.get(&id).copied().unwrap_or_else(Vector4::zeros);
        Matrix4x2::from_columns(&[range, self.common_bearing])
    }

    /// The terms `H C_j + C_jᵀ Hᵀ + B` the considered errors add to `S`.
    pub(super) fn innovation_terms(&self, id: usize, h: &nalgebra::Matrix2x3<f64>) -> Matrix2<f64> {
        let pose_rows: nalgebra::Matrix3x2<f64> = self.cross(id).fixed_rows::<3>(0).into();
        let hc = h * pose_rows;
        hc + hc.transpose() + self.bias_covariance()
    }

    /// The prediction `c ← φ G₄ c` over `dt_s`.
    pub(super) fn predict(&mut self, g4: &Matrix4<f64>, dt_s: f64) {
        let phi = (-dt_s / self.model.time_constant_s).exp();
        for column in self.range.values_mut() {
            *column = g4 * *column * phi;
        }
        self.common_bearing = g4 * self.common_bearing * phi;
    }

    /// After a re-initialisation: no cross-covariance left.
    pub(super) fn clear(&mut self) {
        self.range.clear();
        self.common_bearing = Vector4::zeros();
    }
}

impl Ekf {
    /// Carries a correlated measurement error per landmark as considered states (module
    /// doc). A model that says nothing (both variances 0) leaves the filter plain.
    pub fn with_correlated_noise(mut self, model: ConsideredModel) -> Self {
        self.considered = Considered::new(model);
        self
    }

    /// `G₄`, the Jacobian of the prediction of the pose and the scale at the current state
    /// (the scale row and column the identity without a scale state).
    pub(super) fn jacobian_g4(&self, v_mps: f64, omega_radps: f64, dt_s: f64) -> Matrix4<f64> {
        let k = self.scale.map_or(1.0, |s| s.k);
        let odometry = crate::model::Odometry {
            v_mps: k * v_mps,
            omega_radps,
        };
        let g = crate::model::jacobian_g(&self.state, &odometry, dt_s);
        let mut g4 = Matrix4::identity();
        g4.fixed_view_mut::<3, 3>(0, 0).copy_from(&g);
        if self.scale.is_some() {
            let (sin, cos) = self.state[2].sin_cos();
            g4[(0, 3)] = dt_s * v_mps * cos;
            g4[(1, 3)] = dt_s * v_mps * sin;
        }
        g4
    }

    /// The Schmidt-Kalman update of the module doc, for an innovation whose `S` has the
    /// considered terms (`innovate`), with the gate's `decision` already taken.
    pub(super) fn apply_considered(
        &mut self,
        innovation: &Innovation,
        factor: f64,
        decision: GateDecision,
    ) -> CorrectionOutcome {
        let Some(considered) = &self.considered else {
            return CorrectionOutcome::Invalid;
        };
        let Innovation {
            nu,
            h,
            r,
            s,
            s_inv,
            nis,
            landmark_id,
        } = *innovation;
        let mut p4 = Matrix4::zeros();
        p4.fixed_view_mut::<3, 3>(0, 0).copy_from(&self.covariance);
        if let Some(scale) = &self.scale {
            p4.fixed_view_mut::<3, 1>(0, 3).copy_from(&scale.cross);
            p4.fixed_view_mut::<1, 3>(3, 0)
                .copy_from(&scale.cross.transpose());
            p4[(3, 3)] = scale.var;
        }
        let mut h4 = Matrix2x4::zeros();
        h4.fixed_view_mut::<2, 3>(0, 0).copy_from(&h);
        let c_j = considered.cross(landmark_id);
        let b = considered.bias_covariance();
        let u = p4 * h4.transpose() + c_j;
        let k = u * (s_inv / factor);
        let r_fused = s * (factor - 1.0) + r;
        let i_kh = Matrix4::identity() - k * h4;
        let icj = i_kh * c_j * k.transpose();
        let p4 = i_kh * p4 * i_kh.transpose() - icj - icj.transpose()
            + k * b * k.transpose()
            + k * r_fused * k.transpose();
        let p4 = (p4 + p4.transpose()) * 0.5;
        let step: Vector4<f64> = k * nu;
        let mut state = Vector3::new(
            self.state[0] + step[0],
            self.state[1] + step[1],
            self.state[2] + step[2],
        );
        state[2] = wrap_angle(state[2]);
        let covariance: Matrix3<f64> = symmetrise(&p4.fixed_view::<3, 3>(0, 0).into());
        if !is_finite_vector(&state) || !is_finite_matrix(&covariance) || !step[3].is_finite() {
            return CorrectionOutcome::Invalid;
        }
        let mut range = considered.range.clone();
        range.entry(landmark_id).or_insert_with(Vector4::zeros);
        for (id, c) in range.iter_mut() {
            *c = i_kh * *c;
            if *id == landmark_id {
                *c -= k.column(0) * b[(0, 0)];
            }
        }
        let common_bearing = i_kh * considered.common_bearing - k.column(1) * b[(1, 1)];
        let finite = |c: &Vector4<f64>| c.iter().all(|x| x.is_finite());
        if !range.values().all(finite) || !finite(&common_bearing) {
            return CorrectionOutcome::Invalid;
        }
        if let Some(scale) = &mut self.scale {
            scale.k += step[3];
            scale.var = p4[(3, 3)];
            scale.cross = p4.fixed_view::<3, 1>(0, 3).into();
        }
        self.state = state;
        self.covariance = covariance;
        if let Some(considered) = &mut self.considered {
            considered.range = range;
            considered.common_bearing = common_bearing;
        }
        CorrectionOutcome::Accepted {
            nis,
            inflated: matches!(decision, GateDecision::Inflate(_)),
        }
    }
}
