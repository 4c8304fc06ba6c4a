//! The CSV form of a dataset: the exact text written, bit-exact round trips, replay
//! of a CSV equal to replay of the same `.mat`, merging `.csv` with `.mat`, and an
//! error naming file, line (and column) for every way the text can be wrong.

mod common;

use std::path::{Path, PathBuf};

use common::{SimSpec, simulate, to_variables};
use estimator::{
    Dataset, DatasetError, MatVariable, read_dataset_csv, replay, write_dataset_csv, write_mat5,
};

/// The simulated run with truth invalid (and NaN) at samples 3 and 4, a lidar offset,
/// all four noise variables, and values that stress the number formatting.
fn rich_variables() -> Vec<MatVariable> {
    let spec = SimSpec {
        steps: 40,
        lidar_offset_m: 0.125,
        ..SimSpec::default()
    };
    let run = simulate(&spec, 11);
    let mut variables = to_variables(&run, &spec);
    let n = run.t.len();
    let mut valid = vec![1.0; n];
    valid[2] = 0.0;
    valid[3] = 0.0;
    for variable in &mut variables {
        match variable.name.as_str() {
            "x_true" => variable.data[2] = f64::NAN,
            "y_true" => variable.data[3] = f64::INFINITY,
            "v" => {
                variable.data[0] = -0.0;
                variable.data[1] = 0.1 + 0.2;
                variable.data[2] = 1e-300;
                variable.data[3] = 5e-324; // smallest subnormal
                variable.data[4] = 1.7976931348623157e308;
                variable.data[5] = -123_456_789.012_345_67;
            }
            _ => {}
        }
    }
    variables.push(MatVariable::column("true_valid", valid));
    variables.push(MatVariable::scalar("v_var", 0.01));
    variables.push(MatVariable::scalar("om_var", 1.0 / 3.0));
    variables.push(MatVariable::column(
        "r_var",
        vec![0.01, 0.02, 0.03, 0.04, 0.05, 0.06],
    ));
    variables.push(MatVariable::scalar("b_var", 0.25));
    variables.push(MatVariable::scalar("x_init", 0.1 + 0.2));
    variables.push(MatVariable::scalar("y_init", -1.25));
    variables.push(MatVariable::scalar("th_init", -0.0));
    variables
}

fn plain_variables() -> Vec<MatVariable> {
    let spec = SimSpec {
        steps: 40,
        ..SimSpec::default()
    };
    let run = simulate(&spec, 12);
    let mut variables = to_variables(&run, &spec);
    variables.retain(|v| !v.name.ends_with("_true") && v.name != "d");
    variables
}

fn csv_text(dataset: &Dataset) -> String {
    let mut out = Vec::new();
    write_dataset_csv(&mut out, dataset).unwrap();
    String::from_utf8(out).unwrap()
}

fn write_file(dir: &Path, name: &str, contents: &str) -> PathBuf {
    let path = dir.join(name);
    std::fs::write(&path, contents).unwrap();
    path
}

fn write_mat(dir: &Path, name: &str, variables: &[MatVariable]) -> PathBuf {
    let path = dir.join(name);
    write_mat5(std::fs::File::create(&path).unwrap(), variables).unwrap();
    path
}

/// Variables compared bit for bit (NaN equal to NaN, -0 different from 0).
fn assert_bit_exact(a: &[MatVariable], b: &[MatVariable]) {
    assert_eq!(a.len(), b.len());
    for (x, y) in a.iter().zip(b) {
        assert_eq!(
            (&x.name, x.rows, x.cols),
            (&y.name, y.rows, y.cols),
            "variable shape"
        );
        let bits = |v: &MatVariable| v.data.iter().map(|d| d.to_bits()).collect::<Vec<u64>>();
        assert_eq!(bits(x), bits(y), "values of `{}`", x.name);
    }
}

#[test]
fn writes_exactly_the_documented_text() {
    let variables = vec![
        MatVariable::column("t", vec![0.0, 0.1]),
        MatVariable::column("v", vec![1.0, -0.0]),
        MatVariable::column("om", vec![0.25, 0.1 + 0.2]),
        MatVariable::from_rows("r", 2, &[vec![7.5, 0.0], vec![7.25, 9.0]]).unwrap(),
        MatVariable::from_rows("b", 2, &[vec![-0.5, 0.0], vec![-0.75, 1e-7]]).unwrap(),
        MatVariable::from_rows("l", 2, &[vec![-6.0, -4.0], vec![8.0, 3.5]]).unwrap(),
        MatVariable::column("x_true", vec![1.0, f64::NAN]),
        MatVariable::column("y_true", vec![2.0, 0.0]),
        MatVariable::column("th_true", vec![0.5, 0.0]),
        MatVariable::column("true_valid", vec![1.0, 0.0]),
        MatVariable::scalar("d", 0.1),
        MatVariable::scalar("om_var", 0.25),
        MatVariable::scalar("r_var", 0.01),
    ];
    let dataset = Dataset::from_variables(&variables, "mem").unwrap();
    assert_eq!(
        csv_text(&dataset),
        "# bikeloop dataset v1\n\
         # landmark 1 -6 -4\n\
         # landmark 2 8 3.5\n\
         # d 0.1\n\
         # om_var 0.25\n\
         # r_var 0.01 0.01\n\
         t,v,om,x_true,y_true,th_true,true_valid,r1,b1,r2,b2\n\
         0,1,0.25,1,2,0.5,1,7.5,-0.5,0,0\n\
         0.1,-0,0.30000000000000004,NaN,0,0,0,7.25,-0.75,9,0.0000001\n"
    );
}

#[test]
fn round_trip_with_truth_is_bit_exact() {
    let dir = tempfile::tempdir().unwrap();
    let original = Dataset::from_variables(&rich_variables(), "sim").unwrap();
    let text = csv_text(&original);
    let path = write_file(dir.path(), "log.csv", &text);
    let loaded = Dataset::load(&[&path]).unwrap();
    assert_bit_exact(&original.to_variables(), &loaded.to_variables());
    assert!(loaded.has_truth());
    assert_eq!(loaded.truth(2), None);
    assert_eq!(loaded.lidar_offset_m(), Some(0.125));
    assert_eq!(loaded.noise(), original.noise());
    assert_eq!(loaded.origin(), [path.display().to_string()]);
    // And once more through the writer: the text itself is a fixed point.
    assert_eq!(csv_text(&loaded), text);
}

#[test]
fn round_trip_without_truth_is_bit_exact_and_has_no_truth_columns() {
    let original = Dataset::from_variables(&plain_variables(), "sim").unwrap();
    let text = csv_text(&original);
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some("# bikeloop dataset v1"));
    let metadata: Vec<&str> = text.lines().filter(|l| l.starts_with('#')).collect();
    assert_eq!(metadata.len(), 1 + 6, "version line and 6 landmarks only");
    assert_eq!(
        text.lines().nth(7),
        Some("t,v,om,r1,b1,r2,b2,r3,b3,r4,b4,r5,b5,r6,b6")
    );
    assert_eq!(text.lines().count(), 8 + original.n_samples());
    let loaded = read_dataset_csv(text.as_bytes(), Path::new("mem.csv")).unwrap();
    assert!(!loaded.has_truth());
    assert_eq!(loaded.lidar_offset_m(), None);
    assert_bit_exact(&original.to_variables(), &loaded.to_variables());
}

#[test]
fn replay_of_the_csv_equals_replay_of_the_mat() {
    let dir = tempfile::tempdir().unwrap();
    let spec = SimSpec {
        steps: 150,
        lidar_offset_m: 0.1,
        ..SimSpec::default()
    };
    let run = simulate(&spec, 21);
    let variables = to_variables(&run, &spec);
    let mat = write_mat(dir.path(), "run.mat", &variables);
    let from_mat = Dataset::load(&[&mat]).unwrap();
    let csv = write_file(dir.path(), "run.csv", &csv_text(&from_mat));
    let from_csv = Dataset::load(&[&csv]).unwrap();

    let config = common::replay_config(&spec, Some(run.initial_estimate));
    let a = replay(&from_mat, &config).unwrap();
    let b = replay(&from_csv, &config).unwrap();
    assert!(a.updates > 500, "the run must exercise the filter: {a:?}");
    assert!(a.rmse_x_m.is_some());
    assert_eq!(a, b);
}

#[test]
fn a_mat_and_a_csv_merge_either_way() {
    let dir = tempfile::tempdir().unwrap();
    let full = Dataset::from_variables(&rich_variables(), "sim").unwrap();
    let all = full.to_variables();
    let pick = |names: &[&str]| -> Vec<MatVariable> {
        all.iter()
            .filter(|v| names.contains(&v.name.as_str()))
            .cloned()
            .collect()
    };
    // The odometry in a .mat file, the measurements, map and noise in a CSV.
    let inputs = pick(&["t", "v", "om", "x_true", "y_true", "th_true", "true_valid"]);
    let mat = write_mat(dir.path(), "inputs.mat", &inputs);
    let text = csv_text(&full);
    let keep = ["t", "v", "om", "x_true", "y_true", "th_true", "true_valid"];
    let csv = write_file(dir.path(), "measurements.csv", &drop_columns(&text, &keep));
    assert!(
        Dataset::load(&[&csv])
            .unwrap_err()
            .to_string()
            .starts_with("variable `t` not found in"),
        "the CSV alone lacks t"
    );
    let merged = Dataset::load(&[&mat, &csv]).unwrap();
    assert_bit_exact(&full.to_variables(), &merged.to_variables());
    assert_eq!(
        merged.origin(),
        [mat.display().to_string(), csv.display().to_string()]
    );

    // A later .mat replaces the CSV's `v`.
    let faster = vec![MatVariable::column("v", vec![2.5; full.n_samples()])];
    let override_mat = write_mat(dir.path(), "v.mat", &faster);
    let complete_csv = write_file(dir.path(), "log.csv", &text);
    let merged = Dataset::load(&[&complete_csv, &override_mat]).unwrap();
    assert_eq!(merged.v_mps(), vec![2.5; full.n_samples()].as_slice());
    assert_eq!(merged.omega_radps(), full.omega_radps());
}

/// The CSV text without the named columns.
fn drop_columns(text: &str, names: &[&str]) -> String {
    let mut keep: Vec<bool> = Vec::new();
    let mut out = String::new();
    for line in text.lines() {
        if line.starts_with('#') {
            out.push_str(line);
        } else {
            let fields: Vec<&str> = line.split(',').collect();
            if keep.is_empty() {
                keep = fields.iter().map(|f| !names.contains(f)).collect();
            }
            let kept: Vec<&str> = fields
                .iter()
                .zip(&keep)
                .filter(|(_, k)| **k)
                .map(|(f, _)| *f)
                .collect();
            out.push_str(&kept.join(","));
        }
        out.push('\n');
    }
    out
}

#[test]
fn tolerates_spreadsheet_and_hand_edits() {
    let dir = tempfile::tempdir().unwrap();
    let tidy = "# bikeloop dataset v1\n\
                # landmark 1 1 2\n\
                # landmark 2 -3 4.5\n\
                # b_var 0.5\n\
                t,v,om,r1,b1,r2,b2\n\
                0,1,0.1,2,0.5,0,0\n\
                0.5,1.5,-0.1,2.5,0.25,3,-1\n";
    // BOM, CRLF, padded `#` lines, a comment, blank lines, spaces, other column order,
    // upper-case extension.
    let edited = "\u{feff}# bikeloop dataset v1,,,\r\n\
                  ## exported from a spreadsheet\r\n\
                  #  landmark  1 1 2,,,,\r\n\
                  \r\n\
                  # landmark 2 -3 4.5\r\n\
                  # b_var 0.5,\r\n\
                  r2,b2,t, om ,v,r1,b1\r\n\
                  0,0,0,0.1,1,2,0.5\r\n\
                  \r\n\
                  3, -1 ,0.5,-0.1,1.5,2.5,0.25\r\n";
    let a = Dataset::load(&[write_file(dir.path(), "tidy.csv", tidy)]).unwrap();
    let b = Dataset::load(&[write_file(dir.path(), "EDITED.CSV", edited)]).unwrap();
    assert_bit_exact(&a.to_variables(), &b.to_variables());
    assert_eq!(a.bearing_rad(1, 1), Some(-1.0));
    assert_eq!(a.noise().b_var, Some(vec![0.5, 0.5]));
    // Content decides for a file not named .csv.
    let c = Dataset::load(&[write_file(dir.path(), "log.txt", tidy)]).unwrap();
    assert_bit_exact(&a.to_variables(), &c.to_variables());
}

/// `contents` saved as `name` in a fresh directory: the load error and the file path.
fn csv_error(name: &str, contents: &[u8]) -> (String, String) {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join(name);
    std::fs::write(&path, contents).unwrap();
    let err = Dataset::load(&[&path]).expect_err("must fail");
    (err.to_string(), path.display().to_string())
}

const HEAD: &str = "# bikeloop dataset v1\n# landmark 1 1 2\n# landmark 2 -3 4\n";

#[test]
fn non_numeric_field_names_line_and_column() {
    let mut text = format!("{HEAD}t,v,om,r1,b1,r2,b2\n");
    for k in 0..20 {
        // Line 5 is the first data row, so row 13 is line 17.
        let om = if k == 12 {
            "abc".to_owned()
        } else {
            "0.1".into()
        };
        text.push_str(&format!("{k},1,{om},2,0.5,0,0\n"));
    }
    let (message, file) = csv_error("log.csv", text.as_bytes());
    assert_eq!(
        message,
        format!("{file}, line 17, column `om`: `abc` is not a number")
    );
    let text = format!("{HEAD}t,v,om,r1,b1,r2,b2\n0,1,0.1,2,,0,0\n");
    let (message, file) = csv_error("log.csv", text.as_bytes());
    assert_eq!(
        message,
        format!("{file}, line 5, column `b1`: is empty; every field needs a number")
    );
}

#[test]
fn structural_errors_name_file_and_line() {
    let rows = "0,1,0.1,2,0.5,0,0\n";
    let cases: Vec<(String, &str)> = vec![
        (
            String::new(),
            "line 1: the file is empty; a CSV dataset starts with `# bikeloop dataset v1`",
        ),
        (
            "t,v,om\n0,1,2\n".into(),
            "line 1: not a bikeloop CSV dataset: line 1 must be `# bikeloop dataset v1` \
             (got `t,v,om`)",
        ),
        (
            "# bikeloop dataset v2\n".into(),
            "line 1: unsupported format version `v2`; this reader knows `# bikeloop dataset v1`",
        ),
        (
            format!("{HEAD}\n"),
            "line 4: the file ends without a header row; after the `#` lines a row naming \
             the columns is needed, e.g. `t,v,om,r1,b1`",
        ),
        (
            format!("{HEAD}{rows}"),
            "line 4: the header row is missing: this looks like a data row; after the `#` \
             lines a row naming the columns is needed, e.g. `t,v,om,r1,b1`",
        ),
        (
            format!("{HEAD}t,v,omega,r1,b1,r2,b2\n{rows}"),
            "line 4: unknown column `omega` (column 3); the columns are t, v, om, x_true, \
             y_true, th_true, true_valid, odometry_held, r1, b1, r2, b2, ...",
        ),
        (
            format!("{HEAD}t,v,om,r01,b1\n"),
            "line 4: unknown column `r01` (column 4); the columns are t, v, om, x_true, \
             y_true, th_true, true_valid, odometry_held, r1, b1, r2, b2, ...",
        ),
        (
            format!("{HEAD}t,v,,om\n"),
            "line 4: column 3 of the header row has no name",
        ),
        (
            format!("{HEAD}t,v,om,t\n"),
            "line 4: column `t` appears twice in the header row",
        ),
        (
            format!("{HEAD}t,v,om,r1,b1,r2\n"),
            "line 4: column `b2` is missing: the header has 2 range and 1 bearing columns, \
             but r1, b1 to r2, b2 are needed, one pair per landmark",
        ),
        (
            format!("{HEAD}t,v,om,r1,b1,r3,b3\n"),
            "line 4: column `r2` is missing: the header has 2 range and 2 bearing columns, \
             but r1, b1 to r3, b3 are needed, one pair per landmark",
        ),
        (
            format!("{HEAD}t,v,om,r1,b1\n"),
            "line 4: the range and bearing columns (r1, b1 to r1, b1) do not match the 2 \
             `# landmark` lines; give one pair per landmark",
        ),
        (
            format!("{HEAD}t,v,om,r1,b1,r2,b2\n{rows}0,1,0.1,2,0.5,0\n"),
            "line 6: has 6 fields but the header row (line 4) has 7 columns",
        ),
        (
            format!("{HEAD}t,v,om,r1,b1,r2,b2\n{rows}# d 0.1\n"),
            "line 6: a `#` line after the header row (line 4); metadata and comments must \
             come before it",
        ),
    ];
    for (text, expected) in cases {
        let (message, file) = csv_error("log.csv", text.as_bytes());
        assert_eq!(message, format!("{file}, {expected}"), "for:\n{text}");
    }
}

#[test]
fn metadata_errors_name_file_and_line() {
    let table = "t,v,om,r1,b1,r2,b2\n0,1,0.1,2,0.5,0,0\n";
    let cases = [
        (
            "# landmark 1 1\n",
            "line 2: `# landmark` needs 3 values, `# landmark <id> <x_m> <y_m>` (got 2)",
        ),
        (
            "# landmark one 1 2\n",
            "line 2: `# landmark`: the id `one` is not a whole number (expected 1)",
        ),
        (
            "# landmark 1 1 2\n# landmark 3 1 2\n",
            "line 3: `# landmark 3`: landmark ids must count 1, 2, 3, ... in order; expected 2",
        ),
        (
            "# landmark 1 1 2\n# landmark 2 x 2\n",
            "line 3: `# landmark 2`: `x` is not a number",
        ),
        (
            "# lidar 0.1\n",
            "line 2: unknown metadata `# lidar`; the keys are landmark, d, v_var, om_var, \
             r_var, b_var, x_init, y_init, th_init, scan (a free comment starts with `##`)",
        ),
        ("#\n", "line 2: an empty `#` line; write `##` for a comment"),
        (
            "# d 0.1\n# d 0.2\n",
            "line 3: `# d` is given twice (first on line 2)",
        ),
        (
            "# d 0.1 0.2\n",
            "line 2: `# d` needs exactly one value (got 2)",
        ),
        (
            "# v_var fast\n",
            "line 2: `# v_var`: `fast` is not a number",
        ),
        (
            "# r_var\n",
            "line 2: `# r_var` needs a value: one per landmark, or one for all",
        ),
        (
            "# landmark 1 1 2\n# b_var 0.1 0.2 0.3\n# landmark 2 3 4\n",
            "line 3: `# b_var` has 3 values but there are 2 landmarks; give one value, or \
             one per landmark",
        ),
    ];
    for (metadata, expected) in cases {
        let text = format!("# bikeloop dataset v1\n{metadata}{table}");
        let (message, file) = csv_error("log.csv", text.as_bytes());
        assert_eq!(message, format!("{file}, {expected}"), "for:\n{text}");
    }
}

#[test]
fn non_utf8_is_reported_with_its_line() {
    let mut bytes = format!("{HEAD}t,v,om,r1,b1,r2,b2\n").into_bytes();
    bytes.extend_from_slice(b"0,1,0.1,2,0.5,0,\xff\n");
    let (message, file) = csv_error("log.csv", &bytes);
    let offset = bytes.len() - 2;
    assert_eq!(
        message,
        format!(
            "{file}, line 5: is not UTF-8 text (invalid byte at offset {offset}); a CSV \
             dataset is plain text"
        )
    );
}

#[test]
fn values_are_then_checked_by_the_dataset_validation() {
    let header = format!("{HEAD}t,v,om,r1,b1,r2,b2\n");
    let row = "0,1,0.1,2,0.5,0,0\n";
    // (the file, its error with FILE for the file's path)
    let cases = [
        (
            format!("{header}{row}1,1,NaN,2,0.5,0,0\n"),
            "`om` in FILE has a non-finite value at sample 2",
        ),
        (
            format!("{header}{row}1,1,0.1,2,0.5,0,0\n1,1,0.1,2,0.5,0,0\n"),
            "`t` in FILE is not strictly increasing at sample 3 (t=1 after 1)",
        ),
        (
            format!("{header}0,1,0.1,-2,0.5,0,0\n"),
            "`r` in FILE has a negative range (-2) at sample 1, landmark 1; use 0 for \
             \"not seen\"",
        ),
        // No landmark lines and nothing else to take `l` from.
        (
            "# bikeloop dataset v1\nt,v,om,r1,b1\n0,1,0.1,2,0.5\n".to_owned(),
            "variable `l` not found in FILE; the replay needs t, v, om, r, b, l",
        ),
    ];
    for (text, expected) in cases {
        let (message, file) = csv_error("log.csv", text.as_bytes());
        assert_eq!(message, expected.replace("FILE", &file), "{text}");
    }
}

#[test]
fn the_error_is_structured() {
    let err = read_dataset_csv(
        format!("{HEAD}t,v,om,r1,b1,r2,b2\n0,x,0,0,0,0,0\n").as_bytes(),
        Path::new("mem.csv"),
    )
    .unwrap_err();
    match err {
        DatasetError::Csv {
            file,
            line,
            column,
            message,
        } => {
            assert_eq!(file, PathBuf::from("mem.csv"));
            assert_eq!(line, 5);
            assert_eq!(column.as_deref(), Some("v"));
            assert_eq!(message, "`x` is not a number");
        }
        other => panic!("expected DatasetError::Csv, got {other:?}"),
    }
}

#[test]
fn a_file_not_named_csv_and_not_csv_is_still_read_as_mat() {
    let (message, file) = csv_error("log.dat", b"t,v,om\n0,1,2\n");
    assert!(
        message.starts_with(&format!("{file} is not a readable MATLAB")),
        "{message}"
    );
}

#[test]
fn the_real_dataset_round_trips_bit_exactly() {
    // Read at run time (see tests/mrclam.rs).
    let path = std::env::var_os("CARGO_MANIFEST_DIR")
        .map_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")), PathBuf::from)
        .join("../../shared/data/mrclam2_robot1.mat");
    let original = Dataset::load(&[&path]).unwrap();
    let start = std::time::Instant::now();
    let text = csv_text(&original);
    let loaded = read_dataset_csv(text.as_bytes(), Path::new("mrclam.csv")).unwrap();
    eprintln!(
        "{} bytes, {} samples, {:?}",
        text.len(),
        original.n_samples(),
        start.elapsed()
    );
    assert_bit_exact(&original.to_variables(), &loaded.to_variables());
}
