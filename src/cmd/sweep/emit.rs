//! `bikeloop sweep ... --emit slurm|k8s --shards N`: prints the job files that run the
//! sweep as N shards on a cluster and merge them (the text is the `sweep` crate's
//! `emit`). This file gathers what the text needs: the binary's path, the sweep folder as
//! an absolute path, the sweep's flags and fingerprint. It runs and writes nothing.

use std::path::Path;
use std::process::ExitCode;

use anyhow::Context;
use sweep::emit::{kubernetes_script, slurm_script};
use sweep::{JobSpec, Shard, ShardMeta, SweepInputs, SweepPlan};

use super::VERSION;
use crate::cli::{Scheduler, SweepArgs};
use crate::exit::Internal;
use crate::output::print_stdout;

/// Prints the job files.
pub fn run(
    args: &SweepArgs,
    scheduler: Scheduler,
    inputs: &SweepInputs,
    plan: &SweepPlan,
    sweep_dir: &Path,
) -> anyhow::Result<ExitCode> {
    let shards = args
        .shards
        .context("--emit needs --shards N, the number of shards")?;
    let runs = plan.run_count();
    if shards == 0 || shards > runs {
        anyhow::bail!(
            "--shards {shards}: give 1 to {runs} shards (the grid has {runs} runs; a shard \
             beyond that would have none)"
        );
    }
    let out_dir = std::path::absolute(sweep_dir)
        .with_context(|| format!("cannot make {} absolute", sweep_dir.display()))?;
    let bikeloop = std::env::current_exe()
        .map_err(|err| Internal(format!("cannot find this bikeloop's path: {err}")))?;
    let meta = ShardMeta::new(inputs, plan, Shard::WHOLE, VERSION);
    let mut flags = Vec::new();
    for set in &args.set {
        flags.extend(["--set".to_owned(), set.clone()]);
    }
    for node in &args.nodes {
        flags.extend(["--node".to_owned(), node.clone()]);
    }
    flags.extend([
        "--seeds".to_owned(),
        format!("{}..{}", inputs.seeds.0.start, inputs.seeds.0.end),
    ]);
    if args.multi_process {
        flags.push("--multi-process".to_owned());
    }
    if let Some(key) = &args.plot_x {
        flags.extend(["--plot-x".to_owned(), key.clone()]);
    }
    let spec = JobSpec {
        scenario_name: meta.scenario_name.clone(),
        fingerprint: meta.fingerprint.clone(),
        bikeloop: bikeloop.display().to_string(),
        out_dir: out_dir.display().to_string(),
        shards,
        jobs: args.jobs.unwrap_or(1).max(1),
        runs,
        flags,
        scenario_toml: args.scenario.as_ref().map(|_| inputs.scenario_toml.clone()),
    };
    let text = match scheduler {
        Scheduler::Slurm => slurm_script(&spec)?,
        Scheduler::K8s => kubernetes_script(&spec)?,
    };
    print_stdout(&text)?;
    Ok(ExitCode::SUCCESS)
}
