//! The kinematic unicycle: a pose driven by a forward speed `v` and a yaw rate `ω`,
//! integrated exactly over one time step. It owns no noise, no slip and no limits;
//! those belong to the physics and sensor models of later issues.
//!
//! # Model
//!
//! ```text
//! ẋ = v cos ψ,   ẏ = v sin ψ,   ψ̇ = ω
//! ```
//!
//! With `v` and `ω` held constant over a step `Δt`, the heading changes by
//! `Δψ = ω Δt` and the robot moves along a circular arc (a straight line when
//! `ω = 0`). The exact displacement is a chord of that arc:
//!
//! ```text
//! chord length  c = v Δt · sinc(Δψ / 2),      sinc(a) = sin(a) / a
//! direction     ψ + Δψ / 2
//! ```
//!
//! which equals the textbook `x += v/ω (sin(ψ + Δψ) − sin ψ)`,
//! `y −= v/ω (cos(ψ + Δψ) − cos ψ)` but has no `v/ω` to blow up as `ω → 0`:
//! for `|Δψ/2|` below 1e-4 the `sinc` uses its Taylor series `1 − a²/6`
//! (the small-ω branch), which is exact to double precision there.

use geometry::{Pose, wrap_angle};

/// Below this half heading change [rad] `sinc` uses its Taylor series.
const SINC_SERIES_BELOW_RAD: f64 = 1e-4;

/// A kinematic unicycle (the seed's "bicycle" robot).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Unicycle {
    /// Current pose in the world frame; the heading is kept wrapped to (−π, π].
    pub pose: Pose,
}

impl Unicycle {
    /// A unicycle at `pose` (its heading is wrapped).
    pub fn new(pose: Pose) -> Self {
        Self {
            pose: Pose::new(pose.x, pose.y, wrap_angle(pose.heading)),
        }
    }

    /// Advances the pose by `dt_s` seconds at forward speed `v_mps` [m/s] and yaw
    /// rate `omega_radps` [rad/s], both held constant over the step (exact
    /// integration, see the module doc). The heading stays wrapped to (−π, π].
    pub fn step(&mut self, v_mps: f64, omega_radps: f64, dt_s: f64) {
        let heading_change_rad = omega_radps * dt_s;
        let half_change_rad = 0.5 * heading_change_rad;
        let chord_m = v_mps * dt_s * sinc(half_change_rad);
        let chord_direction_rad = self.pose.heading + half_change_rad;
        self.pose = Pose::new(
            self.pose.x + chord_m * chord_direction_rad.cos(),
            self.pose.y + chord_m * chord_direction_rad.sin(),
            wrap_angle(self.pose.heading + heading_change_rad),
        );
    }
}

/// `sin(a) / a`, with its Taylor series near zero (the small-ω branch).
fn sinc(a: f64) -> f64 {
    if a.abs() < SINC_SERIES_BELOW_RAD {
        1.0 - a * a / 6.0
    } else {
        a.sin() / a
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::{FRAC_PI_2, PI};

    fn assert_pose_near(actual: Pose, expected: Pose, tol: f64) {
        assert!(
            (actual.x - expected.x).abs() < tol
                && (actual.y - expected.y).abs() < tol
                && wrap_angle(actual.heading - expected.heading).abs() < tol,
            "pose {actual:?} is not within {tol} of {expected:?}"
        );
    }

    #[test]
    fn straight_line_when_omega_is_zero() {
        let mut robot = Unicycle::new(Pose::new(1.0, 2.0, FRAC_PI_2));
        robot.step(3.0, 0.0, 2.0);
        assert_pose_near(robot.pose, Pose::new(1.0, 8.0, FRAC_PI_2), 1e-12);
    }

    #[test]
    fn quarter_turn_lands_on_the_circle() {
        // v = 2, ω = 1 → radius 2, centre (0, 2) for a robot at the origin heading +x.
        // A quarter turn (Δt = π/2) ends at (2, 2) heading +y: exact, in ONE step.
        let mut robot = Unicycle::new(Pose::new(0.0, 0.0, 0.0));
        robot.step(2.0, 1.0, FRAC_PI_2);
        assert_pose_near(robot.pose, Pose::new(2.0, 2.0, FRAC_PI_2), 1e-12);
    }

    #[test]
    fn right_turn_goes_clockwise() {
        // v = 1, ω = −1 → radius 1, centre (0, −1); half a turn ends at (0, −2) heading −x.
        let mut robot = Unicycle::new(Pose::new(0.0, 0.0, 0.0));
        robot.step(1.0, -1.0, PI);
        assert_pose_near(robot.pose, Pose::new(0.0, -2.0, PI), 1e-12);
    }

    #[test]
    fn one_big_step_equals_many_small_steps() {
        let start = Pose::new(-3.0, 4.0, 2.5);
        let mut one = Unicycle::new(start);
        one.step(5.0, 0.7, 3.0);
        let mut many = Unicycle::new(start);
        for _ in 0..3000 {
            many.step(5.0, 0.7, 0.001);
        }
        assert_pose_near(one.pose, many.pose, 1e-9);
    }

    #[test]
    fn small_omega_branch_is_continuous_with_the_arc_branch() {
        // Just below and just above the series threshold the two branches must agree
        // with the closed form x = v/ω sin(ωΔt), y = v/ω (1 − cos(ωΔt)).
        for omega in [1e-12, 1.9e-4, 2.1e-4, 1e-2] {
            let mut robot = Unicycle::new(Pose::new(0.0, 0.0, 0.0));
            robot.step(1.0, omega, 1.0);
            let expected = Pose::new(omega.sin() / omega, (1.0 - omega.cos()) / omega, omega);
            assert_pose_near(robot.pose, expected, 1e-12);
        }
    }

    #[test]
    fn heading_stays_wrapped() {
        let mut robot = Unicycle::new(Pose::new(0.0, 0.0, 3.0 * PI - 0.1));
        assert!((robot.pose.heading - (PI - 0.1)).abs() < 1e-12);
        for _ in 0..1000 {
            robot.step(1.0, 3.0, 0.01);
            assert!(robot.pose.heading > -PI && robot.pose.heading <= PI);
        }
        // 30 rad of turning from π − 0.1.
        assert!(wrap_angle(robot.pose.heading - (PI - 0.1 + 30.0)).abs() < 1e-9);
    }
}
