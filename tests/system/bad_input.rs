//! The bad-input corpus (issue 18, "Bad input refused before anything starts").
//!
//! Each [`Case`] is one bad input: a scenario file with one key broken (in every section,
//! plus unknown keys, wrong types, TOML syntax errors, empty, binary, missing and folder
//! files), a `--fault` SPEC, a dataset for `bikeloop replay`, or a bad flag of a
//! subcommand. Every case runs the real binary in a fresh temporary folder and must:
//!
//! 1. exit with code 2 (bad input);
//! 2. name the offending key, flag or file on stderr (the case's `expect`);
//! 3. not panic (stderr has neither `panicked` nor `RUST_BACKTRACE`);
//! 4. not double the error prefix (`error: error:`);
//! 5. leave a pre-existing output folder alone: `runs/sentinel/summary.json` and the
//!    `--out` folder's `keep.txt` keep their bytes and nothing appears next to them;
//! 6. for a scenario file, get the same verdict from `bikeloop check FILE` (exit 2).
//!
//! The commands also must not leave processes behind (a refused multi-process run never
//! starts its nodes). Each group's test runs all its cases and reports every failing one
//! at the end, with its exit code and stderr.

use std::collections::BTreeMap;
use std::io::Read;
use std::os::unix::process::CommandExt;
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use estimator::{MatVariable, write_mat5};

use crate::harness::{SCHEDULER_VARIABLES, bikeloop_bin, bikeloop_in, kill_group};

/// How long one command may take: a refusal takes milliseconds, but a case the binary
/// wrongly accepts may start a real run.
const DEADLINE: Duration = Duration::from_secs(60);

/// The scenario file a case writes.
const SCENARIO: &str = "scenario.toml";
/// A valid dataset for the `replay` cases whose bad input is elsewhere.
const DATASET: &str = "data.mat";
/// The sentinel of the default output folder, and its bytes.
const RUNS_SENTINEL: &str = "runs/sentinel/summary.json";
const RUNS_SENTINEL_BYTES: &[u8] = b"{\"sentinel\": \"a previous run's summary\"}\n";
/// The sentinel of the `--out` folder, and its bytes.
const OUT_SENTINEL: &str = "out/keep.txt";
const OUT_SENTINEL_BYTES: &[u8] = b"keep me: written before the command\n";

/// One bad input and what its refusal must name.
struct Case {
    /// Unique name, for the report.
    name: &'static str,
    /// Files written into the case's folder before the command.
    files: Vec<(&'static str, Fixture)>,
    /// The command line after `bikeloop`.
    args: Vec<String>,
    /// The scenario file the command reads: `bikeloop check` must refuse it too.
    check: Option<&'static str>,
    /// What stderr must contain: the offending key, flag or file.
    expect: &'static str,
}

/// A file of a case.
enum Fixture {
    /// The built-in seed scenario (`bikeloop scenario print`) with one edit.
    Seed(Edit),
    /// Exactly these bytes.
    Bytes(&'static [u8]),
    /// An empty folder where a file is expected.
    Folder,
    /// A valid dataset of the seed's six landmarks ([`valid_dataset`]).
    Dataset,
}

/// One change to the seed scenario.
enum Edit {
    /// Sets a dotted key (`sim.landmarks[2].radius_m`; missing tables are created) to a
    /// TOML value (`0.0`, `"two"`, `[1.0, 2.0]`, `{ inflate = 0.99 }`).
    Set(&'static str, &'static str),
    /// Removes a key or an array element.
    Remove(&'static str),
    /// Replaces the first occurrence of a text in the printed seed (for syntax errors).
    Replace(&'static str, &'static str),
}

/// The command that reads a broken scenario file.
#[derive(Clone, Copy)]
enum Via {
    /// `bikeloop run` (multi-process, the default mode).
    Run,
    /// `bikeloop run --in-process`.
    RunInProcess,
    /// `bikeloop plan`.
    Plan,
    /// `bikeloop sweep` over two seeds.
    Sweep,
    /// `bikeloop bench`, in process only.
    Bench,
    /// `bikeloop replay DATASET --scenario FILE`.
    Replay,
}

impl Via {
    fn args(self, file: &str) -> Vec<String> {
        let args = match self {
            Via::Run => vec!["run", "--no-record", "--out", "out", file],
            Via::RunInProcess => vec!["run", "--in-process", "--no-record", "--out", "out", file],
            Via::Plan => vec!["plan", file],
            Via::Sweep => vec![
                "sweep", file, "--seeds", "0..2", "--jobs", "1", "--out", "out",
            ],
            Via::Bench => vec![
                "bench",
                file,
                "--runs",
                "1",
                "--round-trips",
                "10",
                "--in-process-only",
            ],
            Via::Replay => vec!["replay", DATASET, "--scenario", file, "--no-record"],
        };
        args.into_iter().map(str::to_owned).collect()
    }
}

impl Case {
    /// `bikeloop args...` with no file of its own.
    fn new(name: &'static str, args: &[&str], expect: &'static str) -> Self {
        Self {
            name,
            files: Vec::new(),
            args: args.iter().map(|s| (*s).to_owned()).collect(),
            check: None,
            expect,
        }
    }

    /// Writes `fixture` at `path` first.
    fn with(mut self, path: &'static str, fixture: Fixture) -> Self {
        self.files.push((path, fixture));
        self
    }
}

/// The seed scenario with `edit`, read by `via` (and by `bikeloop check`).
fn scenario(name: &'static str, via: Via, edit: Edit, expect: &'static str) -> Case {
    scenario_file(name, via, SCENARIO, Some(Fixture::Seed(edit)), expect)
}

/// `file` (with `fixture`, or absent) as the scenario of `via` (and of `bikeloop check`).
fn scenario_file(
    name: &'static str,
    via: Via,
    file: &'static str,
    fixture: Option<Fixture>,
    expect: &'static str,
) -> Case {
    let mut case = Case {
        name,
        files: Vec::new(),
        args: via.args(file),
        check: Some(file),
        expect,
    };
    if let Some(fixture) = fixture {
        case.files.push((file, fixture));
    }
    if matches!(via, Via::Replay) {
        case.files.push((DATASET, Fixture::Dataset));
    }
    case
}

/// The seed mission run with `--fault` SPECs.
fn faults(name: &'static str, specs: &[&str], in_process: bool, expect: &'static str) -> Case {
    let mut args = vec!["run", "--no-record", "--out", "out"];
    if in_process {
        args.push("--in-process");
    }
    for spec in specs {
        args.extend(["--fault", *spec]);
    }
    Case::new(name, &args, expect)
}

/// `bikeloop replay` of the valid dataset with bad flags.
fn replay_flags(name: &'static str, flags: &[&str], expect: &'static str) -> Case {
    let mut args = vec!["replay", DATASET, "--no-record"];
    args.extend(flags);
    Case::new(name, &args, expect).with(DATASET, Fixture::Dataset)
}

/// Scenario files: every section's keys and values, unknown keys, wrong types, TOML
/// syntax, and files that are not scenarios.
fn scenario_cases() -> Vec<Case> {
    use Edit::{Remove, Replace, Set};
    use Via::{Bench, Plan, Replay, Run, RunInProcess, Sweep};
    vec![
        // Top level.
        scenario("name-empty", Run, Set("name", "\"\""), "`name`"),
        scenario(
            "name-escapes-the-folder",
            Run,
            Set("name", "\"../escape\""),
            "`name`",
        ),
        scenario("name-not-a-string", Run, Set("name", "42"), "at `name`"),
        scenario("seed-negative", Run, Set("seed", "-1"), "at `seed`"),
        scenario(
            "seed-not-a-number",
            RunInProcess,
            Set("seed", "\"one\""),
            "at `seed`",
        ),
        scenario(
            "unknown-top-level-key",
            Run,
            Set("colour", "\"red\""),
            "`colour`",
        ),
        scenario(
            "unknown-section",
            Run,
            Set("lidar.rate_hz", "10.0"),
            "`lidar`",
        ),
        scenario(
            "section-not-a-table",
            Run,
            Set("planner", "5.0"),
            "`planner`",
        ),
        // [mission]
        scenario(
            "mission-start-missing",
            Run,
            Remove("mission.start"),
            "missing field `start`",
        ),
        scenario(
            "mission-waypoints-empty",
            Run,
            Set("mission.waypoints", "[]"),
            "mission.waypoints",
        ),
        scenario(
            "mission-waypoints-not-a-list",
            Run,
            Set("mission.waypoints", "5"),
            "mission.waypoints",
        ),
        scenario(
            "mission-waypoint-x-not-a-number",
            Run,
            Set("mission.waypoints[1].x", "\"far\""),
            "mission.waypoints[1].x",
        ),
        scenario(
            "mission-waypoint-heading-nan",
            Run,
            Set("mission.waypoints[2].heading_deg", "nan"),
            "mission.waypoints[2].heading_deg",
        ),
        scenario(
            "mission-waypoint-too-far-to-plan",
            Run,
            Set("mission.waypoints[0].y", "1e308"),
            "mission.waypoints[0].y",
        ),
        scenario(
            "mission-waypoint-unknown-key",
            Run,
            Set("mission.waypoints[3].z", "1.0"),
            "mission.waypoints[3].z",
        ),
        scenario(
            "mission-speed-zero",
            Run,
            Set("mission.speed", "0.0"),
            "mission.speed",
        ),
        scenario(
            "mission-speed-absurd",
            RunInProcess,
            Set("mission.speed", "1e6"),
            "mission.speed",
        ),
        scenario(
            "mission-waypoint-radius-negative",
            Run,
            Set("mission.waypoint_radius", "-1.0"),
            "mission.waypoint_radius",
        ),
        // [planner]
        scenario(
            "planner-turn-radius-zero",
            Run,
            Set("planner.turn_radius", "0.0"),
            "planner.turn_radius",
        ),
        scenario(
            "planner-turn-radius-absurd",
            Plan,
            Set("planner.turn_radius", "1e9"),
            "planner.turn_radius",
        ),
        scenario(
            "planner-unknown-key",
            Run,
            Set("planner.turn_radiuss", "5.0"),
            "planner.turn_radiuss",
        ),
        // [controller]
        scenario(
            "controller-law-unknown",
            Run,
            Set("controller.law", "\"pure_pursuit\""),
            "controller.law",
        ),
        scenario(
            "controller-law-unknown-in-process",
            RunInProcess,
            Set("controller.law", "\"pure_pursuit\""),
            "controller.law",
        ),
        scenario(
            "controller-carrot-distance-zero",
            Run,
            Set("controller.carrot_distance", "0.0"),
            "controller.carrot_distance",
        ),
        scenario(
            "controller-gain-negative",
            Run,
            Set("controller.gain", "-1.0"),
            "controller.gain",
        ),
        scenario(
            "controller-gain-not-a-number",
            RunInProcess,
            Set("controller.gain", "\"two\""),
            "controller.gain",
        ),
        scenario(
            "controller-max-lateral-accel-zero",
            Run,
            Set("controller.max_lateral_accel", "0.0"),
            "controller.max_lateral_accel",
        ),
        scenario(
            "controller-lead-angle-180",
            Run,
            Set("controller.lead_angle_deg", "180.0"),
            "controller.lead_angle_deg",
        ),
        scenario(
            "controller-max-course-sideslip-above-180",
            Run,
            Set("controller.max_course_sideslip_deg", "181.0"),
            "controller.max_course_sideslip_deg",
        ),
        scenario(
            "controller-stale-estimate-too-long",
            Run,
            Set("controller.stale_estimate_s", "60.0"),
            "controller.stale_estimate_s",
        ),
        // [estimator]
        scenario(
            "estimator-v-var-zero",
            Run,
            Set("estimator.v_var", "0.0"),
            "estimator.v_var",
        ),
        scenario(
            "estimator-initial-error-unknown-word",
            Run,
            Set("estimator.initial_error", "\"random\""),
            "estimator.initial_error",
        ),
        scenario(
            "estimator-om-var-negative",
            Run,
            Set("estimator.om_var", "-0.25"),
            "estimator.om_var",
        ),
        scenario(
            "estimator-r-var-two-values-for-six-landmarks",
            Run,
            Set("estimator.r_var", "[0.01, 0.01]"),
            "estimator.r_var",
        ),
        scenario(
            "estimator-r-var-two-values-for-six-landmarks-in-process",
            RunInProcess,
            Set("estimator.r_var", "[0.01, 0.01]"),
            "estimator.r_var",
        ),
        scenario(
            "estimator-r-var-six-values-for-five-landmarks",
            Run,
            Remove("sim.landmarks[5]"),
            "estimator.r_var",
        ),
        scenario(
            "estimator-r-var-empty",
            Run,
            Set("estimator.r_var", "[]"),
            "estimator.r_var",
        ),
        scenario(
            "estimator-b-var-not-a-number",
            Run,
            Set("estimator.b_var", "\"small\""),
            "estimator.b_var",
        ),
        scenario(
            "estimator-initial-covariance-zero",
            Run,
            Set("estimator.initial_covariance", "[1.0, 0.0, 0.1]"),
            "estimator.initial_covariance",
        ),
        scenario(
            "estimator-initial-covariance-two-values",
            Run,
            Set("estimator.initial_covariance", "[1.0, 1.0]"),
            "estimator.initial_covariance",
        ),
        // Regressions (the input fuzzing, runtime/tests/fuzz): these passed check, and
        // the filter's covariance overflowed (at once, or after 77 s for v_var), so it
        // froze its estimate without a word.
        scenario(
            "estimator-initial-covariance-huge",
            RunInProcess,
            Set("estimator.initial_covariance", "[1e308, 1.0, 0.1]"),
            "estimator.initial_covariance",
        ),
        scenario(
            "estimator-v-var-huge",
            RunInProcess,
            Set("estimator.v_var", "1e308"),
            "estimator.v_var",
        ),
        scenario(
            "estimator-odometry-scale-initial-std-huge",
            RunInProcess,
            Set("estimator.odometry_scale.initial_std", "1e308"),
            "estimator.odometry_scale.initial_std",
        ),
        scenario(
            "estimator-gate-above-one",
            Run,
            Set("estimator.gate", "1.5"),
            "estimator.gate",
        ),
        scenario(
            "estimator-gate-unknown-word",
            Run,
            Set("estimator.gate", "\"none\""),
            "estimator.gate",
        ),
        scenario(
            "estimator-gate-reject-below-inflate",
            Run,
            Set("estimator.gate", "{ inflate = 0.99, reject = 0.9 }"),
            "estimator.gate.reject",
        ),
        scenario(
            "estimator-lidar-offset-nan",
            Run,
            Set("estimator.lidar_offset_m", "nan"),
            "estimator.lidar_offset_m",
        ),
        scenario(
            "estimator-unknown-key",
            Run,
            Set("estimator.r_varr", "0.1"),
            "estimator.r_varr",
        ),
        scenario(
            "estimator-divergence-window-zero",
            Run,
            Set("estimator.divergence.window_s", "0.0"),
            "estimator.divergence.window_s",
        ),
        scenario(
            "estimator-divergence-min-observations-zero",
            Run,
            Set("estimator.divergence.min_observations", "0"),
            "estimator.divergence.min_observations",
        ),
        scenario(
            "estimator-divergence-relocalise-one-landmark",
            Run,
            Set("estimator.divergence.relocalise_min_landmarks", "1"),
            "estimator.divergence.relocalise_min_landmarks",
        ),
        scenario(
            "estimator-divergence-fraction-above-one",
            Run,
            Set("estimator.divergence.min_out_of_bounds_fraction", "1.5"),
            "estimator.divergence.min_out_of_bounds_fraction",
        ),
        scenario(
            "estimator-odometry-scale-std-negative",
            Run,
            Set("estimator.odometry_scale.initial_std", "-0.05"),
            "estimator.odometry_scale.initial_std",
        ),
        scenario(
            "estimator-odometry-scale-speed-smoothing-zero",
            Run,
            Set("estimator.odometry_scale.speed_smoothing_s", "0.0"),
            "estimator.odometry_scale.speed_smoothing_s",
        ),
        scenario(
            "estimator-odometry-scale-speed-change-walk-negative",
            Run,
            Set("estimator.odometry_scale.speed_change_walk", "-0.1"),
            "estimator.odometry_scale.speed_change_walk",
        ),
        // [sim]
        scenario(
            "sim-physics-rate-zero",
            Run,
            Set("sim.physics_rate_hz", "0.0"),
            "sim.physics_rate_hz",
        ),
        // Regressions: these passed check, and the physics went NaN and panicked.
        scenario(
            "sim-vehicle-mass-tiny",
            Run,
            Set("sim.vehicle.mass_kg", "1e-300"),
            "sim.vehicle.mass_kg",
        ),
        scenario(
            "sim-vehicle-wheel-radius-huge",
            Run,
            Set("sim.vehicle.wheel_radius_m", "1e308"),
            "sim.vehicle.wheel_radius_m",
        ),
        scenario(
            "sim-vehicle-motor-torque-huge",
            Run,
            Set("sim.vehicle.motor.max_torque_nm", "1e308"),
            "sim.vehicle.motor.max_torque_nm",
        ),
        // Regression: 1e9 Hz passed and the run never ended (5e8 physics steps a tick).
        scenario(
            "sim-physics-rate-too-high",
            Run,
            Set("sim.physics_rate_hz", "1e9"),
            "sim.physics_rate_hz",
        ),
        scenario(
            "sim-control-rate-does-not-divide-physics",
            Run,
            Set("sim.control_rate_hz", "30.0"),
            "sim.control_rate_hz",
        ),
        scenario(
            "sim-time-limit-negative",
            Run,
            Set("sim.time_limit_s", "-200.0"),
            "sim.time_limit_s",
        ),
        scenario(
            "sim-lidar-beams-zero",
            Run,
            Set("sim.lidar.beams", "0"),
            "sim.lidar.beams",
        ),
        scenario(
            "sim-lidar-beams-fractional",
            RunInProcess,
            Set("sim.lidar.beams", "3.5"),
            "sim.lidar.beams",
        ),
        scenario(
            "sim-lidar-beams-too-many",
            Run,
            Set("sim.lidar.beams", "1000000"),
            "sim.lidar.beams",
        ),
        scenario(
            "sim-lidar-max-range-negative",
            Run,
            Set("sim.lidar.max_range_m", "-50.0"),
            "sim.lidar.max_range_m",
        ),
        scenario(
            "sim-lidar-fov-above-360",
            Run,
            Set("sim.lidar.fov_deg", "400.0"),
            "sim.lidar.fov_deg",
        ),
        scenario(
            "sim-lidar-rate-does-not-divide-control",
            Run,
            Set("sim.lidar.rate_hz", "20.0"),
            "sim.lidar.rate_hz",
        ),
        scenario(
            "sim-lidar-unknown-key",
            Run,
            Set("sim.lidar.range_m", "30.0"),
            "sim.lidar.range_m",
        ),
        scenario(
            "sim-landmark-radius-zero",
            Run,
            Set("sim.landmarks[2].radius_m", "0.0"),
            "sim.landmarks[2].radius_m",
        ),
        scenario(
            "sim-landmark-without-y",
            Run,
            Remove("sim.landmarks[0].y"),
            "sim.landmarks[0]",
        ),
        scenario(
            "sim-landmark-range-var-negative",
            Run,
            Set("sim.landmarks[4].range_var", "-0.1"),
            "sim.landmarks[4].range_var",
        ),
        scenario(
            "sim-friction-default-mu-negative",
            Run,
            Set("sim.friction.default_mu", "-0.2"),
            "sim.friction.default_mu",
        ),
        // Regressions (the input fuzzing): these passed check. Lidar or encoder noise of
        // variance 1e308 made the NIS sum or the filter's covariance infinite.
        scenario(
            "sim-landmark-range-var-huge",
            RunInProcess,
            Set("sim.landmarks[0].range_var", "1e308"),
            "sim.landmarks[0].range_var",
        ),
        scenario(
            "sim-odometry-v-var-huge",
            RunInProcess,
            Set("sim.odometry.v_var", "1e308"),
            "sim.odometry.v_var",
        ),
        // Regressions (the input fuzzing): a rolling resistance or a μ of 1e308 passed
        // check and made the tyre forces NaN (or froze the robot).
        scenario(
            "sim-vehicle-rolling-resistance-huge",
            RunInProcess,
            Set("sim.vehicle.tyre.rolling_resistance", "1e308"),
            "sim.vehicle.tyre.rolling_resistance",
        ),
        scenario(
            "sim-friction-default-mu-huge",
            RunInProcess,
            Set("sim.friction.default_mu", "1e308"),
            "sim.friction.default_mu",
        ),
        scenario(
            "sim-friction-patch-mu-negative",
            Run,
            Set(
                "sim.friction.patches",
                "[{ mu = -0.3, centre_m = [60.0, 60.0], half_extents_m = [8.0, 8.0] }]",
            ),
            "sim.friction.patches[0].mu",
        ),
        scenario(
            "sim-friction-patch-without-shape",
            Run,
            Set("sim.friction.patches", "[{ mu = 0.3 }]"),
            "sim.friction.patches[0]",
        ),
        scenario(
            "sim-friction-patch-two-vertices",
            Run,
            Set(
                "sim.friction.patches",
                "[{ mu = 0.3, vertices_m = [[0.0, 0.0], [1.0, 0.0]] }]",
            ),
            "sim.friction.patches[0].vertices_m",
        ),
        scenario(
            "sim-wall-zero-width",
            Run,
            Set(
                "sim.walls",
                "[{ centre_m = [0.0, 0.0], half_extents_m = [1.0, 0.0] }]",
            ),
            "sim.walls[0].half_extents_m[1]",
        ),
        scenario(
            "sim-vehicle-wheel-radius-zero",
            Run,
            Set("sim.vehicle.wheel_radius_m", "0.0"),
            "sim.vehicle.wheel_radius_m",
        ),
        scenario(
            "sim-vehicle-wheel-inertia-not-a-number",
            Run,
            Set("sim.vehicle.wheel_inertia_kgm2", "\"heavy\""),
            "sim.vehicle.wheel_inertia_kgm2",
        ),
        scenario(
            "sim-vehicle-cg-behind-the-rear-axle",
            Run,
            Set("sim.vehicle.cg_to_rear_axle_m", "0.6"),
            "sim.vehicle.cg_to_rear_axle_m",
        ),
        scenario(
            "sim-vehicle-motor-torque-zero",
            Run,
            Set("sim.vehicle.motor.max_torque_nm", "0.0"),
            "sim.vehicle.motor.max_torque_nm",
        ),
        scenario(
            "sim-vehicle-steering-beyond-90",
            Run,
            Set("sim.vehicle.steering.max_steer_deg", "95.0"),
            "sim.vehicle.steering.max_steer_deg",
        ),
        scenario(
            "sim-vehicle-tyre-shape-3",
            Run,
            Set("sim.vehicle.tyre.shape_c", "3.0"),
            "sim.vehicle.tyre.shape_c",
        ),
        scenario(
            "sim-odometry-om-var-inf",
            Run,
            Set("sim.odometry.om_var", "inf"),
            "sim.odometry.om_var",
        ),
        // [[faults]]
        scenario(
            "faults-unknown-kind",
            Run,
            Set(
                "faults",
                "[{ kind = \"teleport\", start_s = 10.0, end_s = 20.0 }]",
            ),
            "`teleport`",
        ),
        scenario(
            "faults-unknown-kind-in-process",
            RunInProcess,
            Set(
                "faults",
                "[{ kind = \"teleport\", start_s = 10.0, end_s = 20.0 }]",
            ),
            "`teleport`",
        ),
        scenario(
            "faults-without-kind",
            Run,
            Set("faults", "[{ start_s = 10.0, end_s = 20.0 }]"),
            "no `kind`",
        ),
        scenario(
            "faults-negative-start",
            Run,
            Set(
                "faults",
                "[{ kind = \"lidar-dropout\", start_s = -5.0, end_s = 20.0 }]",
            ),
            "faults[0] (lidar-dropout): start_s",
        ),
        scenario(
            "faults-start-not-a-number",
            Run,
            Set(
                "faults",
                "[{ kind = \"lidar-dropout\", start_s = \"soon\", end_s = 20.0 }]",
            ),
            "`start_s`",
        ),
        scenario(
            "faults-end-before-start",
            Run,
            Set(
                "faults",
                "[{ kind = \"lidar-dropout\", start_s = 20.0, end_s = 10.0 }]",
            ),
            "faults[0] (lidar-dropout): end_s",
        ),
        scenario(
            "faults-after-the-time-limit",
            Run,
            Set(
                "faults",
                "[{ kind = \"lidar-dropout\", start_s = 250.0, end_s = 260.0 }]",
            ),
            "faults[0] (lidar-dropout): start_s",
        ),
        scenario(
            "faults-probability-above-one",
            Run,
            Set(
                "faults",
                "[{ kind = \"outliers\", start_s = 10.0, end_s = 20.0, probability = 1.5 }]",
            ),
            "faults[0] (outliers): probability",
        ),
        scenario(
            "faults-unknown-parameter",
            Run,
            Set(
                "faults",
                "[{ kind = \"ice\", start_s = 10.0, end_s = 20.0, colour = \"blue\" }]",
            ),
            "`colour`",
        ),
        scenario(
            "faults-landmark-id-unknown",
            Run,
            Set(
                "faults",
                "[{ kind = \"landmark-missing\", start_s = 0.0, end_s = 20.0, id = 99 }]",
            ),
            "faults[0] (landmark-missing): id",
        ),
        scenario(
            "faults-friction-override-mu-zero",
            Run,
            Set(
                "faults",
                "[{ kind = \"patch\", start_s = 10.0, end_s = 40.0, x_m = 20.0, y_m = 10.0, mu = 0.0 }]",
            ),
            "faults[0] (patch): mu",
        ),
        // TOML syntax.
        scenario(
            "toml-unclosed-array",
            Run,
            Replace(
                "initial_covariance = [1.0, 1.0, 0.1]",
                "initial_covariance = [1.0, 1.0, 0.1",
            ),
            SCENARIO,
        ),
        scenario(
            "toml-unterminated-string",
            Run,
            Replace("name = \"seed\"", "name = \"seed"),
            SCENARIO,
        ),
        scenario(
            "toml-missing-value",
            RunInProcess,
            Replace("speed = 5.0", "speed = "),
            SCENARIO,
        ),
        scenario(
            "toml-duplicate-key",
            Run,
            Replace("seed = 1\n", "seed = 1\nseed = 2\n"),
            "seed = 2",
        ),
        // Files that are not scenarios.
        scenario_file(
            "file-empty",
            Run,
            SCENARIO,
            Some(Fixture::Bytes(b"")),
            "missing field `name`",
        ),
        scenario_file(
            "file-binary",
            Run,
            SCENARIO,
            Some(Fixture::Bytes(
                b"\x7fELF\x02\x01\x01\x00\x00\xff\xfe\xfd\x00\x80\x81",
            )),
            SCENARIO,
        ),
        scenario_file("file-missing", Run, "missing.toml", None, "missing.toml"),
        scenario_file(
            "file-is-a-folder",
            Run,
            SCENARIO,
            Some(Fixture::Folder),
            SCENARIO,
        ),
        scenario_file(
            "file-missing-in-process",
            RunInProcess,
            "missing.toml",
            None,
            "missing.toml",
        ),
        // The same scenario checks from the other commands that read a scenario.
        scenario_file(
            "plan-file-missing",
            Plan,
            "missing.toml",
            None,
            "missing.toml",
        ),
        scenario(
            "plan-estimator-v-var-zero",
            Plan,
            Set("estimator.v_var", "0.0"),
            "estimator.v_var",
        ),
        scenario(
            "sweep-lidar-beams-zero",
            Sweep,
            Set("sim.lidar.beams", "0"),
            "sim.lidar.beams",
        ),
        scenario(
            "sweep-r-var-two-values-for-six-landmarks",
            Sweep,
            Set("estimator.r_var", "[0.01, 0.01]"),
            "estimator.r_var",
        ),
        scenario_file(
            "sweep-file-is-a-folder",
            Sweep,
            SCENARIO,
            Some(Fixture::Folder),
            SCENARIO,
        ),
        scenario(
            "bench-controller-gain-zero",
            Bench,
            Set("controller.gain", "0.0"),
            "controller.gain",
        ),
        scenario(
            "replay-scenario-gate-above-one",
            Replay,
            Set("estimator.gate", "1.5"),
            "estimator.gate",
        ),
        scenario_file(
            "replay-scenario-missing",
            Replay,
            "missing.toml",
            None,
            "missing.toml",
        ),
    ]
}

/// `--fault` SPECs: unknown kinds, bad times, bad parameters, process faults in process.
fn fault_spec_cases() -> Vec<Case> {
    vec![
        // Regressions: these passed validation. The kidnaps' 1e308 put NaN into the physics
        // (a panic, exit 101); the factors made readings infinite, so writing log.mat
        // failed after the run (exit 4).
        faults(
            "fault-kidnap-beyond-the-world",
            &["kidnap@30:dx_m=1e308"],
            true,
            "dx_m",
        ),
        faults(
            "fault-kidnap-heading-beyond-a-turn",
            &["kidnap@30:dheading_deg=1e50"],
            true,
            "dheading_deg",
        ),
        faults(
            "fault-noise-scale-factor-huge",
            &["noise-scale@10..20:sensor=lidar,factor=1e308"],
            true,
            "factor",
        ),
        faults(
            "fault-odometry-scale-huge",
            &["odometry-scale@0..60:scale=1e308"],
            true,
            "scale",
        ),
        // Regression (the input fuzzing): ice of μ 1e308 made the tyre forces NaN.
        faults("fault-ice-mu-huge", &["ice@10..20:mu=1e308"], true, "mu"),
        // Regression (the input fuzzing): an encoder bias of 1e308 m/s made the filter's
        // prediction overflow.
        faults(
            "fault-odometry-bias-huge",
            &["odometry-bias@10..20:v_bias_mps=1e308"],
            true,
            "v_bias_mps",
        ),
        faults(
            "fault-unknown-kind",
            &["teleport@10..20"],
            false,
            "`teleport`",
        ),
        faults(
            "fault-unknown-kind-in-process",
            &["teleport@10..20"],
            true,
            "`teleport`",
        ),
        faults(
            "fault-without-time",
            &["lidar-dropout"],
            false,
            "--fault lidar-dropout",
        ),
        faults(
            "fault-window-without-end",
            &["lidar-dropout@20"],
            false,
            "--fault lidar-dropout@20",
        ),
        faults(
            "fault-start-not-a-number",
            &["lidar-dropout@abc..25"],
            false,
            "`start_s`",
        ),
        faults(
            "fault-end-not-a-number",
            &["lidar-dropout@20..abc"],
            false,
            "`end_s`",
        ),
        faults(
            "fault-end-before-start",
            &["lidar-dropout@25..20"],
            false,
            "(lidar-dropout): end_s",
        ),
        faults(
            "fault-after-the-time-limit",
            &["lidar-dropout@500..510"],
            false,
            "(lidar-dropout): start_s",
        ),
        faults(
            "fault-parameter-not-a-number",
            &["ice@30..40:mu=slippery"],
            false,
            "`mu`",
        ),
        faults(
            "fault-parameter-negative",
            &["ice@30..40:mu=-0.2"],
            true,
            "(ice): mu",
        ),
        faults(
            "fault-unknown-parameter",
            &["ice@30..40:colour=blue"],
            false,
            "`colour`",
        ),
        faults(
            "fault-probability-above-one",
            &["outliers@10..40:probability=1.5"],
            false,
            "(outliers): probability",
        ),
        faults("fault-unknown-node", &["kill@12:node=gps"], false, "`node`"),
        faults(
            "fault-instantaneous-with-a-window",
            &["kill@12..20:node=estimator"],
            false,
            "(kill): end_s",
        ),
        faults(
            "fault-latency-too-many-ticks",
            &["latency@10..20:sensor=lidar,ticks=5000"],
            false,
            "(latency): ticks",
        ),
        faults(
            "fault-landmark-id-unknown",
            &["landmark-missing@0..60:id=99"],
            false,
            "(landmark-missing): id",
        ),
        faults(
            "fault-friction-override-mu-zero",
            &["patch@10..40:x_m=20,y_m=10,mu=0"],
            false,
            "(patch): mu",
        ),
        faults(
            "fault-second-of-two-is-bad",
            &["ice@30..40:mu=0.2", "outliers@5..6:probability=0"],
            false,
            "faults[1]",
        ),
        faults(
            "fault-kill-in-process",
            &["kill@12:node=estimator"],
            true,
            "faults[0] (kill)",
        ),
        faults(
            "fault-hang-in-process",
            &["hang@12..20:node=planner"],
            true,
            "faults[0] (hang)",
        ),
    ]
}

/// Datasets for `bikeloop replay`, and its flags (over a valid dataset).
fn replay_cases() -> Vec<Case> {
    let replay = |name, file: &'static str, fixture: Option<Fixture>| {
        let case = Case::new(name, &["replay", file, "--no-record"], file);
        match fixture {
            Some(fixture) => case.with(file, fixture),
            None => case,
        }
    };
    vec![
        replay("dataset-missing", "nothere.mat", None),
        replay("dataset-empty-mat", "empty.mat", Some(Fixture::Bytes(b""))),
        replay(
            "dataset-garbage-mat",
            "garbage.mat",
            Some(Fixture::Bytes(
                b"\x00\x01\x02\x03\xff\xfe\xfd\xfc not a MAT file at all \x00\x00\x80\x90",
            )),
        ),
        replay(
            "dataset-truncated-mat",
            "truncated.mat",
            Some(Fixture::Bytes(
                b"MATLAB 5.0 MAT-file, Platform: GLNXA64, Created on: Mon Jan  1 00:00:00 2024 \
                  \x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\
                  \x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\
                  \x00\x01IM\x0e\x00\x00\x00\xff\xff\x00\x00",
            )),
        ),
        replay(
            "dataset-garbage-csv",
            "garbage.csv",
            Some(Fixture::Bytes(b"hello,world\n1,2\nthree\n")),
        ),
        replay(
            "dataset-csv-bad-number",
            "bad.csv",
            Some(Fixture::Bytes(
                b"# bikeloop dataset v1\n# landmark 1 10 5\nt,v,om,r1,b1\n0,1,0,5,0.1\n0.1,fast,0,5,0.1\n",
            )),
        ),
        replay("dataset-empty-csv", "empty.csv", Some(Fixture::Bytes(b""))),
        replay("dataset-is-a-folder", "folder.mat", Some(Fixture::Folder)),
        Case::new("dataset-none", &["replay", "--no-record"], "FILE.mat"),
        Case::new(
            "dataset-second-file-missing",
            &["replay", DATASET, "nothere.mat", "--no-record"],
            "nothere.mat",
        )
        .with(DATASET, Fixture::Dataset),
        replay_flags("replay-gate-above-one", &["--gate", "1.5"], "--gate"),
        replay_flags("replay-gate-unknown-word", &["--gate", "sometimes"], "--gate"),
        replay_flags("replay-init-two-numbers", &["--init", "1,2"], "--init"),
        replay_flags("replay-init-nan", &["--init", "0,10,nan"], "--init"),
        replay_flags("replay-max-range-zero", &["--max-range", "0"], "--max-range"),
        replay_flags("replay-v-var-negative", &["--v-var", "-1"], "v_var"),
        replay_flags(
            "replay-r-var-two-values-for-six-landmarks",
            &["--r-var", "0.01,0.01"],
            "r_var",
        ),
        replay_flags("replay-r-var-not-a-number", &["--r-var", "abc"], "--r-var"),
        replay_flags("replay-b-var-zero", &["--b-var", "0"], "--b-var"),
        replay_flags("replay-format-unknown", &["--format", "xml"], "--format"),
        replay_flags(
            "replay-connect-no-viewer",
            &["--connect", "rerun+http://127.0.0.1:1/proxy"],
            "no viewer answers at 127.0.0.1:1",
        ),
        replay_flags(
            "replay-recording-and-no-record",
            &["--recording", "x.rrd"],
            "--recording",
        ),
    ]
}

/// `bikeloop run` of the seed mission with `flags`.
fn run_flags(name: &'static str, flags: &[&str], expect: &'static str) -> Case {
    let mut args = vec!["run", "--no-record", "--out", "out"];
    args.extend(flags);
    Case::new(name, &args, expect)
}

/// `bikeloop sweep` of the seed mission with `flags`.
fn sweep_flags(name: &'static str, flags: &[&str], expect: &'static str) -> Case {
    let mut args = vec!["sweep", "--out", "out"];
    args.extend(flags);
    Case::new(name, &args, expect)
}

/// Flags of every subcommand.
fn flag_cases() -> Vec<Case> {
    vec![
        // run
        run_flags("run-speed-zero", &["--realtime", "--speed", "0"], "--speed"),
        run_flags(
            "run-speed-negative",
            &["--realtime", "--speed=-2"],
            "--speed",
        ),
        run_flags(
            "run-speed-nan",
            &["--realtime", "--speed", "nan"],
            "--speed",
        ),
        run_flags(
            "run-speed-not-a-number",
            &["--realtime", "--speed", "fast"],
            "--speed",
        ),
        run_flags(
            "run-speed-without-realtime",
            &["--speed", "2"],
            "--realtime",
        ),
        run_flags(
            "run-realtime-in-process",
            &["--realtime", "--in-process"],
            "--realtime",
        ),
        run_flags("run-id-with-a-space", &["--run-id", "bad id"], "--run-id"),
        run_flags(
            "run-id-too-long",
            &[
                "--run-id",
                "a-run-id-that-is-much-longer-than-32-characters",
            ],
            "--run-id",
        ),
        run_flags("run-id-empty", &["--run-id", ""], "--run-id"),
        run_flags(
            "run-startup-timeout-negative",
            &["--startup-timeout=-1"],
            "--startup-timeout",
        ),
        run_flags(
            "run-startup-timeout-nan",
            &["--startup-timeout", "nan"],
            "--startup-timeout",
        ),
        // Regressions: 1e308 seconds panicked converting to a Duration (exit 101); a
        // speed of 1e-300 passed and the sim node panicked pacing its first tick.
        run_flags(
            "run-startup-timeout-too-long",
            &["--startup-timeout", "1e308"],
            "--startup-timeout",
        ),
        run_flags(
            "run-speed-too-slow",
            &["--realtime", "--speed", "1e-300"],
            "--speed",
        ),
        // Regression (the flag fuzzing, src/cli.rs): 1e-300 s passed as "more than 0",
        // became a timeout of 0 ns, and every node was blamed for not starting (exit 3).
        run_flags(
            "run-startup-timeout-too-short",
            &["--startup-timeout", "1e-300"],
            "--startup-timeout",
        ),
        run_flags(
            "run-speed-too-fast",
            &["--realtime", "--speed", "1e308"],
            "--speed",
        ),
        // Regression: a URL rerun cannot parse reached every node, which each printed the
        // error and exited, exit 3 after the start.
        run_flags(
            "run-connect-not-a-url",
            &["--connect", "notaurl"],
            "--connect",
        ),
        // Regression: with no viewer at the URL every node retried for 5 s, the sim was
        // killed, and the run ended "without its report" 16 s after it started.
        run_flags(
            "run-connect-no-viewer",
            &["--connect", "rerun+http://127.0.0.1:1/proxy"],
            "no viewer answers at 127.0.0.1:1",
        ),
        run_flags(
            "run-startup-timeout-not-a-number",
            &["--startup-timeout", "soon"],
            "--startup-timeout",
        ),
        run_flags(
            "run-external-unknown-role",
            &["--external", "gps"],
            "--external",
        ),
        run_flags(
            "run-external-in-process",
            &["--external", "estimator", "--in-process"],
            "--external",
        ),
        run_flags("run-format-unknown", &["--format", "yaml"], "--format"),
        run_flags("run-unknown-flag", &["--frobnicate"], "--frobnicate"),
        run_flags("run-two-scenarios", &["a.toml", "b.toml"], "b.toml"),
        // sweep
        sweep_flags("sweep-seeds-missing", &[], "--seeds"),
        sweep_flags("sweep-seeds-reversed", &["--seeds", "5..2"], "--seeds"),
        sweep_flags("sweep-seeds-not-a-number", &["--seeds", "ten"], "--seeds"),
        sweep_flags("sweep-seeds-open-ended", &["--seeds", "0.."], "--seeds"),
        sweep_flags(
            "sweep-set-unknown-key",
            &["--seeds", "0..2", "--set", "controller.gainn=1,2"],
            "controller.gainn",
        ),
        sweep_flags(
            "sweep-set-value-out-of-range",
            &["--seeds", "0..2", "--set", "controller.gain=-1,2"],
            "controller.gain",
        ),
        sweep_flags(
            "sweep-set-value-unknown-word",
            &[
                "--seeds",
                "0..2",
                "--set",
                "controller.law=carrot,pure_pursuit",
            ],
            "controller.law",
        ),
        sweep_flags(
            "sweep-set-without-values",
            &["--seeds", "0..2", "--set", "controller.gain"],
            "--set",
        ),
        sweep_flags(
            "sweep-set-empty-value",
            &["--seeds", "0..2", "--set", "controller.gain="],
            "--set",
        ),
        sweep_flags(
            "sweep-jobs-zero",
            &["--seeds", "0..2", "--jobs", "0"],
            "--jobs",
        ),
        sweep_flags(
            "sweep-jobs-negative",
            &["--seeds", "0..2", "--jobs=-1"],
            "--jobs",
        ),
        sweep_flags(
            "sweep-shard-beyond-count",
            &["--seeds", "0..2", "--shard", "3/2"],
            "--shard",
        ),
        sweep_flags(
            "sweep-shard-zero-shards",
            &["--seeds", "0..2", "--shard", "0/0"],
            "--shard",
        ),
        sweep_flags(
            "sweep-shard-not-a-slice",
            &["--seeds", "0..2", "--shard", "half"],
            "--shard",
        ),
        sweep_flags(
            "sweep-shard-auto-outside-a-job",
            &["--seeds", "0..2", "--shard", "auto"],
            "--shard",
        ),
        sweep_flags(
            "sweep-shards-alone",
            &["--seeds", "0..2", "--shards", "2"],
            "--shards",
        ),
        sweep_flags(
            "sweep-shards-disagree-with-shard",
            &["--seeds", "0..2", "--shard", "0/2", "--shards", "3"],
            "--shards",
        ),
        sweep_flags(
            "sweep-plot-x-not-a-set-key",
            &[
                "--seeds",
                "0..2",
                "--set",
                "controller.gain=1,2",
                "--plot-x",
                "controller.gainz",
            ],
            "--plot-x",
        ),
        sweep_flags(
            "sweep-emit-without-shards",
            &["--seeds", "0..2", "--emit", "slurm"],
            "--shards",
        ),
        Case::new(
            "sweep-merge-no-folders",
            &["sweep", "merge", "--out", "out"],
            "<DIR>",
        ),
        Case::new(
            "sweep-merge-missing-folder",
            &["sweep", "merge", "nothere", "--out", "out"],
            "nothere",
        ),
        // plan
        Case::new(
            "plan-format-unknown",
            &["plan", "--format", "xml"],
            "--format",
        ),
        // check
        Case::new("check-without-a-file", &["check"], "<SCENARIOS>"),
        Case::new(
            "check-unknown-flag",
            &["check", "--strict", "scenario.toml"],
            "--strict",
        ),
        // faults
        Case::new(
            "faults-format-unknown",
            &["faults", "--format", "yaml"],
            "--format",
        ),
        Case::new("faults-unexpected-argument", &["faults", "extra"], "extra"),
        // bench
        Case::new(
            "bench-runs-zero",
            &["bench", "--runs", "0", "--in-process-only"],
            "--runs",
        ),
        Case::new(
            "bench-round-trips-zero",
            &["bench", "--round-trips", "0", "--in-process-only"],
            "--round-trips",
        ),
        Case::new(
            "bench-runs-not-a-number",
            &["bench", "--runs", "many", "--in-process-only"],
            "--runs",
        ),
        Case::new(
            "bench-runs-negative",
            &["bench", "--runs=-1", "--in-process-only"],
            "--runs",
        ),
        Case::new(
            "bench-placements-without-processes",
            &["bench", "--in-process-only", "--cpu-placements"],
            "--cpu-placements",
        ),
        // the others
        Case::new("scenario-without-action", &["scenario"], "print"),
        Case::new(
            "bus-schema-format-unknown",
            &["bus", "schema", "--format", "pdf"],
            "--format",
        ),
        Case::new(
            "node-unknown-role",
            &[
                "node",
                "gps",
                "--run-id",
                "x",
                "--scenario",
                "scenario.toml",
            ],
            "gps",
        ),
        Case::new(
            "node-realtime-speed-too-slow",
            &[
                "node",
                "sim",
                "--run-id",
                "x",
                "--scenario",
                "scenario.toml",
                "--realtime-speed",
                "1e-300",
            ],
            "--realtime-speed",
        )
        .with(
            "scenario.toml",
            Fixture::Seed(Edit::Set("name", "\"seed\"")),
        ),
        Case::new("unknown-subcommand", &["frobnicate"], "frobnicate"),
    ]
}

#[test]
fn bad_scenario_files_are_refused_by_every_command_and_by_check() {
    let seed = seed_scenario();
    // The edits go through a TOML round trip: the unedited round trip must be valid, or
    // every case would pass for the wrong reason.
    let dir = tempfile::tempdir().expect("tempdir");
    let round_trip = apply(&seed, &Edit::Set("name", "\"seed\"")).expect("round trip");
    std::fs::write(dir.path().join(SCENARIO), round_trip).expect("write");
    let checked = bikeloop_in(dir.path(), &["check", SCENARIO]);
    assert_eq!(
        checked.code,
        Some(0),
        "the round-tripped seed scenario must pass `bikeloop check`:\n{}",
        checked.stderr
    );
    run_all(&scenario_cases(), &seed);
}

#[test]
fn bad_fault_specs_are_refused_before_the_run() {
    run_all(&fault_spec_cases(), &seed_scenario());
}

#[test]
fn bad_datasets_and_replay_flags_are_refused() {
    // The dataset of the flag cases is valid: only their flags are bad.
    let dir = tempfile::tempdir().expect("tempdir");
    std::fs::write(dir.path().join(DATASET), valid_dataset()).expect("write");
    let replay = bikeloop_in(dir.path(), &["replay", DATASET, "--no-record"]);
    assert_eq!(
        replay.code,
        Some(0),
        "the valid dataset must replay:\n{}",
        replay.stderr
    );
    run_all(&replay_cases(), &seed_scenario());
}

#[test]
fn bad_flags_of_every_subcommand_are_refused() {
    run_all(&flag_cases(), &seed_scenario());
}

#[test]
fn the_corpus_is_large_and_its_names_are_unique() {
    let names: Vec<&str> = [
        scenario_cases(),
        fault_spec_cases(),
        replay_cases(),
        flag_cases(),
    ]
    .iter()
    .flatten()
    .map(|case| case.name)
    .collect();
    assert!(names.len() >= 45, "only {} cases", names.len());
    let mut unique = names.clone();
    unique.sort_unstable();
    unique.dedup();
    assert_eq!(unique.len(), names.len(), "duplicate case names");
}

/// The built-in seed scenario, as `bikeloop scenario print` writes it.
fn seed_scenario() -> String {
    let dir = tempfile::tempdir().expect("tempdir");
    let printed = bikeloop_in(dir.path(), &["scenario", "print"]);
    printed.expect_code(0);
    printed.stdout
}

/// Runs every case and fails once, listing every failing case.
fn run_all(cases: &[Case], seed: &str) {
    let failures: Vec<String> = cases
        .iter()
        .filter_map(|case| run_case(case, seed).err())
        .collect();
    assert!(
        failures.is_empty(),
        "{} of {} bad-input cases failed:\n\n{}",
        failures.len(),
        cases.len(),
        failures.join("\n")
    );
}

/// Runs one case in a fresh folder; `Err` is its report.
fn run_case(case: &Case, seed: &str) -> Result<(), String> {
    let dir = tempfile::tempdir().expect("tempdir");
    let root = dir.path();
    for (path, contents) in [
        (RUNS_SENTINEL, RUNS_SENTINEL_BYTES),
        (OUT_SENTINEL, OUT_SENTINEL_BYTES),
    ] {
        let path = root.join(path);
        std::fs::create_dir_all(path.parent().expect("parent")).expect("mkdir");
        std::fs::write(path, contents).expect("write sentinel");
    }
    for (path, fixture) in &case.files {
        write_fixture(&root.join(path), fixture, seed)
            .map_err(|err| format!("case `{}`: cannot build its input: {err}\n", case.name))?;
    }
    let before = snapshot(root);

    let args: Vec<&str> = case.args.iter().map(String::as_str).collect();
    let outcome = invoke(root, &args);
    let mut problems = outcome.problems(case.expect);
    let mut check = None;
    if let Some(file) = case.check {
        let checked = invoke(root, &["check", file]);
        if checked.code != Some(2) {
            problems.push(format!(
                "`bikeloop check {file}` exited {}, not 2 (the command itself: {})",
                show_code(checked.code, checked.timed_out),
                show_code(outcome.code, outcome.timed_out)
            ));
        }
        check = Some(checked);
    }
    let after = snapshot(root);
    if before != after {
        problems.push(format!(
            "the output folders changed: {}",
            describe_changes(&before, &after)
        ));
    }
    if problems.is_empty() {
        return Ok(());
    }
    let mut report = format!(
        "case `{}`: bikeloop {}\n  exit code: {}\n",
        case.name,
        shell_words(&args),
        show_code(outcome.code, outcome.timed_out)
    );
    for problem in &problems {
        report.push_str(&format!("  - {problem}\n"));
    }
    report.push_str(&format!("  stderr:\n{}", indent(&outcome.stderr)));
    if let Some(checked) = check.filter(|c| c.code != Some(2)) {
        report.push_str(&format!(
            "  `check` stdout:\n{}  `check` stderr:\n{}",
            indent(&checked.stdout),
            indent(&checked.stderr)
        ));
    }
    Err(report)
}

/// Writes one input file of a case.
fn write_fixture(path: &Path, fixture: &Fixture, seed: &str) -> Result<(), String> {
    match fixture {
        Fixture::Seed(edit) => std::fs::write(path, apply(seed, edit)?),
        Fixture::Bytes(bytes) => std::fs::write(path, bytes),
        Fixture::Folder => std::fs::create_dir(path),
        Fixture::Dataset => std::fs::write(path, valid_dataset()),
    }
    .map_err(|err| format!("{}: {err}", path.display()))
}

/// The seed scenario text with `edit` applied.
fn apply(seed: &str, edit: &Edit) -> Result<String, String> {
    let (path, value) = match *edit {
        Edit::Replace(find, replace) => {
            return if seed.contains(find) {
                Ok(seed.replacen(find, replace, 1))
            } else {
                Err(format!("the seed scenario has no {find:?}"))
            };
        }
        Edit::Set(path, value) => {
            let doc: toml::Table = format!("value = {value}")
                .parse()
                .map_err(|err| format!("{value:?} is not a TOML value: {err}"))?;
            (path, doc.get("value").cloned())
        }
        Edit::Remove(path) => (path, None),
    };
    let mut doc = toml::Value::Table(seed.parse().map_err(|err| format!("seed: {err}"))?);
    edit_value(&mut doc, path, value)?;
    toml::to_string(&doc).map_err(|err| format!("cannot write the edited scenario: {err}"))
}

/// One step of a dotted key path.
enum Step<'a> {
    Key(&'a str),
    Index(usize),
}

/// `sim.landmarks[2].radius_m` as steps.
fn steps(path: &str) -> Result<Vec<Step<'_>>, String> {
    let mut steps = Vec::new();
    for part in path.split('.') {
        let mut pieces = part.split('[');
        steps.push(Step::Key(pieces.next().unwrap_or_default()));
        for index in pieces {
            let index = index
                .strip_suffix(']')
                .and_then(|i| i.parse().ok())
                .ok_or_else(|| format!("{path}: bad index [{index}"))?;
            steps.push(Step::Index(index));
        }
    }
    Ok(steps)
}

/// Sets (`Some`) or removes (`None`) the value at `path`, creating missing tables.
fn edit_value(
    root: &mut toml::Value,
    path: &str,
    value: Option<toml::Value>,
) -> Result<(), String> {
    let steps = steps(path)?;
    let (last, parents) = steps.split_last().ok_or("empty key")?;
    let missing = || format!("`{path}` is not in the seed scenario");
    let mut node = root;
    for step in parents {
        node = match (step, node) {
            (Step::Key(key), toml::Value::Table(table)) => table
                .entry((*key).to_owned())
                .or_insert_with(|| toml::Value::Table(toml::Table::new())),
            (Step::Index(index), toml::Value::Array(array)) => {
                array.get_mut(*index).ok_or_else(missing)?
            }
            _ => return Err(missing()),
        };
    }
    match (last, node, value) {
        (Step::Key(key), toml::Value::Table(table), Some(value)) => {
            table.insert((*key).to_owned(), value);
        }
        (Step::Key(key), toml::Value::Table(table), None) => {
            table.remove(*key).ok_or_else(missing)?;
        }
        (Step::Index(index), toml::Value::Array(array), Some(value)) => {
            *array.get_mut(*index).ok_or_else(missing)? = value;
        }
        (Step::Index(index), toml::Value::Array(array), None) if *index < array.len() => {
            array.remove(*index);
        }
        _ => return Err(missing()),
    }
    Ok(())
}

/// A small valid `.mat` dataset: a noise-free drive from the seed's start past the seed
/// scenario's six landmarks (so that its six-value `r_var` fits), 10 Hz for 10 s.
fn valid_dataset() -> Vec<u8> {
    let landmarks: Vec<(f64, f64)> = sim::seed_scenario::landmarks()
        .iter()
        .map(|l| (l.centre().x, l.centre().y))
        .collect();
    let (dt, v, om) = (0.1, 2.0, 0.01);
    let (mut x, mut y, mut th) = (0.0f64, 10.0f64, 0.0f64);
    let (mut t, mut vs, mut oms, mut r_rows, mut b_rows) =
        (Vec::new(), Vec::new(), Vec::new(), Vec::new(), Vec::new());
    for k in 0..100 {
        t.push(f64::from(k) * dt);
        vs.push(v);
        oms.push(om);
        let (r, b): (Vec<f64>, Vec<f64>) = landmarks
            .iter()
            .map(|&(lx, ly)| {
                let (dx, dy): (f64, f64) = (lx - x, ly - y);
                (dx.hypot(dy), geometry::wrap_angle(dy.atan2(dx) - th))
            })
            .unzip();
        r_rows.push(r);
        b_rows.push(b);
        x += dt * v * th.cos();
        y += dt * v * th.sin();
        th += dt * om;
    }
    let map: Vec<Vec<f64>> = landmarks.iter().map(|&(a, b)| vec![a, b]).collect();
    let variables = [
        MatVariable::column("t", t),
        MatVariable::column("v", vs),
        MatVariable::column("om", oms),
        MatVariable::from_rows("r", landmarks.len(), &r_rows).expect("r"),
        MatVariable::from_rows("b", landmarks.len(), &b_rows).expect("b"),
        MatVariable::from_rows("l", 2, &map).expect("l"),
    ];
    let mut bytes = Vec::new();
    write_mat5(&mut bytes, &variables).expect("write the dataset");
    bytes
}

/// What one command did.
struct Outcome {
    code: Option<i32>,
    timed_out: bool,
    stdout: String,
    stderr: String,
    /// Processes of its process group still alive after it exited.
    left_behind: Vec<u32>,
}

impl Outcome {
    /// Everything wrong with this outcome for a bad input that must name `expect`.
    fn problems(&self, expect: &str) -> Vec<String> {
        let mut problems = Vec::new();
        if self.timed_out {
            problems.push(format!("did not finish within {DEADLINE:?}; killed"));
        } else if self.code != Some(2) {
            problems.push(format!(
                "exit code {} instead of 2",
                show_code(self.code, false)
            ));
        }
        if !self.stderr.contains(expect) {
            problems.push(format!("stderr does not name {expect:?}"));
        }
        if self.stderr.contains("panicked") || self.stderr.contains("RUST_BACKTRACE") {
            problems.push("it panicked".to_owned());
        }
        if self.stderr.contains("error: error:") {
            problems.push("doubled error prefix `error: error:`".to_owned());
        }
        if !self.left_behind.is_empty() {
            problems.push(format!(
                "left processes behind (killed): {:?}",
                self.left_behind
            ));
        }
        problems
    }
}

/// Runs `bikeloop args...` in `dir` in its own process group, killing the group after
/// [`DEADLINE`] (a wrongly accepted multi-process run has node processes too).
fn invoke(dir: &Path, args: &[&str]) -> Outcome {
    let mut command = Command::new(bikeloop_bin());
    command
        .args(args)
        .current_dir(dir)
        .env_remove("RUST_LOG")
        .env_remove("RUST_BACKTRACE")
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .process_group(0);
    for name in SCHEDULER_VARIABLES {
        command.env_remove(name);
    }
    let mut child = command.spawn().expect("spawn bikeloop");
    let group = child.id();
    let stdout = drain(child.stdout.take().expect("stdout pipe"));
    let stderr = drain(child.stderr.take().expect("stderr pipe"));
    let started = Instant::now();
    let (code, timed_out) = loop {
        if let Some(status) = child.try_wait().expect("wait for bikeloop") {
            break (status.code(), false);
        }
        if started.elapsed() > DEADLINE {
            kill_group(group);
            let _ = child.wait();
            break (None, true);
        }
        std::thread::sleep(Duration::from_millis(5));
    };
    // Processes it started may still hold the pipes: give them a moment, then end them.
    let grace = Instant::now() + Duration::from_secs(2);
    let mut left_behind = group_members(group);
    while !left_behind.is_empty() && Instant::now() < grace {
        std::thread::sleep(Duration::from_millis(20));
        left_behind = group_members(group);
    }
    if !left_behind.is_empty() {
        kill_group(group);
    }
    Outcome {
        code,
        timed_out,
        stdout: stdout.join().expect("stdout reader"),
        stderr: stderr.join().expect("stderr reader"),
        left_behind,
    }
}

/// Reads a pipe to its end on a thread.
fn drain(mut pipe: impl Read + Send + 'static) -> std::thread::JoinHandle<String> {
    std::thread::spawn(move || {
        let mut bytes = Vec::new();
        let _ = pipe.read_to_end(&mut bytes);
        String::from_utf8_lossy(&bytes).into_owned()
    })
}

/// Live (not zombie) processes of process group `group`.
fn group_members(group: u32) -> Vec<u32> {
    let Ok(entries) = std::fs::read_dir("/proc") else {
        return Vec::new();
    };
    entries
        .flatten()
        .filter_map(|entry| {
            let pid: u32 = entry.file_name().to_str()?.parse().ok()?;
            let stat = std::fs::read_to_string(entry.path().join("stat")).ok()?;
            // `pid (comm) state ppid pgrp ...`; comm may contain spaces and parentheses.
            let mut fields = stat.get(stat.rfind(')')? + 2..)?.split(' ');
            let state = fields.next()?;
            let pgrp: u32 = fields.nth(1)?.parse().ok()?;
            (pgrp == group && state != "Z").then_some(pid)
        })
        .collect()
}

/// Every entry under `runs/` and `out/`: path, and the bytes of files (`None` for folders).
fn snapshot(root: &Path) -> BTreeMap<String, Option<Vec<u8>>> {
    fn walk(root: &Path, dir: &Path, into: &mut BTreeMap<String, Option<Vec<u8>>>) {
        let Ok(entries) = std::fs::read_dir(dir) else {
            return;
        };
        for entry in entries.flatten() {
            let path = entry.path();
            let name = path
                .strip_prefix(root)
                .unwrap_or(&path)
                .display()
                .to_string();
            if path.is_dir() {
                into.insert(format!("{name}/"), None);
                walk(root, &path, into);
            } else {
                into.insert(name, Some(std::fs::read(&path).unwrap_or_default()));
            }
        }
    }
    let mut entries = BTreeMap::new();
    for folder in ["runs", "out"] {
        walk(root, &root.join(folder), &mut entries);
    }
    entries
}

/// What differs between two snapshots.
fn describe_changes(
    before: &BTreeMap<String, Option<Vec<u8>>>,
    after: &BTreeMap<String, Option<Vec<u8>>>,
) -> String {
    let mut changes = Vec::new();
    for (path, contents) in before {
        match after.get(path) {
            None => changes.push(format!("{path} removed")),
            Some(now) if now != contents => changes.push(format!("{path} rewritten")),
            Some(_) => {}
        }
    }
    for path in after.keys().filter(|path| !before.contains_key(*path)) {
        changes.push(format!("{path} appeared"));
    }
    changes.join(", ")
}

fn show_code(code: Option<i32>, timed_out: bool) -> String {
    match (code, timed_out) {
        (_, true) => "none (killed at the deadline)".to_owned(),
        (Some(code), false) => code.to_string(),
        (None, false) => "none (killed by a signal)".to_owned(),
    }
}

/// The arguments as one would type them (quoted when needed).
fn shell_words(args: &[&str]) -> String {
    args.iter()
        .map(|arg| {
            if !arg.is_empty()
                && arg
                    .chars()
                    .all(|c| c.is_ascii_alphanumeric() || "-_.,/=:@[]".contains(c))
            {
                (*arg).to_owned()
            } else {
                format!("'{arg}'")
            }
        })
        .collect::<Vec<_>>()
        .join(" ")
}

/// `text`'s first lines, indented for the report.
fn indent(text: &str) -> String {
    const MAX_LINES: usize = 12;
    let mut out: String = text
        .lines()
        .take(MAX_LINES)
        .map(|line| format!("    | {line}\n"))
        .collect();
    let total = text.lines().count();
    if total > MAX_LINES {
        out.push_str(&format!("    | ... ({} more lines)\n", total - MAX_LINES));
    }
    if total == 0 {
        out.push_str("    | (empty)\n");
    }
    out
}
