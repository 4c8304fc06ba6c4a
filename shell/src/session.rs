//! [`Session`]: one node process's part in a run's protocol (`docs/protocol.md`): the
//! ready handshake, Start, the lockstep waits, heartbeats, Stop, and the process faults it
//! carries out on itself.
//!
//! Control traffic runs on a thread of its own with its own bus node and the node's one
//! `run_control` publisher (the topic admits one per node): it says Ready until Start,
//! then a Heartbeat every [`HEARTBEAT_PERIOD`], sends what the loop hands it (the sim's
//! Finished, Leaving), and watches the launcher's messages (Start, Stop, its heartbeats).
//! Start and Stop count only from the launcher; one claiming another sender is dropped
//! and counted. The node's loop never touches `run_control` on its hot
//! path: it only waits on its input topic and looks at the flags the thread sets. A
//! heartbeat means "the loop is alive": the thread beats only while the loop has made
//! progress since the last beat or is blocked waiting for input, so a loop stuck in its own
//! code (a hang fault, or a bug in an outside node) falls silent and the launcher names it.

use std::sync::atomic::{AtomicBool, AtomicI32, AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use anyhow::{Context, bail};
use bus::{Bus, ControlKind, Message, NodeId, RunControl, Subscriber, Topic, TopicCounters};
use runtime::fault::{FaultClock, ProcessFault};
use runtime::observer::Observer;

use crate::join::{wait_until, wait_until_live};
use crate::protocol::{
    HEARTBEAT_PERIOD, HUNG_AFTER, LOCKSTEP_TIMEOUT, PROTOCOL_VERSION, READY_PERIOD,
    STARTUP_TIMEOUT, StopReason, WAIT_SLICE, node_id,
};

/// What ended a wait.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Waited<T> {
    /// The awaited message (or event).
    Got(T),
    /// The launcher said Stop first.
    Stopped,
}

/// How long a lockstep wait looks for its input (yielding the core between looks) before
/// it sleeps on the listener. In lockstep the next input is usually a few microseconds
/// away, and a wake-up through iceoryx2's event socket costs about 10 us on this project's
/// 2-vCPU VM: spinning took the seed mission's multi-process loop from about 220 ms to
/// about 100 ms there. Real-time runs pay at most this much CPU per tick and node.
const SPIN_BEFORE_SLEEP: Duration = Duration::from_micros(50);
/// How many times a spinning wait looks for its input between two clock reads.
const SPIN_CHECKS_PER_CLOCK_READ: usize = 8;

/// How a session asks whether SIGINT or SIGTERM arrived: the signal's exit code, once one did.
type Interrupted = fn() -> Option<i32>;

/// No Stop seen yet (the flag's value).
const NO_STOP: i32 = i32::MIN;

/// The flags the control thread and the node's loop share.
struct Shared {
    /// The loop's inputs are attached: say Ready.
    ready: AtomicBool,
    /// The launcher said Start.
    started: AtomicBool,
    /// The launcher said Stop with this reason code ([`NO_STOP`]: not yet).
    stop: AtomicI32,
    /// The launcher fell silent.
    launcher_gone: AtomicBool,
    /// Messages the loop has taken so far.
    progress: AtomicU64,
    /// The loop is blocked waiting for input.
    waiting: AtomicBool,
    /// A hang fault: never beat again.
    hung: AtomicBool,
    /// The session is closing: the thread sends what is in `outbox`, then ends.
    shutdown: AtomicBool,
    /// Messages for the thread to send (the sim's Finished, Leaving).
    outbox: Mutex<Vec<RunControl>>,
    /// Messages in `outbox` the thread has sent.
    sent_from_outbox: AtomicU64,
    /// Set by the process when SIGINT or SIGTERM arrived (see [`Session::with_interrupt`]).
    interrupt: Mutex<Option<Interrupted>>,
    /// The thread's `run_control` counters, at its last look.
    control_counters: Mutex<TopicCounters>,
}

/// One node's session in a run.
pub struct Session {
    bus: Bus,
    id: NodeId,
    shared: Arc<Shared>,
    control: Option<JoinHandle<anyhow::Result<()>>>,
    clock: Option<FaultClock>,
    queued: u64,
}

impl Session {
    /// Joins run `run_id` as `role`: waits until the run is live (a node started by hand
    /// may come before its launcher), opens the run's bus and starts the control thread
    /// (which says nothing until [`Session::handshake`] has attached the inputs).
    pub fn join(run_id: &str, role: faults::Node) -> anyhow::Result<Self> {
        let id = node_id(role);
        wait_until_live(run_id, id)?;
        let bus = Bus::open(run_id, id.name())
            .with_context(|| format!("opening the bus of run {run_id}"))?;
        wait_until(STARTUP_TIMEOUT, || bus.run_services_exist())
            .then_some(())
            .with_context(|| {
                format!("run {run_id} is live but its launcher created no services")
            })?;
        let shared = Arc::new(Shared {
            ready: AtomicBool::new(false),
            started: AtomicBool::new(false),
            stop: AtomicI32::new(NO_STOP),
            launcher_gone: AtomicBool::new(false),
            progress: AtomicU64::new(0),
            waiting: AtomicBool::new(false),
            hung: AtomicBool::new(false),
            shutdown: AtomicBool::new(false),
            outbox: Mutex::new(Vec::new()),
            sent_from_outbox: AtomicU64::new(0),
            interrupt: Mutex::new(None),
            control_counters: Mutex::new(TopicCounters::default()),
        });
        let control = {
            let (run_id, shared) = (run_id.to_owned(), Arc::clone(&shared));
            std::thread::Builder::new()
                .name(format!("{}-control", id.name()))
                .spawn(move || control_thread(&run_id, id, &shared))
                .context("starting the control thread")?
        };
        Ok(Self {
            bus,
            id,
            shared,
            control: Some(control),
            clock: None,
            queued: 0,
        })
    }

    /// Treats SIGINT/SIGTERM as a local Stop: `interrupted` returns the signal's exit code
    /// (130, 143) once one arrived (the process's own flag; this crate installs no
    /// handler). The node's loop then ends as on Stop, writes its report and leaves.
    pub fn with_interrupt(self, interrupted: Interrupted) -> Self {
        if let Ok(mut slot) = self.shared.interrupt.lock() {
            *slot = Some(interrupted);
        }
        self
    }

    /// Carries out the process faults of `scenario` for this node (`kill`, `hang`) as its
    /// sim time passes ([`Session::advance`]).
    pub fn with_faults(mut self, scenario: &runtime::scenario::Scenario) -> Self {
        let role = crate::protocol::role_of(self.id);
        self.clock = role.map(|role| FaultClock::new(scenario, role));
        self
    }

    /// The run's bus, to open this node's ports on.
    pub fn bus(&self) -> &Bus {
        &self.bus
    }

    /// This node's wire id.
    pub fn id(&self) -> NodeId {
        self.id
    }

    /// Waits until every input topic has a publisher (and attaches to it), then says Ready
    /// until the launcher says Start. `serve` runs between the polls (the planner serves
    /// its latched path to late subscribers there).
    pub fn handshake(
        &self,
        inputs: &mut [&mut dyn Attach],
        serve: &mut dyn FnMut() -> anyhow::Result<()>,
    ) -> anyhow::Result<Waited<()>> {
        tracing::debug!(
            node = self.id.name(),
            "handshake: waiting for the inputs' publishers"
        );
        for input in inputs.iter_mut() {
            loop {
                if let Waited::Stopped = self.check()? {
                    return Ok(Waited::Stopped);
                }
                serve()?;
                if input.wait_for_publisher(Duration::from_millis(20))? {
                    break;
                }
            }
        }
        tracing::debug!(node = self.id.name(), "handshake: inputs attached, Ready");
        self.shared.ready.store(true, Ordering::SeqCst);
        loop {
            if let Waited::Stopped = self.check()? {
                return Ok(Waited::Stopped);
            }
            if self.shared.started.load(Ordering::SeqCst) {
                tracing::info!(node = self.id.name(), "started");
                return Ok(Waited::Got(()));
            }
            serve()?;
            std::thread::sleep(Duration::from_millis(2));
        }
    }

    /// The next message on `input` that `accept`s, while watching for Stop. `accept` says
    /// `Ok(true)` to take a message, `Ok(false)` to pass over it (e.g. a latched path of
    /// another version), `Err(why)` to reject it as unexpected (a stamp out of place): it
    /// is counted as rejected and the first one is logged. Fails after
    /// [`LOCKSTEP_TIMEOUT`] without one, naming `what` and `from`.
    pub fn wait_for<T: Message>(
        &self,
        input: &mut Subscriber<T>,
        what: &str,
        from: &str,
        mut accept: impl FnMut(&T) -> Result<bool, String>,
    ) -> anyhow::Result<Waited<T>> {
        // The lockstep's common case: it is already there, no clock read, no syscall.
        if let Some(message) = take(input, &mut accept)? {
            self.shared.progress.fetch_add(1, Ordering::Relaxed);
            return Ok(Waited::Got(message));
        }
        // In lockstep the next input is usually microseconds away: look again for a while
        // (SPIN_BEFORE_SLEEP), yielding the core each time, before sleeping.
        let spinning = Instant::now();
        while spinning.elapsed() < SPIN_BEFORE_SLEEP {
            for _ in 0..SPIN_CHECKS_PER_CLOCK_READ {
                std::thread::yield_now();
                if let Some(message) = take(input, &mut accept)? {
                    self.shared.progress.fetch_add(1, Ordering::Relaxed);
                    return Ok(Waited::Got(message));
                }
            }
        }
        self.shared.waiting.store(true, Ordering::SeqCst);
        let waited = self.wait_slowly(input, what, from, &mut accept);
        self.shared.waiting.store(false, Ordering::SeqCst);
        self.shared.progress.fetch_add(1, Ordering::Relaxed);
        waited
    }

    fn wait_slowly<T: Message>(
        &self,
        input: &mut Subscriber<T>,
        what: &str,
        from: &str,
        accept: &mut impl FnMut(&T) -> Result<bool, String>,
    ) -> anyhow::Result<Waited<T>> {
        let deadline = Instant::now() + LOCKSTEP_TIMEOUT;
        loop {
            if let Waited::Stopped = self.check()? {
                return Ok(Waited::Stopped);
            }
            bus::wait_any(&[&*input], WAIT_SLICE)?;
            if let Some(message) = take(input, accept)? {
                return Ok(Waited::Got(message));
            }
            warn_first_rejection(self.id, what, input);
            if Instant::now() > deadline {
                bail!(
                    "no {what} from the {from} for {LOCKSTEP_TIMEOUT:?} (the {from} stopped \
                     answering the lockstep)"
                );
            }
        }
    }

    /// Blocks until one of `inputs` has a message or the launcher says Stop, without a
    /// deadline (an idle node: the planner between re-plans), calling `serve` every
    /// [`WAIT_SLICE`]. The caller drains the inputs.
    pub fn wait_idle(
        &self,
        inputs: &[&dyn bus::Wakeable],
        serve: &mut dyn FnMut() -> anyhow::Result<()>,
    ) -> anyhow::Result<Waited<()>> {
        self.shared.waiting.store(true, Ordering::SeqCst);
        let waited = loop {
            match self.check() {
                Ok(Waited::Stopped) => break Ok(Waited::Stopped),
                Err(err) => break Err(err),
                Ok(Waited::Got(())) => {}
            }
            if let Err(err) = serve() {
                break Err(err);
            }
            match bus::wait_any(inputs, WAIT_SLICE) {
                Ok(true) => break Ok(Waited::Got(())),
                Ok(false) => {}
                Err(err) => break Err(err.into()),
            }
        };
        self.shared.waiting.store(false, Ordering::SeqCst);
        self.shared.progress.fetch_add(1, Ordering::Relaxed);
        waited
    }

    /// True when the schedule has a process fault for this node: then even an idle node
    /// must follow the sim's clock (the planner subscribes to the odometry for it).
    pub fn has_process_faults(&self) -> bool {
        self.clock.as_ref().is_some_and(FaultClock::is_armed)
    }

    /// The loop took a step without waiting for an input (the real-time sim): the node
    /// is alive.
    pub fn stepped(&self) {
        self.shared.progress.fetch_add(1, Ordering::Relaxed);
    }

    /// The launcher said Stop, or the process was interrupted (or the launcher is gone:
    /// an error).
    pub fn check(&self) -> anyhow::Result<Waited<()>> {
        if let Some(code) = self.interrupted() {
            let _ = self.shared.stop.compare_exchange(
                NO_STOP,
                StopReason::Interrupted.code(),
                Ordering::SeqCst,
                Ordering::SeqCst,
            );
            tracing::debug!(node = self.id.name(), code, "interrupted");
            return Ok(Waited::Stopped);
        }
        if self.shared.launcher_gone.load(Ordering::SeqCst) {
            bail!(
                "the launcher fell silent (nothing from it for {HUNG_AFTER:?}, or none within \
                 {STARTUP_TIMEOUT:?} of joining): is `bikeloop run` still running?"
            );
        }
        if self.shared.stop.load(Ordering::SeqCst) != NO_STOP {
            return Ok(Waited::Stopped);
        }
        Ok(Waited::Got(()))
    }

    /// Why the launcher said Stop, once it did (`Interrupted` also after SIGINT/SIGTERM).
    pub fn stop_reason(&self) -> Option<StopReason> {
        StopReason::from_code(self.shared.stop.load(Ordering::SeqCst))
    }

    /// The exit code of the signal that interrupted this process (130 SIGINT, 143
    /// SIGTERM), if one did.
    pub fn interrupted(&self) -> Option<i32> {
        let check = self.shared.interrupt.lock().ok().and_then(|slot| *slot);
        check.and_then(|interrupted| interrupted())
    }

    /// The `run_control` counters of this node (its control thread's port): what it
    /// received, and what it rejected (invalid, or Start/Stop not from the launcher).
    pub fn control_counters(&self) -> TopicCounters {
        self.shared
            .control_counters
            .lock()
            .map(|c| *c)
            .unwrap_or_default()
    }

    /// Says Leaving with `code` (the exit code this process is about to exit with), so
    /// the launcher can say how the node ended; sent when the session is dropped.
    pub fn leave(&mut self, code: i32) {
        self.post(RunControl::new(ControlKind::Leaving, self.id, code, 0));
    }

    /// Hands `message` to the control thread; returns how many messages were posted.
    fn post(&mut self, message: RunControl) -> u64 {
        if let Ok(mut outbox) = self.shared.outbox.lock() {
            outbox.push(message);
        }
        self.queued += 1;
        self.queued
    }

    /// The sim ends the run: says Finished (the end reason's code, the trajectory hash),
    /// then waits up to `linger` for the launcher's Stop, so nobody misses its last
    /// messages.
    pub fn finish_run(
        &mut self,
        stamp: bus::Stamp,
        end_code: i32,
        trajectory_hash: u64,
        linger: Duration,
    ) -> anyhow::Result<()> {
        let mut message =
            RunControl::new(ControlKind::Finished, self.id, end_code, trajectory_hash);
        message.stamp = stamp;
        let posted = self.post(message);
        let deadline = Instant::now() + linger;
        while self.shared.sent_from_outbox.load(Ordering::SeqCst) < posted
            && Instant::now() < deadline
            && self.control.as_ref().is_some_and(|c| !c.is_finished())
        {
            std::thread::sleep(Duration::from_micros(200));
        }
        self.shared.waiting.store(true, Ordering::SeqCst);
        while Instant::now() < deadline {
            if let Waited::Stopped = self.check()? {
                break;
            }
            std::thread::sleep(Duration::from_millis(2));
        }
        self.shared.waiting.store(false, Ordering::SeqCst);
        Ok(())
    }

    /// This node's sim time moves on to `time_s`: carries out the process fault due now,
    /// if any. `kill` dies by SIGKILL (no report, as a crash would); `hang` stops answering
    /// for good (no messages, no heartbeats: in lockstep the whole run waits and the
    /// launcher's watchdog ends it). Both first let `observer` write out what it holds: the
    /// fault stands for a crash or a stuck node, but the recording should still show the
    /// node up to its end (a real crash loses what the recorder buffered).
    pub fn advance(&mut self, time_s: f64, observer: &mut dyn Observer) {
        let Some(fault) = self.clock.as_mut().and_then(|c| c.advance(time_s)) else {
            return;
        };
        let node = self.id.name();
        if let Err(err) = observer.flush_now() {
            tracing::warn!(
                node,
                "cannot write out the recording before the fault: {err:#}"
            );
        }
        match fault {
            ProcessFault::Kill => {
                tracing::warn!(node, "fault injected: kill (SIGKILL to myself)");
                // SAFETY: raise has no memory-safety preconditions; SIGKILL cannot be caught.
                unsafe {
                    libc::raise(libc::SIGKILL);
                }
            }
            ProcessFault::Hang => {
                tracing::warn!(
                    node,
                    "fault injected: hang (no more messages or heartbeats)"
                );
                self.shared.hung.store(true, Ordering::SeqCst);
                loop {
                    std::thread::sleep(Duration::from_secs(1));
                }
            }
        }
    }
}

impl Drop for Session {
    fn drop(&mut self) {
        self.shared.shutdown.store(true, Ordering::SeqCst);
        if let Some(control) = self.control.take() {
            let _ = control.join();
        }
    }
}

/// The next message on `input` that `accept`s, without waiting; rejected ones are
/// counted on `input`.
fn take<T: Message>(
    input: &mut Subscriber<T>,
    accept: &mut impl FnMut(&T) -> Result<bool, String>,
) -> anyhow::Result<Option<T>> {
    while let Some(message) = input.try_recv()? {
        match accept(&message) {
            Ok(true) => return Ok(Some(message)),
            Ok(false) => {}
            Err(why) => input.reject_unexpected(&message, why),
        }
    }
    Ok(None)
}

/// Logs the first message `input` rejected (invalid, or unexpected), once.
pub(crate) fn warn_first_rejection<T: Message>(id: NodeId, what: &str, input: &mut Subscriber<T>) {
    if let Some(rejection) = input.take_first_rejection() {
        tracing::warn!(
            node = id.name(),
            "rejected a {what}: {} (further ones are counted)",
            rejection.error
        );
    }
}

/// The control thread: Ready until Start, heartbeats while the loop lives, and the
/// launcher's Start, Stop and liveness into the shared flags.
fn control_thread(run_id: &str, id: NodeId, shared: &Shared) -> anyhow::Result<()> {
    let bus = Bus::open(run_id, &format!("{}-control", id.name()))?;
    let mut control_in = bus.subscriber::<RunControl>(Topic::RunControl)?;
    let mut control_out = bus.publisher::<RunControl>(Topic::RunControl)?;
    let joined = Instant::now();
    let mut launcher_heard: Option<Instant> = None;
    let (mut next_ready, mut next_beat) = (Instant::now(), Instant::now());
    let mut last_progress = u64::MAX;
    let mut sent = 0u64;
    loop {
        // What the loop handed over goes out first, also in the last round.
        let pending: Vec<RunControl> = shared
            .outbox
            .lock()
            .map(|mut outbox| std::mem::take(&mut *outbox))
            .unwrap_or_default();
        for message in pending {
            control_out.send(message)?;
            sent += 1;
            shared.sent_from_outbox.store(sent, Ordering::SeqCst);
        }
        if shared.shutdown.load(Ordering::SeqCst) {
            break;
        }
        while let Some(message) = control_in.try_recv()? {
            let kind = message.control_kind();
            let from_launcher = message.node_id() == Ok(NodeId::Launcher);
            if matches!(kind, Ok(ControlKind::Start | ControlKind::Stop)) && !from_launcher {
                control_in.reject_unexpected(
                    &message,
                    "only the launcher says Start and Stop".to_owned(),
                );
                continue;
            }
            if !from_launcher {
                continue;
            }
            launcher_heard = Some(Instant::now());
            match kind {
                Ok(ControlKind::Start) => shared.started.store(true, Ordering::SeqCst),
                Ok(ControlKind::Stop) => {
                    let _ = shared.stop.compare_exchange(
                        NO_STOP,
                        message.code,
                        Ordering::SeqCst,
                        Ordering::SeqCst,
                    );
                }
                _ => {}
            }
        }
        warn_first_rejection(id, "run_control message", &mut control_in);
        if let Ok(mut counters) = shared.control_counters.lock() {
            *counters = control_in.counters();
        }
        let silent = match launcher_heard {
            Some(heard) => heard.elapsed() > HUNG_AFTER,
            None => joined.elapsed() > STARTUP_TIMEOUT,
        };
        if silent {
            shared.launcher_gone.store(true, Ordering::SeqCst);
        }
        let now = Instant::now();
        if !shared.hung.load(Ordering::SeqCst) && shared.ready.load(Ordering::SeqCst) {
            if !shared.started.load(Ordering::SeqCst) {
                if now >= next_ready {
                    let ready = RunControl::new(
                        ControlKind::Ready,
                        id,
                        PROTOCOL_VERSION as i32,
                        bus::layout_hash(),
                    );
                    control_out.send(ready)?;
                    next_ready = now + READY_PERIOD;
                }
            } else if now >= next_beat {
                let progress = shared.progress.load(Ordering::Relaxed);
                if progress != last_progress || shared.waiting.load(Ordering::SeqCst) {
                    control_out.send(RunControl::new(ControlKind::Heartbeat, id, 0, progress))?;
                }
                last_progress = progress;
                next_beat = now + HEARTBEAT_PERIOD;
            }
        }
        bus::wait_any(&[&control_in], CONTROL_POLL)?;
    }
    Ok(())
}

/// How long the control thread sleeps between looks at its flags and its input.
const CONTROL_POLL: Duration = Duration::from_millis(5);

/// The startup side of a subscriber, type-erased for the handshake.
pub trait Attach {
    /// True once the topic has a publisher (and this subscriber is attached to it).
    fn wait_for_publisher(&mut self, timeout: Duration) -> anyhow::Result<bool>;
}

impl<T: Message> Attach for Subscriber<T> {
    fn wait_for_publisher(&mut self, timeout: Duration) -> anyhow::Result<bool> {
        Ok(Subscriber::wait_for_publisher(self, timeout)?)
    }
}
