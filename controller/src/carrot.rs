//! [`CarrotChaser`]: the carrot-chasing guidance law for straight lines and
//! orbits, after Sujit, Saripalli & Sousa, "Unmanned Aerial Vehicle Path
//! Following", IEEE Control Systems Magazine 34(1), 2014, Algorithms 1 and 2.
//! It owns the carrot and the lateral-acceleration command for ONE segment; which
//! segment is active, saturation and the turn-rate command belong to the
//! [`crate::PathFollower`].
//!
//! # Algorithm 1: straight line from `w_i` to `w_f`
//!
//! ```text
//! θ   = atan2(w_f − w_i)                       line direction, t = (cos θ, sin θ)
//! R   = (p − w_i) · t                          robot's projection along the line
//! s   = w_i + (R + δ) t                        the carrot, δ ahead ON the line
//! ψ_d = atan2(s − p)                           desired course
//! u   = κ · wrap(ψ_d − χ) · v                  lateral acceleration command
//! ```
//!
//! The seed computed `s = (R + δ) t`, forgetting `w_i`: its carrot lay on a line
//! through the origin, which only looks right when δ is huge (1e5 - 1e6 m).
//! The paper's `R = √(R_u² − (R_u sin β)²)` is the projection's magnitude; the
//! signed dot product above is the same ahead of `w_i` and stays right behind it.
//!
//! # Algorithm 2: orbit about `c` with radius `ρ`, turn direction `σ` (+1 left)
//!
//! ```text
//! θ   = atan2(p − c)                           robot's polar angle about the centre
//! s   = c + ρ (cos(θ + σλ), sin(θ + σλ))       the carrot, lead angle λ ahead on the circle
//! ψ_d = atan2(s − p),   u = κ · wrap(ψ_d − χ) · v
//! ```
//!
//! On the orbit itself, moving along its tangent, `wrap(ψ_d − χ) = σλ/2` (the
//! tangent-chord angle), so the law commands the turn rate κλ/2 while the orbit needs
//! v/ρ: λ = 2v/(κρ) is the lead angle without steady-state offset (see
//! `ControllerConfig::lead_angle_deg`). The turn-rate command of either algorithm is
//! `ω = u / v`.
//!
//! # The angle the law measures from
//!
//! Sujit et al. write ψ, the UAV's heading, in still air, where it is also the direction
//! of the velocity. Here `χ` is the course, the direction of the velocity, as in NLGL
//! (Park, Deyst & How 2004 measure η from the velocity vector): the follower passes the
//! course it reads from the track of the estimates, or the body heading ψ below 0.5 m/s,
//! before the estimate has moved 1 m, and in a slide (the `course` module gives the rule
//! and why). Under a steady sideslip β, measured from ψ the law would hold the heading,
//! not the velocity, on the carrot and settle `δ tan β` off a line.
//!
//! # Linearised on a line
//!
//! With the cross-track error e (left of the line positive) and the course relative to
//! the line `ε = χ − θ`, small: `ψ_d − θ ≈ −e/δ`, so
//!
//! ```text
//! ė = v ε,   ε̇ = u / v = −κ (ε + e/δ)   ⇒   ë + κ ė + (κ v / δ) e = 0
//! ω_n = √(κ v / δ),   ζ = ½ √(κ δ / v)
//! ```
//!
//! The seed's κ = 2 1/s, δ = 5 m, v = 5 m/s give ω_n = √2 rad/s and ζ = 1/√2.

use geometry::{Point, wrap_angle};
use planner::Segment;

use crate::projection::ZERO_LENGTH_M;

/// Carrot chasing for one segment (a private strategy behind `Law::Carrot`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct CarrotChaser {
    /// Line carrot distance δ [m].
    pub(crate) carrot_distance_m: f64,
    /// Orbit lead angle λ [rad].
    pub(crate) lead_angle_rad: f64,
    /// Gain κ [1/s].
    pub(crate) gain: f64,
}

/// The carrot and the unsaturated lateral-acceleration command.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct CarrotCommand {
    /// Carrot position s [m].
    pub(crate) carrot: Point,
    /// u = κ · wrap(ψ_d − χ) · v [m/s²], before saturation.
    pub(crate) lateral_accel_mps2: f64,
}

impl CarrotChaser {
    /// Algorithm 1 on a line, Algorithm 2 on an arc, for the robot at `robot` moving
    /// along the course `course_rad` at `speed_mps`.
    pub(crate) fn steer(
        &self,
        segment: &Segment,
        robot: Point,
        course_rad: f64,
        speed_mps: f64,
    ) -> CarrotCommand {
        let carrot = match *segment {
            Segment::Line { start, end } => line_carrot(start, end, robot, self.carrot_distance_m),
            Segment::Arc(arc) => orbit_carrot(
                arc.centre,
                arc.radius_m,
                arc.turn(),
                robot,
                self.lead_angle_rad,
            ),
        };
        let desired_course_rad = robot.bearing_to(carrot);
        CarrotCommand {
            carrot,
            lateral_accel_mps2: lateral_accel(desired_course_rad, course_rad, self.gain, speed_mps),
        }
    }
}

/// Algorithm 1's carrot: `w_i + (R + δ) t` on the line from `start` to `end`.
/// A zero-length line has no direction; its carrot is its end point.
pub(crate) fn line_carrot(start: Point, end: Point, robot: Point, carrot_distance_m: f64) -> Point {
    let length_m = start.distance_to(end);
    if length_m <= ZERO_LENGTH_M {
        return end;
    }
    let theta_rad = start.bearing_to(end);
    let along_m = (robot.x - start.x) * theta_rad.cos() + (robot.y - start.y) * theta_rad.sin();
    start.offset(theta_rad, along_m + carrot_distance_m)
}

/// Algorithm 2's carrot: `c + ρ (cos(θ + σλ), sin(θ + σλ))`, `θ` the robot's polar angle about `centre`.
pub(crate) fn orbit_carrot(
    centre: Point,
    radius_m: f64,
    turn: f64,
    robot: Point,
    lead_angle_rad: f64,
) -> Point {
    let theta_rad = centre.bearing_to(robot);
    centre.offset(theta_rad + turn * lead_angle_rad, radius_m)
}

/// The carrot law `u = κ · wrap(ψ_d − χ) · v` [m/s²] (unsaturated), χ = `course_rad`.
pub(crate) fn lateral_accel(
    desired_course_rad: f64,
    course_rad: f64,
    gain: f64,
    speed_mps: f64,
) -> f64 {
    gain * wrap_angle(desired_course_rad - course_rad) * speed_mps
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::{FRAC_PI_2, PI};

    #[test]
    fn regression_carrot_adds_segment_start() {
        // A line far from the origin, heading +x along y = 50. Robot at x = 120, 3 m left.
        let start = Point::new(100.0, 50.0);
        let end = Point::new(200.0, 50.0);
        let carrot = line_carrot(start, end, Point::new(120.0, 53.0), 5.0);
        // Projection at x = 120; the carrot is δ = 5 m further ON the line.
        assert!((carrot.x - 125.0).abs() < 1e-12, "{carrot:?}");
        assert!((carrot.y - 50.0).abs() < 1e-12, "{carrot:?}");
        // The seed's (R + δ) t without w_i would be (25, 0): 100 m away from the line.
    }

    #[test]
    fn carrot_on_a_diagonal_line_is_on_the_line_and_delta_ahead() {
        let start = Point::new(-10.0, 30.0);
        let end = Point::new(-40.0, -10.0); // direction (−0.6, −0.8), length 50
        let robot = Point::new(-20.0, 10.0);
        let carrot = line_carrot(start, end, robot, 4.0);
        // Along: (−10, −20)·(−0.6, −0.8) = 6 + 16 = 22; carrot at start + 26 t.
        assert!((carrot.x - (-10.0 - 0.6 * 26.0)).abs() < 1e-12);
        assert!((carrot.y - (30.0 - 0.8 * 26.0)).abs() < 1e-12);
    }

    #[test]
    fn carrot_behind_the_start_stays_on_the_line() {
        let carrot = line_carrot(
            Point::new(10.0, 0.0),
            Point::new(20.0, 0.0),
            Point::new(2.0, 1.0),
            5.0,
        );
        assert!(
            (carrot.x - 7.0).abs() < 1e-12 && carrot.y.abs() < 1e-12,
            "{carrot:?}"
        );
    }

    #[test]
    fn orbit_carrot_leads_in_the_turn_direction() {
        let centre = Point::new(5.0, 5.0);
        let robot = Point::new(15.0, 5.0); // polar angle 0, 5 m outside a 5 m circle
        let left = orbit_carrot(centre, 5.0, 1.0, robot, FRAC_PI_2);
        assert!(
            (left.x - 5.0).abs() < 1e-12 && (left.y - 10.0).abs() < 1e-12,
            "{left:?}"
        );
        let right = orbit_carrot(centre, 5.0, -1.0, robot, FRAC_PI_2);
        assert!(
            (right.x - 5.0).abs() < 1e-12 && right.y.abs() < 1e-12,
            "{right:?}"
        );
    }

    #[test]
    fn on_the_orbit_the_heading_error_is_half_the_lead_angle() {
        // Robot on a left orbit of radius 5 about the origin, at polar angle 0, heading +y.
        let chaser = CarrotChaser {
            carrot_distance_m: 5.0,
            lead_angle_rad: 1.0,
            gain: 2.0,
        };
        let arc = Segment::arc(Point::new(0.0, 0.0), 5.0, -FRAC_PI_2, PI);
        let command = chaser.steer(&arc, Point::new(5.0, 0.0), FRAC_PI_2, 5.0);
        // u = κ (λ/2) v = 2 · 0.5 · 5 = 5 = v²/ρ: exactly what the orbit needs.
        assert!(
            (command.lateral_accel_mps2 - 5.0).abs() < 1e-12,
            "{command:?}"
        );
    }

    #[test]
    fn heading_error_is_wrapped_across_pi() {
        // ψ = 179°, ψ_d = −179°: the raw difference is −358°, the wrapped one +2°.
        let u = lateral_accel((-179.0f64).to_radians(), 179.0f64.to_radians(), 2.0, 5.0);
        assert!(
            (u - 2.0 * 2.0f64.to_radians() * 5.0).abs() < 1e-12,
            "u = {u}"
        );
        let u = lateral_accel(179.0f64.to_radians(), (-179.0f64).to_radians(), 2.0, 5.0);
        assert!(
            (u + 2.0 * 2.0f64.to_radians() * 5.0).abs() < 1e-12,
            "u = {u}"
        );
    }
}
