//! The correlated measurement errors as considered states (Schmidt-Kalman,
//! `Ekf::with_correlated_noise`), on a simulation that has them: a bearing error common to
//! every landmark that persists for seconds (a camera's yaw against the robot's heading),
//! as issue 29 found on MRCLAM, and a range error per landmark that persists too. A filter
//! that takes them as white follows them with its pose: NEES far above 3, NIS below 2.
//! Carried as considered states, both tests come back.

use estimator::{
    ConsideredModel, CorrectionOutcome, Ekf, EkfParams, Gate, Landmark, LandmarkObservation,
    Odometry, measurement_model, motion_model, nees,
};
use geometry::{Point, Pose, wrap_angle};
use nalgebra::{Matrix3, Vector3};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

const DT: f64 = 0.1;
const STEPS: usize = 3000;
const TAU_S: f64 = 10.0;
const COMMON_BEARING_STD: f64 = 0.05;
const RANGE_BIAS_STD: f64 = 0.1;
const WHITE_RANGE_STD: f64 = 0.05;
const WHITE_BEARING_STD: f64 = 0.01;
const V_VAR: f64 = 0.01;
const OM_VAR: f64 = 0.01;

/// Mean NEES and mean NIS of one simulated run (seed `seed`), with the errors as white
/// noise of their whole variance (`considered` false) or as considered states.
fn run(seed: u64, considered: bool) -> (f64, f64) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let unit = Normal::new(0.0, 1.0).expect("normal");
    let map = [
        (20.0, 0.0),
        (0.0, 20.0),
        (-20.0, 0.0),
        (0.0, -20.0),
        (14.0, 14.0),
    ];
    let (range_var, bearing_var) = if considered {
        (WHITE_RANGE_STD.powi(2), WHITE_BEARING_STD.powi(2))
    } else {
        (
            WHITE_RANGE_STD.powi(2) + RANGE_BIAS_STD.powi(2),
            WHITE_BEARING_STD.powi(2) + COMMON_BEARING_STD.powi(2),
        )
    };
    let landmarks: Vec<Landmark> = map
        .iter()
        .enumerate()
        .map(|(j, &(x, y))| Landmark {
            id: j + 1,
            position: Point::new(x, y),
            range_var,
            bearing_var,
        })
        .collect();
    let params = EkfParams {
        v_var: V_VAR,
        om_var: OM_VAR,
        lidar_offset_m: 0.0,
        gate: Gate::Off,
    };
    let start = Pose::new(10.0, 0.0, std::f64::consts::FRAC_PI_2);
    let p0 = Matrix3::from_diagonal(&Vector3::new(0.01, 0.01, 0.001));
    let mut ekf = Ekf::new(start, p0, params);
    if considered {
        ekf = ekf.with_correlated_noise(ConsideredModel {
            range_var: RANGE_BIAS_STD.powi(2),
            common_bearing_var: COMMON_BEARING_STD.powi(2),
            time_constant_s: TAU_S,
        });
    }
    let phi = (-DT / TAU_S).exp();
    let innovation = (1.0 - phi * phi).sqrt();
    // The persisting errors start at their stationary spread.
    let mut common = COMMON_BEARING_STD * unit.sample(&mut rng);
    let mut range_bias: Vec<f64> = (0..map.len())
        .map(|_| RANGE_BIAS_STD * unit.sample(&mut rng))
        .collect();
    let mut truth = Vector3::new(start.x, start.y, start.heading);
    let (mut nees_sum, mut nis_sum, mut nis_count) = (0.0, 0.0, 0u64);
    for _ in 0..STEPS {
        let input = Odometry {
            v_mps: 2.0,
            omega_radps: 0.2,
        };
        truth = motion_model(&truth, &input, DT);
        let measured = Odometry {
            v_mps: input.v_mps + V_VAR.sqrt() * unit.sample(&mut rng),
            omega_radps: input.omega_radps + OM_VAR.sqrt() * unit.sample(&mut rng),
        };
        ekf.predict(&measured, DT);
        common = phi * common + innovation * COMMON_BEARING_STD * unit.sample(&mut rng);
        for (j, landmark) in landmarks.iter().enumerate() {
            range_bias[j] =
                phi * range_bias[j] + innovation * RANGE_BIAS_STD * unit.sample(&mut rng);
            let z = measurement_model(&truth, landmark.position, 0.0);
            let observation = LandmarkObservation {
                landmark_id: landmark.id,
                range_m: z[0] + range_bias[j] + WHITE_RANGE_STD * unit.sample(&mut rng),
                bearing_rad: wrap_angle(z[1] + common + WHITE_BEARING_STD * unit.sample(&mut rng)),
            };
            if let CorrectionOutcome::Accepted { nis, .. } = ekf.correct(&observation, landmark) {
                nis_sum += nis;
                nis_count += 1;
            }
        }
        let truth_pose = Pose::new(truth[0], truth[1], truth[2]);
        nees_sum += nees(ekf.pose(), &ekf.covariance(), truth_pose).expect("P positive definite");
    }
    (nees_sum / STEPS as f64, nis_sum / nis_count as f64)
}

/// Mean over seeds of `run`.
fn mean_over_seeds(considered: bool) -> (f64, f64) {
    let seeds = 0..8_u64;
    let n = 8.0;
    let (nees, nis) = seeds
        .map(|seed| run(seed, considered))
        .fold((0.0, 0.0), |(a, b), (c, d)| (a + c, b + d));
    (nees / n, nis / n)
}

#[test]
fn persisting_errors_as_white_noise_break_both_tests_and_as_considered_states_do_not() {
    let (nees_white, nis_white) = mean_over_seeds(false);
    let (nees_considered, nis_considered) = mean_over_seeds(true);
    println!(
        "white: NEES {nees_white:.2}, NIS {nis_white:.3}; considered: NEES {nees_considered:.2}, \
         NIS {nis_considered:.3}"
    );
    // White: the pose follows the common bearing error (a heading error no observation
    // shows), P shrinks below the error while the innovations shrink with it.
    assert!(nees_white > 6.0, "white NEES {nees_white}");
    assert!(nis_white < 1.8, "white NIS {nis_white}");
    // Considered: both near their consistent values.
    assert!(
        (2.0..4.0).contains(&nees_considered),
        "considered NEES {nees_considered}"
    );
    assert!(
        (1.7..2.3).contains(&nis_considered),
        "considered NIS {nis_considered}"
    );
}

/// A model that says nothing (both variances 0) leaves the filter plain, to the bit.
#[test]
fn a_model_without_correlated_errors_is_the_plain_filter() {
    let params = EkfParams::default();
    let start = Pose::new(0.0, 0.0, 0.0);
    let mut plain = Ekf::new(start, Matrix3::identity(), params);
    let mut none =
        Ekf::new(start, Matrix3::identity(), params).with_correlated_noise(ConsideredModel {
            range_var: 0.0,
            common_bearing_var: 0.0,
            time_constant_s: 5.0,
        });
    let landmark = Landmark {
        id: 1,
        position: Point::new(5.0, 3.0),
        range_var: 0.01,
        bearing_var: 0.01,
    };
    for k in 0..50 {
        let odometry = Odometry {
            v_mps: 1.0,
            omega_radps: 0.1,
        };
        plain.predict(&odometry, 0.1);
        none.predict(&odometry, 0.1);
        let observation = LandmarkObservation {
            landmark_id: 1,
            range_m: 5.0 - 0.05 * k as f64,
            bearing_rad: 0.5,
        };
        assert_eq!(
            plain.correct(&observation, &landmark),
            none.correct(&observation, &landmark)
        );
    }
    assert_eq!(plain.pose(), none.pose());
    assert_eq!(plain.covariance(), none.covariance());
}
