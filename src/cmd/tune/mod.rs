//! `bikeloop tune FILE.mat [MORE.mat...]`: the noise of the EKF identified from recorded
//! data by the estimator's tune engine (`estimator::tune`), printed as a before/after
//! table and an `[estimator]` section, and optionally written into a scenario file.
//!
//! Glue only, as every command: the flags are checked first (`--jobs`, `--holdout`, `--write`,
//! `--recording`), then the scenario and every dataset are loaded (a bad one stops the
//! command, exit 2, before any tuning), then each dataset is tuned on its own. The engine tunes one dataset, so
//! several files are several reports, not one pooled estimate. A dataset with truth goes
//! to `estimator::tune`; one without truth to `estimator::estimate_from_innovations`
//! (covariance matching of R, Q kept), whose caveats are printed with it.
//!
//! The baseline ("before") is what `bikeloop replay` would use without flags: the
//! dataset's own variables, else the scenario's `[estimator]` section
//! (`ResolvedNoise::resolve`). What this module adds is only the fit of per-landmark lists
//! to a landmark count they were not written for (the seed lists 6 landmarks, MRCLAM has
//! 15): the baseline takes such a list's mean, and `--write` writes one value per channel
//! when the scenario's world and the dataset have different landmarks, so that the file
//! passes `bikeloop check` and `run` and still replays the dataset.

use std::io::{IsTerminal, Write};
use std::path::Path;
use std::process::ExitCode;
use std::time::Duration;

use anyhow::{Context, bail};
use estimator::{
    Dataset, EstimatorConfig, NoiseOverrides, NoiseSources, PerLandmark, ReplayConfig,
    ReplayReport, ResolvedNoise, TuneOptions, estimate_from_innovations, tune_with,
};
use runtime::preflight::{RunMode, preflight};
use runtime::scenario::{Scenario, Source};

use crate::cli::{Format, TuneArgs};
use crate::exit::Internal;
use crate::output::print_stdout;

mod parallel;
mod report;

use parallel::in_parallel;
use report::{DatasetOutput, TuneOutput, Written};

/// Covariance-matching passes for a dataset without truth (the engine's doc: 3 is plenty).
const INNOVATION_PASSES: usize = 3;

/// The spinner appears only when one tuning takes longer than this.
const PROGRESS_DELAY: Duration = Duration::from_secs(1);

/// What the innovation-based estimate cannot do (`estimator::tune`, "Without truth").
const INNOVATION_CAVEATS: [&str; 5] = [
    "it is only as good as Q and the filter's predicted covariance: an overconfident filter \
     overstates R, an underconfident one understates it",
    "it cannot separate Q from R: Q is kept as the baseline's, and a wrong Q ends up in R",
    "linearisation error and measurement biases end up in R",
    "it runs without a gate (a gate would truncate the innovations it matches), so outliers \
     are only resisted by the robust (1.4826 MAD) spread",
    "a landmark whose subtraction went below 1 % of its innovation variance is clamped there \
     and flagged: its estimate is unreliable",
];

/// What `--write` saves: `tuned` fitted to the scenario's world (per-landmark lists
/// weighted by each landmark's `observations`).
fn written_section(
    tuned: &EstimatorConfig,
    scenario: &Scenario,
    dataset: &Dataset,
    observations: impl Iterator<Item = usize>,
) -> Written {
    let weights: Vec<f64> = observations.map(|n| n as f64).collect();
    let estimator = fit_to_world(tuned, same_landmarks(scenario, dataset), &weights);
    Written {
        file: None,
        per_landmark: matches!(estimator.r_var, PerLandmark::Each(_)),
        estimator,
        model_errors: Vec::new(),
    }
}

/// The engine's scored part: the held-out samples, or all when none are.
fn scored_part(report: &estimator::TuneReport, dataset: &Dataset) -> std::ops::Range<usize> {
    let n = dataset.n_samples();
    if report.tune_samples < n {
        report.tune_samples..n
    } else {
        0..n
    }
}

/// The samples `part` of `dataset`, replayed with the filter `filter` (its noise
/// included) as the tune's scoring does.
fn replay_part(
    dataset: &Dataset,
    part: std::ops::Range<usize>,
    filter: &EstimatorConfig,
    max_range_m: Option<f64>,
) -> Option<(Dataset, ReplayReport)> {
    let samples = dataset.samples(part)?;
    let config = ReplayConfig {
        filter: filter.clone(),
        max_range_m,
        initial_pose: None,
    };
    let report = estimator::replay(&samples, &config).ok()?;
    Some((samples, report))
}

/// `--recording`: the scored part with the tuned filter, beside the baseline's
/// (`record::record_tune`).
fn record_before_after(
    file: &Path,
    dataset_path: &Path,
    dataset: &Dataset,
    part: std::ops::Range<usize>,
    (baseline, tuned): (&EstimatorConfig, &EstimatorConfig),
    max_range_m: Option<f64>,
) -> anyhow::Result<()> {
    let replayed = |filter| {
        replay_part(dataset, part.clone(), filter, max_range_m)
            .context("the scored part could not be replayed for the recording")
    };
    let (samples, before) = replayed(baseline)?;
    let (_, after) = replayed(tuned)?;
    if let Some(dir) = file.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir)
            .with_context(|| format!("cannot create the folder {}", dir.display()))?;
    }
    let stem = dataset_path
        .file_stem()
        .map_or_else(String::new, |s| s.to_string_lossy().into_owned());
    let target = record::Target {
        file: Some(file.to_path_buf()),
        connect: None,
    };
    let rec = record::open(
        &target,
        &format!("bikeloop-tune-{stem}"),
        record::Role::Tune,
    )?;
    record::record_tune(&rec, &samples, &before, &after)?;
    record::close(rec)
}

/// Runs `bikeloop tune`.
pub fn run(args: &TuneArgs) -> anyhow::Result<ExitCode> {
    // Flags first, so that a typo costs no loading and no tuning.
    if args.jobs == Some(0) {
        bail!("--jobs must be >= 1 (got 0)");
    }
    if let Some(max_range) = args.max_range
        && !(max_range.is_finite() && max_range > 0.0)
    {
        bail!("--max-range must be a finite distance > 0 in metres (got {max_range})");
    }
    if !(0.0..1.0).contains(&args.holdout) {
        bail!(
            "--holdout must be a fraction in [0, 1): the share of each dataset, at its end, \
             scored but not tuned on (got {})",
            args.holdout
        );
    }
    if let Some(path) = &args.recording {
        if args.datasets.len() > 1 {
            bail!(
                "--recording takes one dataset ({} given): run `bikeloop tune FILE --recording \
                 FILE.rrd` once per dataset",
                args.datasets.len()
            );
        }
        if path.exists() {
            bail!(
                "--recording {}: the file exists; refusing to overwrite it (choose another name)",
                path.display()
            );
        }
    }
    if let Some(path) = &args.write {
        if args.datasets.len() > 1 {
            bail!(
                "--write takes one dataset ({} given): each dataset is tuned on its own, so \
                 run `bikeloop tune FILE --write SCENARIO` once per dataset",
                args.datasets.len()
            );
        }
        if !args.force && path.exists() {
            bail!(
                "--write {}: the file exists; refusing to overwrite it (add --force, or choose \
                 another file)",
                path.display()
            );
        }
    }
    let (scenario, scenario_source) = Scenario::load_or_seed(args.scenario.as_deref())?;
    let datasets = args
        .datasets
        .iter()
        .map(|path| {
            Dataset::load(&[path])
                .with_context(|| format!("loading the dataset {}", path.display()))
        })
        .collect::<anyhow::Result<Vec<Dataset>>>()?;

    let mut outputs = Vec::with_capacity(datasets.len());
    for (index, (path, dataset)) in args.datasets.iter().zip(&datasets).enumerate() {
        let label = format!(
            "tuning {} ({} of {})",
            path.display(),
            index + 1,
            datasets.len()
        );
        let output = with_progress(&label, || {
            tune_one(args, path, dataset, &scenario, &scenario_source)
        })
        .with_context(|| format!("tuning {}", path.display()))?;
        outputs.push(output);
    }

    // A refused write still prints the report (the tuning is not thrown away),
    // then fails the command.
    let mut write_result = Ok(());
    if let (Some(path), [output]) = (&args.write, outputs.as_mut_slice()) {
        write_result = match output.written.as_mut() {
            Some(written) => write_scenario(path, args, &scenario, &scenario_source, written)
                .map(|()| written.file = Some(path.display().to_string())),
            None => Err(Internal("the scenario to write was not prepared".to_owned()).into()),
        };
    }

    let output = TuneOutput {
        scenario: scenario_source.to_string(),
        holdout: args.holdout,
        datasets: outputs,
    };
    match args.format {
        Format::Json => print_stdout(&(serde_json::to_string_pretty(&output)? + "\n"))?,
        Format::Table => print_stdout(&output.table())?,
    }
    write_result?;
    Ok(ExitCode::SUCCESS)
}

/// Tunes one dataset: the engine's report with truth, the innovation estimate without.
fn tune_one(
    args: &TuneArgs,
    path: &Path,
    dataset: &Dataset,
    scenario: &Scenario,
    scenario_source: &Source,
) -> anyhow::Result<DatasetOutput> {
    let base = &scenario.estimator;
    let (baseline, baseline_sources) = baseline_noise(base, dataset, path, scenario_source)?;
    // The filter of every replay: the scenario's, with the dataset's lidar offset, as
    // `bikeloop replay` builds it.
    let filter = EstimatorConfig {
        lidar_offset_m: dataset.lidar_offset_m().unwrap_or(base.lidar_offset_m),
        ..base.clone()
    };
    let file = path.display().to_string();
    if dataset.has_valid_truth() {
        // One value per channel when the written scenario's world has other landmarks: then
        // the engine tunes and scores exactly what is written.
        let options = TuneOptions {
            holdout_fraction: args.holdout,
            max_range_m: args.max_range,
            pool_landmarks: !same_landmarks(scenario, dataset),
            ..TuneOptions::from_config(baseline.clone(), &filter)
        };
        let jobs = args.jobs.unwrap_or_else(|| {
            std::thread::available_parallelism().map_or(1, std::num::NonZero::get)
        });
        let report = tune_with(dataset, &options, &|count, job| {
            in_parallel(count, jobs, job)
        })?;
        if let Some(file) = &args.recording {
            record_before_after(
                file,
                path,
                dataset,
                scored_part(&report, dataset),
                (&baseline.apply(&filter), &report.estimator_config(&filter)),
                args.max_range,
            )?;
        }
        let model_errors = report.model_errors();
        for error in &model_errors {
            eprintln!("warning: {}: {error}", path.display());
        }
        let tuned = report.estimator_config(base);
        let written = args.write.as_ref().map(|_| {
            let observations = report.landmarks.iter().map(|l| l.observations);
            Written {
                model_errors: model_errors.clone(),
                ..written_section(&tuned, scenario, dataset, observations)
            }
        });
        Ok(DatasetOutput {
            file,
            method: "truth",
            baseline,
            baseline_sources,
            dataset_carries_noise: carries_noise(dataset),
            model_errors,
            report: Some(report),
            innovations: None,
            caveats: Vec::new(),
            estimator: tuned,
            written,
        })
    } else {
        let config = ReplayConfig {
            initial_pose: Some(scenario.mission.start.to_pose()),
            max_range_m: args.max_range,
            ..ReplayConfig::new(&filter, &baseline)
        };
        let estimate = estimate_from_innovations(dataset, &config, INNOVATION_PASSES)?;
        let tuned = EstimatorConfig {
            r_var: PerLandmark::Each(estimate.landmarks.iter().map(|l| l.range_var_m2).collect()),
            b_var: PerLandmark::Each(
                estimate
                    .landmarks
                    .iter()
                    .map(|l| l.bearing_var_rad2)
                    .collect(),
            ),
            ..base.clone()
        };
        let written = args.write.as_ref().map(|_| {
            let observations = estimate.landmarks.iter().map(|l| l.observations);
            written_section(&tuned, scenario, dataset, observations)
        });
        Ok(DatasetOutput {
            file,
            method: "innovations",
            baseline,
            baseline_sources,
            dataset_carries_noise: carries_noise(dataset),
            model_errors: Vec::new(),
            report: None,
            innovations: Some(estimate),
            caveats: INNOVATION_CAVEATS.to_vec(),
            estimator: tuned,
            written,
        })
    }
}

/// The "before" noise: `bikeloop replay`'s precedence without flags (the dataset's
/// variables, then the scenario's section), with a scenario list of the wrong length
/// replaced by its mean (a note says so for the built-in scenario, a warning for a file).
fn baseline_noise(
    base: &EstimatorConfig,
    dataset: &Dataset,
    path: &Path,
    scenario_source: &Source,
) -> anyhow::Result<(ResolvedNoise, NoiseSources)> {
    let n_landmarks = dataset.n_landmarks();
    let mut section = base.clone();
    for (name, list, from_dataset) in [
        ("r_var", &mut section.r_var, dataset.noise().r_var.is_some()),
        ("b_var", &mut section.b_var, dataset.noise().b_var.is_some()),
    ] {
        if let PerLandmark::Each(values) = list
            && values.len() != n_landmarks
            && !values.is_empty()
        {
            let mean = values.iter().sum::<f64>() / values.len() as f64;
            if !from_dataset {
                // The built-in seed world has its own six landmarks: expected, so a note; a
                // scenario file written for this dataset should have matched it.
                let level = match scenario_source {
                    Source::BuiltIn => "note",
                    Source::File(_) => "warning",
                };
                eprintln!(
                    "{level}: estimator.{name} of {scenario_source} lists {} landmarks but {} \
                     has {n_landmarks}: the baseline uses their mean {mean:.4e} for every landmark",
                    values.len(),
                    path.display()
                );
            }
            *list = PerLandmark::All(mean);
        }
    }
    ResolvedNoise::resolve(
        &NoiseOverrides::default(),
        dataset.noise(),
        &section,
        matches!(scenario_source, Source::File(_)),
        n_landmarks,
    )
    .with_context(|| {
        format!(
            "choosing the baseline noise for {n_landmarks} landmarks (from the dataset's \
             v_var/om_var/r_var/b_var variables, else the [estimator] section of {scenario_source})"
        )
    })
}

/// Whether the scenario's world has the dataset's landmarks: as many, each within 1 mm of
/// the dataset's (a `bikeloop run` log has exactly the world's).
fn same_landmarks(scenario: &Scenario, dataset: &Dataset) -> bool {
    let world = &scenario.sim.landmarks;
    world.len() == dataset.n_landmarks()
        && world
            .iter()
            .zip(dataset.landmarks())
            .all(|(post, point)| (post.x - point.x).hypot(post.y - point.y) <= 1e-3)
}

/// `tuned` with `r_var` and `b_var` for a scenario whose world has the dataset's landmarks
/// (`same_landmarks`: the lists as they are) or other ones (one value each, the
/// `weights`-weighted mean over the dataset's landmarks, observations as weights; a plain
/// mean when there are none): a list indexes the world's posts in `bikeloop run`.
fn fit_to_world(tuned: &EstimatorConfig, same_landmarks: bool, weights: &[f64]) -> EstimatorConfig {
    let pooled = |list: &PerLandmark| match list {
        // Tuned as one value (the engine pools for another world): exactly that value.
        PerLandmark::Each(values)
            if !same_landmarks && values.windows(2).all(|pair| pair[0] == pair[1]) =>
        {
            PerLandmark::All(values.first().copied().unwrap_or(f64::NAN))
        }
        PerLandmark::Each(values) if !same_landmarks => {
            let total: f64 = weights.iter().sum();
            let mean = if total > 0.0 && weights.len() == values.len() {
                values.iter().zip(weights).map(|(v, w)| v * w).sum::<f64>() / total
            } else {
                values.iter().sum::<f64>() / values.len().max(1) as f64
            };
            PerLandmark::All(mean)
        }
        other => other.clone(),
    };
    EstimatorConfig {
        r_var: pooled(&tuned.r_var),
        b_var: pooled(&tuned.b_var),
        ..tuned.clone()
    }
}

fn carries_noise(dataset: &Dataset) -> bool {
    let noise = dataset.noise();
    noise.v_var.is_some()
        || noise.om_var.is_some()
        || noise.r_var.is_some()
        || noise.b_var.is_some()
}

/// Writes `scenario` with the tuned section to `path`, after checking that the text reads
/// back as the scenario meant and passes the checks of `bikeloop check` and `run`.
fn write_scenario(
    path: &Path,
    args: &TuneArgs,
    scenario: &Scenario,
    scenario_source: &Source,
    written: &Written,
) -> anyhow::Result<()> {
    let tuned = Scenario {
        estimator: written.estimator.clone(),
        ..scenario.clone()
    };
    let body = toml::to_string(&tuned)
        .map_err(|err| Internal(format!("cannot write the scenario as TOML: {err}")))?;
    let datasets: Vec<String> = args
        .datasets
        .iter()
        .map(|p| p.display().to_string())
        .collect();
    let max_range = args
        .max_range
        .map_or_else(String::new, |m| format!(" --max-range {m}"));
    let model_errors: String = written
        .model_errors
        .iter()
        .map(|error| format!("# {error}\n"))
        .collect();
    let text = format!(
        "# Written by `bikeloop tune {} --holdout {}{max_range}`: {scenario_source} with the \
         tuned [estimator] section.\n# Check it with `bikeloop check FILE`; replay with \
         `bikeloop replay DATA --scenario FILE{max_range}` (its noise wins over the \
         dataset's variables).\n{model_errors}\n{body}",
        datasets.join(" "),
        args.holdout
    );
    let target = Source::File(path.to_path_buf());
    let read_back = Scenario::from_toml(&text, &target)
        .map_err(|err| Internal(format!("the scenario written does not read back: {err}")))?;
    if read_back != tuned {
        return Err(
            Internal("the scenario written does not read back as it was meant".to_owned()).into(),
        );
    }
    preflight(&read_back, RunMode::MultiProcess).with_context(|| {
        format!(
            "the tuned scenario would not pass `bikeloop check` (base: {scenario_source}); \
             nothing was written to {}",
            path.display()
        )
    })?;
    let mut options = std::fs::OpenOptions::new();
    options.write(true);
    if args.force {
        options.create(true).truncate(true);
    } else {
        // Checked before the tuning too; `create_new` closes the gap since then.
        options.create_new(true);
    }
    let mut file = match options.open(path) {
        Ok(file) => file,
        Err(err) if err.kind() == std::io::ErrorKind::AlreadyExists => bail!(
            "--write {}: the file exists; refusing to overwrite it (add --force)",
            path.display()
        ),
        Err(err) => bail!("--write {}: cannot create the file: {err}", path.display()),
    };
    file.write_all(text.as_bytes())
        .and_then(|()| file.flush())
        .map_err(|err| Internal(format!("writing {}: {err}", path.display())))?;
    Ok(())
}

/// Runs `work`, with a spinner on stderr when it takes longer than [`PROGRESS_DELAY`] and
/// stderr is a terminal (never in a pipe or a log).
fn with_progress<T>(label: &str, work: impl FnOnce() -> T) -> T {
    if !std::io::stderr().is_terminal() {
        return work();
    }
    let (done, finished) = std::sync::mpsc::channel::<()>();
    let label = label.to_owned();
    let spinner = std::thread::spawn(move || {
        use std::sync::mpsc::RecvTimeoutError;
        if finished.recv_timeout(PROGRESS_DELAY) != Err(RecvTimeoutError::Timeout) {
            return;
        }
        let bar = indicatif::ProgressBar::new_spinner().with_elapsed(PROGRESS_DELAY);
        bar.set_style(
            indicatif::ProgressStyle::with_template("{spinner} {msg} [{elapsed}]")
                .unwrap_or_else(|_| indicatif::ProgressStyle::default_spinner()),
        );
        bar.set_message(label);
        bar.enable_steady_tick(Duration::from_millis(120));
        let _ = finished.recv();
        bar.finish_and_clear();
    });
    let result = work();
    drop(done);
    let _ = spinner.join();
    result
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fit_to_world_keeps_lists_of_the_same_landmarks_and_pools_the_others() {
        let tuned = EstimatorConfig {
            r_var: PerLandmark::Each(vec![1.0, 3.0]),
            b_var: PerLandmark::All(0.5),
            ..EstimatorConfig::default()
        };
        let same = fit_to_world(&tuned, true, &[1.0, 1.0]);
        assert_eq!(same.r_var, PerLandmark::Each(vec![1.0, 3.0]));
        let pooled = fit_to_world(&tuned, false, &[3.0, 1.0]);
        assert_eq!(pooled.r_var, PerLandmark::All(1.5));
        assert_eq!(pooled.b_var, PerLandmark::All(0.5));
        assert_eq!(ResolvedNoise::of(&pooled, 3).r_var, vec![1.5; 3]);
    }
}
