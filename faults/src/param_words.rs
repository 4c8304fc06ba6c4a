//! The enumerated parameter types, each a closed set of kebab-case words: [`Axle`],
//! [`Sensor`], [`BusTopic`], [`Node`], and the `Word` impls through which the parameter
//! reader ([`crate::params`]) parses and lists them.
//!
//! Which kinds take which word is the kind table's ([`crate::fault_kind`]).

use crate::params::Word;

/// An axle of the bicycle robot.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Axle {
    /// The steered front axle.
    Front,
    /// The driven rear axle.
    Rear,
}

/// A sensor whose readings a fault alters.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Sensor {
    /// The range-bearing landmark scan.
    Lidar,
    /// Wheel-encoder speed and gyro turn rate.
    Odometry,
}

/// A bus topic that `drop` and `delay` act on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum BusTopic {
    /// Odometry from the sim.
    Odometry,
    /// Lidar scans from the sim.
    Lidar,
    /// Pose estimates from the estimator.
    Estimate,
    /// Commands from the controller.
    Command,
}

/// A node process that `kill` and `hang` act on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Node {
    /// The simulator.
    Sim,
    /// The EKF.
    Estimator,
    /// The planner.
    Planner,
    /// The path follower.
    Controller,
}

impl Word for Axle {
    const ALL: &'static [Self] = &[Axle::Front, Axle::Rear];
    fn word(self) -> &'static str {
        self.name()
    }
}

impl Word for Sensor {
    const ALL: &'static [Self] = &[Sensor::Lidar, Sensor::Odometry];
    fn word(self) -> &'static str {
        self.name()
    }
}

impl Word for BusTopic {
    const ALL: &'static [Self] = &[
        BusTopic::Odometry,
        BusTopic::Lidar,
        BusTopic::Estimate,
        BusTopic::Command,
    ];
    fn word(self) -> &'static str {
        self.name()
    }
}

impl Word for Node {
    const ALL: &'static [Self] = &[Node::Sim, Node::Estimator, Node::Planner, Node::Controller];
    fn word(self) -> &'static str {
        self.name()
    }
}

impl Axle {
    /// `front` or `rear`.
    pub const fn name(self) -> &'static str {
        match self {
            Axle::Front => "front",
            Axle::Rear => "rear",
        }
    }
}

impl Sensor {
    /// `lidar` or `odometry`.
    pub const fn name(self) -> &'static str {
        match self {
            Sensor::Lidar => "lidar",
            Sensor::Odometry => "odometry",
        }
    }
}

impl BusTopic {
    /// Every topic a bus fault can name.
    pub const ALL: [BusTopic; 4] = [
        BusTopic::Odometry,
        BusTopic::Lidar,
        BusTopic::Estimate,
        BusTopic::Command,
    ];

    /// `odometry`, `lidar`, `estimate` or `command`.
    pub const fn name(self) -> &'static str {
        match self {
            BusTopic::Odometry => "odometry",
            BusTopic::Lidar => "lidar",
            BusTopic::Estimate => "estimate",
            BusTopic::Command => "command",
        }
    }
}

impl Node {
    /// `sim`, `estimator`, `planner` or `controller`.
    pub const fn name(self) -> &'static str {
        match self {
            Node::Sim => "sim",
            Node::Estimator => "estimator",
            Node::Planner => "planner",
            Node::Controller => "controller",
        }
    }
}
