//! `bikeloop scenario print`: the built-in seed scenario, byte for byte.

use std::io::Write;
use std::process::ExitCode;

use anyhow::Context;

use crate::cli::{ScenarioAction, ScenarioArgs};
use crate::scenario::SEED_SCENARIO_TOML;

/// Runs `bikeloop scenario ...`.
pub fn run(args: &ScenarioArgs) -> anyhow::Result<ExitCode> {
    match args.action {
        ScenarioAction::Print => {
            std::io::stdout()
                .write_all(SEED_SCENARIO_TOML.as_bytes())
                .context("writing the scenario to stdout")?;
        }
    }
    Ok(ExitCode::SUCCESS)
}
