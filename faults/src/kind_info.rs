//! What the catalogue of fault kinds says of a kind ([`KindInfo`], [`ParamInfo`],
//! [`FaultGroup`]): its name, group, one-line summary, parameters (unit, default, help)
//! and an example SPEC. `bikeloop faults` prints it.
//!
//! The catalogue is what the parsers ([`crate::parse_spec`], the TOML form of
//! [`crate::FaultConfig`]) look kinds up in: they read defaults from it, and reject
//! parameters that it does not list.
//!
//! This file owns the types. The entries, and the look-ups over them
//! ([`crate::catalogue`], [`KindInfo::find`]), are the kind table's
//! ([`crate::fault_kind`]), with the typed values ([`crate::FaultKind`]) and the
//! validation rules, so that none of them is stated twice.

/// The four families of faults, by who applies them.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum FaultGroup {
    /// The physical world: friction and teleportation (applied by the sim world).
    Slip,
    /// Sensor readings (applied by [`crate::SensorFaults`] in the sim node).
    Sensor,
    /// Message delivery on the bus (decided by [`crate::BusFaults`]).
    Bus,
    /// Node processes (carried out by the targeted node process itself; multi-process
    /// runs only).
    Process,
}

impl FaultGroup {
    /// The group's name as printed: `slip`, `sensor`, `bus`, `process`.
    pub const fn name(self) -> &'static str {
        match self {
            FaultGroup::Slip => "slip",
            FaultGroup::Sensor => "sensor",
            FaultGroup::Bus => "bus",
            FaultGroup::Process => "process",
        }
    }
}

/// One parameter of a fault kind.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ParamInfo {
    /// Key in the scenario's `[[faults]]` table and in a SPEC (`mu`, `bias_m`).
    pub name: &'static str,
    /// Unit (`m`, `deg`, `rad/s`, `ticks`, `-` for dimensionless, empty for a word).
    pub unit: &'static str,
    /// Default value in SPEC syntax; `None` = required.
    pub default: Option<&'static str>,
    /// One line for `bikeloop faults`; for words it lists the allowed values.
    pub help: &'static str,
}

/// One fault kind as `bikeloop faults` prints it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct KindInfo {
    /// Kebab-case name (`lidar-dropout`), the `kind` key.
    pub name: &'static str,
    /// Who applies it.
    pub group: FaultGroup,
    /// Instantaneous kinds happen once at `start_s` and take no `end_s`.
    pub instantaneous: bool,
    /// One line.
    pub summary: &'static str,
    /// Parameters, in the order SPECs and tables print them.
    pub params: &'static [ParamInfo],
    /// A SPEC that parses and validates against the seed scenario.
    pub example_spec: &'static str,
}

impl KindInfo {
    /// The parameter named `name` of this kind, if any.
    pub fn param(&self, name: &str) -> Option<&'static ParamInfo> {
        self.params.iter().find(|param| param.name == name)
    }
}
