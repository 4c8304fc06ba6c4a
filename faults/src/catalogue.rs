//! The catalogue of fault kinds ([`catalogue`], [`KindInfo`], [`ParamInfo`], [`FaultGroup`]):
//! every kind's name, group, one-line summary, parameters (unit, default, help) and an
//! example SPEC. `bikeloop faults` prints it.
//!
//! The catalogue is the single source of truth for the *names* of kinds and parameters,
//! for which parameters are required (no default) and for the default values: the
//! parsers ([`crate::parse_spec`], the TOML form of [`crate::FaultConfig`]) read defaults
//! from here, and reject parameters that are not listed here.
//!
//! It does not hold the typed values ([`crate::FaultKind`]) nor any validation rule.

/// The four families of faults, by who applies them.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum FaultGroup {
    /// The physical world: friction and teleportation (applied by the sim world).
    Slip,
    /// Sensor readings (applied by [`crate::SensorFaults`] in the sim node).
    Sensor,
    /// Message delivery on the bus (decided by [`crate::BusFaults`]).
    Bus,
    /// Node processes (applied by the launcher).
    Process,
}

impl FaultGroup {
    /// The group's name as printed: `slip`, `sensor`, `bus`, `process`.
    pub const fn name(self) -> &'static str {
        match self {
            FaultGroup::Slip => "slip",
            FaultGroup::Sensor => "sensor",
            FaultGroup::Bus => "bus",
            FaultGroup::Process => "process",
        }
    }
}

/// One parameter of a fault kind.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ParamInfo {
    /// Key in the scenario's `[[faults]]` table and in a SPEC (`mu`, `bias_m`).
    pub name: &'static str,
    /// Unit (`m`, `deg`, `rad/s`, `ticks`, `-` for dimensionless, empty for a word).
    pub unit: &'static str,
    /// Default value in SPEC syntax; `None` = required.
    pub default: Option<&'static str>,
    /// One line for `bikeloop faults`; for words it lists the allowed values.
    pub help: &'static str,
}

/// One fault kind as `bikeloop faults` prints it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct KindInfo {
    /// Kebab-case name (`lidar-dropout`), the `kind` key.
    pub name: &'static str,
    /// Who applies it.
    pub group: FaultGroup,
    /// Instantaneous kinds happen once at `start_s` and take no `end_s`.
    pub instantaneous: bool,
    /// One line.
    pub summary: &'static str,
    /// Parameters, in the order SPECs and tables print them.
    pub params: &'static [ParamInfo],
    /// A SPEC that parses and validates against the seed scenario.
    pub example_spec: &'static str,
}

impl KindInfo {
    /// The catalogue entry named `name`, if any.
    pub fn find(name: &str) -> Option<&'static KindInfo> {
        CATALOGUE.iter().find(|info| info.name == name)
    }

    /// The parameter named `name` of this kind, if any.
    pub fn param(&self, name: &str) -> Option<&'static ParamInfo> {
        self.params.iter().find(|param| param.name == name)
    }
}

/// Every fault kind, grouped slip, sensor, bus, process.
pub fn catalogue() -> &'static [KindInfo] {
    &CATALOGUE
}

/// The names of every kind, comma separated (for error messages).
pub(crate) fn known_kinds() -> String {
    CATALOGUE
        .iter()
        .map(|info| info.name)
        .collect::<Vec<_>>()
        .join(", ")
}

const fn required(name: &'static str, unit: &'static str, help: &'static str) -> ParamInfo {
    ParamInfo {
        name,
        unit,
        default: None,
        help,
    }
}

const fn optional(
    name: &'static str,
    unit: &'static str,
    default: &'static str,
    help: &'static str,
) -> ParamInfo {
    ParamInfo {
        name,
        unit,
        default: Some(default),
        help,
    }
}

const SENSOR_HELP: &str = "which sensor: lidar|odometry";
const TOPIC_HELP: &str = "which topic: odometry|lidar|estimate|command";
const NODE_HELP: &str = "which node: sim|estimator|planner|controller";
const PROBABILITY_HELP: &str = "probability in (0, 1]";

pub(crate) const PATCH: KindInfo = KindInfo {
    name: "patch",
    group: FaultGroup::Slip,
    instantaneous: false,
    summary: "an axis-aligned rectangle of the floor gets friction mu during the window",
    params: &[
        required("x_m", "m", "centre x in the world frame"),
        required("y_m", "m", "centre y in the world frame"),
        optional("half_x_m", "m", "2", "half length along world x"),
        optional("half_y_m", "m", "2", "half length along world y"),
        optional("mu", "-", "0.3", "friction coefficient on the patch, > 0"),
    ],
    example_spec: "patch@10..40:x_m=20,y_m=10,mu=0.3",
};

pub(crate) const ICE: KindInfo = KindInfo {
    name: "ice",
    group: FaultGroup::Slip,
    instantaneous: false,
    summary: "the floor's friction becomes mu everywhere during the window",
    params: &[optional(
        "mu",
        "-",
        "0.2",
        "friction coefficient everywhere, > 0",
    )],
    example_spec: "ice@30..40:mu=0.2",
};

pub(crate) const GRIP_LOSS: KindInfo = KindInfo {
    name: "grip-loss",
    group: FaultGroup::Slip,
    instantaneous: false,
    summary: "one axle's friction is multiplied by scale during the window",
    params: &[
        required("axle", "", "which axle: front|rear"),
        optional("scale", "-", "0.5", "friction multiplier in (0, 1)"),
    ],
    example_spec: "grip-loss@20..30:axle=rear,scale=0.3",
};

pub(crate) const WHEEL_SPIN: KindInfo = KindInfo {
    name: "wheel-spin",
    group: FaultGroup::Slip,
    instantaneous: false,
    summary: "the driven rear wheel's friction is multiplied by scale: it spins, the encoder over-reads",
    params: &[optional(
        "scale",
        "-",
        "0.1",
        "rear-axle friction multiplier in (0, 1)",
    )],
    example_spec: "wheel-spin@20..22",
};

pub(crate) const KIDNAP: KindInfo = KindInfo {
    name: "kidnap",
    group: FaultGroup::Slip,
    instantaneous: true,
    summary: "at start_s the robot is moved by this offset in the world frame",
    params: &[
        optional("dx_m", "m", "0", "offset along world x"),
        optional("dy_m", "m", "0", "offset along world y"),
        optional(
            "dheading_deg",
            "deg",
            "0",
            "heading change, counter-clockwise",
        ),
    ],
    example_spec: "kidnap@30:dx_m=5",
};

pub(crate) const LIDAR_DROPOUT: KindInfo = KindInfo {
    name: "lidar-dropout",
    group: FaultGroup::Sensor,
    instantaneous: false,
    summary: "no lidar scan is delivered during the window",
    params: &[],
    example_spec: "lidar-dropout@20..25",
};

pub(crate) const RANGE_BIAS: KindInfo = KindInfo {
    name: "range-bias",
    group: FaultGroup::Sensor,
    instantaneous: false,
    summary: "every observed range is offset by bias_m",
    params: &[required("bias_m", "m", "added to every range, non-zero")],
    example_spec: "range-bias@10..20:bias_m=0.5",
};

pub(crate) const BEARING_BIAS: KindInfo = KindInfo {
    name: "bearing-bias",
    group: FaultGroup::Sensor,
    instantaneous: false,
    summary: "every observed bearing is offset by bias_deg",
    params: &[required(
        "bias_deg",
        "deg",
        "added to every bearing, non-zero, |bias| < 180",
    )],
    example_spec: "bearing-bias@10..20:bias_deg=5",
};

pub(crate) const NOISE_SCALE: KindInfo = KindInfo {
    name: "noise-scale",
    group: FaultGroup::Sensor,
    instantaneous: false,
    summary: "extra zero-mean Gaussian noise so that the sensor's total std is factor x nominal",
    params: &[
        required("sensor", "", SENSOR_HELP),
        optional("factor", "-", "3", "total std / nominal std, > 1"),
    ],
    example_spec: "noise-scale@10..20:sensor=lidar,factor=3",
};

pub(crate) const OUTLIERS: KindInfo = KindInfo {
    name: "outliers",
    group: FaultGroup::Sensor,
    instantaneous: false,
    summary: "each observation's range is replaced, with a probability, by a uniform spurious range",
    params: &[
        optional("probability", "-", "0.1", PROBABILITY_HELP),
        optional(
            "max_range_m",
            "m",
            "50",
            "spurious ranges are uniform in [0, max_range_m) (default: the seed lidar's range)",
        ),
    ],
    example_spec: "outliers@10..40:probability=0.1",
};

pub(crate) const LANDMARK_MISSING: KindInfo = KindInfo {
    name: "landmark-missing",
    group: FaultGroup::Sensor,
    instantaneous: false,
    summary: "one landmark is never observed during the window",
    params: &[required(
        "id",
        "id",
        "landmark id (0-based, as in the scenario)",
    )],
    example_spec: "landmark-missing@0..60:id=2",
};

pub(crate) const GHOST: KindInfo = KindInfo {
    name: "ghost",
    group: FaultGroup::Sensor,
    instantaneous: false,
    summary: "per scan, with a probability, one real observation is duplicated with another landmark's id",
    params: &[optional("probability", "-", "0.2", PROBABILITY_HELP)],
    example_spec: "ghost@10..30:probability=0.2",
};

pub(crate) const ODOMETRY_SCALE: KindInfo = KindInfo {
    name: "odometry-scale",
    group: FaultGroup::Sensor,
    instantaneous: false,
    summary: "the encoder speed is multiplied by scale",
    params: &[optional(
        "scale",
        "-",
        "1.05",
        "speed multiplier, > 0 and != 1",
    )],
    example_spec: "odometry-scale@0..60:scale=1.05",
};

pub(crate) const ODOMETRY_BIAS: KindInfo = KindInfo {
    name: "odometry-bias",
    group: FaultGroup::Sensor,
    instantaneous: false,
    summary: "the encoder speed is offset by v_bias_mps",
    params: &[required(
        "v_bias_mps",
        "m/s",
        "added to the speed, non-zero",
    )],
    example_spec: "odometry-bias@10..20:v_bias_mps=0.1",
};

pub(crate) const GYRO_BIAS: KindInfo = KindInfo {
    name: "gyro-bias",
    group: FaultGroup::Sensor,
    instantaneous: false,
    summary: "the gyro turn rate is offset by bias_radps",
    params: &[required(
        "bias_radps",
        "rad/s",
        "added to the turn rate, non-zero",
    )],
    example_spec: "gyro-bias@10..20:bias_radps=0.02",
};

pub(crate) const STUCK: KindInfo = KindInfo {
    name: "stuck",
    group: FaultGroup::Sensor,
    instantaneous: false,
    summary: "the sensor repeats its last value from before the window",
    params: &[required("sensor", "", SENSOR_HELP)],
    example_spec: "stuck@10..15:sensor=odometry",
};

pub(crate) const LATENCY: KindInfo = KindInfo {
    name: "latency",
    group: FaultGroup::Sensor,
    instantaneous: false,
    summary: "the sensor's values are delivered `ticks` control ticks late during the window",
    params: &[
        required("sensor", "", SENSOR_HELP),
        optional("ticks", "ticks", "5", "delay in control ticks, 1 to 1000"),
    ],
    example_spec: "latency@10..20:sensor=lidar,ticks=5",
};

pub(crate) const DROP: KindInfo = KindInfo {
    name: "drop",
    group: FaultGroup::Bus,
    instantaneous: false,
    summary: "messages on one topic are dropped with a probability",
    params: &[
        required("topic", "", TOPIC_HELP),
        optional("probability", "-", "0.2", PROBABILITY_HELP),
    ],
    example_spec: "drop@10..30:topic=odometry,probability=0.2",
};

pub(crate) const DELAY: KindInfo = KindInfo {
    name: "delay",
    group: FaultGroup::Bus,
    instantaneous: false,
    summary: "messages on one topic are delivered `ticks` control ticks late",
    params: &[
        required("topic", "", TOPIC_HELP),
        optional("ticks", "ticks", "5", "delay in control ticks, 1 to 1000"),
    ],
    example_spec: "delay@10..20:topic=estimate,ticks=3",
};

pub(crate) const KILL: KindInfo = KindInfo {
    name: "kill",
    group: FaultGroup::Process,
    instantaneous: true,
    summary: "at start_s the node's process is killed (multi-process runs only)",
    params: &[required("node", "", NODE_HELP)],
    example_spec: "kill@12:node=estimator",
};

pub(crate) const HANG: KindInfo = KindInfo {
    name: "hang",
    group: FaultGroup::Process,
    instantaneous: false,
    summary: "the node stops answering during the window (multi-process runs only)",
    params: &[required("node", "", NODE_HELP)],
    example_spec: "hang@12..20:node=planner",
};

static CATALOGUE: [KindInfo; 21] = [
    PATCH,
    ICE,
    GRIP_LOSS,
    WHEEL_SPIN,
    KIDNAP,
    LIDAR_DROPOUT,
    RANGE_BIAS,
    BEARING_BIAS,
    NOISE_SCALE,
    OUTLIERS,
    LANDMARK_MISSING,
    GHOST,
    ODOMETRY_SCALE,
    ODOMETRY_BIAS,
    GYRO_BIAS,
    STUCK,
    LATENCY,
    DROP,
    DELAY,
    KILL,
    HANG,
];

#[cfg(test)]
mod tests {
    use std::collections::BTreeSet;

    use super::*;
    use crate::fault_schedule::FaultSchedule;
    use crate::params::ParamValue;
    use crate::spec::parse_spec;
    use crate::test_support::{expected_name, one_of_each_kind, seed_facts};

    #[test]
    fn every_example_parses_to_its_own_kind_and_validates_on_the_seed_scenario() {
        for info in catalogue() {
            let fault = parse_spec(info.example_spec)
                .unwrap_or_else(|e| panic!("{}: example does not parse: {e}", info.name));
            assert_eq!(fault.kind.name(), info.name);
            assert_eq!(expected_name(&fault.kind), info.name);
            FaultSchedule::new(vec![fault])
                .validate(&seed_facts())
                .unwrap_or_else(|e| panic!("{}: example does not validate: {e}", info.name));
        }
    }

    #[test]
    fn every_variant_is_in_the_catalogue_once_with_matching_flags() {
        let kinds = one_of_each_kind();
        assert_eq!(kinds.len(), catalogue().len());
        let mut seen = BTreeSet::new();
        for kind in &kinds {
            let name = expected_name(kind);
            let info = KindInfo::find(name)
                .unwrap_or_else(|| panic!("variant {kind:?} ({name}) is not in the catalogue"));
            assert_eq!(
                kind.info(),
                info,
                "{name}: FaultKind::info points elsewhere"
            );
            assert_eq!(kind.is_instantaneous(), info.instantaneous);
            assert!(seen.insert(name), "{name} twice in the fixture");
        }
        let names: BTreeSet<_> = catalogue().iter().map(|info| info.name).collect();
        assert_eq!(
            names.len(),
            catalogue().len(),
            "duplicate names in the catalogue"
        );
        // The issue: only kidnap and kill are instantaneous.
        let instantaneous: Vec<_> = catalogue()
            .iter()
            .filter(|info| info.instantaneous)
            .map(|info| info.name)
            .collect();
        assert_eq!(instantaneous, ["kidnap", "kill"]);
    }

    #[test]
    fn params_print_in_catalogue_order_and_names_are_unique() {
        for kind in one_of_each_kind() {
            let info = kind.info();
            let printed: Vec<_> = kind.params().iter().map(|(name, _)| *name).collect();
            let listed: Vec<_> = info.params.iter().map(|p| p.name).collect();
            assert_eq!(printed, listed, "{}", info.name);
            let distinct: BTreeSet<_> = listed.iter().collect();
            assert_eq!(distinct.len(), listed.len(), "{}", info.name);
        }
    }

    #[test]
    fn defaults_are_what_the_parsers_fill_in() {
        for info in catalogue() {
            // Only the required parameters, taken from the example.
            let example = parse_spec(info.example_spec).unwrap_or_else(|e| panic!("{e}"));
            let required: Vec<String> = example
                .kind
                .params()
                .iter()
                .filter(|(name, _)| info.param(name).is_some_and(|p| p.default.is_none()))
                .map(|(name, value)| format!("{name}={value}"))
                .collect();
            let window = if info.instantaneous { "5" } else { "5..6" };
            let spec = if required.is_empty() {
                format!("{}@{window}", info.name)
            } else {
                format!("{}@{window}:{}", info.name, required.join(","))
            };
            let parsed = parse_spec(&spec).unwrap_or_else(|e| panic!("{spec}: {e}"));
            for (name, value) in parsed.kind.params() {
                let Some(default) = info.param(name).and_then(|p| p.default) else {
                    continue;
                };
                let expected = match value {
                    ParamValue::Number(_) => ParamValue::Number(default.parse().unwrap()),
                    ParamValue::Count(_) => ParamValue::Count(default.parse().unwrap()),
                    ParamValue::Word(_) => ParamValue::Word(default),
                };
                assert_eq!(value, expected, "{}.{name}", info.name);
            }
        }
        // Spot checks against the brief.
        assert_eq!(
            parse_spec("wheel-spin@1..2").unwrap().kind,
            crate::FaultKind::WheelSpin { scale: 0.1 }
        );
    }

    #[test]
    fn every_param_has_a_help_line_and_words_list_their_values() {
        for info in catalogue() {
            assert!(!info.summary.is_empty(), "{}", info.name);
            for param in info.params {
                assert!(!param.help.is_empty(), "{}.{}", info.name, param.name);
                if param.unit.is_empty() {
                    assert!(param.help.contains('|'), "{}.{}", info.name, param.name);
                }
            }
        }
    }
}
