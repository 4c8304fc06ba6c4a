//! Shared fixtures of the unit tests: the seed scenario's facts and the sensor stages'
//! inputs (a map of six landmarks, 50 Hz ticks, scans at 10 Hz, odometry that changes
//! every tick). The fixtures with a row per kind are [`crate::kind_cases`]'s.

use estimator::{LandmarkObservation, Odometry};

use crate::fault_schedule::FaultSchedule;
use crate::nominal_noise::NominalNoise;
use crate::scenario_facts::ScenarioFacts;
use crate::sensor_faults::SensorFaults;
use crate::spec::parse_spec;

/// The seed scenario as validation sees it: six landmarks, 100 s, one process per node.
pub(crate) fn seed_facts() -> ScenarioFacts {
    ScenarioFacts {
        landmark_ids: (1..=6).collect(),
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
