//! The `bikeloop` command line: parse, dispatch one subcommand, map errors to exit codes.
//!
//! Glue only. Algorithms live in the member crates; this binary reads files, calls the
//! cores and reports. Exit codes: 0 success, 1 mission failed, 2 bad input (scenario,
//! dataset, flags), 3 a node died (multi-process runs, later).

mod cli;
mod cmd;
mod exit;
mod scenario;

use std::process::ExitCode;

use clap::Parser;

fn main() -> ExitCode {
    let cli = cli::Cli::parse();
    match run(cli) {
        Ok(code) => code,
        Err(err) => {
            eprintln!("error: {err:#}");
            exit::classify(&err)
        }
    }
}

fn run(cli: cli::Cli) -> anyhow::Result<ExitCode> {
    match cli.command {
        cli::Command::Plan(args) => cmd::plan::run(&args),
        cli::Command::Check(args) => cmd::check::run(&args),
        cli::Command::Scenario(args) => cmd::scenario::run(&args),
        cli::Command::Replay(args) => cmd::replay::run(&args),
    }
}
