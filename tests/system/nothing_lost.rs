//! Nothing lost, nobody in (issue 27): every end of a run writes its summary with the
//! figures up to then; a full disk is exit 4 with no file half-written under its name; no
//! other process can publish on a live run's bus; a run id in use is refused at once;
//! a killed sweep leaves nothing behind once it is resumed.

use std::os::unix::process::CommandExt;
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use serde_json::Value;

use crate::harness::{
    Waiting, argv, assert_no_leftovers, bikeloop_bin, bikeloop_in, node_pid, read_summary,
    repo_root, run_id, spawn_realtime_run, wait_with_deadline,
};

#[test]
fn a_run_whose_node_is_killed_leaves_a_summary_naming_it_with_the_figures() {
    let dir = tempfile::tempdir().expect("tempdir");
    let id = run_id("lost-estimator");
    let run = spawn_realtime_run(dir.path(), &id, "o");
    let pid = node_pid(&id, "estimator");
    std::thread::sleep(Duration::from_millis(1500));
    unsafe { libc::kill(pid as i32, libc::SIGKILL) };
    let output = wait_with_deadline(run, Duration::from_secs(30));
    assert_eq!(output.status.code(), Some(3));
    let out = dir.path().join("o");
    let s = read_summary(&out);
    assert_eq!(s["completed"], false);
    assert_eq!(s["ended"]["how"], "node_failed", "{s}");
    assert_eq!(s["ended"]["node"], "estimator");
    assert!(
        s["ended"]["what"]
            .as_str()
            .is_some_and(|w| w.contains("SIGKILL")),
        "{s}"
    );
    assert_eq!(s["end_reason"], "stopped");
    // The figures up to the last scored tick, and the sensor log of that stretch.
    assert!(s["sim_time_s"].as_f64().expect("sim time") > 1.0, "{s}");
    assert!(
        s["estimator"]["rmse_x_m"]
            .as_f64()
            .is_some_and(f64::is_finite),
        "{s}"
    );
    let estimator = s["nodes"]
        .as_array()
        .and_then(|n| n.iter().find(|n| n["name"] == "estimator"))
        .expect("the estimator's line");
    assert_eq!(
        estimator["exit"],
        serde_json::json!({"kind": "signal", "value": 9})
    );
    let replay = bikeloop_in(
        &out,
        &["replay", "log.mat", "--no-record", "--format", "json"],
    );
    replay.expect_code(0);
    assert_no_leftovers(&id);
}

/// A small tmpfs mounted on a temporary folder, unmounted when dropped.
struct SmallDisk {
    folder: tempfile::TempDir,
}

impl SmallDisk {
    fn new(size: &str) -> Self {
        let folder = tempfile::tempdir().expect("tempdir");
        let mounted = Command::new("mount")
            .args(["-t", "tmpfs", "-o", &format!("size={size}"), "tmpfs"])
            .arg(folder.path())
            .status()
            .expect("mount (the test needs root, as CI has)");
        assert!(mounted.success(), "mount a tmpfs (the test needs root)");
        SmallDisk { folder }
    }
}

impl Drop for SmallDisk {
    fn drop(&mut self) {
        let _ = Command::new("umount").arg(self.folder.path()).status();
    }
}

#[test]
fn a_full_disk_is_exit_4_and_leaves_no_file_half_written() {
    // A run folder on a tmpfs just too small for the run's logs: the sim cannot write
    // log.csv (log.mat and the report fit), and with less room not even log.mat.
    for (size, lost) in [("700k", "log.csv"), ("200k", "log.mat")] {
        let disk = SmallDisk::new(size);
        let run = bikeloop_in(
            disk.folder.path(),
            &["run", "--out", "o", "--no-record", "--format", "json"],
        );
        let out = disk.folder.path().join("o");
        let files: Vec<String> = std::fs::read_dir(&out)
            .expect("the run folder")
            .flatten()
            .map(|e| e.file_name().to_string_lossy().into_owned())
            .collect();
        {
            assert_eq!(run.code, Some(4), "{size}: {}", run.stderr);
            assert!(
                run.stderr.contains(lost) && run.stderr.contains("No space left"),
                "{size}: the message names the file: {}",
                run.stderr
            );
            assert!(
                !files.iter().any(|f| f.ends_with(".tmp")),
                "{size}: {files:?}"
            );
            assert!(!files.contains(&lost.to_owned()), "{size}: {files:?}");
            // Whatever is there is whole: JSON that parses, a log that replays.
            for json in files.iter().filter(|f| f.ends_with(".json")) {
                let text = std::fs::read_to_string(out.join(json)).expect("read");
                serde_json::from_str::<Value>(&text)
                    .unwrap_or_else(|e| panic!("{size}: {json} is cut short: {e}"));
            }
            if files.contains(&"log.mat".to_owned()) {
                let outside = tempfile::tempdir().expect("tempdir");
                std::fs::copy(out.join("log.mat"), outside.path().join("log.mat")).expect("copy");
                bikeloop_in(outside.path(), &["replay", "log.mat", "--no-record"]).expect_code(0);
            }
        }
    }
}

/// A disk with room for the run's parts and logs but not for the merged recording: exit 4
/// naming the recording (regression: a merge that could not be written was a warning and
/// exit 0), with `summary.json` whole and no recording file, whole or partial, left.
#[test]
fn a_disk_too_full_for_the_merged_recording_is_exit_4_naming_it() {
    let disk = SmallDisk::new("4500k");
    let run = bikeloop_in(
        disk.folder.path(),
        &["run", "--out", "o", "--format", "json"],
    );
    let out = disk.folder.path().join("o");
    assert_eq!(run.code, Some(4), "{}", run.stderr);
    assert!(
        run.stderr.contains("cannot write the recording") && run.stderr.contains("No space left"),
        "{}",
        run.stderr
    );
    let summary = read_summary(&out);
    assert_eq!(summary["completed"], true, "{summary}");
    assert!(summary["recording"].is_null(), "{summary}");
    for gone in ["recording.rrd", "recording.partial.rrd"] {
        assert!(!out.join(gone).exists(), "{gone} is left");
    }
}

/// The stray program of [`a_stray_process_cannot_publish_on_a_live_runs_bus`]: waits
/// until the run's controller and every run-control publisher are there, then tries to
/// add a publisher of its own to `command` and to `run_control`.
const STRAY: &str = r#"
import ctypes, os, sys, time
import iceoryx2 as iox2
import bikeloop
from bikeloop import messages as m, schema
iox2.set_log_level_from_env_or(iox2.LogLevel.Fatal)
run_id = sys.argv[1]
config = iox2.config.default()
config.global_cfg.prefix = iox2.FileName.new(f"bikeloop_{run_id}_")
config.global_cfg.root_path = iox2.Path.new(f"/dev/shm/bikeloop-{os.getuid()}/")
node = iox2.NodeBuilder.new().name(iox2.NodeName.new("stray")).config(config).create(iox2.ServiceType.Ipc)
def service(name, cls):
    deadline = time.monotonic() + 20
    while True:
        try:
            return node.service_builder(iox2.ServiceName.new(name)).publish_subscribe(cls).open()
        except Exception:
            if time.monotonic() > deadline:
                sys.exit(f"no service {name}")
            time.sleep(0.005)
for name, cls, full in [("command", m.Command, 1), ("run_control", m.RunControl, 5)]:
    s = service(name, cls)
    while s.dynamic_config.number_of_publishers < full:
        time.sleep(0.002)
    try:
        s.publisher_builder().create()
        print(f"{name}: PUBLISHED", flush=True)
    except Exception as e:
        print(f"{name}: refused {e!r}", flush=True)
"#;

#[test]
fn a_stray_process_cannot_publish_on_a_live_runs_bus() {
    let dir = tempfile::tempdir().expect("tempdir");
    let script = dir.path().join("stray.py");
    std::fs::write(&script, STRAY).expect("write");
    let controller = format!(
        "controller={} {} slow",
        repo_root().join(".venv/bin/python").display(),
        repo_root().join("tests/python/own_node.py").display()
    );
    let reference = bikeloop_in(
        dir.path(),
        &[
            "run",
            "--node",
            &controller,
            "--no-record",
            "--out",
            "alone",
            "--format",
            "json",
        ],
    );
    reference.expect_code(0);
    let id = run_id("stray");
    let run = Waiting::start(
        Command::new(bikeloop_bin())
            .args(argv(&format!(
                "run --run-id {id} --no-record --out probed --format json"
            )))
            .args(["--node", &controller])
            .current_dir(dir.path())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .expect("spawn the run"),
    );
    let stray = Command::new(repo_root().join(".venv/bin/python"))
        .arg(&script)
        .arg(&id)
        .current_dir(repo_root())
        .output()
        .expect("run the stray process");
    let said = String::from_utf8_lossy(&stray.stdout);
    assert!(
        said.contains("command: refused"),
        "{said}{}",
        String::from_utf8_lossy(&stray.stderr)
    );
    assert!(said.contains("run_control: refused"), "{said}");
    assert!(!said.contains("PUBLISHED"), "{said}");
    let output = run.finish(Duration::from_secs(120));
    assert_eq!(
        output.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    let probed: Value = serde_json::from_slice(&output.stdout).expect("json");
    assert_eq!(
        probed["trajectory_hash"],
        reference.json()["trajectory_hash"],
        "the run is untouched"
    );
    assert_no_leftovers(&id);
}

#[test]
fn a_second_run_with_a_run_id_in_use_is_refused_at_once_and_the_first_goes_on() {
    let dir = tempfile::tempdir().expect("tempdir");
    let id = run_id("twice");
    let first = spawn_realtime_run(dir.path(), &id, "first");
    node_pid(&id, "sim");
    let started = Instant::now();
    let second = bikeloop_in(
        dir.path(),
        &argv(&format!("run --run-id {id} --out second")),
    );
    assert!(
        started.elapsed() < Duration::from_secs(1),
        "refused within a second: {:?}",
        started.elapsed()
    );
    second.expect_code(2).expect_stderr(&format!(
        "run id \"{id}\" is in use by process {}",
        first.id()
    ));
    assert!(!dir.path().join("second/summary.json").exists());
    let first = wait_with_deadline(first, Duration::from_secs(60));
    assert_eq!(
        first.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&first.stderr)
    );
    let s = read_summary(&dir.path().join("first"));
    assert_eq!(s["completed"], true);
    for node in s["nodes"].as_array().expect("nodes") {
        for (port, counters) in node["topics"].as_object().expect("topics") {
            assert_eq!(counters["rejected"], 0, "{} {port}", node["name"]);
        }
    }
    assert_no_leftovers(&id);
}

#[test]
fn a_sigkilled_multi_process_sweep_leaves_nothing_once_it_is_resumed() {
    let dir = tempfile::tempdir().expect("tempdir");
    let sweep = |dir: &Path| {
        let mut command = Command::new(bikeloop_bin());
        command
            .args(argv("sweep --seeds 0..40 --jobs 2 --multi-process --out s"))
            .current_dir(dir)
            .process_group(0)
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped());
        command
    };
    let killed = sweep(dir.path()).spawn().expect("spawn the sweep");
    let pid = killed.id();
    let rows = dir.path().join("s/rows.jsonl");
    let deadline = Instant::now() + Duration::from_secs(60);
    while std::fs::read_to_string(&rows).map_or(0, |t| t.lines().count()) < 4 {
        assert!(Instant::now() < deadline, "the sweep made no progress");
        std::thread::sleep(Duration::from_millis(20));
    }
    // SIGKILL to the sweep alone (its nodes die with it: PDEATHSIG).
    unsafe { libc::kill(pid as i32, libc::SIGKILL) };
    let _ = wait_with_deadline(killed, Duration::from_secs(10));
    assert!(
        !ours(bus::run_ids_with_files(), pid).is_empty(),
        "the killed sweep left its runs' files (else this test shows nothing)"
    );
    let resume = sweep(dir.path()).spawn().expect("resume");
    let resumer = resume.id();
    let resumed = wait_with_deadline(resume, Duration::from_secs(120));
    assert_eq!(
        resumed.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&resumed.stderr)
    );
    let lines = std::fs::read_to_string(&rows)
        .expect("rows")
        .lines()
        .count();
    assert_eq!(lines, 40, "every run done once");
    assert_eq!(
        ours(bus::run_ids_with_files(), pid),
        Vec::<String>::new(),
        "the dead sweep's"
    );
    assert_eq!(
        ours(bus::run_ids_with_files(), resumer),
        Vec::<String>::new(),
        "the resume's"
    );
}

/// The run ids of sweep `pid` (`sw<pid>-<run>`) among `ids`.
fn ours(ids: Vec<String>, pid: u32) -> Vec<String> {
    ids.into_iter()
        .filter(|id| id.starts_with(&format!("sw{pid}-")))
        .collect()
}

#[test]
fn ctrl_c_in_process_ends_the_run_at_the_next_tick_with_its_summary() {
    // The long loop, slowed to 0.5 m/s with a time limit of a day of sim time, would
    // last minutes in process on any machine (at 4 m/s it lasts 0.6 s on a quiet one,
    // which CI once finished before the signal came).
    let dir = tempfile::tempdir().expect("tempdir");
    let long_loop = std::fs::read_to_string(repo_root().join("scenarios/long-loop.toml"))
        .expect("long-loop.toml");
    let slowed = long_loop
        .replace("\nspeed = 4.0", "\nspeed = 0.5")
        .replace("\ntime_limit_s = 900.0", "\ntime_limit_s = 86400.0");
    assert!(
        slowed.contains("\nspeed = 0.5") && slowed.contains("\ntime_limit_s = 86400.0"),
        "long-loop.toml no longer has the lines this test slows"
    );
    let scenario = dir.path().join("slow-loop.toml");
    std::fs::write(&scenario, slowed).expect("write scenario");
    let child = Command::new(bikeloop_bin())
        .arg("run")
        .arg(&scenario)
        .args(argv("--in-process --no-record --out o"))
        .current_dir(dir.path())
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn");
    let pid = child.id();
    std::thread::sleep(Duration::from_millis(700));
    unsafe { libc::kill(pid as i32, libc::SIGINT) };
    let output = wait_with_deadline(child, Duration::from_secs(30));
    assert_eq!(
        output.status.code(),
        Some(130),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    let s = read_summary(&dir.path().join("o"));
    assert_eq!(s["ended"]["how"], "interrupted", "{s}");
    assert_eq!(s["end_reason"], "stopped");
    let sim_time_s = s["sim_time_s"].as_f64().expect("figures");
    assert!(sim_time_s > 1.0 && sim_time_s < 86_000.0, "{sim_time_s}");
    assert!(dir.path().join("o/log.mat").exists());
}
