//! End to end on simulated data: simulate a unicycle with the seed's noise, write
//! the log with `write_mat5`, load it with `Dataset::load`, replay it; then a
//! Monte-Carlo NEES / NIS consistency check of the filter (Bar-Shalom et al. 2001,
//! sec. 5.4) with the two-sided 95 % chi-square band.

mod common;

use common::{SimSpec, filter_sample, p0, simulate, to_variables};
use estimator::{
    CorrectionOutcome, Dataset, Ekf, EkfParams, Gate, MatVariable, ReplayConfig, nees, replay,
    write_mat5,
};
use statrs::distribution::{ChiSquared, ContinuousCDF};

fn replay_config(spec: &SimSpec, initial: geometry::Pose) -> ReplayConfig {
    common::replay_config(spec, Some(initial))
}

fn write_and_load(variables: &[MatVariable]) -> Dataset {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("sim.mat");
    write_mat5(std::fs::File::create(&path).unwrap(), variables).unwrap();
    Dataset::load(&[&path]).unwrap()
}

#[test]
fn synthetic_log_round_trips_and_replays_accurately() {
    for (lidar_offset_m, seed) in [(0.0, 11), (0.3, 12)] {
        let spec = SimSpec {
            lidar_offset_m,
            ..SimSpec::default()
        };
        let run = simulate(&spec, seed);
        let dataset = write_and_load(&to_variables(&run, &spec));
        assert_eq!(dataset.n_samples(), spec.steps + 1);
        assert_eq!(dataset.n_landmarks(), 6);
        assert_eq!(dataset.lidar_offset_m(), Some(lidar_offset_m));
        assert_eq!(dataset.range_m(17, 4), Some(run.r[17][4]));
        assert_eq!(dataset.truth(300), Some(run.truth[300]));

        let report = replay(&dataset, &replay_config(&spec, run.initial_estimate)).unwrap();
        assert_eq!(report.steps, spec.steps as u64);
        assert_eq!(report.trajectory.len(), spec.steps + 1);
        let (rx, ry, rh) = (
            report.rmse_x_m.unwrap(),
            report.rmse_y_m.unwrap(),
            report.rmse_heading_rad.unwrap(),
        );
        // Bounds. (1) Consistency: a consistent filter's RMSE is about its own mean
        // standard deviation; skipping the first 2 s (the initial error, sigma 1 m),
        // allow a factor of 2 for one 30 s run. (2) Absolute: ranges of sigma 0.1 m
        // (landmarks 1-3) and 0.3 m (4-6) to five or six landmarks 5-15 m away pin the
        // position to a few centimetres (the filter reports sigma ~0.04 m), so 0.1 m
        // leaves room for sampling yet is far below odometry alone, which drifts by
        // metres in 30 s; the heading, observed through bearings of sigma 0.5 rad and
        // through the motion, settles near 0.09 rad, so its bound is 0.15 rad.
        let tail = &report.trajectory[20..];
        let truth_tail = &run.truth[20..];
        let rmse_tail = |f: &dyn Fn(usize) -> f64| {
            (tail
                .iter()
                .enumerate()
                .map(|(i, _)| f(i).powi(2))
                .sum::<f64>()
                / tail.len() as f64)
                .sqrt()
        };
        let ex = rmse_tail(&|i| tail[i].x - truth_tail[i].x);
        let ey = rmse_tail(&|i| tail[i].y - truth_tail[i].y);
        let eh = rmse_tail(&|i| geometry::wrap_angle(tail[i].heading - truth_tail[i].heading));
        let sigma = |f: &dyn Fn(usize) -> f64| {
            (tail.iter().enumerate().map(|(i, _)| f(i)).sum::<f64>() / tail.len() as f64).sqrt()
        };
        let (sx, sy, sh) = (
            sigma(&|i| tail[i].var_x),
            sigma(&|i| tail[i].var_y),
            sigma(&|i| tail[i].var_heading),
        );
        println!(
            "d={lidar_offset_m}: rmse all ({rx:.3}, {ry:.3}, {rh:.3}); after 2 s ({ex:.3}, {ey:.3}, {eh:.3}) \
             vs sigma ({sx:.3}, {sy:.3}, {sh:.3}); updates {} gated {} nis {:.2} nees {:.2}",
            report.updates,
            report.gated,
            report.nis_mean.unwrap(),
            report.nees_mean.unwrap()
        );
        assert!(ex <= 2.0 * sx && ey <= 2.0 * sy && eh <= 2.0 * sh);
        assert!(ex < 0.1 && ey < 0.1 && eh < 0.15, "({ex}, {ey}, {eh})");
        assert!(
            report.within_3sigma.x.unwrap() > 0.9 && report.within_3sigma.heading.unwrap() > 0.9
        );
        // Every landmark was seen; the 99 % gate rejects about 1 % of good measurements.
        assert!(
            report.updates_per_landmark.iter().all(|&n| n > 50),
            "{:?}",
            report.updates_per_landmark
        );
        assert!(
            report.gated as f64 <= 0.03 * report.updates as f64,
            "{}",
            report.gated
        );
    }
}

/// Row `k` of `r` and `b` replaced by row `k - 1`: replaying that with the
/// same-row rule is the seed's `r(k-1,:)` indexing.
fn seed_indexed(variables: &[MatVariable]) -> Vec<MatVariable> {
    variables
        .iter()
        .cloned()
        .map(|mut var| {
            if var.name == "r" || var.name == "b" {
                let n = var.rows;
                for column in var.data.chunks_mut(n) {
                    column.rotate_right(1);
                    column[0] = 0.0;
                }
            }
            var
        })
        .collect()
}

#[test]
fn seed_indexing_is_worse_on_synthetic_data() {
    // Precise ranges make the one-sample (0.1 m) lag visible against the noise.
    let spec = SimSpec {
        r_var: [0.0004; 6],
        b_var: 0.01,
        ..SimSpec::default()
    };
    let mut same = Vec::new();
    let mut lagged = Vec::new();
    for seed in 0..5 {
        let run = simulate(&spec, 100 + seed);
        let variables = to_variables(&run, &spec);
        let config = replay_config(&spec, run.initial_estimate);
        let a = replay(
            &Dataset::from_variables(&variables, "sim").unwrap(),
            &config,
        )
        .unwrap();
        let b = replay(
            &Dataset::from_variables(&seed_indexed(&variables), "sim").unwrap(),
            &config,
        )
        .unwrap();
        same.push(a.rmse_x_m.unwrap().hypot(a.rmse_y_m.unwrap()));
        lagged.push(b.rmse_x_m.unwrap().hypot(b.rmse_y_m.unwrap()));
    }
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    println!(
        "position RMSE: same-row {:.3} m, seed's previous-row {:.3} m",
        mean(&same),
        mean(&lagged)
    );
    assert!(
        mean(&lagged) > 1.5 * mean(&same),
        "same {same:?} lagged {lagged:?}"
    );
}

/// Runs the filter (process noise `v_var`, `om_var`; everything else as simulated)
/// directly on `runs` simulated logs and returns, per step, the NEES of every run
/// and the NIS values of every accepted observation.
fn monte_carlo(
    spec: &SimSpec,
    v_var: f64,
    om_var: f64,
    runs: u64,
    seed_base: u64,
) -> (Vec<Vec<f64>>, Vec<Vec<f64>>) {
    let n = spec.steps + 1;
    let mut nees_by_step = vec![Vec::new(); n];
    let mut nis_by_step = vec![Vec::new(); n];
    let landmarks = common::landmarks(spec);
    for m in 0..runs {
        let run = simulate(spec, seed_base + m);
        let params = EkfParams {
            v_var,
            om_var,
            lidar_offset_m: spec.lidar_offset_m,
            gate: Gate::Off,
        };
        let mut ekf = Ekf::new(run.initial_estimate, p0(spec), params);
        for k in 0..n {
            filter_sample(&mut ekf, &run, k, &landmarks, |_, outcome| {
                if let CorrectionOutcome::Accepted { nis, .. } = outcome {
                    nis_by_step[k].push(*nis);
                }
            });
            nees_by_step[k].push(nees(ekf.pose(), &ekf.covariance(), run.truth[k]).unwrap());
        }
    }
    (nees_by_step, nis_by_step)
}

/// Fraction of steps whose summed statistic lies in the two-sided 95 % band of
/// chi2(dof_per_value * count).
fn fraction_in_band(values_by_step: &[Vec<f64>], dof_per_value: f64) -> f64 {
    let mut inside = 0usize;
    let mut steps = 0usize;
    for values in values_by_step.iter().filter(|v| !v.is_empty()) {
        let chi2 = ChiSquared::new(dof_per_value * values.len() as f64).unwrap();
        let (lo, hi) = (chi2.inverse_cdf(0.025), chi2.inverse_cdf(0.975));
        let sum: f64 = values.iter().sum();
        steps += 1;
        inside += usize::from(sum >= lo && sum <= hi);
    }
    inside as f64 / steps as f64
}

#[test]
fn monte_carlo_nees_and_nis_are_consistent() {
    // M = 30 runs of 300 steps with the seed's noise. For a consistent filter
    // M * mean NEES at each step ~ chi2(3M) (sum of M independent chi2(3)), and the
    // sum of the NIS of all accepted observations at a step ~ chi2(2 * count).
    let spec = SimSpec::default();
    let runs = 30;
    let (nees_by_step, nis_by_step) = monte_carlo(&spec, spec.v_var, spec.om_var, runs, 1_000);
    let nees_fraction = fraction_in_band(&nees_by_step, 3.0);
    let nis_fraction = fraction_in_band(&nis_by_step, 2.0);
    let time_avg = |by_step: &[Vec<f64>]| {
        let all: Vec<f64> = by_step.iter().flatten().copied().collect();
        all.iter().sum::<f64>() / all.len() as f64
    };
    println!(
        "NEES: time-averaged {:.3} (expect 3), {:.1} % of steps in the 95 % band; \
         NIS: time-averaged {:.3} (expect 2), {:.1} % of steps in the band",
        time_avg(&nees_by_step),
        100.0 * nees_fraction,
        time_avg(&nis_by_step),
        100.0 * nis_fraction
    );
    assert!(nees_fraction >= 0.9, "NEES in band for {nees_fraction}");
    assert!(nis_fraction >= 0.9, "NIS in band for {nis_fraction}");
    assert!((time_avg(&nees_by_step) - 3.0).abs() < 0.3);
    assert!((time_avg(&nis_by_step) - 2.0).abs() < 0.1);
}

#[test]
fn monte_carlo_detects_an_overconfident_filter() {
    // The same check must fail when the filter's Q is 10x smaller than the noise
    // actually simulated: the band test can fail, so passing it means something.
    let spec = SimSpec {
        steps: 150,
        ..SimSpec::default()
    };
    let (nees_by_step, _) = monte_carlo(&spec, spec.v_var / 10.0, spec.om_var / 10.0, 30, 2_000);
    let fraction = fraction_in_band(&nees_by_step, 3.0);
    println!(
        "overconfident filter: NEES in band for {:.1} % of steps",
        100.0 * fraction
    );
    assert!(fraction < 0.5, "{fraction}");
}
