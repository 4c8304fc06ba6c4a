//! `bikeloop tune`: the real UTIAS MRCLAM robot in `../shared/data` tuned on its first half,
//! the scenario it writes checked and replayed on the held-out half against the seed's
//! noise (issue 15), replayed with `--scenario` to the very figures of the tune's "after"
//! row and within issue 29's bounds in NEES and NIS, `--max-range`, and the refusals (a bad
//! --holdout or --max-range, a missing file, --write onto a file).

use std::path::{Path, PathBuf};

use estimator::{Dataset, PerLandmark, write_mat5};
use runtime::scenario::Scenario;

use crate::harness::{Run, argv, bikeloop_in, shared_data};

fn mrclam() -> PathBuf {
    let data = shared_data("mrclam2_robot1.mat");
    assert!(
        data.exists(),
        "real-data test needs {} (the shared data folder beside the clone)",
        data.display()
    );
    data
}

/// Writes the part `--holdout 0.5` holds out (the samples after the first half, as
/// `estimator::tune` splits) to `out`, so that a plain `bikeloop replay` scores only them.
fn write_held_out(data: &Path, out: &Path) {
    let dataset = Dataset::load(&[data]).expect("load the dataset");
    let n = dataset.n_samples();
    let tune_samples = (n as f64 * 0.5).round() as usize;
    write_samples(&dataset, tune_samples..n, out);
}

/// Writes the samples `range` of `dataset` to `out`.
fn write_samples(dataset: &Dataset, range: std::ops::Range<usize>, out: &Path) {
    let part = dataset.samples(range).expect("samples");
    let file = std::fs::File::create(out).expect("create the file");
    write_mat5(std::io::BufWriter::new(file), &part.to_variables()).expect("write it");
}

/// The mean NEES of a `bikeloop replay --format json`.
fn nees_mean(run: &Run) -> f64 {
    run.json()["nees_mean"]
        .as_f64()
        .unwrap_or_else(|| panic!("no nees_mean in\n{}", run.stdout))
}

/// The seed scenario's noise as replay flags for a dataset with other landmarks: its Q, and
/// each of its range and bearing lists (one per seed landmark) as their mean for all.
fn seed_noise_flags() -> Vec<String> {
    let seed = Scenario::seed().expect("seed scenario").estimator;
    let mean = |list: &PerLandmark| match list {
        PerLandmark::All(value) => *value,
        PerLandmark::Each(values) => values.iter().sum::<f64>() / values.len() as f64,
    };
    [
        ("--v-var", seed.v_var),
        ("--om-var", seed.om_var),
        ("--r-var", mean(&seed.r_var)),
        ("--b-var", mean(&seed.b_var)),
    ]
    .into_iter()
    .flat_map(|(flag, value)| [flag.to_owned(), value.to_string()])
    .collect()
}

#[test]
fn tune_real_mrclam_writes_a_scenario_that_replays_the_held_out_half_more_consistently() {
    let dir = tempfile::tempdir().expect("tempdir");
    let data = mrclam();
    let data = data.to_str().expect("utf-8 path");
    let mut args = vec!["tune", data];
    args.extend(argv(
        "--holdout 0.5 --write tuned.toml --recording tune.rrd",
    ));
    let run = bikeloop_in(dir.path(), &args);
    run.expect_code(0);
    // The recording of the held-out half, tuned beside the baseline.
    let root = crate::harness::repo_root();
    let check = std::process::Command::new(root.join(".venv/bin/python"))
        .arg(root.join("tests/python/check_replay_recording.py"))
        .arg("--tune")
        .arg(dir.path().join("tune.rrd"))
        .output()
        .expect("run check_replay_recording.py (scripts/install-python.sh)");
    assert!(
        check.status.success(),
        "the tune's recording check failed:\n{}{}",
        String::from_utf8_lossy(&check.stdout),
        String::from_utf8_lossy(&check.stderr)
    );
    // A second run does not overwrite the first one's recording.
    let again = bikeloop_in(dir.path(), &["tune", data, "--recording", "tune.rrd"]);
    again.expect_code(2).expect_stderr("--recording");
    for needle in ["rmse_x", "NEES", "3s_x", "gated", "[estimator]"] {
        assert!(
            run.stdout.contains(needle),
            "no {needle:?} in\n{}",
            run.stdout
        );
    }
    for row in ["before", "after"] {
        assert!(
            run.stdout.lines().any(|line| line.starts_with(row)),
            "no {row} row in\n{}",
            run.stdout
        );
    }
    let tuned = dir.path().join("tuned.toml");
    assert!(tuned.is_file(), "tune did not write {}", tuned.display());
    bikeloop_in(dir.path(), &["check", "tuned.toml"]).expect_code(0);
    bikeloop_in(
        dir.path(),
        &["replay", data, "--scenario", "tuned.toml", "--no-record"],
    )
    .expect_code(0);

    // The held-out half, replayed with the written file and with the seed's noise.
    let held_out = dir.path().join("held_out.mat");
    write_held_out(Path::new(data), &held_out);
    let replay = |extra: &[&str]| {
        let mut args = vec!["replay", "held_out.mat", "--format", "json", "--no-record"];
        args.extend_from_slice(extra);
        let run = bikeloop_in(dir.path(), &args);
        run.expect_code(0);
        nees_mean(&run)
    };
    let nees_tuned = replay(&["--scenario", "tuned.toml"]);
    let seed_flags = seed_noise_flags();
    let nees_seed = replay(&seed_flags.iter().map(String::as_str).collect::<Vec<_>>());
    eprintln!("held-out NEES mean: tuned file {nees_tuned:.3}, seed's noise {nees_seed:.3}");
    assert!(
        (nees_tuned - 3.0).abs() < (nees_seed - 3.0).abs(),
        "held-out NEES with the tuned file {nees_tuned:.3} is not closer to 3 than with the \
         seed's noise {nees_seed:.3}"
    );
}

/// Issue 29: the held-out half replayed with `replay --scenario` of the file the tune wrote
/// gives the very figures of the tune's "after" row (the tune scores what it writes, and a
/// named scenario's noise wins over the dataset's), and they are within issue 29's bounds:
/// NEES at most 4.5 beside a NIS within 1.6-2.4, 90 % inside 3σ on each axis, RMSE at most
/// 0.13 / 0.09 m and 0.11 rad.
#[test]
fn replaying_the_held_out_half_with_the_written_scenario_gives_the_tunes_after_row() {
    let dir = tempfile::tempdir().expect("tempdir");
    let data = mrclam();
    let data = data.to_str().expect("utf-8 path");
    let run = bikeloop_in(
        dir.path(),
        &argv(&format!(
            "tune {data} --holdout 0.5 --format json --write tuned.toml"
        )),
    );
    run.expect_code(0);
    let after = run.json()["datasets"][0]["report"]["after"].clone();
    write_held_out(Path::new(data), &dir.path().join("held_out.mat"));
    let replay = bikeloop_in(
        dir.path(),
        &argv("replay held_out.mat --scenario tuned.toml --format json --no-record"),
    );
    replay.expect_code(0);
    let replay = replay.json();
    for source in ["v_var", "om_var", "r_var", "b_var"] {
        assert_eq!(replay["noise_sources"][source], "scenario", "{source}");
    }
    let pairs = [
        ("rmse_x_m", "rmse_x_m"),
        ("rmse_y_m", "rmse_y_m"),
        ("rmse_heading_rad", "rmse_heading_rad"),
        ("nees_mean", "nees_mean"),
        ("nis_mean", "nis_mean"),
        ("within_3sigma_x", "/within_3sigma/x"),
        ("within_3sigma_y", "/within_3sigma/y"),
        ("within_3sigma_heading", "/within_3sigma/heading"),
        ("updates", "updates"),
        ("gated", "gated"),
        ("inflated", "inflated"),
    ];
    for (tune_key, replay_key) in pairs {
        let replayed = if replay_key.starts_with('/') {
            replay.pointer(replay_key).cloned()
        } else {
            replay.get(replay_key).cloned()
        };
        assert_eq!(
            replayed.as_ref(),
            Some(&after[tune_key]),
            "{tune_key}: the replay's against the tune's after row"
        );
    }
    let figure = |key: &str| {
        after[key]
            .as_f64()
            .unwrap_or_else(|| panic!("no after.{key} in {after}"))
    };
    eprintln!("held-out after: {after}");
    assert!(figure("nees_mean") <= 4.5, "NEES {}", figure("nees_mean"));
    let nis = figure("nis_mean");
    assert!((1.6..=2.4).contains(&nis), "NIS {nis}");
    for (key, bound) in [
        ("rmse_x_m", 0.13),
        ("rmse_y_m", 0.09),
        ("rmse_heading_rad", 0.11),
    ] {
        assert!(figure(key) <= bound, "{key} {} above {bound}", figure(key));
    }
    for axis in ["x", "y", "heading"] {
        let within = figure(&format!("within_3sigma_{axis}"));
        assert!(within >= 0.9, "{axis}: {within} inside 3 sigma");
    }
    // The file says how it was made, and that nothing was beyond a physical bound.
    let written = std::fs::read_to_string(dir.path().join("tuned.toml")).expect("read tuned.toml");
    assert!(written.contains("--scenario FILE"), "{written}");
    assert!(!written.contains("model error"), "{written}");
    assert_eq!(
        run.json()["datasets"][0]["model_errors"],
        serde_json::json!([])
    );
}

/// `--max-range M` ignores farther observations in the identification, as `replay` does,
/// and a bad value is refused before any work (exit 2, naming the flag).
#[test]
fn tune_max_range_ignores_farther_observations_and_refuses_a_bad_value() {
    let dir = tempfile::tempdir().expect("tempdir");
    let dataset = Dataset::load(&[mrclam()]).expect("load MRCLAM");
    write_samples(&dataset, 0..20_000, &dir.path().join("part.mat"));
    for bad in ["0", "-1", "NaN", "inf"] {
        let run = bikeloop_in(dir.path(), &["tune", "part.mat", "--max-range", bad]);
        run.expect_code(2).expect_stderr("--max-range");
        assert!(run.stdout.is_empty(), "--max-range {bad}: {}", run.stdout);
    }
    let observations = |extra: &[&str]| {
        let mut args = vec!["tune", "part.mat", "--holdout", "0.5", "--format", "json"];
        args.extend_from_slice(extra);
        let run = bikeloop_in(dir.path(), &args);
        run.expect_code(0);
        run.json()["datasets"][0]["report"]["landmarks"]
            .as_array()
            .expect("landmarks")
            .iter()
            .map(|l| l["observations"].as_u64().expect("observations"))
            .sum::<u64>()
    };
    let all = observations(&[]);
    let near = observations(&["--max-range", "3"]);
    let seen_near: u64 = (0..10_000)
        .map(|k| dataset.observations(k).filter(|o| o.1 <= 3.0).count() as u64)
        .sum();
    assert!(near < all, "{near} of {all}");
    // The tuning half's observations within 3 m, less those at heading glitches (none here).
    assert!(
        near <= seen_near && near + 5 >= seen_near,
        "{near} vs {seen_near}"
    );
}

/// Issue 15's figures for the command as a user types it: the seed scenario's filter
/// (no scale walk) as the baseline, everything else default.
#[test]
fn tune_cli_on_mrclam_meets_the_issue_15_figures_on_the_held_out_half() {
    let dir = tempfile::tempdir().expect("tempdir");
    let data = mrclam();
    let data = data.to_str().expect("utf-8 path");
    let run = bikeloop_in(
        dir.path(),
        &["tune", data, "--holdout", "0.5", "--format", "json"],
    );
    run.expect_code(0);
    let json = run.json();
    let report = &json["datasets"][0]["report"];
    let figure = |part: &str, key: &str| {
        report[part][key]
            .as_f64()
            .unwrap_or_else(|| panic!("no {part}.{key} in\n{}", run.stdout))
    };
    for axis in ["x", "y", "heading"] {
        let within = figure("after", &format!("within_3sigma_{axis}"));
        assert!(within >= 0.9, "{axis}: {within} of errors within 3 sigma");
    }
    for (key, bound) in [
        ("rmse_x_m", 0.13),
        ("rmse_y_m", 0.09),
        ("rmse_heading_rad", 0.11),
        ("nees_mean", 4.5),
    ] {
        let got = figure("after", key);
        assert!(got <= bound, "after: {key} {got} above {bound}");
    }
    // The velocity command's scale drifts: the tune chose a walk the seed does not have.
    let walk = report["inflation"]["scale_walk_std"].as_f64();
    let seed_walk = Scenario::seed()
        .expect("seed scenario")
        .estimator
        .odometry_scale
        .walk_std;
    assert!(
        walk.is_some_and(|w| w > seed_walk),
        "scale walk {walk:?}, seed {seed_walk}"
    );
    let written = &json["datasets"][0]["estimator"]["odometry_scale"]["walk_std"];
    assert_eq!(
        written.as_f64(),
        walk,
        "the section does not carry the walk"
    );
}

#[test]
fn tune_refuses_a_holdout_outside_0_to_1_naming_it() {
    let dir = tempfile::tempdir().expect("tempdir");
    let data = mrclam();
    let data = data.to_str().expect("utf-8 path");
    for bad in ["1", "1.5", "-0.1", "NaN"] {
        let run = bikeloop_in(dir.path(), &["tune", data, "--holdout", bad]);
        run.expect_code(2);
        assert!(
            run.stderr.contains("--holdout"),
            "--holdout {bad}: {}",
            run.stderr
        );
        assert!(run.stdout.is_empty(), "--holdout {bad}: {}", run.stdout);
    }
}

#[test]
fn tune_refuses_zero_jobs_naming_the_flag() {
    let dir = tempfile::tempdir().expect("tempdir");
    let data = mrclam();
    let data = data.to_str().expect("utf-8 path");
    let run = bikeloop_in(dir.path(), &["tune", data, "--jobs", "0"]);
    run.expect_code(2).expect_stderr("--jobs");
    assert!(run.stdout.is_empty(), "{}", run.stdout);
}

#[test]
fn tune_missing_file_exits_2_naming_it() {
    let dir = tempfile::tempdir().expect("tempdir");
    let run = bikeloop_in(dir.path(), &["tune", "no_such_dataset.mat"]);
    run.expect_code(2).expect_stderr("no_such_dataset.mat");
}

#[test]
fn tune_refuses_to_write_onto_an_existing_file() {
    let dir = tempfile::tempdir().expect("tempdir");
    let data = mrclam();
    let taken = dir.path().join("taken.toml");
    std::fs::write(&taken, "# mine\n").expect("write taken.toml");
    let run = bikeloop_in(
        dir.path(),
        &[
            "tune",
            data.to_str().expect("utf-8 path"),
            "--write",
            "taken.toml",
        ],
    );
    run.expect_code(2)
        .expect_stderr("taken.toml")
        .expect_stderr("--force");
    assert_eq!(
        std::fs::read_to_string(&taken).expect("read taken.toml"),
        "# mine\n"
    );
}
