//! [`FaultConfig`]: one scheduled fault (kind, window, parameters), its TOML form (one
//! `[[faults]]` table), its SPEC form (`Display`, the inverse of [`crate::parse_spec`]) and
//! its context-free validation.
//!
//! ```toml
//! [[faults]]
//! kind = "lidar-dropout"
//! start_s = 20.0
//! end_s = 25.0
//!
//! [[faults]]
//! kind = "kill"        # instantaneous: no end_s (or end_s = start_s)
//! start_s = 12.0
//! node = "estimator"
//! ```
//!
//! **Window.** `[start_s, end_s)` in sim seconds, half-open. Instantaneous kinds (`kidnap`,
//! `kill`) happen once at `start_s`; their `end_s` is absent (stored as `end_s = start_s`),
//! and an `end_s` different from `start_s` is a validation error.
//!
//! **TOML.** Deserialisation reads the table as a map and hands it to the same reader as
//! the SPEC parser (serde's internally tagged enums would lose `deny_unknown_fields`), so
//! every unknown key is an error naming the key and listing the allowed ones. Serialisation
//! writes the same flat table, every parameter included (defaults too).
//!
//! Checks that need the scenario are in [`crate::FaultSchedule::validate`].

use std::collections::BTreeMap;
use std::fmt;

use serde::de::{self, Deserialize, Deserializer, MapAccess, Visitor};
use serde::ser::{Serialize, SerializeMap, Serializer};

use crate::fault_error::FaultError;
use crate::fault_kind::{FaultKind, known_kinds};
use crate::kind_info::KindInfo;
use crate::params::{Params, RawValue, number_from};

/// Keys of a `[[faults]]` table besides the kind's parameters.
const WINDOW_KEYS: [&str; 3] = ["kind", "start_s", "end_s"];

/// One scheduled fault.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FaultConfig {
    /// What it does.
    pub kind: FaultKind,
    /// Start of the window \[s, sim time\]; the moment of an instantaneous fault.
    pub start_s: f64,
    /// End of the window (excluded) \[s\]; equals `start_s` for instantaneous kinds.
    pub end_s: f64,
}

impl FaultConfig {
    /// A fault active over `[start_s, end_s)`.
    pub fn new(kind: FaultKind, start_s: f64, end_s: f64) -> Self {
        Self {
            kind,
            start_s,
            end_s,
        }
    }

    /// An instantaneous fault (`kidnap`, `kill`) at `at_s`.
    pub fn at(kind: FaultKind, at_s: f64) -> Self {
        Self::new(kind, at_s, at_s)
    }

    /// True when `time_s` is in `[start_s, end_s)` (never for instantaneous kinds).
    pub fn is_active(&self, time_s: f64) -> bool {
        self.start_s <= time_s && time_s < self.end_s
    }

    /// True when the fault starts in `[t0_s, t1_s)`: how a caller stepping from `t0_s` to
    /// `t1_s` triggers a `kidnap` or `kill` exactly once.
    pub fn starts_in(&self, t0_s: f64, t1_s: f64) -> bool {
        t0_s <= self.start_s && self.start_s < t1_s
    }

    /// Checks the window and every parameter on their own (finite, in range, not a no-op).
    /// The error names the kind and the parameter; [`FaultError::at`] adds the index.
    pub fn validate(&self) -> Result<(), FaultError> {
        let invalid = |param: &'static str, reason: String| FaultError::Invalid {
            index: None,
            kind: self.kind.name(),
            param,
            reason,
        };
        let (start, end) = (self.start_s, self.end_s);
        if !start.is_finite() {
            return Err(invalid("start_s", format!("must be finite (got {start})")));
        }
        if self.kind.is_instantaneous() {
            if end != start {
                return Err(invalid(
                    "end_s",
                    format!(
                        "must be absent or equal to start_s for an instantaneous fault \
                         (got end_s = {end}, start_s = {start})"
                    ),
                ));
            }
        } else if !end.is_finite() {
            return Err(invalid("end_s", format!("must be finite (got {end})")));
        } else if end <= start {
            return Err(invalid(
                "end_s",
                format!("must be > start_s (got end_s = {end}, start_s = {start})"),
            ));
        }
        self.kind
            .check_params()
            .map_err(|violation| invalid(violation.param, violation.reason))
    }

    /// The fault described by one table of raw values (TOML) or by a parsed SPEC.
    /// `listed_keys` are the window keys an unknown-parameter error lists as allowed
    /// (the TOML ones; none for a SPEC, whose window is `@START..END`).
    pub(crate) fn from_table(
        mut table: BTreeMap<String, RawValue>,
        listed_keys: &[&str],
    ) -> Result<Self, FaultError> {
        let kind_name = match table.remove("kind") {
            None => {
                return Err(FaultError::MissingKind {
                    known: known_kinds(),
                });
            }
            Some(RawValue::Text(name) | RawValue::Spec(name)) => name,
            Some(other) => {
                return Err(FaultError::UnknownKind {
                    kind: other.to_string(),
                    known: known_kinds(),
                });
            }
        };
        let info = KindInfo::find(&kind_name).ok_or_else(|| FaultError::UnknownKind {
            kind: kind_name.clone(),
            known: known_kinds(),
        })?;
        let start_s =
            window_value(info, &mut table, "start_s")?.ok_or(FaultError::MissingParameter {
                kind: info.name,
                param: "start_s",
            })?;
        let end_s = match window_value(info, &mut table, "end_s")? {
            Some(end_s) => end_s,
            None if info.instantaneous => start_s,
            None => {
                return Err(FaultError::MissingParameter {
                    kind: info.name,
                    param: "end_s",
                });
            }
        };
        let params = Params::new(info, table, listed_keys)?;
        let kind = FaultKind::from_params(info, &params)?;
        Ok(Self {
            kind,
            start_s,
            end_s,
        })
    }
}

/// Takes `start_s` or `end_s` out of the table, as a number.
fn window_value(
    info: &'static KindInfo,
    table: &mut BTreeMap<String, RawValue>,
    key: &'static str,
) -> Result<Option<f64>, FaultError> {
    table
        .remove(key)
        .map(|raw| number_from(info.name, key, &raw))
        .transpose()
}

impl fmt::Display for FaultConfig {
    /// The SPEC form, every parameter spelt out: `ice@30..40:mu=0.2`, `kill@12:node=sim`.
    /// [`crate::parse_spec`] reads it back to the same value.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}@{}", self.kind.name(), self.start_s)?;
        if !(self.kind.is_instantaneous() && self.end_s == self.start_s) {
            write!(f, "..{}", self.end_s)?;
        }
        for (i, (name, value)) in self.kind.params().iter().enumerate() {
            let separator = if i == 0 { ':' } else { ',' };
            write!(f, "{separator}{name}={value}")?;
        }
        Ok(())
    }
}

impl Serialize for FaultConfig {
    /// The flat `[[faults]]` table: `kind`, `start_s`, `end_s` (omitted for an
    /// instantaneous fault), then every parameter.
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        let params = self.kind.params();
        let mut map = serializer.serialize_map(None)?;
        map.serialize_entry("kind", self.kind.name())?;
        map.serialize_entry("start_s", &self.start_s)?;
        if !(self.kind.is_instantaneous() && self.end_s == self.start_s) {
            map.serialize_entry("end_s", &self.end_s)?;
        }
        for (name, value) in &params {
            map.serialize_entry(name, value)?;
        }
        map.end()
    }
}

impl<'de> Deserialize<'de> for FaultConfig {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        deserializer.deserialize_map(FaultTableVisitor)
    }
}

struct FaultTableVisitor;

impl<'de> Visitor<'de> for FaultTableVisitor {
    type Value = FaultConfig;

    fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("a fault table with `kind`, `start_s`, `end_s` and the kind's parameters")
    }

    fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<FaultConfig, A::Error> {
        let mut table = BTreeMap::new();
        while let Some((key, value)) = map.next_entry::<String, RawValue>()? {
            if table.contains_key(&key) {
                return Err(de::Error::custom(format!(
                    "duplicate key `{key}` in a fault"
                )));
            }
            table.insert(key, value);
        }
        FaultConfig::from_table(table, &WINDOW_KEYS).map_err(de::Error::custom)
    }
}

#[cfg(test)]
mod tests {
    use proptest::prelude::*;
    use serde::{Deserialize, Serialize};

    use super::*;
    use crate::fault_schedule::FaultSchedule;
    use crate::kind_cases::toml_cases;
    use crate::param_words::{Axle, BusTopic, Node, Sensor};
    use crate::spec::parse_spec;

    /// How a scenario holds the section.
    #[derive(Debug, PartialEq, Serialize, Deserialize)]
    #[serde(deny_unknown_fields)]
    struct Scenario {
        #[serde(default)]
        faults: FaultSchedule,
    }

    fn parse(toml_text: &str) -> Result<Vec<FaultConfig>, String> {
        toml::from_str::<Scenario>(toml_text)
            .map(|s| s.faults.faults)
            .map_err(|e| e.to_string())
    }

    #[test]
    fn the_brief_example_parses() {
        let faults = parse(
            r#"
            [[faults]]
            kind = "lidar-dropout"
            start_s = 20.0
            end_s = 25.0

            [[faults]]
            kind = "ice"
            start_s = 30.0
            end_s = 40.0
            mu = 0.2
            "#,
        )
        .unwrap();
        assert_eq!(
            faults,
            [
                FaultConfig::new(FaultKind::LidarDropout, 20.0, 25.0),
                FaultConfig::new(FaultKind::Ice { mu: 0.2 }, 30.0, 40.0),
            ]
        );
        assert_eq!(parse("").unwrap(), []);
    }

    #[test]
    fn every_kind_parses_from_toml_as_from_its_spec() {
        // Hand-written tables, one per kind, against the SPEC of the same fault.
        let cases = toml_cases();
        let kinds: std::collections::BTreeSet<_> = cases
            .iter()
            .map(|(_, spec)| parse_spec(spec).unwrap().kind.name())
            .collect();
        assert_eq!(
            kinds.len(),
            crate::catalogue().len(),
            "a kind has no TOML case"
        );
        for (table, spec) in cases {
            let faults =
                parse(&format!("[[faults]]\n{table}\n")).unwrap_or_else(|e| panic!("{spec}: {e}"));
            assert_eq!(faults, [parse_spec(spec).unwrap()], "{spec}");
        }
    }

    #[test]
    fn an_unknown_key_is_named_even_with_every_other_key_right() {
        let error =
            parse("[[faults]]\nkind = \"ice\"\nstart_s = 1\nend_s = 2\nmu = 0.2\nbogus = 1\n")
                .unwrap_err();
        assert!(error.contains("unknown parameter `bogus`"), "{error}");
        assert!(
            error.contains("allowed: kind, start_s, end_s, mu"),
            "{error}"
        );
        // Also for a kind without parameters and for a misspelt window key.
        let error =
            parse("[[faults]]\nkind = \"lidar-dropout\"\nstart_s = 1\nend = 2\n").unwrap_err();
        assert!(
            error.contains("missing required parameter `end_s`"),
            "{error}"
        );
        let error =
            parse("[[faults]]\nkind = \"lidar-dropout\"\nstart_s = 1\nend_s = 2\nstop_s = 3\n")
                .unwrap_err();
        assert!(error.contains("unknown parameter `stop_s`"), "{error}");
        // Two unknown keys are both named.
        let error = parse("[[faults]]\nkind = \"ice\"\nstart_s = 1\nend_s = 2\na = 1\nb = 2\n")
            .unwrap_err();
        assert!(error.contains("unknown parameter `a`, `b`"), "{error}");
    }

    #[test]
    fn kind_and_window_errors_are_named() {
        let cases = [
            ("start_s = 1\nend_s = 2", "a fault has no `kind`"),
            (
                "kind = \"earthquake\"\nstart_s = 1\nend_s = 2",
                "unknown fault kind `earthquake`",
            ),
            ("kind = 3\nstart_s = 1\nend_s = 2", "unknown fault kind `3`"),
            (
                "kind = \"ice\"\nend_s = 2",
                "fault ice: missing required parameter `start_s`",
            ),
            (
                "kind = \"ice\"\nstart_s = 1",
                "fault ice: missing required parameter `end_s`",
            ),
            (
                "kind = \"ice\"\nstart_s = \"1\"\nend_s = 2",
                "`start_s` must be a number (got the string \"1\")",
            ),
        ];
        for (table, fragment) in cases {
            let error = parse(&format!("[[faults]]\n{table}\n")).unwrap_err();
            assert!(error.contains(fragment), "{table}: {error}");
        }
    }

    #[test]
    fn values_of_the_wrong_type_are_named() {
        let cases = [
            (
                "kind = \"ice\"\nstart_s = 1\nend_s = 2\nmu = \"0.2\"",
                "`mu` must be a number (got the string \"0.2\")",
            ),
            (
                "kind = \"ice\"\nstart_s = 1\nend_s = 2\nmu = true",
                "`mu` must be a number (got a boolean)",
            ),
            (
                "kind = \"ice\"\nstart_s = 1\nend_s = 2\nmu = [0.2]",
                "`mu` must be a number (got a array)",
            ),
            (
                "kind = \"latency\"\nstart_s = 1\nend_s = 2\nsensor = \"lidar\"\nticks = 1.5",
                "`ticks` must be a non-negative integer (got 1.5)",
            ),
            (
                "kind = \"landmark-missing\"\nstart_s = 1\nend_s = 2\nid = -2",
                "`id` must be a non-negative integer (got -2)",
            ),
            (
                "kind = \"stuck\"\nstart_s = 1\nend_s = 2\nsensor = 1",
                "`sensor` must be one of lidar|odometry (got 1)",
            ),
        ];
        for (table, fragment) in cases {
            let error = parse(&format!("[[faults]]\n{table}\n")).unwrap_err();
            assert!(error.contains(fragment), "{table}: {error}");
        }
        // An integer where a real is expected is fine (TOML writes 1 and 1.0 differently).
        assert_eq!(
            parse("[[faults]]\nkind = \"ice\"\nstart_s = 1\nend_s = 2\nmu = 1\n").unwrap()[0].kind,
            FaultKind::Ice { mu: 1.0 }
        );
    }

    #[test]
    fn serialisation_writes_the_flat_table() {
        let doc = Scenario {
            faults: FaultSchedule::new(vec![
                FaultConfig::new(
                    FaultKind::Latency {
                        sensor: Sensor::Lidar,
                        ticks: 3,
                    },
                    1.0,
                    2.5,
                ),
                FaultConfig::at(
                    FaultKind::Kill {
                        node: Node::Planner,
                    },
                    12.0,
                ),
            ]),
        };
        let text = toml::to_string(&doc).unwrap();
        assert_eq!(
            text,
            "[[faults]]\nkind = \"latency\"\nstart_s = 1.0\nend_s = 2.5\nsensor = \"lidar\"\nticks = 3\n\n\
             [[faults]]\nkind = \"kill\"\nstart_s = 12.0\nnode = \"planner\"\n"
        );
    }

    #[test]
    fn windows_are_half_open_and_instants_fire_once() {
        let fault = FaultConfig::new(FaultKind::LidarDropout, 20.0, 25.0);
        assert!(!fault.is_active(19.999));
        assert!(fault.is_active(20.0));
        assert!(fault.is_active(24.999));
        assert!(!fault.is_active(25.0));
        let kill = FaultConfig::at(FaultKind::Kill { node: Node::Sim }, 12.0);
        assert!(!kill.is_active(12.0));
        let fired: Vec<_> = (0..100)
            .filter(|k| kill.starts_in(f64::from(*k) * 0.2, f64::from(*k + 1) * 0.2))
            .collect();
        assert_eq!(fired, [60]);
    }

    #[test]
    fn toml_round_trip_of_some_specific_values() {
        let doc = Scenario {
            faults: FaultSchedule::new(vec![
                FaultConfig::new(
                    FaultKind::GripLoss {
                        axle: Axle::Rear,
                        scale: 0.1 + 0.2,
                    },
                    1e-9,
                    123_456.789,
                ),
                FaultConfig::new(
                    FaultKind::Drop {
                        topic: BusTopic::Estimate,
                        probability: 1.0 / 3.0,
                    },
                    0.0,
                    -0.0,
                ),
            ]),
        };
        let back: Scenario = toml::from_str(&toml::to_string(&doc).unwrap()).unwrap();
        assert_eq!(back, doc);
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(256))]

        #[test]
        fn toml_round_trip(faults in proptest::collection::vec(
            crate::kind_cases::any_fault(-1e12..1e12f64), 0..4)
        ) {
            let doc = Scenario { faults: FaultSchedule::new(faults) };
            let text = toml::to_string(&doc).map_err(|e| TestCaseError::fail(e.to_string()))?;
            let back: Scenario = toml::from_str(&text).map_err(|e| TestCaseError::fail(format!("{text}: {e}")))?;
            prop_assert_eq!(back, doc);
        }
    }
}
