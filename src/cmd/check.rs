//! `bikeloop check FILE...`: every check `bikeloop run` makes before it starts
//! ([`runtime::preflight`]), on each file; every file is reported.

use std::process::ExitCode;

use anyhow::Context;

use crate::cli::CheckArgs;
use crate::exit;
use runtime::preflight::{Preflight, RunMode, preflight};
use runtime::scenario::Scenario;

/// Runs `bikeloop check`. Exit 2 if any file is bad; every file is reported.
pub fn run(args: &CheckArgs) -> anyhow::Result<ExitCode> {
    let mut n_bad = 0usize;
    for path in &args.scenarios {
        match check_one(path) {
            Ok((scenario, preflight)) => {
                println!(
                    "ok: {} (scenario `{}`: {} segments, {:.3} m)",
                    path.display(),
                    scenario.name,
                    preflight.segments,
                    preflight.length_m
                );
                for warning in scenario.warnings() {
                    eprintln!("warning: {}: {warning}", path.display());
                }
            }
            Err(err) => {
                n_bad += 1;
                eprintln!("error: {err:#}");
            }
        }
    }
    if n_bad == 0 {
        Ok(ExitCode::SUCCESS)
    } else {
        eprintln!(
            "{n_bad} of {} scenario file(s) failed the check",
            args.scenarios.len()
        );
        Ok(ExitCode::from(exit::BAD_INPUT))
    }
}

/// Loads `path` and runs the checks of a (multi-process, the default) run on it.
fn check_one(path: &std::path::Path) -> anyhow::Result<(Scenario, Preflight)> {
    let (scenario, _) = Scenario::load_or_seed(Some(path))?;
    let preflight =
        preflight(&scenario, RunMode::MultiProcess).with_context(|| path.display().to_string())?;
    Ok((scenario, preflight))
}
