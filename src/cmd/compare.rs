//! `bikeloop compare RUN RUN... [--out FILE.rrd]`: runs side by side. Prints the summary
//! figures of every run with each run's difference from the first (a table, or JSON with
//! the figures exactly as each `summary.json` has them), and with `--out` writes one Rerun
//! recording that overlays the runs (`record::compare_runs`: each run under
//! `/runs/<label>/`, aligned by sim time).
//!
//! Everything that can be refused is refused before anything is written: a folder without
//! a readable `summary.json` (or, with `--out`, without `recording.rrd`), an existing
//! `--out`, labels that are not one valid and distinct label per run.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::Context;
use serde::Serialize;
use serde_json::Value;

use crate::cli::{CompareArgs, Format};
use crate::exit::Internal;
use crate::output::print_stdout;

/// The figures compared: (name, where `summary.json` has it). A `/faults/*/...` pointer
/// expands to one row per fault index.
const FIGURES: [(&str, &str); 26] = [
    ("completed", "/completed"),
    ("end reason", "/end_reason"),
    ("waypoints reached", "/waypoints_reached"),
    ("sim time [s]", "/sim_time_s"),
    ("RMSE x [m]", "/estimator/rmse_x_m"),
    ("RMSE y [m]", "/estimator/rmse_y_m"),
    ("RMSE heading [rad]", "/estimator/rmse_heading_rad"),
    ("max position error [m]", "/estimator/max_position_error_m"),
    ("NEES mean", "/estimator/nees_mean"),
    ("NIS mean", "/estimator/nis_mean"),
    ("observations accepted", "/estimator/updates"),
    ("of them inflated", "/estimator/inflated"),
    ("gated", "/estimator/gated"),
    ("true cross-track RMS [m]", "/controller/cte_rms_m"),
    ("true cross-track max [m]", "/controller/cte_max_m"),
    ("control effort", "/controller/control_effort"),
    (
        "dead reckoning final error [m]",
        "/odometry_only_final_error_m",
    ),
    ("re-initialisations", "/reinitialisations"),
    ("re-plans", "/replans"),
    ("trajectory hash", "/trajectory_hash"),
    ("fault {i}", "/faults/*/spec"),
    (
        "fault {i}: max position error [m]",
        "/faults/*/max_position_error_m",
    ),
    (
        "fault {i}: recovered after [s]",
        "/faults/*/recovered_after_s",
    ),
    ("fault {i}: relapses", "/faults/*/relapses"),
    (
        "fault {i}: beyond 1 m after recovering [s]",
        "/faults/*/relapsed_for_s",
    ),
    (
        "fault {i}: last recovered after [s]",
        "/faults/*/last_recovered_after_s",
    ),
];

/// One run compared.
#[derive(Debug, Serialize)]
struct Run {
    label: String,
    folder: PathBuf,
    #[serde(skip)]
    summary: Value,
}

/// One figure of every run, and each run's difference from the first (`null` where a
/// figure is not a number, or missing).
#[derive(Debug, Serialize)]
struct Figure {
    name: String,
    values: Vec<Value>,
    differences: Vec<Option<f64>>,
}

/// What `--format json` prints.
#[derive(Debug, Serialize)]
struct Comparison<'a> {
    runs: &'a [Run],
    figures: Vec<Figure>,
    recording: Option<PathBuf>,
}

/// Runs `bikeloop compare`.
pub fn run(args: &CompareArgs) -> anyhow::Result<ExitCode> {
    let labels = labels(&args.runs, &args.labels)?;
    let mut runs = Vec::new();
    for (folder, label) in args.runs.iter().zip(labels) {
        let path = folder.join("summary.json");
        let text = std::fs::read_to_string(&path).with_context(|| {
            format!(
                "cannot read {}: each RUN is a run's folder, as `bikeloop run` writes it",
                path.display()
            )
        })?;
        let summary: Value = serde_json::from_str(&text)
            .with_context(|| format!("{} is not a run's summary", path.display()))?;
        runs.push(Run {
            label,
            folder: folder.clone(),
            summary,
        });
    }
    if let Some(out) = &args.out {
        check_out(out, &runs)?;
    }
    let figures = figures(&runs);
    if let Some(out) = &args.out {
        let compared: Vec<record::ComparedRun> = runs
            .iter()
            .map(|r| record::ComparedRun {
                label: r.label.clone(),
                recording: r.folder.join("recording.rrd"),
            })
            .collect();
        record::compare_runs(&compared, out)
            .map_err(|err| Internal(format!("cannot write {}: {err:#}", out.display())))?;
    }
    match args.format {
        Format::Json => {
            let comparison = Comparison {
                runs: &runs,
                figures,
                recording: args.out.clone(),
            };
            print_stdout(&format!("{}\n", serde_json::to_string_pretty(&comparison)?))?;
        }
        Format::Table => {
            let mut text = table(&runs, &figures);
            if let Some(out) = &args.out {
                text.push_str(&format!(
                    "wrote {} (open it with `rerun {}`)\n",
                    out.display(),
                    out.display()
                ));
            }
            print_stdout(&text)?;
        }
    }
    Ok(ExitCode::SUCCESS)
}

/// One label per run: the user's (checked), else each folder's name (with its parent's when
/// two are alike, then numbered).
fn labels(runs: &[PathBuf], given: &[String]) -> anyhow::Result<Vec<String>> {
    let valid = |l: &str| {
        !l.is_empty()
            && l.chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_')
    };
    if !given.is_empty() {
        anyhow::ensure!(
            given.len() == runs.len(),
            "--labels has {} labels for {} runs: give one per RUN",
            given.len(),
            runs.len()
        );
        if let Some(bad) = given.iter().find(|l| !valid(l)) {
            anyhow::bail!("--labels: {bad:?} is not a label (letters, digits, '-' and '_')");
        }
        let mut seen = std::collections::HashSet::new();
        if let Some(twice) = given.iter().find(|l| !seen.insert(l.as_str())) {
            anyhow::bail!("--labels: {twice:?} is given twice; each run needs its own");
        }
        return Ok(given.to_vec());
    }
    let name = |path: &Path, parents: usize| {
        let parts: Vec<String> = path
            .components()
            .rev()
            .take(parents + 1)
            .map(|c| c.as_os_str().to_string_lossy().into_owned())
            .collect();
        let joined: String = parts.into_iter().rev().collect::<Vec<_>>().join("-");
        joined
            .chars()
            .map(|c| {
                if c.is_ascii_alphanumeric() || c == '-' || c == '_' {
                    c
                } else {
                    '-'
                }
            })
            .collect::<String>()
    };
    let canonical: Vec<PathBuf> = runs
        .iter()
        .map(|r| std::fs::canonicalize(r).unwrap_or_else(|_| r.clone()))
        .collect();
    let mut labels: Vec<String> = canonical.iter().map(|p| name(p, 0)).collect();
    if has_duplicates(&labels) {
        labels = canonical.iter().map(|p| name(p, 1)).collect();
    }
    if has_duplicates(&labels) {
        labels = labels
            .iter()
            .enumerate()
            .map(|(k, l)| format!("{l}-{}", k + 1))
            .collect();
    }
    Ok(labels)
}

fn has_duplicates(labels: &[String]) -> bool {
    let mut seen = std::collections::HashSet::new();
    labels.iter().any(|l| !seen.insert(l.as_str()))
}

/// `--out` must be new, its folder must exist, and every run must have its recording.
fn check_out(out: &Path, runs: &[Run]) -> anyhow::Result<()> {
    anyhow::ensure!(
        !out.exists(),
        "--out {}: the file exists; no comparison overwrites one (choose another name)",
        out.display()
    );
    let parent = out
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    anyhow::ensure!(
        parent.is_dir(),
        "--out {}: the folder {} does not exist",
        out.display(),
        parent.display()
    );
    for run in runs {
        let recording = run.folder.join("recording.rrd");
        anyhow::ensure!(
            recording.is_file(),
            "{} is missing: --out needs each run's recording (it was run with --no-record?)",
            recording.display()
        );
    }
    Ok(())
}

/// Every figure of [`FIGURES`] for every run, faults expanded to the most any run has.
fn figures(runs: &[Run]) -> Vec<Figure> {
    let faults = runs
        .iter()
        .map(|r| r.summary["faults"].as_array().map_or(0, Vec::len))
        .max()
        .unwrap_or(0);
    let mut figures = Vec::new();
    for (name, pointer) in FIGURES {
        let rows: Vec<(String, String)> = match pointer.split_once("/*") {
            Some((list, field)) => (0..faults)
                .map(|i| {
                    (
                        name.replace("{i}", &i.to_string()),
                        format!("{list}/{i}{field}"),
                    )
                })
                .collect(),
            None => vec![(name.to_owned(), pointer.to_owned())],
        };
        for (name, pointer) in rows {
            let values: Vec<Value> = runs
                .iter()
                .map(|r| r.summary.pointer(&pointer).cloned().unwrap_or(Value::Null))
                .collect();
            let first = values.first().and_then(Value::as_f64);
            let differences = values
                .iter()
                .skip(1)
                .map(|v| Some(v.as_f64()? - first?))
                .collect();
            figures.push(Figure {
                name,
                values,
                differences,
            });
        }
    }
    figures
}

/// The figures as a table: one column per run, then one per difference from the first.
fn table(runs: &[Run], figures: &[Figure]) -> String {
    let mut header = vec!["figure".to_owned()];
    header.extend(runs.iter().map(|r| r.label.clone()));
    header.extend(
        runs.iter()
            .skip(1)
            .map(|r| format!("{} − {}", r.label, runs[0].label)),
    );
    let mut rows = vec![header];
    for figure in figures {
        let mut row = vec![figure.name.clone()];
        row.extend(figure.values.iter().map(cell));
        // Counts differ by whole numbers.
        let whole = figure.values.iter().all(|v| v.is_u64() || v.is_i64());
        row.extend(figure.differences.iter().map(|d| match d {
            None => "-".to_owned(),
            Some(d) if whole => format!("{d:+.0}"),
            Some(d) => format!("{d:+.4}"),
        }));
        rows.push(row);
    }
    let widths: Vec<usize> = (0..rows[0].len())
        .map(|c| rows.iter().map(|r| r[c].chars().count()).max().unwrap_or(0))
        .collect();
    let mut text = String::new();
    for row in &rows {
        let cells: Vec<String> = row
            .iter()
            .zip(&widths)
            .enumerate()
            .map(|(c, (cell, width))| {
                let pad = width - cell.chars().count();
                if c == 0 {
                    format!("{cell}{}", " ".repeat(pad))
                } else {
                    format!("{}{cell}", " ".repeat(pad))
                }
            })
            .collect();
        text.push_str(cells.join("  ").trim_end());
        text.push('\n');
    }
    text
}

/// A value as the table shows it: numbers to four decimals (integers whole).
fn cell(value: &Value) -> String {
    match value {
        Value::Null => "-".to_owned(),
        Value::Number(n) if n.is_f64() => format!("{:.4}", n.as_f64().unwrap_or(f64::NAN)),
        Value::String(s) => s.clone(),
        other => other.to_string(),
    }
}
