//! Test support: a seeded unicycle simulator that produces logs in the seed's
//! `.mat` layout, with noise drawn from exactly the variances the filter assumes.
//!
//! Truth follows the filter's own Euler model driven by the TRUE inputs; the log
//! records the inputs plus N(0, v_var), N(0, om_var) noise, and range/bearing from
//! the truth at the same sample plus N(0, r_var), N(0, b_var) noise. So the filter's
//! model is exact up to linearisation, which is what a consistency test needs.
#![allow(dead_code)]

use estimator::{
    CorrectionOutcome, Ekf, Gate, Landmark, LandmarkObservation, MatVariable, Odometry,
    ReplayConfig, ResolvedNoise, measurement_model, motion_model,
};
use geometry::{Point, Pose, wrap_angle};
use nalgebra::{Matrix3, Vector3};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

/// The six landmarks of the synthetic map [m].
pub const LANDMARKS: [(f64, f64); 6] = [
    (-6.0, -4.0),
    (8.0, -3.0),
    (10.0, 9.0),
    (1.0, 14.0),
    (-9.0, 8.0),
    (3.0, 5.0),
];

/// Simulation settings.
#[derive(Debug, Clone)]
pub struct SimSpec {
    pub steps: usize,
    pub dt_s: f64,
    pub v_var: f64,
    pub om_var: f64,
    pub r_var: [f64; 6],
    pub b_var: f64,
    /// Landmarks farther than this are not seen (r = 0).
    pub visible_range_m: f64,
    pub lidar_offset_m: f64,
    pub p0_diag: [f64; 3],
}

impl Default for SimSpec {
    /// The seed's noise (Q = diag(0.01, 0.25), R = diag(0.01|0.09, 0.25), P0 = diag(1, 1, 0.1)).
    fn default() -> Self {
        Self {
            steps: 300,
            dt_s: 0.1,
            v_var: 0.01,
            om_var: 0.25,
            r_var: [0.01, 0.01, 0.01, 0.09, 0.09, 0.09],
            b_var: 0.25,
            visible_range_m: 15.0,
            lidar_offset_m: 0.0,
            p0_diag: [1.0, 1.0, 0.1],
        }
    }
}

/// One simulated run.
#[derive(Debug, Clone)]
pub struct SimRun {
    pub t: Vec<f64>,
    pub v: Vec<f64>,
    pub om: Vec<f64>,
    /// N rows of 6.
    pub r: Vec<Vec<f64>>,
    pub b: Vec<Vec<f64>>,
    pub truth: Vec<Pose>,
    /// Initial estimate drawn from N(truth[0], P0).
    pub initial_estimate: Pose,
}

pub fn p0(spec: &SimSpec) -> Matrix3<f64> {
    Matrix3::from_diagonal(&Vector3::from(spec.p0_diag))
}

pub fn landmark_points() -> Vec<Point> {
    LANDMARKS.iter().map(|&(x, y)| Point::new(x, y)).collect()
}

/// The filter's map: the synthetic landmarks with `spec`'s range and bearing variances.
pub fn landmarks(spec: &SimSpec) -> Vec<Landmark> {
    landmark_points()
        .into_iter()
        .enumerate()
        .map(|(j, position)| Landmark {
            id: j,
            position,
            range_var: spec.r_var[j],
            bearing_var: spec.b_var,
        })
        .collect()
}

/// A replay with exactly the simulated noise, the default gate and `spec`'s lidar offset,
/// started at `initial_pose` (`None`: the dataset's first true pose).
pub fn replay_config(spec: &SimSpec, initial_pose: Option<Pose>) -> ReplayConfig {
    let noise = ResolvedNoise {
        v_var: spec.v_var,
        om_var: spec.om_var,
        r_var: spec.r_var.to_vec(),
        b_var: vec![spec.b_var; LANDMARKS.len()],
    };
    ReplayConfig {
        initial_pose,
        ..ReplayConfig::plain(&noise, spec.p0_diag, Gate::default(), spec.lidar_offset_m)
    }
}

/// Filters sample `k` of `run` as a replay does: the prediction over the odometry of
/// sample `k - 1` (none at `k = 0`), then a correction per landmark seen at `k`, each
/// outcome handed to `outcome` with the filter after it.
pub fn filter_sample(
    ekf: &mut Ekf,
    run: &SimRun,
    k: usize,
    landmarks: &[Landmark],
    mut outcome: impl FnMut(&Ekf, &CorrectionOutcome),
) {
    if k > 0 {
        let odometry = Odometry {
            v_mps: run.v[k - 1],
            omega_radps: run.om[k - 1],
        };
        ekf.predict(&odometry, run.t[k] - run.t[k - 1]);
    }
    for (j, landmark) in landmarks.iter().enumerate() {
        if run.r[k][j] > 0.0 {
            let observation = LandmarkObservation {
                landmark_id: j,
                range_m: run.r[k][j],
                bearing_rad: run.b[k][j],
            };
            let corrected = ekf.correct(&observation, landmark);
            outcome(ekf, &corrected);
        }
    }
}

/// True inputs: 1 m/s with a varying turn rate (a meandering loop through the map).
fn true_input(t: f64) -> Odometry {
    Odometry {
        v_mps: 1.0 + 0.2 * (0.1 * t).sin(),
        omega_radps: 0.25 + 0.3 * (0.2 * t).sin(),
    }
}

pub fn simulate(spec: &SimSpec, seed: u64) -> SimRun {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let std = |var: f64| Normal::new(0.0, var.sqrt()).expect("valid sigma");
    let (nv, nom, nb) = (std(spec.v_var), std(spec.om_var), std(spec.b_var));
    let nr: Vec<Normal<f64>> = spec.r_var.iter().map(|&v| std(v)).collect();
    let n = spec.steps + 1;
    let landmarks = landmark_points();
    let mut state = Vector3::new(0.0, 2.0, 0.3);
    let initial_estimate = Pose::new(
        state[0] + std(spec.p0_diag[0]).sample(&mut rng),
        state[1] + std(spec.p0_diag[1]).sample(&mut rng),
        wrap_angle(state[2] + std(spec.p0_diag[2]).sample(&mut rng)),
    );
    let mut run = SimRun {
        t: Vec::with_capacity(n),
        v: Vec::with_capacity(n),
        om: Vec::with_capacity(n),
        r: Vec::with_capacity(n),
        b: Vec::with_capacity(n),
        truth: Vec::with_capacity(n),
        initial_estimate,
    };
    for k in 0..n {
        let t = k as f64 * spec.dt_s;
        if k > 0 {
            let u = true_input(t - spec.dt_s);
            state = motion_model(&state, &u, spec.dt_s);
        }
        let u = true_input(t);
        run.t.push(t);
        run.v.push(u.v_mps + nv.sample(&mut rng));
        run.om.push(u.omega_radps + nom.sample(&mut rng));
        let mut r_row = vec![0.0; 6];
        let mut b_row = vec![0.0; 6];
        for (j, landmark) in landmarks.iter().enumerate() {
            let z = measurement_model(&state, *landmark, spec.lidar_offset_m);
            // Draw the noise whether or not the landmark is seen, so runs stay aligned.
            let (er, eb) = (nr[j].sample(&mut rng), nb.sample(&mut rng));
            if z[0] <= spec.visible_range_m {
                r_row[j] = (z[0] + er).max(1e-3);
                b_row[j] = wrap_angle(z[1] + eb);
            }
        }
        run.r.push(r_row);
        run.b.push(b_row);
        run.truth.push(Pose::new(state[0], state[1], state[2]));
    }
    run
}

/// The run as `.mat` variables in the seed's names (truth included; `d` included).
pub fn to_variables(run: &SimRun, spec: &SimSpec) -> Vec<MatVariable> {
    vec![
        MatVariable::column("t", run.t.clone()),
        MatVariable::column("v", run.v.clone()),
        MatVariable::column("om", run.om.clone()),
        MatVariable::from_rows("r", 6, &run.r).expect("rows of 6"),
        MatVariable::from_rows("b", 6, &run.b).expect("rows of 6"),
        MatVariable::from_rows(
            "l",
            2,
            &LANDMARKS
                .iter()
                .map(|&(x, y)| vec![x, y])
                .collect::<Vec<_>>(),
        )
        .expect("rows of 2"),
        MatVariable::column("x_true", run.truth.iter().map(|p| p.x).collect()),
        MatVariable::column("y_true", run.truth.iter().map(|p| p.y).collect()),
        MatVariable::column("th_true", run.truth.iter().map(|p| p.heading).collect()),
        MatVariable::scalar("d", spec.lidar_offset_m),
    ]
}
