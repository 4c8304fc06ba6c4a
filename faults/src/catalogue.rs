//! The catalogue of fault kinds ([`catalogue`], [`KindInfo`], [`ParamInfo`], [`FaultGroup`]):
//! every kind's name, group, one-line summary, parameters (unit, default, help) and an
//! example SPEC. `bikeloop faults` prints it.
//!
//! The catalogue is what the parsers ([`crate::parse_spec`], the TOML form of
//! [`crate::FaultConfig`]) look kinds up in: they read defaults from it, and reject
//! parameters that it does not list.
//!
//! This file owns the types and the look-ups. The entries themselves are written by the
//! kind table ([`crate::fault_kind`]), with the typed values ([`crate::FaultKind`]) and
//! the validation rules, so that none of them is stated twice.

use crate::fault_kind::CATALOGUE;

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
    /// The catalogue entry named `name`, if any.
    pub fn find(name: &str) -> Option<&'static KindInfo> {
        CATALOGUE.iter().find(|info| info.name == name)
    }

    /// The parameter named `name` of this kind, if any.
    pub fn param(&self, name: &str) -> Option<&'static ParamInfo> {
        self.params.iter().find(|param| param.name == name)
    }
}

/// Every fault kind, grouped slip, sensor, bus, process.
pub fn catalogue() -> &'static [KindInfo] {
    CATALOGUE
}

/// The names of every kind, comma separated (for error messages).
pub(crate) fn known_kinds() -> String {
    CATALOGUE
        .iter()
        .map(|info| info.name)
        .collect::<Vec<_>>()
        .join(", ")
}

#[cfg(test)]
mod tests {
    use std::collections::BTreeSet;

    use super::*;
    use crate::fault_schedule::FaultSchedule;
    use crate::kind_cases::{expected_name, one_of_each_kind};
    use crate::params::ParamValue;
    use crate::spec::parse_spec;
    use crate::test_support::seed_facts;

    #[test]
    fn every_example_parses_to_its_own_kind_and_validates_on_the_seed_scenario() {
        for info in catalogue() {
            let fault = parse_spec(info.example_spec)
                .unwrap_or_else(|e| panic!("{}: example does not parse: {e}", info.name));
            assert_eq!(fault.kind.name(), info.name);
            assert_eq!(expected_name(&fault.kind), info.name);
            FaultSchedule::new(vec![fault])
                .validate(&seed_facts())
                .unwrap_or_else(|e| panic!("{}: example does not validate: {e}", info.name));
        }
    }

    #[test]
    fn every_variant_is_in_the_catalogue_once_with_matching_flags() {
        let kinds = one_of_each_kind();
        assert_eq!(kinds.len(), catalogue().len());
        let mut seen = BTreeSet::new();
        for kind in &kinds {
            let name = expected_name(kind);
            let info = KindInfo::find(name)
                .unwrap_or_else(|| panic!("variant {kind:?} ({name}) is not in the catalogue"));
            assert_eq!(
                kind.info(),
                info,
                "{name}: FaultKind::info points elsewhere"
            );
            assert_eq!(kind.is_instantaneous(), info.instantaneous);
            assert!(seen.insert(name), "{name} twice in the fixture");
        }
        let names: BTreeSet<_> = catalogue().iter().map(|info| info.name).collect();
        assert_eq!(
            names.len(),
            catalogue().len(),
            "duplicate names in the catalogue"
        );
        // The issue: only kidnap and kill are instantaneous.
        let instantaneous: Vec<_> = catalogue()
            .iter()
            .filter(|info| info.instantaneous)
            .map(|info| info.name)
            .collect();
        assert_eq!(instantaneous, ["kidnap", "kill"]);
    }

    #[test]
    fn params_print_in_catalogue_order_and_names_are_unique() {
        for kind in one_of_each_kind() {
            let info = kind.info();
            let printed: Vec<_> = kind.params().iter().map(|(name, _)| *name).collect();
            let listed: Vec<_> = info.params.iter().map(|p| p.name).collect();
            assert_eq!(printed, listed, "{}", info.name);
            let distinct: BTreeSet<_> = listed.iter().collect();
            assert_eq!(distinct.len(), listed.len(), "{}", info.name);
        }
    }

    #[test]
    fn defaults_are_what_the_parsers_fill_in() {
        for info in catalogue() {
            // Only the required parameters, taken from the example.
            let example = parse_spec(info.example_spec).unwrap_or_else(|e| panic!("{e}"));
            let required: Vec<String> = example
                .kind
                .params()
                .iter()
                .filter(|(name, _)| info.param(name).is_some_and(|p| p.default.is_none()))
                .map(|(name, value)| format!("{name}={value}"))
                .collect();
            let window = if info.instantaneous { "5" } else { "5..6" };
            let spec = if required.is_empty() {
                format!("{}@{window}", info.name)
            } else {
                format!("{}@{window}:{}", info.name, required.join(","))
            };
            let parsed = parse_spec(&spec).unwrap_or_else(|e| panic!("{spec}: {e}"));
            for (name, value) in parsed.kind.params() {
                let Some(default) = info.param(name).and_then(|p| p.default) else {
                    continue;
                };
                let expected = match value {
                    ParamValue::Number(_) => ParamValue::Number(default.parse().unwrap()),
                    ParamValue::Count(_) => ParamValue::Count(default.parse().unwrap()),
                    ParamValue::Word(_) => ParamValue::Word(default),
                };
                assert_eq!(value, expected, "{}.{name}", info.name);
            }
        }
        // Spot checks against the brief.
        assert_eq!(
            parse_spec("grip-loss@1..2:axle=rear").unwrap().kind,
            crate::FaultKind::GripLoss {
                axle: crate::Axle::Rear,
                scale: 0.5
            }
        );
        // `wheel-spin` was grip-loss on the rear axle under another name (it scaled the
        // lateral grip too, not the drive traction alone): removed, so it must not parse.
        assert!(parse_spec("wheel-spin@1..2").is_err());
    }

    #[test]
    fn every_param_has_a_help_line_and_words_list_their_values() {
        for info in catalogue() {
            assert!(!info.summary.is_empty(), "{}", info.name);
            for param in info.params {
                assert!(!param.help.is_empty(), "{}.{}", info.name, param.name);
                if param.unit.is_empty() {
                    assert!(param.help.contains('|'), "{}.{}", info.name, param.name);
                }
            }
        }
    }
}
