//! `rows.jsonl`, the append-only rows file of a sweep folder: how a row is written
//! ([`encode_row`]), read back ([`decode_row`]) and how a file is checked line by line
//! ([`RowScanner`] -> [`RowIndex`]) before a sweep resumes or a merge reads it.
//!
//! One line per finished run, a JSON object, appended (and flushed) when the run ends, so
//! the lines are in completion order; `sweep.csv` is written from them in run order. A line
//! holds what the final files need and nothing they can recompute from the plan:
//!
//! ```text
//! {"run":17,"setting":1,"seed":7,"completed":true,"end_reason":"completed",
//!  "metrics":[5,72.04,0.21,...],"wall_time_s":0.118,"error":null,"nees":"AAAA..."}
//! ```
//!
//! `metrics` are the 14 figures in `METRIC_COLUMNS` order, counts as integers and reals as
//! JSON numbers (shortest round-trip form: read back, they are the same bits) or as the
//! strings `"NaN"`, `"inf"`, `"-inf"`, which JSON has no numbers for. `nees` is the run's
//! NEES per control tick (for the consistency test over the setting's runs) as base64 of
//! little-endian f64s: exact, and about 10.7 bytes a tick instead of about 19 as text.
//!
//! A run killed while its line was being written leaves a last line without its newline (or
//! one that does not parse): the scan reports it as torn, the shell cuts it off and the run
//! is done again. A bad line with good lines after it is not a torn write but a damaged file,
//! and is refused, as is a row of another grid or shard or a run written twice. No IO here:
//! the shell reads the file and hands each line in.

use base64::Engine as _;
use base64::engine::general_purpose::STANDARD as BASE64;
use serde::{Deserialize, Serialize};

use super::plan::{RunSpec, SweepPlan};
use super::record::{MetricValue, RunMetrics, RunRecord, settings_of};
use super::shard::Shard;
use runtime::node::EndReason;

/// The file's name in a sweep or shard folder.
pub const ROWS_FILE: &str = "rows.jsonl";

/// One line of the rows file, as stored.
#[derive(Serialize, Deserialize)]
struct StoredRow {
    run: usize,
    setting: usize,
    seed: u64,
    completed: bool,
    end_reason: Option<EndReason>,
    metrics: Option<Vec<serde_json::Value>>,
    wall_time_s: f64,
    error: Option<String>,
    nees: String,
}

/// The line of `record`, newline included.
pub fn encode_row(record: &RunRecord) -> String {
    let metrics = record.metrics.as_ref().map(|m| {
        m.values()
            .iter()
            .map(|value| match *value {
                MetricValue::Count(n) => serde_json::Value::from(n),
                MetricValue::Real(x) => match serde_json::Number::from_f64(x) {
                    Some(number) => serde_json::Value::Number(number),
                    None => serde_json::Value::String(non_finite_name(x).to_owned()),
                },
            })
            .collect()
    });
    let nees: Vec<u8> = record
        .nees_series
        .iter()
        .flat_map(|x| x.to_le_bytes())
        .collect();
    let stored = StoredRow {
        run: record.run,
        setting: record.setting,
        seed: record.seed,
        completed: record.completed,
        end_reason: record.end_reason,
        metrics,
        wall_time_s: record.wall_time_s,
        error: record.error.clone(),
        nees: BASE64.encode(nees),
    };
    // A struct of plain fields, numbers that are finite and strings: serialising cannot fail.
    let mut line = serde_json::to_string(&stored).unwrap_or_default();
    line.push('\n');
    line
}

/// The record of one line (its newline optional). The settings come from `plan`.
pub fn decode_row(plan: &SweepPlan, line: &[u8]) -> Result<RunRecord, String> {
    let text = line.strip_suffix(b"\n").unwrap_or(line);
    let stored: StoredRow = serde_json::from_slice(text).map_err(|err| err.to_string())?;
    let metrics = match &stored.metrics {
        None => None,
        Some(values) => {
            let values = values
                .iter()
                .map(|value| match value {
                    serde_json::Value::Number(n) => match n.as_u64() {
                        Some(count) if !n.is_f64() => Ok(MetricValue::Count(count)),
                        _ => n
                            .as_f64()
                            .map(MetricValue::Real)
                            .ok_or_else(|| format!("metric {n} is not a number")),
                    },
                    serde_json::Value::String(name) => non_finite(name)
                        .map(MetricValue::Real)
                        .ok_or_else(|| format!("metric {name:?} is not NaN, inf or -inf")),
                    other => Err(format!("metric {other} is not a number")),
                })
                .collect::<Result<Vec<_>, _>>()?;
            Some(RunMetrics::from_values(&values).ok_or_else(|| {
                format!(
                    "metrics: expected 14 figures of the right kinds, got {}",
                    values.len()
                )
            })?)
        }
    };
    let bytes = BASE64
        .decode(stored.nees.as_bytes())
        .map_err(|err| format!("nees: {err}"))?;
    if bytes.len() % 8 != 0 {
        return Err(format!(
            "nees: {} bytes, not a whole number of f64s",
            bytes.len()
        ));
    }
    let nees_series = bytes
        .chunks_exact(8)
        .map(|chunk| {
            let mut word = [0u8; 8];
            word.copy_from_slice(chunk);
            f64::from_le_bytes(word)
        })
        .collect();
    Ok(RunRecord {
        run: stored.run,
        setting: stored.setting,
        settings: settings_of(plan, stored.setting),
        seed: stored.seed,
        completed: stored.completed,
        end_reason: stored.end_reason,
        metrics,
        wall_time_s: stored.wall_time_s,
        error: stored.error,
        nees_series,
    })
}

fn non_finite_name(x: f64) -> &'static str {
    if x.is_nan() {
        "NaN"
    } else if x > 0.0 {
        "inf"
    } else {
        "-inf"
    }
}

fn non_finite(name: &str) -> Option<f64> {
    match name {
        "NaN" => Some(f64::NAN),
        "inf" => Some(f64::INFINITY),
        "-inf" => Some(f64::NEG_INFINITY),
        _ => None,
    }
}

/// Where one run's line is in the file.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RowEntry {
    /// The run's index in the plan.
    pub run: usize,
    /// Byte offset of the line.
    pub offset: u64,
    /// Its length, newline included.
    pub len: u64,
}

/// The checked contents of a rows file.
#[derive(Debug, Clone, Default)]
pub struct RowIndex {
    /// The good lines, in file (completion) order.
    pub entries: Vec<RowEntry>,
    /// Bytes up to the end of the last good line: the file is cut here before appending.
    pub valid_len: u64,
    /// The last line, when it was torn.
    pub torn: Option<TornRow>,
}

/// A last line cut off in the middle (or unreadable): its run is done again.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TornRow {
    /// Line number, from 1.
    pub line: usize,
    /// Bytes in it.
    pub bytes: u64,
    /// Why it does not count.
    pub reason: String,
}

/// Why a rows file cannot be used.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum RowFileError {
    /// A line that does not parse has good lines after it: the file is damaged.
    #[error(
        "line {line} is not a row ({reason}) but rows follow it: the file is damaged, not \
         torn by a kill; move it away and run the shard again"
    )]
    Damaged {
        /// Line number, from 1.
        line: usize,
        /// The parse error.
        reason: String,
    },
    /// A row that is not a run of this grid and shard.
    #[error("line {line}: {message}")]
    Foreign {
        /// Line number, from 1.
        line: usize,
        /// What does not match.
        message: String,
    },
    /// The same run twice.
    #[error(
        "run {run} is written twice (lines {first} and {second}): did two sweeps write to \
         this folder at once?"
    )]
    Duplicate {
        /// The run.
        run: usize,
        /// Its first line.
        first: usize,
        /// Its second line.
        second: usize,
    },
}

/// Checks a rows file line by line: each row must parse, be a run of `plan` in `shard`,
/// and appear once. Hand it every line in order ([`RowScanner::push`]; the last may lack
/// its newline), then [`RowScanner::finish`].
pub struct RowScanner<'a> {
    plan: &'a SweepPlan,
    shard: Shard,
    line_of_run: Vec<usize>,
    index: RowIndex,
    offset: u64,
    lines: usize,
}

impl<'a> RowScanner<'a> {
    /// A scanner for the rows of `shard` of `plan`.
    pub fn new(plan: &'a SweepPlan, shard: Shard) -> RowScanner<'a> {
        RowScanner {
            plan,
            shard,
            line_of_run: vec![0; plan.run_count()],
            index: RowIndex::default(),
            offset: 0,
            lines: 0,
        }
    }

    /// The next line of the file, its newline included when it has one.
    pub fn push(&mut self, line: &[u8]) -> Result<(), RowFileError> {
        self.lines += 1;
        let (number, offset) = (self.lines, self.offset);
        self.offset += line.len() as u64;
        let parsed = if line.ends_with(b"\n") {
            decode_row(self.plan, line)
        } else {
            Err("no newline at its end: the write was cut off".to_owned())
        };
        let record = match parsed {
            Ok(record) => record,
            Err(reason) => {
                if self.index.torn.is_none() {
                    self.index.torn = Some(TornRow {
                        line: number,
                        bytes: line.len() as u64,
                        reason,
                    });
                }
                return Ok(());
            }
        };
        if let Some(torn) = self.index.torn.take() {
            return Err(RowFileError::Damaged {
                line: torn.line,
                reason: torn.reason,
            });
        }
        let foreign = |message: String| RowFileError::Foreign {
            line: number,
            message,
        };
        let Some(spec) = self.plan.run(record.run) else {
            return Err(foreign(format!(
                "run {} is not in this grid of {} runs",
                record.run,
                self.plan.run_count()
            )));
        };
        if (spec.setting, spec.seed) != (record.setting, record.seed) {
            return Err(foreign(format!(
                "run {} is setting {} seed {} in this grid, the row says setting {} seed {}",
                record.run, spec.setting, spec.seed, record.setting, record.seed
            )));
        }
        if !self.shard.contains(record.run) {
            return Err(foreign(format!(
                "run {} belongs to shard {}/{}, not to this folder's shard {}",
                record.run,
                record.run % self.shard.count,
                self.shard.count,
                self.shard
            )));
        }
        let first = self.line_of_run[record.run];
        if first != 0 {
            return Err(RowFileError::Duplicate {
                run: record.run,
                first,
                second: number,
            });
        }
        self.line_of_run[record.run] = number;
        self.index.entries.push(RowEntry {
            run: record.run,
            offset,
            len: line.len() as u64,
        });
        self.index.valid_len = self.offset;
        Ok(())
    }

    /// The index of the good lines, and the torn last line if there was one.
    pub fn finish(self) -> RowIndex {
        self.index
    }
}

/// The runs of `shard_runs` that `index` does not hold yet, in plan order: what a resumed
/// shard still has to do.
pub fn remaining(shard_runs: &[RunSpec], index: &RowIndex) -> Vec<RunSpec> {
    let mut done: Vec<usize> = index.entries.iter().map(|e| e.run).collect();
    done.sort_unstable();
    shard_runs
        .iter()
        .filter(|run| done.binary_search(&run.index).is_err())
        .cloned()
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_plans::seed_plan;

    fn plan() -> SweepPlan {
        seed_plan(&["controller.gain=1,4"], "0..3").expect("plan")
    }

    fn finished(plan: &SweepPlan, run: usize) -> RunRecord {
        let spec = plan.run(run).expect("run");
        let mut record = RunRecord::new(plan, &spec, Err("placeholder".to_owned()), 0.25);
        record.error = None;
        record.completed = true;
        record.end_reason = Some(EndReason::Completed);
        record.metrics = Some(RunMetrics {
            waypoints_reached: 5,
            sim_time_s: 72.04,
            cte_rms_m: 0.1 + 0.2,
            cte_max_m: f64::INFINITY,
            control_effort: -0.0,
            rmse_x_m: 1e-300,
            rmse_y_m: f64::NAN,
            rmse_heading_rad: f64::NEG_INFINITY,
            max_position_error_m: 123456.789,
            nees_mean: 2.85,
            nis_mean: 1.0 / 3.0,
            updates: u64::MAX,
            gated: 0,
            replans: 3,
        });
        record.nees_series = vec![f64::NAN, 2.5, 1.0 / 7.0, f64::MIN_POSITIVE];
        record
    }

    fn bits(values: &[MetricValue]) -> Vec<(bool, u64)> {
        values
            .iter()
            .map(|v| match v {
                MetricValue::Count(n) => (true, *n),
                MetricValue::Real(x) if x.is_nan() => (false, 0x7ff8_0000_0000_0000),
                MetricValue::Real(x) => (false, x.to_bits()),
            })
            .collect()
    }

    #[test]
    fn a_row_reads_back_to_the_same_bits() {
        let plan = plan();
        let record = finished(&plan, 4);
        let line = encode_row(&record);
        assert!(
            line.ends_with('\n') && line.matches('\n').count() == 1,
            "{line}"
        );
        let back = decode_row(&plan, line.as_bytes()).expect("decode");
        assert_eq!(
            bits(&back.metrics.as_ref().expect("metrics").values()),
            bits(&record.metrics.as_ref().expect("metrics").values())
        );
        let series_bits =
            |r: &RunRecord| -> Vec<u64> { r.nees_series.iter().map(|x| x.to_bits()).collect() };
        assert_eq!(series_bits(&back), series_bits(&record));
        assert_eq!((back.run, back.setting, back.seed), (4, 1, 1));
        assert_eq!(back.settings, record.settings);
        assert_eq!(back.wall_time_s, 0.25);
        // The CSV line, the final file's content, is the same.
        assert_eq!(
            crate::record::csv_line(&plan, &back),
            crate::record::csv_line(&plan, &record)
        );
        let failed = RunRecord::new(
            &plan,
            &plan.run(2).expect("run"),
            Err("panicked: a\nb, \"c\"".to_owned()),
            0.5,
        );
        let back = decode_row(&plan, encode_row(&failed).as_bytes()).expect("failed row");
        assert_eq!(back.error.as_deref(), Some("panicked: a\nb, \"c\""));
        assert!(back.metrics.is_none() && back.nees_series.is_empty());
    }

    fn scan(plan: &SweepPlan, shard: Shard, text: &[u8]) -> Result<RowIndex, RowFileError> {
        let mut scanner = RowScanner::new(plan, shard);
        for line in text.split_inclusive(|&b| b == b'\n') {
            scanner.push(line)?;
        }
        Ok(scanner.finish())
    }

    #[test]
    fn a_torn_last_row_is_cut_off_and_its_run_done_again() {
        let plan = plan();
        let (a, b, c) = (
            encode_row(&finished(&plan, 3)),
            encode_row(&finished(&plan, 0)),
            encode_row(&finished(&plan, 5)),
        );
        let mut text = format!("{a}{b}").into_bytes();
        let whole = text.len() as u64;
        text.extend_from_slice(&c.as_bytes()[..c.len() / 2]);
        let index = scan(&plan, Shard::WHOLE, &text).expect("scan");
        assert_eq!(
            index.entries.iter().map(|e| e.run).collect::<Vec<_>>(),
            vec![3, 0]
        );
        assert_eq!(index.valid_len, whole);
        let torn = index.torn.clone().expect("torn");
        assert_eq!((torn.line, torn.bytes), (3, (c.len() / 2) as u64));
        let left: Vec<usize> = remaining(&plan.runs(), &index)
            .iter()
            .map(|r| r.index)
            .collect();
        assert_eq!(left, vec![1, 2, 4, 5]);
        // A last line that ends in a newline but does not parse is torn too.
        let garbage = format!("{a}{{\"run\":\n");
        let index = scan(&plan, Shard::WHOLE, garbage.as_bytes()).expect("scan");
        assert_eq!(index.entries.len(), 1);
        assert_eq!(index.valid_len, a.len() as u64);
        assert_eq!(index.torn.expect("torn").line, 2);
        // An empty file is no rows.
        let index = scan(&plan, Shard::WHOLE, b"").expect("empty");
        assert!(index.entries.is_empty() && index.torn.is_none() && index.valid_len == 0);
    }

    #[test]
    fn damage_foreign_rows_and_duplicates_are_refused() {
        let plan = plan();
        let (a, b) = (
            encode_row(&finished(&plan, 3)),
            encode_row(&finished(&plan, 0)),
        );
        let damaged = format!("{a}not json\n{b}");
        assert!(matches!(
            scan(&plan, Shard::WHOLE, damaged.as_bytes()),
            Err(RowFileError::Damaged { line: 2, .. })
        ));
        let twice = format!("{a}{b}{a}");
        assert_eq!(
            scan(&plan, Shard::WHOLE, twice.as_bytes()).expect_err("twice"),
            RowFileError::Duplicate {
                run: 3,
                first: 1,
                second: 3
            }
        );
        // Run 3 is in shard 1 of 2, not 0 of 2.
        let err = scan(&plan, Shard { index: 0, count: 2 }, a.as_bytes()).expect_err("shard");
        assert!(err.to_string().contains("shard 1/2"), "{err}");
        assert!(scan(&plan, Shard { index: 1, count: 2 }, a.as_bytes()).is_ok());
        let mut other = finished(&plan, 3);
        other.seed = 9;
        let err = scan(&plan, Shard::WHOLE, encode_row(&other).as_bytes()).expect_err("seed");
        assert!(err.to_string().contains("seed 9"), "{err}");
        other.run = 6;
        let err = scan(&plan, Shard::WHOLE, encode_row(&other).as_bytes()).expect_err("grid");
        assert!(err.to_string().contains("not in this grid"), "{err}");
    }
}
