//! Tests of `planner::mission`: the seed mission planned with all six words
//! against the seed's RSR-only construction, the chained `Path`, validation
//! messages, and the TOML form of the configuration sections.

use geometry::{Pose, wrap_angle};
use planner::{
    ConfigError, DubinsPath, MissionConfig, MissionPlan, PlanError, PlannerConfig, PoseConfig, Word,
};

fn pose(x: f64, y: f64, heading_deg: f64) -> PoseConfig {
    PoseConfig { x, y, heading_deg }
}

/// The seed report's mission as the built-in scenario states it (`scenarios/seed.toml`):
/// start (0, 10, 0°), five waypoints, 5 m/s (waypoint 4's heading is the table's −120°).
fn seed_mission() -> MissionConfig {
    let seed: toml::Table = toml::from_str(include_str!("../../scenarios/seed.toml")).unwrap();
    seed["mission"].clone().try_into().unwrap()
}

fn plan(mission: &MissionConfig, planner: &PlannerConfig) -> MissionPlan {
    MissionPlan::plan(mission, planner).unwrap_or_else(|e| panic!("{e}"))
}

#[test]
fn seed_mission_is_shorter_than_the_seed_rsr_construction() {
    let mission = seed_mission();
    let plan = plan(&mission, &PlannerConfig::default());
    assert_eq!(plan.legs.len(), 5);
    let poses = mission.poses();
    for (i, leg) in plan.legs.iter().enumerate() {
        let rsr =
            DubinsPath::with_word(leg.start(), leg.goal(), 5.0, Word::Rsr).map(|p| p.length_m());
        println!(
            "leg {i}: {} {:8.3} m  segments {:?}  (RSR {:8.3} m)",
            leg.word(),
            leg.length_m(),
            leg.segments_m().map(|l| (l * 1e3).round() / 1e3),
            rsr.unwrap_or(f64::NAN)
        );
        assert_eq!((leg.start(), leg.goal()), (poses[i], poses[i + 1]));
        // Each leg is the shortest of the six words.
        let brute = Word::ALL
            .iter()
            .filter_map(|&w| DubinsPath::with_word(leg.start(), leg.goal(), 5.0, w))
            .map(|p| p.length_m())
            .fold(f64::INFINITY, f64::min);
        assert!((leg.length_m() - brute).abs() < 1e-9, "leg {i}");
        assert!(rsr.is_some_and(|r| leg.length_m() <= r + 1e-9), "leg {i}");
    }
    let (total_m, rsr_total_m) = (plan.total_length_m(), plan.seed_rsr_total_length_m());
    println!("total {total_m:.3} m, seed RSR-only total {rsr_total_m:.3} m");
    assert!(total_m < rsr_total_m, "{total_m} vs {rsr_total_m}");
    // Every leg is at least the straight-line distance between its poses.
    let chord_m: f64 = poses
        .windows(2)
        .map(|w| w[0].position().distance_to(w[1].position()))
        .sum();
    assert!(total_m >= chord_m, "{total_m} < {chord_m}");
}

#[test]
fn seed_mission_path_is_continuous_and_ends_on_the_last_waypoint() {
    let plan = plan(&seed_mission(), &PlannerConfig::default());
    let path = plan.path();
    assert_eq!(path.segments.len(), 15);
    assert!((path.length_m() - plan.total_length_m()).abs() < 1e-9);
    for (i, pair) in path.segments.windows(2).enumerate() {
        let gap_m = pair[0]
            .end_pose()
            .position()
            .distance_to(pair[1].start_pose().position());
        assert!(gap_m < 1e-9, "joint {i}: gap {gap_m}");
    }
    // waypoint_s_m: cumulative leg lengths, and the path is at each waypoint there.
    let mut s_m = 0.0;
    for (leg, (&waypoint_s_m, waypoint)) in plan
        .legs
        .iter()
        .zip(path.waypoint_s_m.iter().zip(&seed_mission().waypoints))
    {
        s_m += leg.length_m();
        assert!((waypoint_s_m - s_m).abs() < 1e-9);
        let at = path.pose_at(waypoint_s_m).unwrap_or_default();
        let expected = waypoint.to_pose();
        assert!(
            at.position().distance_to(expected.position()) < 1e-8,
            "{at:?} vs {expected:?}"
        );
    }
    let end = path.pose_at(path.length_m()).unwrap_or_default();
    let goal = Pose::from_degrees(50.0, 0.0, -180.0);
    assert!(
        end.position().distance_to(goal.position()) < 1e-9,
        "{end:?}"
    );
    assert!(
        wrap_angle(end.heading - goal.heading).abs() < 1e-9,
        "{end:?}"
    );
}

#[test]
fn validation_names_the_key() {
    let planner = PlannerConfig::default();
    let cases: Vec<(MissionConfig, &str)> = vec![
        (
            MissionConfig {
                waypoints: vec![],
                ..seed_mission()
            },
            "mission.waypoints",
        ),
        (
            MissionConfig {
                speed: 0.0,
                ..seed_mission()
            },
            "mission.speed",
        ),
        (
            MissionConfig {
                speed: f64::INFINITY,
                ..seed_mission()
            },
            "mission.speed",
        ),
        (
            MissionConfig {
                start: pose(f64::NAN, 0.0, 0.0),
                ..seed_mission()
            },
            "mission.start.x",
        ),
        (
            {
                let mut m = seed_mission();
                m.waypoints[2].x = f64::NAN;
                m
            },
            "mission.waypoints[2].x",
        ),
        (
            {
                let mut m = seed_mission();
                m.waypoints[4].heading_deg = f64::NEG_INFINITY;
                m
            },
            "mission.waypoints[4].heading_deg",
        ),
        // regression: huge coordinates planned an `inf` total and exited 0.
        (
            {
                let mut m = seed_mission();
                m.waypoints[1].x = 1e308;
                m
            },
            "mission.waypoints[1].x",
        ),
        (
            {
                let mut m = seed_mission();
                m.start.heading_deg = 1e300;
                m
            },
            "mission.start.heading_deg",
        ),
        (
            MissionConfig {
                speed: 1e9,
                ..seed_mission()
            },
            "mission.speed",
        ),
    ];
    for (mission, key) in cases {
        let error = mission.validate().err();
        assert_eq!(error.as_ref().map(ConfigError::key), Some(key), "{error:?}");
        let message = error.map(|e| e.to_string()).unwrap_or_default();
        assert!(
            message.starts_with(key) && message.contains("must be"),
            "{message}"
        );
        let plan_error = MissionPlan::plan(&mission, &planner).err();
        assert!(
            matches!(plan_error, Some(PlanError::Config(ref e)) if e.key() == key),
            "{plan_error:?}"
        );
    }
    // Why a turn radius is refused (empty when it is accepted).
    let radius_refusal = |turn_radius: f64| {
        PlannerConfig { turn_radius }
            .validate()
            .err()
            .map(|e| e.to_string())
            .unwrap_or_default()
    };
    for radius in [0.0, -1.0, f64::NAN] {
        let message = radius_refusal(radius);
        assert!(
            message.starts_with("planner.turn_radius must be finite and > 0 (got"),
            "{message}"
        );
    }
    assert_eq!(
        radius_refusal(-1.0),
        "planner.turn_radius must be finite and > 0 (got -1)"
    );
    // regression: a subnormal radius passed `check` but failed to plan with a misleading message.
    for radius in [1e-310, 1e9] {
        let message = radius_refusal(radius);
        assert!(
            message.starts_with("planner.turn_radius must be between"),
            "{message}"
        );
    }
    assert_eq!(seed_mission().validate(), Ok(()));
    assert_eq!(PlannerConfig::default().validate(), Ok(()));
}

#[test]
fn toml_round_trip_and_unknown_keys() {
    let text = r#"
        [mission]
        speed = 5.0
        start = { x = 0.0, y = 10.0, heading_deg = 0.0 }
        waypoints = [
            { x = 60.0, y = 60.0, heading_deg = 45.0 },
            { x = 80.0, y = 120.0, heading_deg = 30.0 },
            { x = 150.0, y = 70.0, heading_deg = -90.0 },
            { x = 100.0, y = 30.0, heading_deg = -120.0 },
            { x = 50.0, y = 0.0, heading_deg = -180.0 },
        ]

        [planner]
        turn_radius = 5.0
    "#;
    #[derive(Debug, PartialEq, serde::Deserialize, serde::Serialize)]
    struct File {
        mission: MissionConfig,
        #[serde(default)]
        planner: PlannerConfig,
    }
    let file: File = toml::from_str(text).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(file.mission, seed_mission());
    assert_eq!(file.planner, PlannerConfig { turn_radius: 5.0 });
    let written = toml::to_string(&file).unwrap_or_else(|e| panic!("{e}"));
    let back: File = toml::from_str(&written).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(back, file);

    // [planner] may be omitted or empty: the default radius is 5 m.
    let empty: PlannerConfig = toml::from_str("").unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(empty.turn_radius, 5.0);

    // Unknown keys are errors naming the key.
    let typo = toml::from_str::<PlannerConfig>("turn_radiuss = 4.0")
        .err()
        .map(|e| e.to_string());
    assert!(
        typo.as_deref().is_some_and(|m| m.contains("turn_radiuss")),
        "{typo:?}"
    );
    let pose_typo = toml::from_str::<PoseConfig>("x = 1.0\ny = 2.0\nheading = 3.0")
        .err()
        .map(|e| e.to_string());
    assert!(
        pose_typo.as_deref().is_some_and(|m| m.contains("heading")),
        "{pose_typo:?}"
    );
    let mission_typo = text.replace("speed = 5.0", "speed = 5.0\nsped = 4.0");
    let error = toml::from_str::<File>(&mission_typo)
        .err()
        .map(|e| e.to_string());
    assert!(
        error.as_deref().is_some_and(|m| m.contains("sped")),
        "{error:?}"
    );

    // TOML can spell NaN; validation catches it with the key.
    let nan: PlannerConfig = toml::from_str("turn_radius = nan").unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(
        nan.validate().err().map(|e| e.key().to_owned()),
        Some("planner.turn_radius".to_owned())
    );
}

#[test]
fn heading_deg_converts_to_radians() {
    let p = pose(1.0, -2.0, -120.0).to_pose();
    assert_eq!((p.x, p.y), (1.0, -2.0));
    assert!((p.heading + 2.0 * std::f64::consts::PI / 3.0).abs() < 1e-15);
}

#[test]
fn through_the_mission_poses_equals_the_mission_plan() {
    let mission = seed_mission();
    let planner = PlannerConfig::default();
    let plan = MissionPlan::plan(&mission, &planner).unwrap_or_else(|e| panic!("{e}"));
    let through = MissionPlan::through(&mission.poses(), planner.turn_radius)
        .unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(through, plan);
    // A re-plan from somewhere else reaches the remaining waypoints in order.
    let from = geometry::Pose::new(70.0, 90.0, 1.0);
    let rest: Vec<_> = std::iter::once(from)
        .chain(mission.poses().into_iter().skip(3))
        .collect();
    let replan = MissionPlan::through(&rest, 5.0).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(replan.legs.len(), 3);
    assert!(
        MissionPlan::through(&rest[..1], 5.0).is_err(),
        "one pose is no path"
    );
}
