//! Merging shard folders: [`merge_order`] checks that the folders are slices of one sweep
//! and hold every run of its grid exactly once, and gives the rows back in run order, so
//! that the merged `sweep.csv` is the unsharded sweep's, byte for byte.
//!
//! The check is per run, not per shard: folders of different splits of the same grid (a
//! 0/2 beside 2/4 and 3/4) merge when together they hold each run once. The messages name
//! the runs missing or given twice and the folders or shards to run again. No IO: the shell
//! reads each folder's `shard.json` and scans its `rows.jsonl` first.

use super::row_file::{RowEntry, RowIndex};
use super::shard::Shard;
use super::shard_meta::{Mismatch, ShardMeta};

/// One folder given to the merge.
#[derive(Debug, Clone, Copy)]
pub struct MergeInput<'a> {
    /// The folder, as given (for messages).
    pub folder: &'a str,
    /// Its `shard.json`.
    pub meta: &'a ShardMeta,
    /// Its checked rows.
    pub index: &'a RowIndex,
}

/// Why the folders cannot be merged.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum MergeError {
    /// No folder was given.
    #[error("no shard folders to merge")]
    NoFolders,
    /// Two folders are slices of different sweeps.
    #[error(
        "{other} is not a slice of the same sweep as {first}: {mismatch}. Merge only the \
         shards of one sweep (the same --set, --seeds, scenario and bikeloop)"
    )]
    DifferentSweeps {
        /// The first folder.
        first: String,
        /// The folder that differs.
        other: String,
        /// What differs.
        mismatch: Mismatch,
    },
    /// Runs are in more than one folder.
    #[error(
        "{count} runs are in more than one folder: {sample}. Give each shard once (a shard \
         folder copied or run twice under two names?)"
    )]
    Duplicated {
        /// How many runs.
        count: usize,
        /// The first few, with their folders.
        sample: String,
    },
    /// Runs of the grid are in no folder.
    #[error("{count} of the grid's {total} runs are missing ({sample}): {hint}")]
    Missing {
        /// How many runs.
        count: usize,
        /// Runs in the grid.
        total: usize,
        /// The first few run numbers.
        sample: String,
        /// Which shards to run (again).
        hint: String,
    },
}

/// How many runs a message lists before it says "and N more".
const SAMPLE: usize = 8;

/// Every run of the grid, in run order, as (index into `inputs`, where its line is).
pub fn merge_order(inputs: &[MergeInput]) -> Result<Vec<(usize, RowEntry)>, MergeError> {
    let first = inputs.first().ok_or(MergeError::NoFolders)?;
    for input in &inputs[1..] {
        first
            .meta
            .same_sweep(input.meta)
            .map_err(|mismatch| MergeError::DifferentSweeps {
                first: first.folder.to_owned(),
                other: input.folder.to_owned(),
                mismatch,
            })?;
    }
    let total = first.meta.runs_in_grid;
    let mut slots: Vec<Option<(usize, RowEntry)>> = vec![None; total];
    let mut duplicated: Vec<String> = Vec::new();
    let mut duplicate_count = 0;
    for (source, input) in inputs.iter().enumerate() {
        for entry in &input.index.entries {
            match slots.get_mut(entry.run) {
                Some(Some((earlier, _))) => {
                    duplicate_count += 1;
                    if duplicated.len() < SAMPLE {
                        duplicated.push(format!(
                            "run {} in {} and {}",
                            entry.run, inputs[*earlier].folder, input.folder
                        ));
                    }
                }
                Some(slot) => *slot = Some((source, *entry)),
                // The scan refused runs outside the grid; a slot past the end cannot happen.
                None => {}
            }
        }
    }
    if duplicate_count > 0 {
        return Err(MergeError::Duplicated {
            count: duplicate_count,
            sample: with_more(duplicated, duplicate_count),
        });
    }
    let missing: Vec<usize> = (0..total).filter(|&run| slots[run].is_none()).collect();
    if !missing.is_empty() {
        return Err(MergeError::Missing {
            count: missing.len(),
            total,
            sample: with_more(
                missing
                    .iter()
                    .take(SAMPLE)
                    .map(|r| format!("run {r}"))
                    .collect(),
                missing.len(),
            ),
            hint: missing_hint(inputs, total),
        });
    }
    Ok(slots.into_iter().flatten().collect())
}

/// Which folders are short of rows and which shards have no folder.
fn missing_hint(inputs: &[MergeInput], total: usize) -> String {
    let mut hints: Vec<String> = inputs
        .iter()
        .filter(|input| input.index.entries.len() < input.meta.runs_in_shard)
        .map(|input| {
            format!(
                "{} (shard {}) has {} of its {} runs: run that shard again with --shard {} \
                 and the same --out, it does only the runs not done",
                input.folder,
                input.meta.shard,
                input.index.entries.len(),
                input.meta.runs_in_shard,
                input.meta.shard
            )
        })
        .collect();
    let count = inputs[0].meta.shard.count;
    if inputs.iter().all(|input| input.meta.shard.count == count) {
        let absent: Vec<String> = (0..count)
            .map(|index| Shard { index, count })
            .filter(|shard| shard.len_of(total) > 0)
            .filter(|shard| inputs.iter().all(|input| input.meta.shard != *shard))
            .map(|shard| shard.to_string())
            .collect();
        if !absent.is_empty() {
            let n = absent.len();
            hints.push(format!(
                "no folder of shard{} {} was given (run {} with --shard K/{count}, or pass \
                 {} folder{})",
                if n == 1 { "" } else { "s" },
                with_more(absent.into_iter().take(SAMPLE).collect(), n),
                if n == 1 { "it" } else { "them" },
                if n == 1 { "its" } else { "their" },
                if n == 1 { "" } else { "s" },
            ));
        }
    }
    if hints.is_empty() {
        hints.push("give the folders of every shard".to_owned());
    }
    hints.join("; ")
}

fn with_more(items: Vec<String>, count: usize) -> String {
    let shown = items.len();
    let mut text = items.join(", ");
    if count > shown {
        text.push_str(&format!(" and {} more", count - shown));
    }
    text
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::shard_meta::SweepInputs;
    use crate::{SeedRange, SweepPlan};
    use runtime::scenario::{SEED_SCENARIO_TOML, Source};

    fn inputs(seeds: &str) -> SweepInputs {
        SweepInputs {
            scenario_toml: SEED_SCENARIO_TOML.to_owned(),
            source: Source::BuiltIn,
            sets: vec!["controller.gain=1,2".to_owned()],
            seeds: SeedRange::parse(seeds).expect("seeds"),
            plot_x: None,
            nodes: Vec::new(),
            nodes_cwd: std::path::PathBuf::new(),
        }
    }

    /// A shard's metadata and an index holding the given runs (one byte "lines").
    fn shard(
        plan: &SweepPlan,
        inputs: &SweepInputs,
        shard: Shard,
        runs: &[usize],
    ) -> (ShardMeta, RowIndex) {
        let meta = ShardMeta::new(inputs, plan, shard, "0.1.0");
        let index = RowIndex {
            entries: runs
                .iter()
                .enumerate()
                .map(|(i, &run)| RowEntry {
                    run,
                    offset: i as u64,
                    len: 1,
                })
                .collect(),
            valid_len: runs.len() as u64,
            torn: None,
        };
        (meta, index)
    }

    fn merge(
        parts: &[(String, (ShardMeta, RowIndex))],
    ) -> Result<Vec<(usize, RowEntry)>, MergeError> {
        let inputs: Vec<MergeInput> = parts
            .iter()
            .map(|(folder, (meta, index))| MergeInput {
                folder,
                meta,
                index,
            })
            .collect();
        merge_order(&inputs)
    }

    /// The three shards of the 10-run grid, each with all its runs (completion order
    /// scrambled).
    fn three(plan: &SweepPlan, inputs: &SweepInputs) -> Vec<(String, (ShardMeta, RowIndex))> {
        (0..3)
            .map(|index| {
                let s = Shard { index, count: 3 };
                let mut runs: Vec<usize> = s.runs(plan).iter().map(|r| r.index).collect();
                runs.reverse();
                (s.folder_name(), shard(plan, inputs, s, &runs))
            })
            .collect()
    }

    #[test]
    fn complete_shards_merge_into_run_order() {
        let inputs = inputs("0..5");
        let plan = inputs.plan().expect("plan");
        let parts = three(&plan, &inputs);
        let order = merge(&parts).expect("merge");
        assert_eq!(
            order.iter().map(|(_, e)| e.run).collect::<Vec<_>>(),
            (0..10).collect::<Vec<_>>()
        );
        assert!(order.iter().all(|(source, e)| e.run % 3 == *source));
        // Different splits of one grid merge when each run is there once.
        let half = Shard { index: 0, count: 2 };
        let halves: Vec<(String, (ShardMeta, RowIndex))> = (0..2)
            .map(|index| {
                let s = Shard { index, count: 2 };
                let runs: Vec<usize> = s.runs(&plan).iter().map(|r| r.index).collect();
                (s.folder_name(), shard(&plan, &inputs, s, &runs))
            })
            .collect();
        assert_eq!(merge(&halves).expect("halves").len(), 10);
        assert_eq!(half.len_of(10), 5);
    }

    #[test]
    fn missing_runs_and_shards_are_named() {
        let inputs = inputs("0..5");
        let plan = inputs.plan().expect("plan");
        let mut parts = three(&plan, &inputs);
        // Shard 1/3 was killed after two of its three runs; shard 2/3 was never run.
        (parts[1].1).1.entries.truncate(2);
        parts.remove(2);
        let err = merge(&parts).expect_err("incomplete");
        let message = err.to_string();
        assert!(
            matches!(
                err,
                MergeError::Missing {
                    count: 4,
                    total: 10,
                    ..
                }
            ),
            "{message}"
        );
        assert!(
            message.contains("(run 1, run 2, run 5, run 8)"),
            "{message}"
        );
        assert!(
            message.contains("shard-1-of-3 (shard 1/3) has 2 of its 3 runs"),
            "{message}"
        );
        assert!(message.contains("no folder of shard 2/3"), "{message}");
    }

    #[test]
    fn a_shard_given_twice_and_another_sweep_are_refused() {
        let inputs_a = inputs("0..5");
        let plan = inputs_a.plan().expect("plan");
        let mut parts = three(&plan, &inputs_a);
        parts.push(("copy-of-1".to_owned(), parts[1].1.clone()));
        let err = merge(&parts).expect_err("twice");
        let message = err.to_string();
        assert!(
            matches!(err, MergeError::Duplicated { count: 3, .. }),
            "{message}"
        );
        assert!(
            message.contains("in shard-1-of-3 and copy-of-1"),
            "{message}"
        );

        let inputs_b = inputs("0..6");
        let plan_b = inputs_b.plan().expect("plan");
        let mut parts = three(&plan, &inputs_a);
        parts[2] = (
            "other".to_owned(),
            shard(&plan_b, &inputs_b, Shard { index: 2, count: 3 }, &[2, 5]),
        );
        let message = merge(&parts).expect_err("other sweep").to_string();
        assert!(
            message.contains("other is not a slice of the same sweep as shard-0-of-3"),
            "{message}"
        );
        assert!(message.contains("the grid"), "{message}");
        assert_eq!(merge(&[]), Err(MergeError::NoFolders));
    }
}
