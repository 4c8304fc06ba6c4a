//! `bikeloop sweep`: the grid, the files it writes, bad flags, failed missions, Ctrl-C.

use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use crate::harness::{argv, bikeloop_bin, bikeloop_in};

fn csv_rows(path: &Path) -> Vec<Vec<String>> {
    std::fs::read_to_string(path)
        .expect("sweep.csv")
        .lines()
        .map(|line| line.split(',').map(str::to_owned).collect())
        .collect()
}

#[test]
fn two_by_two_grid_times_three_seeds_writes_csv_json_and_svg() {
    let dir = tempfile::tempdir().expect("tempdir");
    let run = bikeloop_in(
        dir.path(),
        &argv(
            "sweep --set controller.carrot_distance=2,20 --set controller.gain=1,4 --seeds 0..3 --jobs 2 --format json",
        ),
    );
    run.expect_code(0);
    let out = dir.path().join("runs/sweep-seed");
    let rows = csv_rows(&out.join("sweep.csv"));
    assert_eq!(rows.len(), 1 + 12, "header + 2 x 2 settings x 3 seeds");
    let header = &rows[0];
    assert_eq!(header.len(), 2 + 3 + 14 + 1, "{header:?}");
    assert_eq!(header[0], "controller.carrot_distance");
    assert_eq!(header[1], "controller.gain");
    assert_eq!(header[2], "seed");
    assert!(rows.iter().all(|r| r.len() == header.len()), "ragged CSV");
    // Seeds 0..3 are 3 rows per setting with seeds 0, 1, 2, settings in flag order.
    let keyed: Vec<(&str, &str, &str)> = rows[1..]
        .iter()
        .map(|r| (r[0].as_str(), r[1].as_str(), r[2].as_str()))
        .collect();
    assert_eq!(
        keyed,
        vec![
            ("2", "1", "0"),
            ("2", "1", "1"),
            ("2", "1", "2"),
            ("2", "4", "0"),
            ("2", "4", "1"),
            ("2", "4", "2"),
            ("20", "1", "0"),
            ("20", "1", "1"),
            ("20", "1", "2"),
            ("20", "4", "0"),
            ("20", "4", "1"),
            ("20", "4", "2"),
        ]
    );
    let cte_column = header.iter().position(|h| h == "cte_rms_m").expect("cte");
    for row in &rows[1..] {
        let cte: f64 = row[cte_column].parse().expect("cte_rms_m is a number");
        assert!(cte > 0.0 && cte < 5.0, "{row:?}");
    }

    let json = run.json();
    let written: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("sweep.json")).expect("json"))
            .expect("sweep.json parses");
    assert_eq!(json, written);
    assert_eq!(written["interrupted"], false);
    assert_eq!(written["runs_done"], 12);
    assert_eq!(written["runs"].as_array().expect("runs").len(), 12);
    let aggregates = written["aggregates"].as_array().expect("aggregates");
    assert_eq!(aggregates.len(), 4);
    for a in aggregates {
        assert_eq!(a["runs"], 3);
        assert!(a["cte_rms_m"]["mean"].is_f64(), "{a}");
        assert!(a["cte_max_m"]["p95"].is_f64(), "{a}");
        check_verdicts(a);
    }
    assert_eq!(written["runs"][4]["settings"]["controller.gain"], 4);
    assert_eq!(written["runs"][4]["seed"], 1);

    let svg = std::fs::read_to_string(out.join("sweep.svg")).expect("sweep.svg");
    assert!(
        svg.starts_with("<svg") || svg.starts_with("<?xml"),
        "{}",
        &svg[..80]
    );
    assert!(svg.trim_end().ends_with("</svg>"));
    assert!(svg.contains("controller.carrot_distance"), "x axis label");
    assert!(
        svg.contains("controller.gain = 4"),
        "legend names the other key"
    );
}

#[test]
fn table_output_names_every_setting_and_the_verdicts() {
    let dir = tempfile::tempdir().expect("tempdir");
    let run = bikeloop_in(
        dir.path(),
        &argv("sweep --set controller.law=carrot,nlgl --seeds 4 --out study"),
    );
    run.expect_code(0)
        .expect_stdout("controller.law=carrot: 1 runs")
        .expect_stdout("controller.law=nlgl: 1 runs")
        .expect_stdout("consistency: NEES ");
    let rows = csv_rows(&dir.path().join("study/sweep.csv"));
    assert_eq!(rows.len(), 3);
    assert_eq!((rows[1][1].as_str(), rows[2][1].as_str()), ("4", "4"));
    // No numeric key: no plot.
    assert!(!dir.path().join("study/sweep.svg").exists());
}

#[test]
fn unknown_key_and_bad_value_exit_2_naming_the_key_before_anything_runs() {
    let dir = tempfile::tempdir().expect("tempdir");
    let cases: [(&[&str], &str); 5] = [
        (
            &["--set", "controller.carrot_distanc=1,2"],
            "controller.carrot_distanc",
        ),
        (&["--set", "controller.gain=1,-2"], "controller.gain=-2"),
        (
            &["--set", "controller.law=carrot,pid"],
            "controller.law=pid",
        ),
        (&["--set", "controller.gain"], "controller.gain"),
        (
            &[
                "--set",
                "controller.law=carrot,nlgl",
                "--plot-x",
                "controller.law",
            ],
            "--plot-x controller.law",
        ),
    ];
    for (flags, named) in cases {
        let mut args = vec!["sweep", "--seeds", "0..2"];
        args.extend_from_slice(flags);
        let run = bikeloop_in(dir.path(), &args);
        run.expect_code(2);
        assert!(run.stderr.contains(named), "{args:?}: {}", run.stderr);
    }
    let run = bikeloop_in(dir.path(), &["sweep", "--seeds", "5..2"]);
    run.expect_code(2).expect_stderr("--seeds");
    assert!(
        !dir.path().join("runs").exists(),
        "nothing may run or be written"
    );
}

#[test]
fn failed_missions_are_rows_not_errors() {
    let dir = tempfile::tempdir().expect("tempdir");
    let run = bikeloop_in(
        dir.path(),
        &argv("sweep --set sim.time_limit_s=5 --seeds 0..2 --format json"),
    );
    run.expect_code(0);
    let json = run.json();
    let runs = json["runs"].as_array().expect("runs");
    assert_eq!(runs.len(), 2);
    for r in runs {
        assert_eq!(r["completed"], false);
        assert_eq!(r["end_reason"], "time_limit");
        assert!(r["error"].is_null());
        assert!(r["metrics"]["sim_time_s"].as_f64().expect("sim time") <= 5.1);
    }
    assert_eq!(json["aggregates"][0]["completion_rate"], 0.0);
}

#[test]
fn ctrl_c_stops_dispatching_and_writes_what_is_done() {
    let dir = tempfile::tempdir().expect("tempdir");
    let mut child = Command::new(bikeloop_bin())
        .args(["sweep", "--seeds", "0..400", "--jobs", "1", "--out", "out"])
        .current_dir(dir.path())
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .expect("spawn");
    std::thread::sleep(Duration::from_millis(2500));
    // SAFETY: signalling our own child.
    unsafe {
        libc::kill(child.id() as libc::pid_t, libc::SIGINT);
    }
    let started = Instant::now();
    let status = loop {
        if let Some(status) = child.try_wait().expect("wait") {
            break status;
        }
        if started.elapsed() > Duration::from_secs(60) {
            let _ = child.kill();
            panic!("sweep did not stop after SIGINT");
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    assert_eq!(status.code(), Some(130));
    let json: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(dir.path().join("out/sweep.json")).expect("sweep.json"),
    )
    .expect("json");
    assert_eq!(json["interrupted"], true);
    let done = json["runs_done"].as_u64().expect("runs_done");
    assert!((1..400).contains(&done), "{done}");
    let rows = csv_rows(&dir.path().join("out/sweep.csv"));
    assert_eq!(rows.len() as u64, 1 + done);
}

/// The verdicts of one setting agree with their own statistics, and the NIS band is the
/// textbook one: the seed's soft gate rejects nothing, so the K accepted NIS values of 2
/// dof each sum to χ²(2K) for a consistent filter and the 95 % band of their mean is
/// [χ²_{2K}(0.025), χ²_{2K}(0.975)] / K (Bar-Shalom et al. 2001, sec. 5.4), computed here
/// with statrs, independently of the estimator's chi_square module.
fn check_verdicts(a: &serde_json::Value) {
    use statrs::distribution::{ChiSquared, ContinuousCDF};
    let nis = &a["nis_test"];
    let k = nis["updates"].as_f64().expect("updates");
    let chi2 = ChiSquared::new(2.0 * k).expect("dof");
    let (low, high) = (chi2.inverse_cdf(0.025) / k, chi2.inverse_cdf(0.975) / k);
    let band = (
        nis["band"][0].as_f64().expect("low"),
        nis["band"][1].as_f64().expect("high"),
    );
    assert!(
        (band.0 - low).abs() < 1e-9 && (band.1 - high).abs() < 1e-9,
        "{band:?} vs {low} {high}"
    );
    let mean = nis["mean_nis"].as_f64().expect("mean");
    let expected = if mean > high {
        "overconfident"
    } else if mean < low {
        "underconfident"
    } else {
        "consistent"
    };
    assert_eq!(nis["verdict"], expected, "{nis}");
    let nees = &a["nees_test"];
    let fraction = |key: &str| nees[key].as_f64().expect(key);
    let expected = if fraction("fraction_inside") >= 0.9 {
        "consistent"
    } else if fraction("fraction_above") > fraction("fraction_below") {
        "overconfident"
    } else {
        "underconfident"
    };
    assert_eq!(nees["verdict"], expected, "{nees}");
    let total =
        fraction("fraction_inside") + fraction("fraction_above") + fraction("fraction_below");
    assert!((total - 1.0).abs() < 1e-12, "{nees}");
}
