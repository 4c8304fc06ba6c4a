//! [`NisBands`]: the 95 % band that a mean of `n` NIS values lies in for a consistent
//! filter, under the gate the filter ran with.
//!
//! A hard gate accepts only NIS below its threshold `t`, so the accepted values are χ²(2)
//! truncated at `t` (mean 1.907 at `t` = 9.21, not 2), and their mean is judged against
//! [`estimator::chi_square::truncated_mean_band`]. The soft gate accepts everything below its
//! rejection threshold with the NIS before inflation, so its band is (almost) the plain one.

/// Two-sided probability inside the band.
const NIS_BAND: f64 = 0.95;

/// The band of the mean of `n` accepted NIS values, computed once per `n` (the inverse CDF
/// is an iterative solve, too dear for every scan).
#[derive(Debug, Clone)]
pub struct NisBands {
    truncation: Option<f64>,
    bands: Vec<(f64, f64)>,
}

impl NisBands {
    /// Bands for a filter whose gate rejects NIS above `truncation` (`None`: never).
    pub fn new(truncation: Option<f64>) -> Self {
        Self {
            truncation,
            bands: Vec::new(),
        }
    }

    /// The mean of `n` NIS values a consistent filter lets through under this gate.
    pub fn expected_mean(&self) -> f64 {
        estimator::chi_square::truncated_moments(2.0, self.truncation).map_or(f64::NAN, |m| m.mean)
    }

    /// `(lower, upper)` for the mean of `n >= 1` accepted values (NaN where undefined).
    pub fn band(&mut self, n: usize) -> (f64, f64) {
        while self.bands.len() < n {
            let draws = (self.bands.len() + 1) as u64;
            self.bands.push(
                estimator::chi_square::truncated_mean_band(2.0, self.truncation, draws, NIS_BAND)
                    .unwrap_or((f64::NAN, f64::NAN)),
            );
        }
        self.bands
            .get(n.wrapping_sub(1))
            .copied()
            .unwrap_or((f64::NAN, f64::NAN))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_band_follows_the_gate() {
        // No gate: the plain χ² band of one draw of 2 dof, whose cdf is 1 - exp(-x/2), so
        // its p-quantile is -2 ln(1 - p).
        let mut plain = NisBands::new(None);
        let (low, high) = plain.band(1);
        assert!(
            (low - (-2.0 * (1.0_f64 - 0.025).ln())).abs() < 1e-9,
            "{low}"
        );
        assert!((high - (-2.0 * 0.025_f64.ln())).abs() < 1e-9, "{high}");
        assert_eq!(plain.expected_mean(), 2.0);
        // A hard 99 % gate: a consistent filter's accepted NIS average 1.907, and the band
        // of a mean of 1000 lies around it, lower than the untruncated one.
        let mut gated = NisBands::new(estimator::chi_square::quantile(2.0, 0.99));
        assert!((gated.expected_mean() - 1.907).abs() < 1e-3);
        let (low, high) = gated.band(1000);
        let (plain_low, plain_high) = plain.band(1000);
        assert!(low < 1.907 && 1.907 < high, "{low} {high}");
        assert!(high < plain_high && low < plain_low, "{low} {high}");
        assert!((low + high) / 2.0 < 1.95, "{low} {high}");
    }
}
