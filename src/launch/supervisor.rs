//! Child processes of a multi-process run: spawned so that they die with the launcher
//! (`PR_SET_PDEATHSIG`), watched without blocking, and stopped with a grace period.
//!
//! Nothing here knows the bus; the launcher tells the nodes to stop over the bus first and
//! uses [`Supervisor::stop_all`] as the last resort.

use std::os::unix::process::{CommandExt, ExitStatusExt};
use std::process::{Child, Command, ExitStatus};
use std::time::{Duration, Instant};

use serde::Serialize;

/// How a child ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case", tag = "kind", content = "value")]
pub enum ChildExit {
    /// Still running (only in reports taken before the end).
    Running,
    /// Exited with this code.
    Code(i32),
    /// Killed by this signal.
    Signal(i32),
}

impl ChildExit {
    fn from_status(status: ExitStatus) -> Self {
        match (status.code(), status.signal()) {
            (Some(code), _) => ChildExit::Code(code),
            (None, Some(signal)) => ChildExit::Signal(signal),
            (None, None) => ChildExit::Code(-1),
        }
    }
}

impl std::fmt::Display for ChildExit {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ChildExit::Running => f.write_str("still running"),
            ChildExit::Code(code) => write!(f, "exit code {code}"),
            ChildExit::Signal(signal) => write!(f, "signal {signal} ({})", signal_name(*signal)),
        }
    }
}

fn signal_name(signal: i32) -> &'static str {
    match signal {
        libc::SIGKILL => "SIGKILL",
        libc::SIGTERM => "SIGTERM",
        libc::SIGSEGV => "SIGSEGV",
        libc::SIGABRT => "SIGABRT",
        libc::SIGINT => "SIGINT",
        libc::SIGBUS => "SIGBUS",
        _ => "signal",
    }
}

/// Which of the children that ended since the last poll the run's failure is blamed on: the
/// first killed by a signal, else the first. A node killed from outside (or crashed) dies at
/// once; a peer that exits in reaction can end before the launcher's next poll, and then both
/// are seen at once, in spawn order, which named the wrong node.
pub fn culprit(ended: &[(String, ChildExit)]) -> Option<&(String, ChildExit)> {
    ended
        .iter()
        .find(|(_, exit)| matches!(exit, ChildExit::Signal(_)))
        .or_else(|| ended.first())
}

/// One supervised child.
#[derive(Debug)]
pub struct Supervised {
    /// The node's name (`sim`, `estimator`, ...).
    pub name: String,
    child: Child,
    exit: ChildExit,
}

impl Supervised {
    /// The child's process id.
    pub fn pid(&self) -> u32 {
        self.child.id()
    }

    /// How it ended (or `Running`).
    pub fn exit(&self) -> ChildExit {
        self.exit
    }
}

/// The children of one run.
#[derive(Debug, Default)]
pub struct Supervisor {
    children: Vec<Supervised>,
}

impl Supervisor {
    /// Spawns `command` as the node `name`. The child gets SIGKILL if the launcher dies, so
    /// a `kill -9` of the launcher leaves no orphans.
    pub fn spawn(&mut self, name: &str, mut command: Command) -> std::io::Result<u32> {
        let launcher_pid = std::process::id();
        // SAFETY: the closure runs in the forked child before exec and only calls
        // async-signal-safe functions (prctl, getppid, _exit).
        unsafe {
            command.pre_exec(move || {
                if libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGKILL, 0, 0, 0) != 0 {
                    return Err(std::io::Error::last_os_error());
                }
                // The launcher may have died between fork and prctl.
                if libc::getppid() as u32 != launcher_pid {
                    libc::_exit(1);
                }
                Ok(())
            });
        }
        let child = command.spawn()?;
        let pid = child.id();
        self.children.push(Supervised {
            name: name.to_owned(),
            child,
            exit: ChildExit::Running,
        });
        Ok(pid)
    }

    /// Checks every running child without blocking; returns the ones that ended since the
    /// last call.
    pub fn poll(&mut self) -> Vec<(String, ChildExit)> {
        let mut ended = Vec::new();
        for supervised in &mut self.children {
            if supervised.exit != ChildExit::Running {
                continue;
            }
            if let Ok(Some(status)) = supervised.child.try_wait() {
                supervised.exit = ChildExit::from_status(status);
                ended.push((supervised.name.clone(), supervised.exit));
            }
        }
        ended
    }

    /// True when no child is running.
    pub fn all_ended(&mut self) -> bool {
        self.poll();
        self.children.iter().all(|c| c.exit != ChildExit::Running)
    }

    /// Waits up to `grace` for every child to exit on its own, then kills the rest with
    /// SIGKILL and reaps them. Returns the names of the children that had to be killed.
    pub fn stop_all(&mut self, grace: Duration) -> Vec<String> {
        let deadline = Instant::now() + grace;
        while !self.all_ended() && Instant::now() < deadline {
            std::thread::sleep(Duration::from_millis(5));
        }
        let mut killed = Vec::new();
        for supervised in &mut self.children {
            if supervised.exit == ChildExit::Running {
                let _ = supervised.child.kill();
                if let Ok(status) = supervised.child.wait() {
                    supervised.exit = ChildExit::from_status(status);
                }
                killed.push(supervised.name.clone());
            }
        }
        killed
    }

    /// The children, in spawn order.
    pub fn children(&self) -> &[Supervised] {
        &self.children
    }
}

impl Drop for Supervisor {
    fn drop(&mut self) {
        // No orphans, even on an early return: kill and reap whatever still runs.
        for supervised in &mut self.children {
            if supervised.exit == ChildExit::Running {
                let _ = supervised.child.kill();
                let _ = supervised.child.wait();
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sh(script: &str) -> Command {
        let mut command = Command::new("sh");
        command.arg("-c").arg(script);
        command
    }

    #[test]
    fn the_culprit_is_the_child_a_signal_ended() {
        let ended = vec![
            ("estimator".to_owned(), ChildExit::Code(1)),
            ("planner".to_owned(), ChildExit::Signal(libc::SIGKILL)),
        ];
        assert_eq!(culprit(&ended).map(|(n, _)| n.as_str()), Some("planner"));
        let codes = vec![
            ("sim".to_owned(), ChildExit::Code(2)),
            ("controller".to_owned(), ChildExit::Code(1)),
        ];
        assert_eq!(culprit(&codes).map(|(n, _)| n.as_str()), Some("sim"));
        assert_eq!(culprit(&[]), None);
    }

    #[test]
    fn reports_exit_codes_and_signals() {
        let mut supervisor = Supervisor::default();
        supervisor.spawn("ok", sh("exit 0")).expect("spawn");
        supervisor.spawn("fails", sh("exit 3")).expect("spawn");
        supervisor.spawn("killed", sh("kill -9 $$")).expect("spawn");
        let deadline = Instant::now() + Duration::from_secs(5);
        while !supervisor.all_ended() && Instant::now() < deadline {
            std::thread::sleep(Duration::from_millis(5));
        }
        let exits: Vec<ChildExit> = supervisor.children().iter().map(Supervised::exit).collect();
        assert_eq!(
            exits,
            vec![
                ChildExit::Code(0),
                ChildExit::Code(3),
                ChildExit::Signal(libc::SIGKILL)
            ]
        );
        assert_eq!(ChildExit::Signal(9).to_string(), "signal 9 (SIGKILL)");
    }

    #[test]
    fn stop_all_kills_what_does_not_exit_in_time() {
        let mut supervisor = Supervisor::default();
        supervisor.spawn("quick", sh("sleep 0.05")).expect("spawn");
        supervisor.spawn("stubborn", sh("sleep 30")).expect("spawn");
        let started = Instant::now();
        let killed = supervisor.stop_all(Duration::from_millis(300));
        assert_eq!(killed, vec!["stubborn".to_owned()]);
        assert!(started.elapsed() < Duration::from_secs(5));
        assert_eq!(supervisor.children()[0].exit(), ChildExit::Code(0));
        assert_eq!(
            supervisor.children()[1].exit(),
            ChildExit::Signal(libc::SIGKILL)
        );
    }
}
