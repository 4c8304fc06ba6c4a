//! [`RunRecord`]: one run of a sweep as a row of `sweep.csv` / `sweep.json`.
//!
//! A row holds the run's settings and seed, whether it completed and why it ended, the
//! summary metrics ([`RunMetrics`], from `MissionOutcome`), its wall time, and the error
//! when the run could not finish (an error or a panic inside it): a failed run is a row,
//! never a crashed sweep. It does not measure time; the shell passes the wall time in.
//!
//! `sweep.csv` holds what the run computed and nothing about how long it took: the same
//! grid gives the same bytes whatever the machine, the `--jobs`, the shard split or the
//! order in which runs finished. The wall time is in `sweep.json` and in the rows file.

use serde::Serialize;

use super::plan::{RunSpec, SweepPlan};
use runtime::node::EndReason;
use runtime::scoring::MissionOutcome;

/// Declares [`RunMetrics`], [`METRIC_COLUMNS`], [`RunMetrics::values`] and
/// [`RunMetrics::from_values`] from one list: each figure's doc, name and type once, in
/// column order (a `u64` or `usize` is a [`MetricValue::Count`], an `f64` a
/// [`MetricValue::Real`]).
macro_rules! run_metrics {
    ($($(#[doc = $doc:literal])* $name:ident: $ty:ty,)*) => {
        /// The summary figures of a run that finished (completed or not).
        #[derive(Debug, Clone, PartialEq, Serialize)]
        pub struct RunMetrics {
            $($(#[doc = $doc])* pub $name: $ty,)*
        }

        /// The metric columns of `sweep.csv`, after the keys, seed, completed and end_reason.
        pub const METRIC_COLUMNS: [&str; [$(stringify!($name)),*].len()] =
            [$(stringify!($name)),*];

        impl RunMetrics {
            /// The figures in [`METRIC_COLUMNS`] order.
            pub fn values(&self) -> [MetricValue; METRIC_COLUMNS.len()] {
                [$(Metric::value(self.$name)),*]
            }

            /// The inverse of [`RunMetrics::values`]; `None` when there are not as many
            /// values as columns or one has the wrong kind.
            pub fn from_values(values: &[MetricValue]) -> Option<RunMetrics> {
                (values.len() == METRIC_COLUMNS.len()).then_some(())?;
                let mut values = values.iter();
                Some(RunMetrics {
                    $($name: Metric::from_value(values.next()?)?,)*
                })
            }
        }
    };
}

run_metrics! {
    /// Waypoints reached.
    waypoints_reached: usize,
    /// Sim time at the end [s].
    sim_time_s: f64,
    /// RMS of the true cross-track error [m].
    cte_rms_m: f64,
    /// Largest |true cross-track error| [m].
    cte_max_m: f64,
    /// ∫(v ω)² dt [m²/s³].
    control_effort: f64,
    /// EKF RMSE of x [m].
    rmse_x_m: f64,
    /// EKF RMSE of y [m].
    rmse_y_m: f64,
    /// EKF RMSE of the heading [rad].
    rmse_heading_rad: f64,
    /// Largest EKF position error [m].
    max_position_error_m: f64,
    /// Mean NEES (3 if consistent).
    nees_mean: f64,
    /// Mean NIS of accepted observations (2 if consistent).
    nis_mean: f64,
    /// Accepted observations.
    updates: u64,
    /// Observations rejected by the gate.
    gated: u64,
    /// Re-plans.
    replans: u64,
}

/// A type a figure of [`RunMetrics`] can have.
trait Metric: Sized {
    fn value(self) -> MetricValue;
    fn from_value(value: &MetricValue) -> Option<Self>;
}

/// `impl Metric` for a type whose figures are the [`MetricValue`] variant `$variant`.
macro_rules! metric_type {
    ($ty:ty, $variant:ident) => {
        impl Metric for $ty {
            fn value(self) -> MetricValue {
                MetricValue::$variant(self)
            }
            fn from_value(value: &MetricValue) -> Option<Self> {
                match value {
                    MetricValue::$variant(x) => Some(*x),
                    _ => None,
                }
            }
        }
    };
}

metric_type!(f64, Real);
metric_type!(u64, Count);

impl Metric for usize {
    fn value(self) -> MetricValue {
        MetricValue::Count(self as u64)
    }
    fn from_value(value: &MetricValue) -> Option<Self> {
        usize::try_from(u64::from_value(value)?).ok()
    }
}

/// One row of the sweep.
#[derive(Debug, Clone, Serialize)]
pub struct RunRecord {
    /// Position in the plan.
    pub run: usize,
    /// Index of the setting.
    pub setting: usize,
    /// The `--set` values of this run, key -> value.
    pub settings: serde_json::Map<String, serde_json::Value>,
    /// The run's seed.
    pub seed: u64,
    /// Every waypoint reached.
    pub completed: bool,
    /// Why the mission ended (`null` when the run failed).
    pub end_reason: Option<EndReason>,
    /// The figures (`null` when the run failed).
    pub metrics: Option<RunMetrics>,
    /// Wall time of the run [s].
    pub wall_time_s: f64,
    /// Why the run failed (`null` when it finished).
    pub error: Option<String>,
    /// NEES per control tick (for the consistency test; not written).
    #[serde(skip)]
    pub nees_series: Vec<f64>,
}

/// One figure of [`RunMetrics`]: a count or a real number.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum MetricValue {
    /// A count (waypoints, updates, re-plans).
    Count(u64),
    /// A real number (may be NaN or infinite).
    Real(f64),
}

impl RunRecord {
    /// The row of `run`, from its result.
    pub fn new(
        plan: &SweepPlan,
        run: &RunSpec,
        result: Result<MissionOutcome, String>,
        wall_time_s: f64,
    ) -> RunRecord {
        let mut record = RunRecord {
            run: run.index,
            setting: run.setting,
            settings: settings_of(plan, run.setting),
            seed: run.seed,
            completed: false,
            end_reason: None,
            metrics: None,
            wall_time_s,
            error: None,
            nees_series: Vec::new(),
        };
        match result {
            Ok(outcome) => {
                let (e, c) = (&outcome.estimator, &outcome.controller);
                record.completed = outcome.end_reason == EndReason::Completed;
                record.end_reason = Some(outcome.end_reason);
                record.metrics = Some(RunMetrics {
                    waypoints_reached: outcome.waypoints_reached,
                    sim_time_s: outcome.sim_time_s,
                    cte_rms_m: c.cte_rms_m,
                    cte_max_m: c.cte_max_m,
                    control_effort: c.control_effort,
                    rmse_x_m: e.rmse_x_m,
                    rmse_y_m: e.rmse_y_m,
                    rmse_heading_rad: e.rmse_heading_rad,
                    max_position_error_m: e.max_position_error_m,
                    nees_mean: e.nees_mean,
                    nis_mean: e.nis_mean,
                    updates: e.updates,
                    gated: e.gated,
                    replans: outcome.replans,
                });
                record.nees_series = outcome.nees_series;
            }
            Err(message) => record.error = Some(message),
        }
        record
    }
}

/// The `--set` values of setting `setting`, key -> value (numbers stay numbers).
pub fn settings_of(plan: &SweepPlan, setting: usize) -> serde_json::Map<String, serde_json::Value> {
    let mut settings = serde_json::Map::new();
    if let Some(setting) = plan.settings.get(setting) {
        for (key, value) in plan.keys.iter().zip(&setting.values) {
            let json = serde_json::to_value(&value.value)
                .unwrap_or_else(|_| serde_json::Value::String(value.text.clone()));
            settings.insert(key.clone(), json);
        }
    }
    settings
}

/// `sweep.csv`: [`csv_header`], then [`csv_line`] per record, in the order given (the shell
/// gives them in run order).
pub fn csv(plan: &SweepPlan, records: &[RunRecord]) -> String {
    let mut out = csv_header(plan);
    for record in records {
        out.push_str(&csv_line(plan, record));
    }
    out
}

/// The header of `sweep.csv`: the `--set` keys, `seed`, `completed`, `end_reason`,
/// [`METRIC_COLUMNS`], `error`.
pub fn csv_header(plan: &SweepPlan) -> String {
    let mut header: Vec<String> = plan.keys.clone();
    header.extend(
        ["seed", "completed", "end_reason"]
            .iter()
            .chain(METRIC_COLUMNS.iter())
            .chain(["error"].iter())
            .map(|s| (*s).to_owned()),
    );
    line(&header)
}

/// One line of `sweep.csv` (empty cells where a failed run has no value; cells with a
/// comma, quote or newline quoted).
pub fn csv_line(plan: &SweepPlan, record: &RunRecord) -> String {
    let mut cells: Vec<String> = match plan.settings.get(record.setting) {
        Some(setting) => setting.values.iter().map(|v| v.text.clone()).collect(),
        None => vec![String::new(); plan.keys.len()],
    };
    cells.push(record.seed.to_string());
    cells.push(record.completed.to_string());
    cells.push(
        record
            .end_reason
            .and_then(|r| serde_json::to_value(r).ok())
            .and_then(|v| v.as_str().map(str::to_owned))
            .unwrap_or_default(),
    );
    match &record.metrics {
        Some(m) => cells.extend(m.values().iter().map(|value| match value {
            MetricValue::Count(n) => n.to_string(),
            MetricValue::Real(x) => x.to_string(),
        })),
        None => cells.extend(METRIC_COLUMNS.iter().map(|_| String::new())),
    }
    cells.push(record.error.clone().unwrap_or_default());
    line(&cells)
}

fn line(cells: &[String]) -> String {
    let quoted: Vec<String> = cells
        .iter()
        .map(|cell| {
            if cell.contains([',', '"', '\n', '\r']) {
                format!("\"{}\"", cell.replace('"', "\"\""))
            } else {
                cell.clone()
            }
        })
        .collect();
    format!("{}\n", quoted.join(","))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_plans::seed_plan;

    #[test]
    fn a_failed_run_is_a_row_with_its_error_and_empty_metrics() {
        let plan = seed_plan(&["controller.gain=1,4"], "0..2").expect("plan");
        let runs = plan.runs();
        let record = RunRecord::new(
            &plan,
            &runs[3],
            Err("panicked: boom, \"quoted\"".to_owned()),
            0.5,
        );
        assert!(!record.completed);
        assert_eq!(record.seed, 1);
        assert_eq!(record.settings["controller.gain"], serde_json::json!(4));
        let text = csv(&plan, std::slice::from_ref(&record));
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines.len(), 2);
        assert_eq!(
            lines[0],
            "controller.gain,seed,completed,end_reason,waypoints_reached,sim_time_s,cte_rms_m,\
             cte_max_m,control_effort,rmse_x_m,rmse_y_m,rmse_heading_rad,max_position_error_m,\
             nees_mean,nis_mean,updates,gated,replans,error"
        );
        assert_eq!(
            lines[1],
            "4,1,false,,,,,,,,,,,,,,,,\"panicked: boom, \"\"quoted\"\"\""
        );
        let json = serde_json::to_value(&record).expect("json");
        assert_eq!(json["error"], "panicked: boom, \"quoted\"");
        assert!(json["metrics"].is_null());
        assert!(json.get("nees_series").is_none());
    }
}
