//! Every number of `scenarios/seed.toml`, set to each of [`FUZZ_VALUES`] in turn.

use runtime::preflight::RunMode;
use runtime::scenario::SEED_SCENARIO_TOML;

use crate::harness::{FUZZ_VALUES, assert_no_findings, edited, judge, number_leaves};

#[test]
fn every_seed_number_set_to_each_fuzz_value_is_refused_or_runs_clean() {
    let document: toml::Value = toml::from_str(SEED_SCENARIO_TOML).expect("the seed parses");
    let leaves = number_leaves(&document);
    // seed, the start, 5 waypoints, the speed and radius, [planner], [controller],
    // [estimator], [sim], 6 landmarks, [sim.lidar], [sim.odometry]: 92.
    assert!(leaves.len() >= 90, "only {} numbers found", leaves.len());
    let mut findings = Vec::new();
    for leaf in &leaves {
        for value in FUZZ_VALUES {
            let verdict = judge(&edited(&document, &[(leaf, value)]), RunMode::InProcess);
            if let Some(what) = verdict.finding(leaf) {
                findings.push((format!("{leaf} = {value}"), what));
            }
        }
    }
    assert_no_findings("seed numbers", leaves.len() * FUZZ_VALUES.len(), &findings);
}
