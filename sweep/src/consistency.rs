//! Monte-Carlo consistency tests of the EKF over the runs of one sweep setting, the
//! sweep's side of [`estimator::consistency`] (which has the tests, bands and verdict
//! rules, Bar-Shalom, Li & Kirubarajan 2001, sec. 5.4: "consistent" means one thing in
//! the project).
//!
//! NEES: with M runs and n = 3 states the per-tick average NEES of the M_k runs still
//! running at tick k is judged against the band of the mean of M_k draws of χ²(n)
//! ([`estimator::monte_carlo_verdict_of_sums`]); the runs are summed as they come
//! ([`NeesSums`]), so that a setting's runs need not all be in memory.
//!
//! NIS: the mean NIS of all K accepted updates (m = 2) against the band of a consistent
//! filter under the setting's gate ([`estimator::nis_verdict`]: truncated where the gate
//! drops observations).
//!
//! No IO.

use serde::Serialize;

pub use estimator::consistency::{CONSISTENT_FRACTION, Verdict};

/// The Monte-Carlo NEES test of one setting.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct NeesTest {
    /// Runs in the test.
    pub runs: usize,
    /// Ticks with at least one defined NEES.
    pub ticks: usize,
    /// Fraction of ticks whose average NEES is inside the band.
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
    /// Mean NIS over them (m = 2 if consistent and ungated).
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

/// The per-tick sums Σ_i ε_k^i and counts M_k of the NEES test, fed one run at a time. Fed
/// in run order it adds the same numbers in the same order as [`nees_test`] over all the
/// series at once: the same bits.
#[derive(Debug, Clone, Default)]
pub struct NeesSums {
    sums: Vec<f64>,
    counts: Vec<u64>,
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
        let dof = state_dim as f64;
        let sums = self.sums.iter().copied().zip(self.counts.iter().copied());
        let verdict = estimator::monte_carlo_verdict_of_sums(sums, dof, None)?;
        let band_full = estimator::chi_square::mean_band(
            dof,
            self.runs as u64,
            estimator::chi_square::DEFAULT_CONFIDENCE,
        )?;
        Some(NeesTest {
            runs: self.runs,
            ticks: verdict.ticks,
            fraction_inside: verdict.fraction_inside,
            fraction_above: verdict.fraction_above,
            fraction_below: verdict.fraction_below,
            mean_nees: verdict.mean,
            band_full,
            verdict: verdict.verdict,
        })
    }
}

/// The NIS test over runs given as (mean NIS, accepted updates), with `measurement_dim`
/// components per update, of which only those below `truncation` could be accepted (the
/// gate's [`estimator::Gate::rejection_threshold`]). `None` without any update.
pub fn nis_test(
    runs: &[(f64, u64)],
    measurement_dim: usize,
    truncation: Option<f64>,
) -> Option<NisTest> {
    let updates: u64 = runs.iter().map(|&(_, k)| k).sum();
    if updates == 0 {
        return None;
    }
    let sum: f64 = runs.iter().map(|&(mean, k)| mean * k as f64).sum();
    let verdict = estimator::nis_verdict(
        sum / updates as f64,
        updates,
        measurement_dim as f64,
        truncation,
    )?;
    Some(NisTest {
        updates,
        mean_nis: verdict.mean_nis,
        band: verdict.band,
        verdict: verdict.verdict,
    })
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
        let consistent = nis_test(&[(2.05, 500), (1.95, 500)], 2, None).expect("test");
        assert_eq!(consistent.verdict, Verdict::Consistent, "{consistent:?}");
        assert!((consistent.mean_nis - 2.0).abs() < 1e-12);
        assert!((consistent.band.0 - 1.877).abs() < 0.01, "{consistent:?}");
        assert!((consistent.band.1 - 2.127).abs() < 0.01, "{consistent:?}");
        let over = nis_test(&[(2.5, 1000)], 2, None).expect("test");
        assert_eq!(over.verdict, Verdict::Overconfident);
        let under = nis_test(&[(1.5, 1000)], 2, None).expect("test");
        assert_eq!(under.verdict, Verdict::Underconfident);
        assert!(nis_test(&[(0.0, 0)], 2, None).is_none());
        // Under a hard gate at 9.21 a consistent filter's accepted NIS averages 1.907:
        // judged against the ungated band it would be called underconfident.
        let gated = nis_test(&[(1.907, 4000)], 2, Some(9.2103)).expect("test");
        assert_eq!(gated.verdict, Verdict::Consistent, "{gated:?}");
        let ungated = nis_test(&[(1.907, 4000)], 2, None).expect("test");
        assert_eq!(ungated.verdict, Verdict::Underconfident, "{ungated:?}");
        let far = nis_test(&[(1.75, 4000)], 2, Some(9.2103)).expect("test");
        assert_eq!(far.verdict, Verdict::Underconfident, "{far:?}");
    }
}
