//! [`LidarAction`]: what each lidar fault does to a scan, as a stage of the lidar's
//! pipeline (see [`crate::SensorFaults`] for the order and the model of each stage).
//!
//! Random decisions are per observation at sub-indices `4·landmark_id + j` (j = 0..3), so
//! a landmark's draws do not depend on its place in the scan; `ghost` draws at 0, 1, 2
//! per scan. `stuck` and `latency` are the shared [`MemoryStage`].

use estimator::LandmarkObservation;
use geometry::wrap_angle;

use crate::fault_effects::FaultEffects;
use crate::fault_kind::FaultKind;
use crate::memory_stage::MemoryStage;
use crate::param_words::Sensor;
use crate::sensor_draws::{SensorDraws, extra_std};
use crate::sensor_fault::{SensorAction, StageTick};

/// A lidar scan: the observations of one tick.
pub(crate) type Scan = Vec<LandmarkObservation>;

/// One lidar fault's effect on a scan.
#[derive(Debug, Clone)]
pub(crate) enum LidarAction {
    Missing { id: usize },
    RangeBias { bias_m: f64 },
    BearingBias { bias_rad: f64 },
    Noise { factor: f64 },
    Outliers { probability: f64, max_range_m: f64 },
    Ghost { probability: f64 },
    Memory(MemoryStage<Option<Scan>>),
    Dropout,
}

impl LidarAction {
    /// The action of `kind` if it is a lidar fault.
    pub(crate) fn of(kind: &FaultKind) -> Option<Self> {
        let action = match *kind {
            FaultKind::LandmarkMissing { id } => LidarAction::Missing { id },
            FaultKind::RangeBias { bias_m } => LidarAction::RangeBias { bias_m },
            FaultKind::BearingBias { bias_deg } => LidarAction::BearingBias {
                bias_rad: bias_deg.to_radians(),
            },
            FaultKind::NoiseScale {
                sensor: Sensor::Lidar,
                factor,
            } => LidarAction::Noise { factor },
            FaultKind::Outliers {
                probability,
                max_range_m,
            } => LidarAction::Outliers {
                probability,
                max_range_m,
            },
            FaultKind::Ghost { probability } => LidarAction::Ghost { probability },
            FaultKind::LidarDropout => LidarAction::Dropout,
            _ => return MemoryStage::of(kind).map(LidarAction::Memory),
        };
        Some(action)
    }
}

impl SensorAction for LidarAction {
    type Value = Option<Scan>;

    fn stage(&self) -> u8 {
        match self {
            LidarAction::Missing { .. } => 0,
            LidarAction::RangeBias { .. } | LidarAction::BearingBias { .. } => 1,
            LidarAction::Noise { .. } => 2,
            LidarAction::Outliers { .. } => 3,
            LidarAction::Ghost { .. } => 4,
            LidarAction::Memory(MemoryStage::Stuck { .. }) => 5,
            LidarAction::Memory(MemoryStage::Latency { .. }) => 6,
            LidarAction::Dropout => 7,
        }
    }

    fn apply(
        &mut self,
        at: StageTick<'_>,
        scan: Option<Scan>,
        effects: &mut FaultEffects,
    ) -> Option<Scan> {
        let StageTick {
            draws,
            fault,
            tick,
            active,
        } = at;
        match self {
            // The stages with memory see every tick.
            LidarAction::Memory(memory) => memory.apply(active, scan, effects),
            _ if !active => scan,
            LidarAction::Dropout => {
                if let Some(scan) = &scan {
                    effects.scans_dropped += 1;
                    effects.observations_removed += scan.len() as u64;
                }
                None
            }
            LidarAction::Missing { id } => scan.map(|mut scan| {
                let before = scan.len();
                scan.retain(|obs| obs.landmark_id != *id);
                effects.observations_removed += (before - scan.len()) as u64;
                scan
            }),
            LidarAction::RangeBias { bias_m } => map_observations(scan, effects, |obs| {
                obs.range_m += *bias_m;
            }),
            LidarAction::BearingBias { bias_rad } => map_observations(scan, effects, |obs| {
                obs.bearing_rad = wrap_angle(obs.bearing_rad + *bias_rad);
            }),
            LidarAction::Noise { factor } => map_observations(scan, effects, |obs| {
                let (range_std, bearing_std) = draws.lidar_std(obs.landmark_id);
                let sub = observation_sub(obs.landmark_id);
                obs.range_m += extra_std(range_std, *factor) * draws.gaussian(fault, tick, sub);
                obs.bearing_rad = wrap_angle(
                    obs.bearing_rad
                        + extra_std(bearing_std, *factor) * draws.gaussian(fault, tick, sub + 2),
                );
            }),
            LidarAction::Outliers {
                probability,
                max_range_m,
            } => scan.map(|mut scan| {
                for obs in &mut scan {
                    let sub = observation_sub(obs.landmark_id);
                    if draws.unit(fault, tick, sub) < *probability {
                        obs.range_m = draws.unit(fault, tick, sub + 1) * *max_range_m;
                        effects.observations_corrupted += 1;
                    }
                }
                scan
            }),
            LidarAction::Ghost { probability } => scan.map(|mut scan| {
                if let Some(ghost) = ghost_of(&scan, draws, fault, tick, *probability) {
                    scan.push(ghost);
                    effects.spurious_added += 1;
                }
                scan
            }),
        }
    }
}

/// The first of an observation's four sub-indices.
fn observation_sub(landmark_id: usize) -> u64 {
    (landmark_id as u64).wrapping_mul(4)
}

/// Applies `alter` to every observation of the scan, counting them as corrupted.
fn map_observations(
    scan: Option<Scan>,
    effects: &mut FaultEffects,
    mut alter: impl FnMut(&mut LandmarkObservation),
) -> Option<Scan> {
    scan.map(|mut scan| {
        for obs in &mut scan {
            alter(obs);
        }
        effects.observations_corrupted += scan.len() as u64;
        scan
    })
}

/// With probability `probability`, a copy of one of the scan's observations under
/// another existing landmark's id. Sub-indices 0 (whether), 1 (which), 2 (which id).
fn ghost_of(
    scan: &[LandmarkObservation],
    draws: &SensorDraws,
    fault: usize,
    tick: u64,
    probability: f64,
) -> Option<LandmarkObservation> {
    if scan.is_empty() || draws.unit(fault, tick, 0) >= probability {
        return None;
    }
    let pick = |u: f64, n: usize| ((u * n as f64) as usize).min(n - 1);
    let original = scan[pick(draws.unit(fault, tick, 1), scan.len())];
    let others: Vec<usize> = draws
        .landmark_ids
        .iter()
        .copied()
        .filter(|&id| id != original.landmark_id)
        .collect();
    if others.is_empty() {
        return None;
    }
    let wrong_id = others[pick(draws.unit(fault, tick, 2), others.len())];
    Some(LandmarkObservation {
        landmark_id: wrong_id,
        ..original
    })
}
