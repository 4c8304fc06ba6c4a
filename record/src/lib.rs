//! Rerun recordings: one `recording.rrd` per run that `rerun recording.rrd` opens as one
//! recording with every node's data.
//!
//! Each role records its own entities (`sim.rs`: truth, lidar, tyres, the scorer's errors;
//! `estimator.rs`: estimate, covariance, observations, NIS; `controller.rs`: carrot,
//! commands; `planner.rs`: the paths and waypoints). In process one stream takes them all;
//! multi-process, each node writes its own part file with the same application id
//! (`bikeloop`) and the run id as recording id, and the launcher merges the parts
//! (`merge.rs`). The entity tree is listed in `docs/recording.md`.
//!
//! Time comes from the sim only: timelines `tick` and `sim_time`; the SDK's wall-clock
//! `log_time` is turned off, so the same scenario and seed record the same data.
//!
//! This is the only crate that knows rerun; the node steps know nothing of it: they show
//! what they do to a `runtime::observer::Observer`, which the recorders here implement.

mod blueprint;
mod blueprint_writer;
pub mod columns;
mod compare;
mod controller;
mod estimator;
mod file_sink;
mod marks;
mod merge;
mod mission;
mod nis_band;
mod node;
mod planner;
mod properties;
mod replay;
mod sim;
mod viewer_sink;
mod whole_file;
mod worker;
mod world;

use std::path::PathBuf;

use anyhow::Context;
use rerun::{RecordingStream, RecordingStreamBuilder, TextLog};

pub use blueprint::NODES_VIEW;
pub use compare::{CompareReport, ComparedRun, compare_runs};
pub use controller::ControllerRecorder;
pub use estimator::EstimatorRecorder;
pub use merge::{MergeReport, list_parts, merge_parts};
pub use mission::MissionRecorder;
pub use node::NodeRecorder;
pub use planner::PlannerRecorder;
pub use replay::{record_replay, record_tune};
pub use sim::SimRecorder;
pub use whole_file::{WriteError, partial_path};
pub use worker::Worker;

/// The application id every process of every run records under.
pub const APPLICATION_ID: &str = "bikeloop";

/// The drawn shapes (body outline, heading arrows, covariance ellipse, carrot) are
/// recorded every this many control ticks (10 Hz at 50 Hz control): what they cost is
/// what made recording expensive; the plotted series keep every tick.
pub const GEOMETRY_EVERY_TICKS: u64 = 5;

/// Control ticks between bulk flushes (20 s sim at 50 Hz): what a killed node can lose at
/// most. A recording's cost goes mostly by its number of chunks (one per entity and
/// flush): at 5 s the file writer's thread worked half as long as the mission itself.
const FLUSH_EVERY_TICKS: u64 = 1000;

/// Where a recording goes.
#[derive(Debug, Clone, Default)]
pub struct Target {
    /// Write an `.rrd` file here.
    pub file: Option<PathBuf>,
    /// Also stream to a running viewer (`rerun+http://HOST:PORT/proxy`).
    pub connect: Option<String>,
}

impl Target {
    /// No file and no viewer: record nothing.
    pub fn is_off(&self) -> bool {
        self.file.is_none() && self.connect.is_none()
    }
}

/// Who opens a stream: the primary (the sim, or the single in-process stream) also sends
/// the recording's name, properties and the run's layout (the sim's recorder, which knows
/// the scenario), a replay its name and the replay's layout; the others send only their
/// data.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Role {
    /// Sends properties and the blueprint.
    Primary,
    /// Sends data only.
    Part,
    /// The single stream of `bikeloop replay`: properties and the replay's own layout.
    Replay,
    /// The single stream of `bikeloop tune --recording`: the replay's layout plus the
    /// baseline's errors beside the tuned ones.
    Tune,
}

/// `url` as a running viewer's endpoint (`--connect`), or what is wrong with it: checked
/// before a run starts, so that a typo is refused once instead of by every node.
pub fn viewer_uri(url: &str) -> anyhow::Result<rerun::external::re_uri::ProxyUri> {
    url.parse().context("expected rerun+http://HOST:PORT/proxy")
}

/// How long [`check_viewer_answers`] waits for the viewer to accept a connection.
pub const VIEWER_CONNECT_TIMEOUT: std::time::Duration = std::time::Duration::from_secs(2);

/// Ok when something accepts a TCP connection at `url`'s host and port (a running viewer):
/// checked before a run starts, because the SDK only gives up on an absent viewer seconds
/// into the run, in every node at once.
pub fn check_viewer_answers(url: &str) -> anyhow::Result<()> {
    use std::net::{TcpStream, ToSocketAddrs};
    let origin = viewer_uri(url)?.origin;
    let place = format!("{}:{}", origin.host, origin.port);
    let addresses = (origin.host.to_string(), origin.port)
        .to_socket_addrs()
        .with_context(|| format!("cannot resolve {place}"))?;
    for address in addresses {
        if TcpStream::connect_timeout(&address, VIEWER_CONNECT_TIMEOUT).is_ok() {
            return Ok(());
        }
    }
    anyhow::bail!("no viewer answers at {place}: start one with `rerun`, or leave out --connect")
}

/// An open recording: the stream every recorder logs to (it derefs to it), and the file
/// behind it, finished by [`close`].
pub struct Recording {
    stream: RecordingStream,
    file: Option<file_sink::FileHandle>,
    viewer_gone: Option<std::sync::Arc<std::sync::atomic::AtomicBool>>,
}

impl Recording {
    /// True once the live viewer (`--connect`) was given up: it went away or froze. The run
    /// and its file go on without it.
    pub fn viewer_lost(&self) -> bool {
        self.viewer_gone
            .as_ref()
            .is_some_and(|gone| gone.load(std::sync::atomic::Ordering::Relaxed))
    }
}

impl std::ops::Deref for Recording {
    type Target = RecordingStream;

    fn deref(&self) -> &RecordingStream {
        &self.stream
    }
}

/// Opens a stream to `target` for the recording `recording_id`. The file is written whole
/// or not at all (`NAME.partial.rrd` until [`close`]); a part ([`Role::Part`] and the sim's
/// part) is written in place: see [`open_part`].
pub fn open(target: &Target, recording_id: &str, role: Role) -> anyhow::Result<Recording> {
    open_with(target, recording_id, role, file_sink::Naming::WholeOrAbsent)
}

/// Opens a multi-process node's part (`--record PATH`): written under its own name, so the
/// merge finds what it holds also when its node is killed.
pub fn open_part(target: &Target, recording_id: &str, role: Role) -> anyhow::Result<Recording> {
    open_with(target, recording_id, role, file_sink::Naming::InPlace)
}

fn open_with(
    target: &Target,
    recording_id: &str,
    role: Role,
    naming: file_sink::Naming,
) -> anyhow::Result<Recording> {
    // `recording_id` turns properties off; the primary turns them back on (after it).
    let mut builder = RecordingStreamBuilder::new(APPLICATION_ID).recording_id(recording_id);
    if role != Role::Part {
        builder = builder
            .send_properties(true)
            .recording_name(format!("bikeloop {recording_id}"));
    }
    // A run's layout depends on its scenario: the sim's recorder sends it.
    let layout = match role {
        Role::Replay => Some(blueprint::replay_layout(false)),
        Role::Tune => Some(blueprint::replay_layout(true)),
        Role::Primary | Role::Part => None,
    };
    let mut sinks: Vec<Box<dyn rerun::sink::LogSink>> = Vec::new();
    let mut file = None;
    if let Some(path) = &target.file {
        let (sink, handle) = file_sink::create(path, naming)?;
        sinks.push(Box::new(sink));
        file = Some(handle);
    }
    let mut viewer_gone = None;
    if let Some(url) = &target.connect {
        let uri = viewer_uri(url).with_context(|| format!("--connect {url}"))?;
        let viewer = viewer_sink::ViewerSink::new(uri, url)?;
        viewer_gone = Some(viewer.gone_flag());
        sinks.push(Box::new(viewer));
    }
    if sinks.is_empty() {
        anyhow::bail!("no recording target (internal)");
    }
    let stream = builder.set_sinks(sinks)?;
    stream.set_log_time_enabled(false);
    if let Some(layout) = layout {
        blueprint_writer::send(&stream, &layout, columns::SIM_TIME)?;
    }
    Ok(Recording {
        stream,
        file,
        viewer_gone,
    })
}

/// Logs one line of a node's text log at a sim time.
pub fn text(
    rec: &RecordingStream,
    node: &str,
    tick: u64,
    time_s: f64,
    level: &str,
    message: impl Into<String>,
) -> anyhow::Result<()> {
    set_time(rec, tick, time_s);
    rec.log(
        format!("log/{node}"),
        &TextLog::new(message.into()).with_level(level),
    )?;
    Ok(())
}

/// Sets both sim timelines for the row-wise `log` calls that follow (this thread only).
pub fn set_time(rec: &RecordingStream, tick: u64, time_s: f64) {
    rec.set_time_sequence(columns::TICK, i64::try_from(tick).unwrap_or(i64::MAX));
    rec.set_duration_secs(columns::SIM_TIME, time_s);
}

/// Counts control ticks and says when the bulk buffers are due.
#[derive(Debug, Default)]
pub struct FlushClock(u64);

impl FlushClock {
    /// One more tick; true every [`FLUSH_EVERY_TICKS`].
    pub fn tick(&mut self) -> bool {
        self.0 += 1;
        self.0.is_multiple_of(FLUSH_EVERY_TICKS)
    }

    /// Ticks counted so far.
    pub fn count(&self) -> u64 {
        self.0
    }
}

/// Waits until everything logged to `rec` so far has reached its sinks.
fn flush_blocking(rec: &RecordingStream) -> anyhow::Result<()> {
    rec.flush_blocking()
        .map_err(|err| anyhow::anyhow!("cannot write the recording: {err}"))
}

/// Closes a recording: flushes, writes the file's footer and gives the file its final name.
/// A write error of the run (a full disk) comes back here at the latest, naming the file
/// ([`WriteError`]); a viewer that went away does not (`viewer_sink.rs`).
pub fn close(rec: Recording) -> anyhow::Result<()> {
    let Recording { stream, file, .. } = rec;
    let flushed = flush_blocking(&stream);
    let finished = file.map_or(Ok(()), file_sink::FileHandle::finish);
    drop(stream);
    finished?;
    flushed
}

/// What every role recorder does with its buffered columns: flush them every
/// [`FLUSH_EVERY_TICKS`], at the end, and at once before a process fault.
trait Recorder {
    /// The stream the recorder writes to.
    fn stream(&self) -> &RecordingStream;

    /// Sends the buffered columns (they are cheaper sent in bulk).
    fn flush_columns(&mut self) -> anyhow::Result<()>;

    /// Sends what is buffered at the end.
    fn close(mut self) -> anyhow::Result<()>
    where
        Self: Sized,
    {
        self.flush_columns()
    }

    /// Sends what is buffered and waits until the file has it: before a `kill` or `hang`
    /// fault, so that the recording keeps the node's data up to its end.
    fn flush_now(&mut self) -> anyhow::Result<()> {
        self.flush_columns()?;
        flush_blocking(self.stream())
    }
}
