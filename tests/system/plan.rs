//! `bikeloop plan` and `bikeloop scenario print`.

use crate::harness::bikeloop;

#[test]
fn plan_without_file_prints_the_seed_mission_shorter_than_rsr_only() {
    let run = bikeloop(&["plan", "--format", "json"]);
    run.expect_code(0);
    let json = run.json();
    let legs = json["legs"].as_array().expect("legs");
    assert_eq!(legs.len(), 5);
    let total = json["total_length_m"].as_f64().expect("total");
    let rsr = json["seed_rsr_total_length_m"].as_f64().expect("rsr total");
    assert!(
        total < rsr,
        "full solver {total} m must beat RSR-only {rsr} m"
    );
    let sum: f64 = legs
        .iter()
        .map(|leg| leg["length_m"].as_f64().expect("length"))
        .sum();
    assert!((sum - total).abs() < 1e-9 * total);
    for leg in legs {
        let segments: Vec<f64> = leg["segments_m"]
            .as_array()
            .expect("segments")
            .iter()
            .map(|s| s.as_f64().expect("f64"))
            .collect();
        assert_eq!(segments.len(), 3);
        let word = leg["word"].as_str().expect("word");
        assert!(
            ["LSL", "RSR", "LSR", "RSL", "RLR", "LRL"].contains(&word),
            "{word}"
        );
        assert!(
            (segments.iter().sum::<f64>() - leg["length_m"].as_f64().expect("len")).abs() < 1e-9
        );
    }
    // The zero lateral-acceleration margin of the seed vehicle is a warning, not a failure.
    run.expect_stderr("warning");
}

#[test]
fn plan_table_shows_every_leg_and_the_total() {
    let run = bikeloop(&["plan"]);
    run.expect_code(0)
        .expect_stdout("total length")
        .expect_stdout("RSR-only");
    let leg_rows = run
        .stdout
        .lines()
        .filter(|l| l.trim_start().starts_with(char::is_numeric))
        .count();
    assert_eq!(leg_rows, 5, "{}", run.stdout);
}

#[test]
fn scenario_print_is_a_valid_scenario_that_plans_the_same_path() {
    let dir = tempfile::tempdir().expect("tempdir");
    let printed = crate::harness::bikeloop_in(dir.path(), &["scenario", "print"]);
    printed.expect_code(0);
    std::fs::write(dir.path().join("mine.toml"), &printed.stdout).expect("write");
    crate::harness::bikeloop_in(dir.path(), &["check", "mine.toml"]).expect_code(0);
    let from_file =
        crate::harness::bikeloop_in(dir.path(), &["plan", "mine.toml", "--format", "json"]);
    let built_in = crate::harness::bikeloop_in(dir.path(), &["plan", "--format", "json"]);
    assert_eq!(
        from_file.json()["total_length_m"],
        built_in.json()["total_length_m"]
    );
}
