//! Properties of the whole catalogue (every kind's example, flags, parameter order and
//! defaults, help lines), checked against the typed kinds and the parsers.

use std::collections::BTreeSet;

use crate::fault_kind::catalogue;
use crate::fault_schedule::FaultSchedule;
use crate::kind_cases::{expected_name, one_of_each_kind};
use crate::kind_info::KindInfo;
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
