//! System tests of [`sim::SimWorld`] through its public API: tracking on a dry floor,
//! sliding on a low-μ patch (and what that does to dead reckoning), wheel spin, collisions,
//! the lidar against rapier's geometry (occlusion, range, field of view, posts between
//! beams, tick 0, after a teleport), determinism, and config errors.

use std::f64::consts::PI;

use geometry::{Point, Pose, wrap_angle};
use sim::unicycle::Unicycle;
use sim::{
    DriveCommand, FRONT_AXLE, LandmarkConfig, OdometryConfig, PatchConfig, REAR_AXLE, ScaleWindow,
    SimConfig, SimWorld, WallConfig,
};

/// The default vehicle and rates, no posts, noise-free sensors.
fn empty_floor(mu: f64) -> SimConfig {
    let mut config = SimConfig {
        landmarks: Vec::new(),
        ..SimConfig::default()
    };
    config.friction.default_mu = mu;
    config.odometry = OdometryConfig {
        v_var: 0.0,
        om_var: 0.0,
    };
    config.lidar.beam_range_var = 0.0;
    config
}

fn post(x: f64, y: f64, radius_m: f64) -> LandmarkConfig {
    LandmarkConfig {
        x,
        y,
        radius_m,
        range_var: 0.0,
        bearing_var: 0.0,
    }
}

/// Result of driving a constant command: truth and odometry-only dead reckoning.
struct Drive {
    world: SimWorld,
    dead_reckoning: Unicycle,
    max_dead_reckoning_error_m: f64,
}

/// Drives `command` for `duration_s`, dead-reckoning from noise-free odometry read at the
/// control rate (a unicycle integrating each period's mean v and ω).
fn drive(config: &SimConfig, start: Pose, command: DriveCommand, duration_s: f64) -> Drive {
    let mut world = SimWorld::new(config, start, 1).unwrap();
    let mut dead_reckoning = Unicycle::new(start);
    let control_dt = 1.0 / config.control_rate_hz;
    let mut max_error: f64 = 0.0;
    world.set_command(command);
    world.read_odometry();
    while world.time_s() < duration_s - 1e-9 {
        world.step().unwrap();
        if world.is_control_tick() {
            let odometry = world.read_odometry();
            dead_reckoning.step(odometry.v_mps, odometry.omega_radps, control_dt);
            let truth = world.ground_truth().pose;
            max_error = max_error.max(truth.position().distance_to(dead_reckoning.pose.position()));
        }
    }
    Drive {
        world,
        dead_reckoning,
        max_dead_reckoning_error_m: max_error,
    }
}

fn dead_reckoning_error_m(drive: &Drive) -> f64 {
    drive
        .world
        .ground_truth()
        .pose
        .position()
        .distance_to(drive.dead_reckoning.pose.position())
}

/// Mean speed, mean yaw rate, max |rear slip ratio| and max |sideslip| over 8-12 s of a
/// (5 m/s, 1 rad/s) circle on a dry floor at `physics_rate_hz`.
fn dry_circle(physics_rate_hz: f64) -> (f64, f64, f64, f64) {
    let mut config = empty_floor(0.9);
    config.physics_rate_hz = physics_rate_hz;
    let mut world = SimWorld::new(&config, Pose::default(), 1).unwrap();
    world.set_command(DriveCommand::new(5.0, 1.0));
    let (mut n, mut speed, mut yaw_rate, mut rear_slip, mut sideslip) =
        (0, 0.0, 0.0, 0.0_f64, 0.0_f64);
    while world.time_s() < 12.0 {
        world.step().unwrap();
        if world.time_s() > 8.0 {
            let truth = world.ground_truth();
            n += 1;
            speed += truth.forward_speed_mps.hypot(truth.lateral_speed_mps);
            yaw_rate += truth.yaw_rate_radps;
            rear_slip = rear_slip.max(truth.axles[REAR_AXLE].slip_ratio.abs());
            sideslip = sideslip.max(truth.sideslip_rad.abs());
        }
    }
    (speed / n as f64, yaw_rate / n as f64, rear_slip, sideslip)
}

#[test]
fn tracks_five_metres_per_second_and_one_radian_per_second_on_a_dry_floor() {
    for physics_rate_hz in [100.0, 200.0, 500.0] {
        let (speed, yaw_rate, rear_slip, sideslip) = dry_circle(physics_rate_hz);
        eprintln!(
            "dry tracking at {physics_rate_hz} Hz: speed {speed:.4} m/s, yaw rate {yaw_rate:.4} rad/s, \
             max rear slip ratio {rear_slip:.4}, max sideslip {:.2} deg",
            sideslip.to_degrees()
        );
        assert!((speed / 5.0 - 1.0).abs() < 0.02, "speed {speed}");
        assert!((yaw_rate - 1.0).abs() < 0.02, "yaw rate {yaw_rate}");
        assert!(rear_slip < 0.02, "rear slip ratio {rear_slip}");
        assert!(sideslip < 5f64.to_radians(), "sideslip {sideslip}");
    }
}

/// Steps `world` until sim time `until_s`; the largest true x [m] reached on the way (0 at
/// the least).
fn furthest_x_until(world: &mut SimWorld, until_s: f64) -> f64 {
    let mut furthest_x: f64 = 0.0;
    while world.time_s() < until_s {
        world.step().unwrap();
        furthest_x = furthest_x.max(world.ground_truth().pose.x);
    }
    furthest_x
}

#[test]
fn stops_and_holds_when_commanded_to_stop() {
    let mut world = SimWorld::new(&empty_floor(0.9), Pose::default(), 1).unwrap();
    world.set_command(DriveCommand::new(5.0, 0.0));
    while world.time_s() < 4.0 {
        world.step().unwrap();
    }
    world.set_command(DriveCommand::new(0.0, 0.0));
    let furthest_x = furthest_x_until(&mut world, 8.0);
    let truth = world.ground_truth();
    // Braking at the 6 N m limit (≈ 3 m/s²) from 5 m/s takes under 2 s; then it holds.
    assert!(
        truth.forward_speed_mps.abs() < 0.01,
        "{}",
        truth.forward_speed_mps
    );
    assert!(truth.wheel_surface_speed_mps.abs() < 0.01);
    assert!(
        furthest_x - truth.pose.x < 0.05,
        "rolled back {} m",
        furthest_x - truth.pose.x
    );
}

#[test]
fn slides_on_a_low_friction_patch_and_dead_reckoning_diverges() {
    // The circle (R ≈ 5 m around (0, 5)) crosses a μ = 0.3 box on its far-left side. A 5 m/s
    // circle needs 5 m/s² of lateral grip; μ = 0.3 offers 2.9 m/s².
    let dry = empty_floor(0.9);
    let mut patchy = dry.clone();
    patchy.friction.patches.push(PatchConfig::rectangle(
        0.3,
        Point::new(-5.0, 5.0),
        [3.0, 6.0],
        0.0,
    ));
    let command = DriveCommand::new(5.0, 1.0);

    let baseline = drive(&dry, Pose::default(), command, 20.0);
    let mut slid = SimWorld::new(&patchy, Pose::default(), 1).unwrap();
    slid.set_command(command);
    let (mut max_slip_angle, mut min_mu) = (0.0_f64, f64::INFINITY);
    while slid.time_s() < 8.0 {
        slid.step().unwrap();
        let truth = slid.ground_truth();
        for axle in [FRONT_AXLE, REAR_AXLE] {
            max_slip_angle = max_slip_angle.max(truth.axles[axle].slip_angle_rad.abs());
            min_mu = min_mu.min(truth.axles[axle].mu);
        }
    }
    let on_patch = drive(&patchy, Pose::default(), command, 20.0);
    let (dry_error, patch_error) = (
        dead_reckoning_error_m(&baseline),
        dead_reckoning_error_m(&on_patch),
    );
    eprintln!(
        "dead reckoning after 20 s: dry {dry_error:.3} m (max {:.3} m), \
         μ=0.3 patch {patch_error:.3} m (max {:.3} m); max slip angle on the patch run {:.1} deg",
        baseline.max_dead_reckoning_error_m,
        on_patch.max_dead_reckoning_error_m,
        max_slip_angle.to_degrees()
    );
    assert_eq!(min_mu, 0.3);
    assert!(
        max_slip_angle > 10f64.to_radians(),
        "max slip angle {max_slip_angle}"
    );
    assert!(
        baseline.max_dead_reckoning_error_m < 1.0,
        "dry: {}",
        baseline.max_dead_reckoning_error_m
    );
    assert!(
        on_patch.max_dead_reckoning_error_m > 3.0,
        "patch: {}",
        on_patch.max_dead_reckoning_error_m
    );
    assert!(patch_error > 10.0 * dry_error.max(0.05));
}

#[test]
fn encoder_over_reads_while_the_wheel_spins_up_on_ice() {
    let config = empty_floor(0.1);
    let mut world = SimWorld::new(&config, Pose::default(), 1).unwrap();
    world.set_command(DriveCommand::new(5.0, 0.0));
    world.read_odometry();
    while world.time_s() < 1.0 {
        world.step().unwrap();
    }
    let truth = world.ground_truth();
    let odometry = world.read_odometry();
    eprintln!(
        "ice launch at 1 s: encoder {:.2} m/s, ground {:.2} m/s, slip ratio {:.2}",
        odometry.v_mps, truth.forward_speed_mps, truth.axles[REAR_AXLE].slip_ratio
    );
    // μ N_r = 9.8 N can accelerate 20 kg at ≤ 0.49 m/s², so ground speed ≤ 0.5 m/s after 1 s.
    assert!(truth.forward_speed_mps < 0.5, "{}", truth.forward_speed_mps);
    assert!(
        odometry.v_mps > truth.forward_speed_mps + 2.0,
        "{}",
        odometry.v_mps
    );
    assert!(truth.axles[REAR_AXLE].slip_ratio > 1.0);
    assert!(truth.motor_torque_nm > 0.0);
}

#[test]
fn the_robot_collides_with_a_wall() {
    let mut config = empty_floor(0.9);
    config.walls.push(WallConfig {
        centre_m: [10.5, 0.0],
        half_extents_m: [0.5, 5.0],
        angle_deg: 0.0,
    });
    let mut world = SimWorld::new(&config, Pose::default(), 1).unwrap();
    world.set_command(DriveCommand::new(3.0, 0.0));
    let max_x = furthest_x_until(&mut world, 8.0);
    let truth = world.ground_truth();
    // The wall's face is at x = 10; the body's front is 0.35 m ahead of its centre.
    assert!(max_x < 10.0 - 0.35 + 0.02, "penetrated to {max_x}");
    assert!(truth.pose.x > 9.4, "stopped early at {}", truth.pose.x);
    assert!(truth.forward_speed_mps.abs() < 0.05);
    assert!(truth.in_contact);
}

#[test]
fn lidar_works_at_tick_zero_on_the_seed_scenario() {
    let config = SimConfig::default();
    let start = sim::seed_scenario::start_pose();
    let mut world = SimWorld::new(&config, start, 1).unwrap();
    let scan = world.scan_lidar();
    assert_eq!(scan.tick, 0);
    assert_eq!(scan.beams_m.len(), 360);
    // From (0, 10): post 4 (20, 50) is 44.7 m away, post 1 (45, 25) 47.4 m; the rest > 50 m.
    let ids: Vec<usize> = scan.observations.iter().map(|r| r.landmark_id).collect();
    assert_eq!(ids, vec![1, 4]);
    // Beams that return at all hit one of those two posts' surfaces.
    assert!(
        scan.beams_m
            .iter()
            .filter(|r| r.is_finite())
            .all(|&r| r > 44.0 && r < 47.5)
    );
}

#[test]
fn lidar_ray_casts_against_posts_and_walls() {
    let mut config = empty_floor(0.9);
    config.landmarks = vec![
        post(10.0, 0.0, 0.5),  // 1: visible ahead
        post(20.0, 0.0, 0.5),  // 2: behind post 1
        post(0.0, 15.0, 0.3),  // 3: behind the wall
        post(5.0, -49.0, 0.2), // 4: just in range (49.25 m)
        post(-50.5, 0.0, 0.2), // 5: just out of range
        post(-10.0, 0.0, 0.2), // 6: behind the robot
    ];
    config.walls.push(WallConfig {
        centre_m: [0.0, 8.0],
        half_extents_m: [3.0, 0.25],
        angle_deg: 0.0,
    });
    let mut world = SimWorld::new(&config, Pose::default(), 1).unwrap();
    let scan = world.scan_lidar();
    let ids: Vec<usize> = scan.observations.iter().map(|r| r.landmark_id).collect();
    assert_eq!(ids, vec![1, 4, 6]);
    let first = scan.observations[0];
    assert!(
        (first.range_m - 10.0).abs() < 1e-5 && first.bearing_rad.abs() < 1e-6,
        "{first:?}"
    );
    // Beam 180 points straight ahead: it hits post 1's surface at 9.5 m.
    assert!(
        (scan.beams_m[180] - 9.5).abs() < 1e-4,
        "{}",
        scan.beams_m[180]
    );
    // Beam 270 points left (+90 degrees): the wall's near face at y = 7.75.
    assert!(
        (scan.beams_m[270] - 7.75).abs() < 1e-4,
        "{}",
        scan.beams_m[270]
    );
    // Beam 0 points back (−180 degrees): post 6's surface at 9.8 m.
    assert!((scan.beams_m[0] - 9.8).abs() < 1e-4, "{}", scan.beams_m[0]);

    let mut front_only = config.clone();
    front_only.lidar.fov_deg = 180.0;
    front_only.lidar.beams = 181;
    let mut world = SimWorld::new(&front_only, Pose::default(), 1).unwrap();
    let ids: Vec<usize> = world
        .scan_lidar()
        .observations
        .iter()
        .map(|r| r.landmark_id)
        .collect();
    assert_eq!(ids, vec![1, 4], "post 6 is behind a 180 degree view");
}

#[test]
fn a_post_exactly_between_two_beams_is_observed() {
    // 1 degree beams at whole degrees; the post at bearing 0.5 degrees, 30 m out, 0.1 m radius
    // subtends ±0.19 degrees, so beams 0 and 1 degree both pass it.
    let bearing = 0.5f64.to_radians();
    let mut config = empty_floor(0.9);
    config.landmarks = vec![post(30.0 * bearing.cos(), 30.0 * bearing.sin(), 0.1)];
    let mut world = SimWorld::new(&config, Pose::default(), 1).unwrap();
    let scan = world.scan_lidar();
    assert!(
        scan.beams_m.iter().all(|r| r.is_infinite()),
        "no beam hits it"
    );
    assert_eq!(scan.observations.len(), 1);
    assert!((scan.observations[0].range_m - 30.0).abs() < 1e-4);
    assert!((scan.observations[0].bearing_rad - bearing).abs() < 1e-6);
}

#[test]
fn kidnap_teleports_and_queries_follow_at_once() {
    let mut config = empty_floor(0.9);
    config.landmarks = vec![post(0.0, 0.0, 0.3), post(100.0, 100.0, 0.3)];
    let mut world = SimWorld::new(&config, Pose::new(5.0, 0.0, 0.0), 1).unwrap();
    world.set_command(DriveCommand::new(2.0, 0.0));
    for _ in 0..400 {
        world.step().unwrap();
    }
    world.read_odometry();
    let before = world.ground_truth();
    let target = Pose::new(100.0, 90.0, PI / 2.0);
    world.kidnap(target).unwrap();
    let after = world.ground_truth();
    assert!(after.pose.position().distance_to(target.position()) < 1e-4);
    assert!(wrap_angle(after.pose.heading - target.heading).abs() < 1e-6);
    // It keeps driving forward at the same speed, now along +y.
    assert!((after.forward_speed_mps - before.forward_speed_mps).abs() < 1e-4);
    assert!(after.velocity.y_mps > 1.5);
    // Before any step the scan already sees post 2, 10 m dead ahead, and not post 1.
    let scan = world.scan_lidar();
    assert_eq!(scan.observations.len(), 1);
    assert_eq!(scan.observations[0].landmark_id, 2);
    assert!((scan.observations[0].range_m - 10.0).abs() < 1e-4);
    assert!((scan.beams_m[180] - 9.7).abs() < 1e-4);
    // The gyro does not see the quarter turn.
    for _ in 0..4 {
        world.step().unwrap();
    }
    let odometry = world.read_odometry();
    assert!(
        odometry.omega_radps.abs() < 0.05,
        "{}",
        odometry.omega_radps
    );
    assert!(world.kidnap(Pose::new(f64::NAN, 0.0, 0.0)).is_err());
}

#[test]
fn friction_scale_hooks_change_mu_under_the_wheels() {
    let config = empty_floor(0.9);
    let mut world = SimWorld::new(&config, Pose::default(), 1).unwrap();
    world
        .add_friction_window(ScaleWindow {
            start_s: 1.0,
            end_s: 2.0,
            scale: 0.5,
        })
        .unwrap();
    world.step().unwrap();
    assert!((world.ground_truth().axles[REAR_AXLE].mu - 0.9).abs() < 1e-12);
    world.set_friction_scale(0.2).unwrap();
    assert!((world.ground_truth().axles[FRONT_AXLE].mu - 0.18).abs() < 1e-12);
    while world.time_s() < 1.5 {
        world.step().unwrap();
    }
    assert!((world.ground_truth().axles[FRONT_AXLE].mu - 0.09).abs() < 1e-12);
    assert_eq!(
        world.set_friction_scale(-1.0).unwrap_err().key,
        "friction_scale"
    );
    let bad_window = ScaleWindow {
        start_s: 2.0,
        end_s: 1.0,
        scale: 0.5,
    };
    assert!(world.add_friction_window(bad_window).is_err());
}

/// FNV-1a over the bits of every number a run produces.
fn run_hashes(config: &SimConfig, seed: u64) -> (u64, u64) {
    fn mix(hash: &mut u64, value: f64) {
        for byte in value.to_bits().to_le_bytes() {
            *hash ^= u64::from(byte);
            *hash = hash.wrapping_mul(0x0100_0000_01b3);
        }
    }
    let (mut truth_hash, mut sensor_hash) = (0xcbf2_9ce4_8422_2325_u64, 0xcbf2_9ce4_8422_2325_u64);
    let mut world = SimWorld::new(config, sim::seed_scenario::start_pose(), seed).unwrap();
    while world.time_s() < 6.0 {
        if world.is_control_tick() {
            let odometry = world.read_odometry();
            mix(&mut sensor_hash, odometry.v_mps);
            mix(&mut sensor_hash, odometry.omega_radps);
            if world.is_scan_tick() {
                let scan = world.scan_lidar();
                scan.beams_m.iter().for_each(|&r| mix(&mut sensor_hash, r));
                for reading in &scan.observations {
                    mix(&mut sensor_hash, reading.landmark_id as f64);
                    mix(&mut sensor_hash, reading.range_m);
                    mix(&mut sensor_hash, reading.bearing_rad);
                }
            }
            let t = world.time_s();
            world.set_command(DriveCommand::new(4.0, 0.8 * (0.7 * t).sin()));
        }
        world.step().unwrap();
        let truth = world.ground_truth();
        for value in [
            truth.pose.x,
            truth.pose.y,
            truth.pose.heading,
            truth.forward_speed_mps,
            truth.yaw_rate_radps,
        ] {
            mix(&mut truth_hash, value);
        }
    }
    (truth_hash, sensor_hash)
}

#[test]
fn same_config_and_seed_give_a_bit_identical_run() {
    let config = SimConfig::default();
    let first = run_hashes(&config, 42);
    let second = run_hashes(&config, 42);
    eprintln!(
        "run hashes: truth {:016x}, sensors {:016x}",
        first.0, first.1
    );
    assert_eq!(first, second);
    let other_seed = run_hashes(&config, 43);
    assert_eq!(
        other_seed.0, first.0,
        "noise never feeds back into the physics"
    );
    assert_ne!(other_seed.1, first.1, "but the noise differs");
}

#[test]
fn time_is_the_tick_over_the_rate() {
    let mut world = SimWorld::new(&empty_floor(0.9), Pose::default(), 1).unwrap();
    let mut control_ticks = 0;
    for _ in 0..1001 {
        if world.is_control_tick() {
            control_ticks += 1;
        }
        world.step().unwrap();
    }
    assert_eq!(world.tick(), 1001);
    assert_eq!(world.time_s(), 1001.0 / 200.0);
    assert_eq!(control_ticks, 251);
}

#[test]
fn bad_config_is_rejected_naming_the_key() {
    let mut config = SimConfig::default();
    config.lidar.beams = 0;
    let error = SimWorld::new(&config, Pose::default(), 1).err().unwrap();
    assert_eq!(error.to_string(), "sim.lidar.beams must be >= 1 (got 0)");
    let error = SimWorld::new(&SimConfig::default(), Pose::new(0.0, f64::INFINITY, 0.0), 1)
        .err()
        .unwrap();
    assert_eq!(error.key, "initial_pose");
}
