//! `bikeloop faults`: every fault kind with its group, parameters and an example, from the
//! `faults` crate's catalogue (the parsers read the same table, so this list cannot drift).

use std::fmt::Write as _;
use std::process::ExitCode;

use serde::Serialize;

use crate::cli::{FaultsArgs, Format};
use crate::output::print_stdout;

/// Runs `bikeloop faults`.
pub fn run(args: &FaultsArgs) -> anyhow::Result<ExitCode> {
    let catalogue = faults::catalogue();
    match args.format {
        Format::Json => {
            let kinds: Vec<KindJson> = catalogue.iter().map(KindJson::from).collect();
            print_stdout(&(serde_json::to_string_pretty(&kinds)? + "\n"))?;
        }
        Format::Table => print_stdout(&table(catalogue))?,
    }
    Ok(ExitCode::SUCCESS)
}

fn table(catalogue: &[faults::KindInfo]) -> String {
    let mut out = String::new();
    let _ = writeln!(
        out,
        "Fault kinds. In a scenario: [[faults]] with kind, start_s, end_s and the parameters;\n\
         on the command line: bikeloop run --fault KIND@START..END[:k=v,...] (times in sim seconds).\n\
         Instantaneous kinds take KIND@AT. Parameters with a default may be left out."
    );
    let mut group = "";
    for kind in catalogue {
        if kind.group.name() != group {
            group = kind.group.name();
            let _ = writeln!(out, "\n{group}:");
        }
        let when = if kind.instantaneous {
            " (instantaneous)"
        } else {
            ""
        };
        let _ = writeln!(out, "  {}{when}: {}", kind.name, kind.summary);
        for p in kind.params {
            let unit = if p.unit.is_empty() || p.unit == "-" {
                String::new()
            } else {
                format!(" [{}]", p.unit)
            };
            let default = p
                .default
                .map_or_else(|| "required".to_owned(), |d| format!("default {d}"));
            let _ = writeln!(out, "      {}{unit}, {default}: {}", p.name, p.help);
        }
        let _ = writeln!(out, "      e.g. --fault {}", kind.example_spec);
    }
    let _ = writeln!(
        out,
        "\nProcess faults (kill, hang) need a multi-process run. Everything is checked before the run starts."
    );
    out
}

#[derive(Serialize)]
struct KindJson {
    name: &'static str,
    group: &'static str,
    instantaneous: bool,
    summary: &'static str,
    params: Vec<ParamJson>,
    example: &'static str,
}

#[derive(Serialize)]
struct ParamJson {
    name: &'static str,
    unit: &'static str,
    default: Option<&'static str>,
    help: &'static str,
}

impl From<&faults::KindInfo> for KindJson {
    fn from(k: &faults::KindInfo) -> Self {
        Self {
            name: k.name,
            group: k.group.name(),
            instantaneous: k.instantaneous,
            summary: k.summary,
            params: k
                .params
                .iter()
                .map(|p| ParamJson {
                    name: p.name,
                    unit: p.unit,
                    default: p.default,
                    help: p.help,
                })
                .collect(),
            example: k.example_spec,
        }
    }
}
