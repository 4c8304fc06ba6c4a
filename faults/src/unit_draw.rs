//! Stateless random draws: [`unit_draw`] and [`gaussian_draw`].
//!
//! # Model
//!
//! A fault's random decision at a tick must come out the same whichever process asks and
//! in whatever order, so there is no RNG stream: every draw is a hash of its coordinates,
//!
//! ```text
//! h = F(F(F(F(seed) ⊕ fault_index) ⊕ tick) ⊕ sub_index),   u = ⌊h / 2¹¹⌋ / 2⁵³ ∈ [0, 1)
//! ```
//!
//! with `F` the SplitMix64 finaliser (Steele, Lea & Flood, "Fast splittable pseudorandom
//! number generators", OOPSLA 2014), a bijection of `u64` with good avalanche. Gaussians
//! use Box-Muller (Box & Muller 1958): `z = √(−2 ln(1 − u₁)) cos(2π u₂)`.
//!
//! This is for fault injection, not cryptography; it keeps no state and reads no clock.

use std::f64::consts::TAU;

/// A uniform draw in [0, 1) determined by its four coordinates alone.
pub fn unit_draw(seed: u64, fault_index: usize, tick: u64, sub_index: u64) -> f64 {
    let mut h = splitmix64(seed);
    h = splitmix64(h ^ fault_index as u64);
    h = splitmix64(h ^ tick);
    h = splitmix64(h ^ sub_index);
    // The top 53 bits, exactly representable, scaled to [0, 1).
    (h >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
}

/// A standard normal draw from the two uniform draws at `sub_index` and `sub_index + 1`.
pub fn gaussian_draw(seed: u64, fault_index: usize, tick: u64, sub_index: u64) -> f64 {
    let u1 = unit_draw(seed, fault_index, tick, sub_index);
    let u2 = unit_draw(seed, fault_index, tick, sub_index.wrapping_add(1));
    // 1 - u1 is in (0, 1], so the logarithm is finite.
    (-2.0 * (1.0 - u1).ln()).sqrt() * (TAU * u2).cos()
}

/// The SplitMix64 output function applied to `x + golden gamma`.
fn splitmix64(x: u64) -> u64 {
    let mut z = x.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn splitmix64_matches_the_reference_sequence() {
        // Reference: the first outputs of SplitMix64 seeded with 0 (state += gamma, then mix),
        // as published with the algorithm (e.g. the xoshiro authors' splitmix64.c).
        assert_eq!(splitmix64(0), 0xE220_A839_7B1D_CDAF);
        assert_eq!(splitmix64(0x9E37_79B9_7F4A_7C15), 0x6E78_9E6A_A1B9_65F4);
    }

    #[test]
    fn draws_are_in_the_unit_interval_and_roughly_uniform() {
        const BINS: usize = 10;
        const N: usize = 100_000;
        let mut counts = [0usize; BINS];
        for tick in 0..N as u64 {
            let u = unit_draw(7, 3, tick, 1);
            assert!((0.0..1.0).contains(&u), "draw {u} outside [0, 1)");
            counts[(u * BINS as f64) as usize] += 1;
        }
        // Pearson chi-square with 9 dof: the 99.9 % quantile is 27.88.
        let expected = N as f64 / BINS as f64;
        let chi2: f64 = counts
            .iter()
            .map(|&c| (c as f64 - expected).powi(2) / expected)
            .sum();
        assert!(chi2 < 27.88, "chi-square {chi2} for counts {counts:?}");
    }

    #[test]
    fn neighbouring_coordinates_are_uncorrelated() {
        // Lag-1 correlation along ticks and between sub-indices at the same tick.
        const N: u64 = 20_000;
        let corr = |pairs: &[(f64, f64)]| {
            let n = pairs.len() as f64;
            let (ma, mb) = pairs
                .iter()
                .fold((0.0, 0.0), |(a, b), (x, y)| (a + x / n, b + y / n));
            let (mut sab, mut saa, mut sbb) = (0.0, 0.0, 0.0);
            for (x, y) in pairs {
                sab += (x - ma) * (y - mb);
                saa += (x - ma).powi(2);
                sbb += (y - mb).powi(2);
            }
            sab / (saa * sbb).sqrt()
        };
        let along_ticks: Vec<_> = (0..N)
            .map(|t| (unit_draw(1, 0, t, 0), unit_draw(1, 0, t + 1, 0)))
            .collect();
        let along_subs: Vec<_> = (0..N)
            .map(|t| (unit_draw(1, 0, t, 0), unit_draw(1, 0, t, 1)))
            .collect();
        let along_faults: Vec<_> = (0..N)
            .map(|t| (unit_draw(1, 0, t, 0), unit_draw(1, 1, t, 0)))
            .collect();
        // 4 sigma of a correlation estimate from 20k pairs is 0.028.
        for (name, pairs) in [
            ("ticks", along_ticks),
            ("sub-indices", along_subs),
            ("fault indices", along_faults),
        ] {
            let r = corr(&pairs);
            assert!(r.abs() < 0.028, "correlation along {name}: {r}");
        }
    }

    #[test]
    fn draws_depend_on_every_coordinate_and_nothing_else() {
        let base = unit_draw(42, 1, 100, 2);
        assert_eq!(base, unit_draw(42, 1, 100, 2));
        assert_ne!(base, unit_draw(43, 1, 100, 2));
        assert_ne!(base, unit_draw(42, 2, 100, 2));
        assert_ne!(base, unit_draw(42, 1, 101, 2));
        assert_ne!(base, unit_draw(42, 1, 100, 3));
    }

    #[test]
    fn gaussian_draws_have_zero_mean_and_unit_variance() {
        const N: u64 = 20_000;
        let samples: Vec<f64> = (0..N).map(|t| gaussian_draw(5, 0, t, 0)).collect();
        let mean = samples.iter().sum::<f64>() / N as f64;
        let var = samples.iter().map(|z| (z - mean).powi(2)).sum::<f64>() / (N - 1) as f64;
        // Standard errors: mean 0.007, variance 0.01.
        assert!(mean.abs() < 0.03, "mean {mean}");
        assert!((var - 1.0).abs() < 0.04, "variance {var}");
        let beyond_2_sigma = samples.iter().filter(|z| z.abs() > 2.0).count() as f64 / N as f64;
        assert!(
            (beyond_2_sigma - 0.0455).abs() < 0.006,
            "P(|z|>2) = {beyond_2_sigma}"
        );
    }
}
