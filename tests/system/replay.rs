//! `bikeloop replay`: synthetic fixtures written with the project's MAT v5 writer, error
//! cases, and the real UTIAS MRCLAM robot in `../shared/data` (issue: replay on real data).

use std::path::Path;

use estimator::{MatVariable, write_mat5};

use crate::harness::{argv, bikeloop, bikeloop_in, shared_data};

/// A noise-free unicycle drive past three landmarks: `n` samples at 10 Hz.
/// Measurements are exact, so a replay must track the truth closely.
fn synthetic_variables(n: usize, with_truth: bool) -> Vec<MatVariable> {
    let landmarks = [(10.0, 5.0), (20.0, -5.0), (30.0, 8.0)];
    let dt = 0.1;
    let (v, om) = (1.0, 0.02);
    let (mut x, mut y, mut th) = (0.0f64, 0.0f64, 0.0f64);
    let (mut t, mut vs, mut oms, mut xs, mut ys, mut ths) =
        (vec![], vec![], vec![], vec![], vec![], vec![]);
    let mut r_rows = Vec::new();
    let mut b_rows = Vec::new();
    for k in 0..n {
        t.push(k as f64 * dt);
        vs.push(v);
        oms.push(om);
        xs.push(x);
        ys.push(y);
        ths.push(th);
        let mut r_row = Vec::new();
        let mut b_row = Vec::new();
        for (lx, ly) in landmarks {
            let (dx, dy): (f64, f64) = (lx - x, ly - y);
            r_row.push(dx.hypot(dy));
            b_row.push(geometry::wrap_angle(dy.atan2(dx) - th));
        }
        r_rows.push(r_row);
        b_rows.push(b_row);
        // The seed's Euler motion model, so the EKF's model is exact.
        x += dt * v * th.cos();
        y += dt * v * th.sin();
        th += dt * om;
    }
    let mut vars = vec![
        MatVariable::column("t", t),
        MatVariable::column("v", vs),
        MatVariable::column("om", oms),
        MatVariable::from_rows("r", 3, &r_rows).expect("r"),
        MatVariable::from_rows("b", 3, &b_rows).expect("b"),
        MatVariable::from_rows(
            "l",
            2,
            &landmarks
                .iter()
                .map(|&(a, b)| vec![a, b])
                .collect::<Vec<_>>(),
        )
        .expect("l"),
    ];
    if with_truth {
        vars.push(MatVariable::column("x_true", xs));
        vars.push(MatVariable::column("y_true", ys));
        vars.push(MatVariable::column("th_true", ths));
    }
    vars
}

fn write(path: &Path, vars: &[MatVariable]) {
    let file = std::fs::File::create(path).expect("create mat");
    write_mat5(std::io::BufWriter::new(file), vars).expect("write mat");
}

#[test]
fn replay_synthetic_dataset_reports_every_key_and_tracks_the_truth() {
    let dir = tempfile::tempdir().expect("tempdir");
    write(
        &dir.path().join("drive.mat"),
        &synthetic_variables(300, true),
    );
    let run = bikeloop_in(
        dir.path(),
        &argv("replay drive.mat --r-var 0.01 --b-var 0.01 --format json --out est.csv"),
    );
    run.expect_code(0);
    let json = run.json();
    for key in [
        "steps",
        "updates",
        "gated",
        "rmse_x_m",
        "rmse_y_m",
        "rmse_heading_rad",
        "max_error_x_m",
        "max_error_y_m",
        "max_error_heading_rad",
        "within_3sigma",
        "nis_mean",
        "noise",
    ] {
        assert!(json.get(key).is_some(), "missing key {key} in {json}");
    }
    assert_eq!(json["steps"], 299);
    assert!(json["rmse_x_m"].as_f64().expect("rmse") < 0.05, "{json}");
    assert!(
        json["rmse_heading_rad"].as_f64().expect("rmse") < 0.05,
        "{json}"
    );
    assert_eq!(
        json["noise"]["r_var"],
        serde_json::json!([0.01, 0.01, 0.01])
    );
    assert_eq!(json["noise_sources"]["r_var"], "flag");
    assert_eq!(json["noise_sources"]["v_var"], "scenario");
    let csv = std::fs::read_to_string(dir.path().join("est.csv")).expect("csv");
    let mut lines = csv.lines();
    assert!(
        lines
            .next()
            .expect("header")
            .starts_with("t_s,x_m,y_m,heading_rad")
    );
    assert_eq!(lines.count(), 300, "one row per sample");
}

#[test]
fn replay_merges_files_like_matlab_load_and_starts_at_the_scenario_without_truth() {
    let dir = tempfile::tempdir().expect("tempdir");
    let vars = synthetic_variables(50, false);
    let (inputs, measurements): (Vec<_>, Vec<_>) = vars
        .into_iter()
        .partition(|v| ["t", "v", "om"].contains(&v.name.as_str()));
    write(&dir.path().join("my_input.mat"), &inputs);
    write(&dir.path().join("my_measurements.mat"), &measurements);
    let run = bikeloop_in(
        dir.path(),
        &argv("replay my_input.mat my_measurements.mat --r-var 0.01 --b-var 0.25 --format json"),
    );
    run.expect_code(0);
    let json = run.json();
    assert_eq!(json["steps"], 49);
    assert!(json["rmse_x_m"].is_null(), "no truth, no score: {json}");
    assert!(json["updates"].as_u64().expect("updates") > 0);
}

#[test]
fn replay_uses_noise_variables_from_the_file_unless_a_flag_overrides_them() {
    let dir = tempfile::tempdir().expect("tempdir");
    let mut vars = synthetic_variables(50, true);
    vars.push(MatVariable::scalar("r_var", 0.04));
    vars.push(MatVariable::scalar("b_var", 0.0025));
    vars.push(MatVariable::scalar("v_var", 0.02));
    write(&dir.path().join("noisy.mat"), &vars);
    let json = bikeloop_in(dir.path(), &["replay", "noisy.mat", "--format", "json"])
        .expect_code(0)
        .json();
    assert_eq!(
        json["noise"]["r_var"],
        serde_json::json!([0.04, 0.04, 0.04])
    );
    assert_eq!(json["noise"]["v_var"], 0.02);
    assert_eq!(json["noise_sources"]["r_var"], "dataset");
    let json = bikeloop_in(
        dir.path(),
        &["replay", "noisy.mat", "--v-var", "0.5", "--format", "json"],
    )
    .expect_code(0)
    .json();
    assert_eq!(json["noise"]["v_var"], 0.5);
    assert_eq!(json["noise_sources"]["v_var"], "flag");
}

#[test]
fn replay_missing_variable_exits_2_naming_it() {
    let dir = tempfile::tempdir().expect("tempdir");
    let vars: Vec<_> = synthetic_variables(20, true)
        .into_iter()
        .filter(|v| v.name != "om")
        .collect();
    write(&dir.path().join("broken.mat"), &vars);
    let run = bikeloop_in(dir.path(), &["replay", "broken.mat"]);
    run.expect_code(2)
        .expect_stderr("`om`")
        .expect_stderr_lacks("panicked");
}

#[test]
fn replay_nan_in_a_dataset_exits_2_naming_the_variable_and_sample() {
    let dir = tempfile::tempdir().expect("tempdir");
    let mut vars = synthetic_variables(20, true);
    for var in &mut vars {
        if var.name == "v" {
            var.data[6] = f64::NAN;
        }
    }
    write(&dir.path().join("nan.mat"), &vars);
    let run = bikeloop_in(dir.path(), &["replay", "nan.mat", "--r-var", "0.01"]);
    run.expect_code(2);
    assert!(
        run.stderr.contains("`v`") && run.stderr.contains('7'),
        "{}",
        run.stderr
    );
}

#[test]
fn replay_rejects_bad_flags_with_exit_2() {
    let dir = tempfile::tempdir().expect("tempdir");
    write(&dir.path().join("d.mat"), &synthetic_variables(20, true));
    for (flags, needle) in [
        (vec!["--gate", "1.5"], "--gate"),
        (vec!["--init", "1,2"], "--init"),
        (vec!["--r-var", "-1"], "--r-var"),
        (vec!["--r-var", "0.1,0.2"], "--r-var has 2 values"),
        (vec!["--max-range", "0"], "--max-range"),
    ] {
        let mut args = vec!["replay", "d.mat"];
        args.extend(flags.iter().copied());
        let run = bikeloop_in(dir.path(), &args);
        run.expect_code(2);
        assert!(run.stderr.contains(needle), "{flags:?}: {}", run.stderr);
    }
}

#[test]
fn replay_missing_file_exits_2_naming_it() {
    let run = bikeloop(&["replay", "nowhere.mat"]);
    run.expect_code(2).expect_stderr("nowhere.mat");
}

#[test]
fn replay_help_states_the_noise_precedence() {
    let run = bikeloop(&["replay", "--help"]);
    run.expect_code(0).expect_stdout("precedence");
    for flag in [
        "--v-var",
        "--om-var",
        "--r-var",
        "--b-var",
        "--gate",
        "--max-range",
        "--init",
        "--out",
    ] {
        assert!(run.stdout.contains(flag), "{flag} missing from help");
    }
}

/// The settings documented in the README for the MRCLAM robot.
const MRCLAM_SETTINGS: [&str; 8] = [
    "--v-var", "0.01", "--om-var", "0.25", "--r-var", "0.0225", "--b-var", "0.0025",
];

fn replay_mrclam(extra: &[&str]) -> serde_json::Value {
    let data = shared_data("mrclam2_robot1.mat");
    assert!(
        data.exists(),
        "real-data test needs {} (the shared data folder beside the clone)",
        data.display()
    );
    let data = data.to_string_lossy().into_owned();
    let mut args = vec!["replay", data.as_str(), "--format", "json"];
    args.extend(MRCLAM_SETTINGS);
    args.extend(extra);
    bikeloop(&args).expect_code(0).json()
}

#[test]
fn replay_real_mrclam_robot_meets_accuracy_and_gating_helps() {
    let gated = replay_mrclam(&["--gate", "0.99"]);
    let rmse = |json: &serde_json::Value, key: &str| json[key].as_f64().unwrap_or(f64::INFINITY);
    assert_eq!(gated["steps"], 94998);
    for key in ["rmse_x_m", "rmse_y_m", "rmse_heading_rad"] {
        assert!(
            rmse(&gated, key) <= 0.15,
            "{key} = {} > 0.15",
            rmse(&gated, key)
        );
    }
    let n_gated = gated["gated"].as_u64().expect("gated");
    assert!(n_gated > 0, "real camera data has outliers");
    let per_landmark: u64 = gated["gated_per_landmark"]
        .as_array()
        .expect("per landmark")
        .iter()
        .map(|v| v.as_u64().expect("u64"))
        .sum();
    assert_eq!(per_landmark, n_gated);
    assert_eq!(gated["noise"]["b_var"].as_array().expect("b_var").len(), 15);
    assert_eq!(gated["noise"]["v_var"], 0.01);

    let ungated = replay_mrclam(&["--gate", "off"]);
    assert_eq!(ungated["gated"], 0);
    assert_eq!(ungated["gate"], "off");
    for key in ["rmse_x_m", "rmse_y_m", "rmse_heading_rad"] {
        assert!(
            rmse(&ungated, key) > rmse(&gated, key),
            "{key}: gate off {} should be worse than gated {}",
            rmse(&ungated, key),
            rmse(&gated, key)
        );
    }
}

#[test]
fn replay_real_mrclam_without_noise_settings_says_how_to_set_them() {
    let data = shared_data("mrclam2_robot1.mat");
    let run = bikeloop(&["replay", &data.to_string_lossy()]);
    run.expect_code(2)
        .expect_stderr("--r-var")
        .expect_stderr("15");
}

/// The replay's recording has its own layout and content: NIS against the band under the
/// gate, NEES, gated and inflated observations per landmark equal to the report's counts,
/// and the summary in the log (`tests/python/check_replay_recording.py`). Once with the hard
/// gate (observations gated, a truncated band) and once with the default soft gate
/// (observations inflated).
#[test]
fn replay_recording_of_real_data_has_its_own_layout_and_counts() {
    let root = crate::harness::repo_root();
    let python = root.join(".venv/bin/python");
    assert!(
        python.exists(),
        "{} missing: run scripts/install-python.sh",
        python.display()
    );
    let data = shared_data("mrclam2_robot1.mat");
    let data = data.to_string_lossy().into_owned();
    let dir = tempfile::tempdir().expect("tempdir");
    for gate in ["0.99", "inflate"] {
        let recording = dir.path().join(format!("replay-{gate}.rrd"));
        let report = dir.path().join(format!("replay-{gate}.json"));
        let recording_arg = recording.to_string_lossy().into_owned();
        let mut args = vec!["replay", data.as_str(), "--format", "json"];
        args.extend(MRCLAM_SETTINGS);
        args.extend(["--gate", gate, "--recording", recording_arg.as_str()]);
        let run = bikeloop(&args);
        run.expect_code(0);
        let json = run.json();
        let counted = if gate == "0.99" { "gated" } else { "inflated" };
        assert!(
            json[counted].as_u64().unwrap_or(0) > 0,
            "gate {gate}: the replay {counted} nothing, so the check below checks nothing"
        );
        std::fs::write(&report, &run.stdout).expect("write the report");
        let output = std::process::Command::new(&python)
            .arg(root.join("tests/python/check_replay_recording.py"))
            .arg(&recording)
            .arg(&report)
            .output()
            .expect("run check_replay_recording.py");
        let stdout = String::from_utf8_lossy(&output.stdout);
        let stderr = String::from_utf8_lossy(&output.stderr);
        assert!(
            output.status.success() && stdout.starts_with("ok ("),
            "gate {gate}: the recording check failed\n--- stdout\n{stdout}\n--- stderr\n{stderr}"
        );
    }
}

/// No replay overwrites another's recording: without `--recording` each replay gets a fresh
/// `runs/replay-<dataset>/<n>/`, and a `--recording` file that exists is refused (exit 2)
/// before the replay runs.
#[test]
fn replays_keep_each_others_recordings() {
    let dir = tempfile::tempdir().expect("tempdir");
    write(&dir.path().join("d.mat"), &synthetic_variables(50, true));
    for n in 1..=2 {
        bikeloop_in(
            dir.path(),
            &["replay", "d.mat", "--r-var", "0.01", "--b-var", "0.01"],
        )
        .expect_code(0);
        let file = dir.path().join(format!("runs/replay-d/{n}/recording.rrd"));
        assert!(
            file.is_file(),
            "replay {n} did not write {}",
            file.display()
        );
    }
    let first = dir.path().join("runs/replay-d/1/recording.rrd");
    let before = std::fs::read(&first).expect("read");
    let run = bikeloop_in(
        dir.path(),
        &argv("replay d.mat --r-var 0.01 --b-var 0.01 --recording runs/replay-d/1/recording.rrd"),
    );
    run.expect_code(2).expect_stderr("--recording");
    assert_eq!(
        std::fs::read(&first).expect("read"),
        before,
        "the file was kept"
    );
}

/// The rows of the README's fault table: the `--fault` spec (`None`: fault-free) and the
/// RMSE x / y / heading as printed.
fn readme_fault_rows() -> Vec<(Option<String>, String)> {
    let readme = std::fs::read_to_string(crate::harness::repo_root().join("README.md"))
        .expect("read README.md");
    let start = readme
        .find("<!-- figures: fault-table")
        .expect("the README has the fault table");
    let end = start
        + readme[start..]
            .find("<!-- /figures: fault-table -->")
            .expect("the fault table ends");
    readme[start..end]
        .lines()
        .filter(|line| line.starts_with("| fault-free") || line.starts_with("| `"))
        .map(|line| {
            let cells: Vec<&str> = line.split('|').map(str::trim).collect();
            let spec = cells[1].trim_matches('`');
            let spec = (spec != "fault-free").then(|| spec.to_owned());
            (spec, cells[3].to_owned())
        })
        .collect()
}

/// Issue 29: replaying the `log.mat` of each row of the README's fault table repeats that
/// run's estimate: its RMSE to the printed digits (the same f64, in fact), its inflated and
/// gated counts and its re-initialisations. Before, the replay had no divergence monitor
/// and no re-initialisation (`ice` and `kidnap` differed from the second digit), the log
/// held the odometry the sim sent, not the estimator's (`drop` differed), and a `ghost`
/// observation of a landmark seen twice in a scan was lost from the log.
#[test]
fn replaying_the_log_of_each_fault_table_row_repeats_that_runs_estimate() {
    let rows = readme_fault_rows();
    assert!(
        rows.len() >= 10,
        "only {} rows in the fault table",
        rows.len()
    );
    let dir = tempfile::tempdir().expect("tempdir");
    for (index, (spec, printed)) in rows.iter().enumerate() {
        let out = format!("run{index}");
        let mut args = vec!["run", "--in-process", "--no-record", "--format", "json"];
        args.extend(["--out", out.as_str()]);
        if let Some(spec) = spec {
            args.extend(["--fault", spec.as_str()]);
        }
        let run = bikeloop_in(dir.path(), &args);
        let summary = run.json();
        let log = format!("{out}/log.mat");
        let replay = bikeloop_in(
            dir.path(),
            &["replay", log.as_str(), "--no-record", "--format", "json"],
        );
        replay.expect_code(0);
        let replay = replay.json();
        let label = spec.as_deref().unwrap_or("fault-free");
        let figure = |json: &serde_json::Value, key: &str| {
            json[key]
                .as_f64()
                .unwrap_or_else(|| panic!("{label}: no {key} in {json}"))
        };
        let estimator = &summary["estimator"];
        let digits = ["rmse_x_m", "rmse_y_m", "rmse_heading_rad"]
            .map(|key| format!("{:.3}", figure(&replay, key)))
            .join(" / ");
        assert_eq!(
            &digits, printed,
            "{label}: the replay's RMSE against the README"
        );
        for key in ["rmse_x_m", "rmse_y_m", "rmse_heading_rad", "nees_mean"] {
            assert_eq!(
                figure(&replay, key),
                figure(estimator, key),
                "{label}: {key} of the replay and the run"
            );
        }
        for (replay_key, run_value) in [
            ("inflated", &estimator["inflated"]),
            ("gated", &estimator["gated"]),
            ("reinitialisations", &summary["reinitialisations"]),
        ] {
            assert_eq!(&replay[replay_key], run_value, "{label}: {replay_key}");
        }
    }
}

/// Issue 29: `replay --scenario FILE` uses FILE's `[estimator]` noise over the dataset's own
/// variables (the user named the file for this replay; before, the dataset won and a tuned
/// file was ignored); the flags still win over both; without `--scenario` the dataset wins
/// over the built-in scenario.
#[test]
fn a_named_scenarios_noise_wins_over_the_datasets_and_the_flags_over_both() {
    let dir = tempfile::tempdir().expect("tempdir");
    let mut vars = synthetic_variables(50, true);
    vars.push(MatVariable::scalar("r_var", 0.04));
    vars.push(MatVariable::scalar("v_var", 0.02));
    write(&dir.path().join("noisy.mat"), &vars);
    crate::harness::write_edited_seed(
        dir.path(),
        "mine.toml",
        &[
            (
                "r_var = [0.01, 0.01, 0.01, 0.09, 0.09, 0.09]",
                "r_var = 0.3",
            ),
            ("v_var = 0.01 ", "v_var = 0.07 "),
        ],
    );
    let replay = |extra: &[&str]| {
        let mut args = vec!["replay", "noisy.mat", "--format", "json", "--no-record"];
        args.extend_from_slice(extra);
        bikeloop_in(dir.path(), &args).expect_code(0).json()
    };
    let named = replay(&["--scenario", "mine.toml"]);
    assert_eq!(named["noise"]["r_var"], serde_json::json!([0.3, 0.3, 0.3]));
    assert_eq!(named["noise"]["v_var"], 0.07);
    assert_eq!(named["noise_sources"]["r_var"], "scenario");
    assert_eq!(named["noise_sources"]["v_var"], "scenario");
    let flagged = replay(&["--scenario", "mine.toml", "--r-var", "0.5"]);
    assert_eq!(
        flagged["noise"]["r_var"],
        serde_json::json!([0.5, 0.5, 0.5])
    );
    assert_eq!(flagged["noise_sources"]["r_var"], "flag");
    assert_eq!(flagged["noise_sources"]["v_var"], "scenario");
    let unnamed = replay(&[]);
    assert_eq!(
        unnamed["noise"]["r_var"],
        serde_json::json!([0.04, 0.04, 0.04])
    );
    assert_eq!(unnamed["noise_sources"]["r_var"], "dataset");
}

/// The replay's output and recording show the estimator's re-initialisations: the log of a
/// kidnapped run replays with its divergence and re-initialisation in `events` and in the
/// table, and the recording's `/log/replay` has a line for each
/// (`tests/python/check_replay_recording.py`).
#[test]
fn a_replay_shows_the_runs_re_initialisations_in_its_output_and_recording() {
    let root = crate::harness::repo_root();
    let python = root.join(".venv/bin/python");
    let dir = tempfile::tempdir().expect("tempdir");
    bikeloop_in(
        dir.path(),
        &argv("run --in-process --no-record --out kidnap --fault kidnap@30:dx_m=5"),
    )
    .expect_code(0);
    let run = bikeloop_in(
        dir.path(),
        &argv("replay kidnap/log.mat --format json --recording replay.rrd"),
    );
    run.expect_code(0);
    let json = run.json();
    let kinds: Vec<&str> = json["events"]
        .as_array()
        .expect("events")
        .iter()
        .map(|e| e["kind"].as_str().expect("kind"))
        .collect();
    assert!(kinds.contains(&"divergence_declared"), "{kinds:?}");
    assert_eq!(
        kinds.iter().filter(|k| **k == "reinitialised").count() as u64,
        json["reinitialisations"]
            .as_u64()
            .expect("reinitialisations")
    );
    assert!(json["reinitialisations"].as_u64() >= Some(1), "{json}");
    let table = bikeloop_in(dir.path(), &argv("replay kidnap/log.mat --no-record"));
    table
        .expect_code(0)
        .expect_stdout("re-initialised from the scan")
        .expect_stdout("divergence declared");
    std::fs::write(dir.path().join("replay.json"), &run.stdout).expect("write the report");
    let output = std::process::Command::new(&python)
        .arg(root.join("tests/python/check_replay_recording.py"))
        .arg(dir.path().join("replay.rrd"))
        .arg(dir.path().join("replay.json"))
        .output()
        .expect("run check_replay_recording.py (scripts/install-python.sh)");
    assert!(
        output.status.success(),
        "the recording check failed:\n{}{}",
        String::from_utf8_lossy(&output.stdout),
        String::from_utf8_lossy(&output.stderr)
    );
}
