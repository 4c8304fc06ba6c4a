//! `bikeloop bus schema`: the node protocol as data (`shell::contract`), for outside
//! programs and for docs/protocol.md.

use std::process::ExitCode;

use crate::cli::{BusAction, BusArgs, SchemaFormat};
use crate::output::print_stdout;

/// Runs `bikeloop bus`.
pub fn run(args: &BusArgs) -> anyhow::Result<ExitCode> {
    match args.action {
        BusAction::Schema { format } => {
            let contract = shell::contract::contract();
            let text = match format {
                SchemaFormat::Json => format!("{}\n", serde_json::to_string_pretty(&contract)?),
                SchemaFormat::Markdown => contract.markdown(),
            };
            print_stdout(&text)?;
        }
    }
    Ok(ExitCode::SUCCESS)
}
