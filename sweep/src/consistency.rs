//! Monte-Carlo consistency tests of the EKF (Bar-Shalom, Li & Kirubarajan 2001, sec. 5.4).
//!
//! NEES. With M runs of one setting and the NEES ε_k^i = e_k' P_k⁻¹ e_k of run i at control
//! tick k (n = 3 states), a consistent filter has M ε̄_k = Σ_i ε_k^i ~ χ²(n M). At every tick
//! the sum over the M_k runs still running there (runs end at different ticks; undefined
//! NEES, NaN, is left out) is compared with the two-sided 95% interval
//! [χ²_{0.025}(n M_k), χ²_{0.975}(n M_k)]. The verdict rule, ours (the book leaves it to the
//! reader): **consistent** when at least [`CONSISTENT_FRACTION`] = 90% of the ticks are
//! inside the band (95% are expected; ticks are correlated, so a little slack), otherwise
//! **overconfident** when more ticks lie above the band than below it (P too small), else
//! **underconfident**.
//!
//! NIS. Over all K accepted updates of the M runs (measurement dimension m = 2), the sum of
//! NIS is χ²(m K) for a consistent filter, so the mean NIS is compared with
//! [χ²_{0.025}(m K), χ²_{0.975}(m K)] / K: inside is consistent, above overconfident, below
//! underconfident. The per-run sums come from the summary (`nis_mean · updates`).
//!
//! No IO; the quantiles come from `statrs`.

use serde::Serialize;
use statrs::distribution::{ChiSquared, ContinuousCDF};

/// Fraction of ticks inside the NEES band for the verdict `consistent`.
pub const CONSISTENT_FRACTION: f64 = 0.9;

/// The verdict of a consistency test.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Verdict {
    /// The statistic stays inside the 95% band.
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

/// The Monte-Carlo NEES test of one setting.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct NeesTest {
    /// Runs in the test.
    pub runs: usize,
    /// Ticks with at least one defined NEES.
    pub ticks: usize,
    /// Fraction of ticks with Σ ε_k inside the band.
    pub fraction_inside: f64,
    /// Fraction above it.
    pub fraction_above: f64,
    /// Fraction below it.
    pub fraction_below: f64,
    /// Mean over ticks of the per-tick average NEES (n = 3 if consistent).
    pub mean_nees: f64,
    /// The band of the per-tick average NEES when every run is running: χ²(n M)/M.
    pub band_full: (f64, f64),
    /// The verdict.
    pub verdict: Verdict,
}

/// The NIS test of one setting.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct NisTest {
    /// Accepted updates K over all runs.
    pub updates: u64,
    /// Mean NIS over them (m = 2 if consistent).
    pub mean_nis: f64,
    /// The two-sided 95% band of the mean NIS.
    pub band: (f64, f64),
    /// The verdict.
    pub verdict: Verdict,
}

/// The NEES test over `series` (one NEES per control tick per run, NaN where undefined)
/// with `state_dim` states. `None` when no tick has a defined NEES.
pub fn nees_test(series: &[&[f64]], state_dim: usize) -> Option<NeesTest> {
    let mut sums = NeesSums::default();
    for run in series {
        sums.add_run(run);
    }
    sums.test(state_dim)
}

/// The per-tick sums Σ_i ε_k^i and counts M_k of the NEES test, fed one run at a time, so
/// that a setting's runs need not all be in memory (a run's series is one number per control
/// tick). Fed in run order it adds the same numbers in the same order as [`nees_test`] over
/// all the series at once: the same bits.
#[derive(Debug, Clone, Default)]
pub struct NeesSums {
    sums: Vec<f64>,
    counts: Vec<usize>,
    runs: usize,
}

impl NeesSums {
    /// Adds one run's NEES series (NaN where undefined).
    pub fn add_run(&mut self, series: &[f64]) {
        self.runs += 1;
        if series.len() > self.sums.len() {
            self.sums.resize(series.len(), 0.0);
            self.counts.resize(series.len(), 0);
        }
        for (k, nees) in series.iter().enumerate() {
            if nees.is_finite() {
                self.sums[k] += nees;
                self.counts[k] += 1;
            }
        }
    }

    /// The test over the runs added, with `state_dim` states. `None` when no tick has a
    /// defined NEES.
    pub fn test(&self, state_dim: usize) -> Option<NeesTest> {
        let mut bands: std::collections::BTreeMap<usize, (f64, f64)> = Default::default();
        let (mut ticks, mut inside, mut above, mut below) = (0usize, 0usize, 0usize, 0usize);
        let mut sum_of_means = 0.0;
        for (&sum, &m_k) in self.sums.iter().zip(&self.counts) {
            if m_k == 0 {
                continue;
            }
            let band = match bands.get(&m_k) {
                Some(band) => *band,
                None => {
                    let band = chi2_band((state_dim * m_k) as f64)?;
                    bands.insert(m_k, band);
                    band
                }
            };
            ticks += 1;
            sum_of_means += sum / m_k as f64;
            if sum < band.0 {
                below += 1;
            } else if sum > band.1 {
                above += 1;
            } else {
                inside += 1;
            }
        }
        if ticks == 0 {
            return None;
        }
        let fraction = |n: usize| n as f64 / ticks as f64;
        let runs = self.runs;
        let full = chi2_band((state_dim * runs) as f64)?;
        Some(NeesTest {
            runs,
            ticks,
            fraction_inside: fraction(inside),
            fraction_above: fraction(above),
            fraction_below: fraction(below),
            mean_nees: sum_of_means / ticks as f64,
            band_full: (full.0 / runs as f64, full.1 / runs as f64),
            verdict: nees_verdict(fraction(inside), above, below),
        })
    }
}

/// The NIS test over runs given as (mean NIS, accepted updates), with `measurement_dim`
/// components per update. `None` without any update.
pub fn nis_test(runs: &[(f64, u64)], measurement_dim: usize) -> Option<NisTest> {
    let updates: u64 = runs.iter().map(|&(_, k)| k).sum();
    if updates == 0 {
        return None;
    }
    let sum: f64 = runs.iter().map(|&(mean, k)| mean * k as f64).sum();
    let (low, high) = chi2_band((measurement_dim as u64 * updates) as f64)?;
    let k = updates as f64;
    let band = (low / k, high / k);
    let mean_nis = sum / k;
    let verdict = if mean_nis > band.1 {
        Verdict::Overconfident
    } else if mean_nis < band.0 {
        Verdict::Underconfident
    } else {
        Verdict::Consistent
    };
    Some(NisTest {
        updates,
        mean_nis,
        band,
        verdict,
    })
}

/// The two-sided 95% interval of χ²(dof).
pub fn chi2_band(dof: f64) -> Option<(f64, f64)> {
    let chi2 = ChiSquared::new(dof).ok()?;
    let (low, high) = (chi2.inverse_cdf(0.025), chi2.inverse_cdf(0.975));
    (low.is_finite() && high.is_finite() && low < high).then_some((low, high))
}

fn nees_verdict(fraction_inside: f64, above: usize, below: usize) -> Verdict {
    if fraction_inside >= CONSISTENT_FRACTION {
        Verdict::Consistent
    } else if above > below {
        Verdict::Overconfident
    } else {
        Verdict::Underconfident
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_distr::{ChiSquared as ChiSquaredSampler, Distribution};

    /// M runs of `ticks` NEES values, each χ²(3) scaled by `scale` (1 = consistent).
    fn synthetic(runs: usize, ticks: usize, scale: f64) -> Vec<Vec<f64>> {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let chi2 = ChiSquaredSampler::new(3.0).expect("chi2");
        (0..runs)
            .map(|_| (0..ticks).map(|_| scale * chi2.sample(&mut rng)).collect())
            .collect()
    }

    fn test_of(series: &[Vec<f64>]) -> NeesTest {
        let slices: Vec<&[f64]> = series.iter().map(Vec::as_slice).collect();
        nees_test(&slices, 3).expect("test")
    }

    #[test]
    fn chi2_band_matches_tables() {
        // chi2(3): 0.2158, 9.3484; chi2(150): 117.98, 185.80 (standard tables).
        let (low, high) = chi2_band(3.0).expect("band");
        assert!(
            (low - 0.2158).abs() < 1e-3 && (high - 9.3484).abs() < 1e-3,
            "{low} {high}"
        );
        let (low, high) = chi2_band(150.0).expect("band");
        assert!(
            (low - 117.98).abs() < 0.05 && (high - 185.80).abs() < 0.05,
            "{low} {high}"
        );
    }

    #[test]
    fn consistent_nees_is_consistent() {
        let test = test_of(&synthetic(20, 500, 1.0));
        assert_eq!(test.verdict, Verdict::Consistent, "{test:?}");
        assert!((test.fraction_inside - 0.95).abs() < 0.03, "{test:?}");
        assert!((test.mean_nees - 3.0).abs() < 0.1, "{test:?}");
        assert_eq!((test.runs, test.ticks), (20, 500));
    }

    #[test]
    fn too_large_nees_is_overconfident_and_too_small_underconfident() {
        let over = test_of(&synthetic(20, 500, 2.0));
        assert_eq!(over.verdict, Verdict::Overconfident, "{over:?}");
        assert!(over.fraction_above > 0.9, "{over:?}");
        let under = test_of(&synthetic(20, 500, 0.5));
        assert_eq!(under.verdict, Verdict::Underconfident, "{under:?}");
        assert!(under.fraction_below > 0.9, "{under:?}");
    }

    #[test]
    fn runs_that_end_early_and_nan_ticks_shrink_m_k() {
        // Two runs; the second ends after 2 ticks, the first has NaN at tick 0.
        // Tick 0: only run 2 (M=1, sum 3); tick 1: both (sum 6); tick 2: run 1 alone (sum 50).
        let a = [f64::NAN, 3.0, 50.0];
        let b = [3.0, 3.0];
        let test = nees_test(&[&a, &b], 3).expect("test");
        assert_eq!(test.ticks, 3);
        assert!((test.fraction_above - 1.0 / 3.0).abs() < 1e-12, "{test:?}");
        assert!((test.fraction_inside - 2.0 / 3.0).abs() < 1e-12, "{test:?}");
        assert!((test.mean_nees - (3.0 + 3.0 + 50.0) / 3.0).abs() < 1e-12);
        assert_eq!(test.verdict, Verdict::Overconfident);
        assert!(nees_test(&[&[f64::NAN][..]], 3).is_none());
        assert!(nees_test(&[], 3).is_none());
    }

    #[test]
    fn nis_verdicts() {
        // K = 1000 updates, m = 2: the band of the mean is about 2 ± 0.124.
        let consistent = nis_test(&[(2.05, 500), (1.95, 500)], 2).expect("test");
        assert_eq!(consistent.verdict, Verdict::Consistent, "{consistent:?}");
        assert!((consistent.mean_nis - 2.0).abs() < 1e-12);
        assert!((consistent.band.0 - 1.877).abs() < 0.01, "{consistent:?}");
        assert!((consistent.band.1 - 2.127).abs() < 0.01, "{consistent:?}");
        let over = nis_test(&[(2.5, 1000)], 2).expect("test");
        assert_eq!(over.verdict, Verdict::Overconfident);
        let under = nis_test(&[(1.5, 1000)], 2).expect("test");
        assert_eq!(under.verdict, Verdict::Underconfident);
        assert!(nis_test(&[(0.0, 0)], 2).is_none());
    }
}
