//! [`OdometryAction`]: what each odometry fault does to a sample (encoder speed, gyro turn
//! rate), as a stage of the odometry's pipeline (see [`crate::SensorFaults`] for the
//! order and the model of each stage).
//!
//! `noise-scale` draws at sub-indices 0 (speed) and 2 (turn rate); `stuck` and `latency`
//! are the shared [`MemoryStage`].

use estimator::Odometry;

use crate::fault_effects::FaultEffects;
use crate::fault_kind::FaultKind;
use crate::memory_stage::MemoryStage;
use crate::param_words::Sensor;
use crate::sensor_draws::extra_std;
use crate::sensor_fault::{SensorAction, StageTick};

/// One odometry fault's effect on a sample.
#[derive(Debug, Clone)]
pub(crate) enum OdometryAction {
    Scale { scale: f64 },
    SpeedBias { v_bias_mps: f64 },
    GyroBias { bias_radps: f64 },
    Noise { factor: f64 },
    Memory(MemoryStage<Odometry>),
}

impl OdometryAction {
    /// The action of `kind` if it is an odometry fault.
    pub(crate) fn of(kind: &FaultKind) -> Option<Self> {
        let action = match *kind {
            FaultKind::OdometryScale { scale } => OdometryAction::Scale { scale },
            FaultKind::OdometryBias { v_bias_mps } => OdometryAction::SpeedBias { v_bias_mps },
            FaultKind::GyroBias { bias_radps } => OdometryAction::GyroBias { bias_radps },
            FaultKind::NoiseScale {
                sensor: Sensor::Odometry,
                factor,
            } => OdometryAction::Noise { factor },
            _ => return MemoryStage::of(kind).map(OdometryAction::Memory),
        };
        Some(action)
    }
}

impl SensorAction for OdometryAction {
    type Value = Odometry;

    fn stage(&self) -> u8 {
        match self {
            OdometryAction::Scale { .. } => 0,
            OdometryAction::SpeedBias { .. } | OdometryAction::GyroBias { .. } => 1,
            OdometryAction::Noise { .. } => 2,
            OdometryAction::Memory(MemoryStage::Stuck { .. }) => 5,
            OdometryAction::Memory(MemoryStage::Latency { .. }) => 6,
        }
    }

    fn apply(&mut self, at: StageTick<'_>, odo: Odometry, effects: &mut FaultEffects) -> Odometry {
        let mut out = odo;
        match self {
            // The stages with memory see every tick.
            OdometryAction::Memory(memory) => return memory.apply(at.active, odo, effects),
            _ if !at.active => return odo,
            OdometryAction::Scale { scale } => out.v_mps *= *scale,
            OdometryAction::SpeedBias { v_bias_mps } => out.v_mps += *v_bias_mps,
            OdometryAction::GyroBias { bias_radps } => out.omega_radps += *bias_radps,
            OdometryAction::Noise { factor } => {
                let (draws, fault, tick) = (at.draws, at.fault, at.tick);
                let nominal = draws.nominal;
                out.v_mps += extra_std(nominal.v_std_mps, *factor) * draws.gaussian(fault, tick, 0);
                out.omega_radps +=
                    extra_std(nominal.omega_std_radps, *factor) * draws.gaussian(fault, tick, 2);
            }
        }
        effects.odometry_samples_altered += 1;
        out
    }
}
