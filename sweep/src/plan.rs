//! [`SweepPlan`]: every scenario of a sweep, built and validated before anything runs.
//!
//! The plan is the cartesian product of the `--set` lists (the first flag varies slowest),
//! each [`Setting`] run once per seed of a [`SeedRange`]. Each value is first checked alone
//! against the base scenario, so an error names the one key and value at fault; then each
//! combination is checked (cross-key rules). It does not run anything.

use std::ops::Range;

use super::SweepError;
use super::set_arg::{SetArg, SetValue, set_path};
use runtime::scenario::{Scenario, Source};

/// `--seeds A..B` (seeds A to B - 1) or `--seeds N` (the one seed N).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SeedRange(pub Range<u64>);

impl SeedRange {
    /// Parses `A..B` with A < B, or a single number.
    pub fn parse(arg: &str) -> Result<SeedRange, SweepError> {
        let error = |message: &str| SweepError::Seeds {
            arg: arg.to_owned(),
            message: message.to_owned(),
        };
        let number = |text: &str| {
            text.trim().parse::<u64>().map_err(|_| {
                error("expected A..B (seeds A to B-1) or one seed N, with whole numbers >= 0")
            })
        };
        match arg.split_once("..") {
            Some((start, end)) => {
                let (start, end) = (number(start)?, number(end)?);
                if start >= end {
                    return Err(error("A..B needs A < B (it means seeds A to B-1)"));
                }
                Ok(SeedRange(start..end))
            }
            None => {
                let seed = number(arg)?;
                Ok(SeedRange(seed..seed.saturating_add(1)))
            }
        }
    }
}

/// One combination of `--set` values.
#[derive(Debug, Clone, PartialEq)]
pub struct Setting {
    /// The value of each key, in the order of [`SweepPlan::keys`].
    pub values: Vec<SetValue>,
    /// The validated scenario with these values (its seed is replaced per run).
    pub scenario: Scenario,
}

/// One run of the sweep.
#[derive(Debug, Clone)]
pub struct RunSpec {
    /// Position in the plan (setting-major, seed-minor).
    pub index: usize,
    /// Index into [`SweepPlan::settings`].
    pub setting: usize,
    /// The run's seed.
    pub seed: u64,
}

/// Every setting and seed of a sweep.
#[derive(Debug, Clone)]
pub struct SweepPlan {
    /// The `--set` keys, in flag order.
    pub keys: Vec<String>,
    /// The settings, first key slowest.
    pub settings: Vec<Setting>,
    /// The seeds each setting runs with.
    pub seeds: Vec<u64>,
}

impl SweepPlan {
    /// Builds every setting from the base scenario text and validates it.
    pub fn new(
        base_text: &str,
        source: &Source,
        sets: &[SetArg],
        seeds: &SeedRange,
    ) -> Result<SweepPlan, SweepError> {
        let base: toml::Table = toml::from_str(base_text)
            .map_err(|err| SweepError::Base(format!("{source}: {}", err.to_string().trim_end())))?;
        for (i, set) in sets.iter().enumerate() {
            if sets[..i].iter().any(|earlier| earlier.key == set.key) {
                return Err(SweepError::SetSyntax {
                    arg: set.key.clone(),
                    message: "the key is given twice; list every value in one --set".to_owned(),
                });
            }
            for value in &set.values {
                build(&base, source, &[(set.key.as_str(), value)]).map_err(|message| {
                    SweepError::SetValue {
                        key: set.key.clone(),
                        value: value.text.clone(),
                        message,
                    }
                })?;
            }
        }
        let mut settings = Vec::new();
        for combination in cartesian(sets) {
            let pairs: Vec<(&str, &SetValue)> = sets
                .iter()
                .zip(&combination)
                .map(|(set, value)| (set.key.as_str(), *value))
                .collect();
            let scenario =
                build(&base, source, &pairs).map_err(|message| SweepError::Combination {
                    setting: label_of(&pairs),
                    message,
                })?;
            settings.push(Setting {
                values: combination.into_iter().cloned().collect(),
                scenario,
            });
        }
        Ok(SweepPlan {
            keys: sets.iter().map(|s| s.key.clone()).collect(),
            settings,
            seeds: seeds.0.clone().collect(),
        })
    }

    /// Every run, setting-major, seed-minor.
    pub fn runs(&self) -> Vec<RunSpec> {
        (0..self.run_count())
            .filter_map(|index| self.run(index))
            .collect()
    }

    /// How many runs the plan has: settings times seeds.
    pub fn run_count(&self) -> usize {
        self.settings.len() * self.seeds.len()
    }

    /// Run `index` of the plan (setting-major, seed-minor); `None` past the end.
    pub fn run(&self, index: usize) -> Option<RunSpec> {
        let setting = index.checked_div(self.seeds.len())?;
        (setting < self.settings.len()).then(|| RunSpec {
            index,
            setting,
            seed: self.seeds[index % self.seeds.len()],
        })
    }

    /// The scenario of one run: its setting's, with the run's seed.
    pub fn scenario(&self, run: &RunSpec) -> Option<Scenario> {
        self.settings.get(run.setting).map(|setting| {
            let mut scenario = setting.scenario.clone();
            scenario.seed = run.seed;
            scenario
        })
    }

    /// `key=value key=value` of a setting, or `(base scenario)` without `--set`.
    pub fn label(&self, setting: usize) -> String {
        match self.settings.get(setting) {
            Some(s) if !self.keys.is_empty() => {
                let pairs: Vec<(&str, &SetValue)> = self
                    .keys
                    .iter()
                    .map(String::as_str)
                    .zip(s.values.iter())
                    .collect();
                label_of(&pairs)
            }
            _ => "(base scenario)".to_owned(),
        }
    }
}

/// The base scenario with `pairs` applied, parsed and validated by `Scenario::from_toml`.
/// An integer at a key the file does not hold is retried as a float when the scenario
/// refuses it as an integer (most numeric keys are `f64`).
fn build(
    base: &toml::Table,
    source: &Source,
    pairs: &[(&str, &SetValue)],
) -> Result<Scenario, String> {
    let attempt = |integers_as_floats: bool| -> Result<Scenario, String> {
        let mut table = base.clone();
        for (key, value) in pairs {
            let value = match value.value {
                toml::Value::Integer(i) if integers_as_floats => toml::Value::Float(i as f64),
                ref other => other.clone(),
            };
            set_path(&mut table, key, &value)?;
        }
        let text = toml::to_string(&table).map_err(|err| err.to_string())?;
        Scenario::from_toml(&text, source).map_err(|err| err.to_string())
    };
    attempt(false).or_else(|first| {
        let has_integer = pairs
            .iter()
            .any(|(_, v)| matches!(v.value, toml::Value::Integer(_)));
        if has_integer {
            attempt(true).map_err(|_| first)
        } else {
            Err(first)
        }
    })
}

/// Every combination of one value per flag, the first flag varying slowest.
fn cartesian(sets: &[SetArg]) -> Vec<Vec<&SetValue>> {
    let mut combinations: Vec<Vec<&SetValue>> = vec![Vec::new()];
    for set in sets {
        combinations = combinations
            .into_iter()
            .flat_map(|prefix| {
                set.values.iter().map(move |value| {
                    let mut next = prefix.clone();
                    next.push(value);
                    next
                })
            })
            .collect();
    }
    combinations
}

fn label_of(pairs: &[(&str, &SetValue)]) -> String {
    pairs
        .iter()
        .map(|(key, value)| format!("{key}={}", value.text))
        .collect::<Vec<_>>()
        .join(" ")
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_plans::seed_plan as plan;

    #[test]
    fn seed_ranges() {
        assert_eq!(SeedRange::parse("0..3").expect("range").0, 0..3);
        assert_eq!(SeedRange::parse("7").expect("one").0, 7..8);
        for bad in ["3..3", "5..2", "a..3", "-1..2", "1..", ""] {
            assert!(SeedRange::parse(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn grid_is_the_cartesian_product_times_seeds() {
        let plan = plan(
            &["controller.carrot_distance=1,10,100", "controller.gain=1,4"],
            "0..3",
        )
        .expect("plan");
        assert_eq!(plan.settings.len(), 6);
        let runs = plan.runs();
        assert_eq!(runs.len(), 18);
        assert_eq!(
            runs.iter()
                .take(4)
                .map(|r| (r.setting, r.seed))
                .collect::<Vec<_>>(),
            vec![(0, 0), (0, 1), (0, 2), (1, 0)]
        );
        // First flag slowest: setting 1 is distance 1, gain 4.
        let s1 = plan.scenario(&runs[3]).expect("scenario");
        assert_eq!(s1.controller.carrot_distance, 1.0);
        assert_eq!(s1.controller.gain, 4.0);
        assert_eq!(s1.seed, 0);
        let last = plan.scenario(&runs[17]).expect("scenario");
        assert_eq!(last.controller.carrot_distance, 100.0);
        assert_eq!(last.seed, 2);
        assert_eq!(
            plan.label(5),
            "controller.carrot_distance=100 controller.gain=4"
        );
    }

    #[test]
    fn words_and_missing_keys_reach_the_scenario() {
        let plan = plan(&["controller.law=nlgl", "estimator.gate=off"], "1").expect("plan");
        let scenario = &plan.settings[0].scenario;
        assert_eq!(scenario.controller.law, controller::Law::Nlgl);
        assert_eq!(plan.label(0), "controller.law=nlgl estimator.gate=off");
    }

    #[test]
    fn bad_keys_and_values_name_the_key() {
        let err = plan(&["controller.carrot_distanc=1"], "0").expect_err("unknown key");
        let message = err.to_string();
        assert!(message.contains("controller.carrot_distanc"), "{message}");
        let err = plan(&["controller.gain=1,-2"], "0").expect_err("negative gain");
        let message = err.to_string();
        assert!(message.contains("controller.gain=-2"), "{message}");
        let err = plan(&["controller.law=pid"], "0").expect_err("unknown law");
        assert!(err.to_string().contains("controller.law=pid"), "{err}");
        assert!(plan(&["controller.gain=1", "controller.gain=2"], "0").is_err());
    }

    #[test]
    fn no_set_flag_is_one_setting() {
        let plan = plan(&[], "0..2").expect("plan");
        assert_eq!(plan.settings.len(), 1);
        assert_eq!(plan.runs().len(), 2);
        assert_eq!(plan.label(0), "(base scenario)");
    }
}
