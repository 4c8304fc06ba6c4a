//! Streaming to a live viewer is best effort: a real headless viewer (the venv's
//! `rerun --serve-grpc`, made by `scripts/install.sh`) killed or frozen while a recording
//! streams to it costs the recording nothing. The stream's calls return within their
//! bounds, `close` succeeds, and the file holds every row (checked with `rerun rrd verify`
//! and by decoding it).

use std::net::{TcpListener, TcpStream};
use std::os::unix::process::CommandExt as _;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use rerun::RecordingStream;
use rerun::external::re_log_encoding::DecoderApp;
use rerun::log::{Chunk, LogMsg};

fn venv(tool: &str) -> PathBuf {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../.venv/bin")
        .join(tool);
    assert!(
        path.is_file(),
        "{} missing: run scripts/install.sh",
        path.display()
    );
    path
}

/// A headless viewer on a port of its own; its process group is killed when dropped.
struct Viewer {
    child: Child,
    port: u16,
}

impl Viewer {
    fn start() -> Self {
        let port = TcpListener::bind("127.0.0.1:0")
            .and_then(|l| l.local_addr())
            .expect("a free port")
            .port();
        let child = Command::new(venv("rerun"))
            .args(["--serve-grpc", "--port", &port.to_string()])
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .process_group(0)
            .spawn()
            .expect("start rerun --serve-grpc");
        let started = Instant::now();
        while TcpStream::connect(("127.0.0.1", port)).is_err() {
            assert!(
                started.elapsed() < Duration::from_secs(30),
                "no viewer after 30 s"
            );
            std::thread::sleep(Duration::from_millis(100));
        }
        Self { child, port }
    }

    fn url(&self) -> String {
        format!("rerun+http://127.0.0.1:{}/proxy", self.port)
    }

    /// Sends `signal` to the viewer's whole group (the venv's `rerun` is a wrapper).
    fn signal(&self, signal: libc::c_int) {
        // SAFETY: kill has no memory-safety preconditions.
        unsafe { libc::kill(-(self.child.id() as libc::pid_t), signal) };
    }
}

impl Drop for Viewer {
    fn drop(&mut self) {
        self.signal(libc::SIGCONT);
        self.signal(libc::SIGKILL);
        let _ = self.child.wait();
    }
}

/// Logs rows `from..to` of one scalar series, the way the recorders do (in bulk).
fn rows(rec: &RecordingStream, from: i64, to: i64) {
    let mut column = record::columns::Column::<[f64; 1]>::new("plots/probe");
    for k in from..to {
        column.push(k as u64 * 4, k as f64 * 0.02, [k as f64]);
    }
    column.flush(rec).expect("send columns");
}

/// Scalar rows of `/plots/probe` in the file at `path`.
fn rows_in(path: &Path) -> usize {
    let file = std::io::BufReader::new(std::fs::File::open(path).expect("open"));
    DecoderApp::decode_lazy(file)
        .filter_map(|m| match m.expect("decode") {
            LogMsg::ArrowMsg(_, arrow) => Chunk::from_arrow_msg(&arrow).ok(),
            _ => None,
        })
        .filter(|c| c.entity_path().to_string() == "/plots/probe" && !c.is_static())
        .map(|c| c.num_rows())
        .sum()
}

fn verified(path: &Path) {
    let done = Command::new(venv("rerun"))
        .args(["rrd", "verify"])
        .arg(path)
        .output()
        .expect("rrd verify");
    assert!(
        done.status.success(),
        "{}",
        String::from_utf8_lossy(&done.stderr)
    );
}

/// What happens to the viewer between the first and the second half of the rows.
#[derive(Debug, Clone, Copy)]
enum Fate {
    Killed,
    Frozen,
}

fn stream_while_the_viewer(fate: Fate) {
    let viewer = Viewer::start();
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("recording.rrd");
    let target = record::Target {
        file: Some(path.clone()),
        connect: Some(viewer.url()),
    };
    let rec = record::open(&target, "probe", record::Role::Primary).expect("open");
    rows(&rec, 0, 2000);
    rec.flush_blocking()
        .expect("the viewer is there: the flush goes through");
    assert!(!rec.viewer_lost());
    match fate {
        Fate::Killed => viewer.signal(libc::SIGKILL),
        Fate::Frozen => viewer.signal(libc::SIGSTOP),
    }
    let started = Instant::now();
    // Enough data to fill every buffer between here and a frozen viewer.
    for k in 0..40 {
        rows(&rec, 2000 + k * 2000, 4000 + k * 2000);
        rec.flush_blocking()
            .expect("a lost viewer never fails a flush");
    }
    assert!(rec.viewer_lost(), "{fate:?}: the viewer should be given up");
    record::close(rec).expect("closing never waits on a lost viewer");
    let took = started.elapsed();
    // One send timeout, one flush timeout and one close timeout at most, with room for a
    // loaded machine (40 bulk sends and flushes take well under a second on their own).
    assert!(
        took < Duration::from_secs(12),
        "{fate:?}: the stream took {took:?} after the viewer went away"
    );
    assert!(path.is_file(), "the recording has its final name");
    verified(&path);
    assert_eq!(rows_in(&path), 82_000, "{fate:?}: the file keeps every row");
}

#[test]
fn a_viewer_killed_mid_stream_costs_the_recording_nothing() {
    stream_while_the_viewer(Fate::Killed);
}

#[test]
fn a_viewer_frozen_mid_stream_costs_the_recording_nothing() {
    stream_while_the_viewer(Fate::Frozen);
}
