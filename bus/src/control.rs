//! The codes a [`RunControl`] carries: [`ControlKind`] (what it says) and [`NodeId`] (who
//! says it), with checked decoding, and the message's constructors.

use crate::messages::{RunControl, Stamp};
use crate::validate::InvalidMessage;

/// What a [`RunControl`] message says.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[repr(u32)]
pub enum ControlKind {
    /// A node has created all its ports and is ready for tick 0.
    Ready = 1,
    /// The launcher starts the run (all nodes were ready).
    Start = 2,
    /// Stop now and exit cleanly (`code` may carry a reason).
    Stop = 3,
    /// Liveness beat (`value` = a counter).
    Heartbeat = 4,
    /// The sim ended the run (`code` = the end reason, `value` = the trajectory hash).
    Finished = 5,
}

/// Which process a [`RunControl`] message comes from (or is about).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[repr(u32)]
pub enum NodeId {
    /// The supervising `bikeloop run` process.
    Launcher = 0,
    /// The simulator.
    Sim = 1,
    /// The estimator.
    Estimator = 2,
    /// The planner.
    Planner = 3,
    /// The controller.
    Controller = 4,
}

impl ControlKind {
    /// Every kind, in code order.
    pub const ALL: [ControlKind; 5] = [
        ControlKind::Ready,
        ControlKind::Start,
        ControlKind::Stop,
        ControlKind::Heartbeat,
        ControlKind::Finished,
    ];

    /// The wire code.
    pub const fn code(self) -> u32 {
        self as u32
    }

    /// The kind of a wire code, `None` if unknown.
    pub fn from_code(code: u32) -> Option<Self> {
        Self::ALL.into_iter().find(|k| k.code() == code)
    }
}

impl NodeId {
    /// Every node id, in code order.
    pub const ALL: [NodeId; 5] = [
        NodeId::Launcher,
        NodeId::Sim,
        NodeId::Estimator,
        NodeId::Planner,
        NodeId::Controller,
    ];

    /// The wire code.
    pub const fn code(self) -> u32 {
        self as u32
    }

    /// The node of a wire code, `None` if unknown.
    pub fn from_code(code: u32) -> Option<Self> {
        Self::ALL.into_iter().find(|n| n.code() == code)
    }

    /// Lower-case name, as used for node names and logs (`"sim"`, `"estimator"`, ...).
    pub const fn name(self) -> &'static str {
        match self {
            NodeId::Launcher => "launcher",
            NodeId::Sim => "sim",
            NodeId::Estimator => "estimator",
            NodeId::Planner => "planner",
            NodeId::Controller => "controller",
        }
    }
}

impl TryFrom<u32> for ControlKind {
    type Error = InvalidMessage;
    fn try_from(code: u32) -> Result<Self, InvalidMessage> {
        Self::from_code(code).ok_or_else(|| unknown_code("kind", code, CONTROL_KINDS))
    }
}

impl TryFrom<u32> for NodeId {
    type Error = InvalidMessage;
    fn try_from(code: u32) -> Result<Self, InvalidMessage> {
        Self::from_code(code).ok_or_else(|| unknown_code("node", code, NODE_IDS))
    }
}

const CONTROL_KINDS: &str = "1 Ready, 2 Start, 3 Stop, 4 Heartbeat, 5 Finished";
const NODE_IDS: &str = "0 Launcher, 1 Sim, 2 Estimator, 3 Planner, 4 Controller";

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
