//! [`FaultSchedule`]: the run's faults (the scenario's `[[faults]]` plus any `--fault`),
//! its validation against the scenario ([`ScenarioFacts`]) and the accessors the shells
//! use to apply slip, kidnap and process faults.
//!
//! Serde: the schedule is *transparent* over its list, so a scenario struct can hold
//! `#[serde(default)] faults: FaultSchedule` and read `[[faults]]` tables straight into it.
//!
//! Validation is where "a fault the run cannot apply" becomes an error before the run:
//! each fault's own checks ([`FaultConfig::validate`]) and then the scenario's: the window
//! inside `[0, time_limit_s)` (here), then the kind's own, declared in its entry of the
//! kind table ([`crate::fault_kind`]): landmark ids that exist, `ghost` with at least two
//! landmarks, `noise-scale` of a sensor that has noise, `kill`/`hang` only with one
//! process per node. Bus faults (`drop`, `delay`) work in both modes.

use serde::{Deserialize, Serialize};

use crate::fault_config::FaultConfig;
use crate::fault_error::FaultError;
use crate::kind_info::FaultGroup;
use crate::param_checks::Violation;
use crate::scenario_facts::ScenarioFacts;

/// Every fault of a run, in order; a fault's index is its position here.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(transparent)]
pub struct FaultSchedule {
    /// The faults; `faults[i]` is what error messages and effect counters call fault `i`.
    pub faults: Vec<FaultConfig>,
}

impl FaultSchedule {
    /// A schedule of these faults.
    pub fn new(faults: Vec<FaultConfig>) -> Self {
        Self { faults }
    }

    /// True when there is no fault.
    pub fn is_empty(&self) -> bool {
        self.faults.is_empty()
    }

    /// Checks every fault on its own and against the scenario; the first problem is
    /// returned, naming `faults[i]`, the kind and the parameter.
    pub fn validate(&self, facts: &ScenarioFacts) -> Result<(), FaultError> {
        for (index, fault) in self.faults.iter().enumerate() {
            fault.validate().map_err(|error| error.at(index))?;
            check_against(fault, facts).map_err(|violation| FaultError::Invalid {
                index: Some(index),
                kind: fault.kind.name(),
                param: violation.param,
                reason: violation.reason,
            })?;
        }
        Ok(())
    }

    /// The faults active at `time_s` (window `[start_s, end_s)`), with their indices.
    pub fn active_at(&self, time_s: f64) -> impl Iterator<Item = (usize, &FaultConfig)> {
        self.indexed()
            .filter(move |(_, fault)| fault.is_active(time_s))
    }

    /// The faults starting in `[t0_s, t1_s)`, with their indices (to fire instantaneous
    /// faults once, and to mark window starts on the timeline).
    pub fn starting_in(&self, t0_s: f64, t1_s: f64) -> impl Iterator<Item = (usize, &FaultConfig)> {
        self.indexed()
            .filter(move |(_, fault)| fault.starts_in(t0_s, t1_s))
    }

    /// The faults of one group, with their indices.
    pub fn of_group(&self, group: FaultGroup) -> impl Iterator<Item = (usize, &FaultConfig)> {
        self.indexed()
            .filter(move |(_, fault)| fault.kind.group() == group)
    }

    fn indexed(&self) -> impl Iterator<Item = (usize, &FaultConfig)> {
        self.faults.iter().enumerate()
    }
}

/// The checks that need the scenario, for one fault that passed its own checks.
fn check_against(fault: &FaultConfig, facts: &ScenarioFacts) -> Result<(), Violation> {
    let limit = facts.time_limit_s;
    if !(fault.start_s >= 0.0 && fault.start_s < limit) {
        return Err(Violation {
            param: "start_s",
            reason: format!(
                "must be in [0, {limit}) (the mission's time limit, s) (got {})",
                fault.start_s
            ),
        });
    }
    if fault.end_s > limit {
        return Err(Violation {
            param: "end_s",
            reason: format!(
                "must be <= {limit} (the mission's time limit, s) (got {})",
                fault.end_s
            ),
        });
    }
    fault.kind.check_scenario(facts)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kind_cases::one_of_each_kind;
    use crate::nominal_noise::NominalNoise;
    use crate::spec::parse_spec;
    use crate::test_support::seed_facts;

    fn validate_specs(specs: &[&str], facts: &ScenarioFacts) -> Result<(), FaultError> {
        let faults = specs
            .iter()
            .map(|spec| parse_spec(spec).unwrap_or_else(|e| panic!("{spec}: {e}")))
            .collect();
        FaultSchedule::new(faults).validate(facts)
    }

    /// The (index, param) of the error, and its message.
    fn invalid(specs: &[&str], facts: &ScenarioFacts) -> (usize, &'static str, String) {
        match validate_specs(specs, facts) {
            Err(
                error @ FaultError::Invalid {
                    index: Some(index),
                    param,
                    ..
                },
            ) => (index, param, error.to_string()),
            other => panic!("{specs:?}: expected an Invalid error, got {other:?}"),
        }
    }

    #[test]
    fn the_brief_message_format_names_index_kind_and_parameter() {
        let (index, param, message) = invalid(
            &[
                "ice@1..2",
                "lidar-dropout@3..4",
                "outliers@5..6:probability=1.5",
            ],
            &seed_facts(),
        );
        assert_eq!((index, param), (2, "probability"));
        assert_eq!(
            message,
            "faults[2] (outliers): probability must be in (0, 1] (got 1.5); 0 would do nothing"
        );
    }

    #[test]
    fn one_valid_fault_of_each_kind_passes() {
        let faults = one_of_each_kind()
            .into_iter()
            .map(|kind| {
                if kind.is_instantaneous() {
                    FaultConfig::at(kind, 10.0)
                } else {
                    FaultConfig::new(kind, 10.0, 20.0)
                }
            })
            .collect();
        FaultSchedule::new(faults).validate(&seed_facts()).unwrap();
    }

    #[test]
    fn every_parameter_error_is_named() {
        let cases: &[(&str, &str, &str)] = &[
            (
                "patch@1..2:x_m=NaN,y_m=0",
                "x_m",
                "must be finite (got NaN)",
            ),
            (
                "patch@1..2:x_m=0,y_m=inf",
                "y_m",
                "must be finite (got inf)",
            ),
            (
                "patch@1..2:x_m=0,y_m=0,half_x_m=0",
                "half_x_m",
                "must be finite and > 0 (got 0)",
            ),
            (
                "patch@1..2:x_m=0,y_m=0,half_y_m=-1",
                "half_y_m",
                "> 0 (got -1)",
            ),
            (
                "patch@1..2:x_m=0,y_m=0,mu=NaN",
                "mu",
                "> 0 and <= 10 (got NaN)",
            ),
            ("ice@1..2:mu=0", "mu", "must be > 0 and <= 10 (got 0)"),
            ("ice@1..2:mu=11", "mu", "must be > 0 and <= 10 (got 11)"),
            (
                "grip-loss@1..2:axle=rear,scale=1",
                "scale",
                "must be in (0, 1) (got 1)",
            ),
            (
                "grip-loss@1..2:axle=rear,scale=0",
                "scale",
                "must be in (0, 1) (got 0)",
            ),
            (
                "grip-loss@1..2:axle=rear,scale=1.5",
                "scale",
                "must be in (0, 1) (got 1.5)",
            ),
            ("kidnap@1", "dx_m, dy_m and dheading_deg", "are all 0"),
            (
                "kidnap@1:dx_m=NaN",
                "dx_m",
                "must be in [-1000000, 1000000] m (got NaN)",
            ),
            (
                "kidnap@1:dy_m=-2e6",
                "dy_m",
                "must be in [-1000000, 1000000] m (got -2000000)",
            ),
            (
                "kidnap@1:dheading_deg=inf",
                "dheading_deg",
                "must be in [-360, 360] deg (got inf)",
            ),
            (
                "noise-scale@1..2:sensor=odometry,factor=1001",
                "factor",
                "<= 1000 (got 1001)",
            ),
            (
                "odometry-scale@1..2:scale=1e308",
                "scale",
                "<= 1000 (got 100000000",
            ),
            ("range-bias@1..2:bias_m=0", "bias_m", "non-zero (got 0)"),
            ("range-bias@1..2:bias_m=NaN", "bias_m", "non-zero (got NaN)"),
            (
                "bearing-bias@1..2:bias_deg=180",
                "bias_deg",
                "must be in (-180, 180) (got 180)",
            ),
            (
                "bearing-bias@1..2:bias_deg=0",
                "bias_deg",
                "non-zero (got 0)",
            ),
            (
                "noise-scale@1..2:sensor=lidar,factor=1",
                "factor",
                "> 1 and <= 1000 (got 1)",
            ),
            (
                "noise-scale@1..2:sensor=lidar,factor=NaN",
                "factor",
                "> 1 and <= 1000 (got NaN)",
            ),
            (
                "outliers@1..2:probability=0",
                "probability",
                "must be in (0, 1] (got 0)",
            ),
            ("outliers@1..2:probability=NaN", "probability", "(got NaN)"),
            ("outliers@1..2:max_range_m=0", "max_range_m", "> 0 (got 0)"),
            (
                "ghost@1..2:probability=-0.1",
                "probability",
                "must be in (0, 1] (got -0.1)",
            ),
            ("odometry-scale@1..2:scale=1", "scale", "must not be 1"),
            (
                "odometry-scale@1..2:scale=-1",
                "scale",
                "> 0 and <= 1000 (got -1)",
            ),
            (
                "odometry-bias@1..2:v_bias_mps=0",
                "v_bias_mps",
                "non-zero (got 0)",
            ),
            (
                "odometry-bias@1..2:v_bias_mps=-1001",
                "v_bias_mps",
                "must be in [-1000, 1000] m/s (got -1001)",
            ),
            (
                "gyro-bias@1..2:bias_radps=inf",
                "bias_radps",
                "non-zero (got inf)",
            ),
            (
                "latency@1..2:sensor=lidar,ticks=0",
                "ticks",
                "must be in [1, 1000] (got 0)",
            ),
            (
                "delay@1..2:topic=lidar,ticks=1001",
                "ticks",
                "must be in [1, 1000] (got 1001)",
            ),
            (
                "drop@1..2:topic=lidar,probability=2",
                "probability",
                "(0, 1] (got 2)",
            ),
        ];
        for (spec, param, fragment) in cases {
            let (index, got_param, message) = invalid(&[spec], &seed_facts());
            assert_eq!((index, got_param), (0, *param), "{spec}: {message}");
            let kind = parse_spec(spec).unwrap().kind.name();
            assert!(
                message.starts_with(&format!("faults[0] ({kind}): {param} ")),
                "{message}"
            );
            assert!(message.contains(fragment), "{spec}: {message}");
        }
    }

    #[test]
    fn window_errors_are_named() {
        let facts = seed_facts(); // time limit 100 s
        let cases: &[(&str, &str, &str)] = &[
            (
                "ice@5..5",
                "end_s",
                "must be > start_s (got end_s = 5, start_s = 5)",
            ),
            ("ice@6..5", "end_s", "must be > start_s"),
            ("ice@NaN..5", "start_s", "must be finite (got NaN)"),
            ("ice@1..NaN", "end_s", "must be finite (got NaN)"),
            ("ice@1..inf", "end_s", "must be finite (got inf)"),
            ("ice@-1..5", "start_s", "must be in [0, 100)"),
            ("ice@100..101", "start_s", "must be in [0, 100)"),
            ("ice@90..100.5", "end_s", "must be <= 100"),
            ("kill@100:node=sim", "start_s", "must be in [0, 100)"),
            (
                "kill@12..15:node=sim",
                "end_s",
                "must be absent or equal to start_s",
            ),
            ("kidnap@-0.5:dx_m=1", "start_s", "(got -0.5)"),
        ];
        for (spec, param, fragment) in cases {
            let (index, got_param, message) = invalid(&[spec], &facts);
            assert_eq!((index, got_param), (0, *param), "{spec}: {message}");
            assert!(message.contains(fragment), "{spec}: {message}");
        }
        // The edges that are allowed: [0, limit) for the start, end = limit.
        validate_specs(
            &["ice@0..100", "kill@99.9:node=sim", "kidnap@0:dx_m=1"],
            &facts,
        )
        .unwrap();
    }

    #[test]
    fn faults_the_scenario_cannot_apply_are_errors() {
        let facts = seed_facts();
        let (_, param, message) = invalid(&["landmark-missing@1..2:id=0"], &facts);
        assert_eq!(param, "id");
        assert!(
            message.contains("landmark ids [1, 2, 3, 4, 5, 6] (got 0)"),
            "{message}"
        );

        let one_landmark = ScenarioFacts {
            landmark_ids: vec![3, 3],
            ..facts.clone()
        };
        let (_, _, message) = invalid(&["ghost@1..2"], &one_landmark);
        assert!(message.contains("at least 2 landmarks"), "{message}");
        assert!(message.contains("has 1"), "{message}");

        let noiseless = ScenarioFacts {
            nominal: NominalNoise::default(),
            ..facts.clone()
        };
        let (_, param, message) = invalid(&["noise-scale@1..2:sensor=odometry"], &noiseless);
        assert_eq!(param, "sensor");
        assert!(
            message.contains("odometry has zero nominal noise"),
            "{message}"
        );
        // Only the named sensor matters.
        let lidar_noise_only = ScenarioFacts {
            nominal: NominalNoise {
                bearing_std_rad: 0.1,
                ..NominalNoise::default()
            },
            ..facts.clone()
        };
        validate_specs(&["noise-scale@1..2:sensor=lidar"], &lidar_noise_only).unwrap();

        let in_process = ScenarioFacts {
            multi_process: false,
            ..facts.clone()
        };
        for spec in ["kill@12:node=estimator", "hang@12..20:node=planner"] {
            let (_, param, message) = invalid(&[spec], &in_process);
            assert_eq!(param, "node", "{spec}");
            assert!(message.contains("one process per node"), "{message}");
            assert!(message.contains("multi-process"), "{message}");
        }
        // Bus faults work in one process too.
        validate_specs(
            &["drop@10..30:topic=odometry", "delay@10..20:topic=command"],
            &in_process,
        )
        .unwrap();
    }

    #[test]
    fn the_first_bad_fault_is_reported_with_its_index() {
        let (index, param, _) = invalid(
            &["ice@1..2", "landmark-missing@1..2:id=9", "ice@2..1"],
            &seed_facts(),
        );
        assert_eq!((index, param), (1, "id"));
    }

    #[test]
    fn accessors_select_by_time_and_group() {
        let schedule = FaultSchedule::new(
            [
                "ice@10..20",
                "kidnap@15:dx_m=5",
                "drop@12..30:topic=lidar",
                "kill@40:node=sim",
            ]
            .iter()
            .map(|spec| parse_spec(spec).unwrap())
            .collect(),
        );
        let active: Vec<usize> = schedule.active_at(15.0).map(|(i, _)| i).collect();
        assert_eq!(active, [0, 2]);
        let active: Vec<usize> = schedule.active_at(20.0).map(|(i, _)| i).collect();
        assert_eq!(active, [2]);
        let starting: Vec<usize> = schedule.starting_in(10.0, 15.0).map(|(i, _)| i).collect();
        assert_eq!(starting, [0, 2]);
        let starting: Vec<usize> = schedule.starting_in(15.0, 40.0).map(|(i, _)| i).collect();
        assert_eq!(starting, [1]);
        let slip: Vec<usize> = schedule
            .of_group(FaultGroup::Slip)
            .map(|(i, _)| i)
            .collect();
        assert_eq!(slip, [0, 1]);
        let process: Vec<usize> = schedule
            .of_group(FaultGroup::Process)
            .map(|(i, _)| i)
            .collect();
        assert_eq!(process, [3]);
        assert!(!schedule.is_empty());
        assert!(FaultSchedule::default().is_empty());
    }
}
