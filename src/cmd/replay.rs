//! `bikeloop replay FILE.mat...`: the EKF over recorded datasets, scored against the truth.
//!
//! Two stages, as every command: the raw flags become a validated [`estimator::ReplayConfig`]
//! (noise by precedence flags > a named scenario > the file > the built-in scenario; the
//! scenario's filter with the gate flag; the initial pose) before the replay runs. The
//! replay is the estimator of `bikeloop run` ([`estimator::Localiser`]), divergence
//! monitor and re-initialisation included.

use std::io::Write;
use std::process::ExitCode;
use std::time::Instant;

use anyhow::{Context, bail};
use estimator::{
    Dataset, EstimatorConfig, Gate, NoiseOverrides, NoiseSource, NoiseSources, PerLandmark,
    ReplayConfig, ReplayReport, ResolvedNoise,
};
use geometry::Pose;
use serde::Serialize;

use crate::cli::{Format, ReplayArgs};
use crate::exit::Internal;
use crate::output::print_stdout;
use runtime::scenario::Scenario;

/// Runs `bikeloop replay`.
pub fn run(args: &ReplayArgs) -> anyhow::Result<ExitCode> {
    let (scenario, scenario_source) = Scenario::load_or_seed(args.scenario.as_deref())?;
    let dataset = Dataset::load(&args.datasets).context("loading the dataset")?;
    let (config, sources) = resolve_config(args, &scenario, &dataset)
        .with_context(|| format!("configuring the replay (scenario: {scenario_source})"))?;

    // Where the recording goes, and the output file, before the replay, so that a bad or
    // taken path fails fast.
    let recording_file = recording_path(args)?;
    if let Some(url) = &args.connect {
        record::check_viewer_answers(url).with_context(|| format!("--connect {url}"))?;
    }
    let estimates_file = args
        .out
        .as_ref()
        .map(|path| {
            std::fs::File::create(path)
                .with_context(|| format!("cannot create the --out file {}", path.display()))
        })
        .transpose()?;

    let started = Instant::now();
    let report = estimator::replay(&dataset, &config).context("replaying the dataset")?;
    let wall_time_s = started.elapsed().as_secs_f64();
    if report.invalid_predictions > 0 || report.rejected_invalid > 0 {
        eprintln!(
            "warning: the EKF refused {} prediction(s) and {} measurement(s) with non-finite or \
             degenerate values; they did not change the estimate (see rejected_invalid_per_landmark)",
            report.invalid_predictions, report.rejected_invalid
        );
    }

    let recording = record_replay(args, recording_file, &dataset, &report)?;
    if let (Some(file), Some(path)) = (estimates_file, &args.out) {
        write_estimates_csv(file, &report)
            .map_err(|err| Internal(format!("writing estimates to {}: {err}", path.display())))?;
    }
    let output = ReplayOutput {
        report: &report,
        noise_sources: sources,
        lidar_offset_m: config.filter.lidar_offset_m,
        max_range_m: config.max_range_m,
        datasets: args
            .datasets
            .iter()
            .map(|p| p.display().to_string())
            .collect(),
        wall_time_s,
        recording: recording.map(|p| p.display().to_string()),
    };
    match args.format {
        Format::Json => print_stdout(&(serde_json::to_string_pretty(&output)? + "\n"))?,
        Format::Table => print_stdout(&output.table())?,
    }
    Ok(ExitCode::SUCCESS)
}

/// The recording's file: none with `--no-record`; `--recording FILE` if it does not exist
/// yet (a taken file is refused: no replay overwrites another's); else a fresh
/// `runs/replay-<first dataset's name>/<n>/recording.rrd`, numbered like a run's folder.
fn recording_path(args: &ReplayArgs) -> anyhow::Result<Option<std::path::PathBuf>> {
    if args.no_record {
        return Ok(None);
    }
    if let Some(path) = &args.recording {
        if path.exists() {
            bail!(
                "--recording {}: the file exists; refusing to overwrite it (choose another name, \
                 or leave out --recording for a fresh runs/replay-<dataset>/<n>/)",
                path.display()
            );
        }
        return Ok(Some(path.clone()));
    }
    let stem = args.datasets[0].file_stem().map_or_else(
        || "dataset".to_owned(),
        |s| s.to_string_lossy().into_owned(),
    );
    let folder = crate::output::run_folder(None, &format!("replay-{stem}"), false)?;
    Ok(Some(folder.join("recording.rrd")))
}

/// Writes (or streams) the replay's recording into `file` (and/or the viewer of
/// `--connect`); the file written, if any.
fn record_replay(
    args: &ReplayArgs,
    file: Option<std::path::PathBuf>,
    dataset: &Dataset,
    report: &ReplayReport,
) -> anyhow::Result<Option<std::path::PathBuf>> {
    let target = record::Target {
        file: file.clone(),
        connect: args.connect.clone(),
    };
    if target.is_off() {
        return Ok(None);
    }
    if let Some(dir) = file
        .as_ref()
        .and_then(|f| f.parent())
        .filter(|d| !d.as_os_str().is_empty())
    {
        std::fs::create_dir_all(dir)
            .with_context(|| format!("cannot create the folder {}", dir.display()))?;
    }
    let stem = args.datasets[0]
        .file_stem()
        .map_or_else(String::new, |s| s.to_string_lossy().into_owned());
    let rec = record::open(
        &target,
        &format!("bikeloop-replay-{stem}"),
        record::Role::Replay,
    )?;
    record::record_replay(&rec, dataset, report)?;
    record::close(rec)?;
    Ok(file)
}

/// Turns the raw flags, the scenario and the dataset into one validated replay configuration.
fn resolve_config(
    args: &ReplayArgs,
    scenario: &Scenario,
    dataset: &Dataset,
) -> anyhow::Result<(ReplayConfig, NoiseSources)> {
    let estimator_config = &scenario.estimator;
    // Flags first, so a typo in a flag is reported before anything about the data.
    let gate = match args.gate.as_deref() {
        Some(text) => parse_gate(text)?,
        None => estimator_config.gate,
    };
    if let Some(max_range) = args.max_range
        && !(max_range.is_finite() && max_range > 0.0)
    {
        bail!("--max-range must be a finite distance > 0 in metres (got {max_range})");
    }
    let initial_pose = match args.init.as_deref() {
        Some(text) => Some(parse_init(text)?),
        // The replay starts where the recorded filter started when the file says (a run's
        // log), else at the first valid true pose when there is truth.
        None if dataset.initial_estimate().is_some() || dataset.has_valid_truth() => None,
        None => Some(scenario.mission.start.to_pose()),
    };
    let overrides = NoiseOverrides {
        v_var: args.v_var,
        om_var: args.om_var,
        r_var: args
            .r_var
            .as_deref()
            .map(|s| parse_per_landmark("--r-var", s))
            .transpose()?,
        b_var: args
            .b_var
            .as_deref()
            .map(|s| parse_per_landmark("--b-var", s))
            .transpose()?,
    };
    let (noise, sources) = ResolvedNoise::resolve(
        &overrides,
        dataset.noise(),
        estimator_config,
        args.scenario.is_some(),
        dataset.n_landmarks(),
    )
    .with_context(|| {
        format!(
            "choosing the noise for {} landmarks (set it with --v-var/--om-var/--r-var/--b-var, \
             in the [estimator] section of --scenario, or with v_var/om_var/r_var/b_var variables in the dataset)",
            dataset.n_landmarks()
        )
    })?;
    let filter = EstimatorConfig {
        gate,
        lidar_offset_m: dataset
            .lidar_offset_m()
            .unwrap_or(estimator_config.lidar_offset_m),
        ..estimator_config.clone()
    };
    let config = ReplayConfig {
        initial_pose,
        max_range_m: args.max_range,
        ..ReplayConfig::new(&filter, &noise)
    };
    Ok((config, sources))
}

fn parse_per_landmark(flag: &str, text: &str) -> anyhow::Result<PerLandmark> {
    let values = text
        .split(',')
        .map(|part| {
            let part = part.trim();
            part.parse::<f64>()
                .ok()
                .filter(|v| v.is_finite() && *v > 0.0)
                .with_context(|| {
                    format!("{flag}: {part:?} is not a variance (a finite number > 0)")
                })
        })
        .collect::<anyhow::Result<Vec<f64>>>()?;
    Ok(match values.as_slice() {
        [single] => PerLandmark::All(*single),
        _ => PerLandmark::Each(values),
    })
}

fn parse_gate(text: &str) -> anyhow::Result<Gate> {
    if text.eq_ignore_ascii_case("off") {
        return Ok(Gate::Off);
    }
    if text.eq_ignore_ascii_case("inflate") {
        return Ok(Gate::default());
    }
    match text.parse::<f64>() {
        Ok(p) if p > 0.0 && p < 1.0 => Ok(Gate::Probability(p)),
        _ => bail!(
            "--gate must be `off`, `inflate` (the default soft gate) or a hard gate's probability strictly between 0 and 1, e.g. 0.99 (got {text:?})"
        ),
    }
}

fn parse_init(text: &str) -> anyhow::Result<Pose> {
    let parts: Vec<&str> = text.split(',').map(str::trim).collect();
    let numbers: Option<Vec<f64>> = parts
        .iter()
        .map(|p| p.parse::<f64>().ok().filter(|v| v.is_finite()))
        .collect();
    match numbers.as_deref() {
        Some([x, y, heading_deg]) => Ok(Pose::from_degrees(*x, *y, *heading_deg)),
        _ => bail!(
            "--init must be three finite numbers `x,y,heading_deg` (metres, degrees), e.g. --init 0,10,0 (got {text:?})"
        ),
    }
}

fn write_estimates_csv(file: std::fs::File, report: &ReplayReport) -> std::io::Result<()> {
    let mut out = std::io::BufWriter::new(file);
    writeln!(
        out,
        "t_s,x_m,y_m,heading_rad,var_x_m2,var_y_m2,var_heading_rad2"
    )?;
    for r in &report.trajectory {
        writeln!(
            out,
            "{},{},{},{},{},{},{}",
            r.t, r.x, r.y, r.heading, r.var_x, r.var_y, r.var_heading
        )?;
    }
    out.flush()?;
    Ok(())
}

/// What `bikeloop replay --format json` prints: the estimator's report plus where the
/// settings came from.
#[derive(Debug, Serialize)]
struct ReplayOutput<'a> {
    #[serde(flatten)]
    report: &'a ReplayReport,
    noise_sources: NoiseSources,
    lidar_offset_m: f64,
    max_range_m: Option<f64>,
    datasets: Vec<String>,
    wall_time_s: f64,
    /// The Rerun recording written (`null` with --no-record).
    recording: Option<String>,
}

impl ReplayOutput<'_> {
    fn table(&self) -> String {
        use std::fmt::Write as _;
        let r = self.report;
        let mut out = String::new();
        let opt =
            |v: Option<f64>| v.map_or_else(|| "n/a (no truth)".to_owned(), |v| format!("{v:.4}"));
        let nis = r
            .nis_mean
            .map_or_else(|| "n/a (no update)".to_owned(), |v| format!("{v:.4}"));
        let _ = writeln!(out, "replay of {}", self.datasets.join(", "));
        let _ = writeln!(
            out,
            "  steps {}  updates {}  gated {}  ({:.3} s)",
            r.steps, r.updates, r.gated, self.wall_time_s
        );
        let _ = writeln!(
            out,
            "  RMSE        x {} m   y {} m   heading {} rad",
            opt(r.rmse_x_m),
            opt(r.rmse_y_m),
            opt(r.rmse_heading_rad)
        );
        let _ = writeln!(
            out,
            "  max error   x {} m   y {} m   heading {} rad",
            opt(r.max_error_x_m),
            opt(r.max_error_y_m),
            opt(r.max_error_heading_rad)
        );
        let _ = writeln!(
            out,
            "  within 3σ   x {}   y {}   heading {}",
            opt(r.within_3sigma.x),
            opt(r.within_3sigma.y),
            opt(r.within_3sigma.heading)
        );
        let _ = writeln!(
            out,
            "  NIS mean {} ({} if consistent under the gate{})   NEES mean {} (3 if consistent)",
            nis,
            opt(r.nis_verdict.map(|v| v.expected_mean)),
            r.nis_verdict
                .map_or_else(String::new, |v| format!(": {}", v.verdict)),
            opt(r.nees_mean)
        );
        if let Some(meaning) = &r.consistency {
            let _ = writeln!(out, "  {meaning}");
        }
        if r.heading_glitches > 0 {
            let _ = writeln!(
                out,
                "  {} samples of the true heading are glitches: left out of the heading figures and the NEES",
                r.heading_glitches
            );
        }
        let _ = writeln!(
            out,
            "  divergences {}  re-initialisations {}  fixes refused {}  odometry held {}",
            r.divergences, r.reinitialisations, r.fixes_refused, r.odometry_held
        );
        for event in &r.events {
            let _ = writeln!(
                out,
                "    t {:.2} s (sample {}): {}",
                event.t,
                event.sample + 1,
                event.kind.describe()
            );
        }
        let gate = r.gate;
        let _ = writeln!(
            out,
            "  noise: v_var {:e} (from {})  om_var {:e} (from {})  gate {gate}",
            r.noise.v_var,
            source_name(self.noise_sources.v_var),
            r.noise.om_var,
            source_name(self.noise_sources.om_var)
        );
        let _ = writeln!(out, "  landmark   r_var      b_var      updates  gated");
        for j in 0..r.noise.r_var.len() {
            let _ = writeln!(
                out,
                "  {:>8}   {:<10.3e} {:<10.3e} {:>7}  {:>5}",
                j + 1,
                r.noise.r_var[j],
                r.noise.b_var.get(j).copied().unwrap_or(f64::NAN),
                r.updates_per_landmark.get(j).copied().unwrap_or(0),
                r.gated_per_landmark.get(j).copied().unwrap_or(0)
            );
        }
        let _ = writeln!(
            out,
            "  (r_var from {}, b_var from {})",
            source_name(self.noise_sources.r_var),
            source_name(self.noise_sources.b_var)
        );
        out
    }
}

fn source_name(source: NoiseSource) -> &'static str {
    match source {
        NoiseSource::Flag => "flag",
        NoiseSource::Dataset => "dataset",
        NoiseSource::Scenario => "scenario",
    }
}
