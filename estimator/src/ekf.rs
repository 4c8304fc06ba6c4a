//! The extended Kalman filter that localises the robot against known landmarks:
//! [`Ekf`], its inputs ([`Odometry`], [`LandmarkObservation`], [`Landmark`]), the
//! outlier [`Gate`] (hard, soft or off), its counters ([`EkfStats`]) and the model functions it is
//! built from ([`motion_model`], [`jacobian_g`], [`jacobian_v`], [`measurement_model`],
//! [`jacobian_h`]), plus the consistency statistic [`nees`].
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
//! # Correction (one observation at a time)
//!
//! ```text
//! ν = [ r_meas - r̂,  wrap(b_meas - b̂) ]ᵀ     the bearing innovation is ALWAYS wrapped
//! S = H P Hᵀ + R,  R = diag(range_var, bearing_var) of that landmark
//! NIS = νᵀ S⁻¹ ν                              ~ χ²(2) for a consistent filter
//! gate (see "Gating"): g = χ²₂⁻¹(p) = -2 ln(1 - p); above g reject (hard gate),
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
//! # Gating
//!
//! A hard χ² gate ([`Gate::Probability`]) is right only for a filter whose `S` is
//! right. When the filter is overconfident (`S` too small: understated noise, model
//! error, a lost estimate) the good observations have large NIS too, the gate rejects
//! exactly the data that would correct the estimate, `P` keeps shrinking relative to the
//! error, and the filter locks itself out (Bar-Shalom et al. call it track loss). On the
//! MRCLAM data with the variances 25 times too small the hard 99 % gate rejects 6,745 of
//! 6,852 observations and ends metres off, where no gate at all stays within 0.14 m.
//!
//! The default is therefore a **soft, adaptive gate** ([`Gate::Inflate`]):
//!
//! - Chang's inflation (G. Chang, "Robust Kalman filtering based on Mahalanobis
//!   distance as outlier judging criterion", J. Geodesy 88, 2014): an observation with
//!   NIS above `g` is still fused, with `R' = (f - 1) H P Hᵀ + f R`, `f = NIS / g`, so
//!   that `S' = f S` and its NIS against `S'` is `g`. Its pull on the state, in units of
//!   `S`, is `g / √NIS`: bounded by that of an observation on the gate, and falling for
//!   larger outliers, so a gross outlier moves the state little, yet nothing is thrown
//!   away and an overconfident filter is still pulled back.
//! - Adaptive threshold: `g` (and the reject threshold, if any) is multiplied by the
//!   robust NIS scale `c = max(1, median(NIS of the last 50 observations) / (2 ln 2))`
//!   (2 ln 2 is the median of χ²(2); the median ignores up to half of the window being
//!   outliers). A consistent filter has `c ≈ 1` and gets Chang's gate at `g`; a filter
//!   whose `S` is `c` times too small for all of its data no longer treats the bulk of
//!   it as outliers, and only observations far out of line with the recent ones are
//!   softened. The window holds every usable observation's NIS, rejected ones too, so a
//!   gate with a reject threshold cannot lock itself out either. It is cleared by
//!   [`Ekf::reinitialise`].
//! - No outright rejection by default: on MRCLAM with the variances 25 times too small
//!   even a reject threshold at the 1 - 10⁻⁶ quantile (27.6) lets the filter diverge.
//!
//! Measured (tests `mrclam` and `synthetic`, figures in the report of issue 15): on
//! MRCLAM with the README's variances the default beats no gate on every axis (heading
//! RMSE 0.107 against 0.126 rad) and is close to the hard gate (0.105), and with the
//! variances 25 times too small it stays at no gate's level or better where the hard gate
//! diverges. Inflated observations count as accepted, and apart in
//! [`EkfStats::inflated`].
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
//! The pose block, its covariance and every public function above are unchanged;
//! [`Ekf::odometry_scale`] reads `k` and its standard deviation.

use std::collections::BTreeMap;

use geometry::{Point, Pose, wrap_angle};
use nalgebra::{Matrix2, Matrix2x3, Matrix3, Matrix3x2, Vector2, Vector3};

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

/// What the filter does with an observation whose NIS is large.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Gate {
    /// Accept every observation as it is (the seed's behaviour).
    Off,
    /// Hard gate: reject an observation whose NIS exceeds the `p` quantile of χ²(2);
    /// meaningful for `p` in (0, 1) (configuration validation enforces that).
    Probability(f64),
    /// Soft gate (Chang 2014, module doc): above the `probability` quantile `g` of χ²(2),
    /// inflate the innovation covariance to `(NIS/g) S` and still update; reject only
    /// above the `reject_probability` quantile, when one is given.
    Inflate {
        /// Probability whose χ²(2) quantile starts the inflation, in (0, 1).
        probability: f64,
        /// Probability whose χ²(2) quantile rejects outright (greater than
        /// `probability`, below 1), or `None` to never reject.
        reject_probability: Option<f64>,
        /// Scale both thresholds by the robust NIS scale of the recent observations
        /// (module doc, "Gating"), so that a filter whose `S` is too small for all of
        /// its data does not treat all of its data as outliers.
        adaptive: bool,
    },
}

/// What a [`Gate`] decides for one NIS value.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum GateDecision {
    /// Update with the innovation covariance as it is.
    Accept,
    /// Update with the innovation covariance multiplied by this factor (> 1).
    Inflate(f64),
    /// Do not update.
    Reject,
}

impl Gate {
    /// The gate probability used when none is configured.
    pub const DEFAULT_PROBABILITY: f64 = 0.99;

    /// The NIS above which the gate acts (rejects or inflates): `None` for [`Gate::Off`],
    /// else the χ²(2) quantile of its probability (9.2103 for p = 0.99), from
    /// [`crate::chi_square::quantile`]. `NaN` for a probability outside (0, 1), which
    /// configuration validation refuses and the filter treats as "reject all".
    pub fn threshold(&self) -> Option<f64> {
        match *self {
            Gate::Off => None,
            Gate::Probability(p) | Gate::Inflate { probability: p, .. } => Some(nis_quantile(p)),
        }
    }

    /// The NIS above which observations are dropped, i.e. where the accepted NIS values
    /// are truncated (what [`crate::consistency::nis_verdict`] needs): the threshold of a
    /// hard gate, the reject threshold of a soft one, `None` when nothing is dropped.
    pub fn rejection_threshold(&self) -> Option<f64> {
        match *self {
            Gate::Off => None,
            Gate::Probability(p) => Some(nis_quantile(p)),
            Gate::Inflate {
                reject_probability, ..
            } => reject_probability.map(nis_quantile),
        }
    }

    /// The gate's decision for an observation with this NIS (a NaN NIS is rejected by
    /// any gate but [`Gate::Off`]), with the thresholds as configured.
    pub fn decide(&self, nis: f64) -> GateDecision {
        self.decide_scaled(nis, 1.0)
    }

    /// [`Gate::decide`] with an adaptive soft gate's thresholds multiplied by
    /// `nis_scale` (the filter's robust NIS scale, >= 1); the other gates ignore it.
    pub fn decide_scaled(&self, nis: f64, nis_scale: f64) -> GateDecision {
        let Some(threshold) = self.threshold() else {
            return GateDecision::Accept;
        };
        if threshold.is_nan() || nis.is_nan() {
            return GateDecision::Reject;
        }
        let scale = match self {
            Gate::Inflate { adaptive: true, .. } if nis_scale.is_finite() && nis_scale > 1.0 => {
                nis_scale
            }
            _ => 1.0,
        };
        let threshold = threshold * scale;
        if let Some(reject) = self.rejection_threshold()
            && (reject.is_nan() || nis > reject * scale)
        {
            return GateDecision::Reject;
        }
        if nis <= threshold {
            GateDecision::Accept
        } else {
            GateDecision::Inflate(nis / threshold)
        }
    }
}

impl Default for Gate {
    /// The soft 99 % gate without outright rejection (why: [`crate::ekf`] module doc,
    /// "Gating").
    fn default() -> Self {
        Gate::Inflate {
            probability: Self::DEFAULT_PROBABILITY,
            reject_probability: None,
            adaptive: true,
        }
    }
}

impl std::fmt::Display for Gate {
    /// `off`, `0.99` (hard), `inflate 0.99`, `inflate 0.99 reject 0.999999`, with
    /// ` adaptive` appended to an adaptive soft gate.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match *self {
            Gate::Off => f.write_str("off"),
            Gate::Probability(p) => write!(f, "{p}"),
            Gate::Inflate {
                probability,
                reject_probability,
                adaptive,
            } => {
                write!(f, "inflate {probability}")?;
                if let Some(reject) = reject_probability {
                    write!(f, " reject {reject}")?;
                }
                if adaptive {
                    f.write_str(" adaptive")?;
                }
                Ok(())
            }
        }
    }
}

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

/// What [`Ekf::correct`] did with one observation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum CorrectionOutcome {
    /// The state and covariance were updated; under a soft gate ([`Gate::Inflate`])
    /// possibly with an inflated innovation covariance (then also counted in
    /// [`EkfStats::inflated`]; [`Gate::decide`] of `nis` tells by how much).
    Accepted {
        /// Normalised innovation squared of the observation, before any inflation.
        nis: f64,
    },
    /// The NIS exceeded the gate's rejection threshold; nothing changed.
    Gated {
        /// Normalised innovation squared of the observation.
        nis: f64,
    },
    /// The observation could not be used (non-finite input, landmark id mismatch,
    /// sensor on the landmark, `S` not positive definite, non-finite result); nothing changed.
    Invalid,
}

/// Per-landmark counters.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct LandmarkCounts {
    /// Observations accepted.
    pub updates: u64,
    /// Of the accepted observations, those a soft gate inflated.
    pub inflated: u64,
    /// Observations rejected by the gate.
    pub gated: u64,
    /// Observations rejected as invalid.
    pub rejected_invalid: u64,
}

/// Counters of what the filter has done.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct EkfStats {
    /// Prediction steps applied.
    pub predictions: u64,
    /// Prediction steps refused (negative or non-finite `dt`, non-finite odometry or result).
    pub invalid_predictions: u64,
    /// Observations accepted (including the inflated ones).
    pub updates: u64,
    /// Of the accepted observations, those a soft gate ([`Gate::Inflate`]) fused with an
    /// inflated innovation covariance: counted apart so that nothing is softened silently.
    pub inflated: u64,
    /// Observations rejected by the gate.
    pub gated: u64,
    /// Observations rejected as invalid.
    pub rejected_invalid: u64,
    /// Times the state was reset by [`Ekf::reinitialise`].
    pub reinitialisations: u64,
    /// Calls of [`Ekf::reinitialise`] refused (non-finite pose, covariance not
    /// symmetric positive definite after symmetrising).
    pub rejected_reinitialisations: u64,
    per_landmark: BTreeMap<usize, LandmarkCounts>,
}

impl EkfStats {
    /// Counters of landmark `id` (all zero for a landmark never observed).
    pub fn landmark(&self, id: usize) -> LandmarkCounts {
        self.per_landmark.get(&id).copied().unwrap_or_default()
    }

    /// Every observed landmark's counters, by ascending id.
    pub fn landmarks(&self) -> impl Iterator<Item = (usize, LandmarkCounts)> + '_ {
        self.per_landmark.iter().map(|(id, counts)| (*id, *counts))
    }

    fn record(&mut self, id: usize, outcome: &CorrectionOutcome, inflated: bool) {
        let counts = self.per_landmark.entry(id).or_default();
        match outcome {
            CorrectionOutcome::Accepted { .. } => {
                self.updates += 1;
                counts.updates += 1;
                if inflated {
                    self.inflated += 1;
                    counts.inflated += 1;
                }
            }
            CorrectionOutcome::Gated { .. } => {
                self.gated += 1;
                counts.gated += 1;
            }
            CorrectionOutcome::Invalid => {
                self.rejected_invalid += 1;
                counts.rejected_invalid += 1;
            }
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
}

/// How the optional odometry scale state starts and wanders.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScaleModel {
    /// Standard deviation of the scale at the start (around 1) \[-\].
    pub initial_std: f64,
    /// Random-walk standard deviation per square root of a second \[1/√s\].
    pub walk_std: f64,
}

/// The scale factor `k`, its variance, and its covariance with the pose.
#[derive(Debug, Clone, Copy, PartialEq)]
struct ScaleState {
    k: f64,
    var: f64,
    cross: Vector3<f64>,
    walk_var_per_s: f64,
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
        }
    }

    /// Estimates an odometry scale factor as a fourth state (module doc). A model with a
    /// non-finite or negative value, or both values zero, leaves the filter without it.
    pub fn with_odometry_scale(mut self, model: ScaleModel) -> Self {
        let ok = model.initial_std.is_finite()
            && model.walk_std.is_finite()
            && model.initial_std >= 0.0
            && model.walk_std >= 0.0
            && (model.initial_std > 0.0 || model.walk_std > 0.0);
        self.scale = ok.then(|| ScaleState {
            k: 1.0,
            var: model.initial_std * model.initial_std,
            cross: Vector3::zeros(),
            walk_var_per_s: model.walk_std * model.walk_std,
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
        let inputs_ok = dt_s.is_finite()
            && dt_s >= 0.0
            && odometry.v_mps.is_finite()
            && odometry.omega_radps.is_finite();
        if !inputs_ok {
            self.stats.invalid_predictions += 1;
            return;
        }
        if let Some(scale) = self.scale {
            self.predict_with_scale(odometry, dt_s, scale);
            return;
        }
        let g = jacobian_g(&self.state, odometry, dt_s);
        let v = jacobian_v(&self.state, dt_s);
        let q = Matrix2::new(self.params.v_var, 0.0, 0.0, self.params.om_var);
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
    fn predict_with_scale(&mut self, odometry: &Odometry, dt_s: f64, scale: ScaleState) {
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
        let q = Matrix2::new(self.params.v_var, 0.0, 0.0, self.params.om_var);
        let gc = g * scale.cross;
        let covariance = symmetrise(
            &(g * self.covariance * g.transpose()
                + gc * g_k.transpose()
                + g_k * gc.transpose()
                + g_k * g_k.transpose() * scale.var
                + v * q * v.transpose()),
        );
        let next = ScaleState {
            cross: gc + g_k * scale.var,
            var: scale.var + scale.walk_var_per_s * dt_s,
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

    /// Fuses one observation of `landmark` (sequential correction, Joseph form).
    ///
    /// Returns what happened; gated and invalid observations leave the filter unchanged.
    /// An observation whose `landmark_id` differs from `landmark.id` is invalid.
    pub fn correct(
        &mut self,
        observation: &LandmarkObservation,
        landmark: &Landmark,
    ) -> CorrectionOutcome {
        let (outcome, inflated) = match self.innovate(observation, landmark) {
            None => (CorrectionOutcome::Invalid, false),
            Some(innovation) => {
                let decision = self
                    .params
                    .gate
                    .decide_scaled(innovation.nis, self.recent_nis.scale());
                self.recent_nis.push(innovation.nis);
                (
                    self.apply(&innovation, decision),
                    matches!(decision, GateDecision::Inflate(_)),
                )
            }
        };
        self.stats.record(landmark.id, &outcome, inflated);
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
        let h = jacobian_h(&self.state, landmark.position, d)?;
        let predicted = measurement_model(&self.state, landmark.position, d);
        let nu = Vector2::new(
            observation.range_m - predicted[0],
            wrap_angle(observation.bearing_rad - predicted[1]),
        );
        let r = Matrix2::new(landmark.range_var, 0.0, 0.0, landmark.bearing_var);
        let s = symmetrise2(&(h * self.covariance * h.transpose() + r));
        let s_inv = s.cholesky()?.inverse();
        let nis = (nu.transpose() * s_inv * nu)[0];
        if !nis.is_finite() || !is_finite_matrix2(&s_inv) {
            return None;
        }
        Some(Innovation {
            nu,
            h,
            r,
            s_inv,
            nis,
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
        CorrectionOutcome::Accepted { nis }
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

/// Normalised estimation error squared `eᵀ P⁻¹ e` with `e = estimate - truth`
/// (heading error wrapped); `None` when `covariance` is not positive definite.
pub fn nees(estimate: Pose, covariance: &Matrix3<f64>, truth: Pose) -> Option<f64> {
    let error = Vector3::new(
        estimate.x - truth.x,
        estimate.y - truth.y,
        wrap_angle(estimate.heading - truth.heading),
    );
    let cholesky = symmetrise(covariance).cholesky()?;
    let value = error.dot(&cholesky.solve(&error));
    value.is_finite().then_some(value)
}

/// The NIS of the last [`RecentNis::CAPACITY`] usable observations, for the adaptive
/// gate's robust scale.
#[derive(Debug, Clone, PartialEq, Default)]
struct RecentNis {
    values: std::collections::VecDeque<f64>,
}

impl RecentNis {
    /// How many observations the scale looks back over.
    const CAPACITY: usize = 50;
    /// Fewer than this, and the scale is 1.
    const MIN_VALUES: usize = 10;
    /// The median of χ²(2), 2 ln 2.
    const CHI2_2_MEDIAN: f64 = 2.0 * std::f64::consts::LN_2;

    fn push(&mut self, nis: f64) {
        if !nis.is_finite() {
            return;
        }
        if self.values.len() == Self::CAPACITY {
            self.values.pop_front();
        }
        self.values.push_back(nis);
    }

    /// `max(1, median / median of χ²(2))`: how much larger the NIS runs than a
    /// consistent filter's, robust to the outliers the gate is for.
    fn scale(&self) -> f64 {
        if self.values.len() < Self::MIN_VALUES {
            return 1.0;
        }
        let mut sorted: Vec<f64> = self.values.iter().copied().collect();
        sorted.sort_by(f64::total_cmp);
        let n = sorted.len();
        let median = if n % 2 == 1 {
            sorted[n / 2]
        } else {
            0.5 * (sorted[n / 2 - 1] + sorted[n / 2])
        };
        (median / Self::CHI2_2_MEDIAN).max(1.0)
    }
}

/// What [`Ekf::innovate`] hands to [`Ekf::apply`].
struct Innovation {
    nu: Vector2<f64>,
    h: Matrix2x3<f64>,
    r: Matrix2<f64>,
    s_inv: Matrix2<f64>,
    nis: f64,
}

/// The χ²(2) quantile of a gate probability; NaN outside (0, 1).
fn nis_quantile(p: f64) -> f64 {
    crate::chi_square::quantile(2.0, p).unwrap_or(f64::NAN)
}

/// Vector from the lidar to the landmark in the world frame, `(Δx, Δy)`.
fn sensor_to_landmark(state: &Vector3<f64>, landmark: Point, lidar_offset_m: f64) -> (f64, f64) {
    let (sin, cos) = state[2].sin_cos();
    let sensor_x = state[0] + lidar_offset_m * cos;
    let sensor_y = state[1] + lidar_offset_m * sin;
    (landmark.x - sensor_x, landmark.y - sensor_y)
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
    use super::*;

    #[test]
    fn default_gate_threshold_is_chi2_99_percent() {
        let threshold = Gate::default().threshold().unwrap();
        assert!(
            (threshold - 9.210_340_371_976_18).abs() < 1e-9,
            "{threshold}"
        );
        assert_eq!(Gate::Off.threshold(), None);
        // 95 %: 5.991464547107979 (tables).
        let t95 = Gate::Probability(0.95).threshold().unwrap();
        assert!((t95 - 5.991_464_547_107_979).abs() < 1e-9);
    }

    #[test]
    fn measurement_model_with_offset() {
        // Robot at origin facing +y, lidar 1 m ahead at (0, 1); landmark at (1, 1):
        // range 1, world direction 0, bearing relative to heading -π/2.
        let state = Vector3::new(0.0, 0.0, std::f64::consts::FRAC_PI_2);
        let z = measurement_model(&state, Point::new(1.0, 1.0), 1.0);
        assert!((z[0] - 1.0).abs() < 1e-12);
        assert!((z[1] + std::f64::consts::FRAC_PI_2).abs() < 1e-12);
    }

    #[test]
    fn jacobian_h_undefined_on_the_landmark() {
        let state = Vector3::new(2.0, 3.0, 0.0);
        assert!(jacobian_h(&state, Point::new(2.0, 3.0), 0.0).is_none());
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

    #[test]
    fn the_scale_state_learns_a_5_percent_odometry_scale_error() {
        let model = ScaleModel {
            initial_std: 0.05,
            walk_std: 0.01,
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
            },
            ScaleModel {
                initial_std: f64::NAN,
                walk_std: 0.01,
            },
            ScaleModel {
                initial_std: -1.0,
                walk_std: 0.01,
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
