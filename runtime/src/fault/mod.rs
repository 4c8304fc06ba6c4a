//! The scenario's fault schedule (`[[faults]]`, `--fault`) applied to a run. The `faults`
//! crate owns the schedule, its validation and the pure sensor and bus stages; this
//! module connects them to the nodes, the same way in both run modes:
//!
//! - slip faults become timed friction overrides of the sim world ([`friction_overrides`]);
//! - `kidnap` moves the robot during the physics step it falls in (`SimNode`);
//! - sensor faults corrupt the sim's frame before anyone sees it (`SimNode`,
//!   [`sensor_faults`]);
//! - bus faults act where a message is received ([`BusLink`]): the receiver still learns
//!   the tick (lockstep goes on), but a dropped message's payload is lost and a delayed
//!   one arrives `N` control ticks late;
//! - process faults (`kill`, `hang`) are carried out by the node process itself
//!   ([`process_fault`]); they need a multi-process run;
//! - [`FaultWatch`] measures what each fault did to the run for `summary.json`.

mod link;
mod outcome;

use faults::{FaultKind, FaultSchedule, SensorFaults};
use sim::{FrictionOverride, FrictionPatch, OverrideEffect};

use crate::scenario::Scenario;

pub use link::BusLink;
pub use outcome::{FaultOutcome, FaultWatch, RecoveryEvent, add_effects};

/// Mixed into the scenario seed for the fault draws, so they are independent of the
/// sim's noise streams.
const FAULT_SEED_SALT: u64 = 0x6661_756c_7473_2121;

/// The seed of the fault draws of `scenario`.
pub fn fault_seed(scenario: &Scenario) -> u64 {
    scenario.seed ^ FAULT_SEED_SALT
}

/// The receiving end of `topic` under the scenario's bus faults (delays count control
/// ticks, messages are stamped in physics ticks).
pub fn bus_link<T: Clone>(scenario: &Scenario, topic: faults::BusTopic) -> BusLink<T> {
    BusLink::new(
        &scenario.faults,
        fault_seed(scenario),
        topic,
        scenario.sim.steps_per_control(),
    )
}

/// The sensor stage of the scenario's faults, with each post's own lidar noise.
pub fn sensor_faults(scenario: &Scenario) -> SensorFaults {
    let ids: Vec<usize> = (1..=scenario.sim.landmarks.len()).collect();
    let mut stage = SensorFaults::new(
        &scenario.faults,
        fault_seed(scenario),
        scenario.nominal_noise(),
        &ids,
    );
    for (j, landmark) in scenario.sim.landmarks.iter().enumerate() {
        stage = stage.with_landmark_noise(
            j + 1,
            landmark.range_var.max(0.0).sqrt(),
            landmark.bearing_var.max(0.0).sqrt(),
        );
    }
    stage
}

/// The slip faults as timed friction overrides of the sim world.
pub fn friction_overrides(schedule: &FaultSchedule) -> Vec<FrictionOverride> {
    schedule
        .faults
        .iter()
        .filter_map(|fault| {
            let effect = match fault.kind {
                FaultKind::Patch {
                    x_m,
                    y_m,
                    half_x_m,
                    half_y_m,
                    mu,
                } => OverrideEffect::Patch(FrictionPatch::Rectangle {
                    centre: geometry::Point::new(x_m, y_m),
                    half_extents_m: [half_x_m, half_y_m],
                    angle_rad: 0.0,
                    mu,
                }),
                FaultKind::Ice { mu } => OverrideEffect::Everywhere { mu },
                FaultKind::GripLoss { axle, scale } => OverrideEffect::AxleScale {
                    axle: match axle {
                        faults::Axle::Front => sim::FRONT_AXLE,
                        faults::Axle::Rear => sim::REAR_AXLE,
                    },
                    scale,
                },
                _ => return None,
            };
            Some(FrictionOverride {
                start_s: fault.start_s,
                end_s: fault.end_s,
                effect,
            })
        })
        .collect()
}

/// What a node process does to itself for a process fault.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ProcessFault {
    /// Die at once (SIGKILL to itself).
    Kill,
    /// Stop answering: no messages, no heartbeats.
    Hang,
}

/// A node's clock for its process faults: which one is due as the node's sim time moves
/// on. Each node process keeps one and checks it once per message it acts on.
#[derive(Debug, Clone)]
pub struct FaultClock {
    schedule: FaultSchedule,
    node: faults::Node,
    last_time_s: f64,
}

impl FaultClock {
    /// The clock of `node` under the scenario's schedule, at time 0.
    pub fn new(scenario: &Scenario, node: faults::Node) -> Self {
        Self {
            schedule: scenario.faults.clone(),
            node,
            last_time_s: 0.0,
        }
    }

    /// True when the schedule holds a process fault for this node.
    pub fn is_armed(&self) -> bool {
        self.schedule.faults.iter().any(|fault| {
            matches!(fault.kind, FaultKind::Kill { node } | FaultKind::Hang { node } if node == self.node)
        })
    }

    /// The node's time moves on to `time_s`: the process fault due now, if any.
    pub fn advance(&mut self, time_s: f64) -> Option<ProcessFault> {
        let due = process_fault(&self.schedule, self.node, self.last_time_s, time_s);
        self.last_time_s = time_s;
        due
    }
}

/// The process fault due for `node` when its clock moves from `t0_s` to `t1_s`: a `kill`
/// starting in `[t0_s, t1_s)`, or a `hang` active at `t1_s`.
pub fn process_fault(
    schedule: &FaultSchedule,
    node: faults::Node,
    t0_s: f64,
    t1_s: f64,
) -> Option<ProcessFault> {
    schedule.faults.iter().find_map(|fault| match fault.kind {
        FaultKind::Kill { node: n } if n == node && fault.starts_in(t0_s, t1_s) => {
            Some(ProcessFault::Kill)
        }
        FaultKind::Hang { node: n } if n == node && fault.is_active(t1_s) => {
            Some(ProcessFault::Hang)
        }
        _ => None,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A slip fault's μ replaces the floor's: both crates allow the same largest μ.
    #[test]
    fn a_fault_s_friction_is_bounded_as_the_floor_s() {
        assert_eq!(faults::MAX_MU, sim::MAX_MU);
    }

    fn seed_with(specs: &[&str]) -> Scenario {
        let mut scenario = Scenario::seed().expect("seed");
        for spec in specs {
            scenario
                .faults
                .faults
                .push(faults::parse_spec(spec).expect("spec"));
        }
        scenario
    }

    #[test]
    fn slip_faults_become_overrides_and_other_kinds_do_not() {
        let scenario = seed_with(&[
            "ice@30..40:mu=0.2",
            "lidar-dropout@1..2",
            "grip-loss@5..6:axle=front,scale=0.5",
            "grip-loss@7..8:axle=rear,scale=0.1",
            "patch@9..10:x_m=80,y_m=120",
        ]);
        let overrides = friction_overrides(&scenario.faults);
        assert_eq!(overrides.len(), 4);
        assert_eq!(overrides[0].effect, OverrideEffect::Everywhere { mu: 0.2 });
        assert_eq!((overrides[0].start_s, overrides[0].end_s), (30.0, 40.0));
        assert_eq!(
            overrides[1].effect,
            OverrideEffect::AxleScale {
                axle: sim::FRONT_AXLE,
                scale: 0.5
            }
        );
        assert!(matches!(
            overrides[2].effect,
            OverrideEffect::AxleScale {
                axle: sim::REAR_AXLE,
                ..
            }
        ));
        assert!(matches!(overrides[3].effect, OverrideEffect::Patch(_)));
    }

    #[test]
    fn kill_fires_once_and_hang_holds_through_its_window() {
        let scenario = seed_with(&["kill@12:node=estimator", "hang@20..30:node=planner"]);
        let s = &scenario.faults;
        let est = faults::Node::Estimator;
        assert_eq!(process_fault(s, est, 11.98, 12.0), None);
        assert_eq!(process_fault(s, est, 12.0, 12.02), Some(ProcessFault::Kill));
        assert_eq!(process_fault(s, est, 12.02, 12.04), None);
        assert_eq!(process_fault(s, faults::Node::Sim, 12.0, 12.02), None);
        let plan = faults::Node::Planner;
        assert_eq!(process_fault(s, plan, 19.0, 19.98), None);
        assert_eq!(process_fault(s, plan, 24.0, 25.0), Some(ProcessFault::Hang));
    }

    #[test]
    fn process_faults_are_refused_in_process_and_bus_faults_are_not() {
        let kill = seed_with(&["kill@12:node=estimator"]);
        let err = kill.validate_faults(false).expect_err("in process");
        assert!(err.contains("kill"), "{err}");
        assert_eq!(kill.validate_faults(true), Ok(()));
        let drop = seed_with(&["drop@10..30:topic=odometry,probability=0.2"]);
        assert_eq!(drop.validate_faults(false), Ok(()));
    }
}
