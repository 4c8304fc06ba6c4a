//! `bikeloop check`: bad scenarios exit 2 with a message naming the key.

use crate::harness::{argv, bikeloop, bikeloop_in, write_edited_seed};

fn check_variant(find: &str, replace: &str) -> crate::harness::Run {
    let dir = tempfile::tempdir().expect("tempdir");
    write_edited_seed(dir.path(), "bad.toml", &[(find, replace)]);
    bikeloop_in(dir.path(), &["check", "bad.toml"])
}

#[test]
fn check_rejects_an_unknown_key_and_names_it() {
    let run = check_variant("turn_radius = 5.0", "turn_raduis = 5.0");
    run.expect_code(2).expect_stderr("turn_raduis");
    assert!(
        run.stderr.contains("turn_radius"),
        "should say what is allowed: {}",
        run.stderr
    );
}

/// Each edit of the seed scenario is refused with exit 2, naming the key: (find, replace,
/// key). The coordinate case is a regression: 1e308 passed `check` and broke the planner.
#[test]
fn check_rejects_a_bad_value_and_names_its_key() {
    let (radius, waypoint_x) = ("planner.turn_radius", "mission.waypoints[1].x");
    let cases = [
        ("turn_radius = 5.0", "turn_radius = -5.0", radius),
        ("gain = 2.0", "gain = \"two\"", "gain"),
        ("gate = \"inflate\"", "gate = 1.5", "gate"),
        ("x = 80.0", "x = 1e308", waypoint_x),
        ("x = 80.0", "x = \"far\"", waypoint_x),
    ];
    for (find, replace, key) in cases {
        let run = check_variant(find, replace);
        assert!(
            run.code == Some(2) && run.stderr.contains(key),
            "{find:?} -> {replace:?}: exit {:?}, should name {key}:\n{}",
            run.code,
            run.stderr
        );
    }
}

/// Regression: `sim.time_limit_s = 1e8` aborted `check` and `run` (SIGABRT, "memory
/// allocation of 40000000016 bytes failed"): the scorer reserved a log row for every control
/// tick up to the limit. The limit only caps the mission, which ends at its last waypoint, so
/// the scenario is valid and runs in both modes.
#[test]
fn regression_a_huge_time_limit_is_accepted_and_runs() {
    let dir = tempfile::tempdir().expect("tempdir");
    let edit = ("time_limit_s = 200.0", "time_limit_s = 1e8");
    write_edited_seed(dir.path(), "long.toml", &[edit]);
    bikeloop_in(dir.path(), &["check", "long.toml"]).expect_code(0);
    for (mode, out) in [("", "multi"), ("--in-process", "in-process")] {
        let line = format!("run {mode} --no-record --out {out} long.toml");
        bikeloop_in(dir.path(), &argv(&line))
            .expect_code(0)
            .expect_stdout("5 of 5 waypoints");
    }
}

/// Regression: `check` passed a per-landmark r_var of the wrong length, which `run`
/// refused only once its nodes were up (exit 3, `error: error:`). Now both refuse it
/// before anything starts, with the same message.
#[test]
fn check_and_run_refuse_an_r_var_list_of_the_wrong_length_alike() {
    let dir = tempfile::tempdir().expect("tempdir");
    let find = "r_var = [0.01, 0.01, 0.01, 0.09, 0.09, 0.09]";
    write_edited_seed(dir.path(), "bad.toml", &[(find, "r_var = [0.01, 0.01]")]);
    let check = bikeloop_in(dir.path(), &["check", "bad.toml"]);
    check.expect_code(2);
    for args in [
        &["run", "bad.toml"][..],
        &["run", "bad.toml", "--in-process"][..],
    ] {
        let run = bikeloop_in(dir.path(), args);
        run.expect_code(2);
        assert!(
            run.stderr
                .contains("estimator.r_var has 2 values but there are 6 landmarks"),
            "{}",
            run.stderr
        );
        run.expect_stderr_lacks("error: error:");
        assert!(
            !dir.path().join("runs").exists(),
            "{args:?}: nothing may start"
        );
    }
    check.expect_stderr("estimator.r_var has 2 values");
}

#[test]
fn check_rejects_a_missing_file_with_exit_2() {
    let run = bikeloop(&["check", "does-not-exist.toml"]);
    run.expect_code(2).expect_stderr("does-not-exist.toml");
}

#[test]
fn plan_with_a_broken_scenario_exits_2_without_panicking() {
    let dir = tempfile::tempdir().expect("tempdir");
    std::fs::write(dir.path().join("bad.toml"), "name = \"x\"\nseed = 1\n").expect("write");
    let run = bikeloop_in(dir.path(), &["plan", "bad.toml"]);
    run.expect_code(2)
        .expect_stderr("mission")
        .expect_stderr_lacks("panicked");
}

#[test]
fn check_reports_every_file_and_fails_if_any_is_bad() {
    let dir = tempfile::tempdir().expect("tempdir");
    let printed = bikeloop_in(dir.path(), &["scenario", "print"]);
    std::fs::write(dir.path().join("good.toml"), &printed.stdout).expect("write");
    std::fs::write(dir.path().join("bad.toml"), "name = 1\n").expect("write");
    let run = bikeloop_in(dir.path(), &["check", "good.toml", "bad.toml"]);
    run.expect_code(2)
        .expect_stdout("ok: good.toml")
        .expect_stderr("bad.toml");
}
