//! Closed-loop behaviour of `PathFollower` on hand-built paths (no Dubins solver):
//! line convergence in every direction, orbits, segment switching by progress,
//! saturation and angle wrapping. Both laws, the follower fed the true pose.

mod common;

use std::f64::consts::{FRAC_PI_2, PI};

use common::{LAWS, config, drive};
use controller::{ControllerConfig, Law, PathFollower};
use geometry::{Point, Pose, wrap_angle};
use planner::{Path, Segment};

fn single(segment: Segment) -> Path {
    Path {
        segments: vec![segment],
        waypoint_s_m: vec![segment.length_m()],
    }
}

/// Straight lines through `corners`, a waypoint at the end of each.
fn polyline(corners: &[(f64, f64)]) -> Path {
    let segments: Vec<Segment> = corners
        .windows(2)
        .map(|pair| {
            Segment::line(
                Point::new(pair[0].0, pair[0].1),
                Point::new(pair[1].0, pair[1].1),
            )
        })
        .collect();
    let waypoint_s_m = segments
        .iter()
        .scan(0.0, |s_m, segment| {
            *s_m += segment.length_m();
            Some(*s_m)
        })
        .collect();
    Path {
        segments,
        waypoint_s_m,
    }
}

/// Starts 3 m to the left of a 150 m line and checks convergence to < 0.05 m.
fn converges_from_3m_offset(start: Point, heading_rad: f64) {
    let end = start.offset(heading_rad, 150.0);
    let path = single(Segment::line(start, end));
    let offset = start.offset(heading_rad + FRAC_PI_2, 3.0);
    for law in LAWS {
        let run = drive(
            &path,
            &config(law),
            Pose::new(offset.x, offset.y, heading_rad),
            5.0,
            60.0,
        );
        let first = run.guidance[0];
        assert!(
            (first.cross_track_m - 3.0).abs() < 1e-9,
            "{law:?}: starts 3 m left: {first:?}"
        );
        assert!(run.last().finished, "{law:?} did not finish the line");
        let settled = run.cte_max_after(60.0);
        assert!(
            settled < 0.05,
            "{law:?} heading {heading_rad}: |cte| {settled} after 60 m"
        );
        // Overshoot to the other side, carrot chasing only (NLGL starts outside its
        // linear regime here; `nlgl_overshoot_in_its_linear_regime` bounds it inside).
        // Linearised on a line (carrot.rs module doc) the law is ë + κė + (κv/δ)e = 0 with
        // ζ = ½√(κδ/v) = 1/√2 for κ = 2 1/s, δ = 5 m, v = 5 m/s. Released from e₀ with
        // ė = 0 (heading along the line), a second-order system overshoots by
        // e₀·exp(−ζπ/√(1−ζ²)) = 3 m · e^−π = 0.130 m. The real law restores less than the
        // linear one (|atan x| ≤ |x|, and u saturates at 5 m/s²) with the same damping, so
        // it overshoots less; 20 % is left for the 100 Hz update.
        if law == Law::Carrot {
            let overshoot = overshoot_m(&run);
            let allowed = 1.2 * 3.0 * (-PI).exp();
            assert!(
                overshoot < allowed,
                "{law:?} heading {heading_rad}: overshoot {overshoot} > {allowed}"
            );
        }
    }
}

/// Largest excursion to the right of the line [m] (the side opposite a start on the left).
fn overshoot_m(run: &common::Run) -> f64 {
    run.guidance
        .iter()
        .map(|g| -g.cross_track_m)
        .fold(0.0, f64::max)
}

/// NLGL linearised on a line (nlgl.rs module doc): ë + (2v/L1)ė + (2v²/L1²)e = 0, ζ = 1/√2
/// for any v and L1. Started 0.5 m left of the line (e/L1 = 1/3, where sin and asin are
/// within 2 % of linear) with ė = 0, the overshoot is e₀·e^−π = 0.0216 m; 20 % is left for
/// the residual non-linearity and the 100 Hz update.
#[test]
fn nlgl_overshoot_in_its_linear_regime() {
    let start = Point::new(10.0, 20.0);
    let path = single(Segment::line(start, start.offset(0.4, 150.0)));
    let offset = start.offset(0.4 + FRAC_PI_2, 0.5);
    let run = drive(
        &path,
        &config(Law::Nlgl),
        Pose::new(offset.x, offset.y, 0.4),
        5.0,
        60.0,
    );
    let overshoot = overshoot_m(&run);
    let linear_m = 0.5 * (-PI).exp();
    assert!(overshoot > 0.5 * linear_m, "underdamped: {overshoot}");
    assert!(overshoot < 1.2 * linear_m, "overshoot {overshoot}");
}

/// Settled cross-track error [m] on a long line when the robot slides at a constant
/// sideslip β (its velocity β left of its heading), mean over the last 50 m.
fn settled_cte_sliding(config: &ControllerConfig, sideslip_rad: f64) -> f64 {
    let start = Point::new(-40.0, 5.0);
    let heading_rad = -0.7;
    let path = single(Segment::line(start, start.offset(heading_rad, 200.0)));
    let run = common::drive_sliding(
        &path,
        config,
        Pose::new(start.x, start.y, heading_rad),
        5.0,
        60.0,
        sideslip_rad,
    );
    let settled: Vec<f64> = run
        .guidance
        .iter()
        .filter(|g| g.progress_m >= 150.0 && !g.finished)
        .map(|g| g.cross_track_m)
        .collect();
    assert!(settled.len() > 100, "did not reach the last 50 m");
    settled.iter().sum::<f64>() / settled.len() as f64
}

/// Under a steady sideslip β the heading law's equilibrium points the HEADING at the
/// target, so the velocity, β off it, is parallel to the line only off it: the carrot
/// (δ ahead on the line) is then seen at −β from the course, atan(e/δ) = β, e = δ tan β;
/// NLGL's target (on the L1 circle) at asin(e/L1) = β, e = L1 sin β; both left of the
/// line for β > 0. Pointing with the course, the equilibrium is on the line (e = 0).
#[test]
fn sideslip_offsets_the_heading_law_and_not_the_course_law() {
    let sideslip_rad = 3f64.to_radians();
    let heading_law = |law| ControllerConfig {
        max_course_sideslip_deg: 0.0,
        ..config(law)
    };
    let carrot = settled_cte_sliding(&heading_law(Law::Carrot), sideslip_rad);
    let carrot_theory = 5.0 * sideslip_rad.tan();
    assert!(
        (carrot - carrot_theory).abs() < 0.01 * carrot_theory,
        "carrot, heading: {carrot} m, theory {carrot_theory} m"
    );
    let nlgl = settled_cte_sliding(&heading_law(Law::Nlgl), sideslip_rad);
    let nlgl_theory = 1.5 * sideslip_rad.sin();
    assert!(
        (nlgl - nlgl_theory).abs() < 0.01 * nlgl_theory,
        "NLGL, heading: {nlgl} m, theory {nlgl_theory} m"
    );
    for law in LAWS {
        let course = settled_cte_sliding(&config(law), sideslip_rad);
        assert!(course.abs() < 1e-3, "{law:?}, course: {course} m");
    }
}

#[test]
fn line_plus_x_converges() {
    converges_from_3m_offset(Point::new(100.0, 50.0), 0.0);
}

#[test]
fn line_minus_x_converges() {
    converges_from_3m_offset(Point::new(100.0, 50.0), PI);
}

#[test]
fn line_plus_y_converges() {
    converges_from_3m_offset(Point::new(-20.0, -70.0), FRAC_PI_2);
}

#[test]
fn line_diagonal_converges() {
    converges_from_3m_offset(Point::new(10.0, 10.0), -0.75 * PI);
}

#[test]
fn line_tracking_is_the_same_in_every_direction() {
    // Rotating and translating the line and the start rotates the whole run: the
    // cross-track history must not depend on the direction (the seed's x-based
    // logic broke for −x).
    for law in LAWS {
        let runs: Vec<Vec<f64>> = [0.0, 0.9, PI, -FRAC_PI_2, -2.5]
            .into_iter()
            .map(|heading_rad| {
                let start = Point::new(-7.0, 13.0);
                let path = single(Segment::line(start, start.offset(heading_rad, 60.0)));
                let offset = start.offset(heading_rad - FRAC_PI_2, 2.0);
                let run = drive(
                    &path,
                    &config(law),
                    Pose::new(offset.x, offset.y, heading_rad),
                    5.0,
                    20.0,
                );
                run.guidance.iter().map(|g| g.cross_track_m).collect()
            })
            .collect();
        for other in &runs[1..] {
            assert_eq!(other.len(), runs[0].len(), "{law:?}: same number of steps");
            let worst = runs[0]
                .iter()
                .zip(other)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
            // Rounding only: the course is the bearing of a 1 m chord between positions
            // some 60 m from the origin, so each update's pointing angle carries about
            // 1e-14 rad of rounding that the closed loop accumulates over 2,000 updates
            // (1.9e-9 m seen); the seed's direction bug was of the order of metres.
            assert!(
                worst < 1e-7,
                "{law:?}: cross-track histories differ by {worst}"
            );
        }
    }
}

#[test]
fn regression_line_heading_minus_x_switches_by_progress() {
    // The seed switched segments with `x < x_f`, which is wrong for lines heading −x.
    let path = polyline(&[(100.0, 20.0), (50.0, 20.0), (0.0, 20.0)]);
    for law in LAWS {
        let run = drive(&path, &config(law), Pose::new(100.0, 23.0, PI), 5.0, 40.0);
        let switch = run
            .guidance
            .iter()
            .position(|g| g.segment_idx == 1)
            .expect("switches");
        assert!(run.guidance[..switch].iter().all(|g| g.segment_idx == 0));
        assert!(
            run.guidance[switch..].iter().all(|g| g.segment_idx == 1),
            "{law:?}: never back"
        );
        // The switch comes when the progress passes 50 m, i.e. at x just below 50.
        let x_at_switch = run.guidance[switch].estimate.x;
        assert!(
            (49.94..=50.0).contains(&x_at_switch),
            "{law:?}: switched at x = {x_at_switch}"
        );
        assert!((run.guidance[switch].progress_m - 50.0).abs() < 0.06);
        let end = run.last();
        assert!(
            end.finished && end.estimate.x <= 0.0 && end.estimate.x > -0.06,
            "{law:?}: {end:?}"
        );
        assert!(run.cte_max_after(40.0) < 0.05, "{law:?}");
    }
}

/// A 270° orbit of radius 10 m, started 1 m off it; converges to < 0.05 m.
fn orbit_converges(sweep_rad: f64, start_offset_m: f64) {
    let arc = Segment::arc(Point::new(30.0, -40.0), 10.0, 0.3, sweep_rad);
    let path = single(arc);
    let on_path = arc.start_pose();
    let start = on_path
        .position()
        .offset(on_path.heading + FRAC_PI_2, start_offset_m);
    // Carrot: the lead angle without steady-state offset, λ = 2v/(κρ) = 2·5/(2·10) = 0.5 rad.
    let carrot = ControllerConfig {
        lead_angle_deg: 0.5f64.to_degrees(),
        ..config(Law::Carrot)
    };
    for config in [carrot, config(Law::Nlgl)] {
        let run = drive(
            &path,
            &config,
            Pose::new(start.x, start.y, on_path.heading),
            5.0,
            30.0,
        );
        assert!((run.guidance[0].cross_track_m - start_offset_m).abs() < 1e-9);
        assert!(
            run.last().finished,
            "{:?} did not finish the orbit",
            config.law
        );
        let settled = run.cte_max_after(0.5 * arc.length_m());
        assert!(
            settled < 0.05,
            "{:?} sweep {sweep_rad}: |cte| {settled}",
            config.law
        );
        let max_u = run
            .guidance
            .iter()
            .map(|g| g.lateral_accel_mps2.abs())
            .fold(0.0, f64::max);
        assert!(max_u <= 5.0 + 1e-12);
    }
}

#[test]
fn orbit_left_converges_from_outside() {
    orbit_converges(1.5 * PI, -1.0); // right of a left turn = outside
}

#[test]
fn orbit_right_converges_from_outside() {
    orbit_converges(-1.5 * PI, 1.0); // left of a right turn = outside
}

#[test]
fn orbit_left_converges_from_inside() {
    orbit_converges(1.5 * PI, 1.0);
}

#[test]
fn orbit_right_converges_from_inside() {
    orbit_converges(-1.5 * PI, -1.0);
}

/// Line → left quarter arc → zero-length line → line, tangent-continuous.
fn line_arc_line() -> Path {
    Path {
        segments: vec![
            Segment::line(Point::new(0.0, 0.0), Point::new(20.0, 0.0)),
            Segment::arc(Point::new(20.0, 10.0), 10.0, -FRAC_PI_2, FRAC_PI_2),
            Segment::line(Point::new(30.0, 10.0), Point::new(30.0, 10.0)),
            Segment::line(Point::new(30.0, 10.0), Point::new(30.0, 40.0)),
        ],
        waypoint_s_m: vec![20.0 + 5.0 * PI, 50.0 + 5.0 * PI],
    }
}

#[test]
fn segments_switch_by_progress_and_skip_zero_length() {
    let path = line_arc_line();
    let boundaries_m = [20.0, 20.0 + 5.0 * PI];
    for law in LAWS {
        let carrot_lead = 0.5f64.to_degrees(); // matched to ρ = 10 (see orbit tests)
        let config = ControllerConfig {
            lead_angle_deg: carrot_lead,
            ..config(law)
        };
        let run = drive(&path, &config, Pose::new(0.0, 0.0, 0.0), 5.0, 30.0);
        let indices: Vec<usize> = run.guidance.iter().map(|g| g.segment_idx).collect();
        assert!(
            indices.windows(2).all(|w| w[0] <= w[1]),
            "{law:?}: index went back"
        );
        assert!(
            !indices.contains(&2),
            "{law:?}: the zero-length segment is stepped over"
        );
        assert_eq!(indices.last(), Some(&3));
        for (k, boundary_m) in boundaries_m.into_iter().enumerate() {
            let entering = if k == 0 { 1 } else { 3 };
            let first = run
                .guidance
                .iter()
                .find(|g| g.segment_idx == entering)
                .expect("entered");
            assert!(
                (first.progress_m - boundary_m).abs() < 0.1,
                "{law:?}: entered segment {entering} at s = {} (boundary {boundary_m})",
                first.progress_m
            );
        }
        assert!(
            run.summary.cte_max_m < 0.3,
            "{law:?}: cte max {}",
            run.summary.cte_max_m
        );
        assert_eq!(run.summary.waypoints.len(), 2);
    }
}

#[test]
fn cutting_a_sharp_corner_switches_to_the_next_line() {
    // A 90° corner, not turnable on the spot. NLGL cuts inside it, never passes the
    // first line's end, and must still switch (by the corner rule); carrot chasing
    // overshoots past the end and switches there.
    let path = polyline(&[(0.0, 0.0), (30.0, 0.0), (30.0, 60.0)]);
    for law in LAWS {
        let run = drive(&path, &config(law), Pose::new(0.0, 0.0, 0.0), 5.0, 40.0);
        assert!(run.last().finished, "{law:?} stuck: {:?}", run.last());
        let switch = run
            .guidance
            .iter()
            .find(|g| g.segment_idx == 1)
            .expect("switches");
        match law {
            Law::Nlgl => assert!(
                switch.estimate.x < 30.0 && switch.estimate.y > 0.0,
                "{switch:?}"
            ),
            Law::Carrot => assert!((30.0..30.06).contains(&switch.estimate.x), "{switch:?}"),
        }
        assert!(
            run.cte_max_after(75.0) < 0.05,
            "{law:?}: {}",
            run.cte_max_after(75.0)
        );
    }
    // The corner rule by hand: at (28, 3) the robot is 3 m from the first line and
    // 2 m from the second, 3 m along it: switch, although it is 2 m short of x = 30.
    let mut follower = PathFollower::new(path, &ControllerConfig::default()).unwrap();
    assert_eq!(
        follower
            .update(Pose::new(28.0, 1.0, FRAC_PI_2), 5.0)
            .segment_idx,
        0
    );
    assert_eq!(
        follower
            .update(Pose::new(28.0, 3.0, FRAC_PI_2), 5.0)
            .segment_idx,
        1
    );
}

#[test]
fn segment_index_never_goes_back() {
    let path = line_arc_line();
    let mut follower = PathFollower::new(path, &ControllerConfig::default()).unwrap();
    assert_eq!(
        follower.update(Pose::new(5.0, 0.0, 0.0), 5.0).segment_idx,
        0
    );
    assert_eq!(
        follower.update(Pose::new(20.5, 0.0, 0.0), 5.0).segment_idx,
        1
    );
    // Back at the start of the path (e.g. a jumpy estimate): still on the arc.
    let g = follower.update(Pose::new(1.0, 0.0, 0.0), 5.0);
    assert_eq!(g.segment_idx, 1);
    assert!(
        g.progress_m >= 20.0,
        "progress never before the active segment: {g:?}"
    );
}

#[test]
fn saturation_is_respected() {
    // 30 m to the right of a +x line, heading the wrong way (−x).
    let path = single(Segment::line(Point::new(0.0, 0.0), Point::new(300.0, 0.0)));
    for law in LAWS {
        let run = drive(&path, &config(law), Pose::new(0.0, -30.0, PI), 5.0, 80.0);
        assert!(
            run.guidance[0].saturated,
            "{law:?}: first command must be clipped"
        );
        for g in &run.guidance {
            assert!(g.lateral_accel_mps2.abs() <= 5.0 + 1e-12, "{law:?}: {g:?}");
            assert!((g.command.omega_radps * g.command.v_mps).abs() <= 5.0 + 1e-12);
        }
        assert!(
            run.last().finished && run.cte_max_after(200.0) < 0.05,
            "{law:?}"
        );
    }
}

#[test]
fn heading_error_is_wrapped_across_pi() {
    // Line heading −x; robot 0.3 m to its right (y = +0.3) heading 179°. The line of
    // sight to the target points at about −176°: a small LEFT turn (towards −y),
    // not the −355° a plain difference gives (which would saturate to the right).
    let path = single(Segment::line(Point::new(0.0, 0.0), Point::new(-100.0, 0.0)));
    let robot = Pose::from_degrees(-10.0, 0.3, 179.0);

    let mut carrot = PathFollower::new(path.clone(), &config(Law::Carrot)).unwrap();
    let g = carrot.update(robot, 5.0);
    // Carrot at (−15, 0): ψ_d − ψ = atan(0.3/5) + 1°;  u = κ v (ψ_d − ψ).
    let expected = 2.0 * 5.0 * ((0.3f64 / 5.0).atan() + 1.0f64.to_radians());
    assert!(
        (g.lateral_accel_mps2 - expected).abs() < 1e-12,
        "carrot u {}",
        g.lateral_accel_mps2
    );
    assert!((g.cross_track_m + 0.3).abs() < 1e-12);

    let nlgl_config = ControllerConfig {
        lookahead_m: 2.5,
        ..config(Law::Nlgl)
    };
    let mut nlgl = PathFollower::new(path, &nlgl_config).unwrap();
    let g = nlgl.update(robot, 5.0);
    // Target where the L1 = 2.5 circle cuts the line ahead: 10 + √(2.5² − 0.3²) along.
    let ahead_m = (2.5f64 * 2.5 - 0.09).sqrt();
    let eta = (0.3 / ahead_m).atan() + 1.0f64.to_radians();
    let expected = 2.0 * 25.0 * eta.sin() / 2.5;
    assert!(
        (g.lateral_accel_mps2 - expected).abs() < 1e-12,
        "nlgl u {}",
        g.lateral_accel_mps2
    );
    assert!(
        (wrap_angle(robot.position().bearing_to(g.target)) + PI - (0.3 / ahead_m).atan()).abs()
            < 1e-12
    );
}

#[test]
fn finished_keeps_the_heading() {
    let path = single(Segment::line(Point::new(0.0, 0.0), Point::new(10.0, 0.0)));
    let mut follower = PathFollower::new(path, &ControllerConfig::default()).unwrap();
    let g = follower.update(Pose::new(10.2, 0.5, 0.3), 5.0);
    assert!(g.finished);
    assert_eq!(g.command.omega_radps, 0.0);
    assert_eq!(g.command.v_mps, 5.0);
    assert!((g.progress_m - 10.2).abs() < 1e-12);
}

#[test]
fn invalid_inputs_are_refused_or_harmless() {
    let empty = Path::default();
    assert_eq!(
        PathFollower::new(empty, &ControllerConfig::default()).unwrap_err(),
        controller::ConfigError::EmptyPath
    );
    let bad_arc = single(Segment::arc(Point::new(0.0, 0.0), -1.0, 0.0, 1.0));
    let err = PathFollower::new(bad_arc, &ControllerConfig::default()).unwrap_err();
    assert!(err.to_string().contains("segment 0"), "{err}");
    let bad_gain = ControllerConfig {
        gain: 0.0,
        ..ControllerConfig::default()
    };
    let path = single(Segment::line(Point::new(0.0, 0.0), Point::new(10.0, 0.0)));
    let err = PathFollower::new(path.clone(), &bad_gain).unwrap_err();
    assert!(err.to_string().contains("controller.gain"), "{err}");

    let mut follower = PathFollower::new(path, &ControllerConfig::default()).unwrap();
    let g = follower.update(Pose::new(f64::NAN, 0.0, 0.0), 5.0);
    assert_eq!(g.command.omega_radps, 0.0);
    assert!(g.cross_track_m.is_nan() && !g.finished);
    let g = follower.update(Pose::new(2.0, 1.0, 0.0), 0.0);
    assert_eq!(g.command.omega_radps, 0.0, "a stopped vehicle cannot turn");
}
