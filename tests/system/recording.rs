//! The Rerun recordings of `bikeloop run`, in-process and multi-process, checked from Python
//! (PyPI `rerun-sdk==0.36.3`) against each run's `summary.json`. The script
//! `tests/python/test_recording.sh` runs four missions (both modes, a stale-estimate fault,
//! a killed estimator) and `tests/python/check_recording.py` on their files;
//! `scripts/install.sh` sets up its virtual environment. This module does not look inside
//! the recordings itself.

#[test]
fn recordings_of_both_modes_pass_the_python_checks() {
    let script = crate::harness::script(
        "tests/python/test_recording.sh",
        &[],
        "the recording checks failed",
    );
    for mode in ["in-process", "multi-process", "stale-estimate", "killed"] {
        script.expect_stdout(&format!("test_recording: {mode}: "));
    }
    // The script reports all four runs checked.
    script.expect_stdout("ok (recording checks: 4 runs)");
}

/// `--connect` streams to a real viewer: a headless `rerun --serve-grpc` from the venv
/// (`scripts/install.sh`). Both modes pass the pre-run viewer check and complete; with the
/// viewer stopped, the same run is refused before it starts (exit 2, naming the address).
#[test]
fn a_run_streams_to_a_live_viewer_and_is_refused_without_one() {
    use std::net::{TcpListener, TcpStream};
    use std::os::unix::process::CommandExt as _;
    use std::process::{Command, Stdio};
    use std::time::{Duration, Instant};

    use crate::harness::{argv, bikeloop_in, kill_group, repo_root};

    /// The viewer's process group, killed when dropped (also when an assert fails).
    struct Viewer(std::process::Child);
    impl Drop for Viewer {
        fn drop(&mut self) {
            kill_group(self.0.id());
            let _ = self.0.wait();
        }
    }

    // A port that was free a moment ago.
    let port = TcpListener::bind("127.0.0.1:0")
        .and_then(|l| l.local_addr())
        .expect("a free port")
        .port();
    // The venv's `rerun` is a Python wrapper that starts the real binary: the group goes.
    let viewer = Command::new(repo_root().join(".venv/bin/rerun"))
        .args(["--serve-grpc", "--port", &port.to_string()])
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .process_group(0)
        .spawn()
        .expect("start `rerun --serve-grpc` (scripts/install.sh makes .venv)");
    let mut viewer = Viewer(viewer);
    let started = Instant::now();
    while TcpStream::connect(("127.0.0.1", port)).is_err() {
        assert!(matches!(viewer.0.try_wait(), Ok(None)), "the viewer exited");
        assert!(
            started.elapsed() < Duration::from_secs(30),
            "no viewer after 30 s"
        );
        std::thread::sleep(Duration::from_millis(100));
    }

    let dir = tempfile::tempdir().expect("tempdir");
    let url = format!("rerun+http://127.0.0.1:{port}/proxy");
    for (mode, out) in [("", "multi"), ("--in-process", "in-process")] {
        let line = format!("run {mode} --no-record --out {out} --connect {url}");
        bikeloop_in(dir.path(), &argv(&line))
            .expect_code(0)
            .expect_stdout("5 of 5 waypoints");
    }

    drop(viewer);
    // The group's other members die a moment after the leader is reaped.
    let stopped = Instant::now();
    while TcpStream::connect(("127.0.0.1", port)).is_ok() {
        assert!(
            stopped.elapsed() < Duration::from_secs(10),
            "the viewer still listens"
        );
        std::thread::sleep(Duration::from_millis(50));
    }
    let line = format!("run --no-record --out gone --connect {url}");
    bikeloop_in(dir.path(), &argv(&line))
        .expect_code(2)
        .expect_stderr(&format!("no viewer answers at 127.0.0.1:{port}"));
    assert!(!dir.path().join("gone").exists(), "nothing may start");
}
