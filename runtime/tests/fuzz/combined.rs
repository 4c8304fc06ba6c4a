//! Several edits at once, drawn by proptest (fixed seed, so CI runs the same cases): up to
//! five numbers of the seed scenario or of `[sim.vehicle]`, each scaled by up to 10^±6 (or
//! set to a fuzz value, now and then), plus up to two faults of random kinds whose numbers
//! are their example's, scaled likewise. One at a time such edits are harmless; together
//! they may not be (a tiny mass with the largest torque, a fast rate with a slow lidar).

use proptest::prelude::*;
use proptest::test_runner::{Config, RngAlgorithm, RngSeed};
use runtime::preflight::RunMode;
use runtime::scenario::{Scenario, Source};

use crate::harness::{
    FUZZ_VALUES, Leaf, Step, Verdict, edited, example_params, judge_scenario, number_leaves,
};
use crate::vehicle::seed_with_vehicle;

/// How an edit changes a number.
#[derive(Debug, Clone)]
enum Change {
    /// Times 10^exponent (the sign kept; a whole number stays whole).
    Scale(f64),
    /// One of [`FUZZ_VALUES`].
    Fuzz(&'static str),
}

fn change() -> impl Strategy<Value = Change> {
    prop_oneof![
        9 => (-6.0..6.0f64).prop_map(Change::Scale),
        1 => proptest::sample::select(FUZZ_VALUES).prop_map(Change::Fuzz),
    ]
}

impl Change {
    /// `value` changed, as TOML (and SPEC) text.
    fn apply(&self, value: &toml::Value) -> String {
        match (self, value) {
            (Change::Fuzz(text), _) => (*text).to_owned(),
            (Change::Scale(exponent), toml::Value::Integer(n)) => {
                format!("{}", (*n as f64 * 10f64.powf(*exponent)).round() as i64)
            }
            (Change::Scale(exponent), value) => {
                let number = value.as_float().or_else(|| value.as_str()?.parse().ok());
                format!("{:e}", number.unwrap_or(1.0) * 10f64.powf(*exponent))
            }
        }
    }
}

/// The value at `leaf` of `document`.
fn value_at<'a>(document: &'a toml::Value, leaf: &Leaf) -> &'a toml::Value {
    leaf.0.iter().fold(document, |node, step| match step {
        Step::Key(key) => &node[key.as_str()],
        Step::Index(index) => &node[*index],
    })
}

/// A fault SPEC: kind `kind` of the catalogue, in the short run's window, its example's
/// parameters each changed by `changes` (words kept).
fn fault_spec(kind: usize, changes: &[Change]) -> String {
    let info = &faults::catalogue()[kind % faults::catalogue().len()];
    let window = if info.instantaneous { "1" } else { "0.5..2.5" };
    let params: Vec<String> = example_params(info)
        .iter()
        .zip(changes)
        .map(|((key, value), change)| match value.parse::<f64>() {
            Ok(number) => format!("{key}={}", change.apply(&toml::Value::Float(number))),
            Err(_) => format!("{key}={value}"),
        })
        .collect();
    if params.is_empty() {
        format!("{}@{window}", info.name)
    } else {
        format!("{}@{window}:{}", info.name, params.join(","))
    }
}

fn config() -> Config {
    Config {
        cases: 512,
        rng_algorithm: RngAlgorithm::ChaCha,
        rng_seed: RngSeed::Fixed(0x6e61_6e66),
        failure_persistence: None,
        // A failing case is reported as drawn: shrinking would re-run hundreds of runs.
        max_shrink_iters: 0,
        ..Config::default()
    }
}

proptest! {
    #![proptest_config(config())]

    #[test]
    fn several_edits_and_faults_at_once_are_refused_or_run_clean(
        picks in proptest::collection::vec((any::<prop::sample::Index>(), change()), 1..=5),
        faults in proptest::collection::vec(
            (any::<usize>(), proptest::collection::vec(change(), 5)), 0..=2),
    ) {
        let document = seed_with_vehicle();
        let leaves = number_leaves(&document);
        let edits: Vec<(&Leaf, String)> = picks
            .iter()
            .map(|(index, change)| {
                let leaf = index.get(&leaves);
                (leaf, change.apply(value_at(&document, leaf)))
            })
            .collect();
        let edits: Vec<(&Leaf, &str)> =
            edits.iter().map(|(leaf, value)| (*leaf, value.as_str())).collect();
        let specs: Vec<String> =
            faults.iter().map(|(kind, changes)| fault_spec(*kind, changes)).collect();
        let text = edited(&document, &edits);
        // As `bikeloop run FILE --fault SPEC...` reads them; a SPEC the parser refuses is
        // that flag's exit 2.
        let verdict = judge_scenario(
            || {
                let mut scenario = Scenario::from_toml(&text, &Source::BuiltIn)?;
                for spec in &specs {
                    scenario.faults.faults.push(faults::parse_spec(spec)?);
                }
                Ok(scenario)
            },
            RunMode::InProcess,
        );
        let input: Vec<String> =
            edits.iter().map(|(leaf, value)| format!("{leaf} = {value}")).collect();
        prop_assert!(
            !matches!(verdict, Verdict::Finding(_)),
            "{input:?} with --fault {specs:?}: {verdict:?}"
        );
    }
}
