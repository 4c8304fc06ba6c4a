//! `[nodes.<role>]`: a program of your own that the launcher starts in a built-in node's
//! place ([`NodesConfig`], [`NodeCommand`]), and `--node ROLE=COMMAND` on the command
//! line ([`NodeChoice`]).
//!
//! ```toml
//! [nodes.controller]
//! command = ["python3", "stanley.py", "--gain", "2.5"]   # run in `cwd`
//! cwd = "."                   # default: the scenario file's folder
//! env = { STANLEY_LOG = "1" } # added to the environment the launcher gives it
//!
//! [nodes]
//! estimator = "builtin"       # the built-in node (the same as no entry)
//! ```
//!
//! The launcher starts the program with the run's environment (`BIKELOOP_RUN_ID`, ...:
//! `docs/protocol.md`) in `cwd`, so paths in `command` are relative to the scenario file
//! unless `cwd` says otherwise. This file only reads, resolves and checks the section; it
//! starts nothing (the launcher does, in `src/launch/`).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

/// The roles a program of your own can take: every role but the sim.
pub const REPLACEABLE: [faults::Node; 3] = [
    faults::Node::Estimator,
    faults::Node::Planner,
    faults::Node::Controller,
];

/// `[nodes]`: which roles programs of your own take.
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NodesConfig {
    /// `[nodes.estimator]`: your estimator (`"builtin"` or absent: the built-in one).
    #[serde(
        default,
        skip_serializing_if = "Option::is_none",
        deserialize_with = "program_or_builtin"
    )]
    pub estimator: Option<NodeCommand>,
    /// `[nodes.planner]`: your planner.
    #[serde(
        default,
        skip_serializing_if = "Option::is_none",
        deserialize_with = "program_or_builtin"
    )]
    pub planner: Option<NodeCommand>,
    /// `[nodes.controller]`: your controller.
    #[serde(
        default,
        skip_serializing_if = "Option::is_none",
        deserialize_with = "program_or_builtin"
    )]
    pub controller: Option<NodeCommand>,
}

/// A role's entry: a `[nodes.ROLE]` table, or the word `"builtin"`.
fn program_or_builtin<'de, D: serde::Deserializer<'de>>(
    deserializer: D,
) -> Result<Option<NodeCommand>, D::Error> {
    #[derive(Deserialize)]
    #[serde(untagged)]
    enum Entry {
        Word(String),
        Program(NodeCommand),
    }
    match Entry::deserialize(deserializer).map_err(|_| {
        serde::de::Error::custom(format!(
            "expected \"{}\" or a table with `command` (and optionally `cwd`, `env`), e.g. \
             {{ command = [\"python3\", \"my_node.py\"] }}",
            NodeChoice::BUILTIN
        ))
    })? {
        Entry::Word(word) if word == NodeChoice::BUILTIN => Ok(None),
        Entry::Word(word) => Err(serde::de::Error::custom(format!(
            "{word:?}: expected \"{}\" or a table with `command`, e.g. {{ command = \
             [\"python3\", \"my_node.py\"] }}",
            NodeChoice::BUILTIN
        ))),
        Entry::Program(program) => Ok(Some(program)),
    }
}

/// One program of your own.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NodeCommand {
    /// The program and its arguments. A program without `/` is looked up on `PATH`; one
    /// with `/` is a path relative to `cwd`.
    pub command: Vec<String>,
    /// The folder the program starts in: relative to the scenario file's folder (or, for
    /// `--node`, to the current folder). Default: that folder.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cwd: Option<PathBuf>,
    /// Variables added to the program's environment (the run's own `BIKELOOP_*` ones win).
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub env: BTreeMap<String, String>,
}

/// What `--node ROLE=COMMAND` asks for.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum NodeChoice {
    /// `ROLE=builtin`: the built-in node, whatever the scenario says.
    Builtin,
    /// `ROLE=COMMAND`: this program (split like a shell would, no expansion).
    Program(NodeCommand),
}

impl NodeChoice {
    /// The word that names the built-in node in `--node ROLE=builtin`.
    pub const BUILTIN: &'static str = "builtin";

    /// Parses `ROLE=COMMAND` (`COMMAND` split like a POSIX shell: quotes, no expansion),
    /// with `cwd` the folder relative paths are in. The message names what is wrong.
    pub fn parse(text: &str, cwd: &Path) -> Result<(faults::Node, NodeChoice), String> {
        let Some((role, command)) = text.split_once('=') else {
            return Err(format!(
                "{text:?}: expected ROLE=COMMAND, e.g. controller='python3 stanley.py', or \
                 ROLE={}",
                Self::BUILTIN
            ));
        };
        let role = replaceable_role(role.trim())?;
        let command = command.trim();
        if command == Self::BUILTIN {
            return Ok((role, NodeChoice::Builtin));
        }
        let words = shlex::split(command)
            .ok_or_else(|| format!("{text:?}: unbalanced quotes in the command"))?;
        let program = NodeCommand {
            command: words,
            cwd: Some(cwd.to_path_buf()),
            env: BTreeMap::new(),
        };
        program.validate(role)?;
        Ok((role, NodeChoice::Program(program)))
    }

    /// How a sweep's CSV names this choice: `builtin`, or the command line.
    pub fn label(&self) -> String {
        match self {
            NodeChoice::Builtin => Self::BUILTIN.to_owned(),
            NodeChoice::Program(program) => program.display(),
        }
    }

    /// This choice as the value of a scenario's `nodes.ROLE` key (`"builtin"`, or the
    /// program's table).
    pub fn to_toml(&self) -> toml::Value {
        match self {
            NodeChoice::Builtin => toml::Value::String(Self::BUILTIN.to_owned()),
            NodeChoice::Program(program) => toml::Value::try_from(program)
                .unwrap_or_else(|_| toml::Value::String(program.display())),
        }
    }
}

/// The role named `name`, if a program of your own may take it.
pub fn replaceable_role(name: &str) -> Result<faults::Node, String> {
    match REPLACEABLE.into_iter().find(|r| r.name() == name) {
        Some(role) => Ok(role),
        None if name == faults::Node::Sim.name() => {
            Err("the sim cannot be replaced (it owns time and the truth)".to_owned())
        }
        None => Err(format!(
            "unknown role {name:?}: one of {}",
            REPLACEABLE.map(|r| r.name()).join(", ")
        )),
    }
}

impl NodesConfig {
    /// True when every role is the built-in one.
    pub fn is_empty(&self) -> bool {
        REPLACEABLE.iter().all(|role| self.get(*role).is_none())
    }

    /// The program that takes `role`, if any.
    pub fn get(&self, role: faults::Node) -> Option<&NodeCommand> {
        match role {
            faults::Node::Estimator => self.estimator.as_ref(),
            faults::Node::Planner => self.planner.as_ref(),
            faults::Node::Controller => self.controller.as_ref(),
            faults::Node::Sim => None,
        }
    }

    /// Sets (or, with `None`, clears) the program that takes `role` (not the sim).
    pub fn set(&mut self, role: faults::Node, program: Option<NodeCommand>) {
        match role {
            faults::Node::Estimator => self.estimator = program,
            faults::Node::Planner => self.planner = program,
            faults::Node::Controller => self.controller = program,
            faults::Node::Sim => {}
        }
    }

    /// Applies `--node` choices in order.
    pub fn apply(&mut self, choices: &[(faults::Node, NodeChoice)]) {
        for (role, choice) in choices {
            self.set(
                *role,
                match choice {
                    NodeChoice::Builtin => None,
                    NodeChoice::Program(program) => Some(program.clone()),
                },
            );
        }
    }

    /// Makes every `cwd` absolute: relative to `base` (the scenario file's folder), and
    /// `base` itself where none is given. The launcher's copy of the scenario then starts
    /// the same programs from wherever it is read.
    pub fn resolve(&mut self, base: &Path) {
        for program in [&mut self.estimator, &mut self.planner, &mut self.controller]
            .into_iter()
            .flatten()
        {
            program.cwd = Some(match &program.cwd {
                Some(cwd) if cwd.is_absolute() => cwd.clone(),
                Some(cwd) => base.join(cwd),
                None => base.to_path_buf(),
            });
        }
    }

    /// Checks every program's section; the message names the key.
    pub fn validate(&self) -> Result<(), String> {
        for role in REPLACEABLE {
            if let Some(program) = self.get(role) {
                program.validate(role)?;
            }
        }
        Ok(())
    }
}

impl NodeCommand {
    /// The command line as one string (for messages and a sweep's CSV).
    pub fn display(&self) -> String {
        shlex::try_join(self.command.iter().map(String::as_str))
            .unwrap_or_else(|_| self.command.join(" "))
    }

    fn validate(&self, role: faults::Node) -> Result<(), String> {
        let key = format!("nodes.{}", role.name());
        match self.command.first() {
            None => Err(format!(
                "`{key}.command` is empty: give the program and its arguments, e.g. \
                 [\"python3\", \"my_{}.py\"]",
                role.name()
            )),
            Some(program) if program.trim().is_empty() => {
                Err(format!("`{key}.command`: the program name is empty"))
            }
            Some(_) => {
                if let Some(name) = self.env.keys().find(|k| k.starts_with("BIKELOOP_")) {
                    return Err(format!(
                        "`{key}.env.{name}`: the BIKELOOP_ variables are the launcher's \
                         (docs/protocol.md lists them); use another name"
                    ));
                }
                Ok(())
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_node_flag_splits_like_a_shell_and_names_its_role() {
        let (role, choice) = NodeChoice::parse(
            "controller=python3 'my dir/stanley.py' --gain 2.5",
            Path::new("/w"),
        )
        .expect("parses");
        assert_eq!(role, faults::Node::Controller);
        let NodeChoice::Program(program) = &choice else {
            panic!("a program")
        };
        assert_eq!(
            program.command,
            ["python3", "my dir/stanley.py", "--gain", "2.5"]
        );
        assert_eq!(program.cwd.as_deref(), Some(Path::new("/w")));
        assert_eq!(
            choice.label(),
            "python3 'my dir/stanley.py' --gain 2.5",
            "the label quotes what needs it"
        );
        assert_eq!(
            NodeChoice::parse("estimator=builtin", Path::new("/")).map(|(_, c)| c),
            Ok(NodeChoice::Builtin)
        );
    }

    #[test]
    fn bad_node_flags_say_what_is_wrong() {
        let cases = [
            ("controller", "expected ROLE=COMMAND"),
            ("sim=python3 x.py", "the sim cannot be replaced"),
            ("driver=python3 x.py", "unknown role \"driver\""),
            ("controller=", "is empty"),
            ("controller=python3 'x.py", "unbalanced quotes"),
        ];
        for (text, needle) in cases {
            let err = NodeChoice::parse(text, Path::new("/")).expect_err(text);
            assert!(err.contains(needle), "{text}: {err}");
        }
    }

    #[test]
    fn relative_folders_resolve_against_the_scenario_file() {
        let mut nodes = NodesConfig {
            controller: Some(NodeCommand {
                command: vec!["./c.py".into()],
                cwd: None,
                env: BTreeMap::new(),
            }),
            estimator: Some(NodeCommand {
                command: vec!["e".into()],
                cwd: Some("sub".into()),
                env: BTreeMap::new(),
            }),
            planner: None,
        };
        nodes.resolve(Path::new("/missions"));
        assert_eq!(
            nodes.controller.as_ref().and_then(|c| c.cwd.clone()),
            Some(PathBuf::from("/missions"))
        );
        assert_eq!(
            nodes.estimator.as_ref().and_then(|c| c.cwd.clone()),
            Some(PathBuf::from("/missions/sub"))
        );
        assert!(!nodes.is_empty());
        nodes.apply(&[
            (faults::Node::Controller, NodeChoice::Builtin),
            (faults::Node::Estimator, NodeChoice::Builtin),
        ]);
        assert!(nodes.is_empty());
    }

    #[test]
    fn a_role_is_a_program_table_or_the_word_builtin() {
        let nodes: NodesConfig = toml::from_str(
            "estimator = \"builtin\"\n[controller]\ncommand = [\"python3\", \"c.py\"]\n",
        )
        .expect("parses");
        assert_eq!(nodes.estimator, None);
        assert_eq!(
            nodes.controller.as_ref().map(|c| c.command.clone()),
            Some(vec!["python3".to_owned(), "c.py".to_owned()])
        );
        let err = toml::from_str::<NodesConfig>("controller = \"python3 c.py\"\n")
            .expect_err("a command line is not a table");
        assert!(err.to_string().contains("expected \"builtin\""), "{err}");
        let (_, choice) =
            NodeChoice::parse("controller=python3 c.py", Path::new("/w")).expect("parses");
        let table = toml::Table::from_iter([("controller".to_owned(), choice.to_toml())]);
        let back: NodesConfig = table.try_into().expect("round trip");
        assert_eq!(back.controller.map(|c| c.command.len()), Some(2));
    }

    #[test]
    fn the_launchers_variables_cannot_be_set_in_env() {
        let nodes = NodesConfig {
            controller: Some(NodeCommand {
                command: vec!["c".into()],
                cwd: None,
                env: BTreeMap::from([("BIKELOOP_RUN_ID".to_owned(), "x".to_owned())]),
            }),
            ..NodesConfig::default()
        };
        let err = nodes.validate().expect_err("refused");
        assert!(
            err.contains("nodes.controller.env.BIKELOOP_RUN_ID"),
            "{err}"
        );
    }
}
