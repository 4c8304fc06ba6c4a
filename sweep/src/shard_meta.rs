//! [`ShardMeta`]: `shard.json`, what a sweep or shard folder says about the sweep its rows
//! belong to, and the fingerprints that tell two sweeps apart.
//!
//! It holds everything the merge needs to rebuild the plan (the base scenario's text, the
//! `--set` flags, the seeds) and three fingerprints: of the grid (the keys, their values as
//! typed, the seeds), of the scenario (its TOML tree written out canonically: keys sorted,
//! so comments, blank lines and key order do not count) and of the three together with the
//! bikeloop version. Rows of two folders may be merged, and a folder resumed, only when the
//! fingerprints agree; the message says which part differs. The hash is 64-bit FNV-1a: it
//! tells honest sweeps apart, it is not a defence against forged files.
//!
//! ```json
//! {"format": 1, "bikeloop_version": "0.1.0", "fingerprint": "3f0c9a1e5b7d2264",
//!  "grid_fingerprint": "...", "scenario_fingerprint": "...", "shard": {"index": 1, "count": 4},
//!  "runs_in_grid": 40, "runs_in_shard": 10, "scenario_name": "seed", "source": "...",
//!  "sets": ["controller.gain=2,4"], "seeds": [0, 20], "plot_x": null, "scenario_toml": "..."}
//! ```
//!
//! No IO: the shell reads and writes the file.

use serde::{Deserialize, Serialize};

use super::SweepError;
use super::plan::{SeedRange, SweepPlan};
use super::set_arg::SetArg;
use super::shard::Shard;
use runtime::scenario::Source;

/// The file's name in a sweep or shard folder.
pub const SHARD_FILE: &str = "shard.json";

/// The layout version of `shard.json` and `rows.jsonl`.
pub const FORMAT: u32 = 1;

/// What a sweep is made of, as given on the command line: enough to build its plan again.
#[derive(Debug, Clone)]
pub struct SweepInputs {
    /// The base scenario's TOML text.
    pub scenario_toml: String,
    /// Where it came from (for messages).
    pub source: Source,
    /// The `--set` flags as typed.
    pub sets: Vec<String>,
    /// `--seeds`.
    pub seeds: SeedRange,
    /// `--plot-x`.
    pub plot_x: Option<String>,
    /// The `--node ROLE=COMMAND` flags as typed: a role given more than once is an axis of
    /// the grid (`nodes.ROLE`), after the `--set` keys.
    pub nodes: Vec<String>,
    /// The folder the `--node` commands run in (the sweep's working folder).
    pub nodes_cwd: std::path::PathBuf,
}

impl SweepInputs {
    /// Parses the flags and builds and validates every scenario of the sweep.
    pub fn plan(&self) -> Result<SweepPlan, SweepError> {
        let mut sets = self
            .sets
            .iter()
            .map(|arg| SetArg::parse(arg))
            .collect::<Result<Vec<_>, _>>()?;
        sets.extend(node_axes(&self.nodes, &self.nodes_cwd)?);
        SweepPlan::new(&self.scenario_toml, &self.source, &sets, &self.seeds)
    }
}

/// The `--node` flags as grid axes: one `nodes.ROLE` key per role, in the order the roles
/// first appear, with the implementations in the order given (named `builtin` or by their
/// command line in labels and `sweep.csv`).
fn node_axes(flags: &[String], cwd: &std::path::Path) -> Result<Vec<SetArg>, SweepError> {
    use runtime::outside_nodes::NodeChoice;
    let mut axes: Vec<SetArg> = Vec::new();
    for flag in flags {
        let (role, choice) =
            NodeChoice::parse(flag, cwd).map_err(|message| SweepError::SetSyntax {
                arg: format!("--node {flag}"),
                message,
            })?;
        let key = format!("nodes.{}", role.name());
        let value = super::set_arg::SetValue {
            text: choice.label(),
            value: choice.to_toml(),
        };
        match axes.iter_mut().find(|axis| axis.key == key) {
            Some(axis) if axis.values.iter().any(|v| v.text == value.text) => {
                return Err(SweepError::SetSyntax {
                    arg: format!("--node {flag}"),
                    message: "this implementation is given twice".to_owned(),
                });
            }
            Some(axis) => axis.values.push(value),
            None => axes.push(SetArg {
                key,
                values: vec![value],
            }),
        }
    }
    Ok(axes)
}

/// `shard.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ShardMeta {
    /// [`FORMAT`].
    pub format: u32,
    /// The bikeloop that wrote it.
    pub bikeloop_version: String,
    /// Of the grid, the scenario and the version together.
    pub fingerprint: String,
    /// Of the keys, their values and the seeds.
    pub grid_fingerprint: String,
    /// Of the base scenario's TOML tree.
    pub scenario_fingerprint: String,
    /// Which slice this folder holds (0/1: the whole grid).
    pub shard: Shard,
    /// Runs in the whole grid.
    pub runs_in_grid: usize,
    /// Runs in this shard.
    pub runs_in_shard: usize,
    /// The scenario's name.
    pub scenario_name: String,
    /// Where the scenario came from (a path or the built-in seed).
    pub source: String,
    /// The `--set` flags.
    pub sets: Vec<String>,
    /// `--seeds` as `[A, B)`.
    pub seeds: [u64; 2],
    /// `--plot-x`.
    pub plot_x: Option<String>,
    /// The `--node` flags.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub nodes: Vec<String>,
    /// The base scenario's text.
    pub scenario_toml: String,
}

/// The parts of two sweeps' fingerprints that differ.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Mismatch {
    /// `the grid differs (...)`, `the scenario differs (...)`, `the bikeloop version differs
    /// (...)`, in that order, each with the two values.
    pub parts: Vec<String>,
}

impl std::fmt::Display for Mismatch {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.parts.join("; "))
    }
}

impl ShardMeta {
    /// The metadata of `shard` of the sweep `inputs` (whose plan is `plan`), written by
    /// bikeloop `version`.
    pub fn new(inputs: &SweepInputs, plan: &SweepPlan, shard: Shard, version: &str) -> ShardMeta {
        let grid = grid_fingerprint(plan);
        let scenario = scenario_fingerprint(&inputs.scenario_toml);
        ShardMeta {
            format: FORMAT,
            bikeloop_version: version.to_owned(),
            fingerprint: hex(fnv1a(
                format!("bikeloop {version}\0grid {grid}\0scenario {scenario}").as_bytes(),
            )),
            grid_fingerprint: grid,
            scenario_fingerprint: scenario,
            shard,
            runs_in_grid: plan.run_count(),
            runs_in_shard: shard.len_of(plan.run_count()),
            scenario_name: plan
                .settings
                .first()
                .map_or_else(|| "scenario".to_owned(), |s| s.scenario.name.clone()),
            source: inputs.source.to_string(),
            sets: inputs.sets.clone(),
            seeds: [inputs.seeds.0.start, inputs.seeds.0.end],
            plot_x: inputs.plot_x.clone(),
            nodes: inputs.nodes.clone(),
            scenario_toml: inputs.scenario_toml.clone(),
        }
    }

    /// The sweep's inputs, to build its plan again (`source` is the path the scenario was
    /// read from, for messages).
    pub fn inputs(&self) -> SweepInputs {
        SweepInputs {
            scenario_toml: self.scenario_toml.clone(),
            source: if self.source == Source::BuiltIn.to_string() {
                Source::BuiltIn
            } else {
                Source::File(self.source.clone().into())
            },
            sets: self.sets.clone(),
            seeds: SeedRange(self.seeds[0]..self.seeds[1]),
            plot_x: self.plot_x.clone(),
            nodes: self.nodes.clone(),
            // Merging rebuilds the plan only to check and label rows: it starts no node.
            nodes_cwd: std::path::PathBuf::from("."),
        }
    }

    /// `Ok` when `other` is a slice of the same sweep (same fingerprint), else the parts
    /// that differ.
    pub fn same_sweep(&self, other: &ShardMeta) -> Result<(), Mismatch> {
        let mut parts = Vec::new();
        if self.grid_fingerprint != other.grid_fingerprint {
            parts.push(format!(
                "the grid differs ({} vs {})",
                grid_text(self),
                grid_text(other)
            ));
        }
        if self.scenario_fingerprint != other.scenario_fingerprint {
            parts.push(format!(
                "the scenario differs ({}, fingerprint {} vs {}, fingerprint {})",
                self.source, self.scenario_fingerprint, other.source, other.scenario_fingerprint
            ));
        }
        if self.bikeloop_version != other.bikeloop_version {
            parts.push(format!(
                "the bikeloop version differs ({} vs {})",
                self.bikeloop_version, other.bikeloop_version
            ));
        }
        if parts.is_empty() && self.fingerprint != other.fingerprint {
            parts.push(format!(
                "the fingerprint differs ({} vs {})",
                self.fingerprint, other.fingerprint
            ));
        }
        if parts.is_empty() {
            Ok(())
        } else {
            Err(Mismatch { parts })
        }
    }
}

fn grid_text(meta: &ShardMeta) -> String {
    let mut parts: Vec<String> = meta.sets.iter().map(|s| format!("--set {s}")).collect();
    parts.push(format!("--seeds {}..{}", meta.seeds[0], meta.seeds[1]));
    parts.join(" ")
}

/// The grid's fingerprint: the keys in flag order, every setting's values as typed (the
/// cartesian product, so the lists in order), and the seeds.
pub fn grid_fingerprint(plan: &SweepPlan) -> String {
    let mut text = format!("keys {}\0", plan.keys.join("\u{1f}"));
    for setting in &plan.settings {
        let values: Vec<&str> = setting.values.iter().map(|v| v.text.as_str()).collect();
        text.push_str(&values.join("\u{1f}"));
        text.push('\0');
    }
    text.push_str(&format!(
        "seeds {:?} x {}",
        plan.seeds.first(),
        plan.seeds.len()
    ));
    hex(fnv1a(text.as_bytes()))
}

/// The scenario's fingerprint: its TOML tree written out with sorted keys (text that does
/// not parse is fingerprinted as it is).
pub fn scenario_fingerprint(toml_text: &str) -> String {
    let canonical = match toml::from_str::<toml::Table>(toml_text) {
        Ok(table) => {
            let mut out = String::new();
            canonical_value(&toml::Value::Table(table), &mut out);
            out
        }
        Err(_) => toml_text.to_owned(),
    };
    hex(fnv1a(canonical.as_bytes()))
}

/// A TOML value as text with a type tag per value and tables' keys sorted.
fn canonical_value(value: &toml::Value, out: &mut String) {
    match value {
        toml::Value::String(s) => out.push_str(&format!("s{s:?}")),
        toml::Value::Integer(i) => out.push_str(&format!("i{i}")),
        toml::Value::Float(x) => out.push_str(&format!("f{:016x}", x.to_bits())),
        toml::Value::Boolean(b) => out.push_str(&format!("b{b}")),
        toml::Value::Datetime(d) => out.push_str(&format!("d{d}")),
        toml::Value::Array(items) => {
            out.push('[');
            for item in items {
                canonical_value(item, out);
                out.push(',');
            }
            out.push(']');
        }
        toml::Value::Table(table) => {
            let mut keys: Vec<&String> = table.keys().collect();
            keys.sort();
            out.push('{');
            for key in keys {
                out.push_str(&format!("{key:?}="));
                canonical_value(&table[key], out);
                out.push(',');
            }
            out.push('}');
        }
    }
}

/// 64-bit FNV-1a.
fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |hash, &byte| {
        (hash ^ u64::from(byte)).wrapping_mul(0x0000_0100_0000_01b3)
    })
}

fn hex(hash: u64) -> String {
    format!("{hash:016x}")
}

#[cfg(test)]
mod tests {
    use super::*;
    use runtime::scenario::SEED_SCENARIO_TOML;

    fn inputs(sets: &[&str], seeds: &str, toml: &str) -> SweepInputs {
        SweepInputs {
            scenario_toml: toml.to_owned(),
            source: Source::BuiltIn,
            sets: sets.iter().map(|s| (*s).to_owned()).collect(),
            seeds: SeedRange::parse(seeds).expect("seeds"),
            plot_x: None,
            nodes: Vec::new(),
            nodes_cwd: std::path::PathBuf::new(),
        }
    }

    #[test]
    fn each_role_given_more_than_once_is_an_axis_named_by_its_command_lines() {
        let mut sweep = inputs(&["controller.gain=1,2"], "0..2", SEED_SCENARIO_TOML);
        sweep.nodes = vec![
            "controller=builtin".to_owned(),
            "controller=python3 'my c.py'".to_owned(),
            "estimator=python3 e.py".to_owned(),
        ];
        sweep.nodes_cwd = "/work".into();
        let plan = sweep.plan().expect("plan");
        assert_eq!(
            plan.keys,
            ["controller.gain", "nodes.controller", "nodes.estimator"]
        );
        assert_eq!(plan.settings.len(), 2 * 2);
        let labels: Vec<&str> = plan
            .settings
            .iter()
            .map(|s| s.values[1].text.as_str())
            .collect();
        assert_eq!(
            labels,
            [
                "builtin",
                "python3 'my c.py'",
                "builtin",
                "python3 'my c.py'"
            ]
        );
        let program = plan.settings[1]
            .scenario
            .nodes
            .controller
            .as_ref()
            .expect("program");
        assert_eq!(program.command, ["python3", "my c.py"]);
        assert_eq!(program.cwd.as_deref(), Some(std::path::Path::new("/work")));
        assert_eq!(plan.settings[0].scenario.nodes.controller, None);
        // The grid's fingerprint names the commands, not the folder they run in.
        let mut elsewhere = sweep.clone();
        elsewhere.nodes_cwd = "/other".into();
        assert_eq!(
            meta(&sweep, "v").grid_fingerprint,
            meta(&elsewhere, "v").grid_fingerprint
        );
        sweep.nodes.push("controller=builtin".to_owned());
        assert!(sweep.plan().is_err(), "an implementation given twice");
    }

    fn meta(inputs: &SweepInputs, version: &str) -> ShardMeta {
        ShardMeta::new(inputs, &inputs.plan().expect("plan"), Shard::WHOLE, version)
    }

    #[test]
    fn fnv1a_matches_the_reference_vectors() {
        assert_eq!(fnv1a(b""), 0xcbf2_9ce4_8422_2325);
        assert_eq!(fnv1a(b"a"), 0xaf63_dc4c_8601_ec8c);
        assert_eq!(fnv1a(b"foobar"), 0x8594_4171_f739_67e8);
    }

    #[test]
    fn the_same_sweep_has_the_same_fingerprint_and_each_difference_is_named() {
        let base = inputs(&["controller.gain=1,2"], "0..4", SEED_SCENARIO_TOML);
        let a = meta(&base, "0.1.0");
        assert_eq!(a.same_sweep(&meta(&base, "0.1.0")), Ok(()));
        // Spacing in the flag and comments in the scenario do not count.
        let respelled = inputs(
            &["controller.gain= 1, 2"],
            "0..4",
            &format!("# a comment\n{SEED_SCENARIO_TOML}\n\n"),
        );
        assert_eq!(a.same_sweep(&meta(&respelled, "0.1.0")), Ok(()));

        let seeds = meta(
            &inputs(&["controller.gain=1,2"], "0..5", SEED_SCENARIO_TOML),
            "0.1.0",
        );
        let values = meta(
            &inputs(&["controller.gain=1,4"], "0..4", SEED_SCENARIO_TOML),
            "0.1.0",
        );
        let scenario_text = SEED_SCENARIO_TOML.replacen("speed = 5.0 #", "speed = 4.0 #", 1);
        assert_ne!(scenario_text, SEED_SCENARIO_TOML);
        let scenario = meta(
            &inputs(&["controller.gain=1,2"], "0..4", &scenario_text),
            "0.1.0",
        );
        let version = meta(&base, "0.2.0");
        for (other, part) in [
            (&seeds, "the grid"),
            (&values, "the grid"),
            (&scenario, "the scenario"),
            (&version, "the bikeloop version"),
        ] {
            assert_ne!(a.fingerprint, other.fingerprint, "{part}");
            let mismatch = a.same_sweep(other).expect_err(part);
            assert_eq!(mismatch.parts.len(), 1, "{mismatch}");
            assert!(mismatch.parts[0].starts_with(part), "{mismatch}");
        }
        assert!(
            a.same_sweep(&seeds)
                .expect_err("seeds")
                .to_string()
                .contains("--set controller.gain=1,2 --seeds 0..4 vs --set controller.gain=1,2 --seeds 0..5")
        );
    }

    #[test]
    fn the_inputs_round_trip_through_the_file() {
        let base = inputs(
            &["controller.gain=1,2", "controller.law=carrot,nlgl"],
            "3..6",
            SEED_SCENARIO_TOML,
        );
        let a = meta(&base, "0.1.0");
        let text = serde_json::to_string_pretty(&a).expect("json");
        let back: ShardMeta = serde_json::from_str(&text).expect("parse");
        assert_eq!(back, a);
        let again = back.inputs();
        assert_eq!(
            (
                &again.scenario_toml,
                &again.sets,
                &again.seeds,
                &again.plot_x
            ),
            (&base.scenario_toml, &base.sets, &base.seeds, &base.plot_x)
        );
        assert!(matches!(again.source, Source::BuiltIn));
        assert_eq!((a.runs_in_grid, a.runs_in_shard), (12, 12));
        let plan = back.inputs().plan().expect("plan");
        assert_eq!(plan.run_count(), 12);
        assert_eq!(grid_fingerprint(&plan), a.grid_fingerprint);
    }
}
