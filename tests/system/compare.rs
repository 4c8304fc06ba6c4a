//! `bikeloop compare`: a fault-free and an ice run side by side. The JSON figures equal each
//! run's `summary.json` and their differences; the recording passes the real
//! `rerun rrd verify` and holds both runs under their prefixes with the ice run's fault
//! window; bad input is refused before anything is written.

use std::process::Command;

use crate::harness::{argv, bikeloop_in, repo_root};

fn summary(dir: &std::path::Path, run: &str) -> serde_json::Value {
    crate::harness::read_summary(&dir.join(run))
}

#[test]
fn compare_puts_two_runs_side_by_side_in_a_table_and_one_recording() {
    let dir = tempfile::tempdir().expect("tempdir");
    bikeloop_in(dir.path(), &argv("run --in-process --out calm")).expect_code(0);
    bikeloop_in(
        dir.path(),
        &argv("run --in-process --fault ice@30..40:mu=0.2 --out ice"),
    )
    .expect_code(0);
    let json = bikeloop_in(
        dir.path(),
        &argv("compare calm ice --out both.rrd --format json"),
    )
    .expect_code(0)
    .json();
    let (calm, ice) = (summary(dir.path(), "calm"), summary(dir.path(), "ice"));
    let labels: Vec<&str> = json["runs"]
        .as_array()
        .expect("runs")
        .iter()
        .map(|r| r["label"].as_str().expect("label"))
        .collect();
    assert_eq!(labels, ["calm", "ice"]);
    let figure = |name: &str| {
        json["figures"]
            .as_array()
            .expect("figures")
            .iter()
            .find(|f| f["name"] == name)
            .unwrap_or_else(|| panic!("no figure {name:?}"))
            .clone()
    };
    for (name, pointer) in [
        ("RMSE x [m]", "/estimator/rmse_x_m"),
        ("RMSE y [m]", "/estimator/rmse_y_m"),
        ("true cross-track max [m]", "/controller/cte_max_m"),
        ("re-initialisations", "/reinitialisations"),
        ("trajectory hash", "/trajectory_hash"),
    ] {
        let f = figure(name);
        assert_eq!(
            f["values"][0],
            calm.pointer(pointer).cloned().unwrap(),
            "{name}"
        );
        assert_eq!(
            f["values"][1],
            ice.pointer(pointer).cloned().unwrap(),
            "{name}"
        );
        if let (Some(a), Some(b)) = (
            calm.pointer(pointer).and_then(|v| v.as_f64()),
            ice.pointer(pointer).and_then(|v| v.as_f64()),
        ) {
            assert_eq!(f["differences"][0].as_f64(), Some(b - a), "{name}");
        }
    }
    // The fault-free run has no fault 0: its value is null, and so is the difference.
    let recovered = figure("fault 0: recovered after [s]");
    assert!(recovered["values"][0].is_null());
    assert_eq!(
        recovered["values"][1],
        ice["faults"][0]["recovered_after_s"]
    );
    assert!(recovered["differences"][0].is_null());

    let recording = dir.path().join("both.rrd");
    let rerun = repo_root().join(".venv/bin/rerun");
    let verify = Command::new(&rerun)
        .args(["rrd", "verify"])
        .arg(&recording)
        .output()
        .expect("rerun rrd verify (scripts/install.sh makes .venv)");
    assert!(
        verify.status.success(),
        "{}",
        String::from_utf8_lossy(&verify.stderr)
    );
    let printed = Command::new(&rerun)
        .args(["rrd", "print"])
        .arg(&recording)
        .output()
        .expect("rerun rrd print");
    let printed = String::from_utf8_lossy(&printed.stdout);
    for entity in [
        "/runs/calm/plots/error/x",
        "/runs/ice/plots/error/x",
        "/runs/calm/world/robot/truth/trail",
        "/runs/ice/world/robot/truth/trail",
        "/runs/ice/plots/marks/fault/0-ice",
    ] {
        assert!(printed.contains(entity), "the recording has no {entity}");
    }
    assert!(!printed.contains("/runs/calm/plots/marks/fault/"));
}

#[test]
fn compare_refuses_what_it_cannot_compare_before_writing_anything() {
    let dir = tempfile::tempdir().expect("tempdir");
    bikeloop_in(dir.path(), &argv("run --in-process --out a")).expect_code(0);
    bikeloop_in(dir.path(), &argv("run --in-process --no-record --out b")).expect_code(0);
    std::fs::create_dir(dir.path().join("empty")).expect("mkdir");
    bikeloop_in(dir.path(), &argv("compare a empty"))
        .expect_code(2)
        .expect_stderr("empty/summary.json");
    bikeloop_in(dir.path(), &argv("compare a b --out x.rrd"))
        .expect_code(2)
        .expect_stderr("b/recording.rrd is missing");
    assert!(!dir.path().join("x.rrd").exists());
    std::fs::write(dir.path().join("taken.rrd"), b"").expect("write");
    bikeloop_in(
        dir.path(),
        &argv("compare a a --out taken.rrd --labels one,two"),
    )
    .expect_code(2)
    .expect_stderr("the file exists");
    bikeloop_in(dir.path(), &argv("compare a b --labels one"))
        .expect_code(2)
        .expect_stderr("--labels has 1 labels for 2 runs");
    bikeloop_in(dir.path(), &argv("compare a"))
        .expect_code(2)
        .expect_stderr("RUN");
    // The table, without a recording: two runs of the same scenario differ by nothing.
    bikeloop_in(dir.path(), &argv("compare a b"))
        .expect_code(0)
        .expect_stdout("RMSE x [m]")
        .expect_stdout("+0.0000");
}
