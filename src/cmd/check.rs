//! `bikeloop check FILE...`: parse, validate and plan each scenario; report every file.

use std::process::ExitCode;

use crate::cli::CheckArgs;
use crate::exit;
use runtime::scenario::Scenario;

/// Runs `bikeloop check`. Exit 2 if any file is bad; every file is reported.
pub fn run(args: &CheckArgs) -> anyhow::Result<ExitCode> {
    let mut n_bad = 0usize;
    for path in &args.scenarios {
        match Scenario::load_or_seed(Some(path)) {
            Ok((scenario, _)) => {
                match planner::MissionPlan::plan(&scenario.mission, &scenario.planner) {
                    Ok(plan) => {
                        println!(
                            "ok: {} (scenario `{}`: {} legs, {:.3} m)",
                            path.display(),
                            scenario.name,
                            plan.legs.len(),
                            plan.total_length_m()
                        );
                        for warning in scenario.warnings() {
                            eprintln!("warning: {}: {warning}", path.display());
                        }
                    }
                    Err(err) => {
                        n_bad += 1;
                        eprintln!(
                            "error: {}: the mission cannot be planned: {err}",
                            path.display()
                        );
                    }
                }
            }
            Err(err) => {
                n_bad += 1;
                eprintln!("error: {err}");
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
