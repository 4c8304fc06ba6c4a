//! The multi-process part of `bikeloop bench`: the seed mission through the launcher,
//! without and with recording, run by run in turn ([`medians`]), and where the wall time
//! of a run goes besides its lockstep loop: the per-run overhead a sweep of process nodes
//! pays every run, phase by phase (`launch::launcher::Timings`).

use std::path::Path;
use std::time::Instant;

use runtime::scenario::Scenario;

use super::median;
use crate::launch::launcher::{LaunchOptions, Timings, new_run_id, run_multi_process};

/// What a run through the launcher costs: the medians of `runs` runs [s].
pub(super) struct MultiMedians {
    /// The whole run, from the call to the launcher to its return (no recording).
    pub(super) total_s: f64,
    /// The sim's lockstep loop alone, Start to Finished.
    pub(super) loop_s: f64,
    /// The whole run, recording (the merge included).
    pub(super) total_recorded_s: f64,
    /// The loop, recording.
    pub(super) loop_recorded_s: f64,
    /// The whole run minus its loop (no recording).
    pub(super) overhead_s: f64,
    /// The launcher's phases (no recording).
    pub(super) phases: Timings,
}

/// The per-run overhead a built-in multi-process run may cost on this project's machine
/// (issue 26).
const OVERHEAD_BUDGET_S: f64 = 0.100;

impl MultiMedians {
    /// `multi-process overhead per run ...` with its phases.
    pub(super) fn overhead_line(&self) -> String {
        let p = &self.phases;
        let ms = |s: f64| s * 1e3;
        format!(
            "  multi-process overhead per run (the whole run minus its lockstep loop): {:.1} ms \
             (budget {:.0} ms){}: prepare {:.1} (lock, leftovers, the run's services, the \
             scenario), spawn {:.1}, the nodes' start-up and handshake {:.1}, Start to the \
             sim's loop and from its end to Finished {:.1}, stop and reports {:.1}, cleanup \
             {:.1} ms",
            ms(self.overhead_s),
            ms(OVERHEAD_BUDGET_S),
            if self.overhead_s <= OVERHEAD_BUDGET_S {
                ""
            } else {
                " OVER BUDGET"
            },
            ms(p.prepare_s),
            ms(p.spawn_s),
            ms(p.handshake_s),
            ms((p.run_s - self.loop_s).max(0.0)),
            ms(p.stop_s),
            ms(p.cleanup_s),
        )
    }
}

/// `runs` multi-process runs, each without recording (in `plain_dir`) and then with (in
/// `recorded_dir`), interleaved so that a slow spell of the machine falls on both.
pub(super) fn medians(
    scenario: &Scenario,
    plain_dir: &Path,
    recorded_dir: &Path,
    runs: usize,
) -> anyhow::Result<MultiMedians> {
    let mut times: [Vec<f64>; 5] = Default::default();
    let mut phases: Vec<Timings> = Vec::with_capacity(runs);
    for _ in 0..runs {
        for (record, out_dir) in [(false, plain_dir), (true, recorded_dir)] {
            let options = LaunchOptions {
                run_id: new_run_id(),
                external: Vec::new(),
                startup_timeout: shell::protocol::STARTUP_TIMEOUT,
                realtime_speed: None,
                record,
                connect: None,
                cpu_placement: Default::default(),
            };
            let started = Instant::now();
            let launched = run_multi_process(scenario, out_dir, &options)?;
            let total_s = started.elapsed().as_secs_f64();
            let k = if record { 2 } else { 0 };
            times[k].push(total_s);
            times[k + 1].push(launched.loop_wall_time_s);
            if !record {
                times[4].push(total_s - launched.loop_wall_time_s);
                phases.push(launched.timings);
            }
        }
    }
    let phase =
        |pick: fn(&Timings) -> f64| median(&mut phases.iter().map(pick).collect::<Vec<_>>());
    let [total, looped, total_recorded, loop_recorded, overhead] =
        times.map(|mut t| median(&mut t));
    Ok(MultiMedians {
        total_s: total,
        loop_s: looped,
        total_recorded_s: total_recorded,
        loop_recorded_s: loop_recorded,
        overhead_s: overhead,
        phases: Timings {
            prepare_s: phase(|t| t.prepare_s),
            spawn_s: phase(|t| t.spawn_s),
            handshake_s: phase(|t| t.handshake_s),
            run_s: phase(|t| t.run_s),
            stop_s: phase(|t| t.stop_s),
            cleanup_s: phase(|t| t.cleanup_s),
            merge_s: phase(|t| t.merge_s),
        },
    })
}
