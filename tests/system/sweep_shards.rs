//! Sharded and resumed sweeps (issue 17): `--shard K/N` slices merged back give the
//! unsharded sweep's `sweep.csv` byte for byte; a shard killed mid-run and run again does no
//! run twice; `sweep merge` refuses folders of other sweeps, missing and duplicated runs;
//! `--shard auto` needs the scheduler's variables; `--emit` prints job files bash accepts.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use crate::harness::{Run, SCHEDULER_VARIABLES, argv, bikeloop_bin, bikeloop_env, bikeloop_in};

/// `bikeloop args...` in `dir` with no scheduler variables but `set`.
fn bikeloop_scheduled(dir: &Path, args: &[&str], set: &[(&str, &str)]) -> Run {
    let mut env: Vec<(&str, Option<&str>)> = SCHEDULER_VARIABLES
        .iter()
        .map(|name| (*name, None))
        .collect();
    env.extend(set.iter().map(|(name, value)| (*name, Some(*value))));
    bikeloop_env(dir, args, &env)
}

fn read(path: &Path) -> String {
    std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

fn json(path: &Path) -> serde_json::Value {
    serde_json::from_str(&read(path)).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// The run indices of a rows file, in file order.
fn rows_runs(path: &Path) -> Vec<u64> {
    read(path)
        .lines()
        .map(|line| {
            let row: serde_json::Value = serde_json::from_str(line).expect("a row is JSON");
            row["run"].as_u64().expect("run")
        })
        .collect()
}

/// The rows of `sweep.json` without their wall times (the one figure that is timing).
fn rows_without_timing(document: &serde_json::Value) -> Vec<serde_json::Value> {
    document["runs"]
        .as_array()
        .expect("runs")
        .iter()
        .map(|run| {
            let mut run = run.clone();
            run.as_object_mut().expect("row").remove("wall_time_s");
            run
        })
        .collect()
}

/// The grid of the merge tests: 2 gains x 5 seeds = 10 runs, 4 + 3 + 3 in three shards.
const GRID: [&str; 4] = ["--set", "controller.gain=2,4", "--seeds", "0..5"];

fn sweep_args<'a>(grid: &[&'a str], extra: &[&'a str]) -> Vec<&'a str> {
    let mut args = vec!["sweep"];
    args.extend_from_slice(grid);
    args.extend_from_slice(extra);
    args
}

/// Starts `bikeloop args...` in `dir` and returns once `rows` holds `lines` whole rows (the
/// sweep still running).
fn spawn_until_rows(dir: &Path, args: &[&str], rows: &Path, lines: usize) -> Child {
    let mut child = Command::new(bikeloop_bin())
        .args(args)
        .current_dir(dir)
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .expect("spawn");
    let started = Instant::now();
    while std::fs::read_to_string(rows).map_or(0, |text| text.lines().count()) < lines {
        assert!(
            child.try_wait().expect("wait").is_none(),
            "the sweep ended before {lines} rows were seen"
        );
        assert!(started.elapsed() < Duration::from_secs(60), "no rows");
        std::thread::sleep(Duration::from_millis(5));
    }
    child
}

/// Runs each (`K/N`, `--jobs`) shard of `grid` into `out`, expecting exit 0.
fn run_shards(dir: &Path, grid: &[&str], shards: &[(&str, &str)], out: &str) {
    for (shard, jobs) in shards {
        bikeloop_in(
            dir,
            &sweep_args(grid, &["--jobs", jobs, "--shard", shard, "--out", out]),
        )
        .expect_code(0);
    }
}

/// `bikeloop sweep merge` of the three shard folders in `out` into `out`.
fn merge_three(dir: &Path, out: &str) -> Run {
    let folders: Vec<String> = (0..3).map(|k| format!("{out}/shard-{k}-of-3")).collect();
    let mut args = vec!["sweep", "merge"];
    args.extend(folders.iter().map(String::as_str));
    args.extend(["--out", out]);
    bikeloop_in(dir, &args)
}

#[test]
fn three_shards_of_an_uneven_grid_merge_into_the_unsharded_sweep_byte_for_byte() {
    let dir = tempfile::tempdir().expect("tempdir");
    bikeloop_in(
        dir.path(),
        &sweep_args(&GRID, &["--jobs", "2", "--out", "whole"]),
    )
    .expect_code(0);
    // Different --jobs per shard: a different completion order in each rows file.
    run_shards(
        dir.path(),
        &GRID,
        &[("0/3", "2"), ("1/3", "1"), ("2/3", "2")],
        "study",
    );
    let study = dir.path().join("study");
    let sizes: Vec<usize> = ["shard-0-of-3", "shard-1-of-3", "shard-2-of-3"]
        .iter()
        .map(|name| rows_runs(&study.join(name).join("rows.jsonl")).len())
        .collect();
    assert_eq!(sizes, vec![4, 3, 3], "run i is in shard i mod 3");
    let merge = bikeloop_in(
        dir.path(),
        &argv("sweep merge study/shard-2-of-3 study/shard-0-of-3 study/shard-1-of-3 --out study"),
    );
    merge.expect_code(0).expect_stdout("10 runs from 3 folders");

    let whole = dir.path().join("whole");
    let csv = read(&study.join("sweep.csv"));
    assert_eq!(csv, read(&whole.join("sweep.csv")), "merged CSV differs");
    assert_eq!(csv.lines().count(), 1 + 10);
    assert_eq!(
        read(&study.join("sweep.svg")),
        read(&whole.join("sweep.svg")),
        "the plot differs"
    );
    let (merged, unsharded) = (
        json(&study.join("sweep.json")),
        json(&whole.join("sweep.json")),
    );
    assert_eq!(merged["aggregates"], unsharded["aggregates"]);
    assert_eq!(
        rows_without_timing(&merged),
        rows_without_timing(&unsharded)
    );
    assert_eq!(merged["mode"], "merged");
    assert_eq!(merged["shards_merged"], 3);
    assert_eq!(merged["fingerprint"], unsharded["fingerprint"]);
    // Merging again into the same folder is allowed (the same sweep) and gives the same bytes.
    merge_three(dir.path(), "study").expect_code(0);
    assert_eq!(read(&study.join("sweep.csv")), csv);
}

#[test]
fn a_shard_killed_mid_run_resumes_and_does_no_run_twice() {
    // 3 gains x 6 seeds = 18 runs; shard 1/3 has runs 1, 4, ..., 16 (6 runs).
    let grid = ["--set", "controller.gain=1,2,4", "--seeds", "0..6"];
    let dir = tempfile::tempdir().expect("tempdir");
    let shard_args = sweep_args(&grid, &["--jobs", "1", "--shard", "1/3", "--out", "study"]);
    let rows = dir.path().join("study/shard-1-of-3/rows.jsonl");
    let mut child = spawn_until_rows(dir.path(), &shard_args, &rows, 2);
    child.kill().expect("SIGKILL");
    child.wait().expect("reap");
    // What the kill left: whole lines, perhaps a cut-off one. Then a row torn in the middle
    // of its write, as a kill during the write leaves it.
    let left = std::fs::read(&rows).expect("rows");
    let whole_lines = &left[..left.iter().rposition(|&b| b == b'\n').map_or(0, |i| i + 1)];
    let kept = whole_lines.iter().filter(|&&b| b == b'\n').count();
    assert!((2..6).contains(&kept), "{kept} rows before the kill");
    let mut torn = whole_lines.to_vec();
    let first_line = &whole_lines[..whole_lines
        .iter()
        .position(|&b| b == b'\n')
        .expect("a line")
        + 1];
    torn.extend_from_slice(&first_line[..first_line.len() / 2]);
    std::fs::write(&rows, &torn).expect("tear the last row");

    let resumed = bikeloop_in(dir.path(), &shard_args);
    resumed.expect_code(0).expect_stderr("torn");
    assert!(
        resumed
            .stderr
            .contains(&format!("{kept} of its 6 runs are done")),
        "{}",
        resumed.stderr
    );
    let after = std::fs::read(&rows).expect("rows");
    assert!(
        after.starts_with(whole_lines),
        "the rows done before the kill were written again"
    );
    let mut runs = rows_runs(&rows);
    assert_eq!(runs.len(), 6, "{runs:?}");
    runs.sort_unstable();
    assert_eq!(runs, vec![1, 4, 7, 10, 13, 16], "each run once");
    let document = json(&dir.path().join("study/shard-1-of-3/sweep.json"));
    assert_eq!(document["runs_resumed"], kept as u64);
    assert_eq!(document["runs_done"], 6);
    assert_eq!(document["interrupted"], false);
    // Run once more: nothing left to do, nothing appended.
    bikeloop_in(dir.path(), &shard_args).expect_code(0);
    assert_eq!(std::fs::read(&rows).expect("rows"), after);

    run_shards(dir.path(), &grid, &[("0/3", "2"), ("2/3", "2")], "study");
    merge_three(dir.path(), "study").expect_code(0);
    bikeloop_in(
        dir.path(),
        &sweep_args(&grid, &["--jobs", "2", "--out", "whole"]),
    )
    .expect_code(0);
    assert_eq!(
        read(&dir.path().join("study/sweep.csv")),
        read(&dir.path().join("whole/sweep.csv")),
        "the resumed shard's merge differs from the unsharded sweep"
    );
}

#[test]
fn sweep_merge_refuses_other_sweeps_missing_and_duplicated_runs_with_exit_2() {
    // 3 seeds in 3 shards: one run each.
    let grid = ["--seeds", "0..3"];
    let dir = tempfile::tempdir().expect("tempdir");
    run_shards(
        dir.path(),
        &grid,
        &[("0/3", "1"), ("1/3", "1"), ("2/3", "1")],
        "study",
    );
    // The same slice of other sweeps: more seeds; a scenario with another speed.
    bikeloop_in(
        dir.path(),
        &sweep_args(
            &["--seeds", "0..4"],
            &["--shard", "2/3", "--out", "more-seeds"],
        ),
    )
    .expect_code(0);
    let scenario = bikeloop_in(dir.path(), &["scenario", "print"]);
    scenario.expect_code(0);
    let slower = scenario
        .stdout
        .replacen("speed = 5.0 #", "speed = 4.0 #", 1);
    assert_ne!(slower, scenario.stdout);
    std::fs::write(dir.path().join("slower.toml"), slower).expect("scenario");
    bikeloop_in(
        dir.path(),
        &argv("sweep slower.toml --seeds 0..3 --shard 2/3 --out slower"),
    )
    .expect_code(0);
    let copy = dir.path().join("copy-of-1");
    std::fs::create_dir(&copy).expect("copy");
    for file in ["shard.json", "rows.jsonl"] {
        std::fs::copy(
            dir.path().join("study/shard-1-of-3").join(file),
            copy.join(file),
        )
        .expect("copy");
    }
    let (s0, s1, s2) = (
        "study/shard-0-of-3",
        "study/shard-1-of-3",
        "study/shard-2-of-3",
    );
    let cases: [(&[&str], &[&str]); 6] = [
        (
            &[s0, s1],
            &[
                "1 of the grid's 3 runs are missing (run 2)",
                "no folder of shard 2/3",
            ],
        ),
        (
            &[s0, s1, "copy-of-1", s2],
            &["run 1 in study/shard-1-of-3 and copy-of-1"],
        ),
        (
            &[s0, s1, "more-seeds/shard-2-of-3"],
            &[
                "is not a slice of the same sweep",
                "the grid differs",
                "--seeds 0..3 vs --seeds 0..4",
            ],
        ),
        (
            &[s0, s1, "slower/shard-2-of-3"],
            &["the scenario differs", "slower.toml"],
        ),
        (
            &[s0, s1, "study"],
            &["study is not a sweep or shard folder", "no shard.json"],
        ),
        (&[s0, s1, "no-such-folder"], &["no-such-folder"]),
    ];
    for (folders, named) in cases {
        let mut args = vec!["sweep", "merge"];
        args.extend_from_slice(folders);
        args.extend_from_slice(&["--out", "merged"]);
        let run = bikeloop_in(dir.path(), &args);
        run.expect_code(2);
        for text in named {
            assert!(
                run.stderr.contains(text),
                "{folders:?}: {text:?} in\n{}",
                run.stderr
            );
        }
        assert!(
            !dir.path().join("merged/sweep.csv").exists(),
            "{folders:?} wrote a CSV"
        );
    }
    // A shard whose last row was torn by a kill is short of that run.
    let rows = dir.path().join(s2).join("rows.jsonl");
    let text = read(&rows);
    std::fs::write(&rows, &text[..text.len() / 2]).expect("tear");
    let run = bikeloop_in(
        dir.path(),
        &["sweep", "merge", s0, s1, s2, "--out", "merged"],
    );
    run.expect_code(2);
    assert!(
        run.stderr
            .contains("shard-2-of-3 (shard 2/3) has 0 of its 1 runs")
            && run.stderr.contains("--shard 2/3"),
        "{}",
        run.stderr
    );
    // Merging into the folder of another sweep is refused too.
    std::fs::write(&rows, &text).expect("mend");
    let run = bikeloop_in(
        dir.path(),
        &argv(&format!(
            "sweep merge {s0} {s1} {s2} --out more-seeds/shard-2-of-3"
        )),
    );
    run.expect_code(2)
        .expect_stderr("is the folder of another sweep");
    bikeloop_in(
        dir.path(),
        &["sweep", "merge", s0, s1, s2, "--out", "merged"],
    )
    .expect_code(0);
}

#[test]
fn sweep_shard_auto_reads_the_scheduler_and_without_it_is_exit_2() {
    let dir = tempfile::tempdir().expect("tempdir");
    let args = [
        "sweep", "--seeds", "0..4", "--shard", "auto", "--out", "study",
    ];
    let run = bikeloop_scheduled(dir.path(), &args, &[]);
    run.expect_code(2)
        .expect_stderr("SLURM_ARRAY_TASK_ID")
        .expect_stderr("JOB_COMPLETION_INDEX");
    let run = bikeloop_scheduled(dir.path(), &args, &[("JOB_COMPLETION_INDEX", "1")]);
    run.expect_code(2).expect_stderr("--shards N");
    for (flags, named) in [
        (&["--shard", "3/3"][..], "--shard 3/3"),
        (&["--shard", "1-3"][..], "--shard 1-3"),
        (&["--shards", "3"][..], "--shards 3 goes with --emit"),
    ] {
        let mut args = vec!["sweep", "--seeds", "0..4", "--out", "study"];
        args.extend_from_slice(flags);
        let run = bikeloop_scheduled(dir.path(), &args, &[]);
        run.expect_code(2);
        assert!(run.stderr.contains(named), "{flags:?}: {}", run.stderr);
    }
    assert!(
        !dir.path().join("study").exists(),
        "nothing may run or be written"
    );

    // Task 2 of a Slurm array --array=1-3 is slice 1 of 3: of the 4 runs, run 1.
    let run = bikeloop_scheduled(
        dir.path(),
        &args,
        &[
            ("SLURM_ARRAY_TASK_ID", "2"),
            ("SLURM_ARRAY_TASK_MIN", "1"),
            ("SLURM_ARRAY_TASK_MAX", "3"),
        ],
    );
    run.expect_code(0);
    assert_eq!(
        rows_runs(&dir.path().join("study/shard-1-of-3/rows.jsonl")),
        vec![1]
    );
    // Index 0 of a 2-completion Indexed Job: runs 0 and 2.
    let k8s = [
        "sweep", "--seeds", "0..4", "--shard", "auto", "--shards", "2", "--out", "k8s",
    ];
    bikeloop_scheduled(dir.path(), &k8s, &[("JOB_COMPLETION_INDEX", "0")]).expect_code(0);
    let mut runs = rows_runs(&dir.path().join("k8s/shard-0-of-2/rows.jsonl"));
    runs.sort_unstable();
    assert_eq!(runs, vec![0, 2]);
}

#[test]
fn sweep_into_a_folder_of_another_sweep_is_refused_and_the_same_sweep_resumes() {
    let dir = tempfile::tempdir().expect("tempdir");
    bikeloop_in(dir.path(), &["sweep", "--seeds", "0..2", "--out", "out"]).expect_code(0);
    let csv = read(&dir.path().join("out/sweep.csv"));
    let run = bikeloop_in(dir.path(), &["sweep", "--seeds", "0..3", "--out", "out"]);
    run.expect_code(2)
        .expect_stderr("holds the rows of another sweep")
        .expect_stderr("--seeds 0..2 vs --seeds 0..3");
    assert_eq!(
        read(&dir.path().join("out/sweep.csv")),
        csv,
        "refused, so unchanged"
    );
    // A folder written by a bikeloop before shards (no shard.json, no fingerprint).
    std::fs::create_dir(dir.path().join("old")).expect("old");
    std::fs::write(dir.path().join("old/sweep.json"), "{\"runs\": []}\n").expect("old");
    let run = bikeloop_in(dir.path(), &["sweep", "--seeds", "0..2", "--out", "old"]);
    run.expect_code(2).expect_stderr("without a fingerprint");
    // The same sweep again: every run is done, nothing runs, the same CSV.
    let again = bikeloop_in(dir.path(), &["sweep", "--seeds", "0..2", "--out", "out"]);
    again
        .expect_code(0)
        .expect_stderr("2 of its 2 runs are done")
        .expect_stdout("(2 done before)");
    assert_eq!(read(&dir.path().join("out/sweep.csv")), csv);
}

#[test]
fn sweep_emit_prints_job_files_bash_accepts() {
    let dir = tempfile::tempdir().expect("tempdir");
    std::fs::write(
        dir.path().join("my.toml"),
        bikeloop_in(dir.path(), &["scenario", "print"]).stdout,
    )
    .expect("scenario");
    let out: PathBuf = dir.path().join("study");
    let out_text = out.display().to_string();
    let base = [
        "sweep",
        "my.toml",
        "--set",
        "controller.gain=2,4",
        "--seeds",
        "0..20",
        "--shards",
        "4",
        "--out",
        &out_text,
    ];
    let mut slurm_args = base.to_vec();
    slurm_args.extend_from_slice(&["--emit", "slurm"]);
    let slurm = bikeloop_in(dir.path(), &slurm_args);
    slurm.expect_code(0);
    for text in [
        "--array=0-3",
        "--dependency=afterok:\"$array_job\"",
        "--kill-on-invalid-dep=yes",
        "--shard auto",
        &format!("sweep merge {out_text}/shard-*-of-4 --out {out_text}"),
        "<<'BIKELOOP_SCENARIO'\n# The seed mission",
    ] {
        assert!(slurm.stdout.contains(text), "{text}\n{}", slurm.stdout);
    }
    let mut k8s_args = base.to_vec();
    k8s_args.extend_from_slice(&["--emit", "k8s"]);
    let k8s = bikeloop_in(dir.path(), &k8s_args);
    k8s.expect_code(0);
    for text in [
        "completionMode: Indexed",
        "completions: 4",
        "\"--shards\", \"4\"",
        "kind: ConfigMap",
    ] {
        assert!(k8s.stdout.contains(text), "{text}\n{}", k8s.stdout);
    }
    for (name, script) in [("slurm.sh", &slurm.stdout), ("k8s.sh", &k8s.stdout)] {
        let path = dir.path().join(name);
        std::fs::write(&path, script).expect("script");
        let check = Command::new("bash")
            .arg("-n")
            .arg(&path)
            .output()
            .expect("bash -n");
        assert!(
            check.status.success(),
            "{name}: {}",
            String::from_utf8_lossy(&check.stderr)
        );
    }
    assert!(!out.exists(), "--emit runs and writes nothing");
    let run = bikeloop_in(
        dir.path(),
        &[
            "sweep", "--seeds", "0..3", "--emit", "slurm", "--shards", "4",
        ],
    );
    run.expect_code(2)
        .expect_stderr("--shards 4: give 1 to 3 shards");
    let run = bikeloop_in(dir.path(), &["sweep", "--seeds", "0..3", "--emit", "slurm"]);
    run.expect_code(2).expect_stderr("--shards");
}

#[test]
fn a_second_sweep_into_a_running_folder_and_a_merge_of_a_running_shard_are_refused() {
    let dir = tempfile::tempdir().expect("tempdir");
    let args = [
        "sweep", "--seeds", "0..400", "--jobs", "1", "--shard", "0/2", "--out", "study",
    ];
    let rows = dir.path().join("study/shard-0-of-2/rows.jsonl");
    let mut child = spawn_until_rows(dir.path(), &args, &rows, 1);
    let second = bikeloop_in(dir.path(), &args);
    let merge = bikeloop_in(
        dir.path(),
        &["sweep", "merge", "study/shard-0-of-2", "--out", "merged"],
    );
    child.kill().expect("SIGKILL");
    child.wait().expect("reap");
    second.expect_code(2);
    assert!(
        second
            .stderr
            .contains("another `bikeloop sweep` is writing study/shard-0-of-2"),
        "{}",
        second.stderr
    );
    merge.expect_code(2);
    assert!(
        merge
            .stderr
            .contains("is still being written by a running shard"),
        "{}",
        merge.stderr
    );
    assert!(!dir.path().join("merged/sweep.csv").exists());
}
