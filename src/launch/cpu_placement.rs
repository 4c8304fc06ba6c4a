//! [`CpuPlacement`]: which CPU each node process is pinned to, for the placement experiment
//! of `bikeloop bench --cpu-placements` ([`EXPERIMENT`]). A run pins nothing by default:
//! on the 2-core machine the experiment ran on, no placement beat the scheduler's (the
//! README's performance section has the figures).

use std::os::unix::process::CommandExt;
use std::process::Command;

/// Node → CPU index (of the CPUs this process may run on); a node not listed is not pinned.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct CpuPlacement {
    /// The placement's name, as the bench prints it.
    pub name: &'static str,
    /// The CPU slot of each pinned node (0 = the first allowed CPU, 1 = the second).
    pub slots: &'static [(faults::Node, usize)],
}

/// The placements `bikeloop bench --cpu-placements` compares, unpinned first. In lockstep
/// one node works at a time along sim → estimator → controller → sim (the planner only on
/// a re-plan), so each puts the hops of that chain on one core or across two.
pub const EXPERIMENT: [CpuPlacement; 5] = {
    use faults::Node::{Controller, Estimator, Planner, Sim};
    [
        CpuPlacement {
            name: "unpinned (the default)",
            slots: &[],
        },
        CpuPlacement {
            name: "sim+estimator | controller+planner",
            slots: &[(Sim, 0), (Estimator, 0), (Controller, 1), (Planner, 1)],
        },
        CpuPlacement {
            name: "sim+controller | estimator+planner",
            slots: &[(Sim, 0), (Controller, 0), (Estimator, 1), (Planner, 1)],
        },
        CpuPlacement {
            name: "sim | estimator+controller+planner",
            slots: &[(Sim, 0), (Estimator, 1), (Controller, 1), (Planner, 1)],
        },
        CpuPlacement {
            name: "all four on one core",
            slots: &[(Sim, 0), (Estimator, 0), (Controller, 0), (Planner, 0)],
        },
    ]
};

impl CpuPlacement {
    /// The CPU slot of `node`, if it is pinned.
    pub fn slot_of(&self, node: faults::Node) -> Option<usize> {
        self.slots
            .iter()
            .find(|(pinned, _)| *pinned == node)
            .map(|&(_, slot)| slot)
    }

    /// The most CPU slots this placement uses.
    pub fn slots_needed(&self) -> usize {
        self.slots
            .iter()
            .map(|&(_, slot)| slot + 1)
            .max()
            .unwrap_or(0)
    }
}

/// The CPUs this process may run on, in ascending order.
pub fn allowed_cpus() -> std::io::Result<Vec<usize>> {
    // SAFETY: `set` is a plain bit set the call fills; its size is passed with it.
    unsafe {
        let mut set: libc::cpu_set_t = std::mem::zeroed();
        if libc::sched_getaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &mut set) != 0 {
            return Err(std::io::Error::last_os_error());
        }
        Ok((0..libc::CPU_SETSIZE as usize)
            .filter(|&cpu| libc::CPU_ISSET(cpu, &set))
            .collect())
    }
}

/// Makes the child `command` starts run on `cpu` only.
pub fn pin(command: &mut Command, cpu: usize) {
    // SAFETY: the closure runs in the forked child before exec and makes one system call
    // on a stack value (async-signal-safe).
    unsafe {
        command.pre_exec(move || {
            let mut set: libc::cpu_set_t = std::mem::zeroed();
            libc::CPU_SET(cpu, &mut set);
            if libc::sched_setaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &set) != 0 {
                return Err(std::io::Error::last_os_error());
            }
            Ok(())
        });
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_pinned_child_runs_on_its_cpu_only() {
        let cpus = allowed_cpus().expect("affinity");
        let cpu = *cpus.last().expect("one CPU at least");
        let mut command = Command::new("grep");
        command.args(["Cpus_allowed_list", "/proc/self/status"]);
        pin(&mut command, cpu);
        let output = command.output().expect("run grep");
        let line = String::from_utf8_lossy(&output.stdout);
        assert_eq!(
            line.split_whitespace().last(),
            Some(cpu.to_string().as_str())
        );
    }

    #[test]
    fn every_placement_pins_each_node_at_most_once() {
        for placement in EXPERIMENT {
            for node in [
                faults::Node::Sim,
                faults::Node::Estimator,
                faults::Node::Controller,
                faults::Node::Planner,
            ] {
                let times = placement.slots.iter().filter(|(n, _)| *n == node).count();
                assert!(times <= 1, "{}: {node:?} {times} times", placement.name);
            }
            assert!(placement.slots_needed() <= 2, "{}", placement.name);
        }
    }
}
