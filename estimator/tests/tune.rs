//! The identification of `estimator::tune`: on simulated data it recovers the noise that
//! was simulated, and a command's delay and turn-rate scale; on MRCLAM robot 1 with
//! `--holdout 0.5` it finds the camera's depth range, the command's delay and the errors
//! that persist, and meets issues 15's and 29's figures on the held-out half (the data file
//! must be present: a missing file FAILS).

mod common;

use std::path::PathBuf;

use common::{SimSpec, simulate, to_variables};
use estimator::{
    Candidate, Dataset, EstimatorConfig, Gate, ReplayConfig, ResolvedNoise, TuneOptions,
    estimate_from_innovations, heading_glitches, tune, tune_with,
};

fn mrclam() -> Dataset {
    let path = std::env::var_os("CARGO_MANIFEST_DIR")
        .map_or_else(|| PathBuf::from("."), PathBuf::from)
        .join("../../shared/data/mrclam2_robot1.mat");
    Dataset::load(&[&path]).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

#[test]
fn mrclam_holdout_half_meets_the_issue_15_and_29_figures() {
    let dataset = mrclam();
    let l = dataset.n_landmarks();
    // "Before": the data README's filter; both run as the default [estimator] section
    // configures it (soft adaptive gate, odometry-scale state).
    let readme = ResolvedNoise::uniform(0.01, 0.25, 0.0225, 0.0025, l);
    let options = TuneOptions {
        holdout_fraction: 0.5,
        ..TuneOptions::from_config(readme, &EstimatorConfig::default())
    };
    let report = tune(&dataset, &options).expect("tune runs");
    println!("{}", report.table());
    // What is tuned depends on the data, not on the baseline it is compared with: the
    // seed scenario's noise (bearings 100 times the README's) tunes to the same filter.
    let seed_like = TuneOptions {
        baseline: ResolvedNoise::uniform(0.01, 0.25, 0.05, 0.25, l),
        ..options.clone()
    };
    let again = tune(&dataset, &seed_like).expect("tune runs");
    assert_eq!(
        (&again.tuned, again.inflation),
        (&report.tuned, report.inflation)
    );
    assert_eq!(report.tune_samples, 47_500);
    // The Vicon heading glitches are found and left out of heading and NEES scoring.
    assert_eq!(report.heading_glitches, 27);
    assert_eq!(
        report.after.heading_samples_excluded,
        report.heading_glitches_held_out
    );
    let a = &report.after;
    for (axis, fraction) in [
        ("x", a.within_3sigma_x),
        ("y", a.within_3sigma_y),
        ("heading", a.within_3sigma_heading),
    ] {
        assert!(
            fraction >= 0.9,
            "{axis}: {fraction} of errors within 3 sigma"
        );
    }
    assert!(a.rmse_x_m <= 0.13, "{}", a.rmse_x_m);
    assert!(a.rmse_y_m <= 0.09, "{}", a.rmse_y_m);
    assert!(a.rmse_heading_rad <= 0.11, "{}", a.rmse_heading_rad);
    assert!(a.nees_mean <= 4.5, "{}", a.nees_mean);
    assert!(a.nees_mean < 0.5 * report.before.nees_mean);
    assert!((report.tuning.nees_mean - 3.0).abs() < 0.05);
    // Issue 29: NIS beside NEES on the held-out half, and nothing beyond a physical bound.
    let nis = a.nis_mean.expect("a NIS");
    assert!((1.6..=2.4).contains(&nis), "held-out NIS {nis}");
    assert!(
        report.model_errors().is_empty(),
        "{:?}",
        report.model_errors()
    );
    // What the study found (module doc of estimator::tune, "The error that remains"): the
    // camera's range is its depth, the command is followed late and turns less, the
    // bearing error is one for all landmarks and persists.
    let range = &report.range;
    assert_eq!(range.kind, estimator::RangeKind::Depth);
    assert!(
        range.sigma_depth_m < 0.5 * range.sigma_euclidean_m,
        "{range:?}"
    );
    let o = &report.odometry;
    assert!((0.1..=0.4).contains(&o.delay_s), "delay {}", o.delay_s);
    assert!(
        (0.85..0.98).contains(&o.turn_rate_scale),
        "{}",
        o.turn_rate_scale
    );
    let c = &report.correlation;
    assert!(c.bearing_share > 0.5 && c.range_share > 0.3, "{c:?}");
    // The section parses back into the tuned configuration.
    let text = report
        .estimator_toml(&EstimatorConfig::default())
        .expect("serialises");
    #[derive(serde::Deserialize)]
    struct Doc {
        estimator: EstimatorConfig,
    }
    let parsed: Doc = toml::from_str(&text).expect("parses");
    assert_eq!(
        parsed.estimator,
        report.estimator_config(&EstimatorConfig::default())
    );
}

#[test]
fn heading_glitches_are_isolated_samples() {
    let dataset = mrclam();
    let glitches = heading_glitches(&dataset, 0.2);
    let found: Vec<usize> = (0..glitches.len()).filter(|&k| glitches[k]).collect();
    assert_eq!(found.len(), 27);
    let near_pi = found
        .iter()
        .filter(|&&k| dataset.truth(k - 1).unwrap().heading.abs() > 2.5)
        .count();
    println!("glitch samples {found:?}; {near_pi} next to the ±π wrap");
    assert!(near_pi > found.len() / 2);
    for &k in &found {
        // A spike: out of line with the samples on both sides.
        let heading = dataset.truth(k).unwrap().heading;
        for side in [k - 3, k + 3] {
            let other = dataset.truth(side).unwrap().heading;
            assert!(
                geometry::wrap_angle(heading - other).abs() > 0.1,
                "sample {k}: {heading} vs {other} at {side}"
            );
        }
    }
}

/// A long simulated run with the seed's noise (its truth is exact: no glitches).
fn simulated(steps: usize, seed: u64) -> (Dataset, SimSpec) {
    let spec = SimSpec {
        steps,
        ..SimSpec::default()
    };
    let run = simulate(&spec, seed);
    let dataset = Dataset::from_variables(&to_variables(&run, &spec), "sim").unwrap();
    (dataset, spec)
}

/// A baseline of 1 for every variance (the tune does not depend on it).
fn unit_noise() -> ResolvedNoise {
    ResolvedNoise::uniform(1.0, 1.0, 1.0, 1.0, 6)
}

#[test]
fn tune_recovers_the_simulated_noise() {
    let (dataset, spec) = simulated(6000, 77);
    let options = TuneOptions {
        holdout_fraction: 0.5,
        ..TuneOptions::new(unit_noise())
    };
    let report = tune(&dataset, &options).expect("tune runs");
    println!("{}", report.table());
    assert_eq!(report.heading_glitches, 0);
    let within = |got: f64, want: f64, tolerance: f64| (got / want - 1.0).abs() <= tolerance;
    // White input noise over 1 s windows: v_var, om_var as simulated.
    let o = &report.odometry;
    assert!(within(o.v_var, spec.v_var, 0.25), "v_var {}", o.v_var);
    assert!(within(o.om_var, spec.om_var, 0.25), "om_var {}", o.om_var);
    for (l, &r_var) in report.landmarks.iter().zip(&spec.r_var) {
        assert!(l.observations > 200, "{l:?}");
        assert!(within(l.range_var_m2, r_var, 0.3), "{l:?} vs {r_var}");
        assert!(within(l.bearing_var_rad2, spec.b_var, 0.3), "{l:?}");
        assert!(
            l.range_bias_m.abs() < 0.05 && l.range_outlier_fraction < 0.02,
            "{l:?}"
        );
    }
    // Nothing of what a real robot needs is found where there is none: the Euclidean
    // range, no delay, the turn rate as it is, white noise.
    assert_eq!(report.range.kind, estimator::RangeKind::Euclidean);
    assert!(
        (report.range.scale - 1.0).abs() < 0.01,
        "{:?}",
        report.range
    );
    assert_eq!(o.delay_s, 0.0);
    assert!(
        (o.turn_rate_scale - 1.0).abs() < 0.03,
        "{}",
        o.turn_rate_scale
    );
    assert_eq!(
        (
            report.correlation.range_share,
            report.correlation.bearing_share
        ),
        (0.0, 0.0)
    );
    // Step 5 need not give back the simulated values exactly (this run leaves the map for
    // long stretches), but the tuned filter is consistent on the held-out half.
    assert!(report.after.nees_mean < 4.0, "{:?}", report.after);
    assert!(report.after.within_3sigma_x > 0.95, "{:?}", report.after);
}

#[test]
fn candidates_run_at_once_and_out_of_order_tune_the_same() {
    // With a scale state, so that the walk ladder runs too, between the grid and the
    // coordinate search.
    let (dataset, _) = simulated(2000, 78);
    let mut options = TuneOptions {
        holdout_fraction: 0.5,
        ..TuneOptions::new(unit_noise())
    };
    options.filter.odometry_scale = estimator::OdometryScaleConfig {
        estimate: true,
        initial_std: 0.02,
        walk_std: 0.01,
        speed_change_walk: 0.0,
        speed_smoothing_s: 1.0,
    };
    let in_order = tune(&dataset, &options).expect("tune runs");
    // Every candidate of a round on a thread of its own, started last first.
    let at_once = |count: usize, job: &(dyn Fn(usize) -> Candidate + Sync)| {
        std::thread::scope(|scope| {
            let mut threads: Vec<_> = (0..count)
                .rev()
                .map(|index| scope.spawn(move || job(index)))
                .collect();
            threads.reverse();
            threads
                .into_iter()
                .map(|thread| thread.join().expect("no panic"))
                .collect()
        })
    };
    let report = tune_with(&dataset, &options, &at_once).expect("tune runs");
    assert_eq!(report, in_order);
}

#[test]
fn covariance_matching_estimates_r_without_truth() {
    let (dataset, spec) = simulated(3000, 78);
    // Start from R ten times too large; Q is the simulated one (covariance matching
    // needs Q right: module doc).
    let noise = ResolvedNoise {
        v_var: spec.v_var,
        om_var: spec.om_var,
        r_var: spec.r_var.iter().map(|v| 10.0 * v).collect(),
        b_var: vec![10.0 * spec.b_var; 6],
    };
    let config = ReplayConfig {
        initial_pose: dataset.first_valid_truth(),
        ..ReplayConfig::plain(&noise, [0.01; 3], Gate::default(), 0.0)
    };
    let estimate = estimate_from_innovations(&dataset, &config, 3).expect("runs");
    println!("{estimate:?}");
    for (found, &r_var) in estimate.landmarks.iter().zip(&spec.r_var) {
        assert!(!found.clamped, "{found:?}");
        assert!(
            (found.range_var_m2 / r_var - 1.0).abs() < 0.4,
            "{found:?} vs {r_var}"
        );
        assert!(
            (found.bearing_var_rad2 / spec.b_var - 1.0).abs() < 0.4,
            "{found:?}"
        );
    }
    let nis = estimate.nis_mean.unwrap();
    assert!((nis - 2.0).abs() < 0.3, "{nis}");
}

/// A robot that follows its velocity command 0.3 s late and turns 0.9 rad per commanded
/// rad, past the synthetic map; the odometry is the command itself (exact, held for 2 s at
/// a time), as MRCLAM's is. The tune finds both.
#[test]
fn tune_finds_a_commands_delay_and_turn_rate_scale() {
    use estimator::{MatVariable, Odometry, measurement_model, motion_model};
    use rand::SeedableRng;
    use rand_distr::{Distribution, Normal};
    let (dt, n, delay_steps, turn_scale) = (0.02, 30_000, 15, 0.9);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
    let unit = Normal::new(0.0, 1.0).expect("normal");
    let commands: Vec<(f64, f64)> = (0..n)
        .map(|k| {
            let segment = (k / 100) as f64;
            (
                0.3 + 0.1 * (0.7 * segment).sin(),
                0.4 * (1.3 * segment).sin(),
            )
        })
        .collect();
    let map = common::landmark_points();
    let mut truth = nalgebra::Vector3::new(0.0, 0.0, 0.0);
    let (mut xs, mut ys, mut ths) = (Vec::new(), Vec::new(), Vec::new());
    let (mut r, mut b) = (vec![0.0; n * map.len()], vec![0.0; n * map.len()]);
    for k in 0..n {
        xs.push(truth[0]);
        ys.push(truth[1]);
        ths.push(truth[2]);
        for (j, point) in map.iter().enumerate() {
            let z = measurement_model(&truth, *point, 0.0);
            if k % 5 == 0 && z[0] < 12.0 {
                // Column-major N×L.
                r[j * n + k] = z[0] + 0.02 * unit.sample(&mut rng);
                b[j * n + k] = z[1] + 0.01 * unit.sample(&mut rng);
            }
        }
        let (v, om) = commands[k.saturating_sub(delay_steps)];
        let followed = Odometry {
            v_mps: v + 0.01 * unit.sample(&mut rng),
            omega_radps: turn_scale * om + 0.02 * unit.sample(&mut rng),
        };
        truth = motion_model(&truth, &followed, dt);
    }
    let rows: Vec<Vec<f64>> = map.iter().map(|p| vec![p.x, p.y]).collect();
    let variables = vec![
        MatVariable::column("t", (0..n).map(|k| k as f64 * dt).collect()),
        MatVariable::column("v", commands.iter().map(|c| c.0).collect()),
        MatVariable::column("om", commands.iter().map(|c| c.1).collect()),
        MatVariable {
            name: "r".into(),
            rows: n,
            cols: map.len(),
            data: r,
        },
        MatVariable {
            name: "b".into(),
            rows: n,
            cols: map.len(),
            data: b,
        },
        MatVariable::from_rows("l", 2, &rows).expect("l"),
        MatVariable::column("x_true", xs),
        MatVariable::column("y_true", ys),
        MatVariable::column("th_true", ths),
    ];
    let dataset = Dataset::from_variables(&variables, "late").expect("dataset");
    let options = TuneOptions {
        holdout_fraction: 0.5,
        ..TuneOptions::new(unit_noise())
    };
    let report = tune(&dataset, &options).expect("tune runs");
    let o = &report.odometry;
    println!(
        "delay {} s, turn-rate scale {}",
        o.delay_s, o.turn_rate_scale
    );
    assert!(
        (o.delay_s - delay_steps as f64 * dt).abs() <= 1.5 * dt,
        "delay {}",
        o.delay_s
    );
    assert!(
        (o.turn_rate_scale - turn_scale).abs() < 0.02,
        "{}",
        o.turn_rate_scale
    );
    assert!(
        report.model_errors().is_empty(),
        "{:?}",
        report.model_errors()
    );
}
