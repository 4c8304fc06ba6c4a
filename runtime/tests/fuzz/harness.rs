//! What every fuzz family shares: the values an edit sets, the number leaves of a TOML
//! document, the edit itself, and [`judge`], which puts one scenario text through what
//! `bikeloop check` and `bikeloop run --in-process` do and says whether the property holds.
//!
//! The property: the input is refused with an error (the exit 2 path: the parser,
//! [`Scenario::from_toml`], [`preflight`]), or its run, cut to [`SHORT_RUN_S`] of sim time,
//! ends within [`RUN_DEADLINE`] without a panic, an error or a non-finite figure in the
//! outcome (what `summary.json` is written from).

use std::panic::{AssertUnwindSafe, catch_unwind};
use std::sync::mpsc;
use std::time::Duration;

use runtime::mission::run_in_process;
use runtime::preflight::{RunMode, preflight};
use runtime::scenario::{Scenario, Source};

/// The values each number is set to, as TOML text: zero, minus one, the largest and
/// smallest doubles, NaN, the infinities, a subnormal-scale value, 2^63 (as an integer it
/// does not fit TOML's i64; as a float it does not fit any count), i64::MAX, and a string.
pub const FUZZ_VALUES: &[&str] = &[
    "0",
    "-1",
    "1e308",
    "-1e308",
    "nan",
    "inf",
    "-inf",
    "1e-300",
    "9223372036854775808",
    "9.223372036854775808e18",
    "9223372036854775807",
    "\"x\"",
];

/// The sim time an accepted input runs for [s]: long enough for the robot to start,
/// scans to be fused and faults placed early to act. `BIKELOOP_FUZZ_RUN_S` sets another
/// (e.g. 200 for whole missions, a deeper search than CI has time for).
pub const SHORT_RUN_S: f64 = 3.0;

/// [`SHORT_RUN_S`], or `BIKELOOP_FUZZ_RUN_S` when set.
fn run_s() -> f64 {
    std::env::var("BIKELOOP_FUZZ_RUN_S")
        .ok()
        .and_then(|text| text.parse().ok())
        .unwrap_or(SHORT_RUN_S)
}

/// How long a short run may take on a loaded machine before it counts as a hang (a
/// short seed run takes a few milliseconds).
pub const RUN_DEADLINE: Duration = Duration::from_secs(20);

/// One step of a path into a TOML document.
#[derive(Debug, Clone, PartialEq)]
pub enum Step {
    /// A table's key.
    Key(String),
    /// An array's element.
    Index(usize),
}

/// A path to a value, e.g. `sim.landmarks[2].x`.
#[derive(Debug, Clone, PartialEq)]
pub struct Leaf(pub Vec<Step>);

impl std::fmt::Display for Leaf {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        for (i, step) in self.0.iter().enumerate() {
            match step {
                Step::Key(key) if i == 0 => write!(f, "{key}")?,
                Step::Key(key) => write!(f, ".{key}")?,
                Step::Index(index) => write!(f, "[{index}]")?,
            }
        }
        Ok(())
    }
}

/// Every integer and float leaf of `value`, depth first, in document order.
pub fn number_leaves(value: &toml::Value) -> Vec<Leaf> {
    fn walk(value: &toml::Value, path: &mut Vec<Step>, into: &mut Vec<Leaf>) {
        match value {
            toml::Value::Integer(_) | toml::Value::Float(_) => into.push(Leaf(path.clone())),
            toml::Value::Table(table) => {
                for (key, value) in table {
                    path.push(Step::Key(key.clone()));
                    walk(value, path, into);
                    path.pop();
                }
            }
            toml::Value::Array(array) => {
                for (index, value) in array.iter().enumerate() {
                    path.push(Step::Index(index));
                    walk(value, path, into);
                    path.pop();
                }
            }
            _ => {}
        }
    }
    let mut leaves = Vec::new();
    walk(value, &mut Vec::new(), &mut leaves);
    leaves
}

/// A placeholder that no scenario contains, replaced by the edit's text after printing.
const PLACEHOLDER: &str = "@@fuzz-value@@";

/// `document` printed as TOML with each leaf of `edits` set to its TOML text (which may
/// be anything, a value TOML cannot hold included: the text is put in after printing).
pub fn edited(document: &toml::Value, edits: &[(&Leaf, &str)]) -> String {
    let mut document = document.clone();
    for (index, (leaf, _)) in edits.iter().enumerate() {
        let mut node = &mut document;
        for step in &leaf.0 {
            node = match step {
                Step::Key(key) => node.get_mut(key.as_str()),
                Step::Index(index) => node.get_mut(*index),
            }
            .unwrap_or_else(|| panic!("{leaf} is not in the document"));
        }
        *node = toml::Value::String(format!("{PLACEHOLDER}{index}"));
    }
    let mut text = toml::to_string(&document).expect("a TOML document prints");
    for (index, (_, value)) in edits.iter().enumerate() {
        text = text.replace(&format!("\"{PLACEHOLDER}{index}\""), value);
    }
    text
}

/// What became of one input.
#[derive(Debug, Clone, PartialEq)]
pub enum Verdict {
    /// Refused before anything ran, with this message.
    Refused(String),
    /// Ran to its end (the short limit, or the mission's own end).
    Ran,
    /// The property does not hold: what happened.
    Finding(String),
}

impl Verdict {
    /// What breaks the property for an edit of `leaf`: a finding, or a refusal whose
    /// message does not name the edited key.
    pub fn finding(&self, leaf: &Leaf) -> Option<String> {
        let key = leaf.0.iter().rev().find_map(|step| match step {
            Step::Key(key) => Some(key.as_str()),
            Step::Index(_) => None,
        });
        self.finding_naming(key.unwrap_or_default())
    }

    /// What breaks the property for an input whose refusal must name `key`.
    pub fn finding_naming(&self, key: &str) -> Option<String> {
        match self {
            Verdict::Ran => None,
            Verdict::Finding(what) => Some(what.clone()),
            Verdict::Refused(message) => (!message.contains(key))
                .then(|| format!("refused without naming `{key}`: {message}")),
        }
    }
}

/// Puts one scenario text through the checks `bikeloop check` makes and, when they accept
/// it, a short in-process run, with `mode`'s fault rules (see the module doc).
pub fn judge(text: &str, mode: RunMode) -> Verdict {
    judge_scenario(|| Ok(Scenario::from_toml(text, &Source::BuiltIn)?), mode)
}

/// [`judge`] for the scenario `build` makes (its error is a refusal, as the command line's
/// own reading of its input is).
pub fn judge_scenario(build: impl FnOnce() -> anyhow::Result<Scenario>, mode: RunMode) -> Verdict {
    let checked = guarded(|| {
        let scenario = build()?;
        preflight(&scenario, mode)?;
        anyhow::Ok(scenario)
    });
    let mut scenario = match checked {
        Err(panic) => return Verdict::Finding(format!("the checks panicked: {panic}")),
        Ok(Err(err)) => return Verdict::Refused(format!("{err:#}")),
        Ok(Ok(scenario)) => scenario,
    };
    if mode == RunMode::MultiProcess && has_process_faults(&scenario) {
        // Kill and hang need node processes: the check is all that runs here.
        return Verdict::Ran;
    }
    scenario.sim.time_limit_s = scenario.sim.time_limit_s.min(run_s());
    run_short(scenario)
}

/// True when the schedule has a fault only a multi-process run carries out.
fn has_process_faults(scenario: &Scenario) -> bool {
    scenario
        .faults
        .faults
        .iter()
        .any(|fault| fault.kind.info().group == faults::FaultGroup::Process)
}

/// Runs `scenario` in process on a thread of its own, within [`RUN_DEADLINE`].
fn run_short(scenario: Scenario) -> Verdict {
    let (sender, receiver) = mpsc::channel();
    std::thread::spawn(move || {
        let _ = sender.send(guarded(|| run_in_process(&scenario)));
    });
    match receiver.recv_timeout(RUN_DEADLINE) {
        Err(_) => Verdict::Finding(format!(
            "the run did not end within {RUN_DEADLINE:?} (a hang)"
        )),
        Ok(Err(panic)) => Verdict::Finding(format!("the run panicked: {panic}")),
        Ok(Ok(Err(err))) => Verdict::Finding(format!("the checks passed, the run failed: {err:#}")),
        Ok(Ok(Ok(outcome))) => {
            let figures = toml::Value::try_from(&outcome).expect("an outcome prints as TOML");
            let bad = non_finite_figures(&figures);
            if bad.is_empty() {
                Verdict::Ran
            } else {
                Verdict::Finding(format!("non-finite figures in the outcome: {bad:?}"))
            }
        }
    }
}

/// The paths of the NaN and infinite floats in `figures`.
fn non_finite_figures(figures: &toml::Value) -> Vec<String> {
    number_leaves(figures)
        .into_iter()
        .filter(|leaf| {
            let mut node = figures;
            for step in &leaf.0 {
                node = match step {
                    Step::Key(key) => &node[key.as_str()],
                    Step::Index(index) => &node[*index],
                };
            }
            node.as_float().is_some_and(|value| !value.is_finite())
        })
        .map(|leaf| leaf.to_string())
        .collect()
}

/// `f()`, or the message of its panic.
fn guarded<T>(f: impl FnOnce() -> T) -> Result<T, String> {
    catch_unwind(AssertUnwindSafe(f)).map_err(|payload| {
        payload
            .downcast_ref::<String>()
            .cloned()
            .or_else(|| payload.downcast_ref::<&str>().map(|s| (*s).to_owned()))
            .unwrap_or_else(|| "a panic without a message".to_owned())
    })
}

/// Each of `leaves` of `document` set to each of `values` in turn and judged for an
/// in-process run: the findings, as (the edit, what broke).
pub fn each_leaf_set_to_each_value(
    document: &toml::Value,
    leaves: &[Leaf],
    values: &[&str],
) -> Vec<(String, String)> {
    let mut findings = Vec::new();
    for leaf in leaves {
        for value in values {
            let verdict = judge(&edited(document, &[(leaf, value)]), RunMode::InProcess);
            if let Some(what) = verdict.finding(leaf) {
                findings.push((format!("{leaf} = {value}"), what));
            }
        }
    }
    findings
}

/// The (key, value) parameters of a fault kind's example SPEC, in order.
pub fn example_params(info: &faults::KindInfo) -> Vec<(&'static str, &'static str)> {
    info.example_spec
        .split_once(':')
        .map(|(_, params)| {
            params
                .split(',')
                .filter_map(|pair| pair.split_once('='))
                .collect()
        })
        .unwrap_or_default()
}

/// Fails the test with every finding, one line each, and says how many inputs were tried.
pub fn assert_no_findings(family: &str, tried: usize, findings: &[(String, String)]) {
    let report: Vec<String> = findings
        .iter()
        .map(|(input, what)| format!("  {input}: {what}"))
        .collect();
    assert!(
        findings.is_empty(),
        "{family}: {} of {tried} inputs broke the property:\n{}",
        findings.len(),
        report.join("\n")
    );
}
