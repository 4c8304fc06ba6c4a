//! The iceoryx2 transport: [`Bus`] (one iceoryx2 node per process), typed
//! [`Publisher`]s and [`Subscriber`]s with per-topic [`TopicCounters`], blocking waits
//! ([`Subscriber::recv_timeout`], [`wait_any`]) and the pieces of the ready handshake.
//!
//! Each topic is a publish-subscribe service plus an event service of the same name. A
//! publisher sends a sample and then notifies the event service; a subscriber that finds
//! its queue empty sleeps on its listener (no busy spin) until the next notification or
//! its timeout. Because a subscriber always drains its queue before it sleeps, and a
//! publisher notifies only after its sample is queued, no wake-up is lost.
//!
//! Every received sample is checked with [`Validate`]; an invalid one is counted in
//! `rejected` and never returned, and the first rejection of each subscriber is kept for
//! the node shell to log ([`Subscriber::take_first_rejection`]). The bus itself never logs,
//! and lowers iceoryx2's log level to `Error` (unless `IOX2_LOG_LEVEL` says otherwise).
//!
//! **Signals.** The node is built with `SignalHandlingMode::Disabled` and the bus never
//! builds an iceoryx2 `WaitSet` (whose default mode would capture SIGINT/SIGTERM), so
//! SIGTERM keeps its default action (the process dies; the next node creation
//! or `remove_run_resources` cleans up after it). The launcher stops nodes with a
//! `RunControl` Stop first and uses signals only as a last resort.
//!
//! This file does not decide QoS or prefixes (`topic.rs`) and does not remove files
//! (`cleanup.rs`).

use std::cell::Cell;
use std::time::{Duration, Instant};

use iceoryx2::identifiers::UniquePublisherId;
use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::update_connections::UpdateConnections;
use iceoryx2::prelude::{
    FileDescriptorBased, LogLevel, Node, NodeBuilder, NodeName, PortFactory, SignalHandlingMode,
    ipc, set_log_level_from_env_or,
};
use iceoryx2::service::port_factory::{event, publish_subscribe};

use crate::error::BusError;
use crate::messages::Message;
use crate::service::{open_event, open_publish_subscribe};
use crate::topic::{Topic, run_config};
use crate::validate::InvalidMessage;

/// How often the startup helpers ([`Subscriber::wait_for_publisher`],
/// [`Publisher::wait_for_subscribers`]) re-check the service's participant counts.
const STARTUP_POLL: Duration = Duration::from_millis(5);

/// Publishers a subscriber tracks `seq` for (older entries are forgotten first).
const MAX_TRACKED_PUBLISHERS: usize = 32;

/// One process's connection to one run: an iceoryx2 node named after the process.
#[derive(Debug)]
pub struct Bus {
    node: Node<ipc::Service>,
    run_id: String,
}

impl Bus {
    /// Joins run `run_id` as node `node_name` (e.g. `"sim"`).
    ///
    /// Dead nodes of the same run (e.g. after a `kill -9`) are cleaned up by iceoryx2 on
    /// creation. Silences iceoryx2's log output below `Error` unless `IOX2_LOG_LEVEL` is set.
    pub fn open(run_id: &str, node_name: &str) -> Result<Bus, BusError> {
        set_log_level_from_env_or(LogLevel::Error);
        let config = run_config(run_id)?;
        let name = NodeName::new(node_name).map_err(|e| BusError::InvalidNodeName {
            name: node_name.to_owned(),
            reason: format!("{e:?} (at most {} bytes)", NodeName::max_len()),
        })?;
        let node = NodeBuilder::new()
            .name(&name)
            .config(&config)
            .signal_handling_mode(SignalHandlingMode::Disabled)
            .create::<ipc::Service>()
            .map_err(|e| {
                BusError::iceoryx(format!("creating node {node_name:?} in run {run_id:?}"), e)
            })?;
        Ok(Bus {
            node,
            run_id: run_id.to_owned(),
        })
    }

    /// A publisher of `T` on `topic` (normally `T::TOPIC`).
    pub fn publisher<T: Message>(&self, topic: Topic) -> Result<Publisher<T>, BusError> {
        let service = open_publish_subscribe::<T>(&self.node, topic)?;
        let events = open_event(&self.node, topic)?;
        // Port first, notifier second: whoever sees our notifier also finds our publisher.
        let port = service
            .publisher_builder()
            .create()
            .map_err(|e| self.error("creating a publisher", topic, e))?;
        let notifier = events
            .notifier_builder()
            .create()
            .map_err(|e| self.error("creating a notifier", topic, e))?;
        Ok(Publisher {
            topic,
            port,
            notifier,
            service,
            _events: events,
            next_seq: 0,
            counters: TopicCounters::default(),
            seen_subscribers: Cell::new(0),
        })
    }

    /// A subscriber of `T` on `topic` (normally `T::TOPIC`).
    pub fn subscriber<T: Message>(&self, topic: Topic) -> Result<Subscriber<T>, BusError> {
        let service = open_publish_subscribe::<T>(&self.node, topic)?;
        let events = open_event(&self.node, topic)?;
        // Listener first: no notification for a sample we could receive is ever missed.
        let listener = events
            .listener_builder()
            .create()
            .map_err(|e| self.error("creating a listener", topic, e))?;
        let port = service
            .subscriber_builder()
            .create()
            .map_err(|e| self.error("creating a subscriber", topic, e))?;
        Ok(Subscriber {
            topic,
            listener,
            port,
            service,
            _events: events,
            // Latched topics replay their last sample, and run control is spoken before
            // everyone has joined: there, what came before a subscriber is not a loss.
            baseline_on_first: topic.qos().history_size > 0 || topic == Topic::RunControl,
            next_seq: Vec::new(),
            counters: TopicCounters::default(),
            first_rejection: None,
            rejection_taken: false,
        })
    }

    /// The iceoryx2 node (for `service.rs`).
    pub(crate) fn node(&self) -> &Node<ipc::Service> {
        &self.node
    }

    /// The run id this bus was opened with.
    pub fn run_id(&self) -> &str {
        &self.run_id
    }

    /// The node name this bus was opened with.
    pub fn node_name(&self) -> &str {
        self.node.name().as_str()
    }

    fn error(&self, what: &str, topic: Topic, e: impl core::fmt::Debug) -> BusError {
        BusError::iceoryx(
            format!(
                "{what} on {:?} (node {:?}, run {:?})",
                topic.service_name(),
                self.node_name(),
                self.run_id
            ),
            e,
        )
    }
}

/// Message counts of one publisher or subscriber. Counters saturate instead of wrapping.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct TopicCounters {
    /// Messages sent (publisher).
    pub sent: u64,
    /// Valid messages returned to the caller (subscriber).
    pub received: u64,
    /// Messages missing according to `seq` gaps (subscriber). On latched topics and on
    /// run control the first sample of each publisher sets the baseline; elsewhere `seq` counts from 0, so
    /// a subscriber that joins late counts what it missed.
    pub dropped: u64,
    /// Messages that failed validation and were discarded (subscriber).
    pub rejected: u64,
}

/// The first message a subscriber rejected, for the node shell to log.
#[derive(Debug, Clone, PartialEq)]
pub struct Rejection {
    /// The topic it arrived on.
    pub topic: Topic,
    /// Its `stamp.tick`.
    pub tick: u64,
    /// Its `stamp.seq`.
    pub seq: u64,
    /// Why it was rejected.
    pub error: InvalidMessage,
}

/// Sends `T` on one topic; stamps `seq` and wakes the topic's subscribers.
#[derive(Debug)]
pub struct Publisher<T: Message> {
    topic: Topic,
    port: iceoryx2::port::publisher::Publisher<ipc::Service, T, ()>,
    notifier: Notifier<ipc::Service>,
    service: publish_subscribe::PortFactory<ipc::Service, T, ()>,
    _events: event::PortFactory<ipc::Service>,
    next_seq: u64,
    counters: TopicCounters,
    /// Subscriber count at the last `update_connections`.
    seen_subscribers: Cell<usize>,
}

impl<T: Message> Publisher<T> {
    /// Validates `msg`, sets `msg.stamp.seq` to this publisher's next sequence number
    /// (0, 1, 2, ...), sends it and notifies the subscribers. Never blocks: a full queue
    /// of a slow or dead subscriber overwrites its oldest sample (see [`Topic::qos`]).
    ///
    /// An invalid message is not sent: `Err(BusError::InvalidMessage)`.
    pub fn send(&mut self, mut msg: T) -> Result<(), BusError> {
        msg.validate()?;
        msg.stamp_mut().seq = self.next_seq;
        self.send_raw(msg)?;
        self.next_seq += 1;
        Ok(())
    }

    /// Sends `msg` exactly as given: no validation and no `seq` stamping. For replaying
    /// recorded messages with their original `seq`, and for fault-injection tests.
    pub fn send_raw(&mut self, msg: T) -> Result<(), BusError> {
        self.port
            .send_copy(msg)
            .map_err(|e| self.error("sending", e))?;
        self.counters.sent = self.counters.sent.saturating_add(1);
        self.notifier
            .notify()
            .map_err(|e| self.error("notifying", e))?;
        Ok(())
    }

    /// Connects subscribers that joined since the last send and delivers the history to
    /// them. Call it in the idle loop of a latched topic's publisher (Path).
    ///
    /// History arrives without a notification of its own, so when the number of
    /// subscribers changed since the last call, this also notifies: a late subscriber
    /// blocked in `recv_timeout` wakes up and finds the latched sample.
    pub fn update_connections(&self) -> Result<(), BusError> {
        self.port
            .update_connections()
            .map_err(|e| self.error("updating connections", e))?;
        let now = self.subscriber_count();
        if now != self.seen_subscribers.replace(now) {
            self.notifier
                .notify()
                .map_err(|e| self.error("notifying", e))?;
        }
        Ok(())
    }

    /// Blocks (sleep-polling every few ms: for startup only) until at least `n`
    /// subscribers exist on this topic. `Ok(false)` on timeout.
    pub fn wait_for_subscribers(&self, n: usize, timeout: Duration) -> Result<bool, BusError> {
        let deadline = Instant::now() + timeout;
        loop {
            if self.subscriber_count() >= n {
                self.update_connections()?;
                return Ok(true);
            }
            let left = deadline.saturating_duration_since(Instant::now());
            if left.is_zero() {
                return Ok(false);
            }
            std::thread::sleep(left.min(STARTUP_POLL));
        }
    }

    /// This publisher's counters (`sent`).
    pub fn counters(&self) -> TopicCounters {
        self.counters
    }

    /// Subscribers currently registered on the topic (in any process of the run).
    pub fn subscriber_count(&self) -> usize {
        self.service.dynamic_config().number_of_subscribers()
    }

    /// The topic this publisher sends on.
    pub fn topic(&self) -> Topic {
        self.topic
    }

    /// The `seq` the next [`Publisher::send`] will use.
    pub fn next_seq(&self) -> u64 {
        self.next_seq
    }

    fn error(&self, what: &str, e: impl core::fmt::Debug) -> BusError {
        BusError::iceoryx(format!("{what} on {:?}", self.topic.service_name()), e)
    }
}

/// Receives `T` from one topic, validates it and counts drops and rejections.
#[derive(Debug)]
pub struct Subscriber<T: Message> {
    topic: Topic,
    listener: Listener<ipc::Service>,
    port: iceoryx2::port::subscriber::Subscriber<ipc::Service, T, ()>,
    service: publish_subscribe::PortFactory<ipc::Service, T, ()>,
    _events: event::PortFactory<ipc::Service>,
    /// The first `seq` seen of each publisher is the baseline (no drops counted before).
    baseline_on_first: bool,
    /// Next expected `seq` per publisher.
    next_seq: Vec<(UniquePublisherId, u64)>,
    counters: TopicCounters,
    first_rejection: Option<Rejection>,
    rejection_taken: bool,
}

impl<T: Message> Subscriber<T> {
    /// The next valid message, if one is queued; never blocks. Invalid messages on the
    /// way are counted in `rejected` and skipped.
    pub fn try_recv(&mut self) -> Result<Option<T>, BusError> {
        loop {
            let Some(sample) = self
                .port
                .receive()
                .map_err(|e| self.error("receiving", e))?
            else {
                return Ok(None);
            };
            let msg: T = *sample.payload();
            let origin = sample.origin();
            drop(sample);
            self.track_seq(origin, msg.stamp().seq);
            match msg.validate() {
                Ok(()) => {
                    self.counters.received = self.counters.received.saturating_add(1);
                    return Ok(Some(msg));
                }
                Err(error) => self.reject(&msg, error),
            }
        }
    }

    /// The next valid message, waiting up to `timeout` for one; `Ok(None)` on timeout.
    /// Sleeps on the topic's listener socket while the queue is empty (no busy spin; the
    /// same `ppoll` as [`wait_any`]).
    pub fn recv_timeout(&mut self, timeout: Duration) -> Result<Option<T>, BusError> {
        let deadline = Instant::now() + timeout;
        loop {
            if let Some(msg) = self.try_recv()? {
                return Ok(Some(msg));
            }
            let left = deadline.saturating_duration_since(Instant::now());
            if left.is_zero() {
                return Ok(None);
            }
            wait_any(&[&*self], left)?;
        }
    }

    /// Connects to the publishers that exist now (iceoryx2 attaches a subscriber in its
    /// first `receive`/`has_samples` after the publisher appeared). Part of the ready
    /// handshake: call it after [`Subscriber::wait_for_publisher`], before saying Ready.
    pub fn attach(&mut self) -> Result<(), BusError> {
        self.has_pending().map(|_| ())
    }

    /// Blocks until at least one publisher exists on the topic, then [`attach`]es.
    /// Sleeps on the listener in slices of a few ms (startup only). `Ok(false)` on timeout.
    ///
    /// [`attach`]: Subscriber::attach
    pub fn wait_for_publisher(&mut self, timeout: Duration) -> Result<bool, BusError> {
        let deadline = Instant::now() + timeout;
        loop {
            if self.publisher_count() > 0 {
                self.attach()?;
                return Ok(true);
            }
            let left = deadline.saturating_duration_since(Instant::now());
            if left.is_zero() {
                return Ok(false);
            }
            self.listener
                .timed_wait(|_| {}, left.min(STARTUP_POLL))
                .map_err(|e| self.error("waiting for a publisher", e))?;
        }
    }

    /// `true` if a sample (valid or not) is queued; never blocks.
    pub fn has_pending(&self) -> Result<bool, BusError> {
        self.port
            .has_samples()
            .map_err(|e| self.error("checking for samples", e))
    }

    /// Publishers currently registered on the topic (in any process of the run).
    pub fn publisher_count(&self) -> usize {
        self.service.dynamic_config().number_of_publishers()
    }

    /// This subscriber's counters (`received`, `dropped`, `rejected`).
    pub fn counters(&self) -> TopicCounters {
        self.counters
    }

    /// The first rejected message of this subscriber, once; later rejections are only
    /// counted (see [`TopicCounters::rejected`]).
    pub fn take_first_rejection(&mut self) -> Option<Rejection> {
        let taken = self.first_rejection.take();
        if taken.is_some() {
            self.rejection_taken = true;
        }
        taken
    }

    /// The topic this subscriber listens to.
    pub fn topic(&self) -> Topic {
        self.topic
    }

    fn track_seq(&mut self, origin: UniquePublisherId, seq: u64) {
        if let Some((_, next)) = self.next_seq.iter_mut().find(|(id, _)| *id == origin) {
            // seq below the expectation: the publisher restarted or replays; resync.
            self.counters.dropped = self
                .counters
                .dropped
                .saturating_add(seq.saturating_sub(*next));
            *next = seq.saturating_add(1);
            return;
        }
        if !self.baseline_on_first {
            self.counters.dropped = self.counters.dropped.saturating_add(seq);
        }
        if self.next_seq.len() == MAX_TRACKED_PUBLISHERS {
            self.next_seq.remove(0);
        }
        self.next_seq.push((origin, seq.saturating_add(1)));
    }

    /// Counts `msg`, which passed validation but is not what the receiver expects (a
    /// stamp out of place: see `shell`'s stamp checks), as rejected, like an invalid one.
    pub fn reject_unexpected(&mut self, msg: &T, why: String) {
        let error = InvalidMessage::Unexpected {
            message: self.topic.message(),
            tick: msg.stamp().tick,
            why,
        };
        self.counters.received = self.counters.received.saturating_sub(1);
        self.reject(msg, error);
    }

    fn reject(&mut self, msg: &T, error: InvalidMessage) {
        self.counters.rejected = self.counters.rejected.saturating_add(1);
        if self.first_rejection.is_none() && !self.rejection_taken {
            self.first_rejection = Some(Rejection {
                topic: self.topic,
                tick: msg.stamp().tick,
                seq: msg.stamp().seq,
                error,
            });
        }
    }

    fn error(&self, what: &str, e: impl core::fmt::Debug) -> BusError {
        BusError::iceoryx(format!("{what} on {:?}", self.topic.service_name()), e)
    }
}

/// Something [`wait_any`] can sleep on: every [`Subscriber`]. Sealed.
pub trait Wakeable: sealed::Sealed {}

impl<T: Message> Wakeable for Subscriber<T> {}

mod sealed {
    use super::*;

    /// The listener and queue check behind [`Wakeable`](super::Wakeable).
    pub trait Sealed {
        fn listener(&self) -> &Listener<ipc::Service>;
        fn pending(&self) -> Result<bool, BusError>;
    }

    impl<T: Message> Sealed for Subscriber<T> {
        fn listener(&self) -> &Listener<ipc::Service> {
            &self.listener
        }
        fn pending(&self) -> Result<bool, BusError> {
            self.has_pending()
        }
    }
}

/// Most subscribers [`wait_any`] waits on at once.
pub const MAX_WAITED: usize = 8;

/// Sleeps until at least one of `subs` has a queued sample, or `timeout` passes.
/// `Ok(true)` = something is queued (then `try_recv` each), `Ok(false)` = timeout.
///
/// For node loops that wait on two topics at once, e.g. the sim waiting for the Command
/// of tick k or a RunControl Stop. Sleeps in one `ppoll(2)` on the subscribers' listener
/// sockets (what an iceoryx2 `WaitSet` does with epoll, without building an epoll set
/// per call), then drains the woken listeners. No busy spin, no allocation, and no
/// signal handler is installed. At most [`MAX_WAITED`] subscribers.
pub fn wait_any(subs: &[&dyn Wakeable], timeout: Duration) -> Result<bool, BusError> {
    let deadline = Instant::now() + timeout;
    let any_pending = || -> Result<bool, BusError> {
        for s in subs {
            if s.pending()? {
                return Ok(true);
            }
        }
        Ok(false)
    };
    // On the stack: a node waits on a few topics at most (no allocation per wait).
    let mut fds = [libc::pollfd {
        fd: -1,
        events: 0,
        revents: 0,
    }; MAX_WAITED];
    if subs.len() > MAX_WAITED {
        return Err(BusError::iceoryx(
            "wait_any",
            format!("{} subscribers, at most {MAX_WAITED}", subs.len()),
        ));
    }
    for (fd, s) in fds.iter_mut().zip(subs) {
        // SAFETY: the descriptor is only polled, never closed, and the listener
        // (borrowed through `subs`) outlives this call.
        *fd = libc::pollfd {
            fd: unsafe { s.listener().file_descriptor().native_handle() },
            events: libc::POLLIN,
            revents: 0,
        };
    }
    let fds = &mut fds[..subs.len()];
    loop {
        if any_pending()? {
            return Ok(true);
        }
        let left = deadline.saturating_duration_since(Instant::now());
        if left.is_zero() {
            return Ok(false);
        }
        let ts = libc::timespec {
            tv_sec: left.as_secs().min(i32::MAX as u64) as libc::time_t,
            tv_nsec: left.subsec_nanos() as libc::c_long,
        };
        // SAFETY: `fds` is a valid array of `fds.len()` pollfd structs, `ts` a valid
        // timespec, and a null signal mask means "keep the current mask".
        let n = unsafe {
            libc::ppoll(
                fds.as_mut_ptr(),
                fds.len() as libc::nfds_t,
                &ts,
                core::ptr::null(),
            )
        };
        if n < 0 {
            let e = std::io::Error::last_os_error();
            if e.kind() != std::io::ErrorKind::Interrupted {
                return Err(BusError::iceoryx("ppoll on listener sockets", e));
            }
        }
        for (fd, s) in fds.iter_mut().zip(subs) {
            if fd.revents != 0 {
                fd.revents = 0;
                s.listener()
                    .try_wait(|_| {})
                    .map_err(|e| BusError::iceoryx("draining a listener", e))?;
            }
        }
    }
}
