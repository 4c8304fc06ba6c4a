//! The chi-square arithmetic of the whole project, in one place: the CDF and quantile of
//! χ²(m) for any degrees of freedom ([`cdf`], [`quantile`]), the moments of χ²(m)
//! truncated by a gate ([`truncated_moments`]), and the two-sided bands that the
//! consistency tests compare with ([`sum_band`], [`mean_band`], [`truncated_mean_band`]).
//!
//! It knows nothing of filters: the verdicts built on these numbers are in
//! [`crate::consistency`]; the gate that uses [`quantile`] is [`crate::ekf::Gate`].
//!
//! # Sources and derivations
//!
//! - The χ²(m) distribution is Gamma(m/2, rate 1/2); its CDF and quantile come from
//!   `statrs` (regularised incomplete gamma, safeguarded Newton inversion), except for
//!   m = 2, where `F₂(x) = 1 - e^{-x/2}` and the quantile `-2 ln(1 - p)` are exact.
//! - Truncation (the distribution of the NIS of the observations a gate at `t` lets
//!   through). With `f_m` the χ²(m) density, `x f_m(x) = m f_{m+2}(x)`, so
//!
//!   ```text
//!   E[X   | X < t] = m F_{m+2}(t) / F_m(t)
//!   E[X^2 | X < t] = m (m+2) F_{m+4}(t) / F_m(t)
//!   ```
//!
//!   (derived in the project's noise-tuning notes, section d; for m = 2 and t = 9.21 the
//!   mean is 1.907, for t = 5.99 it is 1.685, against 2 ungated).
//! - Bands (Bar-Shalom, Li & Kirubarajan, *Estimation with Applications to Tracking and
//!   Navigation*, Wiley 2001, sec. 5.4): the sum of N independent χ²(m) draws is
//!   χ²(N m), so its two-sided `1 - α` band is `[χ²_{Nm}(α/2), χ²_{Nm}(1 - α/2)]`, and the
//!   band of the mean is that divided by N. For N = 50, m = 3 at 95 %: [2.36, 3.72].
//! - The mean of K *truncated* draws has no closed-form distribution. [`truncated_mean_band`]
//!   matches a gamma distribution to its exact mean μ_t and variance σ_t²/K (shape
//!   `K μ_t² / σ_t²`). Without a gate that gamma *is* χ²(K m)/K, so the band reduces to the
//!   exact one; with a gate it keeps the right skew that a normal approximation loses for
//!   small K, and tends to the normal band `μ_t ± z σ_t/√K` for large K (checked against a
//!   seeded Monte Carlo in the tests).

use statrs::distribution::{ChiSquared, ContinuousCDF, Gamma};

/// The two-sided confidence of the bands when none is asked for: 95 %.
pub const DEFAULT_CONFIDENCE: f64 = 0.95;

/// `P(X <= x)` for `X ~ χ²(dof)`; `None` for a non-positive or non-finite `dof`, or a NaN `x`.
pub fn cdf(dof: f64, x: f64) -> Option<f64> {
    if !(dof.is_finite() && dof > 0.0) || x.is_nan() {
        return None;
    }
    if x <= 0.0 {
        return Some(0.0);
    }
    if dof == 2.0 {
        return Some(-(-x / 2.0).exp_m1());
    }
    Some(ChiSquared::new(dof).ok()?.cdf(x))
}

/// `P(X > x)` for `X ~ χ²(dof)`, accurate in the far tail (for 2 dof exactly `e^{-x/2}`);
/// `None` like [`cdf`].
pub fn survival(dof: f64, x: f64) -> Option<f64> {
    if !(dof.is_finite() && dof > 0.0) || x.is_nan() {
        return None;
    }
    if x <= 0.0 {
        return Some(1.0);
    }
    if dof == 2.0 {
        return Some((-x / 2.0).exp());
    }
    Some(ChiSquared::new(dof).ok()?.sf(x))
}

/// The `p` quantile of χ²(dof), the `x` with `P(X <= x) = p`: 9.2103 for 2 dof at 0.99,
/// 5.9915 at 0.95. `None` for `p` outside (0, 1) or a bad `dof`.
pub fn quantile(dof: f64, p: f64) -> Option<f64> {
    if !(dof.is_finite() && dof > 0.0 && p > 0.0 && p < 1.0) {
        return None;
    }
    if dof == 2.0 {
        return Some(-2.0 * (-p).ln_1p());
    }
    let x = ChiSquared::new(dof).ok()?.inverse_cdf(p);
    x.is_finite().then_some(x)
}

/// The first two moments of `X ~ χ²(dof)` given `X < t` (the NIS that a gate at `t` lets
/// through), and the probability `F_dof(t)` of passing.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TruncatedMoments {
    /// `E[X | X < t]`.
    pub mean: f64,
    /// `Var[X | X < t]`.
    pub variance: f64,
    /// `P(X < t)`: the fraction of a consistent filter's observations the gate accepts.
    pub acceptance_probability: f64,
}

/// Moments of χ²(dof) truncated at `gate` (module doc); `gate = None` is no truncation
/// (mean `dof`, variance `2 dof`, acceptance 1). `None` for a bad `dof` or a gate that is
/// not a positive number.
pub fn truncated_moments(dof: f64, gate: Option<f64>) -> Option<TruncatedMoments> {
    if !(dof.is_finite() && dof > 0.0) {
        return None;
    }
    let Some(t) = gate else {
        return Some(TruncatedMoments {
            mean: dof,
            variance: 2.0 * dof,
            acceptance_probability: 1.0,
        });
    };
    if t.is_nan() || t <= 0.0 {
        return None;
    }
    if t.is_infinite() {
        return truncated_moments(dof, None);
    }
    let passing = cdf(dof, t)?;
    if passing <= 0.0 {
        return None;
    }
    let mean = dof * cdf(dof + 2.0, t)? / passing;
    let second = dof * (dof + 2.0) * cdf(dof + 4.0, t)? / passing;
    Some(TruncatedMoments {
        mean,
        variance: (second - mean * mean).max(0.0),
        acceptance_probability: passing,
    })
}

/// Two-sided `confidence` band of the SUM of `n_draws` independent χ²(dof) draws:
/// `[χ²_{n dof}(α/2), χ²_{n dof}(1 - α/2)]` with `α = 1 - confidence`. `None` when
/// `n_draws` is 0 or an argument is out of range.
pub fn sum_band(dof: f64, n_draws: u64, confidence: f64) -> Option<(f64, f64)> {
    if n_draws == 0 || !(confidence > 0.0 && confidence < 1.0) {
        return None;
    }
    let total = dof * n_draws as f64;
    let tail = (1.0 - confidence) / 2.0;
    Some((quantile(total, tail)?, quantile(total, 1.0 - tail)?))
}

/// Two-sided `confidence` band of the MEAN of `n_draws` independent χ²(dof) draws:
/// [`sum_band`] divided by `n_draws` (for 1000 draws of 2 dof at 95 %: [1.878, 2.126]).
pub fn mean_band(dof: f64, n_draws: u64, confidence: f64) -> Option<(f64, f64)> {
    let (low, high) = sum_band(dof, n_draws, confidence)?;
    let n = n_draws as f64;
    Some((low / n, high / n))
}

/// Two-sided `confidence` band of the mean of `n_draws` independent draws of χ²(dof)
/// truncated at `gate` (the time-averaged NIS of the observations a hard gate accepted),
/// by the moment-matched gamma of the module doc; `gate = None` gives [`mean_band`]
/// exactly. `None` when `n_draws` is 0 or an argument is out of range.
pub fn truncated_mean_band(
    dof: f64,
    gate: Option<f64>,
    n_draws: u64,
    confidence: f64,
) -> Option<(f64, f64)> {
    if n_draws == 0 || !(confidence > 0.0 && confidence < 1.0) {
        return None;
    }
    let moments = truncated_moments(dof, gate)?;
    if moments.variance <= 0.0 {
        return Some((moments.mean, moments.mean));
    }
    let n = n_draws as f64;
    // Gamma(shape, rate) with mean μ and variance σ²/n.
    let shape = n * moments.mean * moments.mean / moments.variance;
    let rate = n * moments.mean / moments.variance;
    let gamma = Gamma::new(shape, rate).ok()?;
    let tail = (1.0 - confidence) / 2.0;
    let (low, high) = (gamma.inverse_cdf(tail), gamma.inverse_cdf(1.0 - tail));
    (low.is_finite() && high.is_finite() && low <= high).then_some((low, high))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f64, b: f64, tol: f64) -> bool {
        (a - b).abs() <= tol
    }

    #[test]
    fn quantiles_match_tables() {
        // Standard tables: chi2(2) 0.99 -> 9.2103, 0.95 -> 5.9915; chi2(3) 0.975 -> 9.3484,
        // 0.025 -> 0.2158; chi2(1) 0.95 -> 3.8415; chi2(150) 0.025 -> 117.98, 0.975 -> 185.80.
        assert!(close(quantile(2.0, 0.99).unwrap(), 9.2103, 1e-4));
        assert!(close(quantile(2.0, 0.95).unwrap(), 5.9915, 1e-4));
        assert!(close(quantile(3.0, 0.975).unwrap(), 9.3484, 1e-4));
        assert!(close(quantile(3.0, 0.025).unwrap(), 0.2158, 1e-4));
        assert!(close(quantile(1.0, 0.95).unwrap(), 3.8415, 1e-4));
        assert!(close(quantile(150.0, 0.025).unwrap(), 117.98, 0.01));
        assert!(close(quantile(150.0, 0.975).unwrap(), 185.80, 0.01));
        // The closed form for 2 dof agrees with the general inversion.
        let general = ChiSquared::new(2.0).unwrap().inverse_cdf(0.99);
        assert!(close(quantile(2.0, 0.99).unwrap(), general, 1e-8));
        assert_eq!(quantile(2.0, 1.0), None);
        assert_eq!(quantile(2.0, 0.0), None);
        assert_eq!(quantile(0.0, 0.5), None);
    }

    #[test]
    fn cdf_and_survival_are_complements_and_invert_the_quantile() {
        for dof in [1.0, 2.0, 3.0, 6.0] {
            for p in [0.01, 0.5, 0.95, 0.999] {
                let x = quantile(dof, p).unwrap();
                assert!(close(cdf(dof, x).unwrap(), p, 1e-9), "dof {dof} p {p}");
                assert!(close(survival(dof, x).unwrap(), 1.0 - p, 1e-9));
            }
        }
        assert_eq!(cdf(2.0, -1.0), Some(0.0));
        assert_eq!(survival(2.0, 0.0), Some(1.0));
        // 2 dof: exactly 1 % of a consistent filter's NIS lies above 9.21.
        assert!(close(
            survival(2.0, 9.210_340_371_976_18).unwrap(),
            0.01,
            1e-12
        ));
    }

    #[test]
    fn truncated_moments_match_the_closed_form_for_2_dof() {
        // Notes, section d: t = 5.99 -> mean 1.685, var 2.011; t = 9.21 -> 1.907, 3.135;
        // t = 13.82 -> 1.986, 3.809.
        for (t, mean, var) in [
            (5.99, 1.685, 2.011),
            (9.21, 1.907, 3.135),
            (13.82, 1.986, 3.809),
        ] {
            let m = truncated_moments(2.0, Some(t)).unwrap();
            assert!(close(m.mean, mean, 1e-3), "t {t}: {m:?}");
            assert!(close(m.variance, var, 2e-3), "t {t}: {m:?}");
            // The issue's closed form (2 - (t+2) e^{-t/2}) / p.
            let p = 1.0 - (-t / 2.0).exp();
            let closed = (2.0 - (t + 2.0) * (-t / 2.0).exp()) / p;
            assert!(close(m.mean, closed, 1e-12), "t {t}");
            assert!(close(m.acceptance_probability, p, 1e-12));
        }
        let open = truncated_moments(3.0, None).unwrap();
        assert_eq!((open.mean, open.variance), (3.0, 6.0));
        assert_eq!(truncated_moments(2.0, Some(0.0)), None);
        assert_eq!(truncated_moments(2.0, Some(f64::NAN)), None);
    }

    #[test]
    fn truncated_moments_match_a_numerical_integral_for_3_dof() {
        // Midpoint rule on the chi2(3) density up to t = 7.81 (the 95 % point).
        let t = 7.814_727_903_251_178;
        let density =
            |x: f64| (x.sqrt() * (-x / 2.0).exp()) / (2.0_f64.sqrt() * 1.772_453_850_905_516);
        let n = 200_000;
        let h = t / n as f64;
        let (mut p0, mut p1, mut p2) = (0.0, 0.0, 0.0);
        for i in 0..n {
            let x = (i as f64 + 0.5) * h;
            let f = density(x) * h;
            p0 += f;
            p1 += x * f;
            p2 += x * x * f;
        }
        let m = truncated_moments(3.0, Some(t)).unwrap();
        assert!(close(m.acceptance_probability, 0.95, 1e-4), "{m:?}");
        assert!(close(m.mean, p1 / p0, 1e-4), "{m:?} vs {}", p1 / p0);
        assert!(
            close(m.variance, p2 / p0 - (p1 / p0).powi(2), 1e-3),
            "{m:?}"
        );
    }

    #[test]
    fn bands_match_the_book_and_the_notes() {
        // Bar-Shalom et al.: N = 50 runs, n = 2 -> [1.5, 2.6]; n = 3 -> [2.36, 3.72];
        // one run of 1000 NIS of 2 dof -> [1.878, 2.126] (notes, section e).
        let (low, high) = mean_band(2.0, 50, 0.95).unwrap();
        assert!(
            close(low, 1.48, 0.01) && close(high, 2.59, 0.01),
            "{low} {high}"
        );
        let (low, high) = mean_band(3.0, 50, 0.95).unwrap();
        assert!(
            close(low, 2.36, 0.01) && close(high, 3.72, 0.01),
            "{low} {high}"
        );
        let (low, high) = mean_band(2.0, 1000, 0.95).unwrap();
        assert!(
            close(low, 1.878, 1e-3) && close(high, 2.126, 1e-3),
            "{low} {high}"
        );
        let (low, high) = sum_band(3.0, 1, 0.95).unwrap();
        assert!(close(low, 0.2158, 1e-4) && close(high, 9.3484, 1e-4));
        assert_eq!(sum_band(2.0, 0, 0.95), None);
        assert_eq!(sum_band(2.0, 10, 1.0), None);
    }

    #[test]
    fn ungated_truncated_band_is_the_exact_band() {
        for (dof, n) in [(2.0, 1), (2.0, 37), (3.0, 1000)] {
            let exact = mean_band(dof, n, 0.95).unwrap();
            let gamma = truncated_mean_band(dof, None, n, 0.95).unwrap();
            assert!(close(exact.0, gamma.0, 1e-6) && close(exact.1, gamma.1, 1e-6));
        }
    }

    #[test]
    fn truncated_band_covers_95_percent_of_simulated_means() {
        // Draws of chi2(2) by inversion (-2 ln U), truncated at 9.21 by rejection; means of
        // K = 20 and K = 500 draws must fall inside the band about 95 % of the time.
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let t = quantile(2.0, 0.99).unwrap();
        for k in [20u64, 500] {
            let band = truncated_mean_band(2.0, Some(t), k, 0.95).unwrap();
            let trials = 4000;
            let mut inside = 0;
            for _ in 0..trials {
                let mut sum = 0.0;
                let mut drawn = 0;
                while drawn < k {
                    let x = -2.0 * (1.0 - rng.random::<f64>()).ln();
                    if x < t {
                        sum += x;
                        drawn += 1;
                    }
                }
                let mean = sum / k as f64;
                inside += usize::from(mean >= band.0 && mean <= band.1);
            }
            let coverage = inside as f64 / trials as f64;
            assert!(
                (coverage - 0.95).abs() < 0.015,
                "K {k}: {coverage} {band:?}"
            );
            // The band sits around the truncated mean 1.907, not around 2.
            assert!(band.0 < 1.907 && 1.907 < band.1);
        }
    }
}
