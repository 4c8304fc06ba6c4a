//! `bikeloop sweep merge DIR... --out DIR`: joins shard folders into the files of the
//! unsharded sweep.
//!
//! It reads every folder's `shard.json` and refuses folders of different sweeps before it
//! reads a row, rebuilds the plan from the first (the scenario text and flags it recorded),
//! checks each folder's rows against its shard (a torn last row does not count: its run is
//! missing), has the library put the rows of all folders in run order (naming runs missing
//! or given twice), and writes `sweep.csv`, `sweep.json` and the plot as a sweep on one
//! machine does (`finalise.rs`). It writes nothing into the shard folders.

use std::process::ExitCode;
use std::time::Instant;

use anyhow::Context;
use sweep::merge::MergeError;
use sweep::{MergeInput, ROWS_FILE, SweepSummary, merge_order, plot_key};

use super::finalise::{RowsSource, write_results};
use super::folder::{ShardFolder, check_target};
use super::{VERSION, report};
use crate::cli::SweepMergeArgs;
use crate::exit::Internal;

/// Runs `bikeloop sweep merge`.
pub fn run(args: &SweepMergeArgs) -> anyhow::Result<ExitCode> {
    let started = Instant::now();
    let folders = args
        .shards
        .iter()
        .map(|dir| ShardFolder::open(dir))
        .collect::<anyhow::Result<Vec<_>>>()?;
    let Some(first) = folders.first() else {
        return Err(MergeError::NoFolders.into());
    };
    let label = |folder: &ShardFolder| folder.dir.display().to_string();
    for folder in &folders[1..] {
        first
            .meta
            .same_sweep(&folder.meta)
            .map_err(|mismatch| MergeError::DifferentSweeps {
                first: label(first),
                other: label(folder),
                mismatch,
            })?;
    }
    if first.meta.bikeloop_version != VERSION {
        anyhow::bail!(
            "the shards were written by bikeloop {}, this is {VERSION}: merge them with the \
             bikeloop that ran them, so that the files are those of the unsharded sweep",
            first.meta.bikeloop_version
        );
    }
    let mut inputs = first.meta.inputs();
    if args.plot_x.is_some() {
        inputs.plot_x.clone_from(&args.plot_x);
    }
    let plan = inputs.plan().with_context(|| {
        format!(
            "the sweep recorded in {} cannot be planned by this bikeloop",
            label(first)
        )
    })?;
    let plot_index = plot_key(&plan, inputs.plot_x.as_deref())?;
    let indexes = folders
        .iter()
        .map(|folder| folder.scan(&plan))
        .collect::<anyhow::Result<Vec<_>>>()?;
    let labels: Vec<String> = folders.iter().map(label).collect();
    let merge_inputs: Vec<MergeInput> = folders
        .iter()
        .zip(&indexes)
        .zip(&labels)
        .map(|((folder, index), label)| MergeInput {
            folder: label,
            meta: &folder.meta,
            index,
        })
        .collect();
    let order = merge_order(&merge_inputs)?;

    std::fs::create_dir_all(&args.out).map_err(|err| {
        Internal(format!(
            "cannot create the output folder {}: {err}",
            args.out.display()
        ))
    })?;
    check_target(&args.out, &first.meta)?;
    let name = first.meta.scenario_name.clone();
    let summary = SweepSummary {
        scenario: &name,
        source: &first.meta.source,
        mode: "merged",
        keys: &plan.keys,
        seeds: first.meta.seeds,
        jobs: None,
        shard: None,
        shards_merged: Some(folders.len()),
        fingerprint: &first.meta.fingerprint,
        runs_planned: plan.run_count(),
        runs_done: 0,
        runs_resumed: 0,
        runs_failed: 0,
        interrupted: false,
        wall_time_s: 0.0,
        run_time_s: 0.0,
        plot: None,
        aggregates: &[],
    };
    let sources: Vec<RowsSource> = folders
        .iter()
        .map(|folder| RowsSource {
            path: folder.dir.join(ROWS_FILE),
            file: &folder.rows,
        })
        .collect();
    let summary = SweepSummary {
        wall_time_s: started.elapsed().as_secs_f64(),
        ..summary
    };
    let results = write_results(&args.out, &plan, plot_index, &order, &sources, summary)?;
    let title = format!(
        "sweep `{name}` merged: {} runs from {} folders in {:.1} s",
        order.len(),
        folders.len(),
        started.elapsed().as_secs_f64()
    );
    report(args.format, &title, &results)?;
    Ok(ExitCode::SUCCESS)
}
