//! A sweep's results from its rows: `sweep.csv`, `sweep.json` and `sweep.svg`, written
//! the same way for a sweep on one machine, a shard, and a merge of shards.
//!
//! The rows are read back from the rows files one at a time, in run order (the order the
//! caller passes: the plan's order of the runs a folder holds, or the merge's), in two
//! passes: the first writes `sweep.csv` and feeds the library's `Aggregator`, the second
//! streams the rows into `sweep.json` after the aggregates. Memory stays that of one row
//! and one setting's figures, however many runs there are. Each file is written to a
//! temporary name and renamed, so a reader never sees half of one.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use sweep::document::{json_head, json_run, json_tail};
use sweep::row_file::{RowEntry, decode_row};
use sweep::{
    Aggregator, SettingAggregate, SweepPlan, SweepSummary, csv_header, csv_line, plot_svg,
};

use super::folder::{SWEEP_JSON, read_row};
use crate::exit::Internal;
use crate::output::{temporary_path, write_atomically};

/// One rows file to read rows from.
pub struct RowsSource<'a> {
    /// Its path (for messages).
    pub path: PathBuf,
    /// The open file.
    pub file: &'a File,
}

/// What was written.
pub struct Results {
    /// Per setting.
    pub aggregates: Vec<SettingAggregate>,
    /// `sweep.csv`.
    pub csv_path: PathBuf,
    /// `sweep.json`.
    pub json_path: PathBuf,
    /// `sweep.svg`, when drawn.
    pub plot_path: Option<PathBuf>,
    /// Rows with an error.
    pub runs_failed: usize,
}

/// Writes the results of the rows `order` (each an index into `sources` and the line's
/// place) into `out_dir`. `summary` gives the invocation's fields; the aggregates, the
/// plot, `runs_done`, `runs_failed` and `run_time_s` are filled in here.
pub fn write_results(
    out_dir: &Path,
    plan: &SweepPlan,
    plot_index: Option<usize>,
    order: &[(usize, RowEntry)],
    sources: &[RowsSource],
    summary: SweepSummary<'_>,
) -> anyhow::Result<Results> {
    let read = |(source, entry): &(usize, RowEntry)| -> anyhow::Result<sweep::RunRecord> {
        let source = sources
            .get(*source)
            .ok_or_else(|| Internal("a row of no rows file".to_owned()))?;
        let line = read_row(source.file, &source.path, entry)?;
        decode_row(plan, &line).map_err(|err| {
            Internal(format!(
                "{} changed while it was read (run {}: {err})",
                source.path.display(),
                entry.run
            ))
            .into()
        })
    };

    let csv_path = out_dir.join("sweep.csv");
    let (mut runs_failed, mut run_time_s) = (0usize, 0.0f64);
    let mut aggregator = Aggregator::new(plan);
    let aggregates = {
        let mut csv = Output::create(&csv_path)?;
        csv.write(&csv_header(plan))?;
        for item in order {
            let record = read(item)?;
            csv.write(&csv_line(plan, &record))?;
            runs_failed += usize::from(record.error.is_some());
            run_time_s += record.wall_time_s;
            aggregator.push(&record);
        }
        csv.finish()?;
        aggregator.finish()
    };

    let plot_path = match plot_index {
        Some(index) if !aggregates.is_empty() => {
            let title = format!(
                "{}: cross-track RMS vs {} ({} seeds)",
                summary.scenario,
                plan.keys[index],
                plan.seeds.len()
            );
            match plot_svg(plan, &aggregates, index, &title) {
                Ok(svg) => {
                    let path = out_dir.join("sweep.svg");
                    write_atomically(&path, svg.as_bytes())?;
                    Some(path)
                }
                Err(err) => {
                    eprintln!("warning: no plot: {err}");
                    None
                }
            }
        }
        _ => None,
    };

    let plot = plot_path.as_ref().map(|p| p.display().to_string());
    let summary = SweepSummary {
        runs_done: order.len(),
        runs_failed,
        run_time_s,
        plot,
        aggregates: &aggregates,
        ..summary
    };
    let json_path = out_dir.join(SWEEP_JSON);
    let mut json = Output::create(&json_path)?;
    json.write(&json_head(&summary))?;
    for (i, item) in order.iter().enumerate() {
        json.write(&json_run(&read(item)?, i == 0))?;
    }
    json.write(json_tail(order.len()))?;
    json.finish()?;
    Ok(Results {
        aggregates,
        csv_path,
        json_path,
        plot_path,
        runs_failed,
    })
}

/// A file written through a buffer under a temporary name, renamed into place at the end.
struct Output {
    path: PathBuf,
    temporary: PathBuf,
    writer: BufWriter<File>,
}

impl Output {
    fn create(path: &Path) -> anyhow::Result<Output> {
        let temporary = temporary_path(path);
        let file = File::create(&temporary)
            .map_err(|err| Internal(format!("cannot create {}: {err}", temporary.display())))?;
        Ok(Output {
            path: path.to_path_buf(),
            temporary,
            writer: BufWriter::new(file),
        })
    }

    fn write(&mut self, text: &str) -> anyhow::Result<()> {
        self.writer
            .write_all(text.as_bytes())
            .map_err(|err| self.error(&err))
    }

    fn finish(mut self) -> anyhow::Result<()> {
        self.writer.flush().map_err(|err| self.error(&err))?;
        std::fs::rename(&self.temporary, &self.path).map_err(|err| self.error(&err))
    }

    fn error(&self, err: &std::io::Error) -> anyhow::Error {
        Internal(format!("cannot write {}: {err}", self.path.display())).into()
    }
}
