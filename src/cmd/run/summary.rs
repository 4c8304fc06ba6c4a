//! `summary.json` of `bikeloop run` ([`Summary`]) and the table printed from it. Every
//! way a run ends writes one: `completed` and `ended` say how it ended, and the figures are
//! those up to the last scored tick (absent only when the sim itself left no report).

use serde::Serialize;

use crate::launch::launcher::RunEnd;
use runtime::scoring::MissionOutcome;

/// The multi-process part of `summary.json`.
#[derive(Debug, Serialize)]
pub(super) struct Processes {
    pub(super) run_id: String,
    /// The sim loop alone, Start to Finished, without process start-up [s].
    pub(super) loop_wall_time_s: f64,
    /// Sim time over that loop time.
    pub(super) loop_real_time_factor: f64,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub(super) realtime: Option<shell::RealtimeStats>,
    /// Where the run's wall time went.
    pub(super) timings: crate::launch::launcher::Timings,
    pub(super) nodes: Vec<crate::launch::launcher::NodeSummary>,
}

/// `summary.json`.
#[derive(Debug, Serialize)]
pub(super) struct Summary<'a> {
    pub(super) scenario: String,
    pub(super) seed: u64,
    pub(super) mode: &'static str,
    /// The Rerun recording written (`null` with --no-record, or when it could not be).
    pub(super) recording: Option<String>,
    /// Its recording id (the run id when multi-process).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub(super) recording_id: Option<String>,
    #[serde(flatten, skip_serializing_if = "Option::is_none")]
    pub(super) processes: Option<Processes>,
    /// What the scenario's check found worth knowing but not wrong (e.g. no lateral
    /// acceleration margin on the arcs); `bikeloop check` and `plan` print them as warnings.
    pub(super) notes: Vec<String>,
    /// Every waypoint passed, and the run ran to its end.
    pub(super) completed: bool,
    /// How the run ended: `finished` (the sim ended it), `node_failed` or
    /// `startup_failed` (with the node and what it did), `interrupted`.
    pub(super) ended: RunEnd,
    pub(super) wall_time_s: f64,
    pub(super) real_time_factor: f64,
    /// The figures (up to the last scored tick when the run was stopped); absent when the
    /// sim left no report.
    #[serde(flatten, skip_serializing_if = "Option::is_none")]
    pub(super) outcome: Option<&'a MissionOutcome>,
}

impl Summary<'_> {
    /// The printed summary.
    pub(super) fn table(&self, path: &std::path::Path) -> String {
        use std::fmt::Write as _;
        let mut out = String::new();
        if self.ended != RunEnd::Finished {
            let _ = writeln!(
                out,
                "mission `{}` (seed {}, {}): STOPPED - {}",
                self.scenario,
                self.seed,
                self.mode,
                self.ended.message()
            );
        }
        match self.outcome {
            Some(o) => self.figures(&mut out, o),
            None => {
                let _ = writeln!(
                    out,
                    "  no figures: the sim scored no tick (the run ended before its loop began, \
                     or the sim died)"
                );
            }
        }
        self.footer(&mut out, path);
        out
    }

    fn figures(&self, out: &mut String, o: &MissionOutcome) {
        use std::fmt::Write as _;
        if self.ended == RunEnd::Finished {
            let _ = writeln!(
                out,
                "mission `{}` (seed {}, {}): {} - {} of {} waypoints in {:.2} s sim time",
                self.scenario,
                self.seed,
                self.mode,
                if self.completed {
                    "completed"
                } else {
                    "FAILED"
                },
                o.waypoints_reached,
                o.waypoints_total,
                o.sim_time_s
            );
        } else {
            // One headline: the STOPPED one above says why; this is how far it got.
            let _ = writeln!(
                out,
                "  up to the stop: {} of {} waypoints in {:.2} s sim time",
                o.waypoints_reached, o.waypoints_total, o.sim_time_s
            );
        }
        let _ = writeln!(out, "  ended: {:?}", o.end_reason);
        for w in &o.waypoints {
            let _ = writeln!(
                out,
                "  waypoint {}: t {:.2} s, position error {:.3} m, heading error {:.2} deg",
                w.waypoint, w.time_s, w.position_error_m, w.heading_error_deg
            );
        }
        let e = &o.estimator;
        let _ = writeln!(
            out,
            "  EKF: RMSE x {:.3} m, y {:.3} m, heading {:.4} rad; max position error {:.3} m; NEES {:.2} (3 if consistent), NIS {:.2} ({:.3} if consistent under the gate); {} updates ({} inflated by the soft gate), {} gated, {} invalid",
            e.rmse_x_m,
            e.rmse_y_m,
            e.rmse_heading_rad,
            e.max_position_error_m,
            e.nees_mean,
            e.nis_mean,
            e.nis_consistent_mean,
            e.updates,
            e.inflated,
            e.gated,
            e.rejected_invalid
        );
        let c = &o.controller;
        let _ = writeln!(
            out,
            "  tracking (true pose): cross-track RMS {:.3} m, max {:.3} m; control effort {:.1}",
            c.cte_rms_m, c.cte_max_m, c.control_effort
        );
        let slip = &o.slip;
        let _ = writeln!(
            out,
            "  tyres: max slip angle front {:.1} deg, rear {:.1} deg; max slip ratio rear {:.3}; min mu {:.2}; {:.2} s on low friction",
            slip.max_abs_slip_angle_rad[0].to_degrees(),
            slip.max_abs_slip_angle_rad[1].to_degrees(),
            slip.max_abs_slip_ratio_rear,
            slip.min_mu[0].min(slip.min_mu[1]),
            slip.time_on_low_friction_s
        );
        let _ = writeln!(
            out,
            "  dead reckoning from the same odometry: final error {:.3} m, max {:.3} m",
            o.odometry_only_final_error_m, o.odometry_only_max_error_m
        );
        if o.replans > 0 || o.reinitialisations > 0 {
            let _ = writeln!(
                out,
                "  recovery: {} re-plan(s); the EKF re-initialised itself from the lidar {} time(s)",
                o.replans, o.reinitialisations
            );
        }
        for f in &o.faults {
            let e = &f.effects;
            let recovered = f.recovered_after_s.map_or_else(
                || "not recovered".to_owned(),
                |s| format!("recovered after {s:.2} s"),
            );
            let rmse = f
                .position_rmse_in_window_m
                .map_or_else(|| "n/a".to_owned(), |v| format!("{v:.3} m"));
            let _ = writeln!(
                out,
                "  fault {} `{}`: in window {} gated / {} accepted, position RMSE {rmse}; max error {:.3} m, {recovered}",
                f.index, f.spec, f.gated_in_window, f.updates_in_window, f.max_position_error_m
            );
            let mut did = Vec::new();
            for (n, what) in [
                (e.scans_dropped, "scans dropped"),
                (e.observations_removed, "observations removed"),
                (e.observations_corrupted, "observations corrupted"),
                (e.spurious_added, "spurious observations"),
                (e.odometry_samples_altered, "odometry samples altered"),
                (e.samples_frozen, "samples frozen"),
                (e.samples_delayed, "samples delayed"),
                (e.messages_dropped, "messages dropped"),
                (e.messages_delayed, "messages delayed"),
                (f.braked_ticks, "ticks braking for a stale estimate"),
            ] {
                if n > 0 {
                    did.push(format!("{n} {what}"));
                }
            }
            if let Some(d) = f.detected_after_s {
                did.push(format!("divergence detected {d:.2} s after the start"));
            }
            if let Some(r) = f.reinitialised_after_s {
                did.push(format!("EKF re-initialised {r:.2} s after the start"));
            }
            if f.relapses > 0 {
                let last = f.last_recovered_after_s.map_or_else(
                    || "not recovered again".to_owned(),
                    |s| format!("last recovered {s:.2} s after the window"),
                );
                did.push(format!(
                    "{} relapse(s) after recovering: {:.2} s beyond 1 m, max {:.3} m, {last}",
                    f.relapses, f.relapsed_for_s, f.max_error_after_recovery_m
                ));
            }
            if !did.is_empty() {
                let _ = writeln!(out, "      {}", did.join(", "));
            }
        }
        let _ = writeln!(
            out,
            "  wall time {:.3} s, {:.0}x real time; trajectory hash {}",
            self.wall_time_s, self.real_time_factor, o.trajectory_hash
        );
    }

    fn footer(&self, out: &mut String, path: &std::path::Path) {
        use std::fmt::Write as _;
        if let Some(processes) = &self.processes {
            if processes.loop_wall_time_s.is_finite() {
                let _ = writeln!(
                    out,
                    "  processes (run id {}): the lockstep loop took {:.3} s, {:.0}x real time; the rest was start-up",
                    processes.run_id, processes.loop_wall_time_s, processes.loop_real_time_factor
                );
            } else {
                let _ = writeln!(
                    out,
                    "  processes (run id {}): the lockstep loop never ran",
                    processes.run_id
                );
            }
            for node in &processes.nodes {
                let dropped: u64 = node.topics.values().map(|c| c.dropped).sum();
                let rejected: u64 = node.topics.values().map(|c| c.rejected).sum();
                let exit = match (node.exit, node.name.as_str()) {
                    (Some(exit), _) => exit.to_string(),
                    (None, "launcher") => "this process".to_owned(),
                    (None, _) => "external".to_owned(),
                };
                let _ = writeln!(
                    out,
                    "    {:<10} {exit}; {dropped} dropped, {rejected} rejected{}",
                    node.name,
                    if node.taken_by == "builtin" || node.taken_by == "external" {
                        String::new()
                    } else {
                        format!(" ({})", node.taken_by)
                    }
                );
            }
            if let Some(rt) = &processes.realtime {
                let _ = writeln!(
                    out,
                    "  real time x{}: sensor-to-command latency p50 {:.3} ms, p99 {:.3} ms; {} deadline misses, {} late ticks",
                    rt.speed,
                    rt.latency_p50_ms,
                    rt.latency_p99_ms,
                    rt.deadline_misses,
                    rt.late_ticks
                );
            }
        }
        for note in &self.notes {
            let _ = writeln!(out, "  note: {note}");
        }
        let _ = writeln!(out, "  wrote {}", path.display());
        if let Some(recording) = &self.recording {
            let _ = writeln!(
                out,
                "  recording: {recording} (open it with `rerun {recording}`)"
            );
        }
    }
}
