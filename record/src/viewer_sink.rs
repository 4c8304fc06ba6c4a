//! [`ViewerSink`]: streaming to a live viewer (`--connect`), best effort.
//!
//! The SDK's gRPC sink blocks its caller when the viewer stops reading (a frozen viewer),
//! fails every flush once the connection is gone (a killed viewer: "gRPC connection
//! severed"), and its drop waits for the viewer without a time limit. Here the gRPC sink
//! lives on a thread of its own behind a bounded queue: handing a message over waits at most
//! [`SEND_TIMEOUT`], a flush at most [`FLUSH_TIMEOUT`], closing at most [`CLOSE_TIMEOUT`].
//! The first failure warns once, naming the viewer; from then on the viewer gets nothing more
//! and every call returns at once, so the file recording and every output of the run go on.
//! A flush of this sink never fails.

use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::mpsc::{Receiver, SyncSender, TrySendError, sync_channel};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use rerun::external::re_uri::ProxyUri;
use rerun::log::LogMsg;
use rerun::sink::{GrpcSink, LogSink, SinkFlushError};

/// How long handing one message to the viewer's thread may wait for room.
pub const SEND_TIMEOUT: Duration = Duration::from_secs(1);
/// How long a flush waits for the viewer to have everything.
pub const FLUSH_TIMEOUT: Duration = Duration::from_secs(3);
/// How long closing waits for the viewer's thread to send what is left.
pub const CLOSE_TIMEOUT: Duration = Duration::from_secs(3);
/// Messages waiting for the viewer at most (chunks of up to 20 s of one entity each).
const QUEUE_MESSAGES: usize = 256;

/// What the viewer's thread is asked to do.
enum Forward {
    Message(Box<LogMsg>),
    Flush(SyncSender<Result<(), String>>),
}

/// A live viewer that may go away at any time.
pub struct ViewerSink {
    url: String,
    queue: Mutex<Option<SyncSender<Forward>>>,
    thread: Mutex<Option<JoinHandle<()>>>,
    gone: Arc<AtomicBool>,
    /// Messages the viewer did not get.
    dropped: AtomicU64,
}

impl ViewerSink {
    /// Streams to the viewer at `uri` (shown as `url` in the warning).
    pub fn new(uri: ProxyUri, url: &str) -> anyhow::Result<Self> {
        let (queue, jobs) = sync_channel::<Forward>(QUEUE_MESSAGES);
        let thread = std::thread::Builder::new()
            .name("viewer".to_owned())
            .spawn(move || forward(GrpcSink::new(uri), jobs))?;
        Ok(Self {
            url: url.to_owned(),
            queue: Mutex::new(Some(queue)),
            thread: Mutex::new(Some(thread)),
            gone: Arc::new(AtomicBool::new(false)),
            dropped: AtomicU64::new(0),
        })
    }

    /// True once the viewer was given up.
    pub fn is_gone(&self) -> bool {
        self.gone.load(Ordering::Relaxed)
    }

    /// A flag that turns true when the viewer is given up, for whoever holds the stream.
    pub fn gone_flag(&self) -> Arc<AtomicBool> {
        Arc::clone(&self.gone)
    }

    /// Gives the viewer up: warns once, stops the queue.
    fn give_up(&self, why: &str) {
        if self.gone.swap(true, Ordering::Relaxed) {
            return;
        }
        tracing::warn!(
            "the live viewer at {} {why}: streaming to it stops; the recording file and the \
             run's outputs go on",
            self.url
        );
        if let Ok(mut queue) = self.queue.lock() {
            queue.take();
        }
    }

    /// Hands `job` to the viewer's thread, waiting at most [`SEND_TIMEOUT`] for room.
    fn hand_over(&self, job: Forward) -> bool {
        let Some(queue) = self.queue.lock().ok().and_then(|q| q.clone()) else {
            return false;
        };
        let deadline = Instant::now() + SEND_TIMEOUT;
        let mut job = job;
        loop {
            match queue.try_send(job) {
                Ok(()) => return true,
                Err(TrySendError::Disconnected(_)) => {
                    self.give_up("closed the connection");
                    return false;
                }
                Err(TrySendError::Full(back)) => {
                    if Instant::now() > deadline {
                        self.give_up(&format!(
                            "has taken nothing for {} s (frozen?)",
                            SEND_TIMEOUT.as_secs()
                        ));
                        return false;
                    }
                    job = back;
                    std::thread::sleep(Duration::from_millis(1));
                }
            }
        }
    }
}

impl LogSink for ViewerSink {
    fn send(&self, msg: LogMsg) {
        if self.is_gone() || !self.hand_over(Forward::Message(Box::new(msg))) {
            self.dropped.fetch_add(1, Ordering::Relaxed);
        }
    }

    fn flush_blocking(&self, timeout: Duration) -> Result<(), SinkFlushError> {
        if self.is_gone() {
            return Ok(());
        }
        let (done, answer) = sync_channel(1);
        if !self.hand_over(Forward::Flush(done)) {
            return Ok(());
        }
        match answer.recv_timeout(timeout.min(FLUSH_TIMEOUT)) {
            Ok(Ok(())) => {}
            Ok(Err(why)) => self.give_up(&format!("is gone ({why})")),
            Err(_) => self.give_up(&format!(
                "did not take the data within {} s (frozen?)",
                FLUSH_TIMEOUT.as_secs()
            )),
        }
        Ok(())
    }
}

impl Drop for ViewerSink {
    /// Lets the viewer's thread send what is left, for at most [`CLOSE_TIMEOUT`]; a thread
    /// stuck on a frozen viewer is left behind (it ends with the process).
    fn drop(&mut self) {
        if let Ok(mut queue) = self.queue.lock() {
            queue.take();
        }
        let Some(thread) = self.thread.lock().ok().and_then(|mut t| t.take()) else {
            return;
        };
        if !self.is_gone() {
            let deadline = Instant::now() + CLOSE_TIMEOUT;
            while !thread.is_finished() && Instant::now() < deadline {
                std::thread::sleep(Duration::from_millis(5));
            }
        }
        if thread.is_finished() {
            let _ = thread.join();
        } else if !self.is_gone() {
            self.give_up(&format!(
                "did not take the rest within {} s",
                CLOSE_TIMEOUT.as_secs()
            ));
        }
        let dropped = self.dropped.load(Ordering::Relaxed);
        if dropped > 0 {
            tracing::info!(
                "{dropped} recording messages did not reach the viewer at {}",
                self.url
            );
        }
    }
}

/// The viewer's thread: forwards messages and flushes to the gRPC sink until the queue
/// closes. Dropping the gRPC sink waits for the viewer, which is why this thread may be
/// left behind.
fn forward(sink: GrpcSink, jobs: Receiver<Forward>) {
    for job in jobs {
        match job {
            Forward::Message(msg) => sink.send(*msg),
            Forward::Flush(done) => {
                let result = sink
                    .flush_blocking(FLUSH_TIMEOUT)
                    .map_err(|err| err.to_string());
                let _ = done.send(result);
            }
        }
    }
}
