//! Every fault kind's parameters and times, each set to each of [`FUZZ_VALUES`] (as SPEC
//! text) and to a few in-range extremes, through `faults::parse_spec` (what `--fault`
//! reads) and the schedule's checks against the seed scenario (in [`preflight`]), then a
//! short run. Process faults (kill, hang) are checked for a multi-process run, and not run.
//!
//! [`preflight`]: runtime::preflight::preflight

use faults::{FaultGroup, KindInfo};
use runtime::preflight::RunMode;
use runtime::scenario::Scenario;

use crate::harness::{FUZZ_VALUES, Verdict, assert_no_findings, example_params, judge_scenario};

/// The window every spec gets unless its times are the edit: inside the short run.
const WINDOW: (&str, &str) = ("0.5", "2.5");

/// Values a parameter or time is set to besides [`FUZZ_VALUES`]: in range for many, and at
/// the ends of what the checks allow.
const EXTREMES: &[&str] = &[
    "1e-9", "0.999999", "1", "1000", "1e6", "-1e6", "360", "-360",
];

/// One fault SPEC: a kind, its times and its parameters, in order.
struct Spec {
    info: &'static KindInfo,
    start: String,
    end: Option<String>,
    params: Vec<(String, String)>,
}

impl Spec {
    /// The kind's example, moved into [`WINDOW`].
    fn example(info: &'static KindInfo) -> Spec {
        let params = example_params(info)
            .into_iter()
            .map(|(key, value)| (key.to_owned(), value.to_owned()))
            .collect();
        Spec {
            info,
            start: WINDOW.0.to_owned(),
            end: (!info.instantaneous).then(|| WINDOW.1.to_owned()),
            params,
        }
    }

    /// This spec with parameter `key` set to `value` (added when the example leaves it out).
    fn with_param(&self, key: &str, value: &str) -> Spec {
        let mut params: Vec<(String, String)> = self
            .params
            .iter()
            .filter(|(k, _)| k != key)
            .cloned()
            .collect();
        params.push((key.to_owned(), value.to_owned()));
        Spec {
            params,
            start: self.start.clone(),
            end: self.end.clone(),
            ..*self
        }
    }

    fn text(&self) -> String {
        let mut text = format!("{}@{}", self.info.name, self.start);
        if let Some(end) = &self.end {
            text += &format!("..{end}");
        }
        if !self.params.is_empty() {
            let pairs: Vec<String> = self
                .params
                .iter()
                .map(|(k, v)| format!("{k}={v}"))
                .collect();
            text += &format!(":{}", pairs.join(","));
        }
        text
    }
}

/// The values an edit tries, as SPEC text (a SPEC's string needs no quotes).
fn values() -> Vec<String> {
    FUZZ_VALUES
        .iter()
        .chain(EXTREMES)
        .map(|value| value.trim_matches('"').to_owned())
        .collect()
}

/// The seed scenario with `spec` added, as `bikeloop run --fault SPEC` makes it.
fn with_fault(spec: &str) -> anyhow::Result<Scenario> {
    let mut scenario = Scenario::seed()?;
    scenario.faults.faults.push(faults::parse_spec(spec)?);
    Ok(scenario)
}

/// Judges `spec` for the run mode its kind needs; its refusal must name `key`.
fn judge_spec(spec: &Spec, key: &str) -> Option<String> {
    let mode = if spec.info.group == FaultGroup::Process {
        RunMode::MultiProcess
    } else {
        RunMode::InProcess
    };
    let text = spec.text();
    let verdict: Verdict = judge_scenario(|| with_fault(&text), mode);
    verdict.finding_naming(key)
}

#[test]
fn every_fault_parameter_and_time_set_to_each_fuzz_value_is_refused_or_runs_clean() {
    let catalogue = faults::catalogue();
    assert!(catalogue.len() >= 20, "{} kinds", catalogue.len());
    let values = values();
    let mut findings = Vec::new();
    let mut tried = 0;
    for info in catalogue {
        let example = Spec::example(info);
        assert_eq!(judge_spec(&example, info.name), None, "{}", example.text());
        for value in &values {
            let mut edits: Vec<(Spec, &str)> = info
                .params
                .iter()
                .map(|param| (example.with_param(param.name, value), param.name))
                .collect();
            edits.push((
                Spec {
                    start: value.clone(),
                    ..Spec::example(info)
                },
                info.name,
            ));
            if !info.instantaneous {
                edits.push((
                    Spec {
                        end: Some(value.clone()),
                        ..Spec::example(info)
                    },
                    info.name,
                ));
            }
            for (spec, key) in edits {
                tried += 1;
                if let Some(what) = judge_spec(&spec, key) {
                    findings.push((format!("--fault {}", spec.text()), what));
                }
            }
        }
    }
    assert_no_findings("fault specs", tried, &findings);
}
