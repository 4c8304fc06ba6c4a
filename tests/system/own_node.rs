//! A program of your own as a citizen of the run (issue 26): the launcher starts it
//! (`--node ROLE=COMMAND`, `[nodes.ROLE]`) with the run's environment and its output in
//! `nodes/ROLE.log`, supervises it like its own nodes (no survivor of a SIGKILLed
//! launcher, a clean end on Ctrl-C, "exited" not "hung"), refuses one that cannot start
//! before anything runs, names one that crashes with its last lines, runs it in sweeps
//! (the same CSV bytes on any number of jobs or shards), and merges what it records.

use std::os::unix::process::CommandExt;
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use serde_json::Value;

use crate::harness::{
    Waiting, argv, assert_no_leftovers, assert_rrd_verifies, bikeloop_bin, bikeloop_in,
    read_summary, repo_root, run_id,
};

/// `--node controller=...` for `tests/python/own_node.py MODE` in the checkout's venv.
fn own_controller(mode: &str) -> String {
    let python = repo_root().join(".venv/bin/python");
    let script = repo_root().join("tests/python/own_node.py");
    format!(
        "controller={} {} {mode}",
        python.display(),
        script.display()
    )
}

/// `--node controller=...` for the pure-pursuit example.
fn example_controller() -> String {
    format!(
        "controller={} {}",
        repo_root().join(".venv/bin/python").display(),
        repo_root().join("examples/python/controller.py").display()
    )
}

fn node<'a>(summary: &'a Value, name: &str) -> &'a Value {
    summary["nodes"]
        .as_array()
        .and_then(|nodes| nodes.iter().find(|n| n["name"] == name))
        .unwrap_or_else(|| panic!("no node {name} in {summary}"))
}

#[test]
fn the_python_controller_started_by_the_launcher_closes_the_mission_with_one_hash_twice() {
    let dir = tempfile::tempdir().expect("tempdir");
    let flag = example_controller();
    let mut hashes = Vec::new();
    // The first run records (the README's command), the second does not: the same hash,
    // and no warning on either (regression: the example, which logs nothing, left no
    // recording part and the launcher warned about it).
    for (out, record) in [("one", true), ("two", false)] {
        let mut args = vec!["run", "--node", &flag, "--out", out, "--format", "json"];
        if !record {
            args.push("--no-record");
        }
        let run = bikeloop_in(dir.path(), &args);
        run.expect_code(0).expect_stderr_lacks("WARN");
        let s = run.json();
        assert_eq!(s["completed"], true, "{s}");
        assert_eq!(s["ended"]["how"], "finished");
        let controller = node(&s, "controller");
        assert!(
            controller["taken_by"]
                .as_str()
                .is_some_and(|t| t.contains("examples/python/controller.py")),
            "{controller}"
        );
        assert_eq!(
            controller["exit"],
            serde_json::json!({"kind": "code", "value": 0})
        );
        let log = std::fs::read_to_string(dir.path().join(out).join("nodes/controller.log"))
            .expect("the program's output is in nodes/controller.log");
        assert!(log.contains("joining run"), "{log}");
        hashes.push(s["trajectory_hash"].as_str().expect("hash").to_owned());
    }
    assert_eq!(
        hashes[0], hashes[1],
        "a run with your node is as deterministic as it"
    );
}

#[test]
fn a_program_that_cannot_start_is_refused_before_anything_starts() {
    let dir = tempfile::tempdir().expect("tempdir");
    std::fs::write(dir.path().join("plain.py"), "print('hi')\n").expect("write");
    let cases = [
        (
            "controller=no-such-program-xyz --gain 2",
            "is not an executable on PATH",
        ),
        ("controller=./plain.py", "is not executable"),
        ("controller=./missing.py", "does not exist"),
        ("sim=python3 s.py", "the sim cannot be replaced"),
    ];
    for (flag, needle) in cases {
        let started = Instant::now();
        let run = bikeloop_in(dir.path(), &["run", "--node", flag, "--out", "o"]);
        run.expect_code(2).expect_stderr(needle);
        // Named as the flag (regression: "the built-in seed scenario: nodes.controller").
        if flag.starts_with("controller") {
            run.expect_stderr("--node controller:")
                .expect_stderr_lacks("nodes.controller");
        }
        assert!(started.elapsed() < Duration::from_secs(5), "{flag}");
        assert!(
            !dir.path().join("o").exists(),
            "{flag}: nothing was created"
        );
    }
    // The same from a scenario file, naming its key.
    let scenario = dir.path().join("mine.toml");
    let seed = std::fs::read_to_string(repo_root().join("scenarios/seed.toml")).expect("seed");
    std::fs::write(
        &scenario,
        format!("{seed}\n[nodes.estimator]\ncommand = [\"./missing-estimator\"]\n"),
    )
    .expect("write");
    bikeloop_in(dir.path(), &["run", "mine.toml", "--out", "p"])
        .expect_code(2)
        .expect_stderr("nodes.estimator");
    bikeloop_in(dir.path(), &["run", "mine.toml", "--in-process"])
        .expect_code(2)
        .expect_stderr("drop --in-process");
}

#[test]
fn a_program_that_crashes_at_import_is_named_with_its_last_lines() {
    let dir = tempfile::tempdir().expect("tempdir");
    std::fs::write(
        dir.path().join("broken.py"),
        "import bikeloop\nimport no_such_module_for_bikeloop\n",
    )
    .expect("write");
    let flag = format!(
        "controller={} broken.py",
        repo_root().join(".venv/bin/python").display()
    );
    let started = Instant::now();
    let run = bikeloop_in(
        dir.path(),
        &["run", "--node", &flag, "--out", "o", "--no-record"],
    );
    run.expect_code(3)
        .expect_stderr("node controller (")
        .expect_stderr("exited (exit code 1) during startup")
        .expect_stderr("ModuleNotFoundError")
        .expect_stderr_lacks("node sim")
        .expect_stderr_lacks("stopped answering");
    assert!(started.elapsed() < Duration::from_secs(15));
    let s = read_summary(&dir.path().join("o"));
    assert_eq!(s["ended"]["how"], "startup_failed", "{s}");
    assert_eq!(s["completed"], false);
}

#[test]
fn a_program_that_exits_0_early_is_reported_as_exited_not_as_hung() {
    let dir = tempfile::tempdir().expect("tempdir");
    let flag = own_controller("early-exit");
    let started = Instant::now();
    let run = bikeloop_in(
        dir.path(),
        &["run", "--node", &flag, "--out", "o", "--no-record"],
    );
    run.expect_code(3)
        .expect_stderr("node controller (")
        .expect_stderr_lacks("stopped answering");
    let stderr = run.stderr.clone();
    assert!(
        stderr.contains("ended on its own") || stderr.contains("exited (exit code 0)"),
        "{stderr}"
    );
    assert!(started.elapsed() < shell::protocol::HUNG_AFTER + Duration::from_secs(2));
    // One headline, STOPPED and why, then how far it got (it also said FAILED - 0 of 5).
    assert_eq!(
        run.stdout.matches("mission `seed`").count(),
        1,
        "{}",
        run.stdout
    );
    assert!(
        run.stdout.contains("STOPPED - node controller"),
        "{}",
        run.stdout
    );
    assert!(run.stdout.contains("up to the stop:"), "{}", run.stdout);
    let s = read_summary(&dir.path().join("o"));
    assert_eq!(s["ended"]["how"], "node_failed");
    assert!(s["sim_time_s"].as_f64().expect("figures") > 0.0, "{s}");
}

/// A real-time run with `flag` as its controller, the launcher in a process group of its
/// own (as a shell puts a command in the foreground); its run id and the child.
fn spawn_realtime_with(dir: &Path, flag: &str, tag: &str) -> (String, Waiting, u32) {
    let id = run_id(tag);
    let child = Command::new(bikeloop_bin())
        .args(argv(&format!(
            "run --run-id {id} --out o --realtime --speed 2 --no-record"
        )))
        .args(["--node", flag])
        .current_dir(dir)
        .env_remove("RUST_LOG")
        .process_group(0)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn bikeloop run");
    let pid = child.id();
    (id, Waiting::start(child), pid)
}

/// Waits until the run's controller has answered for a while (its report of the run is
/// then worth checking).
fn wait_for_ticks(dir: &Path) {
    let log = dir.join("o/nodes/controller.log");
    let deadline = Instant::now() + Duration::from_secs(20);
    while !std::fs::read_to_string(&log).is_ok_and(|l| l.contains("joining run")) {
        assert!(Instant::now() < deadline, "the controller never started");
        std::thread::sleep(Duration::from_millis(20));
    }
    std::thread::sleep(Duration::from_millis(1500));
}

#[test]
fn ctrl_c_to_the_launcher_lets_the_python_node_write_its_report_without_a_traceback() {
    let dir = tempfile::tempdir().expect("tempdir");
    let (id, run, launcher) = spawn_realtime_with(dir.path(), &example_controller(), "ctrl-c");
    wait_for_ticks(dir.path());
    // What a terminal's Ctrl-C does: SIGINT to the foreground process group. The nodes
    // are in groups of their own: the launcher stops them in order.
    unsafe { libc::kill(-(launcher as i32), libc::SIGINT) };
    let output = run.finish(Duration::from_secs(20));
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert_eq!(output.status.code(), Some(130), "{stderr}");
    let out = dir.path().join("o");
    let report = std::fs::read_to_string(out.join("node-controller.json")).expect("report");
    assert!(report.contains("command (out)"), "{report}");
    let log = std::fs::read_to_string(out.join("nodes/controller.log")).expect("log");
    assert!(!log.contains("Traceback"), "{log}");
    assert!(log.contains("stopped (interrupted)"), "{log}");
    let s = read_summary(&out);
    assert_eq!(s["ended"]["how"], "interrupted", "{s}");
    assert!(s["sim_time_s"].as_f64().expect("figures") > 0.5, "{s}");
    assert_no_leftovers(&id);
}

#[test]
fn sigint_or_sigterm_to_the_python_node_ends_it_cleanly_and_the_launcher_says_how() {
    for (signal, code, name) in [
        (libc::SIGINT, 130, "SIGINT"),
        (libc::SIGTERM, 143, "SIGTERM"),
    ] {
        let dir = tempfile::tempdir().expect("tempdir");
        let (id, run, launcher) =
            spawn_realtime_with(dir.path(), &example_controller(), &format!("sig{code}"));
        wait_for_ticks(dir.path());
        let controller = children_of(launcher)
            .into_iter()
            .find(|pid| cmdline(*pid).contains("controller.py"))
            .expect("the controller's process");
        unsafe { libc::kill(controller as i32, signal) };
        let output = run.finish(Duration::from_secs(20));
        let stderr = String::from_utf8_lossy(&output.stderr);
        assert_eq!(output.status.code(), Some(3), "{name}: {stderr}");
        assert!(
            stderr.contains(&format!("interrupted: {name}"))
                || stderr.contains(&format!("terminated: {name}"))
                || stderr.contains(&format!("exit code {code}")),
            "{name}: {stderr}"
        );
        let out = dir.path().join("o");
        let log = std::fs::read_to_string(out.join("nodes/controller.log")).expect("log");
        assert!(!log.contains("Traceback"), "{name}: {log}");
        assert!(
            out.join("node-controller.json").exists(),
            "{name}: the report"
        );
        let s = read_summary(&out);
        assert_eq!(
            node(&s, "controller")["exit"],
            serde_json::json!({"kind": "code", "value": code}),
            "{name}: {s}"
        );
        assert_no_leftovers(&id);
    }
}

#[test]
fn sigkill_to_the_launcher_leaves_no_node_process() {
    let dir = tempfile::tempdir().expect("tempdir");
    let (id, run, launcher) = spawn_realtime_with(dir.path(), &example_controller(), "kill9");
    wait_for_ticks(dir.path());
    let nodes = children_of(launcher);
    assert_eq!(nodes.len(), 4, "four node processes: {nodes:?}");
    unsafe { libc::kill(launcher as i32, libc::SIGKILL) };
    let _ = run.finish(Duration::from_secs(10));
    let deadline = Instant::now() + Duration::from_secs(5);
    while nodes.iter().any(|pid| alive(*pid)) && Instant::now() < deadline {
        std::thread::sleep(Duration::from_millis(20));
    }
    let survivors: Vec<(u32, String)> = nodes
        .iter()
        .filter(|pid| alive(**pid))
        .map(|pid| (*pid, cmdline(*pid)))
        .collect();
    assert!(survivors.is_empty(), "survived the launcher: {survivors:?}");
    // What the dead run left is removed by the next run or `bikeloop clean`. Once in CI (a
    // loaded machine, 1 in 8 runs here under load, not reproduced since) the first clean
    // removed nothing: a second one, a moment later, is allowed, and what the first one said
    // is printed for the record.
    let deadline = Instant::now() + Duration::from_secs(5);
    loop {
        let clean = bikeloop_in(dir.path(), &["clean"]);
        clean.expect_code(0);
        if bus::leftover_files(&id).is_empty() || Instant::now() > deadline {
            break;
        }
        eprintln!(
            "clean left files of {id}; it said:\n{}alive nodes: {:?}",
            clean.stdout,
            bus::alive_nodes(&id)
        );
        std::thread::sleep(Duration::from_millis(200));
    }
    assert_no_leftovers(&id);
}

#[test]
fn a_sweep_of_the_python_controller_gives_the_same_csv_on_any_jobs_and_shards() {
    let dir = tempfile::tempdir().expect("tempdir");
    let flag = example_controller();
    let sweep = |out: &str, extra: &[&str]| {
        let mut args = vec!["sweep", "--seeds", "0..20", "--node", &flag, "--out", out];
        args.extend(extra);
        bikeloop_in(dir.path(), &args)
    };
    let two = sweep("two", &["--jobs", "2", "--format", "json"]);
    two.expect_code(0);
    let document = two.json();
    let aggregate = &document["aggregates"][0];
    assert_eq!(aggregate["runs"], 20, "{aggregate}");
    assert_eq!(aggregate["completion_rate"], 1.0, "20 of 20: {aggregate}");
    for test in ["nees_test", "nis_test"] {
        assert!(
            aggregate[test]["verdict"].is_string(),
            "{test} has a verdict: {aggregate}"
        );
    }
    assert_eq!(document["mode"], "multi-process");
    sweep("one", &["--jobs", "1"]).expect_code(0);
    for k in 0..3 {
        sweep("sharded", &["--jobs", "2", "--shard", &format!("{k}/3")]).expect_code(0);
    }
    let shards: Vec<String> = (0..3).map(|k| format!("sharded/shard-{k}-of-3")).collect();
    let mut merge = vec!["sweep", "merge"];
    merge.extend(shards.iter().map(String::as_str));
    merge.extend(["--out", "sharded"]);
    bikeloop_in(dir.path(), &merge).expect_code(0);
    let csv = |out: &str| std::fs::read(dir.path().join(out).join("sweep.csv")).expect("csv");
    assert_eq!(csv("two"), csv("one"), "--jobs 2 and --jobs 1");
    assert_eq!(csv("two"), csv("sharded"), "one sweep and 3 shards merged");
}

#[test]
fn a_grid_axis_compares_the_built_in_controller_with_yours() {
    let dir = tempfile::tempdir().expect("tempdir");
    let flag = example_controller();
    let run = bikeloop_in(
        dir.path(),
        &[
            "sweep",
            "--seeds",
            "0..2",
            "--node",
            "controller=builtin",
            "--node",
            &flag,
            "--out",
            "cmp",
        ],
    );
    run.expect_code(0).expect_stdout("nodes.controller=builtin");
    let csv = std::fs::read_to_string(dir.path().join("cmp/sweep.csv")).expect("csv");
    let mut lines = csv.lines();
    assert!(
        lines
            .next()
            .is_some_and(|h| h.starts_with("nodes.controller,seed,")),
        "{csv}"
    );
    let rows: Vec<&str> = lines.collect();
    assert_eq!(rows.len(), 4, "{csv}");
    assert!(rows[0].starts_with("builtin,0,true"), "{csv}");
    assert!(rows[2].contains("examples/python/controller.py"), "{csv}");
    assert!(rows.iter().all(|r| r.contains(",true,completed,")), "{csv}");
}

#[test]
fn a_bad_stamp_from_a_node_is_rejected_and_counted_and_changes_nothing() {
    let dir = tempfile::tempdir().expect("tempdir");
    let run = |mode: &str, out: &str| {
        let run = bikeloop_in(
            dir.path(),
            &[
                "run",
                "--node",
                &own_controller(mode),
                "--no-record",
                "--out",
                out,
                "--format",
                "json",
            ],
        );
        run.expect_code(0);
        run.json()
    };
    let honest = run("pursue", "honest");
    let forging = run("stamps", "forging");
    assert_eq!(forging["trajectory_hash"], honest["trajectory_hash"]);
    let command_in = &node(&forging, "sim")["topics"]["command (in)"];
    let answered = command_in["received"].as_u64().expect("received");
    assert!(answered > 3000, "{command_in}");
    assert_eq!(
        command_in["rejected"].as_u64(),
        Some(answered),
        "{command_in}"
    );
    assert_eq!(
        node(&honest, "sim")["topics"]["command (in)"]["rejected"],
        0
    );
}

/// The child processes of `pid` (from /proc).
fn children_of(pid: u32) -> Vec<u32> {
    let mut children = Vec::new();
    for entry in std::fs::read_dir("/proc").expect("/proc").flatten() {
        let Some(child) = entry
            .file_name()
            .to_str()
            .and_then(|s| s.parse::<u32>().ok())
        else {
            continue;
        };
        let Ok(stat) = std::fs::read_to_string(entry.path().join("stat")) else {
            continue;
        };
        // pid (comm) state ppid ...: the comm may hold spaces, the rest does not.
        let after = stat.rsplit_once(')').map_or("", |(_, rest)| rest);
        let parent = after
            .split_whitespace()
            .nth(1)
            .and_then(|p| p.parse::<u32>().ok());
        if parent == Some(pid) {
            children.push(child);
        }
    }
    children
}

/// Whether `pid` is a live process (not gone, not a zombie).
fn alive(pid: u32) -> bool {
    std::fs::read_to_string(format!("/proc/{pid}/stat")).is_ok_and(|stat| {
        let state = stat.rsplit_once(')').map(|(_, rest)| rest.trim_start());
        !state.is_some_and(|s| s.starts_with('Z'))
    })
}

fn cmdline(pid: u32) -> String {
    std::fs::read(format!("/proc/{pid}/cmdline"))
        .map(|b| String::from_utf8_lossy(&b).replace('\0', " "))
        .unwrap_or_default()
}

#[test]
fn regression_a_scenario_names_its_program_relative_to_its_own_folder() {
    // `[nodes.controller]` in `sub/mine.toml` starts `ctl.py` from `sub/`, whether the file
    // is named as `sub/mine.toml` or, from inside `sub/`, as `mine.toml` (whose folder is
    // the empty path: it was refused as "the folder  does not exist"). Regression too: the
    // run's paths in its environment were relative to the launcher's folder, so a program
    // started in `sub/` could not write its report (exit 1 at the end, and the run said
    // nothing) nor its recording part.
    let dir = tempfile::tempdir().expect("tempdir");
    let sub = dir.path().join("sub");
    std::fs::create_dir(&sub).expect("mkdir");
    std::fs::copy(
        repo_root().join("examples/python/controller.py"),
        sub.join("ctl.py"),
    )
    .expect("copy the example");
    let seed = std::fs::read_to_string(repo_root().join("scenarios/seed.toml")).expect("seed");
    std::fs::write(
        sub.join("mine.toml"),
        format!(
            "{seed}\n[nodes.controller]\ncommand = [\"{}\", \"ctl.py\"]\n",
            repo_root().join(".venv/bin/python").display()
        ),
    )
    .expect("write");
    for (cwd, file, out) in [
        (dir.path().to_path_buf(), "sub/mine.toml", "a"),
        (sub.clone(), "mine.toml", "b"),
    ] {
        let run = bikeloop_in(&cwd, &["run", file, "--out", out, "--format", "json"]);
        run.expect_code(0);
        let s = run.json();
        assert_eq!(s["completed"], true, "{file}: {s}");
        assert_eq!(
            node(&s, "controller")["exit"],
            serde_json::json!({"kind": "code", "value": 0}),
            "{file}: {s}"
        );
        assert!(
            cwd.join(out).join("node-controller.json").is_file(),
            "{file}: no report"
        );
        let taken_by = node(&s, "controller")["taken_by"]
            .as_str()
            .unwrap_or_default()
            .to_owned();
        assert!(taken_by.contains("ctl.py"), "{file}: {taken_by}");
    }
}

#[test]
fn what_a_python_node_logs_is_in_the_merged_recording_on_the_sim_timelines() {
    let dir = tempfile::tempdir().expect("tempdir");
    let run = bikeloop_in(
        dir.path(),
        &[
            "run",
            "--node",
            &own_controller("pursue"),
            "--out",
            "o",
            "--format",
            "json",
        ],
    );
    // A part of the sim's timelines only merges without a remark.
    run.expect_code(0).expect_stderr_lacks("the recording part");
    let recording = dir.path().join("o/recording.rrd");
    // A scalar a tick (3,605 ticks), and a line per waypoint passage the controller saw
    // (the fifth ends the run at the tick it is judged: no tick after it).
    let check = Command::new(repo_root().join(".venv/bin/python"))
        .arg(repo_root().join("tests/python/check_node_part.py"))
        .arg(&recording)
        .args([
            "/nodes/controller/heading_error",
            "3600",
            "/nodes/controller/log",
            "4",
        ])
        .output()
        .expect("run check_node_part.py");
    assert!(
        check.status.success(),
        "{}{}",
        String::from_utf8_lossy(&check.stdout),
        String::from_utf8_lossy(&check.stderr)
    );
    assert_rrd_verifies(&recording);
}

/// Issue 26: an outside controller that writes its recording part with `sim_time` as a
/// timestamp (the run's is a duration) used to make a completed mission exit 2 at the merge,
/// with no `summary.json`. Now its part is left out with one warning naming it and why, and
/// the run keeps its exit, its summary and a recording that verifies.
#[test]
fn a_part_with_the_wrong_timeline_type_is_left_out_and_the_run_keeps_its_results() {
    let dir = tempfile::tempdir().expect("tempdir");
    let run = bikeloop_in(
        dir.path(),
        &["run", "--node", &own_controller("timestamp"), "--out", "o"],
    );
    run.expect_code(0)
        .expect_stdout("5 of 5 waypoints")
        .expect_stderr("is left out")
        .expect_stderr("`sim_time` is a timestamp, the run's is a duration");
    let s = read_summary(&dir.path().join("o"));
    assert_eq!(s["completed"], true, "{s}");
    assert!(
        dir.path().join("o/parts/controller.rrd").is_file(),
        "the part left out stays for its author to look at"
    );
    let recording = dir.path().join("o/recording.rrd");
    assert_rrd_verifies(&recording);
}

/// Regression: the launcher merged the parts in start order (planner, controller, estimator,
/// sim) and the merge keeps the first layout it meets, so a node of your own that sent a
/// layout replaced the run's. The sim's part goes first: its layout is the run's, and the
/// other one is left out with a remark naming its part.
#[test]
fn the_runs_layout_is_the_sims_even_when_a_node_of_yours_sends_one() {
    let dir = tempfile::tempdir().expect("tempdir");
    let run = bikeloop_in(
        dir.path(),
        &["run", "--node", &own_controller("layout"), "--out", "o"],
    );
    run.expect_code(0)
        .expect_stderr("controller.rrd: its own layout is left out")
        .expect_stderr_lacks("sim.rrd: its own layout is left out");
    assert_rrd_verifies(&dir.path().join("o/recording.rrd"));
}

/// Regression: a program of yours that exited 1 after the run's end (it could not write its
/// report) left a completed run at exit 0 with no word. The run's figures stand (exit 0),
/// and the launcher names the node, how it ended and the last lines of its log.
#[test]
fn a_node_that_fails_after_the_runs_end_is_named_with_its_last_lines() {
    let dir = tempfile::tempdir().expect("tempdir");
    let run = bikeloop_in(
        dir.path(),
        &[
            "run",
            "--node",
            &own_controller("fail-at-end"),
            "--no-record",
            "--out",
            "o",
        ],
    );
    run.expect_code(0)
        .expect_stdout("5 of 5 waypoints")
        .expect_stderr("exited with code 1 after the run's end")
        .expect_stderr("something went wrong at the end");
}

#[test]
fn a_node_started_for_a_run_that_is_not_there_says_so_within_seconds() {
    let id = run_id("nobody");
    let python = Command::new(repo_root().join(".venv/bin/python"))
        .arg(repo_root().join("examples/python/controller.py"))
        .args(["--run-id", &id])
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start the Python controller");
    let scenario = repo_root().join("scenarios/seed.toml");
    let rust = Command::new(bikeloop_bin())
        .args(["node", "controller", "--run-id", &id, "--scenario"])
        .arg(&scenario)
        .env_remove("RUST_LOG")
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start bikeloop node");
    std::thread::sleep(Duration::from_millis(3500));
    for child in [&python, &rust] {
        unsafe { libc::kill(child.id() as i32, libc::SIGKILL) };
    }
    for (what, child) in [("python", python), ("rust", rust)] {
        let output = child.wait_with_output().expect("output");
        let stderr = String::from_utf8_lossy(&output.stderr);
        assert!(
            stderr.contains("no bikeloop run with id") && stderr.contains(&id),
            "{what}: {stderr}"
        );
        assert!(stderr.contains("live runs:"), "{what}: {stderr}");
    }
}
