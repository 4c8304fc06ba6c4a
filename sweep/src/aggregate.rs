//! [`SettingAggregate`]: the runs of one setting summed up (mean, std, p95 of each figure,
//! completion rate, the consistency tests), and the printed table.
//!
//! `std` is the sample standard deviation (n - 1; 0 for one run); `p95` the 95th percentile
//! by linear interpolation between order statistics (Hyndman & Fan type 7, numpy's
//! default). Failed runs (errors) count in `runs` and lower the completion rate but have no
//! figures. No IO.

use serde::Serialize;

use super::consistency::{NeesSums, NeesTest, NisTest, nis_test};
use super::plan::SweepPlan;
use super::record::RunRecord;

/// Mean, standard deviation and 95th percentile of one figure over a setting's runs.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Stats {
    /// Mean.
    pub mean: f64,
    /// Sample standard deviation (0 for one value).
    pub std: f64,
    /// 95th percentile (linear interpolation).
    pub p95: f64,
}

impl Stats {
    /// The statistics of `values`; `None` when it is empty.
    pub fn of(values: &[f64]) -> Option<Stats> {
        let n = values.len();
        if n == 0 {
            return None;
        }
        let mean = values.iter().sum::<f64>() / n as f64;
        let std = if n > 1 {
            (values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1) as f64).sqrt()
        } else {
            0.0
        };
        let mut sorted = values.to_vec();
        sorted.sort_by(f64::total_cmp);
        let rank = 0.95 * (n - 1) as f64;
        let (low, frac) = (rank.floor() as usize, rank - rank.floor());
        let high = (low + 1).min(n - 1);
        let p95 = sorted[low] + frac * (sorted[high] - sorted[low]);
        Some(Stats { mean, std, p95 })
    }
}

/// The runs of one setting, summed up.
#[derive(Debug, Clone, Serialize)]
pub struct SettingAggregate {
    /// Index of the setting.
    pub setting: usize,
    /// `key=value ...`.
    pub label: String,
    /// Runs done (finished or failed).
    pub runs: usize,
    /// Runs that failed with an error.
    pub errors: usize,
    /// Fraction of runs that completed the mission.
    pub completion_rate: f64,
    /// True cross-track RMS [m].
    pub cte_rms_m: Option<Stats>,
    /// True cross-track max [m].
    pub cte_max_m: Option<Stats>,
    /// Control effort ∫(v ω)² dt.
    pub control_effort: Option<Stats>,
    /// EKF RMSE x [m].
    pub rmse_x_m: Option<Stats>,
    /// EKF RMSE y [m].
    pub rmse_y_m: Option<Stats>,
    /// EKF RMSE heading [rad].
    pub rmse_heading_rad: Option<Stats>,
    /// Mean NEES per run.
    pub nees_mean: Option<Stats>,
    /// The Monte-Carlo NEES test (3 states).
    pub nees_test: Option<NeesTest>,
    /// The NIS test (2 measurement components).
    pub nis_test: Option<NisTest>,
}

/// One aggregate per setting of `plan` that has at least one record, in setting order.
pub fn aggregate(plan: &SweepPlan, records: &[RunRecord]) -> Vec<SettingAggregate> {
    let mut ordered: Vec<&RunRecord> = records.iter().collect();
    ordered.sort_by_key(|r| r.run);
    let mut aggregator = Aggregator::new(plan);
    for record in ordered {
        aggregator.push(record);
    }
    aggregator.finish()
}

/// Sums the rows up one at a time, as [`aggregate`] does over all of them. It keeps the
/// figures of the one setting being fed (a few numbers per run and the per-tick NEES sums),
/// never the rows, so a sweep of 10,000 runs sums up in the memory of one setting.
///
/// Feed the rows in run order (setting-major, as `sweep.csv`): a setting is summed up
/// when the first row of a later setting arrives.
pub struct Aggregator<'a> {
    plan: &'a SweepPlan,
    open: Option<SettingRows>,
    done: Vec<SettingAggregate>,
}

/// What the aggregate of one setting needs from its rows, in run order.
#[derive(Default)]
struct SettingRows {
    setting: usize,
    runs: usize,
    errors: usize,
    completed: usize,
    cte_rms_m: Vec<f64>,
    cte_max_m: Vec<f64>,
    control_effort: Vec<f64>,
    rmse_x_m: Vec<f64>,
    rmse_y_m: Vec<f64>,
    rmse_heading_rad: Vec<f64>,
    nees_mean: Vec<f64>,
    nees: NeesSums,
    nis_runs: Vec<(f64, u64)>,
}

impl<'a> Aggregator<'a> {
    /// An aggregator over the settings of `plan`.
    pub fn new(plan: &'a SweepPlan) -> Aggregator<'a> {
        Aggregator {
            plan,
            open: None,
            done: Vec::new(),
        }
    }

    /// Adds one row (rows in run order).
    pub fn push(&mut self, record: &RunRecord) {
        if self
            .open
            .as_ref()
            .is_some_and(|o| o.setting != record.setting)
        {
            self.close();
        }
        let rows = self.open.get_or_insert_with(|| SettingRows {
            setting: record.setting,
            ..SettingRows::default()
        });
        rows.runs += 1;
        rows.errors += usize::from(record.error.is_some());
        rows.completed += usize::from(record.completed);
        if let Some(m) = &record.metrics {
            let figures = [
                (&mut rows.cte_rms_m, m.cte_rms_m),
                (&mut rows.cte_max_m, m.cte_max_m),
                (&mut rows.control_effort, m.control_effort),
                (&mut rows.rmse_x_m, m.rmse_x_m),
                (&mut rows.rmse_y_m, m.rmse_y_m),
                (&mut rows.rmse_heading_rad, m.rmse_heading_rad),
                (&mut rows.nees_mean, m.nees_mean),
            ];
            for (values, value) in figures {
                if value.is_finite() {
                    values.push(value);
                }
            }
            rows.nees.add_run(&record.nees_series);
            rows.nis_runs.push((m.nis_mean, m.updates));
        }
    }

    /// The aggregates of every setting fed, in setting order.
    pub fn finish(mut self) -> Vec<SettingAggregate> {
        self.close();
        self.done.sort_by_key(|a| a.setting);
        self.done
    }

    fn close(&mut self) {
        let Some(rows) = self.open.take() else {
            return;
        };
        self.done.push(SettingAggregate {
            setting: rows.setting,
            label: self.plan.label(rows.setting),
            runs: rows.runs,
            errors: rows.errors,
            completion_rate: rows.completed as f64 / rows.runs as f64,
            cte_rms_m: Stats::of(&rows.cte_rms_m),
            cte_max_m: Stats::of(&rows.cte_max_m),
            control_effort: Stats::of(&rows.control_effort),
            rmse_x_m: Stats::of(&rows.rmse_x_m),
            rmse_y_m: Stats::of(&rows.rmse_y_m),
            rmse_heading_rad: Stats::of(&rows.rmse_heading_rad),
            nees_mean: Stats::of(&rows.nees_mean),
            nees_test: rows.nees.test(3),
            nis_test: nis_test(
                &rows.nis_runs,
                2,
                self.plan
                    .settings
                    .get(rows.setting)
                    .and_then(|s| s.scenario.estimator.gate.rejection_threshold()),
            ),
        });
    }
}

/// The printed table: one block of two lines per setting.
pub fn table(aggregates: &[SettingAggregate]) -> String {
    use std::fmt::Write as _;
    let fmt = |s: &Option<Stats>, digits: usize| match s {
        Some(s) => format!(
            "{:.d$} ± {:.d$} (p95 {:.d$})",
            s.mean,
            s.std,
            s.p95,
            d = digits
        ),
        None => "-".to_owned(),
    };
    let mean = |s: &Option<Stats>, digits: usize| match s {
        Some(s) => format!("{:.d$}", s.mean, d = digits),
        None => "-".to_owned(),
    };
    let mut out = String::new();
    for a in aggregates {
        let _ = writeln!(
            out,
            "{}: {} runs, {:.0}% completed{}",
            a.label,
            a.runs,
            100.0 * a.completion_rate,
            if a.errors > 0 {
                format!(", {} FAILED with an error", a.errors)
            } else {
                String::new()
            }
        );
        let _ = writeln!(
            out,
            "  cross-track RMS {} m, max {} m; effort {}",
            fmt(&a.cte_rms_m, 3),
            fmt(&a.cte_max_m, 3),
            mean(&a.control_effort, 1)
        );
        let _ = writeln!(
            out,
            "  EKF RMSE x {} m, y {} m, heading {} rad; NEES {}",
            fmt(&a.rmse_x_m, 3),
            fmt(&a.rmse_y_m, 3),
            fmt(&a.rmse_heading_rad, 4),
            fmt(&a.nees_mean, 2)
        );
        let nees = match &a.nees_test {
            Some(t) => format!(
                "NEES {} ({:.1}% of {} ticks inside the 95% band, {:.1}% above, {:.1}% below; M = {}, band of the average [{:.2}, {:.2}])",
                t.verdict,
                100.0 * t.fraction_inside,
                t.ticks,
                100.0 * t.fraction_above,
                100.0 * t.fraction_below,
                t.runs,
                t.band_full.0,
                t.band_full.1
            ),
            None => "NEES -".to_owned(),
        };
        let nis = match &a.nis_test {
            Some(t) => format!(
                "NIS {} (mean {:.3}, band [{:.3}, {:.3}], K = {})",
                t.verdict, t.mean_nis, t.band.0, t.band.1, t.updates
            ),
            None => "NIS -".to_owned(),
        };
        let _ = writeln!(out, "  consistency: {nees}; {nis}");
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stats_mean_std_p95() {
        let s = Stats::of(&[1.0, 2.0, 3.0, 4.0, 5.0]).expect("stats");
        assert_eq!(s.mean, 3.0);
        assert!((s.std - 2.5f64.sqrt()).abs() < 1e-12);
        // rank 0.95 * 4 = 3.8: 4 + 0.8 * (5 - 4).
        assert!((s.p95 - 4.8).abs() < 1e-12);
        let one = Stats::of(&[7.0]).expect("stats");
        assert_eq!((one.mean, one.std, one.p95), (7.0, 0.0, 7.0));
        assert!(Stats::of(&[]).is_none());
    }
}
