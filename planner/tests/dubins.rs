//! Tests of `planner::dubins`: properties over random poses, and one regression
//! test per bug reported against other Dubins libraries (named after the bug).
//!
//! The independent reference is `shooting`, a brute-force search written in the
//! world frame without the normalised formulas: it sweeps the first arc's angle t
//! over [0, 2π), finds by bisection every t at which the rest of the word closes
//! (line parallel to the tangent for CSC, middle circle touching the goal circle
//! for CCC, both middle circles), and measures each closing path.

use std::f64::consts::{FRAC_PI_2, PI, TAU};

use geometry::{Point, Pose, wrap_angle, wrap_to_tau};
use planner::{DubinsPath, Path, Segment, Word};
use proptest::prelude::*;
use proptest::test_runner::{Config, RngAlgorithm, RngSeed};

// ---------------------------------------------------------------------------
// Helpers
// ---------------------------------------------------------------------------

/// Position error allowed at the end of a path: 1e-9 relative to length + 1 m.
fn position_tolerance_m(length_m: f64) -> f64 {
    1e-9 * (length_m + 1.0)
}

fn assert_reaches(actual: Pose, goal: Pose, length_m: f64, what: &str) {
    let position_error_m = actual.position().distance_to(goal.position());
    let heading_error_rad = wrap_angle(actual.heading - goal.heading).abs();
    assert!(
        position_error_m <= position_tolerance_m(length_m) && heading_error_rad <= 1e-9,
        "{what}: ended at {actual:?}, goal {goal:?} (position error {position_error_m:e} m, \
         heading error {heading_error_rad:e} rad, length {length_m} m)"
    );
}

fn close(actual: f64, expected: f64, tolerance: f64) -> bool {
    (actual - expected).abs() <= tolerance
}

fn shortest(start: Pose, goal: Pose, rho: f64) -> DubinsPath {
    DubinsPath::shortest(start, goal, rho)
        .unwrap_or_else(|| panic!("no path {start:?} -> {goal:?}"))
}

/// The brief's brute force: evaluate all six words, keep the shortest length.
fn brute_force_min_length_m(start: Pose, goal: Pose, rho: f64) -> f64 {
    Word::ALL
        .iter()
        .filter_map(|&w| DubinsPath::with_word(start, goal, rho, w))
        .map(|p| p.length_m())
        .fold(f64::INFINITY, f64::min)
}

fn unit(angle_rad: f64) -> Point {
    Point::new(angle_rad.cos(), angle_rad.sin())
}

/// Centre of the circle of radius `rho` that a pose turns about (k = +1 left, −1 right).
fn centre(p: Point, heading: f64, k: f64, rho: f64) -> Point {
    let n = unit(heading + k * FRAC_PI_2);
    Point::new(p.x + rho * n.x, p.y + rho * n.y)
}

/// The point of the circle about `c` where a car turning k drives with `heading`.
fn point_on(c: Point, heading: f64, k: f64, rho: f64) -> Point {
    let n = unit(heading + k * FRAC_PI_2);
    Point::new(c.x - rho * n.x, c.y - rho * n.y)
}

fn sub(a: Point, b: Point) -> Point {
    Point::new(a.x - b.x, a.y - b.y)
}

fn cross(a: Point, b: Point) -> f64 {
    a.x * b.y - a.y * b.x
}

fn dot(a: Point, b: Point) -> f64 {
    a.x * b.x + a.y * b.y
}

/// Swept angle in [0, 2π) of a turn k from polar angle `from` to `to`.
fn sweep(from: f64, to: f64, k: f64) -> f64 {
    wrap_to_tau(k * (to - from))
}

/// Every closing path of `word` found by shooting on the first arc, as
/// normalised-free lengths (t, p, q) in metres.
fn shooting(start: Pose, goal: Pose, rho: f64, word: Word) -> Vec<[f64; 3]> {
    let name = word.to_string();
    let k: Vec<f64> = name
        .chars()
        .map(|c| if c == 'L' { 1.0 } else { -1.0 })
        .collect();
    let ccc = name.as_bytes()[1] != b'S';
    let c1 = centre(start.position(), start.heading, k[0], rho);
    let c3 = centre(goal.position(), goal.heading, k[2], rho);
    // State after the first arc of angle t.
    let exit = |t: f64| {
        let h = start.heading + k[0] * t;
        (point_on(c1, h, k[0], rho), h)
    };
    let residual = |t: f64| {
        let (p, h) = exit(t);
        if ccc {
            let cm = centre(p, h, k[1], rho);
            cm.distance_to(c3) - 2.0 * rho
        } else {
            cross(unit(h), sub(point_on(c3, h, k[2], rho), p))
        }
    };
    let n = 2000;
    let grid: Vec<f64> = (0..=n).map(|i| TAU * i as f64 / n as f64).collect();
    let mut solutions = Vec::new();
    for pair in grid.windows(2) {
        let (mut a, mut b) = (pair[0], pair[1]);
        let (mut ra, rb) = (residual(a), residual(b));
        if ra == 0.0 || ra.signum() == rb.signum() {
            continue;
        }
        for _ in 0..100 {
            let m = 0.5 * (a + b);
            let rm = residual(m);
            if rm.signum() == ra.signum() {
                a = m;
                ra = rm;
            } else {
                b = m;
            }
        }
        let t = 0.5 * (a + b);
        let (p, h) = exit(t);
        if ccc {
            let cm = centre(p, h, k[1], rho);
            let touch = Point::new(0.5 * (cm.x + c3.x), 0.5 * (cm.y + c3.y));
            let middle = sweep(cm.bearing_to(p), cm.bearing_to(touch), k[1]);
            let last = sweep(c3.bearing_to(touch), c3.bearing_to(goal.position()), k[2]);
            solutions.push([rho * t, rho * middle, rho * last]);
        } else {
            let line = dot(unit(h), sub(point_on(c3, h, k[2], rho), p));
            if line >= -1e-9 * rho {
                let last = wrap_to_tau(k[2] * (goal.heading - h));
                solutions.push([rho * t, line.max(0.0), rho * last]);
            }
        }
    }
    solutions
}

fn shooting_min_length_m(start: Pose, goal: Pose, rho: f64) -> f64 {
    Word::ALL
        .iter()
        .flat_map(|&w| shooting(start, goal, rho, w))
        .map(|l| l.iter().sum::<f64>())
        .fold(f64::INFINITY, f64::min)
}

fn config() -> Config {
    Config {
        cases: 256,
        rng_algorithm: RngAlgorithm::ChaCha,
        rng_seed: RngSeed::Fixed(0xD0B1_2025),
        failure_persistence: None,
        ..Config::default()
    }
}

fn pose_strategy() -> impl Strategy<Value = Pose> {
    (-40.0..40.0f64, -40.0..40.0f64, -10.0..10.0f64).prop_map(|(x, y, h)| Pose::new(x, y, h))
}

// ---------------------------------------------------------------------------
// Properties
// ---------------------------------------------------------------------------

proptest! {
    #![proptest_config(config())]

    /// Every feasible word, through `pose_at` and `sample`, ends on the goal.
    #[test]
    fn every_feasible_word_ends_on_the_goal(
        start in pose_strategy(), goal in pose_strategy(), rho in 0.2..30.0f64,
        step_fraction in 0.01..0.5f64,
    ) {
        for word in Word::ALL {
            let Some(path) = DubinsPath::with_word(start, goal, rho, word) else { continue };
            let length_m = path.length_m();
            assert_reaches(path.pose_at(length_m), goal, length_m, &format!("{word} pose_at"));
            let step_m = step_fraction * length_m + 1e-3;
            let samples = path.sample(step_m);
            let last = samples.last().copied().unwrap_or_default();
            assert_reaches(last, goal, length_m, &format!("{word} sample"));
            let first = samples.first().copied().unwrap_or_default();
            assert_reaches(first, start, 0.0, &format!("{word} first sample"));
            for pair in samples.windows(2) {
                let gap_m = pair[0].position().distance_to(pair[1].position());
                prop_assert!(gap_m <= step_m * (1.0 + 1e-9), "{word}: gap {gap_m} > step {step_m}");
            }
        }
    }

    /// The chosen word is no longer than any other feasible word, and its length
    /// is the minimum found by the independent shooting search (which also tries
    /// the second middle circle of CCC words).
    #[test]
    fn shortest_is_minimal_and_matches_shooting(
        start in pose_strategy(), goal in pose_strategy(), rho in 0.2..30.0f64,
    ) {
        let best = shortest(start, goal, rho);
        let tol_m = 1e-9 * (best.length_m() + rho);
        for word in Word::ALL {
            if let Some(other) = DubinsPath::with_word(start, goal, rho, word) {
                prop_assert!(best.length_m() <= other.length_m() + tol_m,
                    "{} {} longer than {word} {}", best.word(), best.length_m(), other.length_m());
            }
        }
        let reference_m = shooting_min_length_m(start, goal, rho);
        prop_assert!(close(best.length_m(), reference_m, 1e-7 * (reference_m + rho)),
            "{} {} vs shooting {reference_m}", best.word(), best.length_m());
    }

    /// Each word's closed form is the shooting solution: the unique one for CSC,
    /// the one with a middle arc longer than π for CCC.
    #[test]
    fn each_word_matches_its_shooting_solution(
        start in pose_strategy(), goal in pose_strategy(), rho in 0.2..30.0f64,
    ) {
        for word in Word::ALL {
            let closed = DubinsPath::with_word(start, goal, rho, word);
            let mut shot = shooting(start, goal, rho, word);
            if word.is_ccc() {
                shot.retain(|l| l[1] > PI * rho);
            }
            match (closed, shot.as_slice()) {
                (None, []) => {}
                (Some(path), [reference]) => {
                    let tol_m = 1e-7 * (path.length_m() + rho);
                    for (a, b) in path.segments_m().iter().zip(reference) {
                        prop_assert!(close(*a, *b, tol_m), "{word}: {:?} vs {reference:?}", path.segments_m());
                    }
                }
                (closed, shot) => prop_assert!(false, "{word}: closed form {closed:?}, shooting {shot:?}"),
            }
        }
    }

    /// A common rigid motion of both poses keeps the word and the length.
    #[test]
    fn invariant_under_rigid_motion(
        start in pose_strategy(), goal in pose_strategy(), rho in 0.2..30.0f64,
        rotation in -PI..PI, tx in -100.0..100.0f64, ty in -100.0..100.0f64,
    ) {
        let world_from_old = Pose::new(tx, ty, rotation);
        let moved = |p: Pose| {
            let q = world_from_old.transform_point(p.position());
            Pose::new(q.x, q.y, p.heading + rotation)
        };
        let before = shortest(start, goal, rho);
        let after = shortest(moved(start), moved(goal), rho);
        prop_assert_eq!(before.word(), after.word());
        prop_assert!(close(before.length_m(), after.length_m(), 1e-9 * (before.length_m() + rho)),
            "{} vs {}", before.length_m(), after.length_m());
    }

    /// `segments()` is a continuous chain summing to `length_m`, and the
    /// controller's `Segment::pose_at` agrees with `DubinsPath::pose_at`.
    #[test]
    fn segments_chain_is_continuous(
        start in pose_strategy(), goal in pose_strategy(), rho in 0.2..30.0f64,
        fraction in 0.0..1.0f64,
    ) {
        for word in Word::ALL {
            let Some(path) = DubinsPath::with_word(start, goal, rho, word) else { continue };
            let length_m = path.length_m();
            let tol_m = position_tolerance_m(length_m);
            let segments = path.segments();
            let sum_m: f64 = segments.iter().map(Segment::length_m).sum();
            prop_assert!(close(sum_m, length_m, tol_m), "{word}: {sum_m} vs {length_m}");
            assert_reaches(segments[0].start_pose(), start, 0.0, &format!("{word} first segment"));
            assert_reaches(segments[2].end_pose(), goal, length_m, &format!("{word} last segment"));
            for (i, pair) in segments.windows(2).enumerate() {
                let (end, next) = (pair[0].end_pose(), pair[1].start_pose());
                prop_assert!(end.position().distance_to(next.position()) <= tol_m, "{word} joint {i}");
                // A line's heading comes from its end points, so only a line long
                // enough to define it is compared.
                let defined = pair.iter().all(|s| !matches!(s, Segment::Line { .. }) || s.length_m() > 1e-3);
                if defined {
                    prop_assert!(wrap_angle(end.heading - next.heading).abs() < 1e-9, "{word} joint {i} heading");
                }
            }
            let as_path = Path { segments: segments.to_vec(), waypoint_s_m: vec![length_m] };
            let s_m = fraction * length_m;
            let (ours, theirs) = (path.pose_at(s_m), as_path.pose_at(s_m).unwrap_or_default());
            prop_assert!(ours.position().distance_to(theirs.position()) <= tol_m, "{word} at {s_m}");
        }
    }
}

// ---------------------------------------------------------------------------
// Regressions, one per reported bug
// ---------------------------------------------------------------------------

/// A goal on the start's own turning circle, heading along it, is reached by the
/// single arc: length ρφ for a polar advance φ. With rounding, LSL's two circles
/// coincide only to ~1e-16 and a naive solution has q = mod(−1e-16) ≈ 2π: a
/// needless full loop. Checked for left and right circles, several radii, and a
/// start away from the origin (so the circles really differ by rounding).
#[test]
fn regression_goal_on_start_circle_no_full_loop() {
    for rho in [0.5, 1.0, 3.0, 50.0] {
        for phi in [1e-6, 0.3, 1.0, FRAC_PI_2, 2.5, PI] {
            for (k, word) in [(1.0, Word::Lsl), (-1.0, Word::Rsr)] {
                let start = Pose::new(12.3, -4.56, 2.1);
                // Goal: polar advance φ about the start's circle of turn k.
                let c = centre(start.position(), start.heading, k, rho);
                let goal_heading = start.heading + k * phi;
                let g = point_on(c, goal_heading, k, rho);
                let goal = Pose::new(g.x, g.y, goal_heading);
                let path = shortest(start, goal, rho);
                let expected_m = rho * phi;
                assert_eq!(path.word(), word, "rho {rho} phi {phi}");
                assert!(
                    close(path.length_m(), expected_m, 1e-9 * (expected_m + rho)),
                    "rho {rho} phi {phi} {word}: {:?}",
                    path.segments_m()
                );
                assert!(close(
                    brute_force_min_length_m(start, goal, rho),
                    path.length_m(),
                    1e-12 * rho
                ));
                // The same-side word alone must not loop either.
                let single = DubinsPath::with_word(start, goal, rho, word).map(|p| p.length_m());
                assert!(single.is_some_and(|l| close(l, expected_m, 1e-9 * (expected_m + rho))));
                assert_reaches(
                    path.pose_at(path.length_m()),
                    goal,
                    path.length_m(),
                    "arc end",
                );
            }
        }
    }
}

/// The four CSC words, each of which can join coincident or aligned poses.
const CSC: [Word; 4] = [Word::Lsl, Word::Rsr, Word::Lsr, Word::Rsl];

/// Start = goal: length 0 (not 2πρ), one sample, which is the goal.
#[test]
fn regression_coincident_start_and_goal_zero_length() {
    for rho in [0.5, 3.0, 50.0] {
        for heading in (0..32).map(|i| -PI + 0.2 * f64::from(i)).chain([0.0, PI]) {
            let pose = Pose::new(-7.5, 3.25, heading);
            let path = shortest(pose, pose, rho);
            assert!(path.length_m() < 1e-12, "{rho} {heading}: {path:?}");
            let samples = path.sample(0.1);
            assert_eq!(samples.len(), 1);
            assert_reaches(samples[0], pose, 0.0, "coincident sample");
            for word in CSC {
                let single = DubinsPath::with_word(pose, pose, rho, word);
                assert!(
                    single.is_some_and(|p| p.length_m() < 1e-9),
                    "{word} {heading}: {single:?}"
                );
            }
        }
    }
}

/// Headings that differ by 2π (or several) are the same heading: same pose → 0,
/// and any other goal gives the same path as the unwrapped heading.
#[test]
fn regression_headings_differing_by_two_pi_are_equal() {
    let rho = 3.0;
    let start = Pose::new(1.0, 2.0, 0.3);
    for turns in [-2.0, -1.0, 1.0, 3.0] {
        let same = Pose::new(1.0, 2.0, 0.3 + turns * TAU);
        assert!(
            shortest(start, same, rho).length_m() < 1e-12,
            "turns {turns}"
        );
        let goal = Pose::new(9.0, -4.0, -2.0);
        let wound = Pose::new(goal.x, goal.y, goal.heading + turns * TAU);
        let (a, b) = (shortest(start, goal, rho), shortest(start, wound, rho));
        assert_eq!(a.word(), b.word());
        assert!(
            close(a.length_m(), b.length_m(), 1e-9 * a.length_m()),
            "turns {turns}"
        );
    }
}

/// Deltas of 1e-15 in position or heading, in either direction, are a zero-length
/// path, not a loop of 2πρ (the goal slightly "behind" is the same pose to 1e-15).
#[test]
fn regression_near_zero_deltas_no_full_loop() {
    let tiny = 1e-15;
    for (rho, heading) in [0.5, 3.0, 50.0]
        .into_iter()
        .flat_map(|r| (0..16).map(move |i| (r, -3.0 + 0.4 * f64::from(i))))
    {
        let start = Pose::new(4.0, -6.0, heading);
        for (dx, dy, dh) in [
            (tiny, 0.0, 0.0),
            (-tiny, 0.0, 0.0),
            (0.0, tiny, 0.0),
            (0.0, -tiny, 0.0),
            (0.0, 0.0, tiny),
            (0.0, 0.0, -tiny),
            (-tiny, tiny, -tiny),
        ] {
            let goal = Pose::new(start.x + dx, start.y + dy, start.heading + dh);
            let path = shortest(start, goal, rho);
            assert!(
                path.length_m() < 1e-9,
                "rho {rho} delta ({dx}, {dy}, {dh}): {path:?}"
            );
            assert_reaches(path.pose_at(path.length_m()), goal, 0.0, "near-zero delta");
            // Each CSC word on its own, too: an arc within 1e-9 of 2π is taken as 0.
            for word in CSC {
                let single = DubinsPath::with_word(start, goal, rho, word);
                assert!(
                    single.is_some_and(|p| p.length_m() < 1e-9),
                    "{word} ({dx}, {dy}, {dh}): {single:?}"
                );
            }
        }
    }
}

/// A goal straight ahead along the start heading, in frames where the alignment
/// holds only up to rounding: every CSC word is the bare line (an arc of
/// mod(−1e-16) must not become a loop).
#[test]
fn regression_straight_ahead_no_full_loop() {
    for rho in [0.5, 3.0, 50.0] {
        for heading in [0.3, 1.0, 2.2, -2.9, -0.4] {
            let start = Pose::new(-3.3, 7.1, heading);
            for distance_m in [0.1, 2.0, 37.0] {
                let p = start.position().offset(heading, distance_m);
                let goal = Pose::new(p.x, p.y, heading);
                for word in CSC {
                    let single =
                        DubinsPath::with_word(start, goal, rho, word).map(|p| p.length_m());
                    assert!(
                        single.is_some_and(|l| close(l, distance_m, 1e-9 * (distance_m + rho))),
                        "{word} rho {rho} heading {heading} distance {distance_m}: {single:?}"
                    );
                }
            }
        }
    }
}

/// Lengths scale with ρ: hand-derived paths at ρ = 0.5, 3, 50, and the scaled
/// problem (both poses scaled by ρ) has ρ times the unit-radius length.
#[test]
fn regression_radius_not_one_scales_lengths() {
    for rho in [0.5, 3.0, 50.0] {
        // U-turn onto the parallel lane 2ρ to the right: a half circle, πρ (RSR with
        // concentric circles, a single right arc).
        let u_turn = shortest(
            Pose::new(0.0, 0.0, FRAC_PI_2),
            Pose::new(2.0 * rho, 0.0, -FRAC_PI_2),
            rho,
        );
        assert_eq!(u_turn.word(), Word::Rsr);
        assert!(
            close(u_turn.length_m(), PI * rho, 1e-9 * rho),
            "{rho}: {u_turn:?}"
        );
        // Quarter left turn to (ρ, ρ) heading +y: πρ/2.
        let quarter = shortest(
            Pose::new(0.0, 0.0, 0.0),
            Pose::new(rho, rho, FRAC_PI_2),
            rho,
        );
        assert!(
            close(quarter.length_m(), FRAC_PI_2 * rho, 1e-9 * rho),
            "{rho}: {quarter:?}"
        );
        // Quarter turn then 10ρ of straight: (ρ, 11ρ) heading +y, LSL πρ/2 + 10ρ.
        let turn_then_line = shortest(
            Pose::new(0.0, 0.0, 0.0),
            Pose::new(rho, 11.0 * rho, FRAC_PI_2),
            rho,
        );
        assert_eq!(turn_then_line.word(), Word::Lsl);
        assert!(close(
            turn_then_line.length_m(),
            (FRAC_PI_2 + 10.0) * rho,
            1e-9 * rho
        ));
        // Scaling: generic poses at unit radius, scaled by ρ.
        let (a, b) = (Pose::new(0.3, -1.1, 2.0), Pose::new(1.7, 0.4, -0.6));
        let unit_path = shortest(a, b, 1.0);
        let scale = |p: Pose| Pose::new(rho * p.x, rho * p.y, p.heading);
        let scaled = shortest(scale(a), scale(b), rho);
        assert_eq!(unit_path.word(), scaled.word());
        assert!(close(
            scaled.length_m(),
            rho * unit_path.length_m(),
            1e-9 * rho * unit_path.length_m()
        ));
        assert_reaches(
            scaled.pose_at(scaled.length_m()),
            scale(b),
            scaled.length_m(),
            "scaled",
        );
    }
}

/// The shortest path of a reported wrong-CCC case, checked: the word LRL, its length
/// ρ(π + 4γ) and middle circle centre `middle` (within `tol`), the brute-force and shooting
/// minima, and its end on the goal.
fn checked_lrl(
    start: Pose,
    goal: Pose,
    rho: f64,
    gamma: f64,
    middle: Point,
    tol: f64,
) -> DubinsPath {
    let path = shortest(start, goal, rho);
    assert_eq!(path.word(), Word::Lrl);
    let length_m = path.length_m();
    assert!(close(length_m, rho * (PI + 4.0 * gamma), tol), "{length_m}");
    let found = path.middle_centre().unwrap_or_default();
    assert!(found.distance_to(middle) < tol, "{found:?}");
    assert!(close(
        brute_force_min_length_m(start, goal, rho),
        length_m,
        1e-12
    ));
    assert!(close(
        shooting_min_length_m(start, goal, rho),
        length_m,
        1e-9
    ));
    assert_reaches(path.pose_at(length_m), goal, length_m, "wrong-CCC case");
    path
}

/// (0, 0, π/2) → (4, 0, −π/2) with ρ = 3: reported to pick the wrong CCC word.
///
/// By hand: the left circles are Ls = (−3, 0) and Lg = (7, 0), 10 apart (≤ 4ρ =
/// 12), so LRL exists; the middle (right) circle touches both, so its centre is
/// 2ρ = 6 from each: (2, √(36 − 25)) = (2, √11). The base angle γ of the triangle
/// satisfies cos γ = 5/6. The car turns left from polar angle 0 to γ on Ls, right
/// the long way round the middle circle, π + 2γ, then left γ on Lg into the goal:
/// L = ρ(π + 4γ) = 3(π + 4 acos(5/6)) ≈ 16.453 m. The alternatives are longer:
/// RSR = 3(3π + 2/3) ≈ 30.27 m (right circles (3, 0) and (1, 0), line 2 m, two
/// 3π/2 arcs), RLR ≈ 26.26 m, LSL = 3(3π) + 10 ≈ 38.27 m; LSR and RSL have
/// circles only 4 m < 2ρ apart.
#[test]
fn regression_wrong_ccc_word_rho3() {
    let (start, goal, rho) = (
        Pose::new(0.0, 0.0, FRAC_PI_2),
        Pose::new(4.0, 0.0, -FRAC_PI_2),
        3.0,
    );
    let gamma = (5.0f64 / 6.0).acos();
    let path = checked_lrl(start, goal, rho, gamma, Point::new(2.0, 11f64.sqrt()), 1e-9);
    let expected = [rho * gamma, rho * (PI + 2.0 * gamma), rho * gamma];
    assert!(
        path.segments_m()
            .iter()
            .zip(expected)
            .all(|(a, b)| close(*a, b, 1e-9)),
        "{path:?}"
    );
    let centres = path.circle_centres();
    let expected_centres = [
        Point::new(-3.0, 0.0),
        Point::new(2.0, 11f64.sqrt()),
        Point::new(7.0, 0.0),
    ];
    assert_eq!(centres.len(), 3);
    for (c, e) in centres.iter().zip(expected_centres) {
        assert!(c.distance_to(e) < 1e-9, "{centres:?}");
    }
    assert!(DubinsPath::with_word(start, goal, rho, Word::Lsr).is_none());
    assert!(DubinsPath::with_word(start, goal, rho, Word::Rsl).is_none());
    let rsr = DubinsPath::with_word(start, goal, rho, Word::Rsr).map(|p| p.length_m());
    assert!(
        rsr.is_some_and(|l| close(l, rho * (3.0 * PI + 2.0 / 3.0), 1e-9)),
        "{rsr:?}"
    );
}

/// (0, 0, π/2) → (1, 0, −π/2) with ρ = 1: the other reported wrong-CCC case.
///
/// By hand: Ls = (−1, 0), Lg = (2, 0), 3 apart; middle circle centre
/// (0.5, √(4 − 2.25)) = (0.5, √1.75); cos γ = 3/4; LRL = π + 4 acos(3/4) ≈ 6.0325.
/// RSR = 3π + 1 ≈ 10.425 (right circles (1, 0) and (0, 0): line 1 west between two
/// 3π/2 arcs), RLR ≈ 8.414 (cos γ = 1/4, π + 4 acos(1/4)), LSL = 3π + 3; LSR and RSL
/// have circles 1 < 2 apart.
#[test]
fn regression_wrong_ccc_word_rho1() {
    let (start, goal, rho) = (
        Pose::new(0.0, 0.0, FRAC_PI_2),
        Pose::new(1.0, 0.0, -FRAC_PI_2),
        1.0,
    );
    let gamma = 0.75f64.acos();
    checked_lrl(
        start,
        goal,
        rho,
        gamma,
        Point::new(0.5, 1.75f64.sqrt()),
        1e-12,
    );
    let rlr = DubinsPath::with_word(start, goal, rho, Word::Rlr).map(|p| p.length_m());
    assert!(
        rlr.is_some_and(|l| close(l, PI + 4.0 * 0.25f64.acos(), 1e-12)),
        "{rlr:?}"
    );
    let rsr = DubinsPath::with_word(start, goal, rho, Word::Rsr).map(|p| p.length_m());
    assert!(
        rsr.is_some_and(|l| close(l, 3.0 * PI + 1.0, 1e-12)),
        "{rsr:?}"
    );
}

/// Tangent circles (inner tangent of length 0) and CCC circles exactly 4ρ apart
/// make √ and acos arguments round to just outside their domain; they must be
/// clamped to a finite path, not NaN or "infeasible".
///
/// The length is ill-conditioned there: rounding the placed poses moves the
/// circle distance D by ~1e-16 ρ, and √(D² − 4) or acos(D/4) turn that into
/// ~1e-8 (a real, slightly different path), so lengths are checked to 1e-7 while
/// the endpoint is still checked to 1e-9.
#[test]
fn regression_sqrt_of_tiny_negative_is_clamped() {
    for rho in [0.5, 3.0, 50.0] {
        for rotation in [0.0, 0.7, 2.9, -1.3] {
            let frame = Pose::new(11.1, -2.7, rotation);
            let place = |x: f64, y: f64, h: f64| {
                let p = frame.transform_point(Point::new(x * rho, y * rho));
                Pose::new(p.x, p.y, h + rotation)
            };
            let start = place(0.0, 0.0, 0.0);
            // S-bend: quarter left onto (1, 1) then quarter right onto (2, 2), heading 0:
            // the left and right circles touch, LSR = [π/2, 0, π/2] ρ.
            let s_bend = place(2.0, 2.0, 0.0);
            let lsr = DubinsPath::with_word(start, s_bend, rho, Word::Lsr);
            let lsr_m = lsr.map(|p| p.length_m()).unwrap_or(f64::NAN);
            assert!(
                close(lsr_m, PI * rho, 1e-7 * rho),
                "rho {rho} rot {rotation}: {lsr:?}"
            );
            // Right circles exactly 4ρ apart: RLR = [π/2, π, π/2] ρ.
            let far = place(4.0, 0.0, 0.0);
            let rlr = DubinsPath::with_word(start, far, rho, Word::Rlr);
            let rlr_m = rlr.map(|p| p.length_m()).unwrap_or(f64::NAN);
            assert!(
                close(rlr_m, TAU * rho, 1e-7 * rho),
                "rho {rho} rot {rotation}: {rlr:?}"
            );
            for path in [lsr, rlr].into_iter().flatten() {
                assert_reaches(
                    path.pose_at(path.length_m()),
                    path.goal(),
                    path.length_m(),
                    "clamped",
                );
            }
        }
    }
}

/// Sampling keeps the exact endpoint, whether or not the step divides the length,
/// without a duplicate when it does.
#[test]
fn regression_sampling_keeps_endpoint() {
    let (start, rho) = (Pose::new(0.0, 0.0, 0.0), 2.0);
    // Straight 10 m: step 3 → 0, 3, 6, 9, 10; step 2.5 → 0, 2.5, 5, 7.5, 10.
    let line = shortest(start, Pose::new(10.0, 0.0, 0.0), rho);
    let xs = |step: f64| -> Vec<f64> { line.sample(step).iter().map(|p| p.x).collect() };
    assert_eq!(xs(3.0), [0.0, 3.0, 6.0, 9.0, 10.0]);
    assert_eq!(xs(2.5), [0.0, 2.5, 5.0, 7.5, 10.0]);
    assert!(line.sample(0.0).is_empty() && line.sample(f64::NAN).is_empty());
    // A curved path with a step that does not divide it.
    let goal = Pose::new(-3.0, 7.0, 2.5);
    let path = shortest(start, goal, rho);
    let samples = path.sample(0.37);
    assert_eq!(samples.len(), (path.length_m() / 0.37).floor() as usize + 2);
    assert_reaches(
        samples.last().copied().unwrap_or_default(),
        goal,
        path.length_m(),
        "sample end",
    );
}

/// No accumulated error over a long path with a small radius: the closed form
/// lands on a goal 1 km away, and consecutive samples 5 cm apart stay on the path
/// (each pose is computed directly, not integrated).
#[test]
fn regression_no_integration_drift_on_long_paths() {
    let (start, goal, rho) = (
        Pose::new(0.0, 0.0, 0.0),
        Pose::new(-700.0, 714.0, -2.0),
        0.5,
    );
    let path = shortest(start, goal, rho);
    assert_reaches(
        path.pose_at(path.length_m()),
        goal,
        path.length_m(),
        "long path",
    );
    let samples = path.sample(0.05);
    assert_reaches(
        samples.last().copied().unwrap_or_default(),
        goal,
        path.length_m(),
        "long samples",
    );
    let max_gap_m = samples
        .windows(2)
        .map(|w| w[0].position().distance_to(w[1].position()))
        .fold(0.0, f64::max);
    assert!(max_gap_m <= 0.05 + 1e-9, "{max_gap_m}");
}

#[test]
fn invalid_input_has_no_path() {
    let (a, b) = (Pose::new(0.0, 0.0, 0.0), Pose::new(5.0, 1.0, 1.0));
    for rho in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        assert!(DubinsPath::shortest(a, b, rho).is_none(), "rho {rho}");
    }
    assert!(DubinsPath::shortest(a, Pose::new(f64::NAN, 0.0, 0.0), 1.0).is_none());
    assert!(
        DubinsPath::shortest(Pose::new(-1e308, 0.0, 0.0), Pose::new(1e308, 0.0, 0.0), 1.0)
            .is_none()
    );
}

/// Exit and entry points are the tangent points. LSR from (0, 0, 0) to
/// (2ρ, 4ρ, 0): a quarter left about (0, ρ) exits at (ρ, ρ) heading +y, a line of
/// 2ρ enters at (ρ, 3ρ), and a quarter right about (2ρ, 3ρ) reaches the goal.
#[test]
fn exit_and_entry_are_the_tangent_points() {
    let rho = 3.0;
    let goal = Pose::new(2.0 * rho, 4.0 * rho, 0.0);
    let path = DubinsPath::with_word(Pose::new(0.0, 0.0, 0.0), goal, rho, Word::Lsr);
    let path = path.unwrap_or_else(|| panic!("LSR infeasible"));
    let (exit, entry) = (path.exit_point(), path.entry_point());
    assert!(
        exit.position().distance_to(Point::new(rho, rho)) < 1e-12,
        "{exit:?}"
    );
    assert!(
        entry.position().distance_to(Point::new(rho, 3.0 * rho)) < 1e-12,
        "{entry:?}"
    );
    assert!(close(exit.heading, FRAC_PI_2, 1e-12) && close(entry.heading, FRAC_PI_2, 1e-12));
    assert!(close(path.segments_m()[1], 2.0 * rho, 1e-12));
    let centres = path.circle_centres();
    assert_eq!(centres.len(), 2);
    assert!(
        centres[0].distance_to(Point::new(0.0, rho)) < 1e-12,
        "{centres:?}"
    );
    assert!(
        centres[1].distance_to(Point::new(2.0 * rho, 3.0 * rho)) < 1e-12,
        "{centres:?}"
    );
    assert_eq!(path.middle_centre(), None);
    assert_eq!(
        shortest(Pose::new(0.0, 0.0, 0.0), goal, rho).word(),
        Word::Lsr
    );
}
