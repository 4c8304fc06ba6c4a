//! The scenario file: one TOML document per mission, composed of the sections the
//! member crates own (`[mission]` and `[planner]` from `planner`, `[controller]` from
//! `controller`, `[estimator]` from `estimator`, `[sim]` from `sim`, `[[faults]]` from
//! `faults`).
//!
//! This module only reads, composes and validates. Every unknown key is an error
//! (`deny_unknown_fields` on every section), and every validation error names the key.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

/// The built-in seed mission, embedded so that every command works without a file.
pub const SEED_SCENARIO_TOML: &str = include_str!("../../scenarios/seed.toml");

/// A whole mission as read from a scenario file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// Name of the mission; names the default output folder.
    pub name: String,
    /// Seed from which every noise source of the run is derived.
    pub seed: u64,
    /// Start pose, waypoints and speed.
    pub mission: planner::MissionConfig,
    /// Path planner settings.
    #[serde(default)]
    pub planner: planner::PlannerConfig,
    /// Path-following settings.
    #[serde(default)]
    pub controller: controller::ControllerConfig,
    /// EKF settings.
    #[serde(default)]
    pub estimator: estimator::EstimatorConfig,
    /// The simulated world: rates, vehicle, friction, landmarks, walls, sensors.
    /// Default: the seed world (six landmarks around the seed route).
    #[serde(default)]
    pub sim: sim::SimConfig,
    /// Programs of your own in built-in nodes' places (`[nodes.<role>]`, see
    /// `crate::outside_nodes`); none by default.
    #[serde(
        default,
        skip_serializing_if = "crate::outside_nodes::NodesConfig::is_empty"
    )]
    pub nodes: crate::outside_nodes::NodesConfig,
    /// Faults to inject (`[[faults]]` tables, see `bikeloop faults`); none by default.
    #[serde(default, skip_serializing_if = "faults::FaultSchedule::is_empty")]
    pub faults: faults::FaultSchedule,
}

/// Where a scenario came from, for messages.
#[derive(Debug, Clone)]
pub enum Source {
    /// The embedded seed mission.
    BuiltIn,
    /// A file on disk.
    File(PathBuf),
}

impl std::fmt::Display for Source {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Source::BuiltIn => f.write_str("the built-in seed scenario"),
            Source::File(path) => write!(f, "{}", path.display()),
        }
    }
}

/// Why a scenario could not be used.
#[derive(Debug, thiserror::Error)]
pub enum ScenarioError {
    /// The file could not be read.
    #[error("cannot read scenario {path}")]
    Read {
        /// The file.
        path: PathBuf,
        /// The IO error.
        source: std::io::Error,
    },
    /// The TOML is malformed, has an unknown key or a value of the wrong type.
    #[error("{origin}: {message}")]
    Parse {
        /// Where the text came from.
        origin: String,
        /// The parser's message: it quotes the offending line and names the key.
        message: String,
    },
    /// A value is out of its allowed range.
    #[error("{origin}: {message}")]
    Invalid {
        /// Where the scenario came from.
        origin: String,
        /// Names the key and says what is allowed.
        message: String,
    },
}

impl Scenario {
    /// The embedded seed mission.
    pub fn seed() -> Result<Scenario, ScenarioError> {
        Self::from_toml(SEED_SCENARIO_TOML, &Source::BuiltIn)
    }

    /// The scenario in `path`, or the seed mission when `path` is `None`.
    pub fn load_or_seed(path: Option<&Path>) -> Result<(Scenario, Source), ScenarioError> {
        match path {
            Some(path) => {
                let text = std::fs::read_to_string(path).map_err(|source| ScenarioError::Read {
                    path: path.to_path_buf(),
                    source,
                })?;
                let source = Source::File(path.to_path_buf());
                let mut scenario = Self::from_toml(&text, &source)?;
                // `[nodes.*]` folders are relative to the file.
                let folder = match path.parent() {
                    Some(parent) if !parent.as_os_str().is_empty() => parent,
                    _ => Path::new("."),
                };
                let folder = std::path::absolute(folder).unwrap_or_else(|_| folder.to_owned());
                scenario.nodes.resolve(&folder);
                Ok((scenario, source))
            }
            None => Ok((Self::seed()?, Source::BuiltIn)),
        }
    }

    /// Parses and validates a scenario document.
    pub fn from_toml(text: &str, source: &Source) -> Result<Scenario, ScenarioError> {
        let parse_error = |message: String| ScenarioError::Parse {
            origin: source.to_string(),
            message: message.trim_end().to_owned(),
        };
        let document =
            toml::Deserializer::parse(text).map_err(|err| parse_error(err.to_string()))?;
        // serde_path_to_error names the key (`mission.waypoints[2].x`) that a type error is about;
        // toml's own message quotes the offending line.
        let mut scenario: Scenario = serde_path_to_error::deserialize(document).map_err(|err| {
            let path = err.path().to_string();
            let inner = err.into_inner().to_string();
            if path.is_empty() || path == "." {
                parse_error(inner)
            } else {
                parse_error(format!("at `{path}`: {inner}"))
            }
        })?;
        // One lidar offset: the robot's, `sim.lidar.offset_m`; the estimator is given it. A
        // second value in [estimator] could only disagree with it (and the run's log, which
        // records the sim's, would then replay to another filter). Files this program
        // writes carry the same value in both places, which is accepted.
        let given = scenario.estimator.lidar_offset_m;
        let offset_m = scenario.sim.lidar.offset_m;
        let stated = toml::from_str::<toml::Table>(text)
            .ok()
            .is_some_and(|table| {
                table
                    .get("estimator")
                    .and_then(toml::Value::as_table)
                    .is_some_and(|estimator| estimator.contains_key("lidar_offset_m"))
            });
        if stated && given.to_bits() != offset_m.to_bits() {
            return Err(parse_error(format!(
                "`estimator.lidar_offset_m` = {given} differs from `sim.lidar.offset_m` = {offset_m}: \
                 there is one lidar offset, `sim.lidar.offset_m`, which the estimator uses too; \
                 remove `estimator.lidar_offset_m`"
            )));
        }
        scenario.estimator.lidar_offset_m = offset_m;
        scenario
            .validate()
            .map_err(|message| ScenarioError::Invalid {
                origin: source.to_string(),
                message,
            })?;
        Ok(scenario)
    }

    /// Checks every section; the message names the first offending key.
    pub fn validate(&self) -> Result<(), String> {
        if self.name.trim().is_empty() {
            return Err("`name` must not be empty".to_owned());
        }
        if !self
            .name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || matches!(c, '-' | '_' | '.'))
        {
            return Err(format!(
                "`name` = {:?} may only contain letters, digits, '-', '_' and '.' (it names the output folder)",
                self.name
            ));
        }
        self.mission.validate().map_err(|e| e.to_string())?;
        self.planner.validate().map_err(|e| e.to_string())?;
        self.controller.validate().map_err(|e| e.to_string())?;
        self.estimator.validate().map_err(|e| e.to_string())?;
        self.sim.validate().map_err(|e| e.to_string())?;
        self.nodes.validate()?;
        // Process faults need a multi-process run; `bikeloop run --in-process` checks again.
        self.validate_faults(true)
    }

    /// Checks the fault schedule for a run in the given mode against this world
    /// ([`Self::fault_facts`]); the message names the fault and the parameter.
    pub fn validate_faults(&self, multi_process: bool) -> Result<(), String> {
        self.faults
            .validate(&self.fault_facts(multi_process))
            .map_err(|err| err.to_string())
    }

    /// What the fault schedule is checked against: the landmark ids, the time limit, the
    /// run mode and the sensors' own noise.
    pub fn fault_facts(&self, multi_process: bool) -> faults::ScenarioFacts {
        faults::ScenarioFacts {
            landmark_ids: (1..=self.sim.landmarks.len()).collect(),
            time_limit_s: self.sim.time_limit_s,
            multi_process,
            nominal: self.nominal_noise(),
        }
    }

    /// The sensors' own noise (the first landmark's lidar noise; the fault stage sets the
    /// others per landmark).
    pub fn nominal_noise(&self) -> faults::NominalNoise {
        let first = self.sim.landmarks.first();
        faults::NominalNoise {
            range_std_m: first.map_or(0.0, |l| l.range_var.max(0.0).sqrt()),
            bearing_std_rad: first.map_or(0.0, |l| l.bearing_var.max(0.0).sqrt()),
            v_std_mps: self.sim.odometry.v_var.max(0.0).sqrt(),
            omega_std_radps: self.sim.odometry.om_var.max(0.0).sqrt(),
        }
    }

    /// The mission's planned path (the planner's version 0).
    pub fn mission_path(&self) -> Result<planner::Path, planner::PlanError> {
        Ok(planner::MissionPlan::plan(&self.mission, &self.planner)?.path())
    }

    /// The landmark map the estimator uses: the world's posts (ids from 1, in order) with
    /// the `[estimator]` section's noise for each.
    pub fn landmarks(&self) -> Result<Vec<estimator::Landmark>, estimator::ConfigError> {
        let noise = self.estimator.landmark_noise(self.sim.landmarks.len())?;
        Ok(self
            .sim
            .landmarks
            .iter()
            .zip(noise)
            .enumerate()
            .map(|(j, (l, (range_var, bearing_var)))| estimator::Landmark {
                id: j + 1,
                position: geometry::Point::new(l.x, l.y),
                range_var,
                bearing_var,
            })
            .collect())
    }

    /// Warnings that do not stop a run: currently the lateral-acceleration margin.
    pub fn warnings(&self) -> Vec<String> {
        let margin = planner::lateral_accel_margin(
            self.planner.turn_radius,
            self.mission.speed,
            self.controller.max_lateral_accel,
        );
        let mut warnings = Vec::new();
        if margin.is_insufficient() {
            warnings.push(format!(
                "planner.turn_radius = {} m at mission.speed = {} m/s needs {:.3} m/s^2 of lateral acceleration, \
                 but controller.max_lateral_accel is {} m/s^2 (margin {:.3} m/s^2): the controller cannot correct \
                 tracking errors on the arcs. Raise planner.turn_radius above {:.3} m or lower mission.speed.",
                self.planner.turn_radius,
                self.mission.speed,
                margin.required_mps2,
                margin.limit_mps2,
                margin.margin_mps2,
                self.mission.speed * self.mission.speed / self.controller.max_lateral_accel,
            ));
        }
        warnings
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Panics unless the seed scenario with `find` replaced by `replace` is refused with a
    /// message containing `needle`.
    fn assert_seed_edit_refused(find: &str, replace: &str, needle: &str) {
        let text = SEED_SCENARIO_TOML.replace(find, replace);
        let err = Scenario::from_toml(&text, &Source::BuiltIn).expect_err("must fail");
        assert!(err.to_string().contains(needle), "{err}");
    }

    #[test]
    fn seed_scenario_parses_and_validates() {
        let scenario = Scenario::seed().expect("seed scenario");
        assert_eq!(scenario.name, "seed");
        assert_eq!(scenario.seed, 1);
        assert_eq!(scenario.mission.waypoints.len(), 5);
        assert_eq!(scenario.mission.waypoints[3].heading_deg, -120.0);
        // The seed report's route, which the planner's and controller's seed-mission tests
        // read from this file.
        let route: Vec<(f64, f64, f64)> = std::iter::once(&scenario.mission.start)
            .chain(&scenario.mission.waypoints)
            .map(|p| (p.x, p.y, p.heading_deg))
            .collect();
        assert_eq!(route, sim::seed_scenario::SEED_ROUTE);
        assert_eq!(scenario.planner.turn_radius, 5.0);
        assert_eq!(scenario.mission.speed, 5.0);
    }

    #[test]
    fn seed_file_shows_the_true_defaults_of_every_section() {
        // The printed seed file documents the defaults: it must not drift from them.
        let scenario = Scenario::seed().expect("seed scenario");
        assert_eq!(scenario.sim, sim::SimConfig::default());
        assert_eq!(scenario.controller, controller::ControllerConfig::default());
        // One documented exception: the seed mission turns the scale's walk with time off
        // (its file says so and gives the default, 0.01; the simulated slip changes only
        // with the drive force).
        let mut estimator = estimator::EstimatorConfig::default();
        assert_eq!(estimator.odometry_scale.walk_std, 0.01);
        estimator.odometry_scale.walk_std = 0.0;
        assert_eq!(scenario.estimator, estimator);
        assert_eq!(scenario.planner, planner::PlannerConfig::default());
    }

    #[test]
    fn seed_scenario_warns_about_zero_lateral_margin() {
        let scenario = Scenario::seed().expect("seed scenario");
        let warnings = scenario.warnings();
        assert_eq!(warnings.len(), 1, "{warnings:?}");
        assert!(warnings[0].contains("planner.turn_radius"));
    }

    #[test]
    fn unknown_key_is_named() {
        let text = SEED_SCENARIO_TOML.replace("turn_radius = 5.0", "turn_radiuss = 5.0");
        let err = Scenario::from_toml(&text, &Source::BuiltIn).expect_err("must fail");
        let message = err.to_string();
        assert!(message.contains("turn_radiuss"), "{message}");
    }

    #[test]
    fn unknown_top_level_section_is_named() {
        let text = format!("{SEED_SCENARIO_TOML}\n[lidar]\nrate_hz = 10\n");
        let err = Scenario::from_toml(&text, &Source::BuiltIn).expect_err("must fail");
        assert!(err.to_string().contains("lidar"), "{err}");
    }

    #[test]
    fn out_of_range_value_names_the_key() {
        assert_seed_edit_refused("speed = 5.0", "speed = -1.0", "mission.speed");
    }

    #[test]
    fn wrong_type_names_the_full_key_path() {
        assert_seed_edit_refused(
            "{ x = 80.0, y = 120.0",
            "{ x = \"far\", y = 120.0",
            "mission.waypoints[1].x",
        );
    }

    #[test]
    fn bad_name_is_rejected() {
        assert_seed_edit_refused("name = \"seed\"", "name = \"../x\"", "`name`");
    }
}
