//! `bikeloop check`: bad scenarios exit 2 with a message naming the key.

use crate::harness::{bikeloop, bikeloop_in};

fn check_variant(find: &str, replace: &str) -> crate::harness::Run {
    let dir = tempfile::tempdir().expect("tempdir");
    let printed = bikeloop_in(dir.path(), &["scenario", "print"]);
    assert!(
        printed.stdout.contains(find),
        "seed scenario lacks {find:?}"
    );
    std::fs::write(
        dir.path().join("bad.toml"),
        printed.stdout.replacen(find, replace, 1),
    )
    .expect("write");
    bikeloop_in(dir.path(), &["check", "bad.toml"])
}

#[test]
fn check_rejects_an_unknown_key_and_names_it() {
    let run = check_variant("turn_radius = 5.0", "turn_raduis = 5.0");
    run.expect_code(2);
    assert!(run.stderr.contains("turn_raduis"), "{}", run.stderr);
    assert!(
        run.stderr.contains("turn_radius"),
        "should say what is allowed: {}",
        run.stderr
    );
}

#[test]
fn check_rejects_a_negative_radius_and_names_the_key() {
    let run = check_variant("turn_radius = 5.0", "turn_radius = -5.0");
    run.expect_code(2);
    assert!(run.stderr.contains("planner.turn_radius"), "{}", run.stderr);
}

#[test]
fn check_rejects_a_wrong_type_and_names_the_key() {
    let run = check_variant("gain = 2.0", "gain = \"two\"");
    run.expect_code(2);
    assert!(run.stderr.contains("gain"), "{}", run.stderr);
}

#[test]
fn check_rejects_an_estimator_gate_out_of_range() {
    let run = check_variant("gate = \"inflate\"", "gate = 1.5");
    run.expect_code(2);
    assert!(run.stderr.contains("gate"), "{}", run.stderr);
}

/// Regression: `check` passed a per-landmark r_var of the wrong length, which `run`
/// refused only once its nodes were up (exit 3, `error: error:`). Now both refuse it
/// before anything starts, with the same message.
#[test]
fn check_and_run_refuse_an_r_var_list_of_the_wrong_length_alike() {
    let dir = tempfile::tempdir().expect("tempdir");
    let printed = bikeloop_in(dir.path(), &["scenario", "print"])
        .stdout
        .clone();
    let find = "r_var = [0.01, 0.01, 0.01, 0.09, 0.09, 0.09]";
    assert!(printed.contains(find), "seed scenario lacks {find:?}");
    std::fs::write(
        dir.path().join("bad.toml"),
        printed.replacen(find, "r_var = [0.01, 0.01]", 1),
    )
    .expect("write");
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
        assert!(!run.stderr.contains("error: error:"), "{}", run.stderr);
        assert!(
            !dir.path().join("runs").exists(),
            "{args:?}: nothing may start"
        );
    }
    assert!(
        check.stderr.contains("estimator.r_var has 2 values"),
        "{}",
        check.stderr
    );
}

#[test]
fn check_rejects_a_missing_file_with_exit_2() {
    let run = bikeloop(&["check", "does-not-exist.toml"]);
    run.expect_code(2);
    assert!(run.stderr.contains("does-not-exist.toml"), "{}", run.stderr);
}

#[test]
fn plan_with_a_broken_scenario_exits_2_without_panicking() {
    let dir = tempfile::tempdir().expect("tempdir");
    std::fs::write(dir.path().join("bad.toml"), "name = \"x\"\nseed = 1\n").expect("write");
    let run = bikeloop_in(dir.path(), &["plan", "bad.toml"]);
    run.expect_code(2);
    assert!(run.stderr.contains("mission"), "{}", run.stderr);
    assert!(!run.stderr.contains("panicked"), "{}", run.stderr);
}

#[test]
fn regression_check_rejects_coordinates_too_large_to_plan() {
    let run = check_variant("{ x = 80.0, y = 120.0", "{ x = 1e308, y = 120.0");
    run.expect_code(2);
    assert!(
        run.stderr.contains("mission.waypoints[1].x"),
        "{}",
        run.stderr
    );
}

#[test]
fn check_names_the_key_path_of_a_type_error() {
    let run = check_variant("{ x = 80.0, y = 120.0", "{ x = \"far\", y = 120.0");
    run.expect_code(2);
    assert!(
        run.stderr.contains("mission.waypoints[1].x"),
        "{}",
        run.stderr
    );
}

#[test]
fn check_reports_every_file_and_fails_if_any_is_bad() {
    let dir = tempfile::tempdir().expect("tempdir");
    let printed = bikeloop_in(dir.path(), &["scenario", "print"]);
    std::fs::write(dir.path().join("good.toml"), &printed.stdout).expect("write");
    std::fs::write(dir.path().join("bad.toml"), "name = 1\n").expect("write");
    let run = bikeloop_in(dir.path(), &["check", "good.toml", "bad.toml"]);
    run.expect_code(2);
    assert!(run.stdout.contains("ok: good.toml"), "{}", run.stdout);
    assert!(run.stderr.contains("bad.toml"), "{}", run.stderr);
}
