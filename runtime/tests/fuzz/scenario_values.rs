//! Every number of `scenarios/seed.toml`, set to each of [`FUZZ_VALUES`] in turn.

use runtime::scenario::SEED_SCENARIO_TOML;

use crate::harness::{FUZZ_VALUES, assert_no_findings, each_leaf_set_to_each_value, number_leaves};

#[test]
fn every_seed_number_set_to_each_fuzz_value_is_refused_or_runs_clean() {
    let document: toml::Value = toml::from_str(SEED_SCENARIO_TOML).expect("the seed parses");
    let leaves = number_leaves(&document);
    // seed, the start, 5 waypoints, the speed and radius, [planner], [controller],
    // [estimator], [sim], 6 landmarks, [sim.lidar], [sim.odometry]: 92.
    assert!(leaves.len() >= 90, "only {} numbers found", leaves.len());
    let findings = each_leaf_set_to_each_value(&document, &leaves, FUZZ_VALUES);
    assert_no_findings("seed numbers", leaves.len() * FUZZ_VALUES.len(), &findings);
}
