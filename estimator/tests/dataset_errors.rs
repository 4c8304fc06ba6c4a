//! `Dataset::load` on good and bad files: every error names the variable and file,
//! and several files merge like MATLAB's `load a; load b`.

use std::path::{Path, PathBuf};

use estimator::{Dataset, DatasetError, MatVariable, write_mat5};

fn write(dir: &Path, name: &str, variables: &[MatVariable]) -> PathBuf {
    let path = dir.join(name);
    write_mat5(std::fs::File::create(&path).unwrap(), variables).unwrap();
    path
}

fn inputs(n: usize) -> Vec<MatVariable> {
    vec![
        MatVariable::column("t", (0..n).map(|k| k as f64 * 0.1).collect()),
        MatVariable::column("v", vec![1.0; n]),
        MatVariable::column("om", vec![0.1; n]),
    ]
}

fn measurements(n: usize, l: usize) -> Vec<MatVariable> {
    vec![
        MatVariable {
            name: "r".into(),
            rows: n,
            cols: l,
            data: vec![2.0; n * l],
        },
        MatVariable {
            name: "b".into(),
            rows: n,
            cols: l,
            data: vec![0.5; n * l],
        },
        MatVariable {
            name: "l".into(),
            rows: l,
            cols: 2,
            data: (0..2 * l).map(|i| i as f64).collect(),
        },
    ]
}

fn load_err<P: AsRef<Path>>(paths: &[P]) -> String {
    Dataset::load(paths).expect_err("must fail").to_string()
}

#[test]
fn missing_variable_names_it_and_the_files() {
    let dir = tempfile::tempdir().unwrap();
    let mut vars = inputs(10);
    vars.remove(2); // om
    let a = write(dir.path(), "a.mat", &vars);
    let b = write(dir.path(), "b.mat", &measurements(10, 6));
    let message = load_err(&[&a, &b]);
    assert_eq!(
        message,
        format!(
            "variable `om` not found in {}, {}; the replay needs t, v, om, r, b, l",
            a.display(),
            b.display()
        )
    );
}

#[test]
fn shape_mismatch_names_both_sizes() {
    let dir = tempfile::tempdir().unwrap();
    let mut vars = inputs(101);
    vars.extend(measurements(100, 6));
    let a = write(dir.path(), "a.mat", &vars);
    let message = load_err(&[&a]);
    assert_eq!(
        message,
        format!("`r` in {} is 100x6 but `t` has 101 samples", a.display())
    );

    let mut vars = inputs(10);
    vars.extend(measurements(10, 6));
    vars[1] = MatVariable::column("v", vec![1.0; 9]);
    let message = load_err(&[write(dir.path(), "v.mat", &vars)]);
    assert!(
        message.contains("`v` in") && message.contains("is 9x1 but `t` has 10 samples"),
        "{message}"
    );

    let mut vars = inputs(10);
    vars.extend(measurements(10, 6));
    vars[5] = MatVariable {
        name: "l".into(),
        rows: 5,
        cols: 2,
        data: vec![0.0; 10],
    };
    let message = load_err(&[write(dir.path(), "l.mat", &vars)]);
    assert!(
        message.contains("`l` in") && message.contains("is 5x2 but `r` has 6 landmarks"),
        "{message}"
    );
}

#[test]
fn non_finite_value_names_the_sample() {
    let dir = tempfile::tempdir().unwrap();
    let mut vars = inputs(30);
    vars[1].data[16] = f64::NAN; // sample 17, 1-based
    vars.extend(measurements(30, 6));
    let a = write(dir.path(), "a.mat", &vars);
    assert_eq!(
        load_err(&[&a]),
        format!("`v` in {} has a non-finite value at sample 17", a.display())
    );

    let mut vars = inputs(30);
    vars.extend(measurements(30, 6));
    vars[3].data[2 * 30 + 4] = f64::INFINITY; // column 3, row 5
    let message = load_err(&[write(dir.path(), "r.mat", &vars)]);
    assert!(
        message.ends_with("has a non-finite value at sample 5, landmark 3"),
        "{message}"
    );
}

#[test]
fn non_monotonic_time_names_the_sample_and_values() {
    let dir = tempfile::tempdir().unwrap();
    let mut vars = inputs(10);
    vars[0].data = vec![0.0, 0.1, 0.2, 0.4, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9];
    vars.extend(measurements(10, 6));
    let a = write(dir.path(), "a.mat", &vars);
    assert_eq!(
        load_err(&[&a]),
        format!(
            "`t` in {} is not strictly increasing at sample 5 (t=0.4 after 0.4)",
            a.display()
        )
    );
}

#[test]
fn two_files_merge_and_later_files_override() {
    let dir = tempfile::tempdir().unwrap();
    let a = write(dir.path(), "a.mat", &inputs(10));
    let b = write(dir.path(), "b.mat", &measurements(10, 6));
    let dataset = Dataset::load(&[&a, &b]).unwrap();
    assert_eq!((dataset.n_samples(), dataset.n_landmarks()), (10, 6));
    assert_eq!(dataset.v_mps()[3], 1.0);
    assert_eq!(dataset.landmarks()[1], geometry::Point::new(1.0, 7.0));
    assert_eq!(dataset.observations(4).count(), 6);
    assert!(!dataset.has_truth());
    assert_eq!(
        dataset.origin(),
        &[a.display().to_string(), b.display().to_string()]
    );

    // c.mat redefines v and adds noise variables: it wins over a.mat.
    let c = write(
        dir.path(),
        "c.mat",
        &[
            MatVariable::column("v", vec![2.5; 10]),
            MatVariable::scalar("v_var", 0.04),
            MatVariable::scalar("r_var", 0.02),
            MatVariable::column("b_var", vec![0.1, 0.1, 0.1, 0.2, 0.2, 0.2]),
        ],
    );
    let dataset = Dataset::load(&[&a, &b, &c]).unwrap();
    assert_eq!(dataset.v_mps()[3], 2.5);
    assert_eq!(dataset.noise().v_var, Some(0.04));
    assert_eq!(dataset.noise().om_var, None);
    assert_eq!(dataset.noise().r_var, Some(vec![0.02; 6]));
    assert_eq!(dataset.noise().b_var.as_ref().unwrap()[4], 0.2);
    // Order matters: a.mat last puts its v back.
    let dataset = Dataset::load(&[&c, &b, &a]).unwrap();
    assert_eq!(dataset.v_mps()[3], 1.0);
}

#[test]
fn zero_range_means_not_seen() {
    let mut vars = inputs(4);
    let mut m = measurements(4, 3);
    m[0].data = vec![
        0.0, 2.0, 0.0, 0.0, /* landmark 2 */ 0.0, 0.0, 3.0, 0.0, /* 3 */ 1.0, 0.0, 0.0,
        0.0,
    ];
    vars.extend(m);
    let dataset = Dataset::from_variables(&vars, "mem").unwrap();
    let seen: Vec<Vec<usize>> = (0..4)
        .map(|k| dataset.observations(k).map(|o| o.0).collect())
        .collect();
    assert_eq!(seen, vec![vec![2], vec![0], vec![1], vec![]]);
}

#[test]
fn unreadable_files_are_io_or_parse_errors() {
    let dir = tempfile::tempdir().unwrap();
    let missing = dir.path().join("nope.mat");
    let err = Dataset::load(&[&missing]).unwrap_err();
    assert!(matches!(err, DatasetError::Io { .. }), "{err:?}");
    assert!(err.to_string().contains("nope.mat"), "{err}");

    let garbage = dir.path().join("garbage.mat");
    std::fs::write(&garbage, b"this is not a MAT file").unwrap();
    let err = Dataset::load(&[&garbage]).unwrap_err();
    assert!(matches!(err, DatasetError::Parse { .. }), "{err:?}");
    assert!(err.to_string().contains("garbage.mat"), "{err}");

    assert!(matches!(
        Dataset::load::<&Path>(&[]),
        Err(DatasetError::NoFiles)
    ));
}

#[test]
fn truth_must_come_complete_and_valid_flags_are_zero_or_one() {
    let mut vars = inputs(5);
    vars.extend(measurements(5, 2));
    vars.push(MatVariable::column("x_true", vec![0.0; 5]));
    vars.push(MatVariable::column("y_true", vec![0.0; 5]));
    let message = Dataset::from_variables(&vars, "mem")
        .unwrap_err()
        .to_string();
    assert!(
        message.contains("`th_true` not found") && message.contains("together"),
        "{message}"
    );

    vars.push(MatVariable::column(
        "th_true",
        vec![0.0, 0.1, f64::NAN, 0.3, 0.4],
    ));
    let message = Dataset::from_variables(&vars, "mem")
        .unwrap_err()
        .to_string();
    assert!(
        message.contains("`th_true` in mem has a non-finite value at sample 3"),
        "{message}"
    );

    // NaN truth is fine where it is marked invalid.
    vars.push(MatVariable::column(
        "true_valid",
        vec![1.0, 1.0, 0.0, 1.0, 1.0],
    ));
    let dataset = Dataset::from_variables(&vars, "mem").unwrap();
    assert!(dataset.truth(2).is_none());
    assert_eq!(dataset.truth(3), Some(geometry::Pose::new(0.0, 0.0, 0.3)));

    let last = vars.len() - 1;
    vars[last].data[0] = 2.0;
    let message = Dataset::from_variables(&vars, "mem")
        .unwrap_err()
        .to_string();
    assert!(
        message.contains("`true_valid` in mem must be 0 or 1 (got 2 at sample 1)"),
        "{message}"
    );
}

#[test]
fn bad_optional_variables_are_named() {
    let mut vars = inputs(5);
    vars.extend(measurements(5, 3));
    vars.push(MatVariable::column("r_var", vec![0.1, 0.2]));
    let message = Dataset::from_variables(&vars, "mem")
        .unwrap_err()
        .to_string();
    assert!(
        message
            .contains("`r_var` in mem is 2x1 but must be a scalar or one value per landmark (3)"),
        "{message}"
    );
    vars.pop();
    vars.push(MatVariable::scalar("om_var", -1.0));
    let message = Dataset::from_variables(&vars, "mem")
        .unwrap_err()
        .to_string();
    assert!(
        message.contains("`om_var` in mem must be a variance > 0 (got -1)"),
        "{message}"
    );
    vars.pop();
    vars[3].data[0] = -0.5;
    let message = Dataset::from_variables(&vars, "mem")
        .unwrap_err()
        .to_string();
    assert!(
        message.contains("negative range (-0.5) at sample 1, landmark 1"),
        "{message}"
    );
}

#[test]
fn to_variables_round_trips() {
    let mut vars = inputs(6);
    vars.extend(measurements(6, 4));
    vars.push(MatVariable::column("x_true", vec![1.0; 6]));
    vars.push(MatVariable::column("y_true", vec![2.0; 6]));
    vars.push(MatVariable::column("th_true", vec![0.5; 6]));
    vars.push(MatVariable::scalar("d", 0.2));
    let dataset = Dataset::from_variables(&vars, "mem").unwrap();
    let mut bytes = Vec::new();
    write_mat5(&mut bytes, &dataset.to_variables()).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("x.mat");
    std::fs::write(&path, bytes).unwrap();
    let again = Dataset::load(&[&path]).unwrap();
    assert_eq!(again.t_s(), dataset.t_s());
    assert_eq!(again.range_m(5, 3), dataset.range_m(5, 3));
    assert_eq!(again.landmarks(), dataset.landmarks());
    assert_eq!(again.truth(4), dataset.truth(4));
    assert_eq!(again.lidar_offset_m(), Some(0.2));
}
