//! `bikeloop clean [--dry-run]`: removes what dead runs left in shared memory and under
//! iceoryx2's folder (a run or sweep killed with SIGKILL leaves its files under a run id
//! that is never used again), and lists the runs that are live. A run id whose launcher
//! holds its lock, or that has a live node, is never touched (`bus::remove_stale_runs`).
//! Every multi-process run and sweep does the same at its start.

use std::process::ExitCode;

use crate::cli::CleanArgs;
use crate::output::print_stdout;

/// Runs `bikeloop clean`.
pub fn run(args: &CleanArgs) -> anyhow::Result<ExitCode> {
    let mut out = String::new();
    let live = bus::live_runs();
    if args.dry_run {
        let stale: Vec<String> = bus::run_ids_with_files()
            .into_iter()
            .filter(|id| !bus::is_live(id))
            .map(|id| {
                let files = bus::leftover_files(&id).len();
                format!("  {id}: {files} file(s)")
            })
            .collect();
        out.push_str(&format!(
            "would look at {} run id(s) without a launcher{}\n",
            stale.len(),
            if stale.is_empty() { "" } else { ":" }
        ));
        for line in stale {
            out.push_str(&format!("{line}\n"));
        }
    } else {
        let removed = bus::remove_stale_runs()?;
        let mut files = 0;
        for (id, report) in &removed {
            files += report.files_removed.len();
            if report.alive_nodes > 0 {
                out.push_str(&format!(
                    "  {id}: kept ({} node(s) of it still alive, without a launcher)\n",
                    report.alive_nodes
                ));
            } else if !report.files_removed.is_empty() {
                out.push_str(&format!(
                    "  {id}: removed {} file(s)\n",
                    report.files_removed.len()
                ));
            }
        }
        out.push_str(&format!(
            "removed {files} file(s) of {} dead run(s)\n",
            removed
                .iter()
                .filter(|(_, r)| !r.files_removed.is_empty())
                .count()
        ));
    }
    out.push_str(&format!("{} live run(s)\n", live.len()));
    for (id, holder) in &live {
        out.push_str(&format!("  {id}: {holder}\n"));
    }
    print_stdout(&out)?;
    Ok(ExitCode::SUCCESS)
}
