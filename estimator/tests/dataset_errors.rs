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

/// The message of `from_variables`'s refusal of `vars`.
fn refusal(vars: &[MatVariable]) -> String {
    Dataset::from_variables(vars, "mem")
        .unwrap_err()
        .to_string()
}

/// Panics unless `from_variables` refuses `vars` with a message containing `needle`.
fn assert_refused(vars: &[MatVariable], needle: &str) {
    let message = refusal(vars);
    assert!(message.contains(needle), "{message}");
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
    let message = refusal(&vars);
    assert!(
        message.contains("`th_true` not found") && message.contains("together"),
        "{message}"
    );

    vars.push(MatVariable::column(
        "th_true",
        vec![0.0, 0.1, f64::NAN, 0.3, 0.4],
    ));
    assert_refused(&vars, "`th_true` in mem has a non-finite value at sample 3");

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
    assert_refused(
        &vars,
        "`true_valid` in mem must be 0 or 1 (got 2 at sample 1)",
    );
}

#[test]
fn bad_optional_variables_are_named() {
    let mut vars = inputs(5);
    vars.extend(measurements(5, 3));
    vars.push(MatVariable::column("r_var", vec![0.1, 0.2]));
    assert_refused(
        &vars,
        "`r_var` in mem is 2x1 but must be a scalar or one value per landmark (3)",
    );
    vars.pop();
    vars.push(MatVariable::scalar("om_var", -1.0));
    assert_refused(&vars, "`om_var` in mem must be a variance > 0 (got -1)");
    vars.pop();
    vars[3].data[0] = -0.5;
    assert_refused(&vars, "negative range (-0.5) at sample 1, landmark 1");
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

// ---------------------------------------------------------------------------
// Regressions: crafted and damaged files.
// ---------------------------------------------------------------------------

/// The writer's bytes of `variables` (uncompressed, little-endian).
fn mat_bytes(variables: &[MatVariable]) -> Vec<u8> {
    let mut bytes = Vec::new();
    write_mat5(&mut bytes, variables).unwrap();
    bytes
}

/// A one-variable file (`t`, one value) whose dimensions are patched to `rows x cols`.
/// The writer puts the first variable's dimensions sub-element at byte 152 (after the
/// header, the element tag and the 16-byte array flags): its tag (miINT32, 8 bytes),
/// then rows and columns as i32.
fn crafted_dims(rows: i32, cols: i32) -> Vec<u8> {
    let mut bytes = mat_bytes(&[MatVariable::scalar("t", 1.0)]);
    assert_eq!(
        &bytes[152..160],
        &[5, 0, 0, 0, 8, 0, 0, 0],
        "dims tag moved"
    );
    bytes[160..164].copy_from_slice(&rows.to_le_bytes());
    bytes[164..168].copy_from_slice(&cols.to_le_bytes());
    bytes
}

/// A zlib stream of `data` in stored (uncompressed) deflate blocks, RFC 1950/1951.
fn zlib_stored(data: &[u8]) -> Vec<u8> {
    let mut out = vec![0x78, 0x01];
    let chunks: Vec<&[u8]> = if data.is_empty() {
        vec![&[]]
    } else {
        data.chunks(65_535).collect()
    };
    for (i, chunk) in chunks.iter().enumerate() {
        out.push(u8::from(i + 1 == chunks.len()));
        let len = chunk.len() as u16;
        out.extend_from_slice(&len.to_le_bytes());
        out.extend_from_slice(&(!len).to_le_bytes());
        out.extend_from_slice(chunk);
    }
    let (mut a, mut b) = (1u32, 0u32);
    for &byte in data {
        a = (a + u32::from(byte)) % 65_521;
        b = (b + a) % 65_521;
    }
    out.extend_from_slice(&((b << 16) | a).to_be_bytes());
    out
}

/// The same file with every top-level element wrapped in a miCOMPRESSED element
/// (as MATLAB's default `-v7` writes them).
fn compressed(file: &[u8]) -> Vec<u8> {
    let mut out = file[..128].to_vec();
    let mut offset = 128;
    while offset < file.len() {
        let size = u32::from_le_bytes(file[offset + 4..offset + 8].try_into().unwrap()) as usize;
        let element = &file[offset..offset + 8 + size];
        let z = zlib_stored(element);
        out.extend_from_slice(&15u32.to_le_bytes());
        out.extend_from_slice(&(z.len() as u32).to_le_bytes());
        out.extend_from_slice(&z);
        offset += 8 + size;
    }
    out
}

fn load_bytes(dir: &Path, name: &str, bytes: &[u8]) -> (PathBuf, Result<Dataset, DatasetError>) {
    let path = dir.join(name);
    std::fs::write(&path, bytes).unwrap();
    let result = Dataset::load(&[&path]);
    (path, result)
}

/// What anyhow's `{:#}` prints: the error and its sources, joined by ": ".
fn chain(err: &dyn std::error::Error) -> String {
    let mut parts = vec![err.to_string()];
    let mut source = err.source();
    while let Some(cause) = source {
        parts.push(cause.to_string());
        source = cause.source();
    }
    parts.join(": ")
}

#[test]
fn regression_crafted_dims_are_errors_not_panics() {
    let dir = tempfile::tempdir().unwrap();
    let good = mat_bytes(&[MatVariable::scalar("t", 1.0)]);
    assert_eq!(crafted_dims(1, 1), good, "the patch offsets are right");

    // -1 x -1 with one value: matfile accepts it (the i32 product is 1) and hands
    // back usize::MAX x usize::MAX.
    let (path, result) = load_bytes(dir.path(), "neg.mat", &crafted_dims(-1, -1));
    let err = result.unwrap_err();
    assert!(matches!(err, DatasetError::Corrupt { .. }), "{err:?}");
    let message = err.to_string();
    assert!(
        message.starts_with(&path.display().to_string()),
        "{message}"
    );
    assert!(
        message.contains("variable number 1 (`t`)") && message.contains("-1x-1"),
        "{message}"
    );

    // 65536 x 65536: the i32 product overflows inside matfile itself.
    let (_, result) = load_bytes(dir.path(), "huge.mat", &crafted_dims(65_536, 65_536));
    let message = result.unwrap_err().to_string();
    assert!(message.contains("65536x65536"), "{message}");

    // A negative dimension whose product is 0 must not sneak through either.
    let mut zero = mat_bytes(&[MatVariable {
        name: "t".into(),
        rows: 0,
        cols: 0,
        data: vec![],
    }]);
    zero[164..168].copy_from_slice(&(-1i32).to_le_bytes());
    let (_, result) = load_bytes(dir.path(), "zero.mat", &zero);
    let message = result.unwrap_err().to_string();
    assert!(message.contains("0x-1"), "{message}");
}

#[test]
fn regression_crafted_dims_inside_compressed_elements_are_errors_not_panics() {
    let dir = tempfile::tempdir().unwrap();
    // The stored-block compressor itself is right: a whole dataset round-trips.
    let mut vars = inputs(10);
    vars.extend(measurements(10, 3));
    let (_, result) = load_bytes(dir.path(), "ok.mat", &compressed(&mat_bytes(&vars)));
    let dataset = result.unwrap();
    assert_eq!((dataset.n_samples(), dataset.n_landmarks()), (10, 3));

    for (rows, cols) in [(-1, -1), (65_536, 65_536)] {
        let bytes = compressed(&crafted_dims(rows, cols));
        let (path, result) = load_bytes(dir.path(), "c.mat", &bytes);
        let err = result.unwrap_err();
        assert!(
            matches!(err, DatasetError::Corrupt { .. }),
            "{rows}x{cols}: {err:?}"
        );
        assert!(
            err.to_string().contains(&path.display().to_string()),
            "{err}"
        );
    }
}

#[test]
fn regression_io_and_parse_messages_are_not_repeated() {
    let dir = tempfile::tempdir().unwrap();
    // A directory: "Is a directory (os error 21)" once, not twice.
    let err = Dataset::load(&[dir.path()]).unwrap_err();
    assert!(matches!(err, DatasetError::Io { .. }), "{err:?}");
    let io_text = std::fs::read(dir.path()).unwrap_err().to_string();
    let text = chain(&err);
    assert_eq!(text.matches(&io_text).count(), 1, "{text}");
    assert!(text.contains(&dir.path().display().to_string()), "{text}");

    let (_, result) = load_bytes(dir.path(), "junk.mat", b"not a mat file at all");
    let text = chain(&result.unwrap_err());
    assert!(
        text.matches("An error occurred while parsing the file")
            .count()
            <= 1,
        "{text}"
    );
}

#[test]
fn regression_non_mat_files_get_a_hint() {
    let dir = tempfile::tempdir().unwrap();
    let toml = b"[estimator]\nv_var = 0.01\nom_var = 0.25\n# padding the file past 128 bytes so the header is \
                 read in full .................................................................\n";
    for (name, bytes) in [
        ("empty.mat", &b""[..]),
        ("text.mat", &b"hello"[..]),
        ("scenario.toml", &toml[..]),
    ] {
        let (path, result) = load_bytes(dir.path(), name, bytes);
        let err = result.unwrap_err();
        assert!(matches!(err, DatasetError::Parse { .. }), "{name}: {err:?}");
        let message = err.to_string();
        assert!(
            message.starts_with(&path.display().to_string()),
            "{message}"
        );
        assert!(message.contains("MATLAB v5/v7 .mat file"), "{message}");
        assert!(message.contains("v7.3"), "{message}");
        assert!(message.contains("-v7"), "{message}");
    }

    // A v7.3 (HDF5) file: its 128-byte header says so, version 0x0200.
    let mut v73 = b"MATLAB 7.3 MAT-file, Platform: GLNXA64, Created on: Mon Jan  1 00:00:00 2024 HDF5 schema 1.00 .".to_vec();
    v73.resize(116, b' ');
    v73.extend_from_slice(&[0u8; 8]);
    v73.extend_from_slice(&0x0200u16.to_le_bytes());
    v73.extend_from_slice(b"IM");
    v73.extend_from_slice(b"\x89HDF\r\n\x1a\n");
    let (_, result) = load_bytes(dir.path(), "v73.mat", &v73);
    let message = result.unwrap_err().to_string();
    assert!(
        message.contains("v7.3 (HDF5)") && message.contains("-v7"),
        "{message}"
    );
}

#[test]
fn regression_truncated_files_say_so() {
    let dir = tempfile::tempdir().unwrap();
    let mut vars = inputs(50);
    vars.extend(measurements(50, 4));
    let full = mat_bytes(&vars);
    // Element starts: 128, then each element's 8-byte tag + declared size.
    let mut starts = vec![128usize];
    while *starts.last().unwrap() < full.len() {
        let o = *starts.last().unwrap();
        let size = u32::from_le_bytes(full[o + 4..o + 8].try_into().unwrap()) as usize;
        starts.push(o + 8 + size);
    }
    assert_eq!(*starts.last().unwrap(), full.len());

    // Cut in the middle of the 3rd variable's data (om).
    let cut = starts[2] + 100;
    let (path, result) = load_bytes(dir.path(), "cut.mat", &full[..cut]);
    let err = result.unwrap_err();
    assert!(matches!(err, DatasetError::Truncated { .. }), "{err:?}");
    let message = err.to_string();
    assert!(
        message.starts_with(&format!(
            "{} is truncated: it ends inside variable number 3",
            path.display()
        )),
        "{message}"
    );
    // Cut inside the 8-byte tag of the 4th.
    let (_, result) = load_bytes(dir.path(), "cut_tag.mat", &full[..starts[3] + 5]);
    let message = result.unwrap_err().to_string();
    assert!(message.contains("variable number 4"), "{message}");
    // Compressed files are walked the same way.
    let (_, result) = load_bytes(
        dir.path(),
        "cut_z.mat",
        &compressed(&full)[..starts[1] + 40],
    );
    let message = result.unwrap_err().to_string();
    assert!(message.contains("is truncated"), "{message}");
    // The header alone is a valid, empty file: then the variables are missing.
    let (_, result) = load_bytes(dir.path(), "header.mat", &full[..128]);
    assert!(
        matches!(result, Err(DatasetError::Missing { .. })),
        "{result:?}"
    );
}

#[test]
fn regression_first_valid_truth() {
    let mut vars = inputs(5);
    vars.extend(measurements(5, 2));
    assert!(
        Dataset::from_variables(&vars, "mem")
            .unwrap()
            .first_valid_truth()
            .is_none()
    );
    vars.push(MatVariable::column("x_true", vec![1.0, 2.0, 3.0, 4.0, 5.0]));
    vars.push(MatVariable::column("y_true", vec![0.0; 5]));
    vars.push(MatVariable::column("th_true", vec![0.5; 5]));
    vars.push(MatVariable::column("true_valid", vec![0.0; 5]));
    let none_valid = Dataset::from_variables(&vars, "mem").unwrap();
    assert!(none_valid.has_truth());
    assert!(!none_valid.has_valid_truth());
    assert_eq!(none_valid.first_valid_truth(), None);
    let last = vars.len() - 1;
    vars[last].data = vec![0.0, 0.0, 1.0, 0.0, 1.0];
    let some_valid = Dataset::from_variables(&vars, "mem").unwrap();
    assert!(some_valid.has_valid_truth());
    assert_eq!(
        some_valid.first_valid_truth(),
        Some(geometry::Pose::new(3.0, 0.0, 0.5))
    );
}

/// The recorded filter's start pose comes whole or not at all; a whole one is read back.
#[test]
fn a_partial_start_pose_is_refused_naming_what_is_missing() {
    let dir = tempfile::tempdir().unwrap();
    let mut vars = inputs(4);
    vars.extend(measurements(4, 2));
    vars.push(MatVariable::scalar("x_init", 1.5));
    let path = write(dir.path(), "partial.mat", &vars);
    let message = load_err(&[&path]);
    assert!(
        message.contains("x_init") && message.contains("`y_init`, `th_init`"),
        "{message}"
    );
    vars.push(MatVariable::scalar("y_init", -2.0));
    vars.push(MatVariable::scalar("th_init", 0.25));
    let path = write(dir.path(), "whole.mat", &vars);
    let dataset = Dataset::load(&[&path]).expect("whole start pose");
    assert_eq!(
        dataset.initial_estimate(),
        Some(geometry::Pose::new(1.5, -2.0, 0.25))
    );
}
