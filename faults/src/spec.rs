//! [`parse_spec`]: the `--fault SPEC` grammar.
//!
//! ```text
//! SPEC   = KIND "@" START [ ".." END ] [ ":" PARAMS ]
//! PARAMS = KEY "=" VALUE { "," KEY "=" VALUE }
//! ```
//!
//! e.g. `lidar-dropout@20..25`, `ice@30..40:mu=0.2`,
//! `drop@10..30:topic=odometry,probability=0.2`, `kill@12:node=estimator`,
//! `kidnap@30:dx_m=5`. Times are sim seconds. `..END` is required for windowed kinds and
//! omitted for instantaneous ones. Parameters not given take the catalogue's defaults.
//!
//! The parameters go through the same reader as the TOML form, so a SPEC and a
//! `[[faults]]` table accept the same keys. Ranges are checked later, by
//! [`crate::FaultConfig::validate`] / [`crate::FaultSchedule::validate`].

use std::collections::BTreeMap;

use crate::fault_config::FaultConfig;
use crate::fault_error::FaultError;
use crate::fault_kind::catalogue;
use crate::kind_info::KindInfo;
use crate::params::RawValue;

/// Parses one `--fault` SPEC (see the module doc for the grammar).
pub fn parse_spec(spec: &str) -> Result<FaultConfig, FaultError> {
    let syntax = |reason: &str| FaultError::Syntax {
        spec: spec.to_owned(),
        reason: reason.to_owned(),
    };
    let (kind, rest) = spec
        .split_once('@')
        .ok_or_else(|| syntax("no `@` between the kind and the time"))?;
    let kind = kind.trim();
    if kind.is_empty() {
        return Err(syntax("no kind before `@`"));
    }
    let (window, params) = match rest.split_once(':') {
        Some((window, params)) => (window, Some(params)),
        None => (rest, None),
    };
    let (start, end) = match window.split_once("..") {
        Some((start, end)) => (start.trim(), Some(end.trim())),
        None => (window.trim(), None),
    };
    if start.is_empty() {
        return Err(syntax("no start time after `@`"));
    }
    if end.is_some_and(|end| end.is_empty() || end.starts_with('.')) {
        return Err(syntax("the end time after `..` is missing or malformed"));
    }

    let mut table = BTreeMap::new();
    table.insert("kind".to_owned(), RawValue::Spec(kind.to_owned()));
    table.insert("start_s".to_owned(), RawValue::Spec(start.to_owned()));
    if let Some(end) = end {
        table.insert("end_s".to_owned(), RawValue::Spec(end.to_owned()));
    }
    if let Some(params) = params {
        for pair in params.split(',') {
            let (key, value) = pair
                .split_once('=')
                .ok_or_else(|| syntax(&format!("parameter `{}` has no `=value`", pair.trim())))?;
            let (key, value) = (key.trim(), value.trim());
            if key.is_empty() || value.is_empty() {
                return Err(syntax(&format!("empty key or value in `{}`", pair.trim())));
            }
            if matches!(key, "kind" | "start_s" | "end_s") {
                return Err(syntax(&format!(
                    "`{key}` is given by KIND@START..END, not as a parameter"
                )));
            }
            if table
                .insert(key.to_owned(), RawValue::Spec(value.to_owned()))
                .is_some()
            {
                return Err(syntax(&format!("parameter `{key}` is given twice")));
            }
        }
    }

    // A windowed kind without `..END` is a syntax error here (a TOML table says `end_s`).
    if end.is_none() && KindInfo::find(kind).is_some_and(|info| !info.instantaneous) {
        let instantaneous: Vec<&str> = catalogue()
            .iter()
            .filter(|info| info.instantaneous)
            .map(|info| info.name)
            .collect();
        return Err(syntax(&format!(
            "`{kind}` needs a window START..END (only {} take a single time)",
            instantaneous.join(" and ")
        )));
    }
    FaultConfig::from_table(table, &[])
}

#[cfg(test)]
mod tests {
    use proptest::prelude::*;

    use super::*;
    use crate::fault_kind::FaultKind;
    use crate::kind_cases::{any_fault, finite, spec_cases};
    use crate::param_words::{BusTopic, Node};

    fn kind_of(spec: &str) -> FaultKind {
        parse_spec(spec)
            .unwrap_or_else(|e| panic!("{spec}: {e}"))
            .kind
    }

    #[test]
    fn the_issue_and_brief_examples_parse_to_the_expected_values() {
        let dropout = parse_spec("lidar-dropout@20..25").unwrap();
        assert_eq!(
            dropout,
            FaultConfig::new(FaultKind::LidarDropout, 20.0, 25.0)
        );
        assert_eq!(
            parse_spec("ice@30..40:mu=0.2").unwrap(),
            FaultConfig::new(FaultKind::Ice { mu: 0.2 }, 30.0, 40.0)
        );
        assert_eq!(
            parse_spec("drop@10..30:topic=odometry,probability=0.2").unwrap(),
            FaultConfig::new(
                FaultKind::Drop {
                    topic: BusTopic::Odometry,
                    probability: 0.2
                },
                10.0,
                30.0
            )
        );
        assert_eq!(
            parse_spec("kill@12:node=estimator").unwrap(),
            FaultConfig::at(
                FaultKind::Kill {
                    node: Node::Estimator
                },
                12.0
            )
        );
        assert_eq!(
            parse_spec("kidnap@30:dx_m=5").unwrap(),
            FaultConfig::at(
                FaultKind::Kidnap {
                    dx_m: 5.0,
                    dy_m: 0.0,
                    dheading_deg: 0.0
                },
                30.0
            )
        );
    }

    #[test]
    fn every_kind_parses_with_all_its_parameters() {
        let cases = spec_cases();
        assert_eq!(cases.len(), crate::catalogue().len());
        for (spec, expected) in cases {
            assert_eq!(kind_of(spec), expected, "{spec}");
        }
    }

    #[test]
    fn missing_defaults_are_filled_and_spaces_are_allowed() {
        assert_eq!(kind_of("ice@30..40"), FaultKind::Ice { mu: 0.2 });
        assert_eq!(
            kind_of(" outliers @ 1 .. 2 : max_range_m = 10 "),
            FaultKind::Outliers {
                probability: 0.1,
                max_range_m: 10.0
            }
        );
        let window = parse_spec("ice@1.5..2.25").unwrap();
        assert_eq!((window.start_s, window.end_s), (1.5, 2.25));
    }

    #[test]
    fn a_missing_required_parameter_is_named() {
        assert_eq!(
            parse_spec("landmark-missing@0..10").unwrap_err(),
            FaultError::MissingParameter {
                kind: "landmark-missing",
                param: "id"
            }
        );
        assert_eq!(
            parse_spec("patch@0..10:x_m=1").unwrap_err(),
            FaultError::MissingParameter {
                kind: "patch",
                param: "y_m"
            }
        );
    }

    #[test]
    fn an_unknown_parameter_lists_the_allowed_ones() {
        let error = parse_spec("ice@30..40:muu=0.2").unwrap_err();
        assert_eq!(
            error,
            FaultError::UnknownParameter {
                kind: "ice",
                param: "muu".to_owned(),
                allowed: "mu".to_owned()
            }
        );
        assert_eq!(
            error.to_string(),
            "fault ice: unknown parameter `muu` (allowed: mu)"
        );
        let error = parse_spec("lidar-dropout@1..2:x=1").unwrap_err();
        assert!(error.to_string().contains("(allowed: none)"), "{error}");
        let error = parse_spec("drop@1..2:topic=lidar,prob=0.1").unwrap_err();
        assert!(
            error.to_string().contains("allowed: topic, probability"),
            "{error}"
        );
    }

    #[test]
    fn an_unknown_kind_lists_the_known_ones() {
        let error = parse_spec("earthquake@1..2").unwrap_err();
        let FaultError::UnknownKind { kind, known } = &error else {
            panic!("{error:?}");
        };
        assert_eq!(kind, "earthquake");
        for info in crate::catalogue() {
            assert!(known.contains(info.name), "{known}");
        }
    }

    #[test]
    fn bad_values_name_the_parameter_and_what_is_allowed() {
        let cases = [
            (
                "ice@1..2:mu=slippery",
                "mu",
                "must be a number (got `slippery`)",
            ),
            ("ice@x..2", "start_s", "must be a number (got `x`)"),
            ("ice@1..2..3", "end_s", "must be a number (got `2..3`)"),
            (
                "drop@1..2:topic=gps",
                "topic",
                "must be one of odometry|lidar|estimate|command (got `gps`)",
            ),
            (
                "latency@1..2:sensor=lidar,ticks=1.5",
                "ticks",
                "must be a non-negative integer (got `1.5`)",
            ),
            (
                "landmark-missing@1..2:id=-1",
                "id",
                "must be a non-negative integer (got `-1`)",
            ),
            (
                "grip-loss@1..2:axle=middle",
                "axle",
                "must be one of front|rear (got `middle`)",
            ),
        ];
        for (spec, param, reason) in cases {
            let error = parse_spec(spec).unwrap_err();
            let FaultError::BadValue {
                param: got_param,
                reason: got_reason,
                ..
            } = &error
            else {
                panic!("{spec}: {error:?}");
            };
            assert_eq!(
                (got_param.as_str(), got_reason.as_str()),
                (param, reason),
                "{spec}"
            );
        }
    }

    #[test]
    fn syntax_errors_say_what_is_wrong() {
        let cases = [
            ("ice", "no `@`"),
            ("@1..2", "no kind"),
            ("ice@", "no start time"),
            ("ice@1..", "end time"),
            ("ice@30...40", "end time"),
            ("ice@1..2:mu", "has no `=value`"),
            ("ice@1..2:mu=", "empty key or value"),
            ("ice@1..2:", "has no `=value`"),
            ("ice@1..2:mu=0.1,mu=0.2", "given twice"),
            ("ice@1..2:end_s=3", "given by KIND@START..END"),
            ("ice@30:mu=0.2", "needs a window START..END"),
        ];
        for (spec, fragment) in cases {
            let error = parse_spec(spec).unwrap_err();
            assert!(
                matches!(error, FaultError::Syntax { .. }),
                "{spec}: {error:?}"
            );
            let message = error.to_string();
            assert!(message.contains(fragment), "{spec}: {message}");
            assert!(message.contains(&format!("`{spec}`")), "{spec}: {message}");
        }
    }

    #[test]
    fn display_prints_the_spec_form_with_every_parameter() {
        assert_eq!(
            parse_spec("ice@30..40").unwrap().to_string(),
            "ice@30..40:mu=0.2"
        );
        assert_eq!(
            parse_spec("kidnap@30:dx_m=5").unwrap().to_string(),
            "kidnap@30:dx_m=5,dy_m=0,dheading_deg=0"
        );
        assert_eq!(
            parse_spec("lidar-dropout@20.5..25").unwrap().to_string(),
            "lidar-dropout@20.5..25"
        );
        assert_eq!(
            parse_spec("drop@10..30:probability=0.25,topic=estimate")
                .unwrap()
                .to_string(),
            "drop@10..30:topic=estimate,probability=0.25"
        );
        // An (invalid) instantaneous fault with an end keeps it, so nothing is lost.
        assert_eq!(
            parse_spec("kill@12..15:node=sim").unwrap().to_string(),
            "kill@12..15:node=sim"
        );
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(512))]

        #[test]
        fn display_then_parse_gives_the_same_fault(fault in any_fault(finite())) {
            let spec = fault.to_string();
            let parsed = parse_spec(&spec).map_err(|e| TestCaseError::fail(format!("{spec}: {e}")))?;
            prop_assert_eq!(parsed, fault, "{}", spec);
        }
    }
}
