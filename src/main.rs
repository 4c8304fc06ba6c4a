//! The `bikeloop` command line: parse, dispatch one subcommand, map errors to exit codes.
//!
//! Glue only. Algorithms live in the member crates; this binary reads files, calls the
//! cores and reports. Exit codes are listed in `exit.rs`.

mod cli;
mod cmd;
mod exit;
mod interrupt;
mod launch;
mod output;

use std::process::ExitCode;

use clap::Parser;

fn main() -> ExitCode {
    let cli = cli::Cli::parse();
    init_logging();
    match run(cli) {
        Ok(code) => code,
        Err(err) => {
            eprintln!("error: {err:#}");
            exit::classify(&err)
        }
    }
}

/// Diagnostics go through `tracing` to stderr: warnings by default, `RUST_LOG=info` for the
/// lifecycle (start, re-plans, stop), `RUST_LOG=trace` for every tick. What the user asked
/// for (summaries, tables) goes to stdout; errors and warnings about their input are plain
/// `error:`/`warning:` lines.
fn init_logging() {
    let filter = tracing_subscriber::EnvFilter::try_from_default_env()
        .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("warn"));
    let _ = tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr)
        .with_target(false)
        .with_ansi(std::io::IsTerminal::is_terminal(&std::io::stderr()))
        .without_time()
        .try_init();
}

fn run(cli: cli::Cli) -> anyhow::Result<ExitCode> {
    match cli.command {
        cli::Command::Run(args) => cmd::run::run(&args),
        cli::Command::Plan(args) => cmd::plan::run(&args),
        cli::Command::Node(args) => cmd::node::run(&args),
        cli::Command::Bench(args) => cmd::bench::run(&args),
        cli::Command::BenchRelay(args) => cmd::bench::relay(&args),
        cli::Command::Check(args) => cmd::check::run(&args),
        cli::Command::Scenario(args) => cmd::scenario::run(&args),
        cli::Command::Replay(args) => cmd::replay::run(&args),
        cli::Command::Sweep(args) => cmd::sweep::run(&args),
        cli::Command::Tune(args) => cmd::tune::run(&args),
        cli::Command::Faults(args) => cmd::faults::run(&args),
        cli::Command::Bus(args) => cmd::bus::run(&args),
        cli::Command::Clean(args) => cmd::clean::run(&args),
        cli::Command::Compare(args) => cmd::compare::run(&args),
    }
}
