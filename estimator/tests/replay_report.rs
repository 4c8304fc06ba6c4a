//! `ResolvedNoise::resolve` precedence and messages, the report's exact keys, and
//! replay edge cases (no truth, no start pose, range limit, bad settings).

mod common;

use common::{SimSpec, simulate, to_variables};
use estimator::{
    Dataset, DatasetNoise, EstimatorConfig, Gate, NoiseOverrides, NoiseSource, PerLandmark,
    ReplayConfig, ReplayError, ResolvedNoise, replay,
};

#[test]
fn noise_precedence_is_flags_then_dataset_then_scenario() {
    let scenario = EstimatorConfig::default();
    let dataset = DatasetNoise {
        v_var: Some(0.04),
        om_var: None,
        r_var: Some(vec![0.5; 6]),
        b_var: None,
    };
    let flags = NoiseOverrides {
        v_var: Some(0.09),
        r_var: None,
        b_var: Some(PerLandmark::All(0.01)),
        om_var: None,
    };
    let (noise, sources) = ResolvedNoise::resolve(&flags, &dataset, &scenario, false, 6).unwrap();
    assert_eq!(noise.v_var, 0.09);
    assert_eq!(noise.om_var, 0.25);
    assert_eq!(noise.r_var, vec![0.5; 6]);
    assert_eq!(noise.b_var, vec![0.01; 6]);
    assert_eq!(sources.v_var, NoiseSource::Flag);
    assert_eq!(sources.om_var, NoiseSource::Scenario);
    assert_eq!(sources.r_var, NoiseSource::Dataset);
    assert_eq!(sources.b_var, NoiseSource::Flag);

    let (noise, sources) = ResolvedNoise::resolve(
        &NoiseOverrides::default(),
        &DatasetNoise::default(),
        &scenario,
        false,
        6,
    )
    .unwrap();
    assert_eq!(noise.r_var, vec![0.01, 0.01, 0.01, 0.09, 0.09, 0.09]);
    assert_eq!(sources.r_var, NoiseSource::Scenario);
}

/// Issue 29: a scenario the user names (`replay --scenario FILE`, e.g. one `tune --write`
/// wrote) is meant for this replay, so its noise wins over the dataset's variables; the flags
/// still win over both.
#[test]
fn a_named_scenario_wins_over_the_dataset_and_the_flags_over_both() {
    let scenario = EstimatorConfig {
        v_var: 0.5,
        r_var: PerLandmark::All(0.3),
        ..EstimatorConfig::default()
    };
    let dataset = DatasetNoise {
        v_var: Some(0.04),
        om_var: Some(0.06),
        r_var: Some(vec![0.5; 6]),
        b_var: None,
    };
    let flags = NoiseOverrides {
        v_var: Some(0.09),
        ..NoiseOverrides::default()
    };
    let (noise, sources) = ResolvedNoise::resolve(&flags, &dataset, &scenario, true, 6).unwrap();
    assert_eq!(noise.v_var, 0.09);
    assert_eq!(sources.v_var, NoiseSource::Flag);
    for (value, source) in [
        (noise.om_var, sources.om_var),
        (noise.r_var[0], sources.r_var),
    ] {
        assert_eq!(source, NoiseSource::Scenario, "{value}");
    }
    assert_eq!((noise.om_var, noise.r_var[3]), (0.25, 0.3));
    // Not named (the built-in scenario): the dataset's variables win over it.
    let (noise, sources) = ResolvedNoise::resolve(&flags, &dataset, &scenario, false, 6).unwrap();
    assert_eq!((noise.om_var, noise.r_var[3]), (0.06, 0.5));
    assert_eq!(sources.r_var, NoiseSource::Dataset);
}

#[test]
fn noise_errors_say_how_to_fix_them() {
    let scenario = EstimatorConfig::default();
    let none = NoiseOverrides::default();
    let err =
        ResolvedNoise::resolve(&none, &DatasetNoise::default(), &scenario, false, 15).unwrap_err();
    assert_eq!(
        err.to_string(),
        "estimator.r_var has 6 values but there are 15 landmarks; give a single number, or 15 values"
    );
    let flags = NoiseOverrides {
        r_var: Some(PerLandmark::Each(vec![0.1, 0.2])),
        ..none.clone()
    };
    let err =
        ResolvedNoise::resolve(&flags, &DatasetNoise::default(), &scenario, false, 15).unwrap_err();
    assert!(
        err.to_string()
            .starts_with("--r-var has 2 values but there are 15 landmarks"),
        "{err}"
    );
    let flags = NoiseOverrides {
        om_var: Some(0.0),
        ..none
    };
    let err =
        ResolvedNoise::resolve(&flags, &DatasetNoise::default(), &scenario, false, 6).unwrap_err();
    assert_eq!(
        err.to_string(),
        "--om-var must be a finite variance > 0 and <= 1e12 (got 0)"
    );
}

fn sim_dataset(with_truth: bool) -> (Dataset, SimSpec, geometry::Pose) {
    let spec = SimSpec {
        steps: 100,
        ..SimSpec::default()
    };
    let run = simulate(&spec, 5);
    let mut variables = to_variables(&run, &spec);
    if !with_truth {
        variables.retain(|v| !v.name.ends_with("_true"));
    }
    (
        Dataset::from_variables(&variables, "sim").unwrap(),
        spec,
        run.initial_estimate,
    )
}

fn config_for(spec: &SimSpec, initial_pose: Option<geometry::Pose>) -> ReplayConfig {
    let mut config = common::replay_config(spec, initial_pose);
    config.filter.lidar_offset_m = 0.0;
    config
}

#[test]
fn report_has_exactly_the_documented_keys() {
    let (dataset, spec, initial) = sim_dataset(true);
    let report = replay(&dataset, &config_for(&spec, Some(initial))).unwrap();
    let value = toml::Value::try_from(&report).unwrap();
    let table = value.as_table().unwrap();
    let mut keys: Vec<&str> = table.keys().map(String::as_str).collect();
    keys.sort_unstable();
    let mut expected = vec![
        "steps",
        "updates",
        "gated",
        "inflated",
        "rmse_x_m",
        "rmse_y_m",
        "rmse_heading_rad",
        "max_error_x_m",
        "max_error_y_m",
        "max_error_heading_rad",
        "within_3sigma",
        "nis_mean",
        "nis_mean_all",
        "nis_verdict",
        "nees_mean",
        "gated_per_landmark",
        "updates_per_landmark",
        "inflated_per_landmark",
        "invalid_predictions",
        "rejected_invalid",
        "rejected_invalid_per_landmark",
        "truth_samples",
        "heading_glitches",
        "odometry_held",
        "divergences",
        "reinitialisations",
        "fixes_refused",
        "events",
        "noise",
        "gate",
    ];
    expected.sort_unstable();
    assert_eq!(keys, expected);
    let within = table["within_3sigma"].as_table().unwrap();
    assert_eq!(within.keys().collect::<Vec<_>>(), vec!["heading", "x", "y"]);
    let noise = table["noise"].as_table().unwrap();
    assert_eq!(
        noise.keys().collect::<Vec<_>>(),
        vec!["b_var", "om_var", "r_var", "v_var"]
    );
    // The default soft gate serialises as a table.
    let gate = table["gate"].as_table().unwrap();
    assert_eq!(gate["inflate"].as_float(), Some(0.99));
    assert_eq!(gate["adaptive"].as_bool(), Some(true));
    let verdict = table["nis_verdict"].as_table().unwrap();
    assert_eq!(
        verdict.keys().collect::<Vec<_>>(),
        vec![
            "band",
            "expected_mean",
            "mean_nis",
            "n_observations",
            "verdict"
        ]
    );
    assert_eq!(
        report.inflated,
        report.inflated_per_landmark.iter().sum::<u64>()
    );
    assert_eq!(table["gated_per_landmark"].as_array().unwrap().len(), 6);
    assert_eq!(
        report.updates,
        report.updates_per_landmark.iter().sum::<u64>()
    );
    assert_eq!(report.gated, report.gated_per_landmark.iter().sum::<u64>());

    let off = replay(
        &dataset,
        &config_for(&spec, Some(initial)).with_gate(Gate::Off),
    )
    .unwrap();
    let value = toml::Value::try_from(&off).unwrap();
    assert_eq!(value["gate"].as_str(), Some("off"));
    assert_eq!(off.gated, 0);
    let hard = replay(
        &dataset,
        &config_for(&spec, Some(initial)).with_gate(Gate::Probability(0.99)),
    )
    .unwrap();
    let value = toml::Value::try_from(&hard).unwrap();
    assert_eq!(value["gate"].as_float(), Some(0.99));
    assert_eq!(hard.inflated, 0);
}

#[test]
fn without_truth_metrics_are_none_and_a_start_pose_is_needed() {
    let (dataset, spec, initial) = sim_dataset(false);
    assert_eq!(
        replay(&dataset, &config_for(&spec, None)),
        Err(ReplayError::NoInitialPose)
    );
    let report = replay(&dataset, &config_for(&spec, Some(initial))).unwrap();
    assert!(report.rmse_x_m.is_none() && report.max_error_heading_rad.is_none());
    assert!(report.within_3sigma.x.is_none() && report.nees_mean.is_none());
    assert!(report.nis_mean.is_some() && report.updates > 0);
    assert_eq!(report.trajectory.len(), 101);
}

#[test]
fn start_at_first_valid_truth() {
    let spec = SimSpec {
        steps: 50,
        ..SimSpec::default()
    };
    let run = simulate(&spec, 9);
    let mut variables = to_variables(&run, &spec);
    let valid: Vec<f64> = (0..51).map(|k| if k < 10 { 0.0 } else { 1.0 }).collect();
    variables.push(estimator::MatVariable::column("true_valid", valid));
    let dataset = Dataset::from_variables(&variables, "sim").unwrap();
    let report = replay(&dataset, &config_for(&spec, None)).unwrap();
    assert_eq!(report.steps, 40);
    assert_eq!(report.trajectory.len(), 41);
    assert_eq!(report.trajectory[0].t, run.t[10]);
}

#[test]
fn max_range_drops_far_observations() {
    let (dataset, spec, initial) = sim_dataset(true);
    let all = replay(&dataset, &config_for(&spec, Some(initial))).unwrap();
    let near = replay(
        &dataset,
        &ReplayConfig {
            max_range_m: Some(8.0),
            ..config_for(&spec, Some(initial))
        },
    )
    .unwrap();
    let seen_near: u64 = (0..dataset.n_samples())
        .map(|k| dataset.observations(k).filter(|o| o.1 <= 8.0).count() as u64)
        .sum();
    assert!(near.updates + near.gated < all.updates + all.gated);
    assert_eq!(near.updates + near.gated, seen_near);
}

#[test]
fn bad_replay_settings_are_named() {
    let (dataset, spec, initial) = sim_dataset(true);
    let mut config = config_for(&spec, Some(initial));
    if let PerLandmark::Each(values) = &mut config.filter.r_var {
        values.pop();
    }
    let err = replay(&dataset, &config).unwrap_err().to_string();
    assert!(
        err.starts_with("estimator.r_var has 5 values but there are 6 landmarks"),
        "{err}"
    );
    type Spoil = fn(&mut ReplayConfig);
    let cases: [(Spoil, &str); 3] = [
        (
            |c| c.filter.gate = Gate::Probability(1.5),
            "estimator.gate must be",
        ),
        (
            |c| c.filter.initial_covariance = [-1.0; 3],
            "estimator.initial_covariance (x) must be",
        ),
        (|c| c.max_range_m = Some(0.0), "max_range_m must be"),
    ];
    for (spoil, start) in cases {
        let mut config = config_for(&spec, Some(initial));
        spoil(&mut config);
        let err = replay(&dataset, &config).unwrap_err().to_string();
        assert!(err.starts_with(start), "{err}");
    }
}

/// Five samples, two landmarks at (5, 0) and (0, 5); `v` and some ranges are set by the caller.
fn tiny_dataset(v: f64, r2: [f64; 5]) -> Dataset {
    use estimator::MatVariable;
    let n = 5;
    let r1 = vec![5.0; n];
    let b1 = vec![0.0; n];
    let b2 = vec![std::f64::consts::FRAC_PI_2; n];
    let variables = vec![
        MatVariable::column("t", (0..n).map(|k| k as f64 * 0.1).collect()),
        MatVariable::column("v", vec![v; n]),
        MatVariable::column("om", vec![0.0; n]),
        MatVariable {
            name: "r".into(),
            rows: n,
            cols: 2,
            data: r1.iter().chain(&r2).copied().collect(),
        },
        MatVariable {
            name: "b".into(),
            rows: n,
            cols: 2,
            data: b1.iter().chain(&b2).copied().collect(),
        },
        MatVariable {
            name: "l".into(),
            rows: 2,
            cols: 2,
            data: vec![5.0, 0.0, 0.0, 5.0],
        },
    ];
    Dataset::from_variables(&variables, "tiny").unwrap()
}

fn tiny_config() -> ReplayConfig {
    ReplayConfig {
        initial_pose: Some(geometry::Pose::new(0.0, 0.0, 0.0)),
        ..ReplayConfig::plain(
            &ResolvedNoise::uniform(0.01, 0.01, 0.01, 0.01, 2),
            [0.01; 3],
            Gate::Off,
            0.0,
        )
    }
}

#[test]
fn regression_invalid_predictions_and_measurements_are_reported() {
    // Sane data: nothing invalid.
    let sane = replay(&tiny_dataset(0.0, [5.0; 5]), &tiny_config()).unwrap();
    assert_eq!((sane.invalid_predictions, sane.rejected_invalid), (0, 0));
    assert_eq!(sane.rejected_invalid_per_landmark, vec![0, 0]);
    assert_eq!(sane.updates, 10);

    // v = 1e300: every prediction's covariance overflows (G has dt v = 1e299), so all
    // 4 are refused; ranges of 1e300 to landmark 2 at samples 2, 3, 5 give an
    // infinite NIS and are rejected as invalid.
    let huge = 1e300;
    let dataset = tiny_dataset(huge, [5.0, huge, huge, 5.0, huge]);
    let report = replay(&dataset, &tiny_config()).unwrap();
    assert_eq!(report.steps, 4);
    assert_eq!(report.invalid_predictions, 4);
    assert_eq!(report.rejected_invalid, 3);
    assert_eq!(report.rejected_invalid_per_landmark, vec![0, 3]);
    assert_eq!(report.updates, 7);
    let value = toml::Value::try_from(&report).unwrap();
    assert_eq!(value["invalid_predictions"].as_integer(), Some(4));
    assert_eq!(value["rejected_invalid"].as_integer(), Some(3));
    assert_eq!(
        value["rejected_invalid_per_landmark"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_integer().unwrap())
            .collect::<Vec<_>>(),
        vec![0, 3]
    );
}

#[test]
fn regression_zero_landmarks_error_says_so() {
    use estimator::MatVariable;
    let n = 3;
    let mut variables = vec![
        MatVariable::column("t", vec![0.0, 0.1, 0.2]),
        MatVariable::column("v", vec![1.0; n]),
        MatVariable::column("om", vec![0.0; n]),
    ];
    for name in ["r", "b"] {
        variables.push(MatVariable {
            name: name.into(),
            rows: n,
            cols: 0,
            data: vec![],
        });
    }
    variables.push(MatVariable {
        name: "l".into(),
        rows: 0,
        cols: 2,
        data: vec![],
    });
    let dataset = Dataset::from_variables(&variables, "empty_map").unwrap();
    assert_eq!(dataset.n_landmarks(), 0);

    let check = |message: String| {
        assert!(message.contains("0 landmarks"), "{message}");
        assert!(message.contains("`l` is empty"), "{message}");
        assert!(message.contains("at least one landmark"), "{message}");
        assert!(!message.contains("(got [])"), "{message}");
    };
    let mut config = tiny_config();
    config.filter.r_var = PerLandmark::Each(vec![]);
    config.filter.b_var = PerLandmark::Each(vec![]);
    check(replay(&dataset, &config).unwrap_err().to_string());
    // The CLI resolves the noise first: that must say it too, whatever the scenario holds.
    for scenario in [
        EstimatorConfig::default(),
        EstimatorConfig {
            r_var: PerLandmark::All(0.1),
            ..EstimatorConfig::default()
        },
    ] {
        let err = ResolvedNoise::resolve(
            &NoiseOverrides::default(),
            dataset.noise(),
            &scenario,
            false,
            dataset.n_landmarks(),
        )
        .unwrap_err();
        check(err.to_string());
    }
}

#[test]
fn regression_no_valid_truth_is_detectable_and_explained() {
    let spec = SimSpec {
        steps: 20,
        ..SimSpec::default()
    };
    let run = simulate(&spec, 3);
    let mut variables = to_variables(&run, &spec);
    variables.push(estimator::MatVariable::column("true_valid", vec![0.0; 21]));
    let dataset = Dataset::from_variables(&variables, "sim").unwrap();
    assert!(dataset.has_truth());
    assert!(!dataset.has_valid_truth());
    assert_eq!(dataset.first_valid_truth(), None);
    let err = replay(&dataset, &config_for(&spec, None)).unwrap_err();
    assert_eq!(err, ReplayError::NoInitialPose);
    let message = err.to_string();
    assert!(
        message.contains("true_valid") && message.contains("mission.start"),
        "{message}"
    );
    // What the CLI should do: fall back to a given start pose.
    let fallback = dataset.first_valid_truth().or(Some(run.initial_estimate));
    let report = replay(&dataset, &config_for(&spec, fallback)).unwrap();
    assert_eq!(report.trajectory.len(), 21);
    assert!(report.rmse_x_m.is_none(), "no valid truth: no metrics");
}
