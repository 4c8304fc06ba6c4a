//! A mission through waypoints with headings: its configuration sections
//! ([`MissionConfig`], [`PlannerConfig`], [`PoseConfig`]) and its plan
//! ([`MissionPlan`]), the shortest Dubins path of each leg start → waypoint 0 →
//! … → last waypoint, chained into one [`Path`] for the controller.
//!
//! Each leg is planned on its own: the waypoint poses fix the junctions, so the
//! sum of shortest legs is the shortest path through them. This file does not read
//! files (the caller deserializes), nor know the vehicle's limits (see
//! [`crate::lateral_accel_margin`]), nor avoid obstacles.

use geometry::Pose;
use serde::{Deserialize, Serialize};

use crate::dubins::{DubinsPath, Word};
use crate::error::{ConfigError, PlanError};
use crate::path::Path;

/// A pose as written in a configuration file: metres and degrees.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PoseConfig {
    /// x coordinate [m], world frame.
    pub x: f64,
    /// y coordinate [m], world frame.
    pub y: f64,
    /// Heading [deg], counter-clockwise from the world x axis; any value (it is
    /// wrapped).
    pub heading_deg: f64,
}

/// The `[mission]` section: where the robot starts, the waypoints it must pass
/// (in order, each with the heading to pass it with) and its speed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MissionConfig {
    /// The start pose.
    pub start: PoseConfig,
    /// The waypoints in travel order; at least one.
    pub waypoints: Vec<PoseConfig>,
    /// Cruise speed [m/s], > 0.
    pub speed: f64,
    /// A waypoint counts as reached when the robot passes within this distance of it
    /// [m], > 0. Default 1 m.
    #[serde(default = "default_waypoint_radius")]
    pub waypoint_radius: f64,
}

fn default_waypoint_radius() -> f64 {
    1.0
}

/// The `[planner]` section.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PlannerConfig {
    /// Turn radius ρ of the planned arcs [m], > 0. Default 5 m (the seed's).
    /// Independent of the vehicle's lateral limit: at speed v the arcs need
    /// v²/ρ, so choose ρ > v²/a_max to leave a margin for corrections.
    pub turn_radius: f64,
}

/// The planned mission: one shortest Dubins path per leg.
#[derive(Debug, Clone, PartialEq)]
pub struct MissionPlan {
    /// Leg i goes from pose i to pose i + 1, where pose 0 is the start and pose
    /// i + 1 is waypoint i.
    pub legs: Vec<DubinsPath>,
}

/// Largest |x| or |y| a mission may use [m]: far beyond any robot's world, and small
/// enough that Dubins lengths stay exact to well below a millimetre.
pub const MAX_ABS_COORDINATE_M: f64 = 1e6;
/// Largest |heading| in a scenario [deg]; larger values lose precision when wrapped.
pub const MAX_ABS_HEADING_DEG: f64 = 3600.0;
/// Largest mission speed [m/s].
pub const MAX_SPEED_MPS: f64 = 100.0;
/// Smallest turn radius [m].
pub const MIN_TURN_RADIUS_M: f64 = 1e-3;
/// Largest turn radius [m].
pub const MAX_TURN_RADIUS_M: f64 = 1e5;

impl PoseConfig {
    /// The pose in SI units (heading in radians).
    pub fn to_pose(&self) -> Pose {
        Pose::from_degrees(self.x, self.y, self.heading_deg)
    }

    /// Checks that every field is finite; `key` is this pose's key, e.g.
    /// `mission.waypoints[2]`.
    fn validate_as(&self, key: &str) -> Result<(), ConfigError> {
        for (field, value) in [
            ("x", self.x),
            ("y", self.y),
            ("heading_deg", self.heading_deg),
        ] {
            if !value.is_finite() {
                return Err(ConfigError::NotFinite {
                    key: format!("{key}.{field}"),
                    value,
                });
            }
            let (limit, unit) = if field == "heading_deg" {
                (MAX_ABS_HEADING_DEG, "deg")
            } else {
                (MAX_ABS_COORDINATE_M, "m")
            };
            if value.abs() > limit {
                return Err(ConfigError::OutOfRange {
                    key: format!("{key}.{field}"),
                    value,
                    min: -limit,
                    max: limit,
                    unit,
                });
            }
        }
        Ok(())
    }
}

impl MissionConfig {
    /// The waypoints in SI units, in travel order.
    pub fn waypoint_poses(&self) -> Vec<Pose> {
        self.waypoints.iter().map(PoseConfig::to_pose).collect()
    }

    /// Checks the section: finite poses, at least one waypoint, finite speed > 0.
    pub fn validate(&self) -> Result<(), ConfigError> {
        self.start.validate_as("mission.start")?;
        if self.waypoints.is_empty() {
            return Err(ConfigError::Empty {
                key: "mission.waypoints".to_owned(),
            });
        }
        for (i, waypoint) in self.waypoints.iter().enumerate() {
            waypoint.validate_as(&format!("mission.waypoints[{i}]"))?;
        }
        if !(self.speed.is_finite() && self.speed > 0.0) {
            return Err(ConfigError::NotPositive {
                key: "mission.speed".to_owned(),
                value: self.speed,
            });
        }
        if !(self.waypoint_radius.is_finite() && self.waypoint_radius > 0.0) {
            return Err(ConfigError::NotPositive {
                key: "mission.waypoint_radius".to_owned(),
                value: self.waypoint_radius,
            });
        }
        if self.speed > MAX_SPEED_MPS {
            return Err(ConfigError::OutOfRange {
                key: "mission.speed".to_owned(),
                value: self.speed,
                min: 0.0,
                max: MAX_SPEED_MPS,
                unit: "m/s",
            });
        }
        Ok(())
    }

    /// The start followed by the waypoints, in SI units.
    pub fn poses(&self) -> Vec<Pose> {
        std::iter::once(&self.start)
            .chain(&self.waypoints)
            .map(PoseConfig::to_pose)
            .collect()
    }
}

impl Default for PlannerConfig {
    fn default() -> Self {
        PlannerConfig { turn_radius: 5.0 }
    }
}

impl PlannerConfig {
    /// Checks the section: finite turn radius > 0.
    pub fn validate(&self) -> Result<(), ConfigError> {
        if !(self.turn_radius.is_finite() && self.turn_radius > 0.0) {
            return Err(ConfigError::NotPositive {
                key: "planner.turn_radius".to_owned(),
                value: self.turn_radius,
            });
        }
        if !(MIN_TURN_RADIUS_M..=MAX_TURN_RADIUS_M).contains(&self.turn_radius) {
            return Err(ConfigError::OutOfRange {
                key: "planner.turn_radius".to_owned(),
                value: self.turn_radius,
                min: MIN_TURN_RADIUS_M,
                max: MAX_TURN_RADIUS_M,
                unit: "m",
            });
        }
        Ok(())
    }
}

impl MissionPlan {
    /// Validates both sections and plans the shortest Dubins path of every leg.
    pub fn plan(
        mission: &MissionConfig,
        planner: &PlannerConfig,
    ) -> Result<MissionPlan, PlanError> {
        mission.validate()?;
        planner.validate()?;
        let legs = mission
            .poses()
            .windows(2)
            .enumerate()
            .map(|(leg, pair)| {
                DubinsPath::shortest(pair[0], pair[1], planner.turn_radius)
                    .ok_or(PlanError::NoPath { leg })
            })
            .collect::<Result<Vec<_>, _>>()?;
        Ok(MissionPlan { legs })
    }

    /// The shortest Dubins path through `poses` (the first is the start) with turn radius
    /// `turn_radius_m`: how a re-plan from the current estimate is made.
    pub fn through(poses: &[Pose], turn_radius_m: f64) -> Result<MissionPlan, PlanError> {
        PlannerConfig {
            turn_radius: turn_radius_m,
        }
        .validate()?;
        if poses.len() < 2 {
            return Err(PlanError::Config(ConfigError::Empty {
                key: "mission.waypoints".to_owned(),
            }));
        }
        let legs = poses
            .windows(2)
            .enumerate()
            .map(|(leg, pair)| {
                DubinsPath::shortest(pair[0], pair[1], turn_radius_m)
                    .ok_or(PlanError::NoPath { leg })
            })
            .collect::<Result<Vec<_>, _>>()?;
        Ok(MissionPlan { legs })
    }

    /// Total length of all legs [m].
    pub fn total_length_m(&self) -> f64 {
        self.legs.iter().map(DubinsPath::length_m).sum()
    }

    /// Total length [m] had every leg used RSR, the only tangent the seed's code
    /// builds: the baseline the shortest-word plan improves on. RSR exists for every
    /// planned leg; NaN if one did not.
    pub fn seed_rsr_total_length_m(&self) -> f64 {
        self.legs
            .iter()
            .map(|leg| {
                DubinsPath::with_word(leg.start(), leg.goal(), leg.turn_radius_m(), Word::Rsr)
                    .map_or(f64::NAN, |rsr| rsr.length_m())
            })
            .sum()
    }

    /// All legs' segments in order (three per leg, zero-length ones kept), with
    /// `waypoint_s_m[i]` the arc length at which waypoint i is reached.
    pub fn path(&self) -> Path {
        let segments = self.legs.iter().flat_map(DubinsPath::segments).collect();
        let waypoint_s_m = self
            .legs
            .iter()
            .scan(0.0, |s_m, leg| {
                *s_m += leg.length_m();
                Some(*s_m)
            })
            .collect();
        Path {
            segments,
            waypoint_s_m,
        }
    }
}
