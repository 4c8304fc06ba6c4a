//! Sweeps replay settings over the MRCLAM robot-1 dataset and prints a table:
//! measurement-row indexing (same row vs the seed's previous row), P0, noise and gate.
//! Run in release: `cargo run -p estimator --release --example mrclam_sweep [path.mat]`.
//!
//! An exploration tool, not part of the library: it reads a file and a clock.

use std::time::Instant;

use estimator::{Dataset, Gate, MatVariable, ReplayConfig, ResolvedNoise, replay};
use geometry::wrap_angle;

/// One row of the sweep: name, v_var, om_var, r_var, b_var, gate.
type Case = (&'static str, f64, f64, f64, f64, Gate);

const G99: Gate = Gate::Probability(0.99);
const G95: Gate = Gate::Probability(0.95);

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let path = std::env::args().nth(1).unwrap_or_else(|| {
        format!(
            "{}/../../shared/data/mrclam2_robot1.mat",
            env!("CARGO_MANIFEST_DIR")
        )
    });
    let started = Instant::now();
    let same_row = Dataset::load(&[&path])?;
    println!(
        "loaded {} samples, {} landmarks in {:.2?}",
        same_row.n_samples(),
        same_row.n_landmarks(),
        started.elapsed()
    );
    let previous_row = shifted(&same_row)?;
    // Ground-truth heading glitches: consecutive true headings more than 0.5 rad apart.
    let jumps = (1..same_row.n_samples())
        .filter(|&k| match (same_row.truth(k - 1), same_row.truth(k)) {
            (Some(a), Some(b)) => wrap_angle(b.heading - a.heading).abs() > 0.5,
            _ => false,
        })
        .count();
    println!("true-heading jumps > 0.5 rad between consecutive samples: {jumps}");

    let cases: &[Case] = &[
        ("readme", 0.01, 0.25, 0.0225, 0.0025, G99),
        ("readme gate off", 0.01, 0.25, 0.0225, 0.0025, Gate::Off),
        ("readme gate 0.95", 0.01, 0.25, 0.0225, 0.0025, G95),
        (
            "readme gate 0.999",
            0.01,
            0.25,
            0.0225,
            0.0025,
            Gate::Probability(0.999),
        ),
        ("om_var", 0.01, 0.05, 0.0225, 0.0025, G99),
        ("om_var", 0.01, 0.1, 0.0225, 0.0025, G99),
        ("om_var", 0.01, 0.5, 0.0225, 0.0025, G99),
        ("om_var", 0.01, 1.0, 0.0225, 0.0025, G99),
        ("v_var", 0.0025, 0.25, 0.0225, 0.0025, G99),
        ("v_var", 0.04, 0.25, 0.0225, 0.0025, G99),
        ("r_var", 0.01, 0.25, 0.01, 0.0025, G99),
        ("r_var", 0.01, 0.25, 0.05, 0.0025, G99),
        ("r_var", 0.01, 0.25, 0.1, 0.0025, G99),
        ("b_var", 0.01, 0.25, 0.0225, 0.001, G99),
        ("b_var", 0.01, 0.25, 0.0225, 0.005, G99),
        ("b_var", 0.01, 0.25, 0.0225, 0.01, G99),
        ("combo", 0.0025, 0.25, 0.1, 0.001, G95),
        ("combo", 0.0025, 0.25, 0.1, 0.001, G99),
        ("combo", 0.01, 0.25, 0.1, 0.001, G95),
        ("combo", 0.0025, 0.1, 0.1, 0.001, G95),
        ("combo", 0.0025, 0.25, 0.2, 0.001, G95),
        ("combo", 0.0025, 0.25, 0.1, 0.0005, G95),
        ("combo", 0.0025, 0.25, 0.05, 0.001, G95),
    ];
    let small_p0 = [1e-4; 3];
    let seed_p0 = [1.0, 1.0, 0.1];
    println!(
        "{:<8} {:<18} {:>7} {:>7} {:>7} {:>7} {:>6} {:>7} {:>6} {:>6} {:>6} {:>6} {:>7} {:>5} {:>5} {:>5} {:>6} {:>6}",
        "rows",
        "case",
        "v_var",
        "om_var",
        "r_var",
        "b_var",
        "gate",
        "rmse_x",
        "rmse_y",
        "rmse_h",
        "gated",
        "nis",
        "nees",
        "3s_x",
        "3s_y",
        "3s_h",
        "h>1rad",
        "ms"
    );
    let l = same_row.n_landmarks();
    for (label, dataset, p0) in [
        ("same", &same_row, small_p0),
        ("previous", &previous_row, small_p0),
        ("seedP0", &same_row, seed_p0),
    ] {
        for &(name, v_var, om_var, r_var, b_var, gate) in cases {
            let noise = ResolvedNoise::uniform(v_var, om_var, r_var, b_var, l);
            let config = ReplayConfig::plain(&noise, p0, gate, 0.0);
            let started = Instant::now();
            let report = replay(dataset, &config)?;
            let ms = started.elapsed().as_secs_f64() * 1e3;
            let first = dataset.n_samples() - report.trajectory.len();
            let heading_outliers = report
                .trajectory
                .iter()
                .enumerate()
                .filter(|(i, e)| {
                    dataset
                        .truth(first + i)
                        .is_some_and(|t| wrap_angle(e.heading - t.heading).abs() > 1.0)
                })
                .count();
            let gate = gate.to_string();
            let w = report.within_3sigma;
            let nan = f64::NAN;
            println!(
                "{:<8} {:<18} {:>7} {:>7} {:>7} {:>7} {:>6} {:>7.3} {:>6.3} {:>6.3} {:>6} {:>6.2} {:>7.2} {:>5.2} {:>5.2} {:>5.2} {:>6} {:>6.1}",
                label,
                name,
                v_var,
                om_var,
                r_var,
                b_var,
                gate,
                report.rmse_x_m.unwrap_or(nan),
                report.rmse_y_m.unwrap_or(nan),
                report.rmse_heading_rad.unwrap_or(nan),
                report.gated,
                report.nis_mean.unwrap_or(nan),
                report.nees_mean.unwrap_or(nan),
                w.x.unwrap_or(nan),
                w.y.unwrap_or(nan),
                w.heading.unwrap_or(nan),
                heading_outliers,
                ms
            );
        }
    }
    Ok(())
}

/// The dataset with every observation row moved one sample later (row k holds the
/// original row k-1): replaying it with the same-row rule reproduces the seed's
/// `r(k-1,:)` indexing.
fn shifted(dataset: &Dataset) -> Result<Dataset, Box<dyn std::error::Error>> {
    let n = dataset.n_samples();
    let variables: Vec<MatVariable> = dataset
        .to_variables()
        .into_iter()
        .map(|mut var| {
            if var.name == "r" || var.name == "b" {
                for col in var.data.chunks_mut(n) {
                    col.rotate_right(1);
                    col[0] = 0.0;
                }
            }
            var
        })
        .collect();
    Ok(Dataset::from_variables(&variables, "shifted")?)
}
