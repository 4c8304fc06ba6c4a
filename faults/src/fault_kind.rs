//! [`FaultKind`]: what a fault does, with its typed parameters. This file is the kind
//! table: one entry per kind declares its variant, kebab-case name, group, whether it is
//! instantaneous, a summary, each parameter (Rust type, unit, default, help line, range
//! check), the cross-parameter and scenario checks, and an example SPEC. The generator,
//! `fault_kinds!` ([`crate::kind_table`]), turns the table into the enum, the catalogue
//! ([`catalogue`], [`KindInfo::find`]) and the functions that print, read and check
//! parameters, so a
//! parameter's name is written once, as its field.
//!
//! Units are in the field names. Angles are in degrees here (`*_deg`) because this is the
//! user's configuration; [`FaultKind::bearing_bias_rad`] and the appliers convert.
//!
//! The rules the entries name are in [`crate::param_checks`]; the window's checks are in
//! [`crate::FaultConfig::validate`] and [`crate::FaultSchedule::validate`]. What a kind
//! does to the run is its applier's ([`crate::SensorFaults`], [`crate::BusFaults`], the sim
//! world, the node processes), not this file's.
//!
//! # Adding a kind
//!
//! 1. Its entry here (a rule no entry has yet goes in [`crate::param_checks`], a new word
//!    type in [`crate::param_words`]).
//! 2. Its applier: a sensor kind in `lidar_action.rs` or `odometry_action.rs` (its stage,
//!    also in the order [`crate::SensorFaults`] documents), a bus kind in `bus_faults.rs`;
//!    slip and process kinds are applied outside this crate (`runtime/src/fault/`; the
//!    node carries out a process kind itself, in `shell/src/session.rs`).
//! 3. Its tests: its rows in `kind_cases.rs` (the compiler and the length checks point at
//!    each) and a test of what its applier does, next to the applier.

use crate::kind_info::{FaultGroup, KindInfo};
use crate::kind_table::fault_kinds;
use crate::param_checks::{
    bearing_bias, delay_ticks, finite, friction_mu, friction_scale, kidnap_offset, kidnap_turn,
    known_landmark, moves_the_robot, multi_process, noise_factor, noisy_sensor, non_zero, positive,
    speed_bias, speed_scale, two_landmarks, unit_probability,
};
use crate::param_words::{Axle, BusTopic, Node, Sensor};

fault_kinds! {
    /// What a fault does. Kebab-case names (`lidar-dropout`) in TOML and SPECs.
    #[derive(Debug, Clone, Copy, PartialEq)]
    pub enum FaultKind {
        // Slip: the physical world (the sim world applies them).
        Patch = "patch", Slip, windowed {
            summary: "an axis-aligned rectangle of the floor gets friction mu during the window",
            params: {
                x_m: f64 ["m"] = required, "centre x in the world frame", check finite;
                y_m: f64 ["m"] = required, "centre y in the world frame", check finite;
                half_x_m: f64 ["m"] = "2", "half length along world x", check positive;
                half_y_m: f64 ["m"] = "2", "half length along world y", check positive;
                mu: f64 ["-"] = "0.3", "friction coefficient on the patch, > 0 and <= 10",
                    check friction_mu;
            },
            example: "patch@10..40:x_m=20,y_m=10,mu=0.3",
        },
        Ice = "ice", Slip, windowed {
            summary: "the floor's friction becomes mu everywhere during the window",
            params: {
                mu: f64 ["-"] = "0.2", "friction coefficient everywhere, > 0 and <= 10",
                    check friction_mu;
            },
            example: "ice@30..40:mu=0.2",
        },
        GripLoss = "grip-loss", Slip, windowed {
            summary: "one axle's friction is multiplied by scale during the window",
            params: {
                axle: Axle = required, "which axle: front|rear";
                scale: f64 ["-"] = "0.5", "friction multiplier in (0, 1)", check friction_scale;
            },
            example: "grip-loss@20..30:axle=rear,scale=0.3",
        },
        Kidnap = "kidnap", Slip, instantaneous {
            summary: "at start_s the robot is moved by this offset in the world frame",
            params: {
                dx_m: f64 ["m"] = "0", "offset along world x, at most 1e6 either way",
                    check kidnap_offset;
                dy_m: f64 ["m"] = "0", "offset along world y, at most 1e6 either way",
                    check kidnap_offset;
                dheading_deg: f64 ["deg"] = "0",
                    "heading change, counter-clockwise, at most 360 either way", check kidnap_turn;
            },
            check_all: moves_the_robot(dx_m, dy_m, dheading_deg),
            example: "kidnap@30:dx_m=5",
        },

        // Sensor: readings (SensorFaults in the sim node applies them).
        LidarDropout = "lidar-dropout", Sensor, windowed {
            summary: "no lidar scan is delivered during the window",
            example: "lidar-dropout@20..25",
        },
        RangeBias = "range-bias", Sensor, windowed {
            summary: "every observed range is offset by bias_m",
            params: {
                bias_m: f64 ["m"] = required, "added to every range, non-zero", check non_zero;
            },
            example: "range-bias@10..20:bias_m=0.5",
        },
        BearingBias = "bearing-bias", Sensor, windowed {
            summary: "every observed bearing is offset by bias_deg",
            params: {
                bias_deg: f64 ["deg"] = required, "added to every bearing, non-zero, |bias| < 180",
                    check bearing_bias;
            },
            example: "bearing-bias@10..20:bias_deg=5",
        },
        NoiseScale = "noise-scale", Sensor, windowed {
            summary: "extra zero-mean Gaussian noise so that the sensor's total std is factor x nominal",
            params: {
                sensor: Sensor = required, "which sensor: lidar|odometry";
                factor: f64 ["-"] = "3", "total std / nominal std, > 1 and <= 1000", check noise_factor;
            },
            scenario: |facts| noisy_sensor(facts, sensor),
            example: "noise-scale@10..20:sensor=lidar,factor=3",
        },
        Outliers = "outliers", Sensor, windowed {
            summary: "each observation's range is replaced, with a probability, by a uniform spurious range",
            params: {
                probability: f64 ["-"] = "0.1", "probability in (0, 1]", check unit_probability;
                max_range_m: f64 ["m"] = "50",
                    "spurious ranges are uniform in [0, max_range_m) (default: the seed lidar's range)",
                    check positive;
            },
            example: "outliers@10..40:probability=0.1",
        },
        LandmarkMissing = "landmark-missing", Sensor, windowed {
            summary: "one landmark is never observed during the window",
            params: {
                id: usize ["id"] = required, "landmark id: 1-based position in [[sim.landmarks]], as the lidar reports it";
            },
            scenario: |facts| known_landmark(facts, id),
            example: "landmark-missing@0..60:id=2",
        },
        Ghost = "ghost", Sensor, windowed {
            summary: "per scan, with a probability, one real observation is duplicated with another landmark's id",
            params: {
                probability: f64 ["-"] = "0.2", "probability in (0, 1]", check unit_probability;
            },
            scenario: |facts| two_landmarks(facts),
            example: "ghost@10..30:probability=0.2",
        },
        OdometryScale = "odometry-scale", Sensor, windowed {
            summary: "the encoder speed is multiplied by scale",
            params: {
                scale: f64 ["-"] = "1.05", "speed multiplier, > 0, != 1 and <= 1000", check speed_scale;
            },
            example: "odometry-scale@0..60:scale=1.05",
        },
        OdometryBias = "odometry-bias", Sensor, windowed {
            summary: "the encoder speed is offset by v_bias_mps",
            params: {
                v_bias_mps: f64 ["m/s"] = required,
                    "added to the speed, non-zero, at most 1000 either way", check speed_bias;
            },
            example: "odometry-bias@10..20:v_bias_mps=0.1",
        },
        GyroBias = "gyro-bias", Sensor, windowed {
            summary: "the gyro turn rate is offset by bias_radps",
            params: {
                bias_radps: f64 ["rad/s"] = required, "added to the turn rate, non-zero",
                    check non_zero;
            },
            example: "gyro-bias@10..20:bias_radps=0.02",
        },
        Stuck = "stuck", Sensor, windowed {
            summary: "the sensor repeats its last value from before the window",
            params: {
                sensor: Sensor = required, "which sensor: lidar|odometry";
            },
            example: "stuck@10..15:sensor=odometry",
        },
        Latency = "latency", Sensor, windowed {
            summary: "the sensor's values are delivered `ticks` control ticks late during the window",
            params: {
                sensor: Sensor = required, "which sensor: lidar|odometry";
                ticks: u64 ["ticks"] = "5", "delay in control ticks, 1 to 1000", check delay_ticks;
            },
            example: "latency@10..20:sensor=lidar,ticks=5",
        },

        // Bus: message delivery (BusFaults decides, each receiver applies).
        Drop = "drop", Bus, windowed {
            summary: "messages on one topic are dropped with a probability",
            params: {
                topic: BusTopic = required, "which topic: odometry|lidar|estimate|command";
                probability: f64 ["-"] = "0.2", "probability in (0, 1]", check unit_probability;
            },
            example: "drop@10..30:topic=odometry,probability=0.2",
        },
        Delay = "delay", Bus, windowed {
            summary: "messages on one topic are delivered `ticks` control ticks late",
            params: {
                topic: BusTopic = required, "which topic: odometry|lidar|estimate|command";
                ticks: u64 ["ticks"] = "5", "delay in control ticks, 1 to 1000", check delay_ticks;
            },
            example: "delay@10..20:topic=estimate,ticks=3",
        },

        // Process: node processes (each node carries out its own).
        Kill = "kill", Process, instantaneous {
            summary: "at start_s the node's process is killed (multi-process runs only)",
            params: {
                node: Node = required, "which node: sim|estimator|planner|controller";
            },
            scenario: |facts| multi_process(facts),
            example: "kill@12:node=estimator",
        },
        Hang = "hang", Process, windowed {
            summary: "the node stops answering during the window (multi-process runs only)",
            params: {
                node: Node = required, "which node: sim|estimator|planner|controller";
            },
            scenario: |facts| multi_process(facts),
            example: "hang@12..20:node=planner",
        },
    }
}

impl FaultKind {
    /// The kebab-case name (`lidar-dropout`).
    pub fn name(&self) -> &'static str {
        self.info().name
    }

    /// Who applies it.
    pub fn group(&self) -> FaultGroup {
        self.info().group
    }

    /// True for kinds that happen once at `start_s` (`kidnap`, `kill`).
    pub fn is_instantaneous(&self) -> bool {
        self.info().instantaneous
    }

    /// `bearing-bias`'s bias in radians; `None` for every other kind.
    pub fn bearing_bias_rad(&self) -> Option<f64> {
        match self {
            FaultKind::BearingBias { bias_deg } => Some(bias_deg.to_radians()),
            _ => None,
        }
    }
}

/// Every fault kind, grouped slip, sensor, bus, process.
pub fn catalogue() -> &'static [KindInfo] {
    CATALOGUE
}

/// The names of every kind, comma separated (for error messages).
pub(crate) fn known_kinds() -> String {
    CATALOGUE
        .iter()
        .map(|info| info.name)
        .collect::<Vec<_>>()
        .join(", ")
}

impl KindInfo {
    /// The catalogue entry named `name`, if any.
    pub fn find(name: &str) -> Option<&'static KindInfo> {
        CATALOGUE.iter().find(|info| info.name == name)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fault_config::FaultConfig;
    use crate::fault_error::FaultError;
    use crate::param_checks::MAX_DELAY_TICKS;
    use crate::params::ParamValue;
    use crate::spec::parse_spec;
    use crate::test_support::seed_facts;

    /// Every entry with its parsed example.
    fn examples() -> Vec<(&'static KindInfo, FaultConfig)> {
        catalogue()
            .iter()
            .map(|info| {
                let example =
                    parse_spec(info.example_spec).unwrap_or_else(|e| panic!("{}: {e}", info.name));
                (info, example)
            })
            .collect()
    }

    /// The SPEC of `fault` with `param` set to `value` (the other parameters as printed).
    fn spec_with(fault: &FaultConfig, param: &str, value: &str) -> String {
        let printed = fault.to_string();
        let (head, params) = printed.split_once(':').unwrap_or((&printed, ""));
        let params: Vec<String> = params
            .split(',')
            .map(|pair| match pair.split_once('=') {
                Some((name, _)) if name == param => format!("{name}={value}"),
                _ => pair.to_owned(),
            })
            .collect();
        format!("{head}:{}", params.join(","))
    }

    #[test]
    fn every_entry_round_trips_spec_to_kind_to_spec() {
        for (info, fault) in examples() {
            assert_eq!(fault.kind.info(), info, "{}", info.name);
            let printed = fault.to_string();
            assert!(printed.starts_with(&format!("{}@", info.name)), "{printed}");
            // The example's own parameters print as the example wrote them.
            if let Some((_, given)) = info.example_spec.split_once(':') {
                for pair in given.split(',') {
                    assert!(printed.contains(pair), "{printed} lacks {pair}");
                }
            }
            let again = parse_spec(&printed).unwrap_or_else(|e| panic!("{printed}: {e}"));
            assert_eq!(again, fault, "{printed}");
            assert_eq!(again.to_string(), printed);
        }
    }

    #[test]
    fn every_number_parameter_has_a_range_check_that_names_it() {
        for (_, example) in examples() {
            for (param, value) in example.kind.params() {
                if !matches!(value, ParamValue::Number(_)) {
                    continue;
                }
                let spec = spec_with(&example, param, "NaN");
                let fault = parse_spec(&spec).unwrap_or_else(|e| panic!("{spec}: {e}"));
                match fault.validate() {
                    Err(FaultError::Invalid { param: named, .. }) => {
                        assert_eq!(named, param, "{spec}");
                    }
                    other => panic!("{spec}: {other:?}"),
                }
            }
        }
    }

    #[test]
    fn word_parameters_list_exactly_their_words_in_the_help_line() {
        for (info, example) in examples() {
            for (param, value) in example.kind.params() {
                if !matches!(value, ParamValue::Word(_)) {
                    continue;
                }
                let spec = spec_with(&example, param, "nonsense");
                let Err(FaultError::BadValue { reason, .. }) = parse_spec(&spec) else {
                    panic!("{spec}: a word outside the list parsed");
                };
                let words = reason
                    .strip_prefix("must be one of ")
                    .and_then(|rest| rest.split(' ').next())
                    .unwrap_or_else(|| panic!("{spec}: {reason}"));
                let help = info.param(param).map(|p| p.help).unwrap_or_default();
                assert!(
                    help.ends_with(&format!(": {words}")),
                    "{}.{param}: {help}",
                    info.name
                );
            }
        }
    }

    #[test]
    fn scenario_checks_come_from_the_entries() {
        let facts = seed_facts();
        let in_process = crate::ScenarioFacts {
            multi_process: false,
            ..facts.clone()
        };
        let mut refused = Vec::new();
        for (info, example) in examples() {
            assert_eq!(example.kind.check_scenario(&facts), Ok(()), "{}", info.name);
            if example.kind.check_scenario(&in_process).is_err() {
                refused.push(info.name);
            }
        }
        assert_eq!(refused, ["kill", "hang"]);
    }

    #[test]
    fn the_kidnap_and_factor_limits_are_what_the_help_lines_say() {
        use crate::param_checks::{
            MAX_KIDNAP_OFFSET_M, MAX_KIDNAP_TURN_DEG, MAX_MU, MAX_SENSOR_FACTOR, MAX_SPEED_BIAS_MPS,
        };
        let cases = [
            (
                "kidnap",
                "dx_m",
                format!("at most {MAX_KIDNAP_OFFSET_M:e} either way"),
            ),
            (
                "kidnap",
                "dy_m",
                format!("at most {MAX_KIDNAP_OFFSET_M:e} either way"),
            ),
            (
                "kidnap",
                "dheading_deg",
                format!("at most {MAX_KIDNAP_TURN_DEG} either way"),
            ),
            ("noise-scale", "factor", format!("<= {MAX_SENSOR_FACTOR}")),
            ("odometry-scale", "scale", format!("<= {MAX_SENSOR_FACTOR}")),
            ("patch", "mu", format!("<= {MAX_MU}")),
            ("ice", "mu", format!("<= {MAX_MU}")),
            (
                "odometry-bias",
                "v_bias_mps",
                format!("at most {MAX_SPEED_BIAS_MPS} either way"),
            ),
        ];
        for (kind, param, limit) in cases {
            let info = catalogue().iter().find(|info| info.name == kind);
            let help = info.and_then(|info| info.param(param)).map(|p| p.help);
            assert!(
                help.is_some_and(|help| help.ends_with(&limit)),
                "{kind}.{param}: {help:?} should end with {limit:?}"
            );
        }
    }

    #[test]
    fn max_delay_ticks_is_what_the_help_lines_say() {
        for info in catalogue() {
            if let Some(ticks) = info.param("ticks") {
                let range = format!("1 to {MAX_DELAY_TICKS}");
                assert!(
                    ticks.help.ends_with(&range),
                    "{}: {}",
                    info.name,
                    ticks.help
                );
            }
        }
    }
}
