//! [`CourseTracker`]: the direction both guidance laws measure their angle to the target
//! from: the course χ (the direction of the velocity) read from the track of the
//! estimates, or the body heading ψ when that course is unknown or not to be trusted. It
//! owns the short history of estimates this needs; the laws only receive the angle.
//!
//! # Why the course
//!
//! Park, Deyst & How, "A New Nonlinear Guidance Logic for Trajectory Tracking", AIAA GNC
//! 2004, measure NLGL's η from the velocity vector to the line of sight; Sujit, Saripalli
//! & Sousa (IEEE CSM 2014) write carrot chasing with the UAV's heading in still air, where
//! heading and course coincide. A robot that slides moves along `χ = ψ + β`, β the body
//! sideslip, and measured from ψ both laws settle off a line by whatever turns β into an
//! angle to the target: with a constant β the heading law's equilibrium points the
//! heading, not the velocity, at the target, which leaves NLGL at `e = L1 sin β` and the
//! carrot law at `e = δ tan β` (left of the path for β > 0), where the course law leaves
//! none (`tests/follow.rs` checks all three).
//!
//! # What the controller knows
//!
//! Per update the follower receives the estimated pose `(x, y, ψ)` and the speed v it is
//! told to drive at: no velocity, no sideslip, no time stamp (the runtime's controller
//! node passes the estimate's pose and the mission speed). The EKF's motion model moves its
//! estimate along its own heading between landmark corrections, so the course is only in
//! the track of successive estimates, once the corrections have pulled it along: it is read
//! over a chord of that track, not from one step.
//!
//! # Course from a chord of the estimated track
//!
//! With the current estimate `(p_k, ψ_k)` and the newest earlier one `(p_j, ψ_j)` at least
//! b = [`COURSE_BASELINE_M`] from it:
//!
//! ```text
//! φ  = atan2(p_k − p_j)                   direction of the chord
//! χ  = wrap(φ + wrap(ψ_k − ψ_j) / 2)      course at p_k
//! β̂  = wrap(χ − ψ_k)                      the sideslip this implies
//! ```
//!
//! On a line the chord is the course. On a circular arc, driven at a constant sideslip so
//! that the course turns as much as the heading (Δχ = Δψ), the chord makes the same angle
//! Δχ/2 with the tangents at both of its ends (the tangent-chord angle), so the course at
//! `p_k` is the chord's direction plus half the heading change: exact on lines and arcs.
//! Without the half angle the course would lag by `b/(2ρ)`, 5.7° on the seed's 5 m arcs.
//! What is left is noise: a correction that moves the estimate by δ across the track turns
//! the chord by about δ/b. b = 1 m is two lidar periods of travel at the seed's 5 m/s
//! (10 Hz scans), so every chord spans two corrections; at 0.5 m the chord follows the
//! correction noise, at 2 m it lags changes of the sideslip, with no better tracking
//! (measured while the constant was chosen, 30 seeds of each scenario in `scenarios/`).
//!
//! # When the body heading is used instead (`χ = ψ_k`)
//!
//! - v < [`MIN_COURSE_SPEED_MPS`] = 0.5 m/s. The sideslip the course corrects comes from
//!   the lateral acceleration v²/ρ, which at 0.5 m/s on the seed's 5 m arcs is 0.05 m/s²,
//!   1/60 of what even μ = 0.3 holds: the heading is then as good, and the estimate hardly
//!   moves between updates, so the direction of its track is mostly noise.
//! - The estimate has not moved b within the last [`TRACK_LENGTH`] = 100 updates: after
//!   the start, on a new path (a re-plan builds a new follower), or while the robot moves
//!   slower than it is told. At the default 50 Hz control that is an average below
//!   b / (100 · 0.02 s) = 0.5 m/s, the threshold above, and the chord is at most 2 s old.
//! - |β̂| > `controller.max_course_sideslip_deg` (default 5°): the robot slides. The laws
//!   command a yaw rate, and the course follows the yaw only while the tyres grip; in a
//!   slide more yaw raises the sideslip instead of turning the velocity, and a law that
//!   closes its loop on the course keeps yawing and spins the robot out, where the heading
//!   loop sees the body already turned and stops. Measured on `scenarios/slip-wp1.toml`,
//!   30 seeds (`bikeloop sweep scenarios/slip-wp1.toml --set controller.law=carrot,nlgl
//!   --set controller.max_course_sideslip_deg=0,5,180 --seeds 0..30`, 2026-12-21): carrot
//!   cross-track RMS 0.406 m with the heading (0), 0.415 m with the 5° bound, 1.672 m
//!   with the course at any sideslip (180); NLGL 1.377, 1.569 and 1.761 m. Fault-free the
//!   course helps the carrot law (0.199, 0.184, 0.155 m) and costs NLGL control effort
//!   (436, 654, 972). The bound also caps what a jump of the estimate (a
//!   re-localisation, a kidnapping) can do to the pointing angle.

use std::collections::VecDeque;

use geometry::{Pose, wrap_angle};

/// Which direction a law measured its angle to the target from, and that angle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum Pointing {
    /// The course χ [rad], the direction of the velocity, read from the track of the
    /// estimates (the `course` module doc gives how).
    Course(f64),
    /// The estimate's body heading ψ [rad]: below 0.5 m/s, or before the estimate has
    /// moved far enough to give a course.
    Heading(f64),
}

impl Pointing {
    /// The angle [rad] the law measured from.
    pub(crate) fn angle_rad(self) -> f64 {
        match self {
            Pointing::Course(rad) | Pointing::Heading(rad) => rad,
        }
    }
}

/// Chord length b [m] of the estimated track that the course is read over.
pub(crate) const COURSE_BASELINE_M: f64 = 1.0;

/// Below this speed [m/s] the laws point with the body heading.
pub(crate) const MIN_COURSE_SPEED_MPS: f64 = 0.5;

/// Updates kept before the current one: the chord reaches at most this far back.
pub(crate) const TRACK_LENGTH: usize = 100;

/// The recent estimates and the pointing angle they give (see the module doc).
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct CourseTracker {
    /// Largest |β̂| [rad] with which the course is used.
    max_sideslip_rad: f64,
    /// Finite estimates, oldest first: the current one and up to [`TRACK_LENGTH`] before it.
    track: VecDeque<Pose>,
}

impl CourseTracker {
    /// A tracker with no track yet, using the course up to a sideslip of `max_sideslip_rad`.
    pub(crate) fn new(max_sideslip_rad: f64) -> Self {
        Self {
            max_sideslip_rad,
            track: VecDeque::with_capacity(TRACK_LENGTH + 1),
        }
    }

    /// Records the finite `estimate` and returns the direction to point with when the
    /// robot is driven at `speed_mps`.
    pub(crate) fn update(&mut self, estimate: Pose, speed_mps: f64) -> Pointing {
        if self.track.len() > TRACK_LENGTH {
            self.track.pop_front();
        }
        self.track.push_back(estimate);
        let heading = Pointing::Heading(estimate.heading);
        if speed_mps < MIN_COURSE_SPEED_MPS {
            return heading;
        }
        let here = estimate.position();
        let Some(chord_start) = self
            .track
            .iter()
            .rev()
            .skip(1)
            .find(|earlier| earlier.position().distance_to(here) >= COURSE_BASELINE_M)
        else {
            return heading;
        };
        let chord_rad = chord_start.position().bearing_to(here);
        let turn_rad = wrap_angle(estimate.heading - chord_start.heading);
        let course_rad = wrap_angle(chord_rad + 0.5 * turn_rad);
        let sideslip_rad = wrap_angle(course_rad - estimate.heading);
        if sideslip_rad.abs() > self.max_sideslip_rad {
            return heading;
        }
        Pointing::Course(course_rad)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use geometry::Point;
    use std::f64::consts::{FRAC_PI_2, PI};

    const DEFAULT_MAX_SIDESLIP_RAD: f64 = 5.0 * PI / 180.0;

    /// Feeds `poses` in order and returns the last pointing.
    fn feed(
        tracker: &mut CourseTracker,
        poses: impl IntoIterator<Item = Pose>,
        v: f64,
    ) -> Pointing {
        poses
            .into_iter()
            .map(|pose| tracker.update(pose, v))
            .last()
            .expect("at least one pose")
    }

    /// A robot sliding along a straight line at course `course_rad` with sideslip
    /// `sideslip_rad` (heading = course − sideslip), 0.1 m per update.
    fn sliding_line(course_rad: f64, sideslip_rad: f64, n: usize) -> impl Iterator<Item = Pose> {
        let start = Point::new(12.0, -7.0);
        (0..n).map(move |i| {
            let p = start.offset(course_rad, 0.1 * i as f64);
            Pose::new(p.x, p.y, wrap_angle(course_rad - sideslip_rad))
        })
    }

    #[test]
    fn on_a_line_the_course_is_the_direction_of_motion_not_the_heading() {
        let course = 0.5;
        let sideslip = 4f64.to_radians();
        let mut tracker = CourseTracker::new(DEFAULT_MAX_SIDESLIP_RAD);
        let pointing = feed(&mut tracker, sliding_line(course, sideslip, 30), 5.0);
        match pointing {
            Pointing::Course(chi) => assert!((chi - course).abs() < 1e-12, "{chi}"),
            other => panic!("expected the course, got {other:?}"),
        }
    }

    #[test]
    fn on_an_arc_the_half_turn_makes_the_chord_the_tangent() {
        // Left circle of radius 5 m about the origin, 0.1 m per update, sideslip 3°:
        // the velocity is tangent (polar angle + π/2), the heading 3° behind it.
        let rho = 5.0;
        let sideslip = 3f64.to_radians();
        let poses = (0..40).map(|i| {
            let theta = 0.1 * i as f64 / rho;
            let p = Point::new(0.0, 0.0).offset(theta, rho);
            Pose::new(p.x, p.y, wrap_angle(theta + FRAC_PI_2 - sideslip))
        });
        let last_theta = 0.1 * 39.0 / rho;
        let mut tracker = CourseTracker::new(DEFAULT_MAX_SIDESLIP_RAD);
        let chi = feed(&mut tracker, poses, 5.0);
        assert!(matches!(chi, Pointing::Course(_)), "{chi:?}");
        let tangent = last_theta + FRAC_PI_2;
        assert!(
            wrap_angle(chi.angle_rad() - tangent).abs() < 1e-9,
            "course {chi:?}, tangent {tangent}"
        );
    }

    #[test]
    fn below_the_speed_threshold_the_heading_is_used() {
        let mut tracker = CourseTracker::new(DEFAULT_MAX_SIDESLIP_RAD);
        let poses: Vec<Pose> = sliding_line(1.0, 3f64.to_radians(), 30).collect();
        let slow = feed(&mut tracker, poses.clone(), 0.49);
        assert_eq!(slow, Pointing::Heading(poses[29].heading));
        // The same track at 0.5 m/s gives the course.
        let mut tracker = CourseTracker::new(DEFAULT_MAX_SIDESLIP_RAD);
        assert!(matches!(
            feed(&mut tracker, poses, 0.5),
            Pointing::Course(_)
        ));
    }

    #[test]
    fn until_the_estimate_has_moved_b_the_heading_is_used() {
        let mut tracker = CourseTracker::new(DEFAULT_MAX_SIDESLIP_RAD);
        let poses: Vec<Pose> = sliding_line(-2.0, -3f64.to_radians(), 12).collect();
        // 0.1 m per update: the chord of b = 1 m needs 10 steps, i.e. the 11th pose.
        for (i, pose) in poses.iter().enumerate() {
            let pointing = tracker.update(*pose, 5.0);
            if i < 10 {
                assert_eq!(pointing, Pointing::Heading(pose.heading), "update {i}");
            } else {
                assert!(matches!(pointing, Pointing::Course(_)), "update {i}");
            }
        }
    }

    #[test]
    fn a_track_slower_than_b_per_track_length_gives_the_heading() {
        // b = 1 m over more than 100 updates: 0.0099 m per update never reaches it.
        let start = Point::new(0.0, 0.0);
        let crawl = (0..300).map(|i| {
            let p = start.offset(0.3, 0.0099 * i as f64);
            Pose::new(p.x, p.y, 0.25)
        });
        let mut tracker = CourseTracker::new(DEFAULT_MAX_SIDESLIP_RAD);
        assert_eq!(feed(&mut tracker, crawl, 5.0), Pointing::Heading(0.25));
        // 0.0101 m per update reaches it within 100 updates.
        let walk = (0..300).map(|i| {
            let p = start.offset(0.3, 0.0101 * i as f64);
            Pose::new(p.x, p.y, 0.25)
        });
        let mut tracker = CourseTracker::new(DEFAULT_MAX_SIDESLIP_RAD);
        assert!(matches!(feed(&mut tracker, walk, 5.0), Pointing::Course(_)));
    }

    #[test]
    fn a_slide_beyond_the_bound_gives_the_heading() {
        for (sideslip_deg, expect_course) in
            [(4.9, true), (5.1, false), (-5.1, false), (40.0, false)]
        {
            let mut tracker = CourseTracker::new(DEFAULT_MAX_SIDESLIP_RAD);
            let sideslip = f64::to_radians(sideslip_deg);
            let pointing = feed(&mut tracker, sliding_line(2.5, sideslip, 30), 5.0);
            assert_eq!(
                matches!(pointing, Pointing::Course(_)),
                expect_course,
                "sideslip {sideslip_deg}°: {pointing:?}"
            );
        }
        // Bound 0: the heading always (the laws before the course).
        let mut tracker = CourseTracker::new(0.0);
        let pointing = feed(&mut tracker, sliding_line(2.5, 0.01, 30), 5.0);
        assert_eq!(pointing, Pointing::Heading(2.5 - 0.01));
    }

    #[test]
    fn the_course_wraps_across_pi() {
        // Moving along 179° with the heading at 181° = −179°: −2° of sideslip across ±π.
        let course = 179f64.to_radians();
        let sideslip = (-2f64).to_radians();
        let mut tracker = CourseTracker::new(DEFAULT_MAX_SIDESLIP_RAD);
        let pointing = feed(&mut tracker, sliding_line(course, sideslip, 30), 5.0);
        assert!(matches!(pointing, Pointing::Course(_)), "{pointing:?}");
        assert!(wrap_angle(pointing.angle_rad() - course).abs() < 1e-12);
    }
}
