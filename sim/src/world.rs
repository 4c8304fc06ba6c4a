//! [`SimWorld`]: the top-down rapier2d world with the bicycle robot, its floor, obstacles and
//! sensors, advanced one physics step at a time.
//!
//! # The step
//!
//! Like rapier's own pipeline, [`SimWorld::step`] runs named stages in a fixed order, each
//! reading the state the previous one left:
//!
//! 1. **command**: the held [`DriveCommand`] (sanitised) sets the rear motor's speed-loop
//!    target (and integral) and the steer angle through the kinematic inverse + yaw-rate loop.
//! 2. **tyre forces**: at each axle's contact point, the contact velocity from the body, μ
//!    from the [`FrictionField`], the static normal load, and the [`TyreModel`] give the
//!    force; the rear wheel's spin is advanced implicitly under its motor torque and against
//!    its longitudinal force (see [`crate::driven_wheel`]). Both forces are set on the body at their points.
//! 3. **physics**: one rapier step of `dt = 1 / physics_rate_hz` with zero gravity; the body
//!    collides with posts and walls through rapier's contacts.
//! 4. **sensors**: the tick advances and the gyro's unwrapped heading accumulates (the
//!    encoder's wheel angle advanced in stage 2). Readings are taken on demand:
//!    [`SimWorld::read_odometry`] at the control rate, [`SimWorld::scan_lidar`] at the lidar's.
//!
//! After stages 1 and 4 a NaN or infinite state fails the step, naming it ([`SimError`]).
//!
//! The floor is not a collider: in top-down 2D there is no floor contact, so all ground
//! friction is the tyre model's; rapier's Coulomb friction acts only between the body and
//! obstacles. Normal loads are static, from the axle geometry: `N_f = m g l_r / L`,
//! `N_r = m g l_f / L` (g = 9.81 m/s², used for nothing else).
//!
//! # Time and determinism
//!
//! Simulated time is `tick / physics_rate_hz`, never an accumulated sum. Physics runs in f32
//! (rapier's `Real`); the API is f64. The same config, initial pose and seed give a
//! bit-identical run on the same binary (rapier's maps use fixed hashers; the world is built
//! in config order; noise comes from per-source ChaCha streams, see [`crate::noise`]).
//!
//! # Queries
//!
//! The lidar casts rays through rapier's query pipeline, a view of the broad-phase BVH. That
//! BVH is empty before the first step and stale after a teleport, so [`SimWorld::new`] and
//! [`SimWorld::kidnap`] refresh it with a collision-only pipeline pass
//! (`PhysicsWorld::detect_collisions`), and a scan at tick 0 sees every post.
//!
//! Deliberately absent: IO, logging, clocks, threads, the mission runner and the bus types.

use geometry::{Point, Pose, wrap_angle};
use rapier2d::prelude::{
    ColliderBuilder, ColliderHandle, PhysicsWorld, QueryFilter, RigidBodyBuilder, RigidBodyHandle,
    Vector,
};

use crate::config::SimConfig;
use crate::drive_command::DriveCommand;
use crate::driven_wheel::{DrivenWheel, WheelGeometry};
use crate::error::{ConfigError, check_pose, check_window};
use crate::friction_field::{FrictionField, FrictionOverride, OverrideEffect, ScaleWindow};
use crate::ground_truth::{AxleTruth, FRONT_AXLE, GroundTruth, REAR_AXLE, Velocity};
use crate::lidar::{Lidar, LidarScan};
use crate::odometry::{OdometrySample, OdometrySensor, WheelOdometry};
use crate::rapier_ray_caster::RapierRayCaster;
use crate::sim_error::{SimError, first_non_finite};
use crate::steering::Steering;
use crate::tyre::{StabilityBound, TyreContact, TyreForce, TyreModel};

/// Gravitational acceleration used for the static normal loads [m/s²].
const GRAVITY_MPS2: f64 = 9.81;

/// The simulated world (see the module doc).
pub struct SimWorld {
    config: SimConfig,
    dt_s: f64,
    physics: PhysicsWorld,
    robot: RigidBodyHandle,
    robot_collider: ColliderHandle,
    friction: FrictionField,
    lidar: Lidar,
    odometry: OdometrySensor,
    command: DriveCommand,
    wheel: DrivenWheel,
    steering: Steering,
    normal_loads_n: [f64; 2],
    last_forces: [TyreForce; 2],
    tick: u64,
    heading_unwrapped_rad: f64,
    last_heading_rad: f64,
}

impl SimWorld {
    /// Validates `config` and builds its world, with the robot at rest at
    /// `initial_pose` (its reference point, the centre of mass), and noise seeded by `seed`.
    pub fn new(config: &SimConfig, initial_pose: Pose, seed: u64) -> Result<SimWorld, ConfigError> {
        config.validate()?;
        check_pose("initial_pose", initial_pose)?;
        let vehicle = &config.vehicle;
        let mut physics = PhysicsWorld::new();
        physics.gravity = Vector::ZERO;
        physics.integration_parameters.dt = config.physics_dt_s() as f32;

        for (index, landmark) in config.landmarks.iter().enumerate() {
            let post = ColliderBuilder::ball(landmark.radius_m as f32)
                .translation(Vector::new(landmark.x as f32, landmark.y as f32))
                .friction(vehicle.contact_friction as f32)
                .user_data((index + 1) as u128);
            physics.insert_collider(post, None);
        }
        for wall in &config.walls {
            let block = ColliderBuilder::cuboid(
                wall.half_extents_m[0] as f32,
                wall.half_extents_m[1] as f32,
            )
            .position(rapier_pose(Pose::new(
                wall.centre_m[0],
                wall.centre_m[1],
                wall.angle_deg.to_radians(),
            )))
            .friction(vehicle.contact_friction as f32)
            .user_data(0);
            physics.insert_collider(block, None);
        }
        let body = RigidBodyBuilder::dynamic()
            .pose(rapier_pose(initial_pose))
            .can_sleep(false);
        let hull = ColliderBuilder::cuboid(
            (0.5 * vehicle.length_m) as f32,
            (0.5 * vehicle.width_m) as f32,
        )
        .mass(vehicle.mass_kg as f32)
        .friction(vehicle.contact_friction as f32)
        .restitution(0.0)
        .user_data(0);
        let (robot, robot_collider) = physics.insert(body, hull);
        // Fill the broad-phase BVH now, so queries work before the first step.
        physics.detect_collisions(&(), &());

        let weight_n = vehicle.mass_kg * GRAVITY_MPS2;
        let normal_loads_n = [
            weight_n * vehicle.cg_to_rear_axle_m / vehicle.wheelbase_m,
            weight_n * vehicle.cg_to_front_axle_m() / vehicle.wheelbase_m,
        ];
        let heading = wrap_angle(initial_pose.heading);
        Ok(SimWorld {
            config: config.clone(),
            dt_s: config.physics_dt_s(),
            physics,
            robot,
            robot_collider,
            friction: FrictionField::from_config(&config.friction),
            lidar: Lidar::new(config.lidar, &config.landmarks, seed).with_walls(&config.walls),
            odometry: OdometrySensor::new(config.odometry, seed),
            command: DriveCommand::default(),
            wheel: DrivenWheel::default(),
            steering: Steering::default(),
            normal_loads_n,
            last_forces: [TyreForce::default(); 2],
            tick: 0,
            heading_unwrapped_rad: heading,
            last_heading_rad: heading,
        })
    }

    /// Holds `command` until the next call (sanitised in the command stage: non-finite parts
    /// become 0, the speed is clamped to `vehicle.max_speed_mps`).
    pub fn set_command(&mut self, command: DriveCommand) {
        self.command = command;
    }

    /// The held command, as given.
    pub fn command(&self) -> DriveCommand {
        self.command
    }

    /// One physics step of `1 / physics_rate_hz`: command → tyre forces → physics → sensors.
    /// Fails on a non-finite state (the tyre stage's clamps would panic on it, rapier and the
    /// sensors pass it on); a world that failed must not be stepped again.
    pub fn step(&mut self) -> Result<(), SimError> {
        let target_wheel_omega_radps = self.stage_command();
        self.check_finite()?;
        self.stage_tyre_forces(target_wheel_omega_radps);
        self.stage_physics();
        self.stage_sensors();
        self.check_finite()
    }

    /// Physics steps taken so far.
    pub fn tick(&self) -> u64 {
        self.tick
    }

    /// Simulated time `tick / physics_rate_hz` [s].
    pub fn time_s(&self) -> f64 {
        self.tick as f64 / self.config.physics_rate_hz
    }

    /// The physics step [s].
    pub fn dt_s(&self) -> f64 {
        self.dt_s
    }

    /// The configuration the world was built from.
    pub fn config(&self) -> &SimConfig {
        &self.config
    }

    /// True on ticks where the runner reads odometry and sets a command.
    pub fn is_control_tick(&self) -> bool {
        self.tick.is_multiple_of(self.config.steps_per_control())
    }

    /// True on ticks where a lidar scan is due (always also a control tick).
    pub fn is_scan_tick(&self) -> bool {
        self.tick.is_multiple_of(self.config.steps_per_scan())
    }

    /// The true state now.
    pub fn ground_truth(&self) -> GroundTruth {
        let body = &self.physics.bodies[self.robot];
        let pose = self.pose();
        let linvel = body.linvel();
        let velocity = Velocity {
            x_mps: f64::from(linvel.x),
            y_mps: f64::from(linvel.y),
        };
        let (sin, cos) = pose.heading.sin_cos();
        let forward_speed_mps = cos * velocity.x_mps + sin * velocity.y_mps;
        let lateral_speed_mps = -sin * velocity.x_mps + cos * velocity.y_mps;
        let sideslip_rad = if forward_speed_mps == 0.0 && lateral_speed_mps == 0.0 {
            0.0
        } else {
            lateral_speed_mps.atan2(forward_speed_mps)
        };
        let tyre = &self.config.vehicle.tyre;
        let radius_m = self.config.vehicle.wheel_radius_m;
        let contacts = self.axle_contacts();
        let axles = [FRONT_AXLE, REAR_AXLE].map(|axle| {
            let contact = contacts[axle];
            let surface = (axle == REAR_AXLE).then(|| self.wheel.surface_speed_mps(radius_m));
            let slip = tyre.slip(&self.tyre_contact(&contact, axle, surface));
            AxleTruth {
                contact: contact.point,
                slip_ratio: slip.slip_ratio(),
                slip_angle_rad: slip.slip_angle_rad(),
                mu: contact.mu,
                normal_load_n: self.normal_loads_n[axle],
                longitudinal_force_n: self.last_forces[axle].total_longitudinal_n(),
                lateral_force_n: self.last_forces[axle].lateral_n,
            }
        });
        GroundTruth {
            tick: self.tick,
            time_s: self.time_s(),
            pose,
            velocity,
            forward_speed_mps,
            lateral_speed_mps,
            yaw_rate_radps: f64::from(body.angvel()),
            sideslip_rad,
            steer_rad: self.steering.angle_rad,
            wheel_speed_radps: self.wheel.omega_radps,
            wheel_surface_speed_mps: self.wheel.surface_speed_mps(radius_m),
            motor_torque_nm: self.wheel.motor_torque_nm,
            axles,
            in_contact: self
                .physics
                .contact_pairs_with(self.robot_collider)
                .any(|pair| pair.has_any_active_contact()),
        }
    }

    /// The odometry reading for the period since the previous read (noisy; see
    /// [`crate::odometry`]). Call it once per control tick.
    pub fn read_odometry(&mut self) -> WheelOdometry {
        let sample = OdometrySample {
            time_s: self.time_s(),
            wheel_angle_rad: self.wheel.angle_rad,
            heading_unwrapped_rad: self.heading_unwrapped_rad,
            wheel_surface_speed_mps: self
                .wheel
                .surface_speed_mps(self.config.vehicle.wheel_radius_m),
            yaw_rate_radps: f64::from(self.physics.bodies[self.robot].angvel()),
        };
        self.odometry
            .read(sample, self.config.vehicle.wheel_radius_m)
    }

    /// One lidar scan from the current true pose (noisy; see [`crate::lidar`]).
    pub fn scan_lidar(&mut self) -> LidarScan {
        let mut scan = LidarScan {
            beams_m: Vec::with_capacity(self.config.lidar.beams),
            ..LidarScan::default()
        };
        self.scan_lidar_into(&mut scan);
        scan
    }

    /// [`Self::scan_lidar`] into `scan`, reusing its vectors.
    pub fn scan_lidar_into(&mut self, scan: &mut LidarScan) {
        let (tick, time_s, pose) = (self.tick, self.time_s(), self.pose());
        let caster = RapierRayCaster {
            query: self
                .physics
                .query_pipeline_with_filter(QueryFilter::default().exclude_rigid_body(self.robot)),
        };
        self.lidar.scan_into(pose, &caster, tick, time_s, scan);
    }

    /// Teleports the robot to `pose` (the "kidnapped robot" fault). Its velocity keeps its
    /// value in the robot frame (it drives on), the wheel and steering keep their state, and
    /// neither the encoder nor the gyro sees the jump. Queries see the new pose at once.
    pub fn kidnap(&mut self, pose: Pose) -> Result<(), ConfigError> {
        check_pose("kidnap.pose", pose)?;
        let new_heading = wrap_angle(pose.heading);
        if let Some(body) = self.physics.bodies.get_mut(self.robot) {
            let turn = (new_heading - f64::from(body.rotation().angle())) as f32;
            let linvel = body.linvel();
            let (sin, cos) = turn.sin_cos();
            let rotated = Vector::new(
                cos * linvel.x - sin * linvel.y,
                sin * linvel.x + cos * linvel.y,
            );
            body.set_position(rapier_pose(pose), true);
            body.set_linvel(rotated, true);
        }
        self.last_heading_rad = f64::from(self.physics.bodies[self.robot].rotation().angle());
        // Refresh collider poses and the BVH so contacts and queries see the new pose.
        self.physics.detect_collisions(&(), &());
        Ok(())
    }

    /// Multiplies the whole friction field by `scale` from now on (1 = as configured).
    pub fn set_friction_scale(&mut self, scale: f64) -> Result<(), ConfigError> {
        if !(scale.is_finite() && scale >= 0.0) {
            return Err(ConfigError::new(
                "friction_scale",
                "must be finite and >= 0",
                scale,
            ));
        }
        self.friction.set_global_scale(scale);
        Ok(())
    }

    /// Schedules a friction scale window (a fault) on the field.
    pub fn add_friction_window(&mut self, window: ScaleWindow) -> Result<(), ConfigError> {
        if !(window.scale.is_finite() && window.scale >= 0.0) {
            return Err(ConfigError::new(
                "friction_window.scale",
                "must be finite and >= 0",
                window.scale,
            ));
        }
        check_window("friction_window.end_s", window.start_s, window.end_s)?;
        self.friction.add_scale_window(window);
        Ok(())
    }

    /// Schedules a timed friction override (a slip fault) on the field.
    pub fn add_friction_override(&mut self, o: FrictionOverride) -> Result<(), ConfigError> {
        let mu_ok = match &o.effect {
            OverrideEffect::Patch(patch) => patch.mu().is_finite() && patch.mu() >= 0.0,
            OverrideEffect::Everywhere { mu } => mu.is_finite() && *mu >= 0.0,
            OverrideEffect::AxleScale { axle, scale } => {
                *axle < 2 && scale.is_finite() && *scale >= 0.0
            }
        };
        if !mu_ok {
            return Err(ConfigError::new(
                "friction_override",
                "needs a finite μ or scale >= 0 and axle 0 or 1",
                format!("{:?}", o.effect),
            ));
        }
        check_window("friction_override.end_s", o.start_s, o.end_s)?;
        self.friction.add_override(o);
        Ok(())
    }

    /// The friction field (with its current scales).
    pub fn friction_field(&self) -> &FrictionField {
        &self.friction
    }

    /// Fails on the first non-finite quantity the stages read (the odometry sums checked rates).
    fn check_finite(&self) -> Result<(), SimError> {
        let body = &self.physics.bodies[self.robot];
        let (position, velocity) = (body.translation(), body.linvel());
        let [front, rear] = self.last_forces;
        let state = [
            ("robot x position [m]", f64::from(position.x)),
            ("robot y position [m]", f64::from(position.y)),
            ("robot heading [rad]", f64::from(body.rotation().angle())),
            ("robot x velocity [m/s]", f64::from(velocity.x)),
            ("robot y velocity [m/s]", f64::from(velocity.y)),
            ("robot yaw rate [rad/s]", f64::from(body.angvel())),
            ("steer angle [rad]", self.steering.angle_rad),
            (
                "yaw-rate loop integral [rad]",
                self.steering.yaw_error_integral_rad,
            ),
            ("rear wheel spin [rad/s]", self.wheel.omega_radps),
            (
                "speed loop integral [rad]",
                self.wheel.speed_error_integral_rad,
            ),
            ("rear motor torque [N m]", self.wheel.motor_torque_nm),
            (
                "front tyre longitudinal force [N]",
                front.total_longitudinal_n(),
            ),
            ("front tyre lateral force [N]", front.lateral_n),
            (
                "rear tyre longitudinal force [N]",
                rear.total_longitudinal_n(),
            ),
            ("rear tyre lateral force [N]", rear.lateral_n),
        ];
        first_non_finite(&state, self.tick, self.time_s())
    }

    /// Stage 1: the speed loop's target and integral, the steer angle from the yaw-rate
    /// command. Returns the wheel's target spin rate [rad/s].
    fn stage_command(&mut self) -> f64 {
        let vehicle = self.config.vehicle;
        let command = self.command.sanitised(vehicle.max_speed_mps);
        let target_omega_radps = command.v_mps / vehicle.wheel_radius_m;
        self.wheel
            .integrate_speed_error(&vehicle.motor, target_omega_radps, self.dt_s);
        let yaw_rate_radps = f64::from(self.physics.bodies[self.robot].angvel());
        self.steering.update(
            &vehicle.steering,
            vehicle.wheelbase_m,
            command.omega_radps,
            self.wheel.surface_speed_mps(vehicle.wheel_radius_m),
            yaw_rate_radps,
            self.dt_s,
        );
        target_omega_radps
    }

    /// Stage 2: tyre forces at both contacts, the rear wheel's implicit spin under its motor,
    /// forces on the body.
    fn stage_tyre_forces(&mut self, target_wheel_omega_radps: f64) {
        let vehicle = self.config.vehicle;
        let tyre: TyreModel = vehicle.tyre;
        let contacts = self.axle_contacts();

        let front = &contacts[FRONT_AXLE];
        let front_force = tyre.force(
            &self.tyre_contact(front, FRONT_AXLE, None),
            &self.stability_bound(front),
        );

        let rear = &contacts[REAR_AXLE];
        let rear_bound = self.stability_bound(rear);
        let rear_contact = self.tyre_contact(rear, REAR_AXLE, None);
        let max_force_n = rear.mu * self.normal_loads_n[REAR_AXLE];
        let geometry = WheelGeometry {
            inertia_kgm2: vehicle.wheel_inertia_kgm2,
            radius_m: vehicle.wheel_radius_m,
        };
        let rear_force = self.wheel.spin_implicit(
            &vehicle.motor,
            target_wheel_omega_radps,
            geometry,
            self.dt_s,
            max_force_n,
            |surface_mps| {
                let contact = TyreContact {
                    wheel_surface_speed_mps: Some(surface_mps),
                    ..rear_contact
                };
                tyre.force(&contact, &rear_bound)
            },
        );

        self.last_forces = [front_force, rear_force];
        if let Some(body) = self.physics.bodies.get_mut(self.robot) {
            body.reset_forces(false);
            body.reset_torques(false);
            for (contact, force) in contacts.iter().zip(self.last_forces) {
                let (sin, cos) = contact.wheel_heading_rad.sin_cos();
                let longitudinal = force.total_longitudinal_n();
                let world_force = Vector::new(
                    (cos * longitudinal - sin * force.lateral_n) as f32,
                    (sin * longitudinal + cos * force.lateral_n) as f32,
                );
                let point = Vector::new(contact.point.x as f32, contact.point.y as f32);
                body.add_force_at_point(world_force, point, true);
            }
        }
    }

    /// Stage 3: one rapier step.
    fn stage_physics(&mut self) {
        self.physics.step();
    }

    /// Stage 4: advance the tick and integrate the gyro's unwrapped heading.
    fn stage_sensors(&mut self) {
        self.tick += 1;
        let heading = f64::from(self.physics.bodies[self.robot].rotation().angle());
        self.heading_unwrapped_rad += wrap_angle(heading - self.last_heading_rad);
        self.last_heading_rad = heading;
    }

    /// The robot's true pose, heading wrapped (what [`Self::ground_truth`] reports, without
    /// the rest of the truth).
    pub fn pose(&self) -> Pose {
        let body = &self.physics.bodies[self.robot];
        let translation = body.translation();
        Pose::new(
            f64::from(translation.x),
            f64::from(translation.y),
            wrap_angle(f64::from(body.rotation().angle())),
        )
    }

    /// Both axles' contact kinematics at the current state.
    fn axle_contacts(&self) -> [AxleContact; 2] {
        let vehicle = &self.config.vehicle;
        let body = &self.physics.bodies[self.robot];
        let pose = self.pose();
        let time_s = self.time_s();
        let centre_of_mass = body.center_of_mass();
        let inv_mass = f64::from(body.mass_properties().local_mprops.inv_mass);
        let inv_inertia = f64::from(body.mass_properties().local_mprops.inv_principal_inertia);
        let axle_offsets_m = [vehicle.cg_to_front_axle_m(), -vehicle.cg_to_rear_axle_m];
        let steer_rad = [self.steering.angle_rad, 0.0];
        [FRONT_AXLE, REAR_AXLE].map(|axle| {
            let point = pose.transform_point(Point::new(axle_offsets_m[axle], 0.0));
            let wheel_heading_rad = pose.heading + steer_rad[axle];
            let (sin, cos) = wheel_heading_rad.sin_cos();
            let velocity = body.velocity_at_point(Vector::new(point.x as f32, point.y as f32));
            let (vx, vy) = (f64::from(velocity.x), f64::from(velocity.y));
            // Lever arm from the centre of mass; (r × u)² for u along and across the wheel.
            let (rx, ry) = (
                point.x - f64::from(centre_of_mass.x),
                point.y - f64::from(centre_of_mass.y),
            );
            let arm_longitudinal = rx * sin - ry * cos;
            let arm_lateral = rx * cos + ry * sin;
            AxleContact {
                point,
                wheel_heading_rad,
                velocity_longitudinal_mps: cos * vx + sin * vy,
                velocity_lateral_mps: -sin * vx + cos * vy,
                mu: self.friction.mu_under_axle(axle, point, time_s),
                inv_mass_longitudinal_per_kg: inv_mass + arm_longitudinal.powi(2) * inv_inertia,
                inv_mass_lateral_per_kg: inv_mass + arm_lateral.powi(2) * inv_inertia,
            }
        })
    }

    /// The tyre model's view of an axle contact.
    fn tyre_contact(
        &self,
        contact: &AxleContact,
        axle: usize,
        wheel_surface_speed_mps: Option<f64>,
    ) -> TyreContact {
        TyreContact {
            velocity_longitudinal_mps: contact.velocity_longitudinal_mps,
            velocity_lateral_mps: contact.velocity_lateral_mps,
            wheel_surface_speed_mps,
            normal_load_n: self.normal_loads_n[axle],
            mu: contact.mu,
        }
    }

    fn stability_bound(&self, contact: &AxleContact) -> StabilityBound {
        StabilityBound {
            inv_mass_longitudinal_per_kg: contact.inv_mass_longitudinal_per_kg,
            inv_mass_lateral_per_kg: contact.inv_mass_lateral_per_kg,
            dt_s: self.dt_s,
        }
    }
}

/// One axle's contact kinematics at the current state.
#[derive(Debug, Clone, Copy)]
struct AxleContact {
    /// Contact point, world frame.
    point: Point,
    /// Wheel heading, world frame [rad].
    wheel_heading_rad: f64,
    /// Contact velocity along / across the wheel [m/s].
    velocity_longitudinal_mps: f64,
    velocity_lateral_mps: f64,
    /// μ under the contact.
    mu: f64,
    /// Body inverse effective mass at the contact along / across the wheel [1/kg].
    inv_mass_longitudinal_per_kg: f64,
    inv_mass_lateral_per_kg: f64,
}

/// A geometry pose as a rapier pose (f32).
fn rapier_pose(pose: Pose) -> rapier2d::prelude::Pose {
    rapier2d::prelude::Pose::new(
        Vector::new(pose.x as f32, pose.y as f32),
        pose.heading as f32,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The seed world after 40 steps of driving and turning.
    fn driving_world() -> SimWorld {
        let mut world =
            SimWorld::new(&SimConfig::default(), Pose::new(0.0, 10.0, 0.0), 1).expect("world");
        world.set_command(DriveCommand {
            v_mps: 5.0,
            omega_radps: 0.2,
        });
        for _ in 0..40 {
            world.step().expect("a finite step");
        }
        world
    }

    /// Regression: a NaN in the state panicked in the tyre stage's clamp ("min > max, or
    /// either was NaN"); now the step fails, naming the quantity and the tick.
    #[test]
    fn a_non_finite_state_fails_the_step_naming_the_quantity_and_tick() {
        type Poke = fn(&mut SimWorld);
        let cases: [(&str, Poke); 5] = [
            ("rear wheel spin [rad/s]", |w| {
                w.wheel.omega_radps = f64::NAN
            }),
            ("steer angle [rad]", |w| w.steering.angle_rad = f64::NAN),
            ("robot x velocity [m/s]", |w| {
                let body = &mut w.physics.bodies[w.robot];
                body.set_linvel(Vector::new(f32::NAN, 0.0), true);
            }),
            ("robot yaw rate [rad/s]", |w| {
                w.physics.bodies[w.robot].set_angvel(f32::INFINITY, true);
            }),
            ("speed loop integral [rad]", |w| {
                w.wheel.speed_error_integral_rad = f64::NEG_INFINITY;
            }),
        ];
        for (quantity, poke) in cases {
            let mut world = driving_world();
            poke(&mut world);
            let err = world.step().expect_err(quantity);
            assert!(
                matches!(err, SimError::NonFinite { quantity: q, tick: 40, .. } if q == quantity),
                "{quantity}: {err:?}"
            );
            assert!(err.to_string().contains("at tick 40 (0.2 s"), "{err}");
        }
    }
}
