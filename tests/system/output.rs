//! Output that cannot be written is an error with exit code 4, never a panic (exit 101).

use std::process::{Command, Stdio};

use crate::harness::bikeloop_bin;

#[test]
fn regression_plan_to_a_full_device_exits_4_without_panicking() {
    let full = std::fs::OpenOptions::new()
        .write(true)
        .open("/dev/full")
        .expect("/dev/full exists on Linux");
    let output = Command::new(bikeloop_bin())
        .args(["plan", "--format", "json"])
        .stdout(Stdio::from(full))
        .output()
        .expect("run bikeloop");
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert_eq!(output.status.code(), Some(4), "{stderr}");
    assert!(stderr.contains("stdout"), "{stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
}

#[test]
fn regression_plan_into_a_closed_pipe_is_not_an_error() {
    let mut child = Command::new(bikeloop_bin())
        .args(["plan"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn");
    // Close the read end at once, like `bikeloop plan | true`.
    drop(child.stdout.take());
    let output = child.wait_with_output().expect("wait");
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert_eq!(output.status.code(), Some(0), "{stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
}
