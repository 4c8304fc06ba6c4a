//! The launcher's view of a run while it lasts: the run-control topic, its own heartbeat,
//! and the signs that a node failed ([`Failure`]): a child that ended, a node that said
//! Leaving, an outside node whose bus node is gone, a node that fell silent, one that
//! speaks another protocol. What is not a failure is counted: an invalid control message,
//! or one whose sender may not send it (Finished from anyone but the sim), is dropped and
//! counted on the launcher's `run_control` port, never fatal. The numbers are in
//! `shell::protocol` and `docs/protocol.md`.

use std::path::Path;
use std::time::{Duration, Instant};

use bus::{ControlKind, NodeId, RunControl, Subscriber};
use shell::protocol::{
    HEARTBEAT_PERIOD, HUNG_AFTER, PROTOCOL_VERSION, StopReason, node_id, role_of,
};

use super::spawn::{NodePlan, Taker, tail};
use super::supervisor::{ChildExit, Supervisor, culprit};

/// How often the launcher looks for the bus nodes of outside nodes it did not start.
const EXTERNAL_LOOK_PERIOD: Duration = Duration::from_millis(250);
/// Lines of a failed program's log the launcher prints.
const TAIL_LINES: usize = 15;

/// Why the run must stop now.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct Failure {
    /// The Stop reason to send.
    pub(super) reason: StopReason,
    /// The role it is about (`None`: the launcher itself, when interrupted).
    pub(super) role: Option<faults::Node>,
    /// How messages name the node.
    pub(super) node: String,
    /// What happened to it, in a few words.
    pub(super) what: String,
    /// The end of its log, when it is a program of yours that wrote one.
    pub(super) log_tail: Option<String>,
}

impl Failure {
    /// The launcher was interrupted (SIGINT or SIGTERM).
    pub(super) fn interrupted() -> Self {
        Self {
            reason: StopReason::Interrupted,
            role: None,
            node: "launcher".to_owned(),
            what: "interrupted".to_owned(),
            log_tail: None,
        }
    }
}

/// The launcher's view of the bus: run control only.
pub(super) struct Watch<'a> {
    pub(super) control_out: bus::Publisher<RunControl>,
    pub(super) control_in: Subscriber<RunControl>,
    pub(super) plans: &'a [NodePlan],
    pub(super) out_dir: &'a Path,
    pub(super) run_id: &'a str,
    next_beat: Instant,
    next_external_look: Instant,
    /// The roles whose bus node has been seen alive, or that were heard.
    seen_external: Vec<faults::Node>,
    /// When each role was last heard on run control.
    pub(super) last_heard: Vec<(faults::Node, Instant)>,
    /// Why the first control message the launcher dropped was dropped.
    pub(super) first_dropped: Option<String>,
}

impl<'a> Watch<'a> {
    /// The watch of a run whose roles are `plans`.
    pub(super) fn new(
        control_out: bus::Publisher<RunControl>,
        control_in: Subscriber<RunControl>,
        plans: &'a [NodePlan],
        out_dir: &'a Path,
        run_id: &'a str,
    ) -> Self {
        Self {
            control_out,
            control_in,
            plans,
            out_dir,
            run_id,
            next_beat: Instant::now(),
            next_external_look: Instant::now(),
            seen_external: Vec::new(),
            last_heard: plans.iter().map(|p| (p.role, Instant::now())).collect(),
            first_dropped: None,
        }
    }

    /// The plan of `role`.
    pub(super) fn plan(&self, role: faults::Node) -> Option<&NodePlan> {
        self.plans.iter().find(|p| p.role == role)
    }

    /// How messages name `role`.
    pub(super) fn label(&self, role: faults::Node) -> String {
        self.plan(role)
            .map_or_else(|| role.name().to_owned(), NodePlan::label)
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

    /// What arrived since the last call, or the failure that ends the run now: an
    /// interrupt, a child that ended (`during`: "during startup" or empty), a node that
    /// left or whose bus node is gone, a Ready of another protocol.
    pub(super) fn poll(
        &mut self,
        supervisor: &mut Supervisor,
        reason: StopReason,
        during: &str,
    ) -> Result<Vec<RunControl>, Failure> {
        if crate::interrupt::requested() {
            return Err(Failure::interrupted());
        }
        let ended = supervisor.poll();
        if let Some(first) = culprit(&ended) {
            let role = self
                .plans
                .iter()
                .map(|p| p.role)
                .find(|r| r.name() == first.name);
            let how = match first.exit {
                ChildExit::Signal(_) => format!("was killed ({})", first.exit),
                _ => format!("exited ({})", first.exit),
            };
            return Err(self.failure(reason, role, format!("{how}{during}")));
        }
        let mut messages = Vec::new();
        while let Some(message) = self.control_in.try_recv().map_err(|err| Failure {
            reason,
            role: None,
            node: "launcher".to_owned(),
            what: format!("cannot read run control: {err}"),
            log_tail: None,
        })? {
            if message.node_id() == Ok(NodeId::Launcher) {
                // Its own Start, Stop and heartbeats (nobody else has a publisher here).
                continue;
            }
            let role = message.node_id().ok().and_then(role_of);
            if let Some(role) = role
                && let Some((_, heard)) = self.last_heard.iter_mut().find(|(r, _)| *r == role)
            {
                *heard = Instant::now();
                if !self.seen_external.contains(&role) {
                    // Heard on the bus: it has a bus node, which must stay.
                    self.seen_external.push(role);
                }
            }
            match message.control_kind() {
                Ok(ControlKind::Ready) => self.check_ready(&message, role, reason)?,
                Ok(ControlKind::Leaving) => {
                    return Err(self.failure(
                        reason,
                        role,
                        format!("left the run ({}){during}", leaving(message.code)),
                    ));
                }
                Ok(ControlKind::Finished) if role != Some(faults::Node::Sim) => {
                    self.control_in
                        .reject_unexpected(&message, "only the sim says Finished".to_owned());
                    continue;
                }
                Ok(ControlKind::Start | ControlKind::Stop) => {
                    self.control_in.reject_unexpected(
                        &message,
                        "only the launcher says Start and Stop".to_owned(),
                    );
                    continue;
                }
                _ => {}
            }
            messages.push(message);
        }
        if let Some(rejection) = self.control_in.take_first_rejection() {
            tracing::warn!(
                "the launcher dropped a run_control message: {} (further ones are counted in \
                 summary.json)",
                rejection.error
            );
            self.first_dropped = Some(rejection.error.to_string());
        }
        self.look_for_gone_externals(reason, during)?;
        Ok(messages)
    }

    /// The first role (in start order) that has been silent for longer than
    /// [`HUNG_AFTER`].
    pub(super) fn hung(&self) -> Option<faults::Node> {
        self.last_heard
            .iter()
            .find(|(_, t)| t.elapsed() > HUNG_AFTER)
            .map(|(role, _)| *role)
    }

    /// "the last lines of LOG:" and them, for a node whose output goes to a log of its own
    /// (a program of yours); `None` for the others. Taken again once the nodes have ended,
    /// so that what a dying program wrote last is in it.
    pub(super) fn log_tail(&self, role: Option<faults::Node>) -> Option<String> {
        let log = role.and_then(|r| self.plan(r))?.log(self.out_dir)?;
        tail(&log, TAIL_LINES).map(|lines| format!("the last lines of {}:\n{lines}", log.display()))
    }

    /// The failure of `role` (`None`: no valid sender named) with `what`.
    pub(super) fn failure(
        &self,
        reason: StopReason,
        role: Option<faults::Node>,
        what: String,
    ) -> Failure {
        let node = role.map_or_else(|| "a node".to_owned(), |r| self.label(r));
        let log_tail = self.log_tail(role);
        Failure {
            reason,
            role,
            node,
            what,
            log_tail,
        }
    }

    /// A Ready is refused when it speaks another protocol version or other layouts.
    fn check_ready(
        &self,
        message: &RunControl,
        role: Option<faults::Node>,
        reason: StopReason,
    ) -> Result<(), Failure> {
        if message.code != PROTOCOL_VERSION as i32 {
            return Err(self.failure(
                reason,
                role,
                format!(
                    "speaks protocol version {} but this bikeloop speaks {PROTOCOL_VERSION} \
                     (update the node or bikeloop; docs/protocol.md)",
                    message.code
                ),
            ));
        }
        if message.value != bus::layout_hash() {
            return Err(self.failure(
                reason,
                role,
                format!(
                    "was built for message layouts {:016x} but this bikeloop has {:016x} \
                     (`bikeloop bus schema` prints them; regenerate the node's message \
                     definitions)",
                    message.value,
                    bus::layout_hash()
                ),
            ));
        }
        Ok(())
    }

    /// An outside node the launcher did not start: its bus node, once seen, must stay
    /// (a process that exits without Leaving is noticed here, not 3 s later as hung).
    fn look_for_gone_externals(&mut self, reason: StopReason, during: &str) -> Result<(), Failure> {
        if Instant::now() < self.next_external_look {
            return Ok(());
        }
        self.next_external_look = Instant::now() + EXTERNAL_LOOK_PERIOD;
        let externals: Vec<faults::Node> = self
            .plans
            .iter()
            .filter(|p| p.taker == Taker::External)
            .map(|p| p.role)
            .collect();
        if externals.is_empty() {
            return Ok(());
        }
        let alive = bus::alive_nodes(self.run_id).unwrap_or_default();
        for role in externals {
            let present = alive.iter().any(|(name, _)| name == role.name());
            if present && !self.seen_external.contains(&role) {
                self.seen_external.push(role);
            } else if !present && self.seen_external.contains(&role) {
                return Err(self.failure(
                    reason,
                    Some(role),
                    format!("exited without saying Leaving (its bus node is gone){during}"),
                ));
            }
        }
        Ok(())
    }
}

/// What a Leaving's code says: the exit code the node is about to exit with.
pub(super) fn leaving(code: i32) -> String {
    match code {
        0 => "it ended on its own before the run's end".to_owned(),
        130 => "interrupted: SIGINT".to_owned(),
        143 => "terminated: SIGTERM".to_owned(),
        code => format!("it failed and exits with code {code}"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn leaving_codes_say_why() {
        assert!(leaving(130).contains("SIGINT"));
        assert!(leaving(143).contains("SIGTERM"));
        assert!(leaving(1).contains("code 1"));
        assert!(leaving(0).contains("before the run's end"));
    }
}
