//! The robust statistics the noise identification of [`crate::tune`](mod@crate::tune) is built on: the
//! median and the scale `1.4826 MAD` (Rousseeuw & Croux 1993; 50 % breakdown), which
//! outliers up to half of the data do not move.

/// `1 / Φ⁻¹(0.75)`: the MAD of a Gaussian times this is its standard deviation.
pub const MAD_TO_SIGMA: f64 = 1.482_602_218_505_602;

/// The median (the mean of the two middle values for an even count); NaN when empty.
/// Reorders `values`.
pub(crate) fn median(values: &mut [f64]) -> f64 {
    if values.is_empty() {
        return f64::NAN;
    }
    values.sort_by(f64::total_cmp);
    let n = values.len();
    if n % 2 == 1 {
        values[n / 2]
    } else {
        0.5 * (values[n / 2 - 1] + values[n / 2])
    }
}

/// `1.4826 · median |x - median(x)|`. Reorders `values`.
pub(crate) fn robust_sigma(values: &mut [f64]) -> f64 {
    let centre = median(values);
    let mut deviations: Vec<f64> = values.iter().map(|x| (x - centre).abs()).collect();
    MAD_TO_SIGMA * median(&mut deviations)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn robust_statistics_ignore_outliers() {
        let mut values = vec![1.0, 2.0, 3.0, 4.0, 100.0];
        assert_eq!(median(&mut values), 3.0);
        let mut even = vec![4.0, 1.0, 3.0, 2.0];
        assert_eq!(median(&mut even), 2.5);
        assert!(median(&mut []).is_nan());
        // MAD of [1, 2, 3, 4, 100] about 3 is median(2, 1, 0, 1, 97) = 1.
        let mut values = vec![1.0, 2.0, 3.0, 4.0, 100.0];
        assert!((robust_sigma(&mut values) - MAD_TO_SIGMA).abs() < 1e-12);
    }
}
