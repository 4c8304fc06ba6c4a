//! `bikeloop scenario print [NAME]` and `bikeloop scenario list`: the shipped scenarios (the
//! gallery of `scenarios/`), embedded in the binary so that they work without a checkout.
//! `print` writes one byte for byte; `list` names them all with what each exercises (the
//! first sentence of its opening comment) and its size.

use std::fmt::Write as _;
use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context;
use serde::Serialize;

use crate::cli::{Format, ScenarioAction, ScenarioArgs};
use crate::output::print_stdout;
use runtime::scenario::{SEED_SCENARIO_TOML, Scenario, Source};

/// Every shipped scenario, by the name in its file (`scenarios/NAME.toml`), the seed first.
/// A system test checks that this is every file in `scenarios/`.
pub const GALLERY: [(&str, &str); 7] = [
    ("seed", SEED_SCENARIO_TOML),
    ("slip-wp1", include_str!("../../scenarios/slip-wp1.toml")),
    ("warehouse", include_str!("../../scenarios/warehouse.toml")),
    ("sparse", include_str!("../../scenarios/sparse.toml")),
    ("long-loop", include_str!("../../scenarios/long-loop.toml")),
    ("grip", include_str!("../../scenarios/grip.toml")),
    (
        "dense-grid",
        include_str!("../../scenarios/dense-grid.toml"),
    ),
];

/// Runs `bikeloop scenario ...`.
pub fn run(args: &ScenarioArgs) -> anyhow::Result<ExitCode> {
    match &args.action {
        ScenarioAction::Print { name } => print_stdout(text_of(name)?)?,
        ScenarioAction::List { format } => {
            let entries = GALLERY
                .iter()
                .map(|(name, text)| Entry::new(name, text))
                .collect::<anyhow::Result<Vec<_>>>()?;
            match format {
                Format::Json => print_stdout(&(serde_json::to_string_pretty(&entries)? + "\n"))?,
                Format::Table => print_stdout(&table(&entries))?,
            }
        }
    }
    Ok(ExitCode::SUCCESS)
}

/// The text of the shipped scenario `name`; bad input naming the choices otherwise.
fn text_of(name: &str) -> anyhow::Result<&'static str> {
    GALLERY
        .iter()
        .find(|(known, _)| *known == name)
        .map(|(_, text)| *text)
        .with_context(|| {
            format!(
                "no shipped scenario is called {name:?}; the shipped ones are {} \
                 (`bikeloop scenario list` says what each is)",
                names()
            )
        })
}

fn names() -> String {
    GALLERY
        .iter()
        .map(|(name, _)| *name)
        .collect::<Vec<_>>()
        .join(", ")
}

/// One row of `scenario list` (and its JSON).
#[derive(Debug, Serialize)]
struct Entry {
    name: String,
    file: String,
    summary: String,
    waypoints: usize,
    path_length_m: f64,
    /// The path's length over the mission speed [s] (a run takes a little longer).
    path_time_s: f64,
    landmarks: usize,
    walls: usize,
    friction_patches: usize,
    faults: usize,
}

impl Entry {
    fn new(name: &str, text: &str) -> anyhow::Result<Self> {
        let file = format!("scenarios/{name}.toml");
        let source = Source::File(PathBuf::from(&file));
        let scenario = Scenario::from_toml(text, &source)?;
        let path = scenario
            .mission_path()
            .with_context(|| format!("planning {file}"))?;
        Ok(Self {
            name: name.to_owned(),
            summary: summary(text),
            waypoints: scenario.mission.waypoints.len(),
            path_length_m: path.length_m(),
            path_time_s: path.length_m() / scenario.mission.speed,
            landmarks: scenario.sim.landmarks.len(),
            walls: scenario.sim.walls.len(),
            friction_patches: scenario.sim.friction.patches.len(),
            faults: scenario.faults.faults.len(),
            file,
        })
    }
}

/// The first sentence of the file's opening comment.
fn summary(text: &str) -> String {
    let mut paragraph = String::new();
    for line in text.lines() {
        let Some(comment) = line.strip_prefix('#') else {
            break;
        };
        let comment = comment.trim();
        if comment.is_empty() {
            break;
        }
        if !paragraph.is_empty() {
            paragraph.push(' ');
        }
        paragraph.push_str(comment);
    }
    match paragraph.find(". ") {
        Some(end) => paragraph[..=end].to_owned(),
        None => paragraph,
    }
}

fn table(entries: &[Entry]) -> String {
    let mut out = String::from(
        "The shipped scenarios (scenarios/ in the repository). Write one to edit with\n\
         `bikeloop scenario print NAME > NAME.toml`; `bikeloop plan NAME.toml --svg NAME.svg` draws it.\n\n",
    );
    let _ = writeln!(
        out,
        "{:<11} {:>9} {:>9} {:>7} {:>6} {:>6} {:>8} {:>7}",
        "name", "waypoints", "path [m]", "~ [s]", "posts", "walls", "patches", "faults"
    );
    for e in entries {
        let _ = writeln!(
            out,
            "{:<11} {:>9} {:>9.1} {:>7.0} {:>6} {:>6} {:>8} {:>7}\n            {}",
            e.name,
            e.waypoints,
            e.path_length_m,
            e.path_time_s,
            e.landmarks,
            e.walls,
            e.friction_patches,
            e.faults,
            e.summary
        );
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_shipped_scenario_parses_under_its_own_name_and_says_what_it_is() {
        for (name, text) in GALLERY {
            let entry = Entry::new(name, text).unwrap_or_else(|e| panic!("{name}: {e:#}"));
            let scenario = Scenario::from_toml(text, &Source::BuiltIn).expect("parses");
            assert_eq!(
                scenario.name, name,
                "the file's name must be its gallery name"
            );
            assert!(entry.summary.ends_with('.'), "{name}: {:?}", entry.summary);
            assert!(entry.summary.len() > 30, "{name}: {:?}", entry.summary);
        }
    }

    #[test]
    fn the_summary_is_the_first_sentence_of_the_opening_comment() {
        let text = "# Title: one thing. And more\n# on the next line.\n#\n# Later.\nname = \"x\"\n";
        assert_eq!(summary(text), "Title: one thing.");
        assert_eq!(
            summary("# Just this\n# and that\nname = 1\n"),
            "Just this and that"
        );
    }

    #[test]
    fn an_unknown_name_is_refused_naming_the_choices() {
        let error = text_of("warehous").expect_err("unknown").to_string();
        assert!(error.contains("\"warehous\""), "{error}");
        assert!(error.contains("seed, slip-wp1, warehouse"), "{error}");
        assert_eq!(text_of("seed").expect("known"), SEED_SCENARIO_TOML);
    }
}
