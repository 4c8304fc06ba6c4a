//! `bikeloop run`: the seed mission closed loop in one process.

use crate::harness::{argv, bikeloop_in, edited_seed, write_edited_seed};

fn run_json(dir: &std::path::Path, extra: &[&str]) -> serde_json::Value {
    let mut args = vec!["run", "--in-process", "--no-record", "--format", "json"];
    args.extend(extra);
    let run = bikeloop_in(dir, &args);
    run.expect_code(0);
    run.json()
}

#[test]
fn run_seed_mission_in_process_completes_and_writes_summary_json() {
    let dir = tempfile::tempdir().expect("tempdir");
    let stdout = run_json(dir.path(), &[]);
    let written: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(dir.path().join("runs/seed/1/summary.json"))
            .expect("summary.json"),
    )
    .expect("json");
    assert_eq!(stdout, written);
    for key in [
        "scenario",
        "seed",
        "mode",
        "completed",
        "waypoints_reached",
        "waypoints_total",
        "sim_time_s",
        "wall_time_s",
        "real_time_factor",
        "trajectory_hash",
        "estimator",
        "controller",
        "odometry_only_final_error_m",
    ] {
        assert!(
            written.get(key).is_some(),
            "summary.json lacks {key}: {written}"
        );
    }
    assert_eq!(written["mode"], "in-process");
    assert_eq!(written["completed"], true);
    assert_eq!(written["waypoints_reached"], 5);
    for key in [
        "rmse_x_m",
        "rmse_y_m",
        "rmse_heading_rad",
        "max_position_error_m",
        "nees_mean",
        "nis_mean",
    ] {
        assert!(written["estimator"][key].is_f64(), "estimator.{key}");
    }
    // The EKF must beat dead reckoning from the same odometry by a wide margin.
    let ekf_max = written["estimator"]["max_position_error_m"]
        .as_f64()
        .expect("max");
    let dead_reckoning = written["odometry_only_final_error_m"].as_f64().expect("dr");
    assert!(
        ekf_max < 1.0 && dead_reckoning > 5.0 * ekf_max,
        "EKF {ekf_max} m vs dead reckoning {dead_reckoning} m"
    );
    assert!(written["controller"]["cte_rms_m"].as_f64().expect("cte") < 0.5);
}

#[test]
fn run_same_scenario_and_seed_gives_the_same_trajectory_hash() {
    let dir = tempfile::tempdir().expect("tempdir");
    let first = run_json(dir.path(), &["--out", "a"]);
    let second = run_json(dir.path(), &["--out", "b"]);
    assert_eq!(first["trajectory_hash"], second["trajectory_hash"]);
    assert_eq!(first["estimator"], second["estimator"]);

    write_edited_seed(dir.path(), "seed2.toml", &[("seed = 1", "seed = 2")]);
    let other = run_json(dir.path(), &["seed2.toml", "--out", "c"]);
    assert_ne!(
        first["trajectory_hash"], other["trajectory_hash"],
        "the seed must matter"
    );
}

#[test]
fn run_with_a_bad_sim_section_exits_2_naming_the_key() {
    let dir = tempfile::tempdir().expect("tempdir");
    write_edited_seed(dir.path(), "bad.toml", &[("beams = 360", "beams = 0")]);
    let run = bikeloop_in(dir.path(), &["run", "bad.toml"]);
    run.expect_code(2).expect_stderr("sim.lidar.beams");
}

#[test]
fn run_that_runs_out_of_time_exits_1_and_says_so() {
    let dir = tempfile::tempdir().expect("tempdir");
    let short = ("time_limit_s = 200.0", "time_limit_s = 20.0");
    write_edited_seed(dir.path(), "short.toml", &[short]);
    let run = bikeloop_in(dir.path(), &["run", "short.toml", "--format", "json"]);
    run.expect_code(1);
    let json = run.json();
    assert_eq!(json["completed"], false);
    assert_eq!(json["end_reason"], "time_limit");
    let reached = json["waypoints_reached"].as_u64().expect("reached");
    assert!(
        (1..5).contains(&reached),
        "20 s reaches the first waypoint (16.7 s) but not all: {reached}"
    );
}

#[test]
fn replaying_the_run_log_repeats_the_runs_ekf() {
    let dir = tempfile::tempdir().expect("tempdir");
    let summary = run_json(dir.path(), &["--out", "seed"]);
    let run = bikeloop_in(dir.path(), &["replay", "seed/log.mat", "--format", "json"]);
    run.expect_code(0);
    let replay = run.json();
    // The CSV form of the log replays to the very same figures.
    let from_csv = bikeloop_in(dir.path(), &["replay", "seed/log.csv", "--format", "json"]);
    from_csv.expect_code(0);
    for key in [
        "updates",
        "gated",
        "rmse_x_m",
        "rmse_y_m",
        "rmse_heading_rad",
        "nis_mean",
        "nees_mean",
    ] {
        assert_eq!(from_csv.json()[key], replay[key], "{key}");
    }
    assert_eq!(replay["updates"], summary["estimator"]["updates"]);
    assert_eq!(replay["gated"], summary["estimator"]["gated"]);
    // The log carries the noise the run assumed, so the replay uses it by default.
    assert_eq!(replay["noise_sources"]["r_var"], "dataset");
    for key in [
        "rmse_x_m",
        "rmse_y_m",
        "rmse_heading_rad",
        "nis_mean",
        "nees_mean",
    ] {
        let a = summary["estimator"][key].as_f64().expect("run figure");
        let b = replay[key].as_f64().expect("replay figure");
        assert!(
            (a - b).abs() <= 1e-9 * a.abs().max(1.0),
            "{key}: run {a} vs replay {b}"
        );
    }
}

/// One lidar offset: with the lidar 0.3 m ahead of the centre, the run's EKF and the
/// replay of its log (which records the sim's offset as `d`) are the same filter. Before,
/// the run's EKF used a second key, `estimator.lidar_offset_m` (0), and the replay the log's
/// 0.3 m, so the replay did not repeat the run.
#[test]
fn with_an_offset_lidar_the_replay_still_repeats_the_runs_ekf() {
    let dir = tempfile::tempdir().expect("tempdir");
    let offset = (
        "offset_m = 0.0            # mounted",
        "offset_m = 0.3 # mounted",
    );
    write_edited_seed(dir.path(), "offset.toml", &[offset]);
    let summary = run_json(dir.path(), &["offset.toml", "--out", "offset"]);
    let run = bikeloop_in(
        dir.path(),
        &["replay", "offset/log.mat", "--format", "json"],
    );
    run.expect_code(0);
    let replay = run.json();
    assert_eq!(replay["lidar_offset_m"], 0.3);
    for key in ["rmse_x_m", "rmse_y_m", "nees_mean", "nis_mean"] {
        assert_eq!(replay[key], summary["estimator"][key], "{key}");
    }
}

/// The seed scenario with noise-free odometry (so dead-reckoning error comes from slip
/// alone) and, optionally, a μ = 0.3 patch over waypoint 1, where two arcs meet.
fn slip_scenario(dir: &std::path::Path, with_patch: bool) -> serde_json::Value {
    let mut text = edited_seed(
        dir,
        &[
            ("v_var = 0.01              # wheel", "v_var = 0.0 # wheel"),
            ("om_var = 0.25             # gyro", "om_var = 0.0 # gyro"),
        ],
    );
    if with_patch {
        text.push_str("\n[[sim.friction.patches]]\nmu = 0.3\ncentre_m = [60.0, 60.0]\nhalf_extents_m = [8.0, 8.0]\n");
    }
    let name = if with_patch { "ice.toml" } else { "dry.toml" };
    std::fs::write(dir.join(name), text).expect("write");
    let out = if with_patch { "ice" } else { "dry" };
    run_json(dir, &[name, "--out", out])
}

#[test]
fn a_low_friction_patch_makes_the_robot_slide_and_odometry_drift_while_the_ekf_holds() {
    let dir = tempfile::tempdir().expect("tempdir");
    let dry = slip_scenario(dir.path(), false);
    let ice = slip_scenario(dir.path(), true);
    let f = |json: &serde_json::Value, pointer: &str| {
        json.pointer(pointer)
            .and_then(|v| v.as_f64())
            .expect(pointer)
    };
    // It slides: the rear tyre's slip angle goes far past anything on the dry floor.
    let (dry_slip, ice_slip) = (
        f(&dry, "/slip/max_abs_slip_angle_rad/1"),
        f(&ice, "/slip/max_abs_slip_angle_rad/1"),
    );
    assert!(
        ice_slip > 15f64.to_radians() && ice_slip > 3.0 * dry_slip,
        "rear slip angle {ice_slip} vs dry {dry_slip}"
    );
    assert!((f(&ice, "/slip/min_mu/1") - 0.3).abs() < 1e-9);
    // Odometry alone drifts: the same noise-free sensors dead-reckon at least twice as badly.
    let (dry_dr, ice_dr) = (
        f(&dry, "/odometry_only_max_error_m"),
        f(&ice, "/odometry_only_max_error_m"),
    );
    assert!(
        ice_dr > 2.0 * dry_dr,
        "dead reckoning max error {ice_dr} m on ice vs {dry_dr} m dry"
    );
    // The EKF holds: within 1.5 m all the way round, and the mission completes.
    assert_eq!(ice["completed"], true);
    assert!(
        f(&ice, "/estimator/max_position_error_m") < 1.5,
        "{}",
        ice["estimator"]
    );
}

/// The first command a newcomer types prints no warning about itself, and a second run
/// keeps the first one's output: each run gets `runs/<name>/<n>/`, `latest` the newest.
#[test]
fn the_seed_mission_warns_about_nothing_and_a_second_run_keeps_the_first() {
    let dir = tempfile::tempdir().expect("tempdir");
    let first = bikeloop_in(dir.path(), &["run", "--in-process", "--no-record"]);
    first.expect_code(0);
    assert!(
        !first.stderr.contains("warning"),
        "the seed mission warns: {}",
        first.stderr
    );
    // The lateral-margin note the check found is in the summary instead.
    first.expect_stdout("note: planner.turn_radius");
    let summary = |n: &str| std::fs::read(dir.path().join(format!("runs/seed/{n}/summary.json")));
    let kept = summary("1").expect("first summary");
    bikeloop_in(dir.path(), &["run", "--in-process", "--no-record"]).expect_code(0);
    assert_eq!(
        summary("1").expect("first summary again"),
        kept,
        "run 1 was touched"
    );
    let second = summary("2").expect("second summary");
    assert_eq!(summary("latest").expect("latest"), second);
    let notes: serde_json::Value = serde_json::from_slice(&second).expect("json");
    assert_eq!(notes["notes"].as_array().map(Vec::len), Some(1), "{notes}");
}

/// An `--out` folder with files in it is refused (exit 2) and left as it was, unless
/// `--force`.
#[test]
fn an_out_folder_with_files_is_refused_without_force() {
    let dir = tempfile::tempdir().expect("tempdir");
    let out = dir.path().join("mine");
    std::fs::create_dir(&out).expect("mkdir");
    std::fs::write(out.join("summary.json"), "keep").expect("write");
    let args = ["run", "--in-process", "--no-record", "--out", "mine"];
    let refused = bikeloop_in(dir.path(), &args);
    refused
        .expect_code(2)
        .expect_stderr("--out")
        .expect_stderr("--force");
    assert_eq!(
        std::fs::read_to_string(out.join("summary.json")).expect("read"),
        "keep"
    );
    let forced = bikeloop_in(
        dir.path(),
        &argv("run --in-process --no-record --out mine --force"),
    );
    forced.expect_code(0);
    assert_ne!(
        std::fs::read_to_string(out.join("summary.json")).expect("read"),
        "keep"
    );
}

/// `summary.json` says what NIS mean a consistent filter has under the run's gate: under a
/// hard gate at p = 0.99 (threshold t = -2 ln 0.01) the accepted NIS are chi-square(2)
/// truncated at t, whose mean is (2 - (t + 2) e^(-t/2)) / p = 1.907, not 2.
#[test]
fn the_summary_states_the_consistent_nis_under_the_gate() {
    let dir = tempfile::tempdir().expect("tempdir");
    write_edited_seed(
        dir.path(),
        "hard.toml",
        &[("gate = \"inflate\"", "gate = 0.99")],
    );
    let t = -2.0 * 0.01_f64.ln();
    let truncated = (2.0 - (t + 2.0) * (-t / 2.0).exp()) / 0.99;
    for (file, expected) in [("hard.toml", truncated), ("", 2.0)] {
        let out = format!("out-{}", if file.is_empty() { "seed" } else { "hard" });
        let mut args = vec!["--out", out.as_str()];
        if !file.is_empty() {
            args.push(file);
        }
        let summary = run_json(dir.path(), &args);
        let got = summary["estimator"]["nis_consistent_mean"]
            .as_f64()
            .expect("nis_consistent_mean");
        // The soft gate still rejects above its 0.999999 threshold: 2 to within 1e-4.
        assert!(
            (got - expected).abs() < 1e-4,
            "{file:?}: nis_consistent_mean {got}, expected {expected}"
        );
    }
}

/// The soft gate's inflations are counted in `summary.json` in both modes (the multi-process
/// count crosses the bus in `PoseEstimate.inflated`) and agree with a replay of the run's log.
#[test]
fn the_summary_counts_the_observations_the_soft_gate_inflated() {
    let dir = tempfile::tempdir().expect("tempdir");
    let in_process = run_json(dir.path(), &["--out", "ip"]);
    let multi = bikeloop_in(
        dir.path(),
        &argv("run --no-record --format json --run-id inflated-count --out mp"),
    );
    multi.expect_code(0);
    let inflated = |summary: &serde_json::Value| {
        summary["estimator"]["inflated"]
            .as_u64()
            .unwrap_or_else(|| panic!("no estimator.inflated in {summary}"))
    };
    let count = inflated(&in_process);
    assert!(count > 0, "the seed mission's soft gate inflated nothing");
    assert_eq!(inflated(&multi.json()), count, "multi-process differs");
    let replay = bikeloop_in(
        dir.path(),
        &["replay", "ip/log.mat", "--format", "json", "--no-record"],
    );
    replay.expect_code(0);
    assert_eq!(replay.json()["inflated"].as_u64(), Some(count));
}
