//! [`SweepSummary`]: `sweep.json`, written in pieces so that its rows can stream from the
//! rows file to disk one at a time: [`json_head`] (everything but the rows, pretty-printed,
//! up to `"runs": [`), then [`json_run`] per row in run order, then [`json_tail`]. The pieces
//! together are one pretty-printed JSON document, the same as serialising it whole.
//!
//! No IO and no figures: the shell fills the summary in and writes the pieces.

use serde::Serialize;

use super::aggregate::SettingAggregate;
use super::record::RunRecord;
use super::shard::Shard;

/// `sweep.json` without its rows.
#[derive(Debug, Clone, Serialize)]
pub struct SweepSummary<'a> {
    /// The scenario's name.
    pub scenario: &'a str,
    /// Where the scenario came from.
    pub source: &'a str,
    /// `in-process`, `multi-process`, or `merged` (`bikeloop sweep merge`).
    pub mode: &'a str,
    /// The `--set` keys.
    pub keys: &'a [String],
    /// `[A, B)`.
    pub seeds: [u64; 2],
    /// Runs at once (`null` for a merge).
    pub jobs: Option<usize>,
    /// The slice this folder holds (`null`: the whole grid).
    pub shard: Option<Shard>,
    /// Folders merged (`null` unless merged).
    pub shards_merged: Option<usize>,
    /// The sweep's fingerprint (`shard.json`): a folder of another sweep is not written over.
    pub fingerprint: &'a str,
    /// Runs of this folder's slice.
    pub runs_planned: usize,
    /// Rows written.
    pub runs_done: usize,
    /// Of those, rows that an earlier, stopped invocation had written (a resumed shard).
    pub runs_resumed: usize,
    /// Rows with an error.
    pub runs_failed: usize,
    /// Fewer rows than runs planned.
    pub interrupted: bool,
    /// Wall time of this invocation [s].
    pub wall_time_s: f64,
    /// Sum of the rows' wall times [s] (a measure of the work, whatever the split).
    pub run_time_s: f64,
    /// The plot, when one was drawn.
    pub plot: Option<String>,
    /// Per setting.
    pub aggregates: &'a [SettingAggregate],
}

/// Everything up to and including `"runs": [`.
pub fn json_head(summary: &SweepSummary) -> String {
    let whole = serde_json::to_string_pretty(summary).unwrap_or_else(|_| "{\n}".to_owned());
    let open = whole.strip_suffix("\n}").unwrap_or(&whole);
    format!("{open},\n  \"runs\": [")
}

/// One row of `"runs"`; `first` for the first (no comma before it).
pub fn json_run(record: &RunRecord, first: bool) -> String {
    let pretty = serde_json::to_string_pretty(record).unwrap_or_else(|_| "null".to_owned());
    format!(
        "{}\n    {}",
        if first { "" } else { "," },
        pretty.replace('\n', "\n    ")
    )
}

/// The end of the document, after `rows` rows.
pub fn json_tail(rows: usize) -> &'static str {
    if rows == 0 { "]\n}\n" } else { "\n  ]\n}\n" }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::aggregate;
    use crate::test_plans::seed_plan;

    /// The document serialised whole: the summary's fields, then the rows.
    #[derive(Serialize)]
    struct Whole<'a> {
        #[serde(flatten)]
        summary: &'a SweepSummary<'a>,
        runs: &'a [RunRecord],
    }

    #[test]
    fn the_pieces_are_the_whole_document_pretty_printed() {
        let plan = seed_plan(&["controller.gain=1,4"], "0..2").expect("plan");
        let records: Vec<RunRecord> = plan
            .runs()
            .iter()
            .map(|spec| RunRecord::new(&plan, spec, Err(format!("run\n{}", spec.index)), 0.5))
            .collect();
        let aggregates = aggregate(&plan, &records);
        let summary = SweepSummary {
            scenario: "seed",
            source: "built-in",
            mode: "in-process",
            keys: &plan.keys,
            seeds: [0, 2],
            jobs: Some(2),
            shard: Some(Shard { index: 1, count: 3 }),
            shards_merged: None,
            fingerprint: "0123456789abcdef",
            runs_planned: 4,
            runs_done: records.len(),
            runs_resumed: 0,
            runs_failed: 4,
            interrupted: false,
            wall_time_s: 1.5,
            run_time_s: 2.0,
            plot: None,
            aggregates: &aggregates,
        };
        for rows in [0, 1, records.len()] {
            let mut text = json_head(&summary);
            for (i, record) in records[..rows].iter().enumerate() {
                text.push_str(&json_run(record, i == 0));
            }
            text.push_str(json_tail(rows));
            let whole = Whole {
                summary: &summary,
                runs: &records[..rows],
            };
            let expected = format!(
                "{}\n",
                serde_json::to_string_pretty(&whole).expect("pretty")
            );
            assert_eq!(text, expected, "{rows} rows");
            let parsed: serde_json::Value = serde_json::from_str(&text).expect("parses");
            assert_eq!(parsed["runs"].as_array().map(Vec::len), Some(rows));
        }
    }
}
