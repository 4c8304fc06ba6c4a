//! The Rerun recordings of `bikeloop run`, in-process and multi-process, checked from Python
//! (PyPI `rerun-sdk==0.36.3`) against each run's `summary.json`. The script
//! `tests/python/test_recording.sh` runs five missions (both modes, ice, a stale-estimate
//! fault, a killed estimator) and `tests/python/check_recording.py` on their files;
//! `scripts/install.sh` sets up its virtual environment. This module does not look inside
//! the recordings itself.

#[test]
fn recordings_of_both_modes_pass_the_python_checks() {
    let script = crate::harness::script(
        "tests/python/test_recording.sh",
        &[],
        "the recording checks failed",
    );
    for mode in [
        "in-process",
        "multi-process",
        "ice",
        "stale-estimate",
        "killed",
    ] {
        script.expect_stdout(&format!("test_recording: {mode}: "));
    }
    // The script reports all five runs checked.
    script.expect_stdout("ok (recording checks: 5 runs)");
}

/// A headless viewer (`rerun --serve-grpc` from the venv, `scripts/install.sh`) on a port
/// of its own. The venv's `rerun` is a Python wrapper that starts the real binary, so it
/// runs in a process group of its own, signalled and killed (when dropped) as a whole.
struct Viewer {
    child: std::process::Child,
    port: u16,
}

impl Viewer {
    fn start() -> Self {
        use std::net::{TcpListener, TcpStream};
        use std::os::unix::process::CommandExt as _;
        use std::process::{Command, Stdio};
        use std::time::{Duration, Instant};

        // A port that was free a moment ago.
        let port = TcpListener::bind("127.0.0.1:0")
            .and_then(|l| l.local_addr())
            .expect("a free port")
            .port();
        let child = Command::new(crate::harness::repo_root().join(".venv/bin/rerun"))
            .args(["--serve-grpc", "--port", &port.to_string()])
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .process_group(0)
            .spawn()
            .expect("start `rerun --serve-grpc` (scripts/install.sh makes .venv)");
        let mut viewer = Viewer { child, port };
        let started = Instant::now();
        while TcpStream::connect(("127.0.0.1", port)).is_err() {
            assert!(
                matches!(viewer.child.try_wait(), Ok(None)),
                "the viewer exited"
            );
            assert!(
                started.elapsed() < Duration::from_secs(30),
                "no viewer after 30 s"
            );
            std::thread::sleep(Duration::from_millis(100));
        }
        viewer
    }

    fn url(&self) -> String {
        format!("rerun+http://127.0.0.1:{}/proxy", self.port)
    }

    /// Sends `signal` to the viewer's process group.
    fn signal(&self, signal: libc::c_int) {
        let group = i32::try_from(self.child.id()).expect("pid fits i32");
        // SAFETY: kill(2) with a negative pid signals only that process group.
        unsafe { libc::kill(-group, signal) };
    }
}

impl Drop for Viewer {
    fn drop(&mut self) {
        self.signal(libc::SIGCONT);
        crate::harness::kill_group(self.child.id());
        let _ = self.child.wait();
    }
}

/// `--connect` streams to a real viewer: both modes pass the pre-run viewer check and
/// complete; with the viewer stopped, the same run is refused before it starts (exit 2,
/// naming the address).
#[test]
fn a_run_streams_to_a_live_viewer_and_is_refused_without_one() {
    use std::net::TcpStream;
    use std::time::{Duration, Instant};

    use crate::harness::{argv, bikeloop_in};

    let viewer = Viewer::start();
    let port = viewer.port;
    let dir = tempfile::tempdir().expect("tempdir");
    let url = viewer.url();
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

/// Issue 27, finding 1, multi-process: every node streams to the viewer; a viewer frozen,
/// then killed mid-run costs the run nothing. Exit 0, every file, the merged recording whole,
/// and at most one warning per node (each process gives its stream up once).
#[test]
fn a_multi_process_run_survives_a_viewer_killed_mid_run() {
    use std::time::{Duration, Instant};

    use crate::harness::{Waiting, argv, spawn_run};

    let dir = tempfile::tempdir().expect("tempdir");
    let viewer = Viewer::start();
    viewer.signal(libc::SIGSTOP);
    let line = format!("run --out killed --connect {}", viewer.url());
    let started = Instant::now();
    let run = Waiting::start(spawn_run(dir.path(), &argv(&line)));
    std::thread::sleep(Duration::from_millis(500));
    viewer.signal(libc::SIGKILL);
    let output = run.finish(Duration::from_secs(60));
    let took = started.elapsed();
    let stderr = String::from_utf8_lossy(&output.stderr);
    let stdout = String::from_utf8_lossy(&output.stdout);
    assert_eq!(output.status.code(), Some(0), "{stdout}\n{stderr}");
    assert!(stdout.contains("5 of 5 waypoints"), "{stdout}");
    let warnings = stderr.matches("the live viewer at").count();
    assert!(
        (1..=5).contains(&warnings),
        "{warnings} warnings, one per node at most:\n{stderr}"
    );
    assert!(took < Duration::from_secs(20), "the run took {took:?}");
    let out = dir.path().join("killed");
    for file in ["summary.json", "log.mat", "log.csv", "recording.rrd"] {
        assert!(out.join(file).is_file(), "no {file}");
    }
    assert!(!out.join("recording.partial.rrd").exists());
    crate::harness::assert_rrd_verifies(&out.join("recording.rrd"));
}

/// Issue 27, finding 1, in process: a viewer frozen for the whole run, and one frozen and
/// then killed while the run streams to it, cost the run nothing. It completes with exit 0,
/// warns once naming the viewer, and writes every file, the recording whole under its name.
#[test]
fn an_in_process_run_survives_a_frozen_or_killed_viewer() {
    use std::time::{Duration, Instant};

    use crate::harness::{Waiting, argv, spawn_run};

    let dir = tempfile::tempdir().expect("tempdir");
    for fate in ["frozen", "killed"] {
        let viewer = Viewer::start();
        // A stopped viewer still accepts connections (the kernel's backlog): the pre-run
        // check passes, and the run meets a viewer that takes nothing.
        viewer.signal(libc::SIGSTOP);
        let line = format!("run --in-process --out {fate} --connect {}", viewer.url());
        let started = Instant::now();
        let run = Waiting::start(spawn_run(dir.path(), &argv(&line)));
        if fate == "killed" {
            std::thread::sleep(Duration::from_millis(300));
            viewer.signal(libc::SIGKILL);
        }
        let output = run.finish(Duration::from_secs(60));
        let took = started.elapsed();
        let stderr = String::from_utf8_lossy(&output.stderr);
        let stdout = String::from_utf8_lossy(&output.stdout);
        assert_eq!(output.status.code(), Some(0), "{fate}:\n{stdout}\n{stderr}");
        assert!(stdout.contains("5 of 5 waypoints"), "{fate}: {stdout}");
        assert_eq!(
            stderr.matches("the live viewer at").count(),
            1,
            "{fate}: one warning:\n{stderr}"
        );
        // The mission alone takes well under a second; the viewer may cost one send timeout
        // (1 s) and one flush timeout (3 s), not the 10 s of the SDK's own connect timeout.
        assert!(
            took < Duration::from_secs(15),
            "{fate}: the run took {took:?}"
        );
        let out = dir.path().join(fate);
        for file in ["summary.json", "log.mat", "log.csv", "recording.rrd"] {
            assert!(out.join(file).is_file(), "{fate}: no {file}");
        }
        assert!(!out.join("recording.partial.rrd").exists(), "{fate}");
        crate::harness::assert_rrd_verifies(&out.join("recording.rrd"));
    }
}
