//! The Rerun recordings of `bikeloop run`, in-process and multi-process, checked from Python
//! (PyPI `rerun-sdk==0.36.3`) against each run's `summary.json`. The script
//! `tests/python/test_recording.sh` runs four missions (both modes, a stale-estimate fault,
//! a killed estimator) and `tests/python/check_recording.py` on their files;
//! `scripts/install.sh` sets up its virtual environment. This module does not look inside
//! the recordings itself.

use std::process::Command;

#[test]
fn recordings_of_both_modes_pass_the_python_checks() {
    let root = &crate::harness::repo_root();
    let output = Command::new("bash")
        .arg(root.join("tests/python/test_recording.sh"))
        .env("BIKELOOP_BIN", env!("CARGO_BIN_EXE_bikeloop"))
        .env_remove("RUST_LOG")
        .current_dir(root)
        .output()
        .expect("run tests/python/test_recording.sh");
    let stdout = String::from_utf8_lossy(&output.stdout);
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(
        output.status.success(),
        "the recording checks failed\n--- stdout\n{stdout}\n--- stderr\n{stderr}"
    );
    for run in ["in-process", "multi-process", "stale-estimate", "killed"] {
        assert!(
            stdout.contains(&format!("test_recording: {run}: ")),
            "the script reports no {run} run:\n{stdout}\n{stderr}"
        );
    }
    assert!(
        stdout.contains("ok (recording checks: 4 runs)"),
        "the script reports all four runs checked:\n{stdout}\n{stderr}"
    );
}
