//! Tunes the noise of the MRCLAM robot-1 dataset on its first half and prints the
//! before/after table of the held-out second half (the figures of issue 15), then the
//! tuned `[estimator]` section and the innovation-based (no truth) estimate of `R`.
//!
//! `cargo run -p estimator --release --example tune_mrclam [path.mat] [holdout]`
//!
//! "Before" is the data README's filter (σv 0.1 m/s, σω 0.5 rad/s, σr 0.15 m,
//! σb 0.05 rad), both run as the default `[estimator]` section configures the filter (soft
//! adaptive gate, odometry-scale state). An exploration tool, not part of the library: it reads a file.

use estimator::{
    Dataset, EstimatorConfig, ReplayConfig, ResolvedNoise, TuneOptions, estimate_from_innovations,
    tune,
};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let path = std::env::args().nth(1).unwrap_or_else(|| {
        format!(
            "{}/../../shared/data/mrclam2_robot1.mat",
            std::env::var("CARGO_MANIFEST_DIR").unwrap_or_else(|_| ".".to_owned())
        )
    });
    let holdout: f64 = std::env::args()
        .nth(2)
        .map(|s| s.parse())
        .transpose()?
        .unwrap_or(0.5);
    let dataset = Dataset::load(&[&path])?;
    let l = dataset.n_landmarks();
    let readme = ResolvedNoise::uniform(0.01, 0.25, 0.0225, 0.0025, l);
    // The default [estimator] section: soft adaptive gate, odometry-scale state on.
    let base = EstimatorConfig::default();
    let options = TuneOptions {
        holdout_fraction: holdout,
        ..TuneOptions::from_config(readme.clone(), &base)
    };
    let report = tune(&dataset, &options)?;
    println!("{}", report.table());
    println!("{}", report.estimator_toml(&base)?);

    let config = ReplayConfig::new(&options.filter, &readme);
    let estimate = estimate_from_innovations(&dataset, &config, 3)?;
    println!(
        "covariance matching (no truth; Q from the README), NIS mean {:?}:",
        estimate.nis_mean
    );
    for (found, truth) in estimate.landmarks.iter().zip(&report.landmarks) {
        println!(
            "  landmark {:>2}: sigma_r {:.3} m (truth-based {:.3}), sigma_b {:.4} rad ({:.4}){}",
            found.landmark,
            found.range_var_m2.sqrt(),
            truth.range_var_m2.sqrt(),
            found.bearing_var_rad2.sqrt(),
            truth.bearing_var_rad2.sqrt(),
            if found.clamped { "  clamped" } else { "" }
        );
    }
    Ok(())
}
