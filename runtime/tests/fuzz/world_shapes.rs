//! Every number of a wall, a box friction patch and a polygon patch (the seed file has
//! none: they are added first), set to each of [`FUZZ_VALUES`] in turn.

use runtime::preflight::RunMode;
use runtime::scenario::SEED_SCENARIO_TOML;

use crate::harness::{
    FUZZ_VALUES, Leaf, Step, Verdict, assert_no_findings, each_leaf_set_to_each_value, judge,
    number_leaves,
};

/// A wall beside the start, a box patch the robot drives onto in its first seconds, a
/// triangle under the start.
const SHAPES: &str = r#"
[[sim.walls]]
centre_m = [30.0, -20.0]
half_extents_m = [5.0, 1.0]
angle_deg = 10.0

[[sim.friction.patches]]
mu = 0.5
centre_m = [4.0, 12.0]
half_extents_m = [2.0, 2.0]
angle_deg = 30.0

[[sim.friction.patches]]
mu = 0.4
vertices_m = [[-5.0, 5.0], [10.0, 5.0], [10.0, 15.0]]
"#;

#[test]
fn every_wall_and_patch_number_set_to_each_fuzz_value_is_refused_or_runs_clean() {
    let text = format!("{SEED_SCENARIO_TOML}\n{SHAPES}");
    let document: toml::Value = toml::from_str(&text).expect("the seed with shapes parses");
    assert_eq!(
        judge(&text, RunMode::InProcess),
        Verdict::Ran,
        "the shapes as given"
    );
    let walls = [Step::Key("sim".to_owned()), Step::Key("walls".to_owned())];
    let patches = [
        Step::Key("sim".to_owned()),
        Step::Key("friction".to_owned()),
        Step::Key("patches".to_owned()),
    ];
    let leaves: Vec<Leaf> = number_leaves(&document)
        .into_iter()
        .filter(|leaf| leaf.0.starts_with(&walls) || leaf.0.starts_with(&patches))
        .collect();
    // 5 of the wall, 6 of the box, 1 + 6 of the triangle.
    assert_eq!(leaves.len(), 18, "{leaves:?}");
    let findings = each_leaf_set_to_each_value(&document, &leaves, FUZZ_VALUES);
    assert_no_findings(
        "walls and patches",
        leaves.len() * FUZZ_VALUES.len(),
        &findings,
    );
}
