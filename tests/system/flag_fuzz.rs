//! The flag fuzzing through the real binary (issue 27): `bikeloop run` with its flags at the
//! ends of what their parsers accept runs to its end, exit 0 or 1, with no panic and a
//! summary whose every figure is a number; a startup timeout too short for any node stops
//! the run before its first tick, naming the flag. The real-time speed's upper end, 1000,
//! does not always end so: the ignored test below. Beyond the ends a flag is refused with
//! exit 2: the parser-level fuzzing in `src/cli.rs` tries every fuzz value, and
//! `tests/system/bad_input.rs` runs the binary on the refused ones.

use std::time::Instant;

use crate::harness::{assert_no_leftovers, bikeloop_in, write_edited_seed};

/// Writes `short.toml` into `dir`: one second of the seed mission, long enough for every
/// node to work.
fn write_short_mission(dir: &std::path::Path) {
    write_edited_seed(
        dir,
        "short.toml",
        &[("time_limit_s = 200.0", "time_limit_s = 1.0")],
    );
}

/// The paths of the `null`s in `value` (a NaN or infinite figure prints as one), outside
/// `nodes` (the processes: the launcher's own exit is null while it runs).
fn nulls(value: &serde_json::Value, path: &str, into: &mut Vec<String>) {
    match value {
        serde_json::Value::Null => into.push(path.to_owned()),
        serde_json::Value::Array(items) => {
            for (index, item) in items.iter().enumerate() {
                nulls(item, &format!("{path}[{index}]"), into);
            }
        }
        serde_json::Value::Object(fields) => {
            for (key, field) in fields.iter().filter(|(key, _)| *key != "nodes") {
                nulls(field, &format!("{path}.{key}"), into);
            }
        }
        _ => {}
    }
}

#[test]
fn run_flags_at_the_ends_of_their_ranges_run_to_the_end() {
    let dir = tempfile::tempdir().expect("tempdir");
    write_short_mission(dir.path());
    std::fs::create_dir(dir.path().join("scenarios")).expect("mkdir");
    write_edited_seed(dir.path(), "scenarios/seed.toml", &[]);
    // The longest run id (32 characters), unique to this test process.
    let id = format!("{:x<32}", format!("f{}-", std::process::id()));
    // The whole seed mission at 100 times real time (a second or two): at 1000, or on a
    // shorter mission, the run may end before the first estimate (the ignored test below).
    let cases: [(&str, Vec<&str>); 2] = [
        ("in process", vec!["short.toml", "--in-process"]),
        (
            "real time at 100 times, the longest startup timeout and run id",
            vec![
                "scenarios/seed.toml",
                "--realtime",
                "--speed",
                "100",
                "--startup-timeout",
                "86400",
                "--run-id",
                &id,
            ],
        ),
    ];
    for (index, (case, flags)) in cases.iter().enumerate() {
        let out = format!("out{index}");
        let mut args = vec!["run", "--no-record", "--format", "json", "--out", &out];
        args.extend(flags);
        let started = Instant::now();
        let run = bikeloop_in(dir.path(), &args);
        let context = format!("{case}: bikeloop {}\n{}", args.join(" "), run.stderr);
        assert!(
            matches!(run.code, Some(0 | 1)),
            "exit {:?}: {context}",
            run.code
        );
        assert!(!run.stderr.contains("panicked"), "{context}");
        let mut found = Vec::new();
        nulls(&run.json(), "", &mut found);
        // `recording` is null under --no-record; every other value is set.
        assert_eq!(found, [".recording"], "{context}");
        eprintln!("{case}: {:.1} s", started.elapsed().as_secs_f64());
    }
    assert_no_leftovers(&id);
}

/// The shortest startup timeout the parser takes, 1 ms, is no time for a node to start:
/// the run is stopped before its first tick, naming the flag (exit 3), and leaves nothing.
#[test]
fn the_shortest_startup_timeout_stops_the_run_naming_the_flag() {
    let dir = tempfile::tempdir().expect("tempdir");
    let id = format!("f{}-short-startup", std::process::id());
    let run = bikeloop_in(
        dir.path(),
        &[
            "run",
            "--no-record",
            "--startup-timeout",
            "0.001",
            "--run-id",
            &id,
        ],
    );
    run.expect_code(3)
        .expect_stderr("within 1ms (the startup timeout, --startup-timeout)")
        .expect_stderr_lacks("panicked");
    assert_no_leftovers(&id);
}

/// Regression, found by the flag fuzzing: `--realtime --speed 1000` on a mission of 1 s of
/// sim time (1 ms of wall time) exited 2 or 4 in about one run of four, with "the run log is
/// not a valid dataset: `t` in log is empty" (the sim ended before any estimate reached it,
/// so it scored no tick). It ends as its mission does (not completed: exit 1), without a
/// sensor log when no tick was scored.
#[test]
fn a_real_time_run_that_ends_before_the_first_estimate_ends_as_its_mission() {
    let dir = tempfile::tempdir().expect("tempdir");
    write_short_mission(dir.path());
    for attempt in 0..12 {
        let out = format!("out{attempt}");
        let args = [
            "run",
            "short.toml",
            "--no-record",
            "--realtime",
            "--speed",
            "1000",
            "--out",
            &out,
        ];
        let run = bikeloop_in(dir.path(), &args);
        assert_eq!(run.code, Some(1), "attempt {attempt}:\n{}", run.stderr);
    }
}
