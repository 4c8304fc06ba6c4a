//! The Python example (`examples/python/pose_listener.py`, PyPI `iceoryx2==0.10.0`) receives
//! pose estimates from a live multi-process run. The script `tests/python/test_pose_listener.sh`
//! does the work; `scripts/install.sh` sets up its virtual environment.

use std::process::Command;

#[test]
fn python_client_receives_poses_from_a_live_run() {
    let root = &crate::harness::repo_root();
    let output = Command::new("bash")
        .arg(root.join("tests/python/test_pose_listener.sh"))
        .env("BIKELOOP_BIN", env!("CARGO_BIN_EXE_bikeloop"))
        .current_dir(root)
        .output()
        .expect("run tests/python/test_pose_listener.sh");
    let stdout = String::from_utf8_lossy(&output.stdout);
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(
        output.status.success(),
        "the Python client test failed\n--- stdout\n{stdout}\n--- stderr\n{stderr}"
    );
    assert!(
        stdout.contains("ok (20 poses"),
        "the script reports the poses it checked:\n{stdout}\n{stderr}"
    );
}
