//! The unit tests' fixtures with one row per fault kind, in one place, so that a new kind's
//! test data is added here (the compiler and the tests' length checks say where):
//! [`expected_name`] (an exhaustive match, written apart from the kind table),
//! [`one_of_each_kind`] (a valid value of every variant), [`spec_cases`] (a SPEC of every
//! kind with all its parameters and the value it parses to), [`toml_cases`] (a
//! `[[faults]]` table of every kind and the SPEC of the same fault) and [`any_kind`] (the
//! proptest strategy over every variant).
//!
//! The tests that use them stay with the code they test.

use proptest::prelude::*;

use crate::fault_config::FaultConfig;
use crate::fault_kind::FaultKind;
use crate::param_words::{Axle, BusTopic, Node, Sensor};

/// The catalogue name of a variant, by an exhaustive match written independently of
/// [`FaultKind::info`]: adding a variant without a name here does not compile.
pub(crate) fn expected_name(kind: &FaultKind) -> &'static str {
    match kind {
        FaultKind::Patch { .. } => "patch",
        FaultKind::Ice { .. } => "ice",
        FaultKind::GripLoss { .. } => "grip-loss",
        FaultKind::Kidnap { .. } => "kidnap",
        FaultKind::LidarDropout => "lidar-dropout",
        FaultKind::RangeBias { .. } => "range-bias",
        FaultKind::BearingBias { .. } => "bearing-bias",
        FaultKind::NoiseScale { .. } => "noise-scale",
        FaultKind::Outliers { .. } => "outliers",
        FaultKind::LandmarkMissing { .. } => "landmark-missing",
        FaultKind::Ghost { .. } => "ghost",
        FaultKind::OdometryScale { .. } => "odometry-scale",
        FaultKind::OdometryBias { .. } => "odometry-bias",
        FaultKind::GyroBias { .. } => "gyro-bias",
        FaultKind::Stuck { .. } => "stuck",
        FaultKind::Latency { .. } => "latency",
        FaultKind::Drop { .. } => "drop",
        FaultKind::Delay { .. } => "delay",
        FaultKind::Kill { .. } => "kill",
        FaultKind::Hang { .. } => "hang",
    }
}

/// One value of every variant (20), each valid on its own.
pub(crate) fn one_of_each_kind() -> Vec<FaultKind> {
    vec![
        FaultKind::Patch {
            x_m: 1.0,
            y_m: 2.0,
            half_x_m: 3.0,
            half_y_m: 4.0,
            mu: 0.3,
        },
        FaultKind::Ice { mu: 0.2 },
        FaultKind::GripLoss {
            axle: Axle::Front,
            scale: 0.5,
        },
        FaultKind::Kidnap {
            dx_m: 5.0,
            dy_m: -1.0,
            dheading_deg: 30.0,
        },
        FaultKind::LidarDropout,
        FaultKind::RangeBias { bias_m: 0.5 },
        FaultKind::BearingBias { bias_deg: -5.0 },
        FaultKind::NoiseScale {
            sensor: Sensor::Odometry,
            factor: 2.0,
        },
        FaultKind::Outliers {
            probability: 0.1,
            max_range_m: 30.0,
        },
        FaultKind::LandmarkMissing { id: 3 },
        FaultKind::Ghost { probability: 0.5 },
        FaultKind::OdometryScale { scale: 0.95 },
        FaultKind::OdometryBias { v_bias_mps: -0.2 },
        FaultKind::GyroBias { bias_radps: 0.01 },
        FaultKind::Stuck {
            sensor: Sensor::Lidar,
        },
        FaultKind::Latency {
            sensor: Sensor::Odometry,
            ticks: 7,
        },
        FaultKind::Drop {
            topic: BusTopic::Command,
            probability: 0.3,
        },
        FaultKind::Delay {
            topic: BusTopic::Lidar,
            ticks: 2,
        },
        FaultKind::Kill {
            node: Node::Controller,
        },
        FaultKind::Hang { node: Node::Sim },
    ]
}

/// A SPEC of every kind, with all its parameters, and what it parses to.
pub(crate) fn spec_cases() -> Vec<(&'static str, FaultKind)> {
    vec![
        (
            "patch@1..2:x_m=3,y_m=-4,half_x_m=1.5,half_y_m=2.5,mu=0.4",
            FaultKind::Patch {
                x_m: 3.0,
                y_m: -4.0,
                half_x_m: 1.5,
                half_y_m: 2.5,
                mu: 0.4,
            },
        ),
        ("ice@1..2:mu=0.05", FaultKind::Ice { mu: 0.05 }),
        (
            "grip-loss@1..2:axle=front,scale=0.25",
            FaultKind::GripLoss {
                axle: Axle::Front,
                scale: 0.25,
            },
        ),
        (
            "kidnap@1:dx_m=1,dy_m=2,dheading_deg=90",
            FaultKind::Kidnap {
                dx_m: 1.0,
                dy_m: 2.0,
                dheading_deg: 90.0,
            },
        ),
        ("lidar-dropout@1..2", FaultKind::LidarDropout),
        (
            "range-bias@1..2:bias_m=-0.3",
            FaultKind::RangeBias { bias_m: -0.3 },
        ),
        (
            "bearing-bias@1..2:bias_deg=10",
            FaultKind::BearingBias { bias_deg: 10.0 },
        ),
        (
            "noise-scale@1..2:sensor=odometry,factor=4",
            FaultKind::NoiseScale {
                sensor: Sensor::Odometry,
                factor: 4.0,
            },
        ),
        (
            "outliers@1..2:probability=0.3,max_range_m=20",
            FaultKind::Outliers {
                probability: 0.3,
                max_range_m: 20.0,
            },
        ),
        (
            "landmark-missing@1..2:id=4",
            FaultKind::LandmarkMissing { id: 4 },
        ),
        (
            "ghost@1..2:probability=1",
            FaultKind::Ghost { probability: 1.0 },
        ),
        (
            "odometry-scale@1..2:scale=0.9",
            FaultKind::OdometryScale { scale: 0.9 },
        ),
        (
            "odometry-bias@1..2:v_bias_mps=0.25",
            FaultKind::OdometryBias { v_bias_mps: 0.25 },
        ),
        (
            "gyro-bias@1..2:bias_radps=-0.1",
            FaultKind::GyroBias { bias_radps: -0.1 },
        ),
        (
            "stuck@1..2:sensor=lidar",
            FaultKind::Stuck {
                sensor: Sensor::Lidar,
            },
        ),
        (
            "latency@1..2:sensor=odometry,ticks=12",
            FaultKind::Latency {
                sensor: Sensor::Odometry,
                ticks: 12,
            },
        ),
        (
            "drop@1..2:topic=command,probability=0.5",
            FaultKind::Drop {
                topic: BusTopic::Command,
                probability: 0.5,
            },
        ),
        (
            "delay@1..2:topic=lidar,ticks=4",
            FaultKind::Delay {
                topic: BusTopic::Lidar,
                ticks: 4,
            },
        ),
        ("kill@1:node=sim", FaultKind::Kill { node: Node::Sim }),
        (
            "hang@1..2:node=controller",
            FaultKind::Hang {
                node: Node::Controller,
            },
        ),
    ]
}

/// A `[[faults]]` table of every kind (some twice) and the SPEC of the same fault.
pub(crate) fn toml_cases() -> Vec<(&'static str, &'static str)> {
    vec![
        (
            r#"kind = "patch"
                start_s = 1
                end_s = 2
                x_m = 3
                y_m = -4.0
                half_x_m = 1.5
                half_y_m = 2.5
                mu = 0.4"#,
            "patch@1..2:x_m=3,y_m=-4,half_x_m=1.5,half_y_m=2.5,mu=0.4",
        ),
        ("kind = \"ice\"\nstart_s = 1\nend_s = 2", "ice@1..2"),
        (
            "kind = \"grip-loss\"\nstart_s = 1\nend_s = 2\naxle = \"front\"",
            "grip-loss@1..2:axle=front",
        ),
        (
            "kind = \"kidnap\"\nstart_s = 30\ndy_m = 5",
            "kidnap@30:dy_m=5",
        ),
        (
            "kind = \"kidnap\"\nstart_s = 30\nend_s = 30\ndx_m = 5",
            "kidnap@30:dx_m=5",
        ),
        (
            "kind = \"lidar-dropout\"\nstart_s = 20\nend_s = 25",
            "lidar-dropout@20..25",
        ),
        (
            "kind = \"range-bias\"\nstart_s = 1\nend_s = 2\nbias_m = 0.5",
            "range-bias@1..2:bias_m=0.5",
        ),
        (
            "kind = \"bearing-bias\"\nstart_s = 1\nend_s = 2\nbias_deg = -3",
            "bearing-bias@1..2:bias_deg=-3",
        ),
        (
            "kind = \"noise-scale\"\nstart_s = 1\nend_s = 2\nsensor = \"lidar\"\nfactor = 2",
            "noise-scale@1..2:sensor=lidar,factor=2",
        ),
        (
            "kind = \"outliers\"\nstart_s = 1\nend_s = 2\nprobability = 0.3\nmax_range_m = 20",
            "outliers@1..2:probability=0.3,max_range_m=20",
        ),
        (
            "kind = \"landmark-missing\"\nstart_s = 1\nend_s = 2\nid = 4",
            "landmark-missing@1..2:id=4",
        ),
        ("kind = \"ghost\"\nstart_s = 1\nend_s = 2", "ghost@1..2"),
        (
            "kind = \"odometry-scale\"\nstart_s = 1\nend_s = 2\nscale = 0.9",
            "odometry-scale@1..2:scale=0.9",
        ),
        (
            "kind = \"odometry-bias\"\nstart_s = 1\nend_s = 2\nv_bias_mps = 0.1",
            "odometry-bias@1..2:v_bias_mps=0.1",
        ),
        (
            "kind = \"gyro-bias\"\nstart_s = 1\nend_s = 2\nbias_radps = 0.01",
            "gyro-bias@1..2:bias_radps=0.01",
        ),
        (
            "kind = \"stuck\"\nstart_s = 1\nend_s = 2\nsensor = \"odometry\"",
            "stuck@1..2:sensor=odometry",
        ),
        (
            "kind = \"latency\"\nstart_s = 1\nend_s = 2\nsensor = \"lidar\"\nticks = 3",
            "latency@1..2:sensor=lidar,ticks=3",
        ),
        (
            "kind = \"drop\"\nstart_s = 10\nend_s = 30\ntopic = \"odometry\"\nprobability = 0.2",
            "drop@10..30:topic=odometry,probability=0.2",
        ),
        (
            "kind = \"delay\"\nstart_s = 1\nend_s = 2\ntopic = \"command\"",
            "delay@1..2:topic=command",
        ),
        (
            "kind = \"kill\"\nstart_s = 12\nnode = \"estimator\"",
            "kill@12:node=estimator",
        ),
        (
            "kind = \"hang\"\nstart_s = 1\nend_s = 2\nnode = \"planner\"",
            "hang@1..2:node=planner",
        ),
    ]
}

/// Any finite f64, both signs, subnormals and zeros included.
pub(crate) fn finite() -> impl Strategy<Value = f64> + Clone {
    prop::num::f64::POSITIVE
        | prop::num::f64::NEGATIVE
        | prop::num::f64::NORMAL
        | prop::num::f64::SUBNORMAL
        | prop::num::f64::ZERO
}

pub(crate) fn sensor() -> impl Strategy<Value = Sensor> {
    prop_oneof![Just(Sensor::Lidar), Just(Sensor::Odometry)]
}

pub(crate) fn topic() -> impl Strategy<Value = BusTopic> {
    proptest::sample::select(BusTopic::ALL.to_vec())
}

pub(crate) fn node() -> impl Strategy<Value = Node> {
    prop_oneof![
        Just(Node::Sim),
        Just(Node::Estimator),
        Just(Node::Planner),
        Just(Node::Controller)
    ]
}

/// Every variant with arbitrary (not necessarily valid) parameters.
pub(crate) fn any_kind(
    x: impl Strategy<Value = f64> + Clone + 'static,
) -> BoxedStrategy<FaultKind> {
    let axle = prop_oneof![Just(Axle::Front), Just(Axle::Rear)];
    let ticks = 0..=1_000_000u64;
    prop_oneof![
        (x.clone(), x.clone(), x.clone(), x.clone(), x.clone()).prop_map(
            |(x_m, y_m, half_x_m, half_y_m, mu)| FaultKind::Patch {
                x_m,
                y_m,
                half_x_m,
                half_y_m,
                mu
            }
        ),
        x.clone().prop_map(|mu| FaultKind::Ice { mu }),
        (axle, x.clone()).prop_map(|(axle, scale)| FaultKind::GripLoss { axle, scale }),
        (x.clone(), x.clone(), x.clone()).prop_map(|(dx_m, dy_m, dheading_deg)| {
            FaultKind::Kidnap {
                dx_m,
                dy_m,
                dheading_deg,
            }
        }),
        Just(FaultKind::LidarDropout),
        x.clone().prop_map(|bias_m| FaultKind::RangeBias { bias_m }),
        x.clone()
            .prop_map(|bias_deg| FaultKind::BearingBias { bias_deg }),
        (sensor(), x.clone()).prop_map(|(sensor, factor)| FaultKind::NoiseScale { sensor, factor }),
        (x.clone(), x.clone()).prop_map(|(probability, max_range_m)| FaultKind::Outliers {
            probability,
            max_range_m
        }),
        (0..1000usize).prop_map(|id| FaultKind::LandmarkMissing { id }),
        x.clone()
            .prop_map(|probability| FaultKind::Ghost { probability }),
        x.clone()
            .prop_map(|scale| FaultKind::OdometryScale { scale }),
        x.clone()
            .prop_map(|v_bias_mps| FaultKind::OdometryBias { v_bias_mps }),
        x.clone()
            .prop_map(|bias_radps| FaultKind::GyroBias { bias_radps }),
        sensor().prop_map(|sensor| FaultKind::Stuck { sensor }),
        (sensor(), ticks.clone()).prop_map(|(sensor, ticks)| FaultKind::Latency { sensor, ticks }),
        (topic(), x.clone())
            .prop_map(|(topic, probability)| FaultKind::Drop { topic, probability }),
        (topic(), ticks).prop_map(|(topic, ticks)| FaultKind::Delay { topic, ticks }),
        node().prop_map(|node| FaultKind::Kill { node }),
        node().prop_map(|node| FaultKind::Hang { node }),
    ]
    .boxed()
}

/// A fault with any kind and any finite window (instantaneous kinds: end = start).
pub(crate) fn any_fault(
    x: impl Strategy<Value = f64> + Clone + 'static,
) -> impl Strategy<Value = FaultConfig> {
    (any_kind(x.clone()), x.clone(), x).prop_map(|(kind, start_s, end_s)| {
        if kind.is_instantaneous() {
            FaultConfig::at(kind, start_s)
        } else {
            FaultConfig::new(kind, start_s, end_s)
        }
    })
}
