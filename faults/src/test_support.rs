//! Shared fixtures of the unit tests: the seed scenario's facts, one value of every
//! [`FaultKind`] variant, and the sensor stages' inputs (a map of six landmarks, 50 Hz
//! ticks, scans at 10 Hz, odometry that changes every tick).

use estimator::{LandmarkObservation, Odometry};

use crate::fault_kind::FaultKind;
use crate::fault_schedule::{FaultSchedule, ScenarioFacts};
use crate::nominal_noise::NominalNoise;
use crate::param_words::{Axle, BusTopic, Node, Sensor};
use crate::sensor_faults::SensorFaults;
use crate::spec::parse_spec;

/// The seed scenario as validation sees it: six landmarks, 100 s, one process per node.
pub(crate) fn seed_facts() -> ScenarioFacts {
    ScenarioFacts {
        landmark_ids: (0..6).collect(),
        time_limit_s: 100.0,
        multi_process: true,
        nominal: NominalNoise {
            range_std_m: 0.1,
            bearing_std_rad: 0.5,
            v_std_mps: 0.1,
            omega_std_radps: 0.5,
        },
    }
}

/// The catalogue name of a variant, by an exhaustive match written independently of
/// [`FaultKind::info`]: adding a variant without a name here does not compile.
pub(crate) fn expected_name(kind: &FaultKind) -> &'static str {
    match kind {
        FaultKind::Patch { .. } => "patch",
        FaultKind::Ice { .. } => "ice",
        FaultKind::GripLoss { .. } => "grip-loss",
        FaultKind::WheelSpin { .. } => "wheel-spin",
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

/// One value of every variant (21), each valid on its own.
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
        FaultKind::WheelSpin { scale: 0.1 },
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

/// The landmark ids of the sensor tests' map.
pub(crate) const IDS: [usize; 6] = [0, 1, 2, 3, 4, 5];

/// The sensor tests' nominal noise.
pub(crate) fn nominal() -> NominalNoise {
    NominalNoise {
        range_std_m: 0.1,
        bearing_std_rad: 0.05,
        v_std_mps: 0.2,
        omega_std_radps: 0.3,
    }
}

/// The sensor faults of `specs`, drawing from `seed`, on the map [`IDS`].
pub(crate) fn faults(specs: &[&str], seed: u64) -> SensorFaults {
    let schedule = FaultSchedule::new(specs.iter().map(|s| parse_spec(s).unwrap()).collect());
    SensorFaults::new(&schedule, seed, nominal(), &IDS)
}

/// 50 Hz control ticks; k / 50 is exact whenever it is a whole number of seconds.
pub(crate) fn time(tick: u64) -> f64 {
    tick as f64 / 50.0
}

/// One observation.
pub(crate) fn obs(id: usize, range_m: f64, bearing_rad: f64) -> LandmarkObservation {
    LandmarkObservation {
        landmark_id: id,
        range_m,
        bearing_rad,
    }
}

/// A scan of every landmark, different at every tick.
pub(crate) fn full_scan(tick: u64) -> Vec<LandmarkObservation> {
    IDS.iter()
        .map(|&id| {
            obs(
                id,
                10.0 + id as f64 + tick as f64 * 1e-3,
                0.1 * id as f64 - 0.2,
            )
        })
        .collect()
}

/// The sim's pattern: a scan every 5th tick (10 Hz), nothing in between.
pub(crate) fn scan_at(tick: u64) -> Option<Vec<LandmarkObservation>> {
    tick.is_multiple_of(5).then(|| full_scan(tick))
}

/// An odometry sample, different at every tick.
pub(crate) fn odometry_at(tick: u64) -> Odometry {
    Odometry {
        v_mps: 1.0 + tick as f64 * 1e-3,
        omega_radps: -0.5 + tick as f64 * 1e-4,
    }
}
