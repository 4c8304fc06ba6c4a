//! Who takes each role of a run and how it is started ([`NodePlan`]): the built-in node
//! (`bikeloop node ROLE` from this executable), a program of your own (`[nodes.ROLE]`,
//! `--node ROLE=COMMAND`), or one you start yourself (`--external ROLE`). Every process
//! the launcher starts gets the run's environment (`shell::protocol::ENVIRONMENT`); a
//! program of yours runs in its `cwd` with its output in `RUN/nodes/ROLE.log`, and
//! [`check_programs`] refuses one that cannot start before anything runs.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

use anyhow::Context;
use runtime::outside_nodes::NodeCommand;
use runtime::scenario::Scenario;

use super::nodes::NODES;
use super::options::LaunchOptions;

/// Who takes a role.
#[derive(Debug, Clone, PartialEq)]
pub(super) enum Taker {
    /// The built-in node, spawned from this executable.
    Builtin,
    /// A program of your own, spawned by the launcher.
    Program(NodeCommand),
    /// Started by you (`--external`); the launcher only waits for it.
    External,
}

/// One role of the run: who takes it and where its files go.
#[derive(Debug, Clone)]
pub(super) struct NodePlan {
    pub(super) role: faults::Node,
    pub(super) taker: Taker,
    /// Where the node writes its report.
    pub(super) report: PathBuf,
    /// Where it writes its recording part (when the run records).
    pub(super) part: Option<PathBuf>,
}

impl NodePlan {
    /// How messages name the node: `controller`, `external controller`, or
    /// `controller (python3 stanley.py)`.
    pub(super) fn label(&self) -> String {
        let name = self.role.name();
        match &self.taker {
            Taker::Builtin => name.to_owned(),
            Taker::Program(program) => format!("{name} ({})", program.display()),
            Taker::External => format!("external {name}"),
        }
    }

    /// Where a program's output goes: `RUN/nodes/ROLE.log` (programs of yours only).
    pub(super) fn log(&self, out_dir: &Path) -> Option<PathBuf> {
        matches!(self.taker, Taker::Program(_)).then(|| log_path(out_dir, self.role))
    }
}

/// Where the program taking `role` writes its output.
pub(super) fn log_path(out_dir: &Path, role: faults::Node) -> PathBuf {
    out_dir.join("nodes").join(format!("{}.log", role.name()))
}

/// Where node `role` writes its part of the recording.
pub(super) fn part_path(out_dir: &Path, role: faults::Node) -> PathBuf {
    out_dir.join("parts").join(format!("{}.rrd", role.name()))
}

/// The run's roles in start order, with who takes each: `--external` first, then the
/// scenario's `[nodes]` (with `--node` applied), else the built-in node.
pub(super) fn plans(scenario: &Scenario, out_dir: &Path, options: &LaunchOptions) -> Vec<NodePlan> {
    NODES
        .into_iter()
        .map(|role| NodePlan {
            role,
            taker: if options.external.contains(&role) {
                Taker::External
            } else {
                match scenario.nodes.get(role) {
                    Some(program) => Taker::Program(program.clone()),
                    None => Taker::Builtin,
                }
            },
            report: out_dir.join(format!("node-{}.json", role.name())),
            part: options.record.then(|| part_path(out_dir, role)),
        })
        .collect()
}

/// Refuses, before anything starts, a program of yours that cannot start: a `cwd` that is
/// not a folder, a program that is not on `PATH`, or a file that does not exist or is not
/// executable. The message names the role, the program and what to do.
pub fn check_programs(scenario: &Scenario) -> anyhow::Result<()> {
    for role in runtime::outside_nodes::REPLACEABLE {
        if let Some(program) = scenario.nodes.get(role) {
            check_program(program)
                .map_err(|why| anyhow::anyhow!("nodes.{}: {why}", role.name()))?;
        }
    }
    Ok(())
}

/// Why `program` cannot be started (its folder or its executable is missing), if so.
pub fn check_program(program: &runtime::outside_nodes::NodeCommand) -> Result<(), String> {
    let cwd = program.cwd.clone().unwrap_or_else(|| PathBuf::from("."));
    if !cwd.is_dir() {
        return Err(format!(
            "the folder {} to start `{}` in does not exist",
            cwd.display(),
            program.display()
        ));
    }
    let name = program.command.first().map_or("", String::as_str);
    resolve_program(name, &cwd, &program.env)
        .map(|_| ())
        .map_err(|why| format!("cannot start `{}`: {why}", program.display()))
}

/// The file that `name` starts: a path (with `/`) relative to `cwd`, or a name on `PATH`.
fn resolve_program(
    name: &str,
    cwd: &Path,
    env: &std::collections::BTreeMap<String, String>,
) -> Result<PathBuf, String> {
    if name.contains('/') {
        let path = cwd.join(name);
        return match std::fs::metadata(&path) {
            Err(_) => Err(format!(
                "{} does not exist (relative paths are taken from {})",
                path.display(),
                cwd.display()
            )),
            Ok(meta) if !meta.is_file() => Err(format!("{} is not a file", path.display())),
            Ok(_) if !is_executable(&path) => Err(format!(
                "{} is not executable (chmod +x it, or start it with its interpreter, e.g. \
                 [\"python3\", \"{name}\"])",
                path.display()
            )),
            Ok(_) => Ok(path),
        };
    }
    let search = env
        .get("PATH")
        .cloned()
        .or_else(|| std::env::var("PATH").ok())
        .unwrap_or_default();
    std::env::split_paths(&search)
        .map(|dir| dir.join(name))
        .find(|candidate| candidate.is_file() && is_executable(candidate))
        .ok_or_else(|| {
            format!(
                "`{name}` is not an executable on PATH (give its path, e.g. \"./{name}\", \
                 or install it)"
            )
        })
}

fn is_executable(path: &Path) -> bool {
    use std::os::unix::fs::PermissionsExt;
    std::fs::metadata(path).is_ok_and(|m| m.permissions().mode() & 0o111 != 0)
}

/// What every started node is told about the run.
pub(super) struct RunContext<'a> {
    pub(super) exe: &'a Path,
    pub(super) run_id: &'a str,
    pub(super) scenario_path: &'a Path,
    pub(super) out_dir: &'a Path,
    pub(super) options: &'a LaunchOptions,
}

/// The command that starts `plan`'s node (`None` for an external one).
pub(super) fn command(plan: &NodePlan, ctx: &RunContext) -> anyhow::Result<Option<Command>> {
    let mut command = match &plan.taker {
        Taker::External => return Ok(None),
        Taker::Builtin => {
            let mut command = Command::new(ctx.exe);
            command
                .args(builtin_args(plan, ctx))
                .stdout(Stdio::null())
                .stderr(Stdio::inherit());
            command
        }
        Taker::Program(program) => {
            let mut command = Command::new(&program.command[0]);
            command.args(&program.command[1..]);
            if let Some(cwd) = &program.cwd {
                command.current_dir(cwd);
            }
            command.envs(&program.env);
            // A Python program's prints reach its log as they happen.
            command.env("PYTHONUNBUFFERED", "1");
            let log = log_path(ctx.out_dir, plan.role);
            if let Some(dir) = log.parent() {
                std::fs::create_dir_all(dir)
                    .with_context(|| format!("cannot create {}", dir.display()))?;
            }
            let file = std::fs::File::create(&log)
                .with_context(|| format!("cannot create {}", log.display()))?;
            command.stdout(file.try_clone()?).stderr(Stdio::from(file));
            command
        }
    };
    command.stdin(Stdio::null());
    command.envs(environment(plan, ctx));
    Ok(Some(command))
}

/// The run's environment for `plan`'s node (`shell::protocol::ENVIRONMENT`).
pub(super) fn environment(plan: &NodePlan, ctx: &RunContext) -> Vec<(&'static str, String)> {
    use shell::protocol::env_name;
    let mut env = vec![
        (env_name("BIKELOOP_RUN_ID"), ctx.run_id.to_owned()),
        (env_name("BIKELOOP_ROLE"), plan.role.name().to_owned()),
        (
            env_name("BIKELOOP_SCENARIO"),
            ctx.scenario_path.display().to_string(),
        ),
        (
            env_name("BIKELOOP_REPORT"),
            plan.report.display().to_string(),
        ),
        (
            env_name("BIKELOOP_RUN_DIR"),
            ctx.out_dir.display().to_string(),
        ),
        (
            env_name("BIKELOOP_PROTOCOL_VERSION"),
            shell::protocol::PROTOCOL_VERSION.to_string(),
        ),
    ];
    if let Some(part) = &plan.part {
        env.push((env_name("BIKELOOP_RECORD"), part.display().to_string()));
    }
    if let Some(url) = &ctx.options.connect {
        env.push((env_name("BIKELOOP_CONNECT"), url.clone()));
    }
    env
}

/// The arguments of `bikeloop node ROLE` for this run (what the launcher spawns, and what
/// it prints for an `--external` node).
pub(super) fn builtin_args(plan: &NodePlan, ctx: &RunContext) -> Vec<String> {
    let mut args = vec![
        "node".to_owned(),
        plan.role.name().to_owned(),
        "--run-id".to_owned(),
        ctx.run_id.to_owned(),
        "--scenario".to_owned(),
        ctx.scenario_path.display().to_string(),
        "--report".to_owned(),
        plan.report.display().to_string(),
    ];
    if let (faults::Node::Sim, Some(speed)) = (plan.role, ctx.options.realtime_speed) {
        args.extend(["--realtime-speed".to_owned(), speed.to_string()]);
    }
    if let Some(part) = &plan.part {
        args.extend(["--record".to_owned(), part.display().to_string()]);
    }
    if let Some(url) = &ctx.options.connect {
        args.extend(["--connect".to_owned(), url.clone()]);
    }
    args
}

/// What the launcher prints for an `--external` node: the run's environment and how to
/// start the built-in node, the Python example and the Rust example with it.
pub(super) fn external_hint(plan: &NodePlan, ctx: &RunContext) -> String {
    let name = plan.role.name();
    let env: Vec<String> = environment(plan, ctx)
        .into_iter()
        .map(|(k, v)| format!("{k}={}", shlex::try_quote(&v).unwrap_or_default()))
        .collect();
    let mut hint = format!(
        "waiting up to {:?} for the external {name} node (docs/protocol.md); start one with \
         this environment:\n  {}\n  then: bikeloop node {name}",
        ctx.options.startup_timeout,
        env.join(" ")
    );
    if matches!(
        plan.role,
        faults::Node::Controller | faults::Node::Estimator
    ) {
        hint.push_str(&format!(
            "\n     or: .venv/bin/python examples/python/{name}.py"
        ));
    }
    if plan.role == faults::Node::Controller {
        hint.push_str("\n     or: cargo run --release -p pure-pursuit");
    }
    hint.push_str(&format!(
        "\n  (or with arguments: bikeloop {})",
        builtin_args(plan, ctx).join(" ")
    ));
    hint
}

/// The last `lines` lines of `path` (a node's log), indented, for a failure message.
pub(super) fn tail(path: &Path, lines: usize) -> Option<String> {
    let text = std::fs::read_to_string(path).ok()?;
    let all: Vec<&str> = text.lines().collect();
    if all.is_empty() {
        return None;
    }
    let from = all.len().saturating_sub(lines);
    Some(
        all[from..]
            .iter()
            .map(|line| format!("    | {line}"))
            .collect::<Vec<_>>()
            .join("\n"),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::BTreeMap;

    #[test]
    fn programs_that_cannot_start_are_named_with_the_reason() {
        let dir = tempfile::tempdir().expect("tempdir");
        std::fs::write(dir.path().join("plain.py"), "print(1)").expect("write");
        let env = BTreeMap::new();
        let cases = [
            ("no-such-program-xyz", "is not an executable on PATH"),
            ("./missing.py", "does not exist"),
            ("./plain.py", "is not executable"),
        ];
        for (name, needle) in cases {
            let err = resolve_program(name, dir.path(), &env).expect_err(name);
            assert!(err.contains(needle), "{name}: {err}");
        }
        assert!(resolve_program("sh", dir.path(), &env).is_ok());
    }

    #[test]
    fn the_tail_keeps_the_last_lines() {
        let dir = tempfile::tempdir().expect("tempdir");
        let log = dir.path().join("c.log");
        std::fs::write(&log, "a\nb\nc\nd\n").expect("write");
        assert_eq!(tail(&log, 2).as_deref(), Some("    | c\n    | d"));
        std::fs::write(&log, "").expect("write");
        assert_eq!(tail(&log, 2), None);
    }
}
