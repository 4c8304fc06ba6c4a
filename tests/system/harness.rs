//! A small harness: run `bikeloop` with arguments in a temp dir and capture its output.
//! Every run has a deadline; a hung binary is killed and the test fails, rather than
//! hanging CI.

use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

/// How long one invocation may take before it counts as hung.
const DEADLINE: Duration = Duration::from_secs(120);

/// The binary under test, built by cargo for this test run.
pub fn bikeloop_bin() -> PathBuf {
    PathBuf::from(env!("CARGO_BIN_EXE_bikeloop"))
}

/// Every scheduler variable `sweep --shard auto` reads. Tests remove them, so that neither a
/// CI job that itself runs under Slurm nor any case depends on them.
pub const SCHEDULER_VARIABLES: [&str; 6] = [
    "SLURM_ARRAY_TASK_ID",
    "SLURM_ARRAY_TASK_COUNT",
    "SLURM_ARRAY_TASK_MIN",
    "SLURM_ARRAY_TASK_MAX",
    "SLURM_ARRAY_TASK_STEP",
    "JOB_COMPLETION_INDEX",
];

/// The result of one invocation.
pub struct Run {
    pub code: Option<i32>,
    pub stdout: String,
    pub stderr: String,
}

impl Run {
    /// Panics with both streams when the exit code differs.
    pub fn expect_code(&self, code: i32) -> &Self {
        assert_eq!(
            self.code,
            Some(code),
            "unexpected exit code\n--- stdout\n{}\n--- stderr\n{}",
            self.stdout,
            self.stderr
        );
        self
    }

    /// Panics with stdout when it lacks `needle`.
    pub fn expect_stdout(&self, needle: &str) -> &Self {
        expect_in("stdout", &self.stdout, needle, true);
        self
    }

    /// Panics with stderr when it lacks `needle`.
    pub fn expect_stderr(&self, needle: &str) -> &Self {
        expect_in("stderr", &self.stderr, needle, true);
        self
    }

    /// Panics with stderr when it holds `needle`.
    pub fn expect_stderr_lacks(&self, needle: &str) -> &Self {
        expect_in("stderr", &self.stderr, needle, false);
        self
    }

    /// Parses stdout as JSON.
    pub fn json(&self) -> serde_json::Value {
        serde_json::from_str(&self.stdout)
            .unwrap_or_else(|e| panic!("stdout is not JSON ({e}):\n{}", self.stdout))
    }
}

/// Panics, showing `text` (the stream `stream`), unless it holds `needle` exactly when
/// `wanted`.
fn expect_in(stream: &str, text: &str, needle: &str, wanted: bool) {
    let verb = if wanted { "lacks" } else { "holds" };
    assert!(
        text.contains(needle) == wanted,
        "{stream} {verb} {needle:?}:\n{text}"
    );
}

/// The seed scenario as `bikeloop scenario print` writes it, with each `(find, replace)` made
/// once; panics when the seed lacks a `find` (the printed scenario changed: update the test).
pub fn edited_seed(dir: &Path, edits: &[(&str, &str)]) -> String {
    let mut text = bikeloop_in(dir, &["scenario", "print"]).stdout;
    for (find, replace) in edits {
        assert!(text.contains(find), "the seed scenario lacks {find:?}");
        text = text.replacen(find, replace, 1);
    }
    text
}

/// [`edited_seed`] written to `dir/file`.
pub fn write_edited_seed(dir: &Path, file: &str, edits: &[(&str, &str)]) {
    std::fs::write(dir.join(file), edited_seed(dir, edits)).expect("write the edited seed");
}

/// The words of a command line, as the arguments of one invocation (`argv("run --in-process")`);
/// no argument may contain white space.
pub fn argv(line: &str) -> Vec<&str> {
    line.split_whitespace().collect()
}

/// Runs `bash SCRIPT ARGS...` (a path from the repository root) there, with `BIKELOOP_BIN`
/// the binary under test and `RUST_LOG` unset; panics with `failure` (what it means) and both
/// streams unless the script succeeds.
pub fn script(script: &str, args: &[&str], failure: &str) -> Run {
    let root = repo_root();
    let output = Command::new("bash")
        .arg(root.join(script))
        .args(args)
        .env("BIKELOOP_BIN", bikeloop_bin())
        .env_remove("RUST_LOG")
        .current_dir(&root)
        .output()
        .unwrap_or_else(|e| panic!("run {script}: {e}"));
    let run = Run {
        code: output.status.code(),
        stdout: String::from_utf8_lossy(&output.stdout).into_owned(),
        stderr: String::from_utf8_lossy(&output.stderr).into_owned(),
    };
    assert!(
        output.status.success(),
        "{failure}\n--- stdout\n{}\n--- stderr\n{}",
        run.stdout,
        run.stderr
    );
    run
}

/// Runs `bikeloop args...` with `dir` as the working directory, killing it after [`DEADLINE`].
pub fn bikeloop_in(dir: &Path, args: &[&str]) -> Run {
    bikeloop_logging(dir, args, None)
}

/// [`bikeloop_in`] with `RUST_LOG` set to `filter` (`None`: unset, the default warnings).
pub fn bikeloop_logging(dir: &Path, args: &[&str], filter: Option<&str>) -> Run {
    bikeloop_env(dir, args, &[("RUST_LOG", filter)])
}

/// [`bikeloop_in`] with environment variables set (`Some`) or removed (`None`).
pub fn bikeloop_env(dir: &Path, args: &[&str], env: &[(&str, Option<&str>)]) -> Run {
    let mut child = spawn_env(dir, args, env);
    // Drain both pipes on threads so a chatty child cannot block on a full pipe.
    let mut stdout_pipe = child.stdout.take().expect("stdout pipe");
    let mut stderr_pipe = child.stderr.take().expect("stderr pipe");
    let stdout_reader = std::thread::spawn(move || {
        let mut text = String::new();
        let _ = stdout_pipe.read_to_string(&mut text);
        text
    });
    let stderr_reader = std::thread::spawn(move || {
        let mut text = String::new();
        let _ = stderr_pipe.read_to_string(&mut text);
        text
    });
    let started = Instant::now();
    let status = loop {
        if let Some(status) = child.try_wait().expect("wait for bikeloop") {
            break status;
        }
        if started.elapsed() > DEADLINE {
            let _ = child.kill();
            let _ = child.wait();
            panic!("bikeloop {args:?} did not finish within {DEADLINE:?}; killed");
        }
        std::thread::sleep(Duration::from_millis(5));
    };
    Run {
        code: status.code(),
        stdout: stdout_reader.join().expect("stdout reader"),
        stderr: stderr_reader.join().expect("stderr reader"),
    }
}

/// Runs `bikeloop args...` in a fresh temp dir.
pub fn bikeloop(args: &[&str]) -> Run {
    let dir = tempfile::tempdir().expect("tempdir");
    bikeloop_in(dir.path(), args)
}

/// The checkout under test, as `cargo test` says when it runs the tests. Not the compile-time
/// `env!`: clones that share one target dir (CI's and a developer's) reuse each other's test
/// binaries when their sources have not changed, and a baked-in path would point the tests
/// at the other checkout's files.
pub fn repo_root() -> PathBuf {
    std::env::var_os("CARGO_MANIFEST_DIR")
        .map_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")), PathBuf::from)
}

/// The repository's `../shared/data` folder (beside the clone, in CI too).
pub fn shared_data(file: &str) -> PathBuf {
    repo_root().join("../shared/data").join(file)
}

// Multi-process runs: run ids, processes, deadlines, leftovers.

/// A run id unique to this test process and `tag`.
pub fn run_id(tag: &str) -> String {
    format!("t{}-{tag}", std::process::id())
}

/// Pids of the processes whose command line contains `needle` (as one argument).
pub fn processes_with(needle: &str) -> Vec<u32> {
    let mut pids = Vec::new();
    let Ok(entries) = std::fs::read_dir("/proc") else {
        return pids;
    };
    for entry in entries.flatten() {
        let Some(pid) = entry
            .file_name()
            .to_str()
            .and_then(|s| s.parse::<u32>().ok())
        else {
            continue;
        };
        let Ok(cmdline) = std::fs::read(entry.path().join("cmdline")) else {
            continue;
        };
        if cmdline
            .split(|b| *b == 0)
            .any(|arg| arg == needle.as_bytes())
        {
            pids.push(pid);
        }
    }
    pids
}

/// Pid of the node `kind` of run `id`, waiting for it to appear.
pub fn node_pid(id: &str, kind: &str) -> u32 {
    let deadline = Instant::now() + Duration::from_secs(20);
    loop {
        // `bikeloop node KIND ...` of this run: KIND must be the argument after `node`,
        // not any argument (a run's `--out planner` made every node match "planner").
        let runs = processes_with(id);
        if let Some(pid) = runs.iter().find(|pid| is_node_of_kind(**pid, kind)) {
            return *pid;
        }
        assert!(
            Instant::now() < deadline,
            "node {kind} of run {id} never appeared"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// Whether process `pid` runs `... node KIND ...`.
fn is_node_of_kind(pid: u32, kind: &str) -> bool {
    let Ok(cmdline) = std::fs::read(format!("/proc/{pid}/cmdline")) else {
        return false;
    };
    let args: Vec<&[u8]> = cmdline.split(|b| *b == 0).collect();
    args.windows(2)
        .any(|pair| pair[0] == b"node" && pair[1] == kind.as_bytes())
}

pub fn spawn_run(dir: &std::path::Path, args: &[&str]) -> Child {
    spawn_env(dir, args, &[])
}

/// `bikeloop args...` started in `dir` with its output piped, `RUST_LOG` unset and `env` set
/// (`Some`) or removed (`None`).
fn spawn_env(dir: &Path, args: &[&str], env: &[(&str, Option<&str>)]) -> Child {
    let mut command = Command::new(bikeloop_bin());
    command.env_remove("RUST_LOG");
    for (name, value) in env {
        match value {
            Some(value) => command.env(name, value),
            None => command.env_remove(name),
        };
    }
    command
        .args(args)
        .current_dir(dir)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn bikeloop")
}

/// A seed-mission run in `dir` with `role` external and its output in `dir/<tag>`, plus
/// `extra` arguments. Once the launcher has written the scenario, the node is started by
/// `start_node(run_id, scenario)`, as a user would start theirs. Both must exit 0 and leave
/// nothing behind; returns the launcher's output and the node's.
pub fn run_with_outside_node(
    dir: &Path,
    role: &str,
    tag: &str,
    extra: &[&str],
    start_node: impl FnOnce(&str, &Path) -> Child,
) -> (Output, Output) {
    let id = run_id(tag);
    let out = dir.join(tag);
    let mut args = vec!["run", "--external", role, "--run-id", &id, "--out"];
    let out_s = out.display().to_string();
    args.push(&out_s);
    args.extend(extra);
    // Its output is read from the start, and it is killed if anything below fails.
    let mut run = Waiting::start(spawn_run(dir, &args));
    let scenario = out.join("scenario.toml");
    let deadline = Instant::now() + Duration::from_secs(20);
    while !scenario.exists() {
        if let Some(output) = run.ended() {
            panic!(
                "the launcher ended ({}) before it wrote the scenario: {}",
                output.status,
                String::from_utf8_lossy(&output.stderr)
            );
        }
        assert!(
            Instant::now() < deadline,
            "{} never appeared",
            scenario.display()
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    let node = wait_with_deadline(start_node(&id, &scenario), DEADLINE);
    let run = run.finish(DEADLINE);
    let streams = |output: &Output| String::from_utf8_lossy(&output.stderr).into_owned();
    assert_eq!(
        run.status.code(),
        Some(0),
        "{}\n--- the {role} node\n{}",
        streams(&run),
        streams(&node)
    );
    assert!(node.status.success(), "{}", streams(&node));
    assert_no_leftovers(&id);
    (run, node)
}

/// `bikeloop node ROLE` for [`run_with_outside_node`], started in `dir`.
pub fn spawn_node(dir: &Path, role: &str, id: &str, scenario: &Path) -> Child {
    let scenario = scenario.to_str().expect("a UTF-8 temp path");
    spawn_run(dir, &["node", role, "--run-id", id, "--scenario", scenario])
}

/// `bikeloop run` in real time at 4x, so a 72 s mission lasts 18 s: long enough to
/// kill or signal something mid-run.
pub fn spawn_realtime_run(dir: &std::path::Path, id: &str, out: &str) -> Child {
    spawn_run(
        dir,
        &argv(&format!(
            "run --run-id {id} --out {out} --realtime --speed 4"
        )),
    )
}

/// Waits up to `limit` for `child` and returns its output; kills it and fails after that.
pub fn wait_with_deadline(child: Child, limit: Duration) -> Output {
    Waiting::start(child).finish(limit)
}

/// A child whose output a thread reads from the start, so that no pipe of it fills up while
/// the test waits for something else. Dropped before it ended (a failing test), it is killed.
pub struct Waiting {
    pid: u32,
    output: std::sync::mpsc::Receiver<std::io::Result<Output>>,
    ended: Option<Output>,
}

impl Waiting {
    /// Starts reading `child`'s output.
    pub fn start(child: Child) -> Waiting {
        let pid = child.id();
        let (sender, output) = std::sync::mpsc::channel();
        std::thread::spawn(move || {
            let _ = sender.send(child.wait_with_output());
        });
        Waiting {
            pid,
            output,
            ended: None,
        }
    }

    /// Its output, if it has ended.
    pub fn ended(&mut self) -> Option<&Output> {
        if self.ended.is_none()
            && let Ok(output) = self.output.try_recv()
        {
            self.ended = Some(output.expect("wait for the child"));
        }
        self.ended.as_ref()
    }

    /// Waits up to `limit` for it to end; kills it and fails after that.
    pub fn finish(mut self, limit: Duration) -> Output {
        if let Some(output) = self.ended.take() {
            return output;
        }
        match self.output.recv_timeout(limit) {
            Ok(output) => output.expect("wait for the child"),
            Err(_) => panic!("process {} did not finish within {limit:?}", self.pid),
        }
    }
}

impl Drop for Waiting {
    fn drop(&mut self) {
        // Still running: no output has come, and the reading thread still holds its sender
        // (once the output is taken, or the thread ended, this is no longer `Empty`).
        let running = matches!(
            self.output.try_recv(),
            Err(std::sync::mpsc::TryRecvError::Empty)
        );
        if running {
            unsafe { libc::kill(self.pid as i32, libc::SIGKILL) };
        }
    }
}

pub fn assert_no_leftovers(id: &str) {
    let deadline = Instant::now() + Duration::from_secs(3);
    while !processes_with(id).is_empty() && Instant::now() < deadline {
        std::thread::sleep(Duration::from_millis(20));
    }
    assert_eq!(
        processes_with(id),
        Vec::<u32>::new(),
        "processes of run {id} left behind"
    );
    assert_eq!(
        bus::leftover_files(id),
        Vec::<std::path::PathBuf>::new(),
        "shared memory of run {id} left behind"
    );
}

/// SIGKILL to a process group a test created (`process_group(0)`), whose leader is `group`.
pub fn kill_group(group: u32) {
    let group = i32::try_from(group).expect("pid fits i32");
    // SAFETY: kill(2) with a negative pid signals only that process group.
    unsafe {
        libc::kill(-group, libc::SIGKILL);
    }
}

/// Asserts that the real `rerun rrd verify` (the project's `.venv`) passes `recording`.
pub fn assert_rrd_verifies(recording: &Path) {
    let verify = Command::new(repo_root().join(".venv/bin/rerun"))
        .args(["rrd", "verify"])
        .arg(recording)
        .output()
        .expect("rerun rrd verify (scripts/install.sh makes .venv)");
    assert!(
        verify.status.success(),
        "rerun rrd verify {}: {}",
        recording.display(),
        String::from_utf8_lossy(&verify.stderr)
    );
}

/// The `summary.json` of run folder `dir`, parsed (a test fails if it is missing or not
/// whole JSON).
pub fn read_summary(dir: &Path) -> serde_json::Value {
    let text = std::fs::read_to_string(dir.join("summary.json")).expect("summary.json");
    serde_json::from_str(&text).expect("summary.json is whole JSON")
}
