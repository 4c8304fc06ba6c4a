//! Fault injection for bikeloop, as data: a typed, seeded schedule that gives the same
//! faults on every run and in both run modes.
//!
//! The crate owns:
//! - [`FaultKind`] / [`FaultConfig`] / [`FaultSchedule`]: the scenario's `[[faults]]`
//!   tables (serde) and the `--fault SPEC` form ([`parse_spec`], `Display`);
//! - [`catalogue`](fn@catalogue): every kind with its parameters, units, defaults and an
//!   example, for `bikeloop faults`;
//! - validation ([`FaultSchedule::validate`] against [`ScenarioFacts`]): an unknown kind,
//!   a bad parameter or a fault the run cannot apply is a [`FaultError`] naming the fault
//!   and the parameter, before the run starts;
//! - the pure application of the sensor faults to odometry and lidar values
//!   ([`SensorFaults`]) and the decisions of the bus faults ([`BusFaults`]), with counters
//!   of what each fault did ([`FaultEffects`]);
//! - stateless random draws ([`unit_draw`](fn@unit_draw)), so a decision does not depend
//!   on which process asks or in what order.
//!
//! It deliberately does not apply slip, kidnap or process faults (the sim world applies
//! slip and kidnap; each node process carries out its own `kill` or `hang`, through
//! `runtime`'s `fault` module and `shell`'s `Session`; they read the schedule, e.g.
//! [`FaultSchedule::starting_in`], and the typed [`FaultKind`]), does no IO, reads no clock
//! and keeps no global state.
#![warn(missing_docs)]

mod bus_faults;
#[cfg(test)]
mod catalogue_tests;
mod fault_config;
mod fault_effects;
mod fault_error;
mod fault_kind;
mod fault_schedule;
#[cfg(test)]
mod kind_cases;
mod kind_info;
mod kind_table;
mod lidar_action;
mod memory_stage;
mod nominal_noise;
mod odometry_action;
mod param_checks;
mod param_words;
mod params;
mod scenario_facts;
mod sensor_draws;
mod sensor_fault;
mod sensor_faults;
mod spec;
#[cfg(test)]
mod test_support;
mod unit_draw;

pub use bus_faults::{BusFaults, Delivery};
pub use fault_config::FaultConfig;
pub use fault_effects::FaultEffects;
pub use fault_error::FaultError;
pub use fault_kind::{FaultKind, catalogue};
pub use fault_schedule::FaultSchedule;
pub use kind_info::{FaultGroup, KindInfo, ParamInfo};
pub use nominal_noise::NominalNoise;
pub use param_checks::{MAX_DELAY_TICKS, MAX_MU};
pub use param_words::{Axle, BusTopic, Node, Sensor};
pub use params::ParamValue;
pub use scenario_facts::ScenarioFacts;
pub use sensor_faults::SensorFaults;
pub use spec::parse_spec;
pub use unit_draw::{gaussian_draw, unit_draw};
