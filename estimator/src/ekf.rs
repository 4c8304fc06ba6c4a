//! The extended Kalman filter that localises the robot against known landmarks:
//! [`Ekf`], its parameters ([`EkfParams`]), what one correction did
//! ([`CorrectionOutcome`]), the optional odometry-scale state ([`ScaleModel`]), the
//! optional range model ([`RangeModel`]), turn-rate scale and correlated measurement
//! errors ([`ConsideredModel`], in the submodule `considered`), and the consistency
//! statistic [`nees`] (of [`crate::consistency`]). It is built from the inputs and model
//! functions of [`crate::model`] ([`Odometry`], [`LandmarkObservation`],
//! [`Landmark`], [`motion_model`], [`jacobian_g`], [`jacobian_v`],
//! [`measurement_model`], [`jacobian_h`]), the outlier [`Gate`] of [`crate::gate`]
//! (hard, soft or off) and the counters of [`crate::ekf_stats`] ([`EkfStats`]); all of
//! them are re-exported here.
//!
//! It deliberately knows nothing of datasets, configuration files or time sources:
//! the caller hands it odometry with a time step and one observation at a time.
//!
//! # Source
//!
//! EKF localisation with known correspondences as in Thrun, Burgard & Fox,
//! *Probabilistic Robotics*, MIT Press 2005, ch. 7 (table 7.2), here with the seed's
//! Euler unicycle instead of the book's velocity-motion arcs, sequential per-landmark
//! correction, and the Joseph-form covariance update. Innovation and estimation-error
//! consistency (NIS, NEES) as in Bar-Shalom, Li & Kirubarajan, *Estimation with
//! Applications to Tracking and Navigation*, Wiley 2001, sec. 5.4.
//!
//! # State
//!
//! `x = [x, y, θ]ᵀ`: position in the world frame \[m\] and heading \[rad\], θ kept in
//! (-π, π] by [`geometry::wrap_angle`]. Covariance `P` is 3×3 in the same order.
//!
//! The prediction (Euler step of the unicycle, `P' = G P Gᵀ + V Q Vᵀ`) and the
//! measurement model `h(x)` with its Jacobian `H` (lidar `d` metres ahead of the
//! robot centre) are derived in [`crate::model`].
//!
//! # Correction (one observation at a time)
//!
//! ```text
//! ν = [ r_meas - r̂,  wrap(b_meas - b̂) ]ᵀ     the bearing innovation is ALWAYS wrapped
//! S = H P Hᵀ + R,  R = diag(range_var, bearing_var) of that landmark
//! NIS = νᵀ S⁻¹ ν                              ~ χ²(2) for a consistent filter
//! gate (see crate::gate): g = χ²₂⁻¹(p) = -2 ln(1 - p); above g reject (hard gate),
//!       or inflate S ← f S, R ← (f - 1) H P Hᵀ + f R with f = NIS/g (soft gate)
//! K = P Hᵀ S⁻¹
//! x ← x + K ν   (θ wrapped)
//! P ← (I - K H) P (I - K H)ᵀ + K R Kᵀ         Joseph form, then P ← (P + Pᵀ)/2
//! ```
//!
//! A measurement whose `S` is not positive definite, or that would make anything
//! non-finite, is rejected and counted ([`CorrectionOutcome::Invalid`]); the state is
//! left untouched. Gated measurements do not change the state either.
//!
//! The default gate is a soft, adaptive one (Chang's inflation with a robust NIS
//! scale); why, and what it measured against the hard gate, is in [`crate::gate`].
//!
//! # Odometry scale (optional, [`Ekf::with_odometry_scale`])
//!
//! A wheel that slips, or an encoder with the wrong wheel radius, over-reads or
//! under-reads the speed by a factor the white noise `Q` cannot explain: the filter then
//! drifts along the track until the gate rejects everything. With the scale on, the state
//! is augmented by that factor `k` (the true speed is `k v`), a random walk
//! (`σ_k² Δt` per step) that the landmark corrections observe through the correlations
//! (the classic state augmentation for a sensor bias; Bar-Shalom et al., sec. 8.2):
//!
//! ```text
//! x' = x + Δt k v cos θ,  y' = y + Δt k v sin θ,  θ' = θ + Δt ω,  k' = k
//! G₄ = | G(k v)  g_k |,  g_k = [Δt v cos θ, Δt v sin θ, 0]ᵀ,   H₄ = [H 0]
//!      | 0       1   |
//! ```
//!
//! The scale of a driven wheel changes most when the speed does: accelerating takes drive
//! force, and the tyre's longitudinal slip grows with it (the sim's encoder reads 5-15 %
//! fast while the robot accelerates from rest, and within 1 % at a steady speed). So besides
//! the walk over time, `k` walks with the change of a smoothed speed: with `v̄` the
//! odometry speed low-passed over `speed_smoothing_s` (τ), each step adds
//! `(σ_Δv · Δv̄)²` to its variance (`σ_Δv` = `speed_change_walk`, per m/s of change).
//! A time walk alone must be large enough for the slip of an acceleration and then keeps
//! `P` too large at a steady speed: on the seed mission's 50-seed Monte Carlo the
//! speed-change walk is what makes the NEES test pass (README, "Consistency over 50 seeds").
//!
//! The pose block, its covariance and the model functions of [`crate::model`] are
//! unchanged; [`Ekf::odometry_scale`] reads `k` and its standard deviation.

use geometry::{Pose, wrap_angle};
use nalgebra::{Matrix2, Matrix2x3, Matrix3, Vector2, Vector3};

mod considered;

use self::considered::Considered;
pub use self::considered::ConsideredModel;

pub use crate::consistency::nees;
pub use crate::ekf_stats::{CorrectionOutcome, EkfStats, LandmarkCounts};
use crate::gate::RecentNis;
pub use crate::gate::{Gate, GateDecision};
pub use crate::model::{
    Landmark, LandmarkObservation, Odometry, RangeKind, RangeModel, jacobian_g, jacobian_h,
    jacobian_v, measurement_model, motion_model,
};

/// Fixed parameters of the filter.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EkfParams {
    /// Odometry speed noise variance \[(m/s)²\].
    pub v_var: f64,
    /// Odometry turn-rate noise variance \[(rad/s)²\].
    pub om_var: f64,
    /// Distance `d` of the lidar ahead of the robot centre \[m\].
    pub lidar_offset_m: f64,
    /// Outlier gate.
    pub gate: Gate,
}

impl Default for EkfParams {
    /// The seed's process noise (Q = diag(0.01, 0.25)), lidar at the centre, default gate.
    fn default() -> Self {
        Self {
            v_var: 0.01,
            om_var: 0.25,
            lidar_offset_m: 0.0,
            gate: Gate::default(),
        }
    }
}

/// The EKF: state `[x, y, θ]`, covariance, parameters and counters.
#[derive(Debug, Clone, PartialEq)]
pub struct Ekf {
    state: Vector3<f64>,
    covariance: Matrix3<f64>,
    params: EkfParams,
    stats: EkfStats,
    scale: Option<ScaleState>,
    recent_nis: RecentNis,
    /// What the range measures ([`crate::model::RangeModel`]; the Euclidean range by default).
    range_model: RangeModel,
    /// The turn rate the robot makes per unit of odometry turn rate (1 by default).
    turn_rate_scale: f64,
    /// Correlated measurement errors as considered states ([`ConsideredModel`]), if any.
    considered: Option<Considered>,
}

/// How the optional odometry scale state starts and wanders.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScaleModel {
    /// Standard deviation of the scale at the start (around 1) \[-\].
    pub initial_std: f64,
    /// Random-walk standard deviation per square root of a second \[1/√s\].
    pub walk_std: f64,
    /// Random-walk standard deviation per m/s of change of the smoothed speed \[s/m\].
    pub speed_change_walk: f64,
    /// Time constant of the speed's low-pass for [`Self::speed_change_walk`] \[s\] (> 0).
    pub speed_smoothing_s: f64,
}

/// The scale factor `k`, its variance, and its covariance with the pose.
#[derive(Debug, Clone, Copy, PartialEq)]
struct ScaleState {
    k: f64,
    var: f64,
    cross: Vector3<f64>,
    walk_var_per_s: f64,
    speed_change_walk: f64,
    speed_smoothing_s: f64,
    /// The low-passed odometry speed (starts at rest).
    v_smooth: f64,
}

impl Ekf {
    /// A filter at `initial` (heading wrapped) with covariance `initial_covariance`
    /// (symmetrised; the caller supplies a positive definite one, as
    /// [`crate::config::EstimatorConfig::validate`] and the replay check).
    pub fn new(initial: Pose, initial_covariance: Matrix3<f64>, params: EkfParams) -> Self {
        Self {
            state: Vector3::new(initial.x, initial.y, wrap_angle(initial.heading)),
            covariance: symmetrise(&initial_covariance),
            params,
            stats: EkfStats::default(),
            scale: None,
            recent_nis: RecentNis::default(),
            range_model: RangeModel::default(),
            turn_rate_scale: 1.0,
            considered: None,
        }
    }

    /// Measures range with `model` ([`crate::model::RangeModel`]); the default is the
    /// Euclidean range. A model with a non-finite or non-positive scale or a non-finite
    /// offset leaves the default.
    pub fn with_range_model(mut self, model: RangeModel) -> Self {
        if model.scale.is_finite() && model.scale > 0.0 && model.offset_m.is_finite() {
            self.range_model = model;
        }
        self
    }

    /// Predicts with the odometry turn rate times `scale` (the robot turns `scale` rad per
    /// rad of odometry turn). A non-finite or non-positive scale leaves 1.
    pub fn with_turn_rate_scale(mut self, scale: f64) -> Self {
        if scale.is_finite() && scale > 0.0 {
            self.turn_rate_scale = scale;
        }
        self
    }

    /// Estimates an odometry scale factor as a fourth state (module doc). A model with a
    /// non-finite or negative value, or both values zero, leaves the filter without it.
    pub fn with_odometry_scale(mut self, model: ScaleModel) -> Self {
        let ok = model.initial_std.is_finite()
            && model.walk_std.is_finite()
            && model.speed_change_walk.is_finite()
            && model.speed_smoothing_s.is_finite()
            && model.initial_std >= 0.0
            && model.walk_std >= 0.0
            && model.speed_change_walk >= 0.0
            && model.speed_smoothing_s > 0.0
            && (model.initial_std > 0.0 || model.walk_std > 0.0 || model.speed_change_walk > 0.0);
        self.scale = ok.then(|| ScaleState {
            k: 1.0,
            var: model.initial_std * model.initial_std,
            cross: Vector3::zeros(),
            walk_var_per_s: model.walk_std * model.walk_std,
            speed_change_walk: model.speed_change_walk,
            speed_smoothing_s: model.speed_smoothing_s,
            v_smooth: 0.0,
        });
        self
    }

    /// The estimated odometry scale and its standard deviation, when it is estimated.
    pub fn odometry_scale(&self) -> Option<(f64, f64)> {
        self.scale.map(|s| (s.k, s.var.max(0.0).sqrt()))
    }

    /// Propagates the state over `dt_s` seconds of `odometry`:
    /// `x ← f(x, u)`, `P ← G P Gᵀ + V Q Vᵀ`.
    ///
    /// A negative or non-finite `dt_s`, non-finite odometry, or a non-finite result
    /// leaves the filter unchanged and counts [`EkfStats::invalid_predictions`].
    pub fn predict(&mut self, odometry: &Odometry, dt_s: f64) {
        self.predict_scaled(odometry, dt_s, 1.0);
    }

    /// [`Self::predict`] with an odometry sample used again, for the `repeat`-th time after
    /// the tick it belongs to (a zero-order hold over lost odometry; `repeat = 0` is
    /// [`Self::predict`]).
    ///
    /// The held sample's noise is one draw, not a fresh one per tick: after `n` steps on
    /// the same sample its error in the travelled distance is `n Δt e`, of variance
    /// `n² Δt² σ²`, where fresh draws would give `n Δt² σ²`. So the step that uses the
    /// sample for the `repeat`-th extra time adds `(n + 1)² − n² = 2 repeat + 1` times `Q`,
    /// and the covariance after the hold is that of a perfectly correlated input error.
    /// What the true input did meanwhile (a new command) is not modelled.
    pub fn predict_repeated(&mut self, odometry: &Odometry, dt_s: f64, repeat: u64) {
        self.predict_scaled(odometry, dt_s, (2 * repeat + 1) as f64);
    }

    /// [`Self::predict`] with `Q` times `q_scale`.
    fn predict_scaled(&mut self, odometry: &Odometry, dt_s: f64, q_scale: f64) {
        let inputs_ok = dt_s.is_finite()
            && dt_s >= 0.0
            && odometry.v_mps.is_finite()
            && odometry.omega_radps.is_finite();
        if !inputs_ok {
            self.stats.invalid_predictions += 1;
            return;
        }
        let turned;
        let odometry = if self.turn_rate_scale == 1.0 {
            odometry
        } else {
            turned = Odometry {
                omega_radps: self.turn_rate_scale * odometry.omega_radps,
                ..*odometry
            };
            &turned
        };
        let g4 = self
            .considered
            .as_ref()
            .map(|_| self.jacobian_g4(odometry.v_mps, odometry.omega_radps, dt_s));
        let predictions = self.stats.predictions;
        match self.scale {
            Some(scale) => self.predict_with_scale(odometry, dt_s, scale, q_scale),
            None => self.predict_pose(odometry, dt_s, q_scale),
        }
        if let (Some(considered), Some(g4)) = (&mut self.considered, g4)
            && self.stats.predictions > predictions
        {
            considered.predict(&g4, dt_s);
        }
    }

    /// [`Self::predict`] of the three-state filter.
    fn predict_pose(&mut self, odometry: &Odometry, dt_s: f64, q_scale: f64) {
        let g = jacobian_g(&self.state, odometry, dt_s);
        let v = jacobian_v(&self.state, dt_s);
        let q = self.input_noise(q_scale);
        let state = motion_model(&self.state, odometry, dt_s);
        let covariance = symmetrise(&(g * self.covariance * g.transpose() + v * q * v.transpose()));
        if !is_finite_vector(&state) || !is_finite_matrix(&covariance) {
            self.stats.invalid_predictions += 1;
            return;
        }
        self.state = state;
        self.covariance = covariance;
        self.stats.predictions += 1;
    }

    /// [`Self::predict`] with the scale state: the pose moves with `k v`, and `P` grows by
    /// the blocks of `G₄ P₄ G₄ᵀ + V Q Vᵀ` (module doc).
    fn predict_with_scale(
        &mut self,
        odometry: &Odometry,
        dt_s: f64,
        scale: ScaleState,
        q_scale: f64,
    ) {
        let scaled = Odometry {
            v_mps: scale.k * odometry.v_mps,
            omega_radps: odometry.omega_radps,
        };
        let g = jacobian_g(&self.state, &scaled, dt_s);
        let (sin, cos) = self.state[2].sin_cos();
        let g_k = Vector3::new(
            dt_s * odometry.v_mps * cos,
            dt_s * odometry.v_mps * sin,
            0.0,
        );
        // The speed noise is on the measured speed, so it reaches the pose times k.
        let v = jacobian_v(&self.state, dt_s) * Matrix2::new(scale.k, 0.0, 0.0, 1.0);
        let q = self.input_noise(q_scale);
        let gc = g * scale.cross;
        let covariance = symmetrise(
            &(g * self.covariance * g.transpose()
                + gc * g_k.transpose()
                + g_k * gc.transpose()
                + g_k * g_k.transpose() * scale.var
                + v * q * v.transpose()),
        );
        let v_smooth = scale.v_smooth
            + (dt_s / scale.speed_smoothing_s).min(1.0) * (odometry.v_mps - scale.v_smooth);
        let speed_change_std = scale.speed_change_walk * (v_smooth - scale.v_smooth);
        let next = ScaleState {
            cross: gc + g_k * scale.var,
            var: scale.var + scale.walk_var_per_s * dt_s + speed_change_std * speed_change_std,
            v_smooth,
            ..scale
        };
        let state = motion_model(&self.state, &scaled, dt_s);
        if !is_finite_vector(&state)
            || !is_finite_matrix(&covariance)
            || !is_finite_vector(&next.cross)
            || !next.var.is_finite()
        {
            self.stats.invalid_predictions += 1;
            return;
        }
        self.state = state;
        self.covariance = covariance;
        self.scale = Some(next);
        self.stats.predictions += 1;
    }

    /// The odometry noise `Q = diag(v_var, om_var)`, times `scale`.
    fn input_noise(&self, scale: f64) -> Matrix2<f64> {
        Matrix2::new(self.params.v_var, 0.0, 0.0, self.params.om_var) * scale
    }

    /// Fuses one observation of `landmark` (sequential correction, Joseph form).
    ///
    /// Returns what happened; gated and invalid observations leave the filter unchanged.
    /// An observation whose `landmark_id` differs from `landmark.id` is invalid.
    pub fn correct(
        &mut self,
        observation: &LandmarkObservation,
        landmark: &Landmark,
    ) -> CorrectionOutcome {
        let outcome = match self.innovate(observation, landmark) {
            None => CorrectionOutcome::Invalid,
            Some(innovation) => {
                let decision = self
                    .params
                    .gate
                    .decide_scaled(innovation.nis, self.recent_nis.scale());
                self.recent_nis.push(innovation.nis);
                self.apply(&innovation, decision)
            }
        };
        self.stats.record(landmark.id, &outcome);
        outcome
    }

    /// Replaces the state by `pose` (heading wrapped) and the covariance by
    /// `covariance` (symmetrised), e.g. after a divergence from
    /// [`crate::relocalise::relocalise`]; counts [`EkfStats::reinitialisations`].
    ///
    /// A non-finite pose or a covariance that is not positive definite leaves the
    /// filter unchanged and counts [`EkfStats::rejected_reinitialisations`].
    /// Parameters and the other counters are kept.
    pub fn reinitialise(&mut self, pose: Pose, covariance: Matrix3<f64>) {
        let covariance = symmetrise(&covariance);
        if !pose.is_finite() || !is_finite_matrix(&covariance) || covariance.cholesky().is_none() {
            self.stats.rejected_reinitialisations += 1;
            return;
        }
        self.state = Vector3::new(pose.x, pose.y, wrap_angle(pose.heading));
        self.covariance = covariance;
        // The new pose owes nothing to the old one: the scale keeps its value, not its
        // correlations.
        if let Some(scale) = &mut self.scale {
            scale.cross = Vector3::zeros();
        }
        if let Some(considered) = &mut self.considered {
            considered.clear();
        }
        // The recent innovations judged the old estimate.
        self.recent_nis = RecentNis::default();
        self.stats.reinitialisations += 1;
    }

    /// The current pose estimate (heading in (-π, π]).
    pub fn pose(&self) -> Pose {
        Pose::new(self.state[0], self.state[1], self.state[2])
    }

    /// The current state covariance, order `[x, y, θ]`.
    pub fn covariance(&self) -> Matrix3<f64> {
        self.covariance
    }

    /// Counters since construction.
    pub fn stats(&self) -> &EkfStats {
        &self.stats
    }

    /// The parameters the filter was built with.
    pub fn params(&self) -> &EkfParams {
        &self.params
    }

    /// Innovation, its covariance and the quantities the update needs; `None` when
    /// the observation cannot be used.
    fn innovate(
        &self,
        observation: &LandmarkObservation,
        landmark: &Landmark,
    ) -> Option<Innovation> {
        let usable = observation.landmark_id == landmark.id
            && observation.range_m.is_finite()
            && observation.bearing_rad.is_finite()
            && landmark.position.is_finite()
            && landmark.range_var.is_finite()
            && landmark.bearing_var.is_finite()
            && landmark.range_var > 0.0
            && landmark.bearing_var > 0.0;
        if !usable {
            return None;
        }
        let d = self.params.lidar_offset_m;
        let (predicted, h) = if self.range_model.is_identity() {
            (
                measurement_model(&self.state, landmark.position, d),
                jacobian_h(&self.state, landmark.position, d)?,
            )
        } else {
            self.range_model
                .measure(&self.state, landmark.position, d)?
        };
        let nu = Vector2::new(
            observation.range_m - predicted[0],
            wrap_angle(observation.bearing_rad - predicted[1]),
        );
        let r = Matrix2::new(landmark.range_var, 0.0, 0.0, landmark.bearing_var);
        let s = match &self.considered {
            None => symmetrise2(&(h * self.covariance * h.transpose() + r)),
            Some(considered) => symmetrise2(
                &(h * self.covariance * h.transpose()
                    + r
                    + considered.innovation_terms(landmark.id, &h)),
            ),
        };
        let s_inv = s.cholesky()?.inverse();
        let nis = (nu.transpose() * s_inv * nu)[0];
        if !nis.is_finite() || !is_finite_matrix2(&s_inv) {
            return None;
        }
        Some(Innovation {
            nu,
            h,
            r,
            s,
            s_inv,
            nis,
            landmark_id: landmark.id,
        })
    }

    /// Gate, then Kalman update in Joseph form (with Chang's inflated `R'` when the soft
    /// gate inflates: `R' = (f - 1) H P Hᵀ + f R`, so `S' = f S`).
    fn apply(&mut self, innovation: &Innovation, decision: GateDecision) -> CorrectionOutcome {
        let nis = innovation.nis;
        let factor = match decision {
            GateDecision::Reject => return CorrectionOutcome::Gated { nis },
            GateDecision::Accept => 1.0,
            GateDecision::Inflate(factor) => factor,
        };
        if self.considered.is_some() {
            return self.apply_considered(innovation, factor, decision);
        }
        let Innovation {
            nu, h, r, s_inv, ..
        } = innovation;
        let (r, s_inv) = if factor > 1.0 {
            let hph = h * self.covariance * h.transpose();
            (
                symmetrise2(&(hph * (factor - 1.0) + r * factor)),
                s_inv / factor,
            )
        } else {
            (*r, *s_inv)
        };
        let (r, s_inv) = (&r, &s_inv);
        let k = self.covariance * h.transpose() * s_inv;
        let mut state = self.state + k * nu;
        state[2] = wrap_angle(state[2]);
        let i_kh = Matrix3::identity() - k * h;
        let covariance =
            symmetrise(&(i_kh * self.covariance * i_kh.transpose() + k * r * k.transpose()));
        if !is_finite_vector(&state) || !is_finite_matrix(&covariance) {
            return CorrectionOutcome::Invalid;
        }
        // Joseph form of the 4-state update by blocks, with H₄ = [H 0]:
        // I - K₄H₄ = [[A, 0], [b, 1]], A = I - K H, b = -K_k H.
        let scale = match self.scale {
            None => None,
            Some(scale) => {
                let k_k = scale.cross.transpose() * h.transpose() * s_inv;
                let b = -(k_k * h);
                let cross = i_kh * self.covariance * b.transpose()
                    + i_kh * scale.cross
                    + k * r * k_k.transpose();
                let var = (b * self.covariance * b.transpose())[0]
                    + 2.0 * (b * scale.cross)[0]
                    + scale.var
                    + (k_k * r * k_k.transpose())[0];
                let next = ScaleState {
                    k: scale.k + (k_k * nu)[0],
                    var,
                    cross,
                    ..scale
                };
                if !next.k.is_finite() || !next.var.is_finite() || !is_finite_vector(&next.cross) {
                    return CorrectionOutcome::Invalid;
                }
                Some(next)
            }
        };
        self.state = state;
        self.covariance = covariance;
        self.scale = scale;
        CorrectionOutcome::Accepted {
            nis,
            inflated: matches!(decision, GateDecision::Inflate(_)),
        }
    }
}

/// What [`Ekf::innovate`] hands to [`Ekf::apply`].
#[derive(Debug, Clone, Copy)]
struct Innovation {
    nu: Vector2<f64>,
    h: Matrix2x3<f64>,
    r: Matrix2<f64>,
    s: Matrix2<f64>,
    s_inv: Matrix2<f64>,
    nis: f64,
    landmark_id: usize,
}

fn symmetrise(m: &Matrix3<f64>) -> Matrix3<f64> {
    (m + m.transpose()) * 0.5
}

fn symmetrise2(m: &Matrix2<f64>) -> Matrix2<f64> {
    (m + m.transpose()) * 0.5
}

fn is_finite_vector(v: &Vector3<f64>) -> bool {
    v.iter().all(|x| x.is_finite())
}

fn is_finite_matrix(m: &Matrix3<f64>) -> bool {
    m.iter().all(|x| x.is_finite())
}

fn is_finite_matrix2(m: &Matrix2<f64>) -> bool {
    m.iter().all(|x| x.is_finite())
}

#[cfg(test)]
mod tests {
    use geometry::Point;

    use super::*;

    /// A held odometry sample's noise is one draw: after holding it for `n` more ticks
    /// the along-track variance is that of `(n + 1) Δt e`, not of `n + 1` fresh draws.
    #[test]
    fn a_held_sample_grows_the_covariance_as_one_correlated_draw() {
        let params = EkfParams {
            v_var: 0.01,
            om_var: 0.0,
            ..EkfParams::default()
        };
        let straight = Odometry {
            v_mps: 5.0,
            omega_radps: 0.0,
        };
        let dt = 0.02;
        for held in [0_u64, 1, 4, 9] {
            let mut ekf = Ekf::new(Pose::new(0.0, 0.0, 0.0), Matrix3::zeros(), params);
            ekf.predict(&straight, dt);
            for repeat in 1..=held {
                ekf.predict_repeated(&straight, dt, repeat);
            }
            let ticks = (held + 1) as f64;
            let expected = ticks * ticks * dt * dt * params.v_var;
            let got = ekf.covariance()[(0, 0)];
            assert!(
                (got - expected).abs() <= 1e-15 + 1e-12 * expected,
                "held {held}: var_x {got}, expected {expected}"
            );
        }
        // Fresh samples (`predict`) grow it linearly instead.
        let mut ekf = Ekf::new(Pose::new(0.0, 0.0, 0.0), Matrix3::zeros(), params);
        for _ in 0..10 {
            ekf.predict(&straight, dt);
        }
        let linear = 10.0 * dt * dt * params.v_var;
        assert!((ekf.covariance()[(0, 0)] - linear).abs() < 1e-15);
    }

    #[test]
    fn invalid_inputs_leave_the_filter_unchanged() {
        let mut ekf = Ekf::new(
            Pose::new(0.0, 0.0, 0.0),
            Matrix3::identity(),
            EkfParams::default(),
        );
        let before = ekf.clone();
        ekf.predict(
            &Odometry {
                v_mps: f64::NAN,
                omega_radps: 0.0,
            },
            0.1,
        );
        ekf.predict(
            &Odometry {
                v_mps: 1.0,
                omega_radps: 0.0,
            },
            -0.1,
        );
        assert_eq!(ekf.stats().invalid_predictions, 2);
        assert_eq!(ekf.pose(), before.pose());
        let landmark = Landmark {
            id: 0,
            position: Point::new(0.0, 0.0),
            range_var: 0.01,
            bearing_var: 0.01,
        };
        let on_top = LandmarkObservation {
            landmark_id: 0,
            range_m: 0.0,
            bearing_rad: 0.0,
        };
        assert_eq!(ekf.correct(&on_top, &landmark), CorrectionOutcome::Invalid);
        let wrong_id = LandmarkObservation {
            landmark_id: 1,
            range_m: 1.0,
            bearing_rad: 0.0,
        };
        let far = Landmark {
            position: Point::new(1.0, 0.0),
            ..landmark
        };
        assert_eq!(ekf.correct(&wrong_id, &far), CorrectionOutcome::Invalid);
        let nan = LandmarkObservation {
            landmark_id: 0,
            range_m: f64::NAN,
            bearing_rad: 0.0,
        };
        assert_eq!(ekf.correct(&nan, &far), CorrectionOutcome::Invalid);
        assert_eq!(ekf.stats().rejected_invalid, 3);
        assert_eq!(ekf.stats().landmark(0).rejected_invalid, 3);
        assert_eq!(ekf.stats().updates, 0);
        assert_eq!(ekf.pose(), before.pose());
        assert_eq!(ekf.covariance(), before.covariance());
    }

    #[test]
    fn reinitialise_resets_state_and_covariance_and_counts() {
        let mut ekf = Ekf::new(
            Pose::new(0.0, 0.0, 0.0),
            Matrix3::identity(),
            EkfParams::default(),
        );
        let p = Matrix3::from_diagonal(&Vector3::new(0.04, 0.09, 0.01));
        ekf.reinitialise(Pose::new(5.0, -2.0, 3.0 * std::f64::consts::PI), p);
        assert_eq!(ekf.pose().x, 5.0);
        assert_eq!(ekf.pose().y, -2.0);
        assert!((ekf.pose().heading - std::f64::consts::PI).abs() < 1e-12);
        assert_eq!(ekf.covariance(), p);
        assert_eq!(ekf.stats().reinitialisations, 1);
        // Refused: non-finite pose, indefinite covariance.
        let before = ekf.clone();
        ekf.reinitialise(Pose::new(f64::NAN, 0.0, 0.0), p);
        ekf.reinitialise(Pose::new(1.0, 1.0, 0.0), -p);
        assert_eq!(ekf.pose(), before.pose());
        assert_eq!(ekf.covariance(), before.covariance());
        assert_eq!(ekf.stats().reinitialisations, 1);
        assert_eq!(ekf.stats().rejected_reinitialisations, 2);
    }

    /// Drives a circle whose encoder under-reads by 1/1.05 past four landmarks, with
    /// noise-free observations every 0.1 s; returns the final position error and the scale.
    fn drive_with_scale_error(scale: Option<ScaleModel>) -> (f64, Option<(f64, f64)>) {
        let landmarks: Vec<Landmark> = [(20.0, 0.0), (0.0, 20.0), (-20.0, 0.0), (0.0, -20.0)]
            .iter()
            .enumerate()
            .map(|(id, &(x, y))| Landmark {
                id,
                position: Point::new(x, y),
                range_var: 0.01,
                bearing_var: 0.25,
            })
            .collect();
        let params = EkfParams {
            gate: Gate::Off,
            ..EkfParams::default()
        };
        let start = Pose::new(10.0, 0.0, std::f64::consts::FRAC_PI_2);
        let p0 = Matrix3::from_diagonal(&Vector3::new(0.01, 0.01, 0.001));
        let mut ekf = Ekf::new(start, p0, params);
        if let Some(model) = scale {
            ekf = ekf.with_odometry_scale(model);
        }
        let (dt, true_v, omega) = (0.02, 5.0, 0.5);
        let mut truth = Vector3::new(start.x, start.y, start.heading);
        for step in 0..3000 {
            let odometry = Odometry {
                v_mps: true_v,
                omega_radps: omega,
            };
            truth = motion_model(&truth, &odometry, dt);
            let measured = Odometry {
                v_mps: true_v / 1.05,
                omega_radps: omega,
            };
            ekf.predict(&measured, dt);
            if step % 5 == 0 {
                for landmark in &landmarks {
                    let z = measurement_model(&truth, landmark.position, 0.0);
                    let observation = LandmarkObservation {
                        landmark_id: landmark.id,
                        range_m: z[0],
                        bearing_rad: z[1],
                    };
                    ekf.correct(&observation, landmark);
                }
            }
        }
        let pose = ekf.pose();
        (
            pose.position().distance_to(Point::new(truth[0], truth[1])),
            ekf.odometry_scale(),
        )
    }

    /// The speed-change walk opens the scale's variance while the speed changes, and not
    /// at a steady speed (`walk_std` 0): the first second of a ramp from rest to 5 m/s adds
    /// about (σ_Δv · Δv̄)², the same second at 5 m/s adds nothing.
    #[test]
    fn the_scale_walks_with_speed_changes_not_with_time() {
        let model = ScaleModel {
            initial_std: 0.01,
            walk_std: 0.0,
            speed_change_walk: 0.1,
            speed_smoothing_s: 0.5,
        };
        let new_filter = || {
            Ekf::new(
                Pose::new(0.0, 0.0, 0.0),
                Matrix3::zeros(),
                EkfParams::default(),
            )
            .with_odometry_scale(model)
        };
        let variance = |ekf: &Ekf| {
            ekf.odometry_scale()
                .map(|(_, std)| std * std)
                .unwrap_or(0.0)
        };
        let dt = 0.02;
        let at = |v_mps| Odometry {
            v_mps,
            omega_radps: 0.0,
        };
        // Steady: hold 5 m/s until the smoothed speed has caught up, then one more second.
        let mut steady = new_filter();
        for _ in 0..1000 {
            steady.predict(&at(5.0), dt);
        }
        let before = variance(&steady);
        for _ in 0..50 {
            steady.predict(&at(5.0), dt);
        }
        assert!(
            (variance(&steady) - before).abs() < 1e-12,
            "steady speed: {before} -> {}",
            variance(&steady)
        );
        // A ramp from rest: the smoothed speed moves, and the variance grows with it.
        let mut ramp = new_filter();
        let start = variance(&ramp);
        for step in 1..=50 {
            ramp.predict(&at(5.0 * step as f64 / 50.0), dt);
        }
        let grown = variance(&ramp) - start;
        assert!(grown > 1e-5, "a ramp adds {grown}");
    }

    #[test]
    fn the_scale_state_learns_a_5_percent_odometry_scale_error() {
        let model = ScaleModel {
            initial_std: 0.05,
            walk_std: 0.01,
            speed_change_walk: 0.0,
            speed_smoothing_s: 1.0,
        };
        let (error_with, scale) = drive_with_scale_error(Some(model));
        let (k, k_std) = scale.expect("estimated");
        assert!((k - 1.05).abs() < 0.005, "k = {k}");
        assert!(k_std < 0.02, "k std {k_std}");
        let (error_without, none) = drive_with_scale_error(None);
        assert_eq!(none, None);
        // The three-state filter lags by the bias every step; the four-state one does not.
        assert!(
            error_with < 0.5 * error_without,
            "{error_with} vs {error_without}"
        );
        assert!(error_with < 0.05, "{error_with}");
    }

    #[test]
    fn a_scale_model_that_says_nothing_leaves_the_filter_without_it() {
        let ekf = Ekf::new(
            Pose::new(0.0, 0.0, 0.0),
            Matrix3::identity(),
            EkfParams::default(),
        );
        for model in [
            ScaleModel {
                initial_std: 0.0,
                walk_std: 0.0,
                speed_change_walk: 0.0,
                speed_smoothing_s: 1.0,
            },
            ScaleModel {
                initial_std: f64::NAN,
                walk_std: 0.01,
                speed_change_walk: 0.0,
                speed_smoothing_s: 1.0,
            },
            ScaleModel {
                initial_std: -1.0,
                walk_std: 0.01,
                speed_change_walk: 0.0,
                speed_smoothing_s: 1.0,
            },
        ] {
            assert_eq!(
                ekf.clone().with_odometry_scale(model).odometry_scale(),
                None
            );
        }
    }

    #[test]
    fn nees_wraps_heading_error() {
        let p = Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, 0.01));
        let est = Pose::new(0.0, 0.0, std::f64::consts::PI - 0.05);
        let truth = Pose::new(0.0, 0.0, -std::f64::consts::PI + 0.05);
        // Wrapped error -0.1 rad: NEES = 0.01 / 0.01 = 1.
        let value = nees(est, &p, truth).unwrap();
        assert!((value - 1.0).abs() < 1e-9, "{value}");
        assert!(nees(est, &Matrix3::zeros(), truth).is_none());
    }
}
