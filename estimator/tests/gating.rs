//! Issue 15: "a default that makes the estimate worse than no gate is a defect". With
//! default settings the gate is never worse than `Gate::Off`, per axis of the RMSE, on
//! MRCLAM (the data README's variances, and the same 25 times too small) and on a
//! simulated run whose file states noise variances 25 times (σ 5 times) smaller than
//! the noise simulated; the hard 99 % gate, the old default, is shown failing there.

mod common;

use std::path::PathBuf;

use common::{SimSpec, simulate, to_variables};
use estimator::{
    Dataset, EstimatorConfig, Gate, MatVariable, NoiseOverrides, ReplayConfig, ReplayReport,
    ResolvedNoise, replay,
};

fn mrclam() -> Dataset {
    let path = std::env::var_os("CARGO_MANIFEST_DIR")
        .map_or_else(|| PathBuf::from("."), PathBuf::from)
        .join("../../shared/data/mrclam2_robot1.mat");
    Dataset::load(&[&path]).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

fn rmse(report: &ReplayReport) -> [f64; 3] {
    [
        report.rmse_x_m.unwrap(),
        report.rmse_y_m.unwrap(),
        report.rmse_heading_rad.unwrap(),
    ]
}

/// Replays `config` with the default gate, no gate and the hard 99 % gate; prints them;
/// asserts the default is not worse than no gate on any axis. Returns the three.
fn compare(dataset: &Dataset, config: &ReplayConfig, label: &str) -> [ReplayReport; 3] {
    let run = |gate: Gate| replay(dataset, &config.with_gate(gate)).expect("replay runs");
    let reports = [
        run(Gate::default()),
        run(Gate::Off),
        run(Gate::Probability(0.99)),
    ];
    for (name, r) in ["default", "off", "hard 0.99"].iter().zip(&reports) {
        let [x, y, h] = rmse(r);
        println!(
            "{label}: {name:<9} rmse x {x:.4} m, y {y:.4} m, heading {h:.4} rad; gated {}, \
             inflated {}, updates {}; NEES {:.2}",
            r.gated,
            r.inflated,
            r.updates,
            r.nees_mean.unwrap()
        );
    }
    let (default, off) = (rmse(&reports[0]), rmse(&reports[1]));
    for (axis, (d, o)) in ["x", "y", "heading"].iter().zip(default.iter().zip(&off)) {
        assert!(
            d <= o,
            "{label}: default {axis} RMSE {d} is worse than gate off {o}"
        );
    }
    reports
}

fn mrclam_config(l: usize, variance_divisor: f64) -> ReplayConfig {
    let noise = ResolvedNoise::uniform(
        0.01 / variance_divisor,
        0.25 / variance_divisor,
        0.0225 / variance_divisor,
        0.0025 / variance_divisor,
        l,
    );
    ReplayConfig::plain(&noise, [1e-4; 3], Gate::default(), 0.0)
}

#[test]
fn default_gate_is_never_worse_than_gate_off_on_mrclam() {
    let dataset = mrclam();
    let l = dataset.n_landmarks();
    let [default, _, hard] = compare(&dataset, &mrclam_config(l, 1.0), "MRCLAM README noise");
    // Nothing is softened silently.
    assert!(
        default.inflated > 0 && default.gated == 0,
        "inflated {}, gated {}",
        default.inflated,
        default.gated
    );
    assert!(hard.gated > 50);
    // Understated noise: the hard gate locks the filter out; the default does not.
    let [default, off, hard] = compare(&dataset, &mrclam_config(l, 25.0), "MRCLAM noise / 25");
    assert!(
        hard.gated as f64 > 0.9 * (hard.gated + hard.updates) as f64,
        "gated {} of {}",
        hard.gated,
        hard.gated + hard.updates
    );
    assert!(
        rmse(&hard)[0] > 1.0,
        "the hard gate diverges: {:?}",
        rmse(&hard)
    );
    assert!(rmse(&default)[0] < 0.15 && rmse(&off)[0] < 0.15);
}

/// A simulated run (the seed's noise, 60 s at 10 Hz) with 2 % of the ranges 1-3 m too
/// long, written with noise variances 25 times smaller than those simulated, as a file
/// whose stated variances a replay uses as they are.
fn understated_dataset(seed: u64) -> Dataset {
    let spec = SimSpec {
        steps: 600,
        ..SimSpec::default()
    };
    let mut run = simulate(&spec, seed);
    let mut state = seed.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1);
    let mut uniform = move || {
        state = state
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    for row in &mut run.r {
        for range in row.iter_mut().filter(|r| **r > 0.0) {
            if uniform() < 0.02 {
                *range += 1.0 + 2.0 * uniform();
            }
        }
    }
    let mut variables = to_variables(&run, &spec);
    variables.extend([
        MatVariable::scalar("v_var", spec.v_var / 25.0),
        MatVariable::scalar("om_var", spec.om_var / 25.0),
        MatVariable::column("r_var", spec.r_var.iter().map(|v| v / 25.0).collect()),
        MatVariable::scalar("b_var", spec.b_var / 25.0),
    ]);
    Dataset::from_variables(&variables, "understated").expect("valid dataset")
}

#[test]
fn default_gate_is_never_worse_than_gate_off_on_understated_noise() {
    for seed in [31, 32, 33] {
        let dataset = understated_dataset(seed);
        // The file's variances, as `bikeloop replay` resolves them.
        let (noise, _) = ResolvedNoise::resolve(
            &NoiseOverrides::default(),
            dataset.noise(),
            &EstimatorConfig::default(),
            false,
            dataset.n_landmarks(),
        )
        .expect("noise resolves");
        assert!((noise.v_var - 0.01 / 25.0).abs() < 1e-12);
        let config = ReplayConfig {
            initial_pose: dataset.first_valid_truth(),
            ..ReplayConfig::plain(&noise, [0.01; 3], Gate::default(), 0.0)
        };
        let [_, off, hard] = compare(&dataset, &config, &format!("understated seed {seed}"));
        // The old default rejected a large share of good data and was worse than no gate.
        assert!(
            hard.gated as f64 > 0.1 * (hard.gated + hard.updates) as f64,
            "gated {} of {}",
            hard.gated,
            hard.gated + hard.updates
        );
        assert!(rmse(&hard).iter().zip(rmse(&off)).any(|(h, o)| *h > o));
    }
}
