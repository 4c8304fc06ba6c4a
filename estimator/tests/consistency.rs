//! The consistency verdicts ([`estimator::consistency`]) on the real EKF over simulated
//! runs (Bar-Shalom et al. 2001, sec. 5.4): a filter whose Q is the simulated one, under
//! the hard 99 % gate, is judged consistent by the Monte-Carlo NEES and NIS tests (the
//! NIS against χ²(2) truncated at the gate); with Q/10 it is overconfident, with Q*10
//! underconfident.

mod common;

use common::{SimSpec, filter_sample, landmarks, p0, simulate};
use estimator::chi_square;
use estimator::{
    CorrectionOutcome, Ekf, EkfParams, Gate, Verdict, monte_carlo_verdict, nees, nees_verdict,
    nis_verdict,
};

/// Per-run NEES series and per-tick accepted NIS of `runs` simulated logs, filtered with
/// Q scaled by `q_scale` under `gate`.
fn monte_carlo(q_scale: f64, gate: Gate, runs: u64) -> (Vec<Vec<f64>>, Vec<Vec<f64>>) {
    let spec = SimSpec {
        steps: 200,
        ..SimSpec::default()
    };
    let landmarks = landmarks(&spec);
    let mut nees_by_run = Vec::new();
    let mut nis_by_tick = vec![Vec::new(); spec.steps + 1];
    for run_index in 0..runs {
        let run = simulate(&spec, 5_000 + run_index);
        let params = EkfParams {
            v_var: q_scale * spec.v_var,
            om_var: q_scale * spec.om_var,
            lidar_offset_m: 0.0,
            gate,
        };
        let mut ekf = Ekf::new(run.initial_estimate, p0(&spec), params);
        let mut series = Vec::with_capacity(spec.steps + 1);
        for (k, nis_at_tick) in nis_by_tick.iter_mut().enumerate() {
            filter_sample(&mut ekf, &run, k, &landmarks, |_, outcome| {
                if let CorrectionOutcome::Accepted { nis, .. } = outcome {
                    nis_at_tick.push(*nis);
                }
            });
            series.push(nees(ekf.pose(), &ekf.covariance(), run.truth[k]).unwrap_or(f64::NAN));
        }
        nees_by_run.push(series);
    }
    (nees_by_run, nis_by_tick)
}

fn verdicts(
    q_scale: f64,
) -> (
    estimator::MonteCarloVerdict,
    estimator::MonteCarloVerdict,
    estimator::NisVerdict,
) {
    let gate = Gate::Probability(0.99);
    let (nees_by_run, nis_by_tick) = monte_carlo(q_scale, gate, RUNS);
    let series: Vec<&[f64]> = nees_by_run.iter().map(Vec::as_slice).collect();
    let nees = nees_verdict(&series, 3).expect("NEES verdict");
    let nis = monte_carlo_verdict(
        nis_by_tick.iter().map(Vec::as_slice),
        2.0,
        gate.rejection_threshold(),
    )
    .expect("NIS verdict");
    let all: Vec<f64> = nis_by_tick.iter().flatten().copied().collect();
    let mean = all.iter().sum::<f64>() / all.len() as f64;
    let pooled = nis_verdict(mean, all.len() as u64, 2.0, gate.rejection_threshold()).unwrap();
    println!("Q x {q_scale}: NEES {nees:?}\n  NIS per tick {nis:?}\n  NIS pooled {pooled:?}");
    (nees, nis, pooled)
}

/// Monte-Carlo runs per setting.
const RUNS: u64 = 20;

#[test]
fn a_consistent_filter_under_the_99_percent_gate_is_judged_consistent() {
    let (nees, nis, pooled) = verdicts(1.0);
    assert_eq!(nees.verdict, Verdict::Consistent, "{nees:?}");
    assert_eq!(nis.verdict, Verdict::Consistent, "{nis:?}");
    assert_eq!(pooled.verdict, Verdict::Consistent, "{pooled:?}");
    // The accepted NIS average the truncated mean 1.907, not 2.
    assert!((nis.expected_mean - 1.907).abs() < 1e-3);
    assert!((nis.mean - 1.907).abs() < 0.1, "{nis:?}");
}

#[test]
fn q_over_10_is_overconfident_and_q_times_10_underconfident() {
    let (nees, _, pooled) = verdicts(0.1);
    assert_eq!(nees.verdict, Verdict::Overconfident, "{nees:?}");
    assert_eq!(pooled.verdict, Verdict::Overconfident, "{pooled:?}");
    // With R dominating S the per-tick NIS test is too weak to see Q * 10 (about 96 %
    // of the ticks stay inside); the NEES test and the pooled NIS test see it.
    let (nees, _, pooled) = verdicts(10.0);
    assert_eq!(nees.verdict, Verdict::Underconfident, "{nees:?}");
    assert_eq!(pooled.verdict, Verdict::Underconfident, "{pooled:?}");
}

#[test]
fn the_one_run_nis_verdict_uses_the_truncated_distribution() {
    // All accepted NIS of the consistent runs pooled: judged against the truncated
    // band it is consistent; the untruncated band (what the replay used to compare with)
    // calls the same filter underconfident.
    let gate = Gate::Probability(0.99);
    let (_, nis_by_tick) = monte_carlo(1.0, gate, RUNS);
    let all: Vec<f64> = nis_by_tick.into_iter().flatten().collect();
    let mean = all.iter().sum::<f64>() / all.len() as f64;
    let k = all.len() as u64;
    let truncated = nis_verdict(mean, k, 2.0, gate.rejection_threshold()).unwrap();
    let naive = nis_verdict(mean, k, 2.0, None).unwrap();
    println!("pooled accepted NIS {mean:.4} over {k}: truncated {truncated:?}, naive {naive:?}");
    assert_eq!(truncated.verdict, Verdict::Consistent, "{truncated:?}");
    assert_eq!(naive.verdict, Verdict::Underconfident, "{naive:?}");
    let band = chi_square::truncated_mean_band(2.0, gate.rejection_threshold(), k, 0.95).unwrap();
    assert_eq!(truncated.band, band);
}
