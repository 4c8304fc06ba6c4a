//! Consistency verdicts of the filter: the [`Verdict`] type and the tests that produce
//! it, for one run ([`nis_verdict`], the time-averaged NIS of the accepted observations,
//! correct under a hard gate) and over Monte-Carlo runs ([`monte_carlo_verdict`] per
//! tick, [`nees_verdict`] for NEES series). The replay, the tuner and the sweep all call
//! these, so that "consistent" means one thing in the project.
//!
//! The numbers come from [`crate::chi_square`]; nothing here runs a filter or reads data.
//!
//! # Tests (Bar-Shalom, Li & Kirubarajan 2001, sec. 5.4)
//!
//! - **NIS of one run.** The mean of the K accepted NIS values of `m` dof each. Without
//!   a gate (or with a soft gate that rejects nothing) it is χ²(Km)/K for a consistent
//!   filter. Under a hard gate at `t` only NIS < t are accepted, so the mean is that of K
//!   draws of χ²(m) truncated at t (mean 1.907 for m = 2, t = 9.21, not 2): the band is
//!   [`crate::chi_square::truncated_mean_band`]. Comparing with 2 instead calls a consistent
//!   gated filter underconfident once K is in the thousands (the band at K = 1000 is
//!   about [1.80, 2.02]), and lets an overconfident one pass.
//! - **Monte Carlo per tick.** At each tick the values of the M_k runs that have one are
//!   summed; their mean is compared with the band of the mean of M_k draws (truncated when
//!   gated). The verdict rule is ours (the book leaves it to the reader): **consistent**
//!   when at least [`CONSISTENT_FRACTION`] of the ticks lie inside (95 % are expected,
//!   ticks are correlated, so some slack), otherwise **overconfident** when more ticks lie
//!   above the band than below it (the covariance is too small), else **underconfident**.
//!
//! A single real run usually fails the tight one-run band (notes, section e): use it as
//! a trend, and the Monte-Carlo test on simulated data as the pass mark.
//!
//! # When NEES and NIS disagree
//!
//! The two tests look at different errors: the NEES at the state error against `P`, the
//! NIS at the innovation against `S = H P Hᵀ + R`. [`what_disagreement_means`] says in
//! words what a disagreement between them means. The mean NEES of one run (3 dof) is
//! judged by a factor, not a band (its samples are correlated over seconds, so no χ²
//! band of the mean applies): above [`NEES_FACTOR`] × 3 overconfident, below 3 /
//! [`NEES_FACTOR`] underconfident. The telling case is a NEES too large beside a NIS
//! too small: the estimate agrees with the measurements better than with the truth, which
//! no choice of `Q` and `R` can cause or cure: an error the measurements cannot see (the
//! landmark map, a sensor's offset or calibration, measurement errors that persist over
//! time, the truth's own reference point).

use serde::Serialize;

use crate::chi_square::{self, DEFAULT_CONFIDENCE};

/// Fraction of ticks inside the band for the Monte-Carlo verdict `consistent`.
pub const CONSISTENT_FRACTION: f64 = 0.9;

/// The verdict of a consistency test.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Verdict {
    /// The statistic is inside its band.
    Consistent,
    /// The statistic is too large: the filter's covariance is too small.
    Overconfident,
    /// The statistic is too small: the filter's covariance is too large.
    Underconfident,
}

impl std::fmt::Display for Verdict {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Verdict::Consistent => "consistent",
            Verdict::Overconfident => "overconfident",
            Verdict::Underconfident => "underconfident",
        })
    }
}

/// Normalised estimation error squared `eᵀ P⁻¹ e` with `e = estimate - truth`
/// (heading error wrapped); `None` when `covariance` is not positive definite.
pub fn nees(
    estimate: geometry::Pose,
    covariance: &nalgebra::Matrix3<f64>,
    truth: geometry::Pose,
) -> Option<f64> {
    let error = nalgebra::Vector3::new(
        estimate.x - truth.x,
        estimate.y - truth.y,
        geometry::wrap_angle(estimate.heading - truth.heading),
    );
    let cholesky = ((covariance + covariance.transpose()) * 0.5).cholesky()?;
    let value = error.dot(&cholesky.solve(&error));
    value.is_finite().then_some(value)
}

/// The factor by which one run's mean NEES may miss its dof before it counts as over- or
/// underconfident (module doc, "When NEES and NIS disagree").
pub const NEES_FACTOR: f64 = 1.5;

/// One run's mean NEES of `dof` components judged by [`NEES_FACTOR`].
pub fn nees_judgement(mean_nees: f64, dof: f64) -> Verdict {
    if mean_nees > NEES_FACTOR * dof {
        Verdict::Overconfident
    } else if mean_nees < dof / NEES_FACTOR {
        Verdict::Underconfident
    } else {
        Verdict::Consistent
    }
}

/// In words, what it means that one run's mean NEES (3 dof, [`nees_judgement`]) and its NIS
/// verdict disagree (module doc); `None` when they agree or one is missing.
pub fn what_disagreement_means(nees_mean: Option<f64>, nis: Option<&NisVerdict>) -> Option<String> {
    use Verdict::{Consistent, Overconfident, Underconfident};
    let nees_mean = nees_mean.filter(|v| v.is_finite())?;
    let nis = nis?;
    let nees = nees_judgement(nees_mean, 3.0);
    let meaning = match (nees, nis.verdict) {
        (Overconfident, Underconfident) => {
            "the state error is larger than the covariance says while the innovations are \
             smaller than S says: the estimate agrees with the measurements better than with \
             the truth, an error the measurements cannot see (the landmark map, a sensor \
             offset or calibration, measurement errors that persist over time, the truth's \
             reference point); raising Q or R trades one test for the other"
        }
        (Overconfident, Consistent) => {
            "the state error is larger than the covariance says while the innovations are as \
             S says: the filter is overconfident where the measurements see it weakly (Q too \
             small between observations), or the truth disagrees with the measurements"
        }
        (Underconfident, Overconfident) => {
            "the state error is smaller than the covariance says while the innovations are \
             larger than S says: R too small or outliers the gate lets in, and Q too large"
        }
        (Underconfident, Consistent) => {
            "the state error is smaller than the covariance says while the innovations are as \
             S says: Q is too large where the measurements see it weakly"
        }
        (Consistent, Overconfident) => {
            "the state error is as the covariance says while the innovations are larger than \
             S says: R is too small, or outliers the gate lets in"
        }
        (Consistent, Underconfident) => {
            "the state error is as the covariance says while the innovations are smaller than \
             S says: R is too large"
        }
        (Overconfident, Overconfident)
        | (Underconfident, Underconfident)
        | (Consistent, Consistent) => return None,
    };
    Some(format!(
        "NEES {nees} (mean {nees_mean:.2} against 3) but NIS {} (mean {:.3} against {:.3}): {meaning}",
        nis.verdict, nis.mean_nis, nis.expected_mean
    ))
}

/// The one-run NIS test: what was measured, what a consistent filter gives, the verdict.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct NisVerdict {
    /// The verdict.
    pub verdict: Verdict,
    /// The mean NIS of the accepted observations.
    pub mean_nis: f64,
    /// How many observations it averages.
    pub n_observations: u64,
    /// The mean a consistent filter has under this gate (2 dof: 2 ungated, 1.907 at 9.21).
    pub expected_mean: f64,
    /// The two-sided 95 % band of the mean for `n_observations` observations.
    pub band: (f64, f64),
}

/// Judges the mean NIS of `k_accepted` observations of `dof` components each, of which
/// only those with NIS below `truncation` could be accepted (the hard gate's threshold,
/// [`crate::ekf::Gate::rejection_threshold`]; `None` when nothing was rejected). `None`
/// without observations or with a bad argument.
pub fn nis_verdict(
    mean_accepted_nis: f64,
    k_accepted: u64,
    dof: f64,
    truncation: Option<f64>,
) -> Option<NisVerdict> {
    if !mean_accepted_nis.is_finite() {
        return None;
    }
    let moments = chi_square::truncated_moments(dof, truncation)?;
    let band = chi_square::truncated_mean_band(dof, truncation, k_accepted, DEFAULT_CONFIDENCE)?;
    Some(NisVerdict {
        verdict: classify(mean_accepted_nis, band),
        mean_nis: mean_accepted_nis,
        n_observations: k_accepted,
        expected_mean: moments.mean,
        band,
    })
}

/// The Monte-Carlo test over ticks.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct MonteCarloVerdict {
    /// The verdict (module doc).
    pub verdict: Verdict,
    /// Ticks with at least one value.
    pub ticks: usize,
    /// Fraction of those ticks whose mean lies inside the band.
    pub fraction_inside: f64,
    /// Fraction above the band.
    pub fraction_above: f64,
    /// Fraction below the band.
    pub fraction_below: f64,
    /// Mean over ticks of the per-tick mean (`dof`, or the truncated mean, if consistent).
    pub mean: f64,
    /// The mean a consistent filter has.
    pub expected_mean: f64,
}

/// The per-tick Monte-Carlo test: `values_by_tick[k]` holds the statistic of every run
/// that has one at tick `k` (NEES of `dof` = n states; or the accepted NIS of `dof` = m
/// under a gate truncating at `truncation`). Non-finite values are left out. `None` when
/// no tick has a value or an argument is bad.
pub fn monte_carlo_verdict<'a>(
    values_by_tick: impl IntoIterator<Item = &'a [f64]>,
    dof: f64,
    truncation: Option<f64>,
) -> Option<MonteCarloVerdict> {
    let sums = values_by_tick.into_iter().map(|values| {
        values
            .iter()
            .filter(|v| v.is_finite())
            .fold((0.0, 0u64), |(sum, n), v| (sum + v, n + 1))
    });
    monte_carlo_verdict_of_sums(sums, dof, truncation)
}

/// [`monte_carlo_verdict`] from each tick's (sum of the finite values, how many), for a
/// caller that sums the runs as they come instead of keeping them (the sweep). Ticks with
/// no value (count 0) are left out.
pub fn monte_carlo_verdict_of_sums(
    sums_by_tick: impl IntoIterator<Item = (f64, u64)>,
    dof: f64,
    truncation: Option<f64>,
) -> Option<MonteCarloVerdict> {
    let expected_mean = chi_square::truncated_moments(dof, truncation)?.mean;
    let mut bands: std::collections::BTreeMap<u64, (f64, f64)> = Default::default();
    let (mut ticks, mut inside, mut above, mut below) = (0usize, 0usize, 0usize, 0usize);
    let mut sum_of_means = 0.0;
    for (sum, count) in sums_by_tick {
        if count == 0 {
            continue;
        }
        let band = match bands.get(&count) {
            Some(band) => *band,
            None => {
                let band =
                    chi_square::truncated_mean_band(dof, truncation, count, DEFAULT_CONFIDENCE)?;
                bands.insert(count, band);
                band
            }
        };
        let mean = sum / count as f64;
        ticks += 1;
        sum_of_means += mean;
        match classify(mean, band) {
            Verdict::Consistent => inside += 1,
            Verdict::Overconfident => above += 1,
            Verdict::Underconfident => below += 1,
        }
    }
    if ticks == 0 {
        return None;
    }
    let fraction = |n: usize| n as f64 / ticks as f64;
    let verdict = if fraction(inside) >= CONSISTENT_FRACTION {
        Verdict::Consistent
    } else if above > below {
        Verdict::Overconfident
    } else {
        Verdict::Underconfident
    };
    Some(MonteCarloVerdict {
        verdict,
        ticks,
        fraction_inside: fraction(inside),
        fraction_above: fraction(above),
        fraction_below: fraction(below),
        mean: sum_of_means / ticks as f64,
        expected_mean,
    })
}

/// [`monte_carlo_verdict`] of NEES series given per run (`series[run][tick]`, NaN where
/// undefined; runs may end at different ticks) for a filter with `state_dim` states.
pub fn nees_verdict(series: &[&[f64]], state_dim: usize) -> Option<MonteCarloVerdict> {
    let longest = series.iter().map(|s| s.len()).max()?;
    let by_tick: Vec<Vec<f64>> = (0..longest)
        .map(|k| series.iter().filter_map(|s| s.get(k).copied()).collect())
        .collect();
    monte_carlo_verdict(by_tick.iter().map(Vec::as_slice), state_dim as f64, None)
}

/// Inside, above or below `band`.
fn classify(value: f64, band: (f64, f64)) -> Verdict {
    if value > band.1 {
        Verdict::Overconfident
    } else if value < band.0 {
        Verdict::Underconfident
    } else {
        Verdict::Consistent
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_gated_consistent_mean_is_consistent_and_2_is_not() {
        // 5000 accepted observations under the 99 % gate: a consistent filter averages
        // 1.907; the naive target 2 is outside the band (above it).
        let t = chi_square::quantile(2.0, 0.99).unwrap();
        let v = nis_verdict(1.91, 5000, 2.0, Some(t)).unwrap();
        assert_eq!(v.verdict, Verdict::Consistent, "{v:?}");
        assert!((v.expected_mean - 1.907).abs() < 1e-3);
        let naive = nis_verdict(2.0, 5000, 2.0, Some(t)).unwrap();
        assert_eq!(naive.verdict, Verdict::Overconfident, "{naive:?}");
        // Ungated, 2.0 is consistent and 1.91 is underconfident.
        assert_eq!(
            nis_verdict(2.0, 5000, 2.0, None).unwrap().verdict,
            Verdict::Consistent
        );
        assert_eq!(
            nis_verdict(1.91, 5000, 2.0, None).unwrap().verdict,
            Verdict::Underconfident
        );
        assert!(nis_verdict(2.0, 0, 2.0, None).is_none());
        assert!(nis_verdict(f64::NAN, 10, 2.0, None).is_none());
    }

    #[test]
    fn nees_series_with_gaps() {
        // Tick 0: one value 3 (inside chi2(3)/1); tick 1: two values 3, 3; tick 2: 50 alone.
        let a = [f64::NAN, 3.0, 50.0];
        let b = [3.0, 3.0];
        let v = nees_verdict(&[&a, &b], 3).unwrap();
        assert_eq!(v.ticks, 3);
        assert!((v.fraction_above - 1.0 / 3.0).abs() < 1e-12, "{v:?}");
        assert_eq!(v.verdict, Verdict::Overconfident);
        assert!(nees_verdict(&[], 3).is_none());
        assert!(nees_verdict(&[&[f64::NAN][..]], 3).is_none());
    }
}
