//! A pure-pursuit controller of your own in place of bikeloop's built-in one, in Rust.
//!
//! ```sh
//! bikeloop run --external controller         # prints the node's command line; then:
//! cargo run --release -p pure-pursuit -- --run-id ID --report RUN/node-controller.json
//! ```
//!
//! The law is yours ([`PurePursuit`], a `runtime::node::ControllerStep`); the protocol
//! (handshake, lockstep, heartbeats, Stop, re-plans) is `shell::serve_controller`, the same
//! loop that serves the built-in controller. Each tick: find the path's point nearest the
//! estimate (near the last one), aim `LOOKAHEAD_M` further along, steer on the arc
//! through that point: curvature 2 sin(alpha) / distance (Coulter 1992).

use geometry::{Pose, wrap_angle};
use planner::Path;
use runtime::node::{ControllerReply, ControllerStep, Estimate, Steering};

/// How far ahead on the path to aim [m].
const LOOKAHEAD_M: f64 = 3.0;
/// Cruise speed [m/s].
const SPEED_MPS: f64 = 5.0;
/// Lateral acceleration limit [m/s²].
const MAX_LATERAL_MPS2: f64 = 5.0;
/// Where to look for the nearest point: this far around the last one, in steps of [m].
const SEARCH_M: f64 = 10.0;
const SEARCH_STEP_M: f64 = 0.05;

/// Pure pursuit on a `planner::Path`.
struct PurePursuit {
    path: Path,
    progress_m: f64,
}

impl PurePursuit {
    /// The arc length of the path point nearest to `pose`, within [`SEARCH_M`] of the last.
    fn project(&self, pose: Pose) -> f64 {
        let steps = (2.0 * SEARCH_M / SEARCH_STEP_M) as usize;
        (0..=steps)
            .map(|i| (self.progress_m - SEARCH_M + i as f64 * SEARCH_STEP_M).max(0.0))
            .filter_map(|s| {
                self.path
                    .pose_at(s)
                    .map(|p| (s, p.position().distance_to(pose.position())))
            })
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .map_or(self.progress_m, |(s, _)| s)
    }
}

impl ControllerStep for PurePursuit {
    fn step(&mut self, tick: u64, _time_s: f64, estimate: Estimate) -> ControllerReply {
        let pose = estimate.pose;
        self.progress_m = self.project(pose);
        let length_m = self.path.length_m();
        let target = self
            .path
            .pose_at((self.progress_m + LOOKAHEAD_M).min(length_m))
            .unwrap_or(pose)
            .position();
        let (dx, dy) = (target.x - pose.x, target.y - pose.y);
        let alpha = wrap_angle(dy.atan2(dx) - pose.heading);
        let omega_max = MAX_LATERAL_MPS2 / SPEED_MPS;
        let omega =
            (SPEED_MPS * 2.0 * alpha.sin() / dx.hypot(dy).max(1e-6)).clamp(-omega_max, omega_max);
        let finished = self.progress_m >= length_m - 0.5;
        ControllerReply::Command(Steering {
            tick,
            v_mps: if finished { 0.0 } else { SPEED_MPS },
            omega_radps: omega,
            target,
            cross_track_m: 0.0,
            progress_m: self.progress_m,
            segment_idx: 0,
            finished,
        })
    }

    fn replanned(&mut self, path: Path) -> anyhow::Result<Steering> {
        anyhow::bail!(
            "this controller never asks for a re-plan (got version with {} segments)",
            path.segments.len()
        )
    }
}

/// The value after `flag` in the arguments (the launcher prints the whole command line),
/// else the environment variable `env` (what the launcher gives the programs it starts:
/// `[nodes.controller] command = ["pure-pursuit"]`).
fn arg(flag: &str, env: &str) -> Option<String> {
    let args: Vec<String> = std::env::args().collect();
    args.iter()
        .position(|a| a == flag)
        .and_then(|i| args.get(i + 1).cloned())
        .or_else(|| std::env::var(env).ok())
}

fn main() -> anyhow::Result<()> {
    let run_id = arg("--run-id", "BIKELOOP_RUN_ID").ok_or_else(|| {
        anyhow::anyhow!(
            "usage: pure-pursuit --run-id ID [--scenario FILE] [--report FILE] (or the \
             BIKELOOP_* environment the launcher gives)"
        )
    })?;
    // The stamp rules need the run's rates: its scenario, else the seed's.
    let scenario_path = arg("--scenario", "BIKELOOP_SCENARIO").map(std::path::PathBuf::from);
    let (scenario, _) = runtime::scenario::Scenario::load_or_seed(scenario_path.as_deref())?;
    let rules = shell::StampRules::new(&scenario);
    let mut session = shell::Session::join(&run_id, faults::Node::Controller)?;
    let make = |path| {
        Ok(PurePursuit {
            path,
            progress_m: 0.0,
        })
    };
    let report = shell::serve_controller(&mut session, rules, make, &mut ())?;
    if let Some(path) = arg("--report", "BIKELOOP_REPORT") {
        report.write(std::path::Path::new(&path))?;
    }
    println!("pure-pursuit: stopped ({:?})", session.stop_reason());
    Ok(())
}
