//! The Python example (`examples/python/pose_listener.py`, PyPI `iceoryx2==0.10.0`) receives
//! pose estimates from a live multi-process run. The script `tests/python/test_pose_listener.sh`
//! does the work; `scripts/install.sh` sets up its virtual environment.

#[test]
fn python_client_receives_poses_from_a_live_run() {
    let run = crate::harness::script(
        "tests/python/test_pose_listener.sh",
        &[],
        "the Python client test failed",
    );
    // The script reports the poses it checked.
    run.expect_stdout("ok (20 poses");
}
