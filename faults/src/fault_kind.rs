//! [`FaultKind`]: what a fault does, with its typed parameters, and the enumerated
//! parameter types ([`Axle`], [`Sensor`], [`BusTopic`], [`Node`]).
//!
//! Units are in the field names. Angles are in degrees here (`*_deg`) because this is the
//! user's configuration; [`FaultKind::bearing_bias_rad`] and the appliers convert.
//!
//! This file maps kinds to and from their parameters and checks each parameter's range
//! on its own; checks that need the scenario (landmark ids, time limit, process mode) are
//! in [`crate::FaultSchedule::validate`]. The catalogue of names and defaults is
//! [`crate::catalogue`].

use crate::catalogue::{self, KindInfo};
use crate::fault_error::FaultError;
use crate::params::{ParamValue, Params, Word};

/// Largest accepted `ticks` of `latency` and `delay` (20 s at 50 Hz): bounds the queues.
pub const MAX_DELAY_TICKS: u64 = 1000;

/// What a fault does. Kebab-case names (`lidar-dropout`) in TOML and SPECs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum FaultKind {
    /// `patch`: an axis-aligned rectangle of the floor gets friction `mu` in the window.
    Patch {
        /// Centre x, world frame \[m\].
        x_m: f64,
        /// Centre y, world frame \[m\].
        y_m: f64,
        /// Half length along world x \[m\].
        half_x_m: f64,
        /// Half length along world y \[m\].
        half_y_m: f64,
        /// Friction coefficient on the patch \[-\].
        mu: f64,
    },
    /// `ice`: the floor's friction becomes `mu` everywhere in the window.
    Ice {
        /// Friction coefficient everywhere \[-\].
        mu: f64,
    },
    /// `grip-loss`: one axle's friction × `scale` in the window.
    GripLoss {
        /// Which axle.
        axle: Axle,
        /// Friction multiplier in (0, 1) \[-\].
        scale: f64,
    },
    /// `wheel-spin`: the driven rear wheel's friction × `scale`: it spins, the encoder over-reads.
    WheelSpin {
        /// Rear-axle friction multiplier in (0, 1) \[-\].
        scale: f64,
    },
    /// `kidnap` (instantaneous): at `start_s` the robot is moved by this offset, world frame.
    Kidnap {
        /// Offset along world x \[m\].
        dx_m: f64,
        /// Offset along world y \[m\].
        dy_m: f64,
        /// Heading change, counter-clockwise \[deg\].
        dheading_deg: f64,
    },
    /// `lidar-dropout`: no scan is delivered in the window.
    LidarDropout,
    /// `range-bias`: every observed range + `bias_m`.
    RangeBias {
        /// Added to every range \[m\].
        bias_m: f64,
    },
    /// `bearing-bias`: every observed bearing + `bias_deg` (wrapped).
    BearingBias {
        /// Added to every bearing \[deg\].
        bias_deg: f64,
    },
    /// `noise-scale`: extra zero-mean Gaussian noise, total std = `factor` × nominal std.
    NoiseScale {
        /// Which sensor.
        sensor: Sensor,
        /// Total std over nominal std, > 1 \[-\].
        factor: f64,
    },
    /// `outliers`: each observation's range, with `probability`, becomes uniform in
    /// \[0, `max_range_m`).
    Outliers {
        /// Per observation, in (0, 1] \[-\].
        probability: f64,
        /// Upper end of the spurious ranges \[m\].
        max_range_m: f64,
    },
    /// `landmark-missing`: landmark `id` is never observed in the window.
    LandmarkMissing {
        /// The landmark's id.
        id: usize,
    },
    /// `ghost`: per scan, with `probability`, one real observation is duplicated under
    /// another existing landmark's id.
    Ghost {
        /// Per scan, in (0, 1] \[-\].
        probability: f64,
    },
    /// `odometry-scale`: speed × `scale`.
    OdometryScale {
        /// Speed multiplier \[-\].
        scale: f64,
    },
    /// `odometry-bias`: speed + `v_bias_mps`.
    OdometryBias {
        /// Added to the speed \[m/s\].
        v_bias_mps: f64,
    },
    /// `gyro-bias`: turn rate + `bias_radps`.
    GyroBias {
        /// Added to the turn rate \[rad/s\].
        bias_radps: f64,
    },
    /// `stuck`: the sensor repeats its last value from before the window.
    Stuck {
        /// Which sensor.
        sensor: Sensor,
    },
    /// `latency`: the sensor's values arrive `ticks` control ticks late in the window.
    Latency {
        /// Which sensor.
        sensor: Sensor,
        /// Delay \[control ticks\].
        ticks: u64,
    },
    /// `drop`: messages on `topic` are dropped with `probability`.
    Drop {
        /// Which topic.
        topic: BusTopic,
        /// Per message, in (0, 1] \[-\].
        probability: f64,
    },
    /// `delay`: messages on `topic` are delivered `ticks` control ticks late.
    Delay {
        /// Which topic.
        topic: BusTopic,
        /// Delay \[control ticks\].
        ticks: u64,
    },
    /// `kill` (instantaneous): at `start_s` the node's process is killed.
    Kill {
        /// Which node.
        node: Node,
    },
    /// `hang`: the node stops answering in the window.
    Hang {
        /// Which node.
        node: Node,
    },
}

/// An axle of the bicycle robot.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Axle {
    /// The steered front axle.
    Front,
    /// The driven rear axle.
    Rear,
}

/// A sensor whose readings a fault alters.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Sensor {
    /// The range-bearing landmark scan.
    Lidar,
    /// Wheel-encoder speed and gyro turn rate.
    Odometry,
}

/// A bus topic that `drop` and `delay` act on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum BusTopic {
    /// Odometry from the sim.
    Odometry,
    /// Lidar scans from the sim.
    Lidar,
    /// Pose estimates from the estimator.
    Estimate,
    /// Commands from the controller.
    Command,
}

/// A node process that `kill` and `hang` act on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Node {
    /// The simulator.
    Sim,
    /// The EKF.
    Estimator,
    /// The planner.
    Planner,
    /// The path follower.
    Controller,
}

impl Word for Axle {
    const ALL: &'static [Self] = &[Axle::Front, Axle::Rear];
    fn word(self) -> &'static str {
        self.name()
    }
}

impl Word for Sensor {
    const ALL: &'static [Self] = &[Sensor::Lidar, Sensor::Odometry];
    fn word(self) -> &'static str {
        self.name()
    }
}

impl Word for BusTopic {
    const ALL: &'static [Self] = &[
        BusTopic::Odometry,
        BusTopic::Lidar,
        BusTopic::Estimate,
        BusTopic::Command,
    ];
    fn word(self) -> &'static str {
        self.name()
    }
}

impl Word for Node {
    const ALL: &'static [Self] = &[Node::Sim, Node::Estimator, Node::Planner, Node::Controller];
    fn word(self) -> &'static str {
        self.name()
    }
}

impl Axle {
    /// `front` or `rear`.
    pub const fn name(self) -> &'static str {
        match self {
            Axle::Front => "front",
            Axle::Rear => "rear",
        }
    }
}

impl Sensor {
    /// `lidar` or `odometry`.
    pub const fn name(self) -> &'static str {
        match self {
            Sensor::Lidar => "lidar",
            Sensor::Odometry => "odometry",
        }
    }
}

impl BusTopic {
    /// Every topic a bus fault can name.
    pub const ALL: [BusTopic; 4] = [
        BusTopic::Odometry,
        BusTopic::Lidar,
        BusTopic::Estimate,
        BusTopic::Command,
    ];

    /// `odometry`, `lidar`, `estimate` or `command`.
    pub const fn name(self) -> &'static str {
        match self {
            BusTopic::Odometry => "odometry",
            BusTopic::Lidar => "lidar",
            BusTopic::Estimate => "estimate",
            BusTopic::Command => "command",
        }
    }
}

impl Node {
    /// `sim`, `estimator`, `planner` or `controller`.
    pub const fn name(self) -> &'static str {
        match self {
            Node::Sim => "sim",
            Node::Estimator => "estimator",
            Node::Planner => "planner",
            Node::Controller => "controller",
        }
    }
}

/// A parameter that is out of range: which one and why (made a [`FaultError`] by the caller).
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Violation {
    pub(crate) param: &'static str,
    pub(crate) reason: String,
}

impl FaultKind {
    /// The kind's catalogue entry (name, group, parameters, defaults, example).
    pub fn info(&self) -> &'static KindInfo {
        match self {
            FaultKind::Patch { .. } => &catalogue::PATCH,
            FaultKind::Ice { .. } => &catalogue::ICE,
            FaultKind::GripLoss { .. } => &catalogue::GRIP_LOSS,
            FaultKind::WheelSpin { .. } => &catalogue::WHEEL_SPIN,
            FaultKind::Kidnap { .. } => &catalogue::KIDNAP,
            FaultKind::LidarDropout => &catalogue::LIDAR_DROPOUT,
            FaultKind::RangeBias { .. } => &catalogue::RANGE_BIAS,
            FaultKind::BearingBias { .. } => &catalogue::BEARING_BIAS,
            FaultKind::NoiseScale { .. } => &catalogue::NOISE_SCALE,
            FaultKind::Outliers { .. } => &catalogue::OUTLIERS,
            FaultKind::LandmarkMissing { .. } => &catalogue::LANDMARK_MISSING,
            FaultKind::Ghost { .. } => &catalogue::GHOST,
            FaultKind::OdometryScale { .. } => &catalogue::ODOMETRY_SCALE,
            FaultKind::OdometryBias { .. } => &catalogue::ODOMETRY_BIAS,
            FaultKind::GyroBias { .. } => &catalogue::GYRO_BIAS,
            FaultKind::Stuck { .. } => &catalogue::STUCK,
            FaultKind::Latency { .. } => &catalogue::LATENCY,
            FaultKind::Drop { .. } => &catalogue::DROP,
            FaultKind::Delay { .. } => &catalogue::DELAY,
            FaultKind::Kill { .. } => &catalogue::KILL,
            FaultKind::Hang { .. } => &catalogue::HANG,
        }
    }

    /// The kebab-case name (`lidar-dropout`).
    pub fn name(&self) -> &'static str {
        self.info().name
    }

    /// Who applies it.
    pub fn group(&self) -> catalogue::FaultGroup {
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

    /// The parameters with their values, in catalogue order.
    pub fn params(&self) -> Vec<(&'static str, ParamValue)> {
        use ParamValue::{Count, Number, Word};
        match *self {
            FaultKind::Patch {
                x_m,
                y_m,
                half_x_m,
                half_y_m,
                mu,
            } => vec![
                ("x_m", Number(x_m)),
                ("y_m", Number(y_m)),
                ("half_x_m", Number(half_x_m)),
                ("half_y_m", Number(half_y_m)),
                ("mu", Number(mu)),
            ],
            FaultKind::Ice { mu } => vec![("mu", Number(mu))],
            FaultKind::GripLoss { axle, scale } => {
                vec![("axle", Word(axle.name())), ("scale", Number(scale))]
            }
            FaultKind::WheelSpin { scale } => vec![("scale", Number(scale))],
            FaultKind::Kidnap {
                dx_m,
                dy_m,
                dheading_deg,
            } => vec![
                ("dx_m", Number(dx_m)),
                ("dy_m", Number(dy_m)),
                ("dheading_deg", Number(dheading_deg)),
            ],
            FaultKind::LidarDropout => vec![],
            FaultKind::RangeBias { bias_m } => vec![("bias_m", Number(bias_m))],
            FaultKind::BearingBias { bias_deg } => vec![("bias_deg", Number(bias_deg))],
            FaultKind::NoiseScale { sensor, factor } => {
                vec![("sensor", Word(sensor.name())), ("factor", Number(factor))]
            }
            FaultKind::Outliers {
                probability,
                max_range_m,
            } => vec![
                ("probability", Number(probability)),
                ("max_range_m", Number(max_range_m)),
            ],
            FaultKind::LandmarkMissing { id } => vec![("id", Count(id as u64))],
            FaultKind::Ghost { probability } => vec![("probability", Number(probability))],
            FaultKind::OdometryScale { scale } => vec![("scale", Number(scale))],
            FaultKind::OdometryBias { v_bias_mps } => vec![("v_bias_mps", Number(v_bias_mps))],
            FaultKind::GyroBias { bias_radps } => vec![("bias_radps", Number(bias_radps))],
            FaultKind::Stuck { sensor } => vec![("sensor", Word(sensor.name()))],
            FaultKind::Latency { sensor, ticks } => {
                vec![("sensor", Word(sensor.name())), ("ticks", Count(ticks))]
            }
            FaultKind::Drop { topic, probability } => vec![
                ("topic", Word(topic.name())),
                ("probability", Number(probability)),
            ],
            FaultKind::Delay { topic, ticks } => {
                vec![("topic", Word(topic.name())), ("ticks", Count(ticks))]
            }
            FaultKind::Kill { node } | FaultKind::Hang { node } => {
                vec![("node", Word(node.name()))]
            }
        }
    }

    /// The kind `info` with its parameters read from `params` (defaults filled in).
    pub(crate) fn from_params(info: &'static KindInfo, p: &Params) -> Result<Self, FaultError> {
        let kind = match info.name {
            "patch" => FaultKind::Patch {
                x_m: p.number("x_m")?,
                y_m: p.number("y_m")?,
                half_x_m: p.number("half_x_m")?,
                half_y_m: p.number("half_y_m")?,
                mu: p.number("mu")?,
            },
            "ice" => FaultKind::Ice {
                mu: p.number("mu")?,
            },
            "grip-loss" => FaultKind::GripLoss {
                axle: p.word("axle")?,
                scale: p.number("scale")?,
            },
            "wheel-spin" => FaultKind::WheelSpin {
                scale: p.number("scale")?,
            },
            "kidnap" => FaultKind::Kidnap {
                dx_m: p.number("dx_m")?,
                dy_m: p.number("dy_m")?,
                dheading_deg: p.number("dheading_deg")?,
            },
            "lidar-dropout" => FaultKind::LidarDropout,
            "range-bias" => FaultKind::RangeBias {
                bias_m: p.number("bias_m")?,
            },
            "bearing-bias" => FaultKind::BearingBias {
                bias_deg: p.number("bias_deg")?,
            },
            "noise-scale" => FaultKind::NoiseScale {
                sensor: p.word("sensor")?,
                factor: p.number("factor")?,
            },
            "outliers" => FaultKind::Outliers {
                probability: p.number("probability")?,
                max_range_m: p.number("max_range_m")?,
            },
            "landmark-missing" => {
                let id = p.count("id")?;
                FaultKind::LandmarkMissing {
                    id: usize::try_from(id).map_err(|_| FaultError::BadValue {
                        kind: info.name,
                        param: "id".to_owned(),
                        reason: format!("is too large (got {id})"),
                    })?,
                }
            }
            "ghost" => FaultKind::Ghost {
                probability: p.number("probability")?,
            },
            "odometry-scale" => FaultKind::OdometryScale {
                scale: p.number("scale")?,
            },
            "odometry-bias" => FaultKind::OdometryBias {
                v_bias_mps: p.number("v_bias_mps")?,
            },
            "gyro-bias" => FaultKind::GyroBias {
                bias_radps: p.number("bias_radps")?,
            },
            "stuck" => FaultKind::Stuck {
                sensor: p.word("sensor")?,
            },
            "latency" => FaultKind::Latency {
                sensor: p.word("sensor")?,
                ticks: p.count("ticks")?,
            },
            "drop" => FaultKind::Drop {
                topic: p.word("topic")?,
                probability: p.number("probability")?,
            },
            "delay" => FaultKind::Delay {
                topic: p.word("topic")?,
                ticks: p.count("ticks")?,
            },
            "kill" => FaultKind::Kill {
                node: p.word("node")?,
            },
            "hang" => FaultKind::Hang {
                node: p.word("node")?,
            },
            // Only reachable if the catalogue gains a kind this match lacks; the
            // catalogue test parses every example and would fail.
            other => {
                return Err(FaultError::UnknownKind {
                    kind: other.to_owned(),
                    known: catalogue::known_kinds(),
                });
            }
        };
        Ok(kind)
    }

    /// Checks each parameter's range on its own (finite, probabilities, no-op values).
    pub(crate) fn check_params(&self) -> Result<(), Violation> {
        match *self {
            FaultKind::Patch {
                x_m,
                y_m,
                half_x_m,
                half_y_m,
                mu,
            } => {
                finite("x_m", x_m)?;
                finite("y_m", y_m)?;
                positive("half_x_m", half_x_m)?;
                positive("half_y_m", half_y_m)?;
                positive("mu", mu)
            }
            FaultKind::Ice { mu } => positive("mu", mu),
            FaultKind::GripLoss { scale, .. } | FaultKind::WheelSpin { scale } => {
                if scale > 0.0 && scale < 1.0 {
                    Ok(())
                } else {
                    Err(violation(
                        "scale",
                        format!("must be in (0, 1) (got {scale}); 1 would do nothing"),
                    ))
                }
            }
            FaultKind::Kidnap {
                dx_m,
                dy_m,
                dheading_deg,
            } => {
                finite("dx_m", dx_m)?;
                finite("dy_m", dy_m)?;
                finite("dheading_deg", dheading_deg)?;
                if dx_m == 0.0 && dy_m == 0.0 && dheading_deg == 0.0 {
                    Err(violation(
                        "dx_m, dy_m and dheading_deg",
                        "are all 0: the kidnap would not move the robot".to_owned(),
                    ))
                } else {
                    Ok(())
                }
            }
            FaultKind::LidarDropout
            | FaultKind::LandmarkMissing { .. }
            | FaultKind::Stuck { .. }
            | FaultKind::Kill { .. }
            | FaultKind::Hang { .. } => Ok(()),
            FaultKind::RangeBias { bias_m } => non_zero("bias_m", bias_m),
            FaultKind::BearingBias { bias_deg } => {
                non_zero("bias_deg", bias_deg)?;
                if bias_deg.abs() < 180.0 {
                    Ok(())
                } else {
                    Err(violation(
                        "bias_deg",
                        format!("must be in (-180, 180) (got {bias_deg})"),
                    ))
                }
            }
            FaultKind::NoiseScale { factor, .. } => {
                if factor.is_finite() && factor > 1.0 {
                    Ok(())
                } else {
                    Err(violation(
                        "factor",
                        format!("must be finite and > 1 (got {factor}); 1 would do nothing"),
                    ))
                }
            }
            FaultKind::Outliers {
                probability,
                max_range_m,
            } => {
                unit_probability("probability", probability)?;
                positive("max_range_m", max_range_m)
            }
            FaultKind::Ghost { probability } | FaultKind::Drop { probability, .. } => {
                unit_probability("probability", probability)
            }
            FaultKind::OdometryScale { scale } => {
                positive("scale", scale)?;
                if scale == 1.0 {
                    Err(violation(
                        "scale",
                        "must not be 1 (a scale of 1 would do nothing)".to_owned(),
                    ))
                } else {
                    Ok(())
                }
            }
            FaultKind::OdometryBias { v_bias_mps } => non_zero("v_bias_mps", v_bias_mps),
            FaultKind::GyroBias { bias_radps } => non_zero("bias_radps", bias_radps),
            FaultKind::Latency { ticks, .. } | FaultKind::Delay { ticks, .. } => {
                if (1..=MAX_DELAY_TICKS).contains(&ticks) {
                    Ok(())
                } else {
                    Err(violation(
                        "ticks",
                        format!("must be in [1, {MAX_DELAY_TICKS}] (got {ticks})"),
                    ))
                }
            }
        }
    }
}

fn violation(param: &'static str, reason: String) -> Violation {
    Violation { param, reason }
}

fn finite(param: &'static str, value: f64) -> Result<(), Violation> {
    if value.is_finite() {
        Ok(())
    } else {
        Err(violation(param, format!("must be finite (got {value})")))
    }
}

fn positive(param: &'static str, value: f64) -> Result<(), Violation> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(violation(
            param,
            format!("must be finite and > 0 (got {value})"),
        ))
    }
}

fn non_zero(param: &'static str, value: f64) -> Result<(), Violation> {
    if value.is_finite() && value != 0.0 {
        Ok(())
    } else {
        Err(violation(
            param,
            format!("must be finite and non-zero (got {value}); 0 would do nothing"),
        ))
    }
}

fn unit_probability(param: &'static str, value: f64) -> Result<(), Violation> {
    if value > 0.0 && value <= 1.0 {
        Ok(())
    } else {
        Err(violation(
            param,
            format!("must be in (0, 1] (got {value}); 0 would do nothing"),
        ))
    }
}
