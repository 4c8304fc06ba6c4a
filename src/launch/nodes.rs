//! [`NODES`]: the nodes the launcher starts, in start order; the launcher and its watch
//! both go by it.

/// The nodes of a run, in start order.
pub const NODES: [faults::Node; 4] = [
    faults::Node::Planner,
    faults::Node::Controller,
    faults::Node::Estimator,
    faults::Node::Sim,
];
