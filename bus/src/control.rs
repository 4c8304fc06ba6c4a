//! The codes a [`RunControl`] carries: [`ControlKind`] (what it says) and [`NodeId`] (who
//! says it), with checked decoding, and the message's constructors.

use crate::messages::{RunControl, Stamp};
use crate::validate::InvalidMessage;

crate::code_enum! {
    /// What a [`RunControl`] message says.
    pub enum ControlKind: u32 {
        /// A node has created all its ports and is ready for tick 0.
        Ready = 1 "Ready",
        /// The launcher starts the run (all nodes were ready).
        Start = 2 "Start",
        /// Stop now and exit cleanly (`code` may carry a reason).
        Stop = 3 "Stop",
        /// Liveness beat (`value` = a counter).
        Heartbeat = 4 "Heartbeat",
        /// The sim ended the run (`code` = the end reason, `value` = the trajectory hash).
        Finished = 5 "Finished",
        /// A node is about to exit (`code` = the exit code it exits with: 0 after Stop,
        /// 130 on SIGINT, 143 on SIGTERM, else its failure), so that the launcher can say
        /// how it left instead of waiting for its heartbeats to stop.
        Leaving = 6 "Leaving",
    }
}

crate::code_enum! {
    /// Which process a [`RunControl`] message comes from (or is about); its name is the
    /// node's name, as in node names and logs.
    pub enum NodeId: u32 {
        /// The supervising `bikeloop run` process.
        Launcher = 0 "launcher",
        /// The simulator.
        Sim = 1 "sim",
        /// The estimator.
        Estimator = 2 "estimator",
        /// The planner.
        Planner = 3 "planner",
        /// The controller.
        Controller = 4 "controller",
    }
}

impl TryFrom<u32> for ControlKind {
    type Error = InvalidMessage;
    fn try_from(code: u32) -> Result<Self, InvalidMessage> {
        Self::from_code(code).ok_or_else(|| unknown_code("kind", code, Self::codes()))
    }
}

impl TryFrom<u32> for NodeId {
    type Error = InvalidMessage;
    fn try_from(code: u32) -> Result<Self, InvalidMessage> {
        Self::from_code(code).ok_or_else(|| unknown_code("node", code, Self::codes()))
    }
}

fn unknown_code(field: &str, code: u32, allowed: &'static str) -> InvalidMessage {
    InvalidMessage::UnknownCode {
        message: "RunControl",
        field: field.to_owned(),
        value: i64::from(code),
        allowed,
    }
}

impl RunControl {
    /// A control message with a zero stamp (set `stamp` if the tick matters).
    pub const fn new(kind: ControlKind, node: NodeId, code: i32, value: u64) -> Self {
        Self {
            stamp: Stamp::zeroed(),
            kind: kind.code(),
            node: node.code(),
            code,
            _pad: 0,
            value,
        }
    }

    /// The decoded [`ControlKind`]; unknown codes are an [`InvalidMessage`].
    pub fn control_kind(&self) -> Result<ControlKind, InvalidMessage> {
        ControlKind::try_from(self.kind)
    }

    /// The decoded [`NodeId`]; unknown codes are an [`InvalidMessage`].
    pub fn node_id(&self) -> Result<NodeId, InvalidMessage> {
        NodeId::try_from(self.node)
    }

    /// All fields zero (kind 0 is not a valid kind: fill it in).
    pub const fn zeroed() -> Self {
        Self {
            stamp: Stamp::zeroed(),
            kind: 0,
            node: 0,
            code: 0,
            _pad: 0,
            value: 0,
        }
    }
}
