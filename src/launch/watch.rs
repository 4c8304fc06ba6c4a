//! The launcher's view of the bus: the run-control topic, the launcher's own heartbeat,
//! and what counts as a node breaking the protocol (another version, other message
//! layouts, an invalid message). The numbers are in `shell::protocol` and
//! `docs/protocol.md`.

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::time::{Duration, Instant};

use bus::{ControlKind, NodeId, RunControl, Subscriber};
use shell::protocol::{
    FINISH_GRACE, HEARTBEAT_PERIOD, PROTOCOL_VERSION, STOP_GRACE, StopReason, node_id, role_of,
};

use super::error::LaunchError;
use super::nodes::NODES;
use super::supervisor::Supervisor;

/// A node broke the protocol: which one (when it said), and how.
pub(super) struct Violation(Option<faults::Node>, String);

/// The launcher's view of the bus: run control only.
pub(super) struct Watch {
    pub(super) control_out: bus::Publisher<RunControl>,
    pub(super) control_in: Subscriber<RunControl>,
    pub(super) external: Vec<faults::Node>,
    pub(super) next_beat: Instant,
}

impl Watch {
    /// The one external node, when there is exactly one: whom a message without a valid
    /// sender is about (the built-in nodes send valid ones).
    pub(super) fn only_external(&self) -> Option<faults::Node> {
        match self.external.as_slice() {
            [only] => Some(*only),
            _ => None,
        }
    }

    /// How messages name `role`: "external controller" for one the user started.
    pub(super) fn label(&self, role: faults::Node) -> String {
        if self.external.contains(&role) {
            format!("external {}", role.name())
        } else {
            role.name().to_owned()
        }
    }

    pub(super) fn say(&mut self, kind: ControlKind, code: i32, value: u64) {
        let _ = self
            .control_out
            .send(RunControl::new(kind, NodeId::Launcher, code, value));
    }

    pub(super) fn stop(&mut self, reason: StopReason, about: Option<faults::Node>) {
        let about = about.map_or(0, |role| u64::from(node_id(role).code()));
        self.say(ControlKind::Stop, reason.code(), about);
    }

    /// The launcher's own heartbeat: nodes exit when it falls silent.
    pub(super) fn beat_if_due(&mut self) {
        if Instant::now() >= self.next_beat {
            self.say(ControlKind::Heartbeat, 0, 0);
            self.next_beat = Instant::now() + HEARTBEAT_PERIOD;
        }
    }

    /// Says Stop, gives the nodes [`STOP_GRACE`], kills the rest: the failure path.
    pub(super) fn fail(
        &mut self,
        supervisor: &mut Supervisor,
        reason: StopReason,
        role: Option<faults::Node>,
        node: String,
        how: String,
    ) -> anyhow::Error {
        self.stop(reason, role);
        supervisor.stop_all(STOP_GRACE);
        LaunchError::NodeDied { node, how }.into()
    }

    /// After the normal end's Stop: gives each external node until it has written its
    /// report (the path the launcher printed) or fallen silent (it exited without one),
    /// within [`FINISH_GRACE`].
    pub(super) fn await_external_reports(
        &mut self,
        reports: &BTreeMap<&'static str, PathBuf>,
        last_heard: &[(faults::Node, Instant)],
    ) {
        let deadline = Instant::now() + FINISH_GRACE;
        let mut heard: Vec<(faults::Node, Instant)> = last_heard.to_vec();
        let external = self.external.clone();
        let pending = |heard: &[(faults::Node, Instant)]| {
            external.iter().any(|role| {
                let written = reports.get(role.name()).is_some_and(|p| p.exists());
                let alive = heard
                    .iter()
                    .any(|(r, t)| r == role && t.elapsed() < 3 * HEARTBEAT_PERIOD);
                !written && alive
            })
        };
        while pending(&heard) && Instant::now() < deadline {
            while let Ok(Some(Ok(message))) = self.next() {
                if let Some(role) = message.node_id().ok().and_then(role_of)
                    && let Some((_, t)) = heard.iter_mut().find(|(r, _)| *r == role)
                {
                    *t = Instant::now();
                }
            }
            let _ = bus::wait_any(&[&self.control_in], Duration::from_millis(20));
        }
    }

    /// What arrived since the last call, or the failure that ends the run now: an
    /// interrupt, a child that exited (`exited`: how to say so), a message that breaks the
    /// protocol. A failure says Stop with `reason` first and kills what is left.
    pub(super) fn poll(
        &mut self,
        supervisor: &mut Supervisor,
        reason: StopReason,
        exited: &str,
    ) -> anyhow::Result<Vec<RunControl>> {
        if crate::interrupt::requested() {
            self.fail(
                supervisor,
                StopReason::Interrupted,
                None,
                "launcher".into(),
                "interrupted".into(),
            );
            return Err(LaunchError::Interrupted.into());
        }
        let ended = supervisor.poll();
        if let Some((name, exit)) = super::supervisor::culprit(&ended).cloned() {
            let role = NODES.into_iter().find(|r| r.name() == name);
            return Err(self.fail(supervisor, reason, role, name, format!("{exited} ({exit})")));
        }
        let mut messages = Vec::new();
        while let Some(message) = self.next()? {
            match message {
                Ok(message) => messages.push(message),
                Err(Violation(role, what)) => {
                    let role = role.or_else(|| self.only_external());
                    let name = role.map_or_else(|| "unknown".to_owned(), |r| self.label(r));
                    return Err(self.fail(supervisor, reason, role, name, what));
                }
            }
        }
        Ok(messages)
    }

    /// The next control message, and the first protocol violation it shows (an invalid
    /// message or a node speaking another protocol version).
    fn next(&mut self) -> anyhow::Result<Option<Result<RunControl, Violation>>> {
        if let Some(message) = self.control_in.try_recv()? {
            if message.control_kind() == Ok(ControlKind::Ready) {
                let role = message.node_id().ok().and_then(role_of);
                if message.code != PROTOCOL_VERSION as i32 {
                    return Ok(Some(Err(Violation(
                        role,
                        format!(
                            "speaks protocol version {} but this bikeloop speaks {PROTOCOL_VERSION} \
                         (update the node or bikeloop; docs/protocol.md)",
                            message.code
                        ),
                    ))));
                }
                if message.value != bus::layout_hash() {
                    return Ok(Some(Err(Violation(
                        role,
                        format!(
                            "was built for message layouts {:016x} but this bikeloop has {:016x} \
                         (`bikeloop bus schema` prints them; regenerate the node's message \
                         definitions)",
                            message.value,
                            bus::layout_hash()
                        ),
                    ))));
                }
            }
            return Ok(Some(Ok(message)));
        }
        if let Some(rejection) = self.control_in.take_first_rejection() {
            return Ok(Some(Err(Violation(
                None,
                format!(
                    "sent an invalid RunControl: {} (an outside node sends the id of the role \
                     it takes, 1 sim to 4 controller; docs/protocol.md)",
                    rejection.error
                ),
            ))));
        }
        Ok(None)
    }
}
