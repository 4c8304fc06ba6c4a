//! What `bikeloop tune` prints: the JSON document ([`TuneOutput`]) and its table, the
//! before/after figures, the innovation-based estimate, the note on what `--write` wrote,
//! and the `[estimator]` section as TOML and as replay flags.

use estimator::{
    EstimatorConfig, InnovationEstimate, NoiseSource, NoiseSources, PerLandmark, ResolvedNoise,
    TuneReport,
};
use serde::Serialize;

/// What `bikeloop tune --format json` prints.
#[derive(Debug, Serialize)]
pub(super) struct TuneOutput {
    /// The base scenario.
    pub(super) scenario: String,
    pub(super) holdout: f64,
    pub(super) datasets: Vec<DatasetOutput>,
}

/// One dataset's result.
#[derive(Debug, Serialize)]
pub(super) struct DatasetOutput {
    pub(super) file: String,
    /// `truth` (`estimator::tune`) or `innovations` (covariance matching, no truth).
    pub(super) method: &'static str,
    /// The "before" noise and where each value came from.
    pub(super) baseline: ResolvedNoise,
    pub(super) baseline_sources: NoiseSources,
    /// The file has noise variables, which `bikeloop replay` prefers to the built-in
    /// scenario's (not to a `--scenario` file's).
    pub(super) dataset_carries_noise: bool,
    /// Each tuned value beyond its physical bound (`estimator::TuneReport::model_errors`).
    pub(super) model_errors: Vec<String>,
    pub(super) report: Option<TuneReport>,
    pub(super) innovations: Option<InnovationEstimate>,
    pub(super) caveats: Vec<&'static str>,
    /// The tuned `[estimator]` section, per landmark of the dataset.
    pub(super) estimator: EstimatorConfig,
    pub(super) written: Option<Written>,
}

/// The section `--write` writes.
#[derive(Debug, Serialize)]
pub(super) struct Written {
    /// The file, once written.
    pub(super) file: Option<String>,
    /// `r_var` and `b_var` per landmark (else one value each: the world and the dataset
    /// have different landmarks).
    pub(super) per_landmark: bool,
    pub(super) estimator: EstimatorConfig,
    /// The model errors, written into the file's header too.
    pub(super) model_errors: Vec<String>,
}

impl TuneOutput {
    pub(super) fn table(&self) -> String {
        use std::fmt::Write as _;
        let mut out = String::new();
        for (index, d) in self.datasets.iter().enumerate() {
            if index > 0 {
                out.push('\n');
            }
            let _ = writeln!(out, "== {} ({})", d.file, method_name(d.method));
            let s = &d.baseline_sources;
            let _ = writeln!(
                out,
                "baseline (before): v_var {:e} (from {}), om_var {:e} (from {}), r_var from {}, \
                 b_var from {}; scenario {}",
                d.baseline.v_var,
                source_name(s.v_var),
                d.baseline.om_var,
                source_name(s.om_var),
                source_name(s.r_var),
                source_name(s.b_var),
                self.scenario
            );
            if let Some(report) = &d.report {
                out.push_str(&report.table());
            }
            if let Some(estimate) = &d.innovations {
                innovation_table(&mut out, d, estimate, self.holdout);
            }
            out.push('\n');
            let _ = writeln!(out, "# tuned [estimator] section for {}", d.file);
            match section_toml(&d.estimator) {
                Ok(text) => out.push_str(&text),
                Err(err) => {
                    let _ = writeln!(out, "# (cannot print it as TOML: {err})");
                }
            }
            if d.dataset_carries_noise {
                let _ = writeln!(
                    out,
                    "# {} carries its own noise variables: `bikeloop replay` uses them unless a \
                     --scenario FILE (or flags) say otherwise; with this section written to a \
                     file (--write), `bikeloop replay {} --scenario FILE` uses the tuned noise, \
                     or with flags:\n#   bikeloop replay {} {}",
                    d.file,
                    d.file,
                    d.file,
                    replay_flags(&d.estimator)
                );
            }
            if let Some(written) = &d.written {
                written_note(&mut out, d, written);
            }
        }
        out
    }
}

fn innovation_table(
    out: &mut String,
    d: &DatasetOutput,
    estimate: &InnovationEstimate,
    holdout: f64,
) {
    use std::fmt::Write as _;
    let _ = writeln!(
        out,
        "no valid truth: R by covariance matching of the innovations ({} passes, Q kept), \
         mean NIS of the last pass {} (2 if consistent){}",
        estimate.passes,
        estimate
            .nis_mean
            .map_or_else(|| "n/a".to_owned(), |v| format!("{v:.3}")),
        if holdout > 0.0 {
            "; --holdout does not apply (nothing to score against)"
        } else {
            ""
        }
    );
    let _ = writeln!(
        out,
        "landmark   obs  sigma_r before  sigma_r after  sigma_b before  sigma_b after"
    );
    for l in &estimate.landmarks {
        let j = l.landmark - 1;
        let _ = writeln!(
            out,
            "{:>8} {:>5}  {:>12.4} m {:>12.4} m {:>11.5} rad {:>10.5} rad{}",
            l.landmark,
            l.observations,
            d.baseline.r_var.get(j).copied().unwrap_or(f64::NAN).sqrt(),
            l.range_var_m2.sqrt(),
            d.baseline.b_var.get(j).copied().unwrap_or(f64::NAN).sqrt(),
            l.bearing_var_rad2.sqrt(),
            if l.clamped {
                "  clamped (unreliable)"
            } else {
                ""
            }
        );
    }
    let _ = writeln!(
        out,
        "caveats of this estimate (no truth to check it against):"
    );
    for caveat in &d.caveats {
        let _ = writeln!(out, "  - {caveat}");
    }
}

fn written_note(out: &mut String, d: &DatasetOutput, written: &Written) {
    use std::fmt::Write as _;
    let wrote = written.file.as_deref().map_or_else(
        || "not written (see the error)".to_owned(),
        |file| format!("wrote {file}"),
    );
    if written.per_landmark {
        let _ = writeln!(out, "# {wrote}: the base scenario with this section");
        return;
    }
    let value = |list: &PerLandmark| match list {
        PerLandmark::All(v) => format!("{v:e}"),
        PerLandmark::Each(values) => format!("{values:?}"),
    };
    let _ = writeln!(
        out,
        "# {wrote}: the base scenario with this section, r_var = {} and b_var = {} for every \
         landmark (the scenario's world and {} have different landmarks, so they were tuned \
         as one value each: the \"after\" row is this file's)",
        value(&written.estimator.r_var),
        value(&written.estimator.b_var),
        d.file
    );
}

/// The `[estimator]` section as TOML.
fn section_toml(estimator: &EstimatorConfig) -> Result<String, toml::ser::Error> {
    #[derive(Serialize)]
    struct Section<'a> {
        estimator: &'a EstimatorConfig,
    }
    toml::to_string(&Section { estimator })
}

/// `--v-var .. --om-var .. --r-var .. --b-var ..` of `section`.
fn replay_flags(section: &EstimatorConfig) -> String {
    let list = |list: &PerLandmark| match list {
        PerLandmark::All(v) => format!("{v:e}"),
        PerLandmark::Each(values) => values
            .iter()
            .map(|v| format!("{v:e}"))
            .collect::<Vec<_>>()
            .join(","),
    };
    format!(
        "--v-var {:e} --om-var {:e} --r-var {} --b-var {}",
        section.v_var,
        section.om_var,
        list(&section.r_var),
        list(&section.b_var)
    )
}

fn method_name(method: &str) -> &'static str {
    match method {
        "truth" => "noise identified against the truth",
        _ => "no truth: innovation-based estimate",
    }
}

fn source_name(source: NoiseSource) -> &'static str {
    match source {
        NoiseSource::Flag => "flag",
        NoiseSource::Dataset => "dataset",
        NoiseSource::Scenario => "scenario",
    }
}
