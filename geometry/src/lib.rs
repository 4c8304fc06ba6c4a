//! Planar geometry shared by every bikeloop core: [`Point`], [`Pose`] and the one
//! [`wrap_angle`] helper that every angle difference in the project goes through.
//!
//! Frames and units: positions in metres in the world frame, headings in radians,
//! counter-clockwise from the world x axis. Degrees appear only at the user's edge
//! (scenario files, tables); [`Pose::from_degrees`] and [`Pose::heading_deg`] convert there.
//!
//! This crate deliberately knows nothing of physics, IPC or configuration files.
#![warn(missing_docs)]

use std::f64::consts::{PI, TAU};

use serde::{Deserialize, Serialize};

/// Wraps an angle in radians to the half-open interval (-π, π].
///
/// Every angle difference in bikeloop (innovations, heading errors, Dubins
/// arc sweeps) goes through this function, so the convention is the same everywhere.
/// Non-finite input is returned unchanged (NaN stays NaN).
pub fn wrap_angle(angle_rad: f64) -> f64 {
    if !angle_rad.is_finite() {
        return angle_rad;
    }
    let wrapped = angle_rad - TAU * ((angle_rad + PI) / TAU).floor();
    // `wrapped` is now in [-π, π); move the lower end to the upper one.
    if wrapped <= -PI {
        wrapped + TAU
    } else {
        wrapped
    }
}

/// Wraps an angle in radians to [0, 2π).
pub fn wrap_to_tau(angle_rad: f64) -> f64 {
    if !angle_rad.is_finite() {
        return angle_rad;
    }
    let wrapped = angle_rad.rem_euclid(TAU);
    // rem_euclid can round up to exactly TAU for tiny negative input.
    if wrapped >= TAU { 0.0 } else { wrapped }
}

/// A point in the world frame, metres.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Point {
    /// x coordinate [m].
    pub x: f64,
    /// y coordinate [m].
    pub y: f64,
}

impl Point {
    /// A point from its coordinates in metres.
    pub const fn new(x: f64, y: f64) -> Self {
        Self { x, y }
    }

    /// Euclidean distance to `other` [m].
    pub fn distance_to(self, other: Point) -> f64 {
        (other.x - self.x).hypot(other.y - self.y)
    }

    /// Direction from `self` to `other` [rad], in (-π, π].
    pub fn bearing_to(self, other: Point) -> f64 {
        (other.y - self.y).atan2(other.x - self.x)
    }

    /// The point `distance_m` away from `self` in direction `direction_rad`.
    pub fn offset(self, direction_rad: f64, distance_m: f64) -> Point {
        Point::new(
            self.x + distance_m * direction_rad.cos(),
            self.y + distance_m * direction_rad.sin(),
        )
    }

    /// True when both coordinates are finite.
    pub fn is_finite(self) -> bool {
        self.x.is_finite() && self.y.is_finite()
    }
}

/// A planar pose: position in the world frame [m] and heading [rad].
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Pose {
    /// x coordinate [m].
    pub x: f64,
    /// y coordinate [m].
    pub y: f64,
    /// Heading [rad], counter-clockwise from the world x axis.
    pub heading: f64,
}

impl Pose {
    /// A pose from metres and radians.
    pub const fn new(x: f64, y: f64, heading: f64) -> Self {
        Self { x, y, heading }
    }

    /// A pose from metres and a heading in degrees (the scenario files' unit).
    pub fn from_degrees(x: f64, y: f64, heading_deg: f64) -> Self {
        Self::new(x, y, heading_deg.to_radians())
    }

    /// The position part of the pose.
    pub const fn position(self) -> Point {
        Point::new(self.x, self.y)
    }

    /// Heading in degrees, wrapped to (-180, 180].
    pub fn heading_deg(self) -> f64 {
        wrap_angle(self.heading).to_degrees()
    }

    /// Transforms a point given in this pose's frame into the world frame
    /// (`self` is `world_from_body`).
    pub fn transform_point(self, point_in_body: Point) -> Point {
        let (sin, cos) = self.heading.sin_cos();
        Point::new(
            self.x + cos * point_in_body.x - sin * point_in_body.y,
            self.y + sin * point_in_body.x + cos * point_in_body.y,
        )
    }

    /// Transforms a world point into this pose's frame (`self` is `world_from_body`).
    pub fn inverse_transform_point(self, point_in_world: Point) -> Point {
        let (sin, cos) = self.heading.sin_cos();
        let dx = point_in_world.x - self.x;
        let dy = point_in_world.y - self.y;
        Point::new(cos * dx + sin * dy, -sin * dx + cos * dy)
    }

    /// True when every component is finite.
    pub fn is_finite(self) -> bool {
        self.x.is_finite() && self.y.is_finite() && self.heading.is_finite()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn wrap_angle_maps_pi_and_minus_pi_to_pi() {
        assert_eq!(wrap_angle(PI), PI);
        assert_eq!(wrap_angle(-PI), PI);
        assert_eq!(wrap_angle(3.0 * PI), PI);
        assert_eq!(wrap_angle(0.0), 0.0);
    }

    #[test]
    fn wrap_angle_keeps_nan() {
        assert!(wrap_angle(f64::NAN).is_nan());
    }

    #[test]
    fn wrap_to_tau_is_in_range() {
        assert_eq!(wrap_to_tau(-1e-300), 0.0);
        assert!((wrap_to_tau(-PI / 2.0) - 1.5 * PI).abs() < 1e-12);
    }

    #[test]
    fn transform_round_trips() {
        let world_from_body = Pose::new(1.0, -2.0, 0.7);
        let p = Point::new(3.0, 4.0);
        let back = world_from_body.inverse_transform_point(world_from_body.transform_point(p));
        assert!((back.x - p.x).abs() < 1e-12 && (back.y - p.y).abs() < 1e-12);
    }

    proptest! {
        #[test]
        fn wrap_angle_is_in_half_open_interval(a in -1e6f64..1e6) {
            let w = wrap_angle(a);
            prop_assert!(w > -PI && w <= PI, "wrap_angle({a}) = {w}");
            // Same direction: sin and cos agree.
            prop_assert!((w.sin() - a.sin()).abs() < 1e-6);
            prop_assert!((w.cos() - a.cos()).abs() < 1e-6);
        }
    }
}
