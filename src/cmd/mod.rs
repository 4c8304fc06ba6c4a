//! One module per subcommand; each exposes `run(&Args) -> anyhow::Result<ExitCode>`.

pub mod bench;
pub mod bus;
pub mod check;
pub mod clean;
pub mod compare;
pub mod faults;
pub mod node;
pub mod plan;
pub mod replay;
pub mod run;
pub mod scenario;
pub mod sweep;
pub mod tune;
