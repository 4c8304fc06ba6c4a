//! Child processes of a multi-process run: spawned so that they die with the launcher
//! (`PR_SET_PDEATHSIG`) and in a process group of their own (so a Ctrl-C in the terminal
//! reaches the launcher alone, which then stops the run in order), reaped by one thread
//! each, which notes the moment the child ended, and stopped with a grace period.
//!
//! Nothing here knows the bus; the launcher tells the nodes to stop over the bus first and
//! uses [`Supervisor::stop_all`] as the last resort.

use std::os::unix::process::{CommandExt, ExitStatusExt};
use std::process::{Command, ExitStatus};
use std::sync::mpsc::{Receiver, Sender, channel};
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

/// A child that ended: its name, how, and when (as its reaper saw it).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Ended {
    /// The node's name.
    pub name: String,
    /// How it ended.
    pub exit: ChildExit,
    /// When its reaper saw it end.
    pub at: Instant,
}

/// Which of the children that ended since the last poll the run's failure is blamed on:
/// the first to end, by the time its reaper saw it. A node killed from outside (or
/// crashed) dies at once; a peer that exits in reaction ends later, even when the
/// launcher sees both in one poll.
pub fn culprit(ended: &[Ended]) -> Option<&Ended> {
    ended.iter().min_by_key(|e| e.at)
}

/// One supervised child.
#[derive(Debug)]
pub struct Supervised {
    /// The node's name (`sim`, `estimator`, ...).
    pub name: String,
    pid: u32,
    exit: ChildExit,
}

impl Supervised {
    /// The child's process id (also its process group's id).
    pub fn pid(&self) -> u32 {
        self.pid
    }

    /// How it ended (or `Running`).
    pub fn exit(&self) -> ChildExit {
        self.exit
    }
}

/// The children of one run.
#[derive(Debug)]
pub struct Supervisor {
    children: Vec<Supervised>,
    reaped_tx: Sender<(usize, ChildExit, Instant)>,
    reaped_rx: Receiver<(usize, ChildExit, Instant)>,
}

impl Default for Supervisor {
    fn default() -> Self {
        let (reaped_tx, reaped_rx) = channel();
        Self {
            children: Vec::new(),
            reaped_tx,
            reaped_rx,
        }
    }
}

impl Supervisor {
    /// Spawns `command` as the node `name`, in a process group of its own. The child gets
    /// SIGKILL if the launcher dies, so a `kill -9` of the launcher leaves no orphans (a
    /// program that forks keeps its own children in the group: [`Supervisor::stop_all`]
    /// kills the group; wrapper scripts should `exec` their program).
    pub fn spawn(&mut self, name: &str, mut command: Command) -> std::io::Result<u32> {
        let launcher_pid = std::process::id();
        // SAFETY: the closure runs in the forked child before exec and only calls
        // async-signal-safe functions (setpgid, prctl, getppid, _exit).
        unsafe {
            command.pre_exec(move || {
                if libc::setpgid(0, 0) != 0 {
                    return Err(std::io::Error::last_os_error());
                }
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
        let mut child = command.spawn()?;
        let pid = child.id();
        let index = self.children.len();
        let reaped = self.reaped_tx.clone();
        std::thread::Builder::new()
            .name(format!("reap-{name}"))
            .spawn(move || {
                let exit = match child.wait() {
                    Ok(status) => ChildExit::from_status(status),
                    Err(_) => ChildExit::Code(-1),
                };
                let _ = reaped.send((index, exit, Instant::now()));
            })?;
        self.children.push(Supervised {
            name: name.to_owned(),
            pid,
            exit: ChildExit::Running,
        });
        Ok(pid)
    }

    /// The children that ended since the last call, in the order they ended; never
    /// blocks.
    pub fn poll(&mut self) -> Vec<Ended> {
        let mut ended = Vec::new();
        while let Ok((index, exit, at)) = self.reaped_rx.try_recv() {
            if let Some(child) = self.children.get_mut(index) {
                child.exit = exit;
                ended.push(Ended {
                    name: child.name.clone(),
                    exit,
                    at,
                });
            }
        }
        ended.sort_by_key(|e| e.at);
        ended
    }

    /// True when no child is running.
    pub fn all_ended(&mut self) -> bool {
        self.poll();
        self.children.iter().all(|c| c.exit != ChildExit::Running)
    }

    /// Waits up to `grace` for every child to exit on its own, then kills the process
    /// groups of the rest with SIGKILL and waits for their reapers. Returns the names of
    /// the children that had to be killed.
    pub fn stop_all(&mut self, grace: Duration) -> Vec<String> {
        let deadline = Instant::now() + grace;
        while !self.all_ended() && Instant::now() < deadline {
            let _ = self
                .reaped_rx
                .recv_timeout(Duration::from_millis(5))
                .map(|(index, exit, at)| self.note(index, exit, at));
        }
        let killed: Vec<String> = self
            .children
            .iter()
            .filter(|c| c.exit == ChildExit::Running)
            .map(|c| {
                kill_group(c.pid);
                c.name.clone()
            })
            .collect();
        let reap_deadline = Instant::now() + Duration::from_secs(2);
        while !self.all_ended() && Instant::now() < reap_deadline {
            std::thread::sleep(Duration::from_millis(2));
        }
        killed
    }

    fn note(&mut self, index: usize, exit: ChildExit, _at: Instant) {
        if let Some(child) = self.children.get_mut(index) {
            child.exit = exit;
        }
    }

    /// The children, in spawn order.
    pub fn children(&self) -> &[Supervised] {
        &self.children
    }
}

/// SIGKILL to the process group `pid` leads (the child and whatever it forked).
fn kill_group(pid: u32) {
    // SAFETY: kill has no memory-safety preconditions; a negative pid names the group.
    unsafe {
        libc::kill(-(pid as libc::pid_t), libc::SIGKILL);
    }
}

impl Drop for Supervisor {
    fn drop(&mut self) {
        // No orphans, even on an early return: kill whatever still runs.
        self.poll();
        for child in &self.children {
            if child.exit == ChildExit::Running {
                kill_group(child.pid);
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

    fn wait_all(supervisor: &mut Supervisor) -> Vec<Ended> {
        let deadline = Instant::now() + Duration::from_secs(5);
        let mut ended = Vec::new();
        while !supervisor
            .children()
            .iter()
            .all(|c| c.exit() != ChildExit::Running)
            && Instant::now() < deadline
        {
            ended.extend(supervisor.poll());
            std::thread::sleep(Duration::from_millis(5));
        }
        ended
    }

    #[test]
    fn the_culprit_is_the_child_that_ended_first() {
        let t0 = Instant::now();
        let later = t0 + Duration::from_millis(3);
        let ended = vec![
            Ended {
                name: "estimator".to_owned(),
                exit: ChildExit::Code(1),
                at: later,
            },
            Ended {
                name: "planner".to_owned(),
                exit: ChildExit::Signal(libc::SIGKILL),
                at: t0,
            },
        ];
        assert_eq!(culprit(&ended).map(|e| e.name.as_str()), Some("planner"));
        assert_eq!(culprit(&[]), None);
    }

    #[test]
    fn regression_two_children_ending_between_polls_blame_the_first_to_end() {
        // The peer exits in reaction, some milliseconds later; the launcher polls only
        // after both ended. Neither spawn order (peer first) nor the names
        // (which sort the other way round too) may decide.
        let mut supervisor = Supervisor::default();
        supervisor
            .spawn("estimator", sh("sleep 0.15; exit 1"))
            .expect("spawn");
        supervisor
            .spawn("planner", sh("sleep 0.05; kill -9 $$"))
            .expect("spawn");
        std::thread::sleep(Duration::from_millis(400));
        let ended = supervisor.poll();
        assert_eq!(ended.len(), 2, "{ended:?}");
        assert_eq!(culprit(&ended).map(|e| e.name.as_str()), Some("planner"));
    }

    #[test]
    fn reports_exit_codes_and_signals() {
        let mut supervisor = Supervisor::default();
        supervisor.spawn("ok", sh("exit 0")).expect("spawn");
        supervisor.spawn("fails", sh("exit 3")).expect("spawn");
        supervisor.spawn("killed", sh("kill -9 $$")).expect("spawn");
        wait_all(&mut supervisor);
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
    fn stop_all_kills_what_does_not_exit_in_time_and_what_it_forked() {
        let mut supervisor = Supervisor::default();
        supervisor.spawn("quick", sh("sleep 0.05")).expect("spawn");
        // A wrapper that forks and waits: its child is in its process group.
        let marker = format!("sleep 31.{}", std::process::id());
        supervisor
            .spawn("stubborn", sh(&format!("{marker} & wait")))
            .expect("spawn");
        let started = Instant::now();
        let killed = supervisor.stop_all(Duration::from_millis(300));
        assert_eq!(killed, vec!["stubborn".to_owned()]);
        assert!(started.elapsed() < Duration::from_secs(5));
        assert_eq!(supervisor.children()[0].exit(), ChildExit::Code(0));
        assert_eq!(
            supervisor.children()[1].exit(),
            ChildExit::Signal(libc::SIGKILL)
        );
        std::thread::sleep(Duration::from_millis(100));
        let survivors = std::process::Command::new("pgrep")
            .args(["-f", &marker])
            .output()
            .expect("pgrep");
        assert!(
            survivors.stdout.is_empty(),
            "the forked sleep survived: {:?}",
            String::from_utf8_lossy(&survivors.stdout)
        );
    }
}
