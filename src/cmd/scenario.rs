//! `bikeloop scenario print`: the built-in seed scenario, byte for byte.

use std::process::ExitCode;

use crate::cli::{ScenarioAction, ScenarioArgs};
use crate::output::print_stdout;
use runtime::scenario::SEED_SCENARIO_TOML;

/// Runs `bikeloop scenario ...`.
pub fn run(args: &ScenarioArgs) -> anyhow::Result<ExitCode> {
    match args.action {
        ScenarioAction::Print => {
            print_stdout(SEED_SCENARIO_TOML)?;
        }
    }
    Ok(ExitCode::SUCCESS)
}
