//! Every key of `[sim.vehicle]` (body, wheel, motor, steering, tyre; the seed file gives
//! none, so the defaults are written out first), set to each of [`FUZZ_VALUES`] and to the
//! ends of the magnitudes the sim accepts ([`IN_RANGE_EXTREMES`]).

use runtime::scenario::SEED_SCENARIO_TOML;

use crate::harness::{
    FUZZ_VALUES, Leaf, Step, assert_no_findings, each_leaf_set_to_each_value, number_leaves,
};

/// Values that pass for most keys and push the physics to the ends of what it accepts
/// (`sim::PHYSICAL_MAGNITUDES` is 1e-6 to 1e6).
const IN_RANGE_EXTREMES: &[&str] = &["1e-6", "1e-3", "1e3", "1e6"];

/// The seed scenario with its `[sim.vehicle]` written out in full.
pub fn seed_with_vehicle() -> toml::Value {
    let mut document: toml::Value = toml::from_str(SEED_SCENARIO_TOML).expect("the seed parses");
    let vehicle = toml::Value::try_from(sim::VehicleConfig::default()).expect("prints");
    document["sim"]
        .as_table_mut()
        .expect("[sim]")
        .insert("vehicle".to_owned(), vehicle);
    document
}

/// The number leaves under `[sim.vehicle]`.
pub fn vehicle_leaves(document: &toml::Value) -> Vec<Leaf> {
    let vehicle = [Step::Key("sim".to_owned()), Step::Key("vehicle".to_owned())];
    number_leaves(document)
        .into_iter()
        .filter(|leaf| leaf.0.starts_with(&vehicle))
        .collect()
}

#[test]
fn every_vehicle_key_set_to_each_fuzz_value_is_refused_or_runs_clean() {
    let document = seed_with_vehicle();
    let leaves = vehicle_leaves(&document);
    // 9 of the body and wheel, 3 of the motor, 5 of the steering, 5 of the tyre.
    assert!(
        leaves.len() >= 22,
        "only {} vehicle keys found",
        leaves.len()
    );
    let values: Vec<&str> = FUZZ_VALUES
        .iter()
        .chain(IN_RANGE_EXTREMES)
        .copied()
        .collect();
    let findings = each_leaf_set_to_each_value(&document, &leaves, &values);
    assert_no_findings("vehicle keys", leaves.len() * values.len(), &findings);
}
