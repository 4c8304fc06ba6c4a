//! A small harness: run `bikeloop` with arguments in a temp dir and capture its output.
//! Every run has a deadline; a hung binary is killed and the test fails, rather than
//! hanging CI.

use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// How long one invocation may take before it counts as hung.
const DEADLINE: Duration = Duration::from_secs(120);

/// The binary under test, built by cargo for this test run.
pub fn bikeloop_bin() -> PathBuf {
    PathBuf::from(env!("CARGO_BIN_EXE_bikeloop"))
}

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

    /// Parses stdout as JSON.
    pub fn json(&self) -> serde_json::Value {
        serde_json::from_str(&self.stdout)
            .unwrap_or_else(|e| panic!("stdout is not JSON ({e}):\n{}", self.stdout))
    }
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
    let mut command = Command::new(bikeloop_bin());
    command.env_remove("RUST_LOG");
    for (name, value) in env {
        match value {
            Some(value) => command.env(name, value),
            None => command.env_remove(name),
        };
    }
    let mut child = command
        .args(args)
        .current_dir(dir)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn bikeloop");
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
