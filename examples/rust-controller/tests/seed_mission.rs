//! The example closes the seed mission: `bikeloop run --external controller` with this
//! crate's binary in the controller's place completes all five waypoints.

use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

#[test]
fn pure_pursuit_completes_the_seed_mission() {
    let example = std::path::PathBuf::from(env!("CARGO_BIN_EXE_pure-pursuit"));
    // `cargo test --workspace` builds the bikeloop binary into the same directory.
    let bikeloop = example.with_file_name("bikeloop");
    assert!(
        bikeloop.exists(),
        "run the tests with --workspace: {} is missing",
        bikeloop.display()
    );
    let dir = tempfile::tempdir().expect("tempdir");
    let id = format!("t{}-purepursuit", std::process::id());
    let mut run = Command::new(&bikeloop)
        .args([
            "run",
            "--external",
            "controller",
            "--run-id",
            &id,
            "--no-record",
            "--out",
            "o",
            "--format",
            "json",
        ])
        .current_dir(dir.path())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn bikeloop run");
    let report = dir.path().join("o/node-controller.json");
    let controller = Command::new(&example)
        .args(["--run-id", &id, "--report"])
        .arg(&report)
        .output()
        .expect("run the example");
    assert!(
        controller.status.success(),
        "{}",
        String::from_utf8_lossy(&controller.stderr)
    );
    let deadline = Instant::now() + Duration::from_secs(60);
    while run.try_wait().expect("wait").is_none() {
        assert!(Instant::now() < deadline, "bikeloop run did not end");
        std::thread::sleep(Duration::from_millis(20));
    }
    let output = run.wait_with_output().expect("output");
    let stdout = String::from_utf8_lossy(&output.stdout);
    assert_eq!(
        output.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    assert!(stdout.contains("\"waypoints_reached\": 5"), "{stdout}");
    assert!(
        stdout.contains("\"command (out)\""),
        "its report reached the summary: {stdout}"
    );
}
