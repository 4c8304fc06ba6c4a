//! `record::merge_parts` and `record::list_parts` on part files written by the real rerun
//! SDK, the merged files checked with the real `rerun rrd verify` (the venv's, made by
//! `scripts/install.sh`): every part that can be merged is, a part that cannot is left out
//! with its reason, and the merge never fails for a part.

use std::path::{Path, PathBuf};
use std::process::Command;

use rerun::{RecordingStream, RecordingStreamBuilder, Scalars, TextLog};

/// A part as a node writes it: application `app`, recording `recording`, what `write` logs.
fn part(path: &Path, app: &'static str, recording: &str, write: impl FnOnce(&RecordingStream)) {
    let rec = RecordingStreamBuilder::new(app)
        .recording_id(recording)
        .save(path)
        .expect("part stream");
    rec.set_log_time_enabled(false);
    write(&rec);
    rec.flush_blocking().expect("flush");
}

/// `n` text rows at control ticks on the sim's timelines, as the built-in nodes log them:
/// `tick` a sequence, `sim_time` a duration.
fn text_rows(rec: &RecordingStream, entity: &str, n: i64) {
    for k in 0..n {
        rec.set_time_sequence("tick", k * 4);
        rec.set_duration_secs("sim_time", k as f64 * 0.02);
        rec.log(entity, &TextLog::new(format!("row {k}")))
            .expect("log");
    }
}

/// `n` scalar rows with `sim_time` as a timestamp (the mistake of issue 26).
fn timestamp_rows(rec: &RecordingStream, entity: &str, n: i64) {
    for k in 0..n {
        rec.set_time_sequence("tick", k * 4);
        rec.set_timestamp_secs_since_epoch("sim_time", k as f64 * 0.02);
        rec.log(entity, &Scalars::single(0.1)).expect("log");
    }
}

/// The venv's `rerun` CLI.
fn rerun_cli() -> PathBuf {
    let cli = Path::new(env!("CARGO_MANIFEST_DIR")).join("../.venv/bin/rerun");
    assert!(
        cli.is_file(),
        "{} missing: run scripts/install.sh",
        cli.display()
    );
    cli
}

/// `rerun rrd verify FILE` passes.
fn verified(file: &Path) {
    let done = Command::new(rerun_cli())
        .args(["rrd", "verify"])
        .arg(file)
        .output()
        .expect("run rerun rrd verify");
    assert!(
        done.status.success(),
        "rerun rrd verify {}: {}{}",
        file.display(),
        String::from_utf8_lossy(&done.stdout),
        String::from_utf8_lossy(&done.stderr)
    );
}

/// The entity paths `rerun rrd print` lists for FILE.
fn entities(file: &Path) -> String {
    let done = Command::new(rerun_cli())
        .args(["rrd", "print"])
        .arg(file)
        .output()
        .expect("run rerun rrd print");
    String::from_utf8_lossy(&done.stdout).into_owned()
}

/// Regression (issue 26): an outside controller logged `sim_time` as a timestamp. Merging
/// its part made the footer's manifest fail in `Encoder::finish` ("local index 'sim_time' is
/// Duration(ns) but 'sim_time:Scalars:scalars:start' is Timestamp(ns)"), so `merge_parts`
/// returned an error, a completed mission ended with exit 2 and no summary.json, and a
/// footer-less `recording.rrd` was left under its final name.
#[test]
fn a_part_with_sim_time_as_a_timestamp_is_left_out_and_the_rest_merged() {
    let dir = tempfile::tempdir().expect("tempdir");
    let planner = dir.path().join("planner.rrd");
    let controller = dir.path().join("controller.rrd");
    part(&planner, "bikeloop", "run", |rec| {
        text_rows(rec, "log/planner", 10);
    });
    part(&controller, "bikeloop", "run", |rec| {
        timestamp_rows(rec, "nodes/controller/heading_error", 100);
    });
    let out = dir.path().join("recording.rrd");
    let parts = vec![planner, controller.clone()];
    let report = record::merge_parts(&parts, &out).expect("the merge must not fail the run");
    assert_eq!(report.skipped.len(), 1, "{report:?}");
    let (skipped, why) = &report.skipped[0];
    assert_eq!(skipped, &controller);
    assert!(
        why.contains("`sim_time` is a timestamp, the run's is a duration"),
        "{why}"
    );
    let warnings = report.warnings(&out);
    assert!(
        warnings[0].contains("controller.rrd is left out"),
        "{warnings:?}"
    );
    verified(&out);
    let printed = entities(&out);
    assert!(printed.contains("/log/planner"), "{printed}");
    assert!(!printed.contains("/nodes/controller"), "{printed}");
}

/// An outside node's part (any name) is merged beside the built-in ones; a corrupt file, a
/// part of another application and one of another recording are each left out, naming why.
#[test]
fn every_part_in_the_folder_is_merged_and_the_unmergeable_ones_named() {
    let dir = tempfile::tempdir().expect("tempdir");
    let parts_dir = dir.path().join("parts");
    std::fs::create_dir(&parts_dir).expect("parts/");
    let at = |name: &str| parts_dir.join(name);
    part(&at("sim.rrd"), "bikeloop", "run", |rec| {
        text_rows(rec, "log/sim", 20);
    });
    part(&at("stanley.rrd"), "bikeloop", "run", |rec| {
        for k in 0..20 {
            rec.set_time_sequence("tick", k * 4);
            rec.set_duration_secs("sim_time", k as f64 * 0.02);
            rec.log("nodes/controller/heading_error", &Scalars::single(0.1))
                .expect("log");
        }
    });
    part(&at("other-app.rrd"), "not-bikeloop", "run", |rec| {
        text_rows(rec, "log/x", 3);
    });
    part(&at("other-run.rrd"), "bikeloop", "another-run", |rec| {
        text_rows(rec, "log/y", 3);
    });
    std::fs::write(at("corrupt.rrd"), b"this is not a recording").expect("write");
    std::fs::write(at("notes.txt"), b"not a part").expect("write");

    let parts = record::list_parts(&parts_dir).expect("list");
    let names: Vec<String> = parts
        .iter()
        .map(|p| p.file_name().unwrap().to_string_lossy().into_owned())
        .collect();
    assert_eq!(
        names,
        [
            "sim.rrd",
            "corrupt.rrd",
            "other-app.rrd",
            "other-run.rrd",
            "stanley.rrd"
        ]
    );
    assert!(
        record::list_parts(&dir.path().join("none"))
            .expect("no folder")
            .is_empty()
    );

    let out = dir.path().join("recording.rrd");
    let report = record::merge_parts(&parts, &out).expect("merge");
    let reason = |name: &str| {
        report
            .skipped
            .iter()
            .find(|(p, _)| p.ends_with(name))
            .map(|(_, why)| why.clone())
            .unwrap_or_default()
    };
    assert_eq!(report.skipped.len(), 3, "{report:?}");
    assert!(
        reason("corrupt.rrd").contains("not a Rerun recording"),
        "{report:?}"
    );
    assert!(
        reason("other-app.rrd").contains("application id is `not-bikeloop`"),
        "{report:?}"
    );
    assert!(
        reason("other-run.rrd").contains("recording id is `another-run`, the run's is `run`"),
        "{report:?}"
    );
    verified(&out);
    let printed = entities(&out);
    assert!(
        printed.contains("/log/sim") && printed.contains("/nodes/controller/heading_error"),
        "{printed}"
    );
    assert!(
        !printed.contains("/log/x") && !printed.contains("/log/y"),
        "{printed}"
    );
}

/// A part cut short (its node was killed: no footer, a cut message) is merged up to the cut.
#[test]
fn a_part_cut_short_contributes_what_it_holds() {
    let dir = tempfile::tempdir().expect("tempdir");
    let sim = dir.path().join("sim.rrd");
    let estimator = dir.path().join("estimator.rrd");
    part(&sim, "bikeloop", "run", |rec| text_rows(rec, "log/sim", 20));
    part(&estimator, "bikeloop", "run", |rec| {
        // Four chunks, so that the cut falls inside one after the first.
        for _ in 0..4 {
            text_rows(rec, "log/estimator", 20);
            rec.flush_blocking().expect("flush");
        }
    });
    let bytes = std::fs::read(&estimator).expect("read");
    std::fs::write(&estimator, &bytes[..bytes.len() * 3 / 5]).expect("cut");
    let out = dir.path().join("recording.rrd");
    let report = record::merge_parts(&[sim, estimator.clone()], &out).expect("merge");
    assert!(report.skipped.is_empty(), "{report:?}");
    assert_eq!(report.truncated.len(), 1, "{report:?}");
    assert_eq!(report.truncated[0].0, estimator);
    verified(&out);
    assert!(entities(&out).contains("/log/estimator"));
}

/// The merged file is whole or absent: when it cannot be written (here a file stands where
/// its folder should be, which stops root too), the error names it and nothing is left
/// under its name.
#[test]
fn a_merge_that_cannot_write_leaves_nothing_under_the_final_name() {
    let dir = tempfile::tempdir().expect("tempdir");
    let sim = dir.path().join("sim.rrd");
    part(&sim, "bikeloop", "run", |rec| text_rows(rec, "log/sim", 5));
    let blocked = dir.path().join("blocked");
    std::fs::write(&blocked, b"a file, not a folder").expect("write");
    let out = blocked.join("recording.rrd");
    let err = record::merge_parts(&[sim], &out).expect_err("cannot write");
    let text = format!("{err:#}");
    assert!(text.contains("recording.partial.rrd"), "{text}");
    assert!(err.downcast_ref::<record::WriteError>().is_some(), "{text}");
    assert!(!out.exists());
}
