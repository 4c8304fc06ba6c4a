//! [`SimConfig`]: the scenario file's `[sim]` section, with one struct per sub-table
//! (`[sim.vehicle]`, `[sim.friction]`, `[[sim.landmarks]]`, `[[sim.walls]]`, `[sim.lidar]`,
//! `[sim.odometry]`) and the `validate` that names the offending key.
//!
//! Every section has `#[serde(default)]`, and the defaults are the seed scenario (see
//! [`crate::seed_scenario`] for the landmark layout and why it was chosen). Units are SI;
//! angles are degrees here (fields named `*_deg`) and radians everywhere past this file.
//!
//! Deliberately absent: the mission (route, start pose, seed) and the runner's settings, which
//! belong to the scenario's other sections; and any file IO (the lead's runner parses files).

use geometry::Point;
use serde::{Deserialize, Serialize};

use crate::driven_wheel::MotorConfig;
use crate::error::{
    ConfigError, check_finite, check_finite_pair, check_mu, check_noise_variance,
    check_non_negative, check_physical, check_positive,
};
pub use crate::landmark_config::LandmarkConfig;
use crate::seed_scenario;
use crate::steering::SteeringConfig;
use crate::tyre::TyreModel;

/// The `[sim]` section: rates, vehicle, floor friction, obstacles and sensors.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SimConfig {
    /// Physics (rapier) step rate [Hz], at most [`MAX_PHYSICS_RATE_HZ`]; one
    /// [`crate::SimWorld::step`] lasts `1 / physics_rate_hz`.
    pub physics_rate_hz: f64,
    /// Control rate [Hz] at which the runner reads odometry and sets commands; must divide
    /// `physics_rate_hz`.
    pub control_rate_hz: f64,
    /// Simulated time after which the runner stops the mission [s].
    pub time_limit_s: f64,
    /// The bicycle: body, wheels, motor, steering and tyres.
    pub vehicle: VehicleConfig,
    /// The floor's friction coefficient field.
    pub friction: FrictionConfig,
    /// Landmark posts; landmark ids are 1-based positions in this list (like the seed's).
    pub landmarks: Vec<LandmarkConfig>,
    /// Fixed box obstacles (walls, crates).
    pub walls: Vec<WallConfig>,
    /// The lidar.
    pub lidar: LidarConfig,
    /// Wheel-encoder and gyro noise.
    pub odometry: OdometryConfig,
}

impl Default for SimConfig {
    fn default() -> Self {
        Self {
            physics_rate_hz: 200.0,
            control_rate_hz: 50.0,
            time_limit_s: 200.0,
            vehicle: VehicleConfig::default(),
            friction: FrictionConfig::default(),
            landmarks: seed_scenario::landmarks(),
            walls: Vec::new(),
            lidar: LidarConfig::default(),
            odometry: OdometryConfig::default(),
        }
    }
}

/// Largest `sim.physics_rate_hz`: a 10 µs step, 500 times the seed's 200 Hz. Far above it a
/// run does not end in any useful time.
pub const MAX_PHYSICS_RATE_HZ: f64 = 100_000.0;

impl SimConfig {
    /// Checks every value; the error names the first offending key and says what is allowed.
    pub fn validate(&self) -> Result<(), ConfigError> {
        if !(self.physics_rate_hz > 0.0 && self.physics_rate_hz <= MAX_PHYSICS_RATE_HZ) {
            return Err(ConfigError::new(
                "sim.physics_rate_hz",
                format!("must be > 0 and <= {MAX_PHYSICS_RATE_HZ}"),
                self.physics_rate_hz,
            ));
        }
        check_positive("sim.control_rate_hz", self.control_rate_hz)?;
        check_positive("sim.time_limit_s", self.time_limit_s)?;
        check_whole_ratio(
            "sim.control_rate_hz",
            "sim.physics_rate_hz",
            self.physics_rate_hz,
            self.control_rate_hz,
        )?;
        self.vehicle.validate()?;
        self.friction.validate()?;
        for (index, landmark) in self.landmarks.iter().enumerate() {
            landmark.validate(&format!("sim.landmarks[{index}]"))?;
        }
        for (index, wall) in self.walls.iter().enumerate() {
            wall.validate(&format!("sim.walls[{index}]"))?;
        }
        self.lidar.validate()?;
        check_whole_ratio(
            "sim.lidar.rate_hz",
            "sim.control_rate_hz",
            self.control_rate_hz,
            self.lidar.rate_hz,
        )?;
        self.odometry.validate()
    }

    /// Physics steps per control period (`physics_rate_hz / control_rate_hz`, validated whole).
    pub fn steps_per_control(&self) -> u64 {
        whole_ratio(self.physics_rate_hz, self.control_rate_hz)
    }

    /// Physics steps per lidar scan (`physics_rate_hz / lidar.rate_hz`, validated whole).
    pub fn steps_per_scan(&self) -> u64 {
        whole_ratio(self.physics_rate_hz, self.lidar.rate_hz)
    }

    /// The physics step [s].
    pub fn physics_dt_s(&self) -> f64 {
        1.0 / self.physics_rate_hz
    }
}

/// `[sim.vehicle]`: the bicycle's body, wheels and low-level controllers.
///
/// The body is a box of `length_m` x `width_m` with its centre of mass at the box centre,
/// which is also the robot's reference point (the pose the world reports). The rear axle is
/// `cg_to_rear_axle_m` behind it, the front axle `wheelbase_m - cg_to_rear_axle_m` ahead.
/// The sizes, the mass, the wheel's inertia and the motor's torque each lie in
/// [`crate::PHYSICAL_MAGNITUDES`] (1e-6 to 1e6, SI units).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct VehicleConfig {
    /// Total mass [kg]; the yaw inertia follows from the box shape, `m (l² + w²) / 12`.
    pub mass_kg: f64,
    /// Body length along the heading [m] (collision box).
    pub length_m: f64,
    /// Body width [m] (collision box).
    pub width_m: f64,
    /// Distance between the axles [m].
    pub wheelbase_m: f64,
    /// Distance from the centre of mass back to the rear axle [m]; in `(0, wheelbase_m)`.
    pub cg_to_rear_axle_m: f64,
    /// Rear (driven) wheel radius [m].
    pub wheel_radius_m: f64,
    /// Spin inertia of the rear wheel plus the drivetrain reflected to it [kg m²].
    pub wheel_inertia_kgm2: f64,
    /// Commanded speeds are clamped to ±this [m/s].
    pub max_speed_mps: f64,
    /// Coulomb friction of the body against walls and posts (rapier contacts) [-].
    pub contact_friction: f64,
    /// The rear wheel's speed-controlled motor.
    pub motor: MotorConfig,
    /// The front wheel's steering actuator and yaw-rate loop.
    pub steering: SteeringConfig,
    /// The tyre force law used at both axles.
    pub tyre: TyreModel,
}

impl Default for VehicleConfig {
    fn default() -> Self {
        Self {
            mass_kg: 20.0,
            length_m: 0.7,
            width_m: 0.4,
            wheelbase_m: 0.5,
            cg_to_rear_axle_m: 0.25,
            wheel_radius_m: 0.1,
            wheel_inertia_kgm2: 0.012,
            max_speed_mps: 8.0,
            contact_friction: 0.5,
            motor: MotorConfig::default(),
            steering: SteeringConfig::default(),
            tyre: TyreModel::default(),
        }
    }
}

impl VehicleConfig {
    /// Checks every value of `[sim.vehicle]`.
    pub fn validate(&self) -> Result<(), ConfigError> {
        check_physical("sim.vehicle.mass_kg", self.mass_kg)?;
        check_physical("sim.vehicle.length_m", self.length_m)?;
        check_physical("sim.vehicle.width_m", self.width_m)?;
        check_physical("sim.vehicle.wheelbase_m", self.wheelbase_m)?;
        if !(self.cg_to_rear_axle_m > 0.0 && self.cg_to_rear_axle_m < self.wheelbase_m) {
            return Err(ConfigError::new(
                "sim.vehicle.cg_to_rear_axle_m",
                format!(
                    "must be in (0, sim.vehicle.wheelbase_m = {})",
                    self.wheelbase_m
                ),
                self.cg_to_rear_axle_m,
            ));
        }
        check_physical("sim.vehicle.wheel_radius_m", self.wheel_radius_m)?;
        check_physical("sim.vehicle.wheel_inertia_kgm2", self.wheel_inertia_kgm2)?;
        check_positive("sim.vehicle.max_speed_mps", self.max_speed_mps)?;
        check_non_negative("sim.vehicle.contact_friction", self.contact_friction)?;
        self.motor.validate("sim.vehicle.motor")?;
        self.steering.validate("sim.vehicle.steering")?;
        self.tyre.validate("sim.vehicle.tyre")
    }

    /// Distance from the centre of mass forward to the front axle [m].
    pub fn cg_to_front_axle_m(&self) -> f64 {
        self.wheelbase_m - self.cg_to_rear_axle_m
    }
}

/// `[sim.friction]`: the floor's friction coefficient, a default plus patches.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct FrictionConfig {
    /// Friction coefficient outside every patch [-].
    pub default_mu: f64,
    /// Patches with their own coefficient; where patches overlap, the later one wins.
    pub patches: Vec<PatchConfig>,
}

impl Default for FrictionConfig {
    fn default() -> Self {
        Self {
            default_mu: 0.9,
            patches: Vec::new(),
        }
    }
}

impl FrictionConfig {
    /// Checks `[sim.friction]` and every patch.
    pub fn validate(&self) -> Result<(), ConfigError> {
        check_mu("sim.friction.default_mu", self.default_mu)?;
        for (index, patch) in self.patches.iter().enumerate() {
            patch.validate(&format!("sim.friction.patches[{index}]"))?;
        }
        Ok(())
    }
}

/// One `[[sim.friction.patches]]` entry: either a box (`centre_m` + `half_extents_m`
/// [+ `angle_deg`]) or a polygon (`vertices_m`, at least 3, any winding, may be concave).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PatchConfig {
    /// Friction coefficient on the patch [-].
    pub mu: f64,
    /// Box centre in the world frame [m].
    #[serde(default)]
    pub centre_m: Option<[f64; 2]>,
    /// Box half length (along its own x) and half width [m].
    #[serde(default)]
    pub half_extents_m: Option<[f64; 2]>,
    /// Box rotation, counter-clockwise [deg].
    #[serde(default)]
    pub angle_deg: f64,
    /// Polygon vertices in the world frame [m].
    #[serde(default)]
    pub vertices_m: Vec<[f64; 2]>,
}

impl PatchConfig {
    /// A box patch centred at `centre`, with half extents [m], rotated by `angle_deg`.
    pub fn rectangle(mu: f64, centre: Point, half_extents_m: [f64; 2], angle_deg: f64) -> Self {
        Self {
            mu,
            centre_m: Some([centre.x, centre.y]),
            half_extents_m: Some(half_extents_m),
            angle_deg,
            vertices_m: Vec::new(),
        }
    }

    /// A polygon patch with the given vertices [m].
    pub fn polygon(mu: f64, vertices: &[Point]) -> Self {
        Self {
            mu,
            centre_m: None,
            half_extents_m: None,
            angle_deg: 0.0,
            vertices_m: vertices.iter().map(|p| [p.x, p.y]).collect(),
        }
    }

    /// Checks the patch; `key` is its dotted position, e.g. `sim.friction.patches[0]`.
    pub fn validate(&self, key: &str) -> Result<(), ConfigError> {
        check_mu(&format!("{key}.mu"), self.mu)?;
        let is_box = self.centre_m.is_some() || self.half_extents_m.is_some();
        let is_polygon = !self.vertices_m.is_empty();
        match (is_box, is_polygon) {
            (true, true) => Err(ConfigError::new(
                key,
                "must be either a box (centre_m, half_extents_m) or a polygon (vertices_m), not both",
                "both",
            )),
            (false, false) => Err(ConfigError::new(
                key,
                "must give a box (centre_m, half_extents_m) or a polygon (vertices_m)",
                "neither",
            )),
            (true, false) => {
                let centre = self.centre_m.ok_or_else(|| {
                    ConfigError::new(format!("{key}.centre_m"), "must be given for a box", "none")
                })?;
                let half = self.half_extents_m.ok_or_else(|| {
                    ConfigError::new(
                        format!("{key}.half_extents_m"),
                        "must be given for a box",
                        "none",
                    )
                })?;
                check_finite_pair(&format!("{key}.centre_m"), centre)?;
                check_positive(&format!("{key}.half_extents_m[0]"), half[0])?;
                check_positive(&format!("{key}.half_extents_m[1]"), half[1])?;
                check_finite(&format!("{key}.angle_deg"), self.angle_deg)
            }
            (false, true) => {
                if self.vertices_m.len() < 3 {
                    return Err(ConfigError::new(
                        format!("{key}.vertices_m"),
                        "must have at least 3 vertices",
                        self.vertices_m.len(),
                    ));
                }
                for (index, vertex) in self.vertices_m.iter().enumerate() {
                    check_finite_pair(&format!("{key}.vertices_m[{index}]"), *vertex)?;
                }
                Ok(())
            }
        }
    }
}

/// One `[[sim.walls]]` entry: a fixed box obstacle.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WallConfig {
    /// Box centre in the world frame [m].
    pub centre_m: [f64; 2],
    /// Half length (along the box's own x) and half width [m].
    pub half_extents_m: [f64; 2],
    /// Rotation, counter-clockwise [deg].
    #[serde(default)]
    pub angle_deg: f64,
}

impl WallConfig {
    /// Checks the wall; `key` is its dotted position, e.g. `sim.walls[0]`.
    pub fn validate(&self, key: &str) -> Result<(), ConfigError> {
        check_finite_pair(&format!("{key}.centre_m"), self.centre_m)?;
        check_positive(&format!("{key}.half_extents_m[0]"), self.half_extents_m[0])?;
        check_positive(&format!("{key}.half_extents_m[1]"), self.half_extents_m[1])?;
        check_finite(&format!("{key}.angle_deg"), self.angle_deg)
    }

    /// The wall's corners in the world frame, anticlockwise [m].
    pub fn corners(&self) -> [Point; 4] {
        box_corners(
            Point::new(self.centre_m[0], self.centre_m[1]),
            self.half_extents_m,
            self.angle_deg.to_radians(),
        )
    }

    /// Distance from `point` to the wall [m]: to its nearest face or corner, 0 on or inside it.
    pub fn distance_to(&self, point: Point) -> f64 {
        let (sin, cos) = self.angle_deg.to_radians().sin_cos();
        let (dx, dy) = (point.x - self.centre_m[0], point.y - self.centre_m[1]);
        let along = (cos * dx + sin * dy).abs() - self.half_extents_m[0];
        let across = (-sin * dx + cos * dy).abs() - self.half_extents_m[1];
        along.max(0.0).hypot(across.max(0.0))
    }
}

/// The corners of a box centred at `centre` with half extents `[along, across]` [m], turned
/// `angle_rad` counter-clockwise, anticlockwise from the (+along, +across) corner.
pub fn box_corners(centre: Point, half_extents_m: [f64; 2], angle_rad: f64) -> [Point; 4] {
    let (sin, cos) = angle_rad.sin_cos();
    let [hx, hy] = half_extents_m;
    [(hx, hy), (-hx, hy), (-hx, -hy), (hx, -hy)]
        .map(|(x, y)| Point::new(centre.x + cos * x - sin * y, centre.y + sin * x + cos * y))
}

/// `[sim.lidar]`: a planar scanning lidar mounted on the robot's centre line.
///
/// Beam `k` points at `-fov/2 + k·fov/beams` for a full circle (`fov_deg = 360`, no duplicate
/// beam at +180°) and at `-fov/2 + k·fov/(beams-1)` otherwise (both edges included).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LidarConfig {
    /// Scan rate [Hz]; must divide `sim.control_rate_hz`.
    pub rate_hz: f64,
    /// Field of view, centred on the heading [deg], in (0, 360].
    pub fov_deg: f64,
    /// Number of beams per scan, >= 1.
    pub beams: usize,
    /// Maximum range [m]; a landmark is observed when its centre is at most this far away.
    pub max_range_m: f64,
    /// Mounting offset forward of the robot's reference point, along the heading [m].
    pub offset_m: f64,
    /// Variance of the Gaussian noise on each raw beam range [m²].
    pub beam_range_var: f64,
}

impl Default for LidarConfig {
    fn default() -> Self {
        Self {
            rate_hz: 10.0,
            fov_deg: 360.0,
            beams: 360,
            max_range_m: seed_scenario::LIDAR_MAX_RANGE_M,
            offset_m: 0.0,
            beam_range_var: 1e-4,
        }
    }
}

/// Upper bound on `sim.lidar.beams`: a sanity limit, not a physical one.
pub const MAX_LIDAR_BEAMS: usize = 100_000;

impl LidarConfig {
    /// Checks `[sim.lidar]`.
    pub fn validate(&self) -> Result<(), ConfigError> {
        check_positive("sim.lidar.rate_hz", self.rate_hz)?;
        if !(self.fov_deg > 0.0 && self.fov_deg <= 360.0) {
            return Err(ConfigError::new(
                "sim.lidar.fov_deg",
                "must be in (0, 360]",
                self.fov_deg,
            ));
        }
        if self.beams < 1 {
            return Err(ConfigError::new(
                "sim.lidar.beams",
                "must be >= 1",
                self.beams,
            ));
        }
        if self.beams > MAX_LIDAR_BEAMS {
            return Err(ConfigError::new(
                "sim.lidar.beams",
                format!("must be <= {MAX_LIDAR_BEAMS}"),
                self.beams,
            ));
        }
        check_positive("sim.lidar.max_range_m", self.max_range_m)?;
        check_finite("sim.lidar.offset_m", self.offset_m)?;
        check_noise_variance("sim.lidar.beam_range_var", self.beam_range_var)
    }
}

/// `[sim.odometry]`: noise of the wheel encoder speed and the gyro yaw rate (the seed's Q).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct OdometryConfig {
    /// Variance of the speed reading's Gaussian noise [(m/s)²].
    pub v_var: f64,
    /// Variance of the yaw-rate reading's Gaussian noise [(rad/s)²].
    pub om_var: f64,
}

impl Default for OdometryConfig {
    fn default() -> Self {
        Self {
            v_var: 0.01,
            om_var: 0.25,
        }
    }
}

impl OdometryConfig {
    /// Checks `[sim.odometry]`.
    pub fn validate(&self) -> Result<(), ConfigError> {
        check_noise_variance("sim.odometry.v_var", self.v_var)?;
        check_noise_variance("sim.odometry.om_var", self.om_var)
    }
}

/// Relative tolerance for "a whole number of steps".
const WHOLE_RATIO_TOLERANCE: f64 = 1e-9;

/// `fast_hz / slow_hz` must be a whole number >= 1 (`slow_key` names the slower rate).
fn check_whole_ratio(
    slow_key: &str,
    fast_key: &str,
    fast_hz: f64,
    slow_hz: f64,
) -> Result<(), ConfigError> {
    let ratio = fast_hz / slow_hz;
    if ratio >= 1.0 - WHOLE_RATIO_TOLERANCE
        && (ratio - ratio.round()).abs() <= WHOLE_RATIO_TOLERANCE * ratio
    {
        Ok(())
    } else {
        Err(ConfigError::new(
            slow_key,
            format!("must divide {fast_key} = {fast_hz} a whole number of times"),
            slow_hz,
        ))
    }
}

/// `fast_hz / slow_hz` rounded (validated whole by [`check_whole_ratio`]), at least 1.
fn whole_ratio(fast_hz: f64, slow_hz: f64) -> u64 {
    let ratio = (fast_hz / slow_hz).round();
    if ratio >= 1.0 { ratio as u64 } else { 1 }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_is_the_seed_scenario_and_valid() {
        let config = SimConfig::default();
        assert_eq!(config.validate(), Ok(()));
        assert_eq!(config.landmarks.len(), 6);
        assert_eq!(config.steps_per_control(), 4);
        assert_eq!(config.steps_per_scan(), 20);
        assert_eq!(config.odometry.v_var, 0.01);
        assert_eq!(config.odometry.om_var, 0.25);
        assert_eq!(config.landmarks[0].range_var, 0.01);
        assert_eq!(config.landmarks[3].range_var, 0.09);
        assert!(config.landmarks.iter().all(|l| l.bearing_var == 0.25));
    }

    #[test]
    fn zero_beams_names_the_key() {
        let mut config = SimConfig::default();
        config.lidar.beams = 0;
        let error = config.validate().unwrap_err();
        assert_eq!(error.key, "sim.lidar.beams");
        assert_eq!(error.to_string(), "sim.lidar.beams must be >= 1 (got 0)");
    }

    /// An edit that breaks one value of a config.
    type Breakage = fn(&mut SimConfig);

    #[test]
    fn bad_values_name_their_keys() {
        let cases: Vec<(Breakage, &str)> = vec![
            (|c| c.physics_rate_hz = -1.0, "sim.physics_rate_hz"),
            (|c| c.control_rate_hz = 30.0, "sim.control_rate_hz"),
            (|c| c.lidar.rate_hz = 20.0, "sim.lidar.rate_hz"),
            (|c| c.lidar.fov_deg = 400.0, "sim.lidar.fov_deg"),
            (|c| c.lidar.max_range_m = f64::NAN, "sim.lidar.max_range_m"),
            (
                |c| c.landmarks[2].radius_m = 0.0,
                "sim.landmarks[2].radius_m",
            ),
            (
                |c| c.landmarks[5].range_var = -0.1,
                "sim.landmarks[5].range_var",
            ),
            (
                |c| c.vehicle.cg_to_rear_axle_m = 0.6,
                "sim.vehicle.cg_to_rear_axle_m",
            ),
            (|c| c.vehicle.mass_kg = 0.0, "sim.vehicle.mass_kg"),
            (|c| c.vehicle.tyre.shape_c = 3.0, "sim.vehicle.tyre.shape_c"),
            (
                |c| c.vehicle.motor.max_torque_nm = 0.0,
                "sim.vehicle.motor.max_torque_nm",
            ),
            (
                |c| c.vehicle.steering.max_steer_deg = 95.0,
                "sim.vehicle.steering.max_steer_deg",
            ),
            (|c| c.friction.default_mu = -0.2, "sim.friction.default_mu"),
            (|c| c.odometry.om_var = f64::INFINITY, "sim.odometry.om_var"),
            (
                |c| {
                    c.walls.push(WallConfig {
                        centre_m: [0.0, 0.0],
                        half_extents_m: [1.0, 0.0],
                        angle_deg: 0.0,
                    })
                },
                "sim.walls[0].half_extents_m[1]",
            ),
        ];
        for (edit, key) in cases {
            let mut config = SimConfig::default();
            edit(&mut config);
            let error = config.validate().unwrap_err();
            assert_eq!(error.key, key, "{error}");
            assert!(error.to_string().starts_with(key), "{error}");
        }
    }

    #[test]
    fn patches_must_be_exactly_one_shape() {
        let mut both = PatchConfig::rectangle(0.3, Point::new(0.0, 0.0), [1.0, 1.0], 0.0);
        both.vertices_m = vec![[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]];
        let error = both.validate("sim.friction.patches[0]").unwrap_err();
        assert_eq!(error.key, "sim.friction.patches[0]");
        assert!(error.requirement.contains("not both"));

        let mut neither = PatchConfig::polygon(0.3, &[]);
        neither.vertices_m.clear();
        assert!(
            neither
                .validate("p")
                .unwrap_err()
                .requirement
                .contains("must give")
        );

        let two = PatchConfig::polygon(0.3, &[Point::new(0.0, 0.0), Point::new(1.0, 0.0)]);
        assert_eq!(two.validate("p").unwrap_err().key, "p.vertices_m");

        let mut half_box = PatchConfig::rectangle(0.3, Point::new(0.0, 0.0), [1.0, 1.0], 0.0);
        half_box.half_extents_m = None;
        assert_eq!(half_box.validate("p").unwrap_err().key, "p.half_extents_m");
    }

    fn from_pairs<'de, T: Deserialize<'de>, V>(pairs: Vec<(&'de str, V)>) -> Result<T, String>
    where
        V: serde::de::IntoDeserializer<'de, serde::de::value::Error>,
    {
        let map =
            serde::de::value::MapDeserializer::<_, serde::de::value::Error>::new(pairs.into_iter());
        T::deserialize(map).map_err(|e| e.to_string())
    }

    #[test]
    fn serde_fills_defaults_and_rejects_unknown_keys() {
        let empty: Vec<(&str, f64)> = Vec::new();
        assert_eq!(from_pairs::<SimConfig, _>(empty), Ok(SimConfig::default()));
        let partial: LidarConfig = from_pairs(vec![("max_range_m", 30.0)]).unwrap();
        assert_eq!(
            partial,
            LidarConfig {
                max_range_m: 30.0,
                ..LidarConfig::default()
            }
        );
        let error = from_pairs::<SimConfig, _>(vec![("physics_hz", 100.0)]).unwrap_err();
        assert!(error.contains("unknown field `physics_hz`"), "{error}");
        let error = from_pairs::<LidarConfig, _>(vec![("range_m", 1.0)]).unwrap_err();
        assert!(error.contains("unknown field `range_m`"), "{error}");
        // A landmark needs its position; the rest defaults to the seed's values.
        let landmark: LandmarkConfig = from_pairs(vec![("x", 3.0), ("y", 4.0)]).unwrap();
        assert_eq!(landmark, LandmarkConfig::new(3.0, 4.0, 0.01, 0.25));
        let error = from_pairs::<LandmarkConfig, _>(vec![("x", 3.0)]).unwrap_err();
        assert!(error.contains("missing field `y`"), "{error}");
    }

    #[test]
    fn a_wall_knows_its_corners_and_its_distance() {
        let wall = WallConfig {
            centre_m: [10.0, 5.0],
            half_extents_m: [2.0, 1.0],
            angle_deg: 90.0,
        };
        // Turned a quarter: 2 m half length along world y, 1 m half width along world x.
        let corners = wall.corners();
        let expected = [(9.0, 7.0), (9.0, 3.0), (11.0, 3.0), (11.0, 7.0)];
        for (corner, (x, y)) in corners.iter().zip(expected) {
            assert!(
                (corner.x - x).abs() < 1e-12 && (corner.y - y).abs() < 1e-12,
                "{corner:?}"
            );
        }
        assert_eq!(wall.distance_to(Point::new(10.0, 5.0)), 0.0);
        assert!((wall.distance_to(Point::new(14.0, 5.0)) - 3.0).abs() < 1e-12);
        assert!((wall.distance_to(Point::new(10.0, 10.0)) - 3.0).abs() < 1e-12);
        // Off a corner: the distance to the corner (11, 7).
        assert!((wall.distance_to(Point::new(14.0, 11.0)) - 5.0).abs() < 1e-12);
    }

    #[test]
    fn whole_ratio_accepts_exact_multiples_only() {
        assert!(check_whole_ratio("slow", "fast", 200.0, 50.0).is_ok());
        assert!(check_whole_ratio("slow", "fast", 100.0, 100.0).is_ok());
        assert!(check_whole_ratio("slow", "fast", 100.0, 30.0).is_err());
        assert!(check_whole_ratio("slow", "fast", 50.0, 100.0).is_err());
        assert_eq!(whole_ratio(1000.0, 10.0), 100);
    }
}
