//! `bikeloop run` with one OS process per node over iceoryx2: equivalence with the
//! in-process run, isolation, supervision (a dead node ends the run with exit code 3 and no
//! leftovers), and recovery after `kill -9`.

use std::time::{Duration, Instant};

use crate::harness::{
    argv, assert_no_leftovers, bikeloop_in, bikeloop_logging, node_pid, run_id,
    run_with_outside_node, spawn_node, spawn_realtime_run, spawn_run, wait_with_deadline,
    write_edited_seed,
};

#[test]
fn multi_process_seed_mission_completes_with_the_in_process_trajectory_hash() {
    let dir = tempfile::tempdir().expect("tempdir");
    let id = run_id("equal");
    let multi = bikeloop_in(
        dir.path(),
        &["run", "--run-id", &id, "--out", "multi", "--format", "json"],
    );
    multi.expect_code(0);
    let multi = multi.json();
    let single = bikeloop_in(
        dir.path(),
        &["run", "--in-process", "--out", "single", "--format", "json"],
    );
    single.expect_code(0);
    let single = single.json();
    assert_eq!(multi["mode"], "multi-process");
    assert_eq!(multi["completed"], true);
    assert_eq!(
        multi["trajectory_hash"], single["trajectory_hash"],
        "same scenario and seed, same trajectory"
    );
    assert_eq!(multi["estimator"], single["estimator"]);
    assert_eq!(multi["controller"], single["controller"]);
    assert_eq!(multi["waypoints"], single["waypoints"]);
    let nodes = multi["nodes"].as_array().expect("nodes");
    let names: Vec<&str> = nodes
        .iter()
        .map(|n| n["name"].as_str().expect("name"))
        .collect();
    assert_eq!(
        names,
        ["planner", "controller", "estimator", "sim", "launcher"]
    );
    for node in nodes.iter().filter(|n| n["name"] != "launcher") {
        assert_eq!(
            node["exit"],
            serde_json::json!({"kind": "code", "value": 0}),
            "{node}"
        );
        assert!(node["pid"].as_u64().is_some());
        for (port, counters) in node["topics"].as_object().expect("topics") {
            assert_eq!(counters["rejected"], 0, "{} {port}", node["name"]);
            // The planner is outside the lockstep loop: it samples the estimates (its clock
            // for process faults), and on a loaded machine it may fall 16 behind and skip
            // some, counted as dropped. Every port of the loop itself is lossless.
            if node["name"] == "planner" && port == "pose_estimate (in)" {
                continue;
            }
            assert_eq!(counters["dropped"], 0, "{} {port}", node["name"]);
        }
    }
    // Lockstep is lossless: every command the controller sent reached the sim and the launcher.
    let sent = &nodes[1]["topics"]["command (out)"]["sent"];
    assert_eq!(&nodes[3]["topics"]["command (in)"]["received"], sent);
    assert_eq!(
        &nodes[3]["topics"]["pose_estimate (in)"]["received"],
        &nodes[2]["topics"]["pose_estimate (out)"]["sent"]
    );
    assert_no_leftovers(&id);
}

#[test]
fn two_runs_at_once_stay_isolated() {
    let dir = tempfile::tempdir().expect("tempdir");
    let (a, b) = (run_id("iso-a"), run_id("iso-b"));
    let first = spawn_run(
        dir.path(),
        &["run", "--run-id", &a, "--out", "a", "--format", "json"],
    );
    let second = spawn_run(
        dir.path(),
        &["run", "--run-id", &b, "--out", "b", "--format", "json"],
    );
    let first = wait_with_deadline(first, Duration::from_secs(120));
    let second = wait_with_deadline(second, Duration::from_secs(120));
    for output in [&first, &second] {
        assert_eq!(
            output.status.code(),
            Some(0),
            "{}",
            String::from_utf8_lossy(&output.stderr)
        );
    }
    let hash = |o: &std::process::Output| {
        serde_json::from_slice::<serde_json::Value>(&o.stdout).expect("json")["trajectory_hash"]
            .clone()
    };
    assert_eq!(hash(&first), hash(&second));
    assert_no_leftovers(&a);
    assert_no_leftovers(&b);
}

#[test]
fn killing_any_node_mid_run_exits_3_naming_it_and_leaves_nothing_behind() {
    let dir = tempfile::tempdir().expect("tempdir");
    for kind in ["sim", "estimator", "planner", "controller"] {
        let id = run_id(&format!("kill-{kind}"));
        let run = spawn_realtime_run(dir.path(), &id, kind);
        let pid = node_pid(&id, kind);
        std::thread::sleep(Duration::from_millis(1500));
        unsafe { libc::kill(pid as i32, libc::SIGKILL) };
        let started = Instant::now();
        let output = wait_with_deadline(run, Duration::from_secs(30));
        let stderr = String::from_utf8_lossy(&output.stderr);
        assert_eq!(output.status.code(), Some(3), "killing {kind}: {stderr}");
        assert!(
            stderr.contains(&format!("node {kind}")),
            "the message names the node: {stderr}"
        );
        assert!(stderr.contains("SIGKILL"), "and how it died: {stderr}");
        assert!(
            started.elapsed() < Duration::from_secs(5),
            "the run stopped promptly"
        );
        assert_no_leftovers(&id);
    }
}

#[test]
fn a_run_after_kill_9_of_everything_starts_cleanly() {
    let dir = tempfile::tempdir().expect("tempdir");
    let id = run_id("crash");
    let run = spawn_realtime_run(dir.path(), &id, "crashed");
    let launcher = run.id();
    let nodes: Vec<u32> = ["sim", "estimator", "planner", "controller"]
        .iter()
        .map(|k| node_pid(&id, k))
        .collect();
    std::thread::sleep(Duration::from_millis(1000));
    for pid in nodes.iter().chain([&launcher]) {
        unsafe { libc::kill(*pid as i32, libc::SIGKILL) };
    }
    let _ = wait_with_deadline(run, Duration::from_secs(10));
    // The same run id again: leftovers of the crash must not break it.
    let again = bikeloop_in(
        dir.path(),
        &["run", "--run-id", &id, "--out", "again", "--format", "json"],
    );
    again.expect_code(0);
    assert_eq!(again.json()["completed"], true);
    assert_no_leftovers(&id);
}

#[test]
fn realtime_run_reports_latency_and_completes() {
    let dir = tempfile::tempdir().expect("tempdir");
    let id = run_id("realtime");
    let run = bikeloop_in(
        dir.path(),
        &argv(&format!(
            "run --run-id {id} --realtime --speed 20 --format json"
        )),
    );
    run.expect_code(0);
    let json = run.json();
    assert_eq!(json["completed"], true);
    let realtime = &json["realtime"];
    assert_eq!(realtime["speed"], 20.0);
    let (p50, p99) = (
        realtime["latency_p50_ms"].as_f64().expect("p50"),
        realtime["latency_p99_ms"].as_f64().expect("p99"),
    );
    assert!(p50 > 0.0 && p50 <= p99, "p50 {p50} p99 {p99}");
    assert!(realtime["commands"].as_u64().expect("commands") > 1000);
    assert!(
        json["wall_time_s"].as_f64().expect("wall") > 72.0 / 20.0 * 0.9,
        "paced to the wall clock"
    );
    assert_no_leftovers(&id);
}

#[test]
fn sigterm_to_the_launcher_stops_the_run_cleanly() {
    let dir = tempfile::tempdir().expect("tempdir");
    let id = run_id("sigterm");
    let run = spawn_realtime_run(dir.path(), &id, "term");
    let launcher = run.id();
    let _ = node_pid(&id, "sim");
    std::thread::sleep(Duration::from_millis(1000));
    unsafe { libc::kill(launcher as i32, libc::SIGTERM) };
    let output = wait_with_deadline(run, Duration::from_secs(10));
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert_eq!(output.status.code(), Some(130), "{stderr}");
    assert!(stderr.contains("interrupted"), "{stderr}");
    assert_no_leftovers(&id);
}

#[test]
fn an_external_estimator_started_by_the_user_takes_the_estimators_place() {
    let dir = tempfile::tempdir().expect("tempdir");
    let (output, _) = run_with_outside_node(
        dir.path(),
        "estimator",
        "external",
        &["--format", "json"],
        |id, scenario| spawn_node(dir.path(), "estimator", id, scenario),
    );
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(
        stderr.contains("bikeloop node estimator --run-id"),
        "the launcher says what to start: {stderr}"
    );
    let json: serde_json::Value = serde_json::from_slice(&output.stdout).expect("json");
    assert_eq!(json["completed"], true);
    let estimator = &json["nodes"][2];
    assert_eq!(estimator["name"], "estimator");
    assert!(
        estimator["pid"].is_null() && estimator["exit"].is_null(),
        "not ours: {estimator}"
    );
}

#[test]
fn bench_prints_absolute_figures_and_ratios() {
    let run = bikeloop_in(
        tempfile::tempdir().expect("tempdir").path(),
        &["bench", "--runs", "1", "--round-trips", "200"],
    );
    run.expect_code(0);
    for needle in [
        "in-process",
        "multi-process loop",
        "x real time",
        "raw bus round trip (3 hops",
        "physics floor",
        "in-process tick / physics floor: ",
        "in-process tick by stage [us]: physics ",
        "sweep throughput: ",
        "multi-process tick / (in-process tick + raw round trip): ",
        "(the last flush and the footer), and while running ",
    ] {
        assert!(
            run.stdout.contains(needle),
            "{needle:?} missing:\n{}",
            run.stdout
        );
    }
}

#[test]
fn replanning_far_off_the_path_gives_the_same_run_in_both_modes() {
    let dir = tempfile::tempdir().expect("tempdir");
    write_edited_seed(
        dir.path(),
        "replan.toml",
        &[("replan_distance_m = 10.0 ", "replan_distance_m = 0.3 ")],
    );
    let id = run_id("replan");
    let multi = bikeloop_logging(
        dir.path(),
        &argv(&format!(
            "run replan.toml --run-id {id} --out m --format json"
        )),
        Some("info"),
    );
    multi.expect_code(0);
    assert!(
        multi.stderr.contains("planner: re-plan 1 at tick"),
        "with RUST_LOG=info the planner says when it re-plans: {}",
        multi.stderr
    );
    let single = bikeloop_in(
        dir.path(),
        &argv("run replan.toml --in-process --out s --format json"),
    );
    single.expect_code(0);
    let (multi, single) = (multi.json(), single.json());
    assert!(
        single["replans"].as_u64().expect("replans") > 0,
        "0.3 m is below the seed's tracking error"
    );
    // Every figure, to the last bit (regression: serde_json without float_roundtrip
    // changed the sim node's report by one ulp on its way to the launcher).
    for key in [
        "replans",
        "trajectory_hash",
        "waypoints",
        "estimator",
        "controller",
        "slip",
        "odometry_only_max_error_m",
    ] {
        assert_eq!(multi[key], single[key], "{key}");
    }
    assert_no_leftovers(&id);
}
