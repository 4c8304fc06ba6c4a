//! Nodes of your own (`bikeloop run --external ROLE`): the Python package's controller and
//! estimator examples close the seed mission, deterministically; the planner can be started
//! by hand too; an outside node that breaks the protocol ends the run with exit 3 naming it,
//! within the documented time, leaving nothing behind; the Python package's layouts and
//! docs/protocol.md's tables are the binary's.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use serde_json::Value;

use crate::harness::{
    argv, assert_no_leftovers, bikeloop_in, repo_root, run_id, run_with_outside_node, spawn_node,
    spawn_run, wait_with_deadline,
};

fn python() -> PathBuf {
    repo_root().join(".venv/bin/python")
}

/// `python script args...`, from the checkout.
fn spawn_python(script: &str, args: &[&str]) -> Child {
    Command::new(python())
        .arg(repo_root().join(script))
        .args(args)
        .current_dir(repo_root())
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap_or_else(|e| panic!("spawn {script} (scripts/install.sh makes .venv): {e}"))
}

/// A seed-mission run with `role` external, its node started as `script`; the summary.
fn run_with_external(dir: &Path, role: &str, script: &str, tag: &str) -> Value {
    let (run, _) = run_with_outside_node(
        dir,
        role,
        tag,
        &["--no-record", "--format", "json"],
        |id, scenario| {
            let report = scenario.with_file_name(format!("node-{role}.json"));
            let (scenario, report) = (scenario.display().to_string(), report.display().to_string());
            spawn_python(
                script,
                &["--run-id", id, "--scenario", &scenario, "--report", &report],
            )
        },
    );
    serde_json::from_slice(&run.stdout).expect("summary JSON")
}

fn topics_of(summary: &Value, node: &str) -> Value {
    summary["nodes"]
        .as_array()
        .and_then(|nodes| nodes.iter().find(|n| n["name"] == node))
        .map(|n| n["topics"].clone())
        .expect("the node is in the summary")
}

#[test]
fn the_python_controller_closes_the_seed_mission_with_the_same_hash_twice() {
    let dir = tempfile::tempdir().expect("tempdir");
    let first = run_with_external(
        dir.path(),
        "controller",
        "examples/python/controller.py",
        "pyctl1",
    );
    let second = run_with_external(
        dir.path(),
        "controller",
        "examples/python/controller.py",
        "pyctl2",
    );
    for summary in [&first, &second] {
        assert_eq!(summary["waypoints_reached"], 5, "{summary}");
        assert_eq!(summary["completed"], true);
    }
    assert_eq!(
        first["trajectory_hash"], second["trajectory_hash"],
        "lockstep makes it deterministic"
    );
    // Its report reached the summary: the commands it sent, one per tick.
    let sent = topics_of(&first, "controller")["command (out)"]["sent"].as_u64();
    assert!(
        sent.is_some_and(|n| n > 3000),
        "{}",
        topics_of(&first, "controller")
    );
}

#[test]
fn the_python_estimator_is_within_twice_the_built_in_rmse() {
    let dir = tempfile::tempdir().expect("tempdir");
    let python = run_with_external(
        dir.path(),
        "estimator",
        "examples/python/estimator.py",
        "pyest",
    );
    let built_in = bikeloop_in(
        dir.path(),
        &argv("run --in-process --no-record --out b --format json"),
    );
    built_in.expect_code(0);
    let built_in = built_in.json();
    assert_eq!(python["waypoints_reached"], 5, "{python}");
    for axis in ["rmse_x_m", "rmse_y_m", "rmse_heading_rad"] {
        let (mine, theirs) = (
            python["estimator"][axis].as_f64().expect(axis),
            built_in["estimator"][axis].as_f64().expect(axis),
        );
        assert!(
            mine <= 2.0 * theirs,
            "{axis}: Python {mine} against built-in {theirs}"
        );
    }
}

#[test]
fn the_planner_can_be_started_by_hand_with_the_same_result() {
    let dir = tempfile::tempdir().expect("tempdir");
    let (run, _) = run_with_outside_node(
        dir.path(),
        "planner",
        "extplan",
        &["--no-record", "--format", "json"],
        |id, scenario| spawn_node(dir.path(), "planner", id, scenario),
    );
    let summary: Value = serde_json::from_slice(&run.stdout).expect("JSON");
    let in_process = bikeloop_in(
        dir.path(),
        &argv("run --in-process --no-record --out i --format json"),
    );
    assert_eq!(
        summary["trajectory_hash"],
        in_process.json()["trajectory_hash"]
    );
}

/// A run whose external controller is `tests/python/bad_node.py --mode MODE`: its exit code,
/// stderr, and how long it took.
fn misbehaving_controller(mode: &str, startup_timeout_s: &str) -> (Option<i32>, String, Duration) {
    let dir = tempfile::tempdir().expect("tempdir");
    let id = run_id(&format!("bad-{mode}"));
    let started = Instant::now();
    let run = spawn_run(
        dir.path(),
        &argv(&format!(
            "run --external controller --run-id {id} --no-record --out o --startup-timeout {startup_timeout_s}"
        )),
    );
    let mut node = spawn_python(
        "tests/python/bad_node.py",
        &["--run-id", &id, "--mode", mode],
    );
    let run = wait_with_deadline(run, Duration::from_secs(60));
    let took = started.elapsed();
    let _ = node.kill();
    let _ = node.wait();
    assert_no_leftovers(&id);
    (
        run.status.code(),
        String::from_utf8_lossy(&run.stderr).into_owned(),
        took,
    )
}

#[test]
fn an_outside_node_that_never_says_ready_is_named_after_the_startup_timeout() {
    let (code, stderr, took) = misbehaving_controller("no-ready", "3");
    assert_eq!(code, Some(3), "{stderr}");
    assert!(
        stderr.contains("external controller") && stderr.contains("no Ready within 3s"),
        "{stderr}"
    );
    // The timeout, plus the grace the built-in nodes get to stop.
    let bound = Duration::from_secs(3) + shell::protocol::STOP_GRACE + Duration::from_secs(2);
    assert!(took < bound, "{took:?}");
}

#[test]
fn an_outside_node_with_a_wrong_node_id_is_counted_and_named_at_the_startup_timeout() {
    // Its messages are invalid: dropped and counted, never fatal by themselves (a stray
    // process could send them too), so the run ends at the startup timeout, naming the
    // node that never became ready and what the launcher dropped.
    let (code, stderr, took) = misbehaving_controller("wrong-id", "3");
    assert_eq!(code, Some(3), "{stderr}");
    assert!(
        stderr.contains("external controller") && stderr.contains("unknown code 5"),
        "{stderr}"
    );
    let bound = Duration::from_secs(3) + shell::protocol::STOP_GRACE + Duration::from_secs(3);
    assert!(took < bound, "{took:?}");
}

#[test]
fn an_outside_node_that_stops_heartbeating_is_named_within_the_hang_time() {
    let (code, stderr, took) = misbehaving_controller("silent", "20");
    assert_eq!(code, Some(3), "{stderr}");
    assert!(
        stderr.contains("external controller") && stderr.contains("stopped answering"),
        "{stderr}"
    );
    let bound = shell::protocol::HUNG_AFTER + shell::protocol::STOP_GRACE + Duration::from_secs(8);
    assert!(took < bound, "{took:?}");
}

#[test]
fn regression_an_outside_node_that_exits_is_reported_as_exited_not_as_hung() {
    // It exits without a word: its bus node goes, which the launcher notices long before
    // the hang window (it said "stopped answering (no heartbeat for 3s)" 3 s later).
    let (code, stderr, took) = misbehaving_controller("die", "20");
    assert_eq!(code, Some(3), "{stderr}");
    assert!(
        stderr.contains("external controller exited") && !stderr.contains("stopped answering"),
        "{stderr}"
    );
    let bound = shell::protocol::HUNG_AFTER + shell::protocol::STOP_GRACE + Duration::from_secs(4);
    assert!(took < bound, "{took:?}");
}

#[test]
fn external_prints_how_to_start_the_node_in_rust_and_in_python() {
    let (_, stderr, _) = misbehaving_controller("no-ready", "1");
    assert!(
        stderr.contains("bikeloop node controller --run-id"),
        "{stderr}"
    );
    assert!(stderr.contains("examples/python/controller.py"), "{stderr}");
    assert!(
        stderr.contains("cargo run --release -p pure-pursuit"),
        "{stderr}"
    );
}

#[test]
fn the_python_package_and_the_protocol_page_carry_the_binarys_layouts() {
    let printed = bikeloop_in(&repo_root(), &["bus", "schema"]);
    printed.expect_code(0);
    let committed = std::fs::read_to_string(repo_root().join("python/bikeloop/schema.json"))
        .expect("schema.json");
    assert_eq!(
        committed, printed.stdout,
        "python/bikeloop/schema.json differs from `bikeloop bus schema`: regenerate it (scripts/figures.sh) and update the ctypes structures"
    );
    // The package checks its structures against it at import, and the check can fail.
    let check = Command::new(python())
        .arg(repo_root().join("tests/python/test_layout.py"))
        .output()
        .expect("run test_layout.py");
    assert!(
        check.status.success(),
        "{}{}",
        String::from_utf8_lossy(&check.stdout),
        String::from_utf8_lossy(&check.stderr)
    );
    // docs/protocol.md's tables are the binary's.
    let page =
        std::fs::read_to_string(repo_root().join("docs/protocol.md")).expect("docs/protocol.md");
    let tables = bikeloop_in(&repo_root(), &["bus", "schema", "--format", "markdown"]);
    let (begin, end) = (
        "<!-- generated: bikeloop bus schema --format markdown -->\n",
        "<!-- end generated -->",
    );
    let start = page
        .find(begin)
        .expect("the generated section's start marker")
        + begin.len();
    let stop = page[start..].find(end).expect("its end marker") + start;
    assert_eq!(
        &page[start..stop],
        tables.stdout,
        "docs/protocol.md's tables are stale: scripts/figures.sh"
    );
}
