//! The outlier gate of the filter: [`Gate`] (off, a hard χ² gate, or Chang's soft
//! inflation, optionally adaptive), its thresholds ([`Gate::threshold`],
//! [`Gate::rejection_threshold`]), what it decides for one NIS ([`GateDecision`]), and
//! the robust NIS scale of the recent observations by which an adaptive gate
//! multiplies its thresholds (kept by the filter, [`crate::ekf::Ekf`]).
//!
//! The filter computes the NIS and applies the decision ([`crate::ekf::Ekf::correct`]);
//! this module only decides.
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
//!   [`crate::ekf::Ekf::reinitialise`].
//! - No outright rejection by default: on MRCLAM with the variances 25 times too small
//!   even a reject threshold at the 1 - 10⁻⁶ quantile (27.6) lets the filter diverge.
//!
//! Measured (tests `mrclam` and `synthetic`, figures in the report of issue 15): on
//! MRCLAM with the README's variances the default beats no gate on every axis (heading
//! RMSE 0.107 against 0.126 rad) and is close to the hard gate (0.105), and with the
//! variances 25 times too small it stays at no gate's level or better where the hard gate
//! diverges. Inflated observations count as accepted, and apart in
//! [`crate::ekf::EkfStats::inflated`].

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
    /// The soft 99 % gate without outright rejection (why: module doc, "Gating").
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

/// The NIS of the last [`RecentNis::CAPACITY`] usable observations, for the adaptive
/// gate's robust scale.
#[derive(Debug, Clone, PartialEq, Default)]
pub(crate) struct RecentNis {
    values: std::collections::VecDeque<f64>,
}

impl RecentNis {
    /// How many observations the scale looks back over.
    const CAPACITY: usize = 50;
    /// Fewer than this, and the scale is 1.
    const MIN_VALUES: usize = 10;
    /// The median of χ²(2), 2 ln 2.
    const CHI2_2_MEDIAN: f64 = 2.0 * std::f64::consts::LN_2;

    pub(crate) fn push(&mut self, nis: f64) {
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
    pub(crate) fn scale(&self) -> f64 {
        if self.values.len() < Self::MIN_VALUES {
            return 1.0;
        }
        // On the stack: this runs for every observation, and a Vec here was the filter's
        // one heap allocation per correction (dhat). Values that compare equal under
        // total_cmp are bitwise equal, so the unstable sort gives the same order.
        let mut window = [0.0; Self::CAPACITY];
        let n = self.values.len();
        for (slot, value) in window.iter_mut().zip(&self.values) {
            *slot = *value;
        }
        let sorted = &mut window[..n];
        sorted.sort_unstable_by(f64::total_cmp);
        let median = if n % 2 == 1 {
            sorted[n / 2]
        } else {
            0.5 * (sorted[n / 2 - 1] + sorted[n / 2])
        };
        (median / Self::CHI2_2_MEDIAN).max(1.0)
    }
}

/// The χ²(2) quantile of a gate probability; NaN outside (0, 1).
fn nis_quantile(p: f64) -> f64 {
    crate::chi_square::quantile(2.0, p).unwrap_or(f64::NAN)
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
}
