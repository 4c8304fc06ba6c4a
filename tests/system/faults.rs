//! Fault injection (`--fault`, `[[faults]]`): each kind shows its effect in `summary.json`,
//! the seed mission survives the list of faults, bad faults are refused before
//! the run, and process faults end a multi-process run with exit 3.

use serde_json::Value;

use crate::harness::{argv, bikeloop_in, write_edited_seed};

/// Runs the seed mission in process with `faults`, returns (exit code, summary).
fn run_with(faults: &[&str]) -> (i32, Value) {
    run_edited_with(None, faults)
}

/// [`run_with`] on the seed scenario with one line replaced (`(find, replace)`).
fn run_edited_with(edit: Option<(&str, &str)>, faults: &[&str]) -> (i32, Value) {
    let dir = tempfile::tempdir().expect("tempdir");
    let mut args = vec!["run", "--in-process", "--no-record", "--format", "json"];
    if let Some(edit) = edit {
        write_edited_seed(dir.path(), "edited.toml", &[edit]);
        args.push("edited.toml");
    }
    for fault in faults {
        args.extend(["--fault", fault]);
    }
    let run = bikeloop_in(dir.path(), &args);
    let code = run.code.unwrap_or(-1);
    assert!(
        code == 0 || code == 1,
        "the run must score (exit 0 or 1), got {code}: {}",
        run.stderr
    );
    (code, run.json())
}

fn fault(summary: &Value, index: usize) -> &Value {
    &summary["faults"][index]
}

fn num(v: &Value, key: &str) -> f64 {
    v[key]
        .as_f64()
        .unwrap_or_else(|| panic!("{key} is not a number in {v}"))
}

fn effect(v: &Value, key: &str) -> u64 {
    v["effects"][key]
        .as_u64()
        .unwrap_or_else(|| panic!("effects.{key} missing in {v}"))
}

fn baseline() -> Value {
    run_with(&[]).1
}

#[test]
fn a_lidar_dropout_stops_the_corrections_inside_its_window_only() {
    let (code, s) = run_with(&["lidar-dropout@20..25"]);
    assert_eq!(code, 0, "the mission completes: {s}");
    let f = fault(&s, 0);
    assert_eq!(f["kind"], "lidar-dropout");
    assert_eq!(num(f, "updates_in_window"), 0.0, "{f}");
    // 5 s at 10 Hz.
    assert_eq!(effect(f, "scans_dropped"), 50, "{f}");
    let base = baseline();
    assert!(
        num(&s["estimator"], "updates") < num(&base["estimator"], "updates"),
        "fewer corrections than without the fault"
    );
}

#[test]
fn outliers_are_gated_and_the_error_stays_bounded() {
    // The hard gate (`gate = 0.99`) rejects most spurious ranges: they are far off.
    let hard = Some(("gate = \"inflate\"", "gate = 0.99"));
    let (code, s) = run_edited_with(hard, &["outliers@0..70:probability=0.1"]);
    assert_eq!(code, 0, "{s}");
    let f = fault(&s, 0);
    let corrupted = effect(f, "observations_corrupted");
    assert!(corrupted > 100, "{f}");
    let base = run_edited_with(hard, &[]).1;
    let extra_gated = num(&s["estimator"], "gated") - num(&base["estimator"], "gated");
    assert!(
        extra_gated > 0.5 * corrupted as f64,
        "gated {extra_gated} of {corrupted}: {s}"
    );
    assert!(num(&s["estimator"], "max_position_error_m") < 1.5, "{s}");
    // The default soft gate rejects none of them but inflates their covariance by NIS/g,
    // so each moves the estimate by a small fraction of its error: the error stays as
    // bounded as under the hard gate.
    let (code, soft) = run_with(&["outliers@0..70:probability=0.1"]);
    assert_eq!(code, 0, "{soft}");
    assert_eq!(num(&soft["estimator"], "gated"), 0.0, "{soft}");
    assert!(
        num(&soft["estimator"], "max_position_error_m") < 1.5,
        "{soft}"
    );
}

#[test]
fn an_odometry_scale_error_alters_every_sample_in_its_window() {
    let (code, s) = run_with(&["odometry-scale@0..80:scale=1.05"]);
    assert_eq!(code, 0, "{s}");
    let f = fault(&s, 0);
    assert!(effect(f, "odometry_samples_altered") > 3000, "{f}");
    let base = baseline();
    assert!(
        num(&s, "odometry_only_final_error_m") != num(&base, "odometry_only_final_error_m"),
        "dead reckoning sees the scale error"
    );
    assert!(num(&s["estimator"], "max_position_error_m") < 1.5, "{s}");
}

#[test]
fn odometry_drops_are_counted_and_the_mission_completes() {
    let (code, s) = run_with(&["drop@0..80:topic=odometry,probability=0.2"]);
    assert_eq!(code, 0, "{s}");
    let f = fault(&s, 0);
    let dropped = effect(f, "messages_dropped");
    let seen = effect(f, "messages_in_window");
    let rate = dropped as f64 / seen as f64;
    assert!((0.17..0.23).contains(&rate), "{dropped} of {seen}");
}

#[test]
fn a_low_friction_patch_over_an_arc_is_survived() {
    // Waypoint 1 (80, 120) lies on the first arc of the seed route.
    let (code, s) = run_with(&["patch@0..80:x_m=80,y_m=120,half_x_m=6,half_y_m=6,mu=0.3"]);
    assert_eq!(code, 0, "{s}");
    assert!(num(&s["slip"], "time_on_low_friction_s") > 0.5, "{s}");
}

#[test]
fn a_kidnapping_of_5_m_is_detected_and_the_estimate_recovers() {
    let (code, s) = run_with(&["kidnap@30:dx_m=5"]);
    assert_eq!(code, 0, "{s}");
    let f = fault(&s, 0);
    assert!(num(f, "max_position_error_m") > 4.0, "the jump shows: {f}");
    let reinit = num(f, "reinitialised_after_s");
    assert!(reinit > 0.0 && reinit < 5.0, "{f}");
    let recovered = num(f, "recovered_after_s");
    assert!(recovered < 10.0, "{f}");
}

#[test]
fn a_bad_fault_is_refused_before_the_run_naming_it() {
    let dir = tempfile::tempdir().expect("tempdir");
    for (spec, needle) in [
        ("tornado@1..2", "tornado"),
        ("outliers@1..2:probability=1.5", "probability"),
        ("ice@1..2:mu=0.2,bogus=1", "bogus"),
        ("landmark-missing@1..2:id=99", "99"),
        ("kill@12:node=estimator", "multi-process"),
    ] {
        let run = bikeloop_in(
            dir.path(),
            &["run", "--in-process", "--no-record", "--fault", spec],
        );
        run.expect_code(2);
        assert!(run.stderr.contains(needle), "{spec}: {}", run.stderr);
        assert!(!dir.path().join("runs").exists(), "{spec}: nothing ran");
    }
}

#[test]
fn bikeloop_faults_lists_every_kind_with_an_example_that_parses() {
    let dir = tempfile::tempdir().expect("tempdir");
    let run = bikeloop_in(dir.path(), &["faults", "--format", "json"]);
    run.expect_code(0);
    let kinds = run.json();
    let kinds = kinds.as_array().expect("array");
    assert_eq!(kinds.len(), 20);
    for kind in kinds {
        let example = kind["example"].as_str().expect("example");
        assert!(example.starts_with(kind["name"].as_str().expect("name")));
    }
}

/// Regression: `bikeloop faults` said `landmark-missing`'s id was 0-based, but the ids are the
/// 1-based ones the lidar reports (`[[sim.landmarks]]` position + 1), so `id=0` was refused
/// and `id=1` hid the first landmark. The help now says what the run does.
#[test]
fn the_landmark_missing_id_is_the_one_based_id_its_help_names() {
    let dir = tempfile::tempdir().expect("tempdir");
    let kinds = bikeloop_in(dir.path(), &["faults", "--format", "json"]).json();
    let kinds = kinds.as_array().expect("array");
    let kind = kinds.iter().find(|k| k["name"] == "landmark-missing");
    let help = kind.expect("listed")["params"][0]["help"]
        .as_str()
        .expect("help");
    assert!(help.contains("1-based"), "{help}");

    bikeloop_in(
        dir.path(),
        &argv("run --in-process --no-record --fault landmark-missing@0..60:id=0"),
    )
    .expect_code(2)
    .expect_stderr("landmark ids [1, 2, 3, 4, 5, 6] (got 0)");
    let (_, s) = run_with(&["landmark-missing@0..60:id=1"]);
    assert!(effect(fault(&s, 0), "observations_removed") > 0, "{s}");
}

/// Runs the seed mission with `faults` in both modes and returns both summaries.
fn both_modes(faults: &[&str]) -> (Value, Value) {
    let dir = tempfile::tempdir().expect("tempdir");
    let mut modes = Vec::new();
    for (mode, run_id) in [(Some("--in-process"), None), (None, Some("faults-equal"))] {
        let mut args = vec!["run", "--no-record", "--format", "json"];
        args.extend(mode);
        if let Some(id) = run_id {
            args.extend(["--run-id", id]);
        }
        for fault in faults {
            args.extend(["--fault", fault]);
        }
        let run = bikeloop_in(dir.path(), &args);
        assert!(
            matches!(run.code, Some(0 | 1)),
            "{:?}: {}",
            mode,
            run.stderr
        );
        modes.push(run.json());
    }
    let multi = modes.pop().expect("multi");
    let in_process = modes.pop().expect("in process");
    (in_process, multi)
}

#[test]
fn bus_sensor_and_slip_faults_give_the_same_run_in_both_modes() {
    let (a, b) = both_modes(&[
        "drop@5..15:topic=odometry,probability=0.3",
        "delay@20..24:topic=estimate,ticks=40",
        "drop@30..32:topic=command,probability=0.5",
        "outliers@35..45:probability=0.2",
        "kidnap@50:dx_m=3",
    ]);
    assert_eq!(a["trajectory_hash"], b["trajectory_hash"], "{a}\n{b}");
    assert_eq!(a["faults"], b["faults"], "every fault figure agrees");
    assert_eq!(a["estimator"], b["estimator"]);
    // The 40-tick estimate delay (0.8 s > stale_estimate_s) made the controller brake.
    assert!(
        a["faults"][1]["braked_ticks"].as_u64().expect("braked") > 0,
        "{a}"
    );
}

#[test]
fn a_killed_node_ends_the_run_with_exit_3_naming_it() {
    let dir = tempfile::tempdir().expect("tempdir");
    let run = bikeloop_in(
        dir.path(),
        &argv("run --no-record --run-id faults-kill --fault kill@10:node=estimator"),
    );
    run.expect_code(3).expect_stderr("estimator");
    assert!(
        run.stderr.contains("signal") || run.stderr.contains("killed"),
        "{}",
        run.stderr
    );
}

#[test]
fn a_hung_node_is_caught_by_the_watchdog() {
    let dir = tempfile::tempdir().expect("tempdir");
    let run = bikeloop_in(
        dir.path(),
        &argv("run --no-record --run-id faults-hang --fault hang@10..20:node=controller"),
    );
    run.expect_code(3)
        .expect_stderr("controller")
        .expect_stderr("stopped answering");
}

#[test]
fn every_other_kind_changes_the_run_and_says_what_it_did() {
    let base = baseline();
    let base_hash = base["trajectory_hash"].clone();
    // (spec, the effect counter that must be > 0, or "" when only the run changes)
    for (spec, counter) in [
        ("ice@30..40:mu=0.2", ""),
        ("grip-loss@10..20:axle=front,scale=0.3", ""),
        ("range-bias@10..30:bias_m=0.5", "observations_corrupted"),
        ("bearing-bias@10..30:bias_deg=10", "observations_corrupted"),
        (
            "noise-scale@10..30:sensor=lidar,factor=3",
            "observations_corrupted",
        ),
        ("landmark-missing@0..80:id=1", "observations_removed"),
        ("ghost@0..80:probability=0.2", "spurious_added"),
        (
            "odometry-bias@10..30:v_bias_mps=0.3",
            "odometry_samples_altered",
        ),
        (
            "gyro-bias@10..30:bias_radps=0.05",
            "odometry_samples_altered",
        ),
        ("stuck@20..22:sensor=odometry", "samples_frozen"),
        ("latency@20..30:sensor=lidar,ticks=5", "samples_delayed"),
        ("delay@20..24:topic=estimate,ticks=40", "messages_delayed"),
    ] {
        let (_, s) = run_with(&[spec]);
        assert_ne!(s["trajectory_hash"], base_hash, "{spec} changed nothing");
        let f = fault(&s, 0);
        if !counter.is_empty() {
            assert!(effect(f, counter) > 0, "{spec}: {counter} = 0 in {f}");
        }
        if spec.starts_with("ice") || spec.starts_with("grip") || spec.starts_with("wheel") {
            // Slip faults act through the tyres: the truth shows it.
            assert!(
                s["slip"]["max_abs_slip_angle_rad"] != base["slip"]["max_abs_slip_angle_rad"]
                    || s["slip"]["min_mu"] != base["slip"]["min_mu"],
                "{spec}: {}",
                s["slip"]
            );
        }
    }
}
