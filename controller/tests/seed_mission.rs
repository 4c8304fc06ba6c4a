//! THE ACCEPTANCE TEST: the seed mission (start (0, 10, 0°); waypoints (60, 60, 45°),
//! (80, 120, 30°), (150, 70, −90°), (100, 30, −120°), (50, 0, −180°)), planned by
//! `planner::MissionPlan` with ρ = 5 m and followed at v = 5 m/s with κ = 2,
//! u_max = 5 m/s² (zero lateral-acceleration margin on the arcs: v²/ρ = u_max) by
//! a `sim::unicycle::Unicycle` at dt = 0.01 s, the follower fed the TRUE pose.
//! Every waypoint must be passed within 0.5 m and 10°, cross-track RMS ≤ 0.1 m,
//! for both laws with their default tuning. Run with `--nocapture` for the figures.

mod common;

use common::{LAWS, config, drive};
use controller::{Law, TrackingSummary};
use planner::{MissionConfig, MissionPlan, PlannerConfig};

/// The seed report's mission as the built-in scenario states it (`scenarios/seed.toml`):
/// start (0, 10, 0°), five waypoints, 5 m/s (waypoint 4's heading is the table's −120°).
fn seed_mission() -> MissionConfig {
    let seed: toml::Table = toml::from_str(include_str!("../../scenarios/seed.toml")).unwrap();
    seed["mission"].clone().try_into().unwrap()
}

fn report(law: Law, summary: &TrackingSummary) {
    println!(
        "{law:?}: cte RMS {:.4} m, cte max {:.4} m, effort {:.1} m²/s³, {:.2} s",
        summary.cte_rms_m, summary.cte_max_m, summary.control_effort, summary.duration_s
    );
    for pass in &summary.waypoints {
        println!(
            "  waypoint {} (s = {:7.2} m, t = {:6.2} s): position error {:.4} m, heading error {:+.3}°",
            pass.index + 1,
            pass.s_m,
            pass.time_s,
            pass.position_error_m,
            pass.heading_error_rad.to_degrees()
        );
    }
}

#[test]
fn seed_mission_is_followed_by_both_laws() {
    let mission = seed_mission();
    let plan = MissionPlan::plan(&mission, &PlannerConfig { turn_radius: 5.0 }).unwrap();
    let path = plan.path();
    println!(
        "seed mission path: {:.2} m in {} segments",
        path.length_m(),
        path.segments.len()
    );
    let start = mission.start.to_pose();
    for law in LAWS {
        let config = config(law);
        assert_eq!(
            (config.gain, config.max_lateral_accel),
            (2.0, 5.0),
            "the seed's κ and u_max"
        );
        let run = drive(&path, &config, start, mission.speed, 300.0);
        let summary = &run.summary;
        report(law, summary);
        assert!(
            run.last().finished,
            "{law:?} did not reach the end: {:?}",
            run.last()
        );
        assert_eq!(
            summary.waypoints.len(),
            5,
            "{law:?}: all five waypoints passed"
        );
        for pass in &summary.waypoints {
            assert!(pass.position_error_m <= 0.5, "{law:?}: {pass:?}");
            assert!(
                pass.heading_error_rad.abs() <= 10f64.to_radians(),
                "{law:?}: {pass:?}"
            );
        }
        assert!(
            summary.cte_rms_m <= 0.1,
            "{law:?}: cte RMS {}",
            summary.cte_rms_m
        );
        // The run takes about the path's length at 5 m/s.
        let expected_s = path.length_m() / mission.speed;
        assert!(
            (summary.duration_s - expected_s).abs() < 0.5,
            "{law:?}: {} s",
            summary.duration_s
        );
    }
}
