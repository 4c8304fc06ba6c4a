//! The real dataset: MRCLAM dataset 2, robot 1 (/work/shared/data/mrclam2_robot1.mat,
//! see its README). It must be present: a missing file FAILS these tests.
//!
//! Figures and the replay's wall time are printed; run
//! `cargo test -p estimator --release --test mrclam -- --nocapture` for the timing.

use std::path::PathBuf;
use std::time::Instant;

use estimator::{Dataset, Gate, ReplayConfig, ReplayReport, ResolvedNoise, replay};

/// The shared data beside the checkout that `cargo test` runs (read at run time: a test
/// binary built from another clone sharing the target dir would carry that clone's path).
fn path() -> PathBuf {
    std::env::var_os("CARGO_MANIFEST_DIR")
        .map_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")), PathBuf::from)
        .join("../../shared/data/mrclam2_robot1.mat")
}

fn load() -> Dataset {
    let path = path();
    assert!(
        path.exists(),
        "the real dataset {} is missing: these tests need /work/shared/data/mrclam2_robot1.mat \
         (see /work/shared/data/README.md); they fail rather than skip",
        path.display()
    );
    Dataset::load(&[&path]).unwrap_or_else(|e| panic!("cannot load {}: {e}", path.display()))
}

/// The data README's settings: sigma_v 0.1 m/s, sigma_w 0.5 rad/s, sigma_r 0.15 m,
/// sigma_b 0.05 rad, started at the first true pose.
fn readme_config(l: usize, gate: Gate) -> ReplayConfig {
    ReplayConfig::plain(
        &ResolvedNoise::uniform(0.01, 0.25, 0.0225, 0.0025, l),
        [1e-4; 3],
        gate,
        0.0,
    )
}

fn timed_replay(dataset: &Dataset, config: &ReplayConfig, label: &str) -> ReplayReport {
    let started = Instant::now();
    let report = replay(dataset, config).expect("replay runs");
    let elapsed = started.elapsed();
    println!(
        "{label}: rmse x {:.3} m, y {:.3} m, heading {:.3} rad; max |e| {:.2} m, {:.2} m, {:.2} rad; \
         updates {}, gated {}; nis mean {:.2}, nees mean {:.1}; within 3 sigma x {:.2} y {:.2} heading {:.3}; \
         replay wall time {:.1} ms",
        report.rmse_x_m.unwrap(),
        report.rmse_y_m.unwrap(),
        report.rmse_heading_rad.unwrap(),
        report.max_error_x_m.unwrap(),
        report.max_error_y_m.unwrap(),
        report.max_error_heading_rad.unwrap(),
        report.updates,
        report.gated,
        report.nis_mean.unwrap(),
        report.nees_mean.unwrap(),
        report.within_3sigma.x.unwrap(),
        report.within_3sigma.y.unwrap(),
        report.within_3sigma.heading.unwrap(),
        elapsed.as_secs_f64() * 1e3
    );
    report
}

#[test]
fn mrclam_loads_with_the_documented_shape() {
    let started = Instant::now();
    let dataset = load();
    println!(
        "load wall time {:.1} ms",
        started.elapsed().as_secs_f64() * 1e3
    );
    assert_eq!(dataset.n_samples(), 94_999);
    assert_eq!(dataset.n_landmarks(), 15);
    assert!(dataset.has_truth());
    assert_eq!(dataset.lidar_offset_m(), Some(0.0));
    let dt = dataset.t_s()[1] - dataset.t_s()[0];
    assert!((dt - 0.02).abs() < 1e-9, "{dt}");
    let observations: usize = (0..dataset.n_samples())
        .map(|k| dataset.observations(k).count())
        .sum();
    assert_eq!(observations, 6_852, "the README counts 6,852 observations");
    assert_eq!(dataset.noise(), &estimator::DatasetNoise::default());
}

#[test]
fn mrclam_replay_meets_the_readme_target_and_gating_helps() {
    let dataset = load();
    let l = dataset.n_landmarks();
    let hard = Gate::Probability(0.99);
    let gated = timed_replay(&dataset, &readme_config(l, hard), "gate 0.99");
    assert_eq!(gated.steps, 94_998);
    // Target from the data README: RMSE x, y <= 0.15 m and heading <= 0.15 rad.
    assert!(gated.rmse_x_m.unwrap() <= 0.15, "{:?}", gated.rmse_x_m);
    assert!(gated.rmse_y_m.unwrap() <= 0.15, "{:?}", gated.rmse_y_m);
    assert!(
        gated.rmse_heading_rad.unwrap() <= 0.15,
        "{:?}",
        gated.rmse_heading_rad
    );
    // "gating about 100 measurements" (the camera's outliers are 1-4 % of ranges).
    assert!((50..=200).contains(&gated.gated), "gated {}", gated.gated);

    let open = timed_replay(&dataset, &readme_config(l, Gate::Off), "gate off ");
    assert_eq!(open.gated, 0);
    assert!(open.rmse_x_m.unwrap() > gated.rmse_x_m.unwrap());
    assert!(open.rmse_y_m.unwrap() > gated.rmse_y_m.unwrap());
    assert!(open.rmse_heading_rad.unwrap() > gated.rmse_heading_rad.unwrap() + 0.01);

    // "with much smaller process noise it diverges": om_var / 5 loses the robot.
    let mut tight = readme_config(l, hard);
    tight.filter.om_var = 0.05;
    let diverged = timed_replay(&dataset, &tight, "om_var 0.05");
    assert!(diverged.rmse_x_m.unwrap() > 1.0, "{:?}", diverged.rmse_x_m);

    // The best setting found by the sweep (examples/mrclam_sweep.rs), reported only.
    let tuned = ReplayConfig::plain(
        &ResolvedNoise::uniform(0.01, 0.25, 0.1, 0.001, l),
        [1e-4; 3],
        Gate::Probability(0.95),
        0.0,
    );
    timed_replay(&dataset, &tuned, "tuned    ");
}

#[test]
fn regression_truncated_real_file_is_reported_as_truncated() {
    let bytes = std::fs::read(path()).expect("the real dataset is present");
    let dir = tempfile::tempdir().unwrap();
    let cut = dir.path().join("mrclam_first_100k.mat");
    std::fs::write(&cut, &bytes[..100_000]).unwrap();
    let err = Dataset::load(&[&cut]).unwrap_err();
    let message = err.to_string();
    // The first variable's compressed element starts at byte 128 and is ~200 kB long.
    assert!(
        message.starts_with(&format!(
            "{} is truncated: it ends inside variable number 1",
            cut.display()
        )),
        "{message}"
    );
    assert!(!message.contains("not found"), "{message}");
}
