//! A small harness: run `bikeloop` with arguments in a temp dir and capture its output.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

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
    fn from_output(output: Output) -> Self {
        Self {
            code: output.status.code(),
            stdout: String::from_utf8_lossy(&output.stdout).into_owned(),
            stderr: String::from_utf8_lossy(&output.stderr).into_owned(),
        }
    }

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

/// Runs `bikeloop args...` with `dir` as the working directory.
pub fn bikeloop_in(dir: &Path, args: &[&str]) -> Run {
    let output = Command::new(bikeloop_bin())
        .args(args)
        .current_dir(dir)
        .env_remove("RUST_LOG")
        .output()
        .expect("spawn bikeloop");
    Run::from_output(output)
}

/// Runs `bikeloop args...` in a fresh temp dir.
pub fn bikeloop(args: &[&str]) -> Run {
    let dir = tempfile::tempdir().expect("tempdir");
    bikeloop_in(dir.path(), args)
}

/// The repository's `../shared/data` folder (beside the clone, in CI too).
pub fn shared_data(file: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../shared/data")
        .join(file)
}
