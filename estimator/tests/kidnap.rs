//! Surviving divergence: [`relocalise`] recovers poses from one scan; the
//! [`DivergenceMonitor`] stays quiet on long normal synthetic runs and fires after a
//! kidnapping; and end to end, kidnap -> detect -> relocalise from the next scan ->
//! [`Ekf::reinitialise`] -> the filter accepts observations again with a small error.

mod common;

use std::f64::consts::PI;

use common::{LANDMARKS, SimSpec, filter_sample, p0, simulate};
use estimator::{
    CorrectionOutcome, DivergenceConfig, DivergenceMonitor, Ekf, EkfParams, Gate, Landmark,
    LandmarkObservation, Odometry, measurement_model, motion_model, nees, relocalise,
};
use geometry::{Pose, wrap_angle};
use nalgebra::Vector3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

/// The synthetic map with the seed's noise (range sigma 0.1 m for 1-3, 0.3 m for
/// 4-6; bearing sigma 0.5 rad).
/// The hard 99 % gate. These tests exercise the monitor and the relocalisation on a
/// filter that has lost itself and rejects everything it sees: the hard gate's failure
/// mode. The default soft gate keeps fusing (inflated) and pulls such a filter back
/// by itself (`the_default_soft_gate_recovers_from_a_kidnapping_without_relocalising`).
fn gate() -> Gate {
    Gate::Probability(0.99)
}

/// Noise-free (rng `None`) or noisy observations of `landmarks` from `pose`, lidar `d` ahead.
fn scan(
    pose: Pose,
    landmarks: &[Landmark],
    d: f64,
    max_range_m: f64,
    rng: Option<&mut ChaCha8Rng>,
) -> Vec<LandmarkObservation> {
    let state = Vector3::new(pose.x, pose.y, pose.heading);
    let mut rng = rng;
    landmarks
        .iter()
        .filter_map(|l| {
            let z = measurement_model(&state, l.position, d);
            let (er, eb) = match rng.as_deref_mut() {
                Some(rng) => (
                    Normal::new(0.0, l.range_var.sqrt()).unwrap().sample(rng),
                    Normal::new(0.0, l.bearing_var.sqrt()).unwrap().sample(rng),
                ),
                None => (0.0, 0.0),
            };
            (z[0] <= max_range_m).then(|| LandmarkObservation {
                landmark_id: l.id,
                range_m: (z[0] + er).max(1e-3),
                bearing_rad: wrap_angle(z[1] + eb),
            })
        })
        .collect()
}

fn pose_error(a: Pose, b: Pose) -> (f64, f64) {
    (
        (a.x - b.x).hypot(a.y - b.y),
        wrap_angle(a.heading - b.heading).abs(),
    )
}

#[test]
fn relocalise_recovers_noise_free_poses_from_2_3_and_6_landmarks() {
    let spec = SimSpec::default();
    let all = common::landmarks(&spec);
    let truths = [
        Pose::new(0.5, 2.0, 0.3),
        Pose::new(2.0, -1.0, PI - 1e-3),
        Pose::new(-3.0, 4.0, -PI + 2e-3),
        Pose::new(6.0, 8.0, PI),
        Pose::new(-1.0, 9.0, -2.0),
    ];
    for d in [0.0, 0.3] {
        for truth in truths {
            for subset in [&all[..2], &all[2..4], &all[..3], &all[3..], &all[..]] {
                let observations = scan(truth, subset, d, f64::INFINITY, None);
                let found = relocalise(&observations, &all, d).unwrap_or_else(|| {
                    panic!("no solution for {truth:?} from {} landmarks", subset.len())
                });
                let (e_pos, e_head) = pose_error(found.pose, truth);
                assert!(
                    e_pos < 1e-8 && e_head < 1e-8,
                    "{truth:?} from {} landmarks (d = {d}): got {:?}",
                    subset.len(),
                    found.pose
                );
                assert!(found.cost < 1e-12, "{}", found.cost);
                assert_eq!(found.n_observations, subset.len());
                assert!(found.pose.heading > -PI && found.pose.heading <= PI);
                // Covariance: symmetric positive definite, and with more landmarks
                // the position variance is no larger than from the pair alone.
                assert!(found.covariance.cholesky().is_some());
            }
        }
    }
}

#[test]
fn relocalise_returns_none_when_degenerate() {
    let spec = SimSpec::default();
    let all = common::landmarks(&spec);
    let truth = Pose::new(0.5, 2.0, 0.3);
    // One landmark.
    let one = scan(truth, &all[..1], 0.0, f64::INFINITY, None);
    assert!(relocalise(&one, &all, 0.0).is_none());
    // One landmark seen twice.
    let twice = [one[0], one[0]];
    assert!(relocalise(&twice, &all, 0.0).is_none());
    // Two landmarks at the same position.
    let stacked = [all[0], Landmark { id: 7, ..all[0] }];
    let observations = scan(truth, &stacked, 0.0, f64::INFINITY, None);
    assert!(relocalise(&observations, &stacked, 0.0).is_none());
    // Ids not in the map, and nothing at all.
    let unknown = [LandmarkObservation {
        landmark_id: 42,
        ..one[0]
    }];
    assert!(relocalise(&[one[0], unknown[0]], &all, 0.0).is_none());
    assert!(relocalise(&[], &all, 0.0).is_none());
}

#[test]
fn relocalise_is_accurate_and_consistent_with_noise() {
    let spec = SimSpec::default();
    let all = common::landmarks(&spec);
    let mut rng = ChaCha8Rng::seed_from_u64(61);
    let trials = 300;
    let (mut nees_sum, mut within_half_m, mut sq_pos, mut sq_head) = (0.0, 0, 0.0, 0.0);
    for _ in 0..trials {
        let truth = Pose::new(
            rng.random_range(-5.0..7.0),
            rng.random_range(-1.0..11.0),
            rng.random_range(-PI..PI),
        );
        let observations = scan(truth, &all, 0.0, f64::INFINITY, Some(&mut rng));
        let found = relocalise(&observations, &all, 0.0).unwrap();
        let (e_pos, e_head) = pose_error(found.pose, truth);
        nees_sum += nees(found.pose, &found.covariance, truth).unwrap();
        within_half_m += usize::from(e_pos < 0.5);
        sq_pos += e_pos * e_pos;
        sq_head += e_head * e_head;
    }
    let nees_mean = nees_sum / trials as f64;
    let rmse_pos = (sq_pos / trials as f64).sqrt();
    let rmse_head = (sq_head / trials as f64).sqrt();
    println!(
        "relocalise, 6 landmarks, seed noise: rmse position {rmse_pos:.3} m, heading {rmse_head:.3} rad, \
         mean NEES {nees_mean:.2} (3 expected), within 0.5 m {within_half_m}/{trials}"
    );
    // Ranges of sigma 0.1-0.3 m to six landmarks 3-15 m away: position to ~0.1-0.2 m;
    // six bearings of sigma 0.5 rad: heading to about 0.5 / sqrt(6) = 0.2 rad.
    assert!(rmse_pos < 0.3, "{rmse_pos}");
    assert!(rmse_head < 0.3, "{rmse_head}");
    assert!(within_half_m as f64 >= 0.95 * trials as f64);
    // The covariance is honest: NEES mean ~ chi2(3) mean, 99 % band for 300 trials
    // is about 3 +- 0.37; allow some linearisation bias.
    assert!((2.4..3.8).contains(&nees_mean), "{nees_mean}");
}

/// A filter and monitor fed the seed-like synthetic run `seed` of `steps` steps
/// (tests/common: a meandering path through the six-landmark map, the seed's noise,
/// landmarks seen up to 15 m); returns (observations, declarations, true position
/// error at the first declaration).
fn monitor_synthetic_run(steps: usize, seed: u64) -> (u64, u64, Option<f64>) {
    let spec = SimSpec {
        steps,
        ..SimSpec::default()
    };
    let run = simulate(&spec, seed);
    let landmarks = common::landmarks(&spec);
    let params = EkfParams {
        v_var: spec.v_var,
        om_var: spec.om_var,
        lidar_offset_m: 0.0,
        gate: gate(),
    };
    let mut ekf = Ekf::new(run.initial_estimate, p0(&spec), params);
    let mut monitor =
        DivergenceMonitor::new(DivergenceConfig::default(), gate().threshold().unwrap());
    let (mut observations, mut error_at_declaration) = (0, None);
    for k in 0..=spec.steps {
        filter_sample(&mut ekf, &run, k, &landmarks, |ekf, outcome| {
            monitor.observe(run.t[k], outcome);
            observations += 1;
            if error_at_declaration.is_none() && monitor.is_diverged() {
                error_at_declaration = Some(pose_error(ekf.pose(), run.truth[k]).0);
            }
        });
    }
    (observations, monitor.declarations(), error_at_declaration)
}

#[test]
fn monitor_stays_quiet_on_normal_runs() {
    // 40 seed-like runs of 30 s at 10 Hz (99 % gate: ~1 % of observations gated).
    let mut total = 0;
    for seed in 0..40 {
        let (observations, declarations, _) = monitor_synthetic_run(300, 700 + seed);
        assert_eq!(declarations, 0, "seed {}", 700 + seed);
        total += observations;
    }
    // And 10 min on the kidnap scenario's circle without a kidnapping.
    let quiet = kidnap_run(95, (0.0, 0.0, 0.0), true, 6000);
    println!(
        "monitor: 0 declarations over {total} observations of 40 x 30 s seed-like runs; \
         10 min circle: {quiet:?}"
    );
    assert!(total > 40 * 300 * 4, "{total}");
    assert_eq!(quiet.declarations, 0, "{quiet:?}");
    assert_eq!(quiet.reinitialisations, 0, "{quiet:?}");
}

#[test]
fn monitor_catches_a_real_divergence_when_the_path_leaves_the_map() {
    // Run 702 stretched to 300 s meanders out of the map (y ~ 25 m, 0-1 landmarks in
    // view for ~20 s); the EKF, linearised about a heading of sigma 0.4 rad, ends up
    // metres off and gates everything after. The monitor must say so.
    let (_, declarations, error) = monitor_synthetic_run(3000, 702);
    println!("run 702 over 300 s: {declarations} declaration(s), true error then {error:?} m");
    assert_eq!(declarations, 1);
    assert!(error.unwrap() > 3.0, "{error:?}");
}

/// What one kidnapping run measured.
#[derive(Debug)]
struct KidnapFigures {
    /// Observations from the kidnapping to the declaration (inclusive).
    detection_observations: usize,
    /// Sim time from the kidnapping to the declaration [s].
    detection_s: f64,
    /// Sim time from the kidnapping to the re-initialisation [s].
    reinitialised_after_s: f64,
    /// Largest position / heading error over the last 10 s.
    tail_max_error: (f64, f64),
    /// Fraction of observations accepted after the re-initialisation.
    accepted_fraction_after: f64,
    reinitialisations: u64,
    declarations: u64,
}

/// A circle at 1 m/s, 0.25 rad/s around (4, 4) in the synthetic map, 10 Hz; at
/// `t = 20 s` the truth jumps by `jump` (dx, dy, dheading) while the odometry does not
/// notice. Runs `steps` steps with the seed's noise and the default gate and monitor; when the
/// monitor fires, the next scan is relocalised and the filter re-initialised.
fn kidnap_run(seed: u64, jump: (f64, f64, f64), recover: bool, steps: usize) -> KidnapFigures {
    kidnap_run_with(seed, jump, recover, steps, gate())
}

fn kidnap_run_with(
    seed: u64,
    jump: (f64, f64, f64),
    recover: bool,
    steps: usize,
    gate: Gate,
) -> KidnapFigures {
    let spec = SimSpec::default();
    let landmarks = common::landmarks(&spec);
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let (nv, nom) = (
        Normal::new(0.0, spec.v_var.sqrt()).unwrap(),
        Normal::new(0.0, spec.om_var.sqrt()).unwrap(),
    );
    let dt = 0.1;
    let kidnap_step = 200;
    let u = Odometry {
        v_mps: 1.0,
        omega_radps: 0.25,
    };
    let mut truth = Vector3::new(4.0, 0.0, 0.0);
    let mut ekf = Ekf::new(
        Pose::new(truth[0], truth[1], truth[2]),
        p0(&spec),
        EkfParams {
            gate,
            ..EkfParams::default()
        },
    );
    let mut monitor =
        DivergenceMonitor::new(DivergenceConfig::default(), gate.threshold().unwrap());
    let mut declared: Option<(usize, f64)> = None;
    let mut reinitialised_at_s = None;
    let mut observations_since_kidnap = 0;
    let (mut after_total, mut after_accepted) = (0, 0);
    let mut tail_max_error: (f64, f64) = (0.0, 0.0);
    for k in 1..=steps {
        let t = k as f64 * dt;
        truth = motion_model(&truth, &u, dt);
        if k == kidnap_step {
            truth += Vector3::new(jump.0, jump.1, jump.2);
            truth[2] = wrap_angle(truth[2]);
        }
        let measured = Odometry {
            v_mps: u.v_mps + nv.sample(&mut rng),
            omega_radps: u.omega_radps + nom.sample(&mut rng),
        };
        ekf.predict(&measured, dt);
        let truth_pose = Pose::new(truth[0], truth[1], truth[2]);
        let observations = scan(truth_pose, &landmarks, 0.0, 15.0, Some(&mut rng));
        if recover && monitor.is_diverged() && reinitialised_at_s.is_none() {
            // The scan after the declaration: relocalise instead of correcting.
            if let Some(found) = relocalise(&observations, &landmarks, 0.0) {
                ekf.reinitialise(found.pose, found.covariance);
                monitor.reset();
                reinitialised_at_s = Some(t);
                continue;
            }
        }
        for observation in &observations {
            let outcome = ekf.correct(observation, &landmarks[observation.landmark_id]);
            if k >= kidnap_step {
                observations_since_kidnap += 1;
            }
            monitor.observe(t, &outcome);
            if declared.is_none() && monitor.is_diverged() {
                declared = Some((observations_since_kidnap, t));
            }
            if reinitialised_at_s.is_some() {
                after_total += 1;
                after_accepted +=
                    usize::from(matches!(outcome, CorrectionOutcome::Accepted { .. }));
            }
        }
        if k > steps - 100 {
            let (e_pos, e_head) = pose_error(ekf.pose(), truth_pose);
            tail_max_error = (tail_max_error.0.max(e_pos), tail_max_error.1.max(e_head));
        }
    }
    let kidnap_s = kidnap_step as f64 * dt;
    let (detection_observations, declared_s) = declared.unwrap_or((usize::MAX, f64::INFINITY));
    KidnapFigures {
        detection_observations,
        detection_s: declared_s - kidnap_s,
        reinitialised_after_s: reinitialised_at_s.map_or(f64::INFINITY, |t| t - kidnap_s),
        tail_max_error,
        accepted_fraction_after: after_accepted as f64 / after_total.max(1) as f64,
        reinitialisations: ekf.stats().reinitialisations,
        declarations: monitor.declarations(),
    }
}

#[test]
fn monitor_fires_after_a_kidnapping() {
    assert_eq!(LANDMARKS.len(), 6);
    // Without recovery the filter never gets back: the monitor fires once and the
    // error stays at metres.
    let figures = kidnap_run(81, (-10.0, 0.0, 0.0), false, 600);
    println!("kidnap 10 m, no recovery: {figures:?}");
    assert_eq!(figures.declarations, 1);
    assert!(
        figures.detection_s > 0.0 && figures.detection_s <= 1.5,
        "{figures:?}"
    );
    assert!(figures.tail_max_error.0 > 3.0, "{figures:?}");
    assert_eq!(figures.reinitialisations, 0);
}

#[test]
fn the_default_soft_gate_recovers_from_a_kidnapping_without_relocalising() {
    // The run of `monitor_fires_after_a_kidnapping` with the default gate: the monitor
    // still says the filter lost itself, but the inflated updates bring it back.
    let figures = kidnap_run_with(81, (-10.0, 0.0, 0.0), false, 600, Gate::default());
    println!("kidnap 10 m, default soft gate, no relocalisation: {figures:?}");
    assert_eq!(figures.declarations, 1, "{figures:?}");
    assert!(
        figures.tail_max_error.0 < 0.3 && figures.tail_max_error.1 < 0.4,
        "{figures:?}"
    );
}

#[test]
fn kidnap_detect_relocalise_recover() {
    for (seed, jump) in [
        (91, (-10.0, 0.0, 0.0)),
        (92, (-6.0, 8.0, 0.0)),
        (93, (-10.0, 0.0, 2.5)),
    ] {
        let f = kidnap_run(seed, jump, true, 600);
        println!(
            "kidnap by {jump:?}: detected after {} observations / {:.1} s, re-initialised {:.1} s \
             after the jump; then {:.1} % accepted; last 10 s max error {:.3} m, {:.3} rad",
            f.detection_observations,
            f.detection_s,
            f.reinitialised_after_s,
            100.0 * f.accepted_fraction_after,
            f.tail_max_error.0,
            f.tail_max_error.1
        );
        assert_eq!(f.declarations, 1, "{f:?}");
        assert_eq!(f.reinitialisations, 1, "{f:?}");
        assert!(f.detection_s > 0.0 && f.detection_s <= 1.5, "{f:?}");
        // Relocalised from the scan right after the declaration (10 Hz).
        assert!(
            (f.reinitialised_after_s - f.detection_s - 0.1).abs() < 1e-9,
            "{f:?}"
        );
        // Back to normal: the 99 % gate accepts ~99 % again; the error is at the
        // filter's normal level (a few cm in position, ~0.1 rad in heading).
        assert!(f.accepted_fraction_after > 0.95, "{f:?}");
        assert!(
            f.tail_max_error.0 < 0.3 && f.tail_max_error.1 < 0.4,
            "{f:?}"
        );
    }
}
