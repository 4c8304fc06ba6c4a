//! The scenario's `[estimator]` section ([`EstimatorConfig`]), the number-or-list
//! per-landmark variance ([`PerLandmark`]) and the serde form of [`Gate`] (a probability
//! or `"off"`); their error is [`ConfigError`] (`config_error.rs`, which the divergence
//! section's checks share).
//!
//! It only parses and validates values; it does not read files (the caller owns the
//! TOML document) and does not decide precedence between sources of noise (that is
//! [`crate::replay::ResolvedNoise::resolve`]).
//!
//! ```toml
//! [estimator]
//! initial_covariance = [1.0, 1.0, 0.1]   # diag of P0: m^2, m^2, rad^2  (seed)
//! initial_error = "drawn"   # simulated runs start the filter at a draw from N(start, P0);
//!                           # "zero" = exactly at the true start (the seed)
//! v_var = 0.01          # odometry speed variance (m/s)^2     (seed Q)
//! om_var = 0.25         # odometry turn-rate variance (rad/s)^2
//! r_var = [0.01, 0.01, 0.01, 0.09, 0.09, 0.09]   # m^2: a number (all landmarks) or one per landmark
//! b_var = 0.25          # bearing variance rad^2 (number or list, like r_var)
//! gate = "inflate"      # the soft adaptive 99 % gate (default); 0.99 = the hard 99 % gate,
//!                       # "off" = no gating (the seed); { inflate = 0.99, reject = 0.999999,
//!                       # adaptive = true } = the soft gate spelt out (reject optional)
//! lidar_offset_m = 0.0  # d
//! ```

pub use crate::limits::{MAX_STD, MAX_VARIANCE};
use std::fmt;

use nalgebra::{Matrix3, Vector3};
use serde::de::{self, Deserializer, SeqAccess, Visitor};
use serde::ser::{SerializeSeq, Serializer};
use serde::{Deserialize, Serialize};

pub use crate::config_error::ConfigError;
use crate::ekf::{EkfParams, Gate};
use crate::model_config::validate_models;
pub use crate::model_config::{CorrelatedNoiseConfig, OdometryModelConfig, RangeConfig};

/// The `[estimator]` section of a scenario. Names of the variances mirror the
/// seed's `.mat` variables (`v_var`, `om_var`, `r_var`, `b_var`) on purpose.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct EstimatorConfig {
    /// Diagonal of the initial covariance P0: [m², m², rad²].
    pub initial_covariance: [f64; 3],
    /// Where a simulated run starts the filter: a draw from N(true start, P0) or the true
    /// start itself. Replays start at the dataset's first true pose either way.
    pub initial_error: InitialError,
    /// Odometry speed noise variance \[(m/s)²\].
    pub v_var: f64,
    /// Odometry turn-rate noise variance \[(rad/s)²\].
    pub om_var: f64,
    /// Range noise variance \[m²\], one number for all landmarks or one per landmark.
    pub r_var: PerLandmark,
    /// Bearing noise variance \[rad²\], one number for all landmarks or one per landmark.
    pub b_var: PerLandmark,
    /// What to do with observations of large NIS: the soft adaptive gate (default), a
    /// hard chi-square gate, or nothing.
    pub gate: Gate,
    /// Distance of the lidar ahead of the robot centre \[m\] (`d`).
    pub lidar_offset_m: f64,
    /// When the filter counts as diverged, and when it may re-initialise from the lidar.
    pub divergence: crate::divergence::DivergenceConfig,
    /// Whether to estimate an odometry scale factor as a fourth state.
    pub odometry_scale: OdometryScaleConfig,
    /// What the sensor's range is: the Euclidean distance (default) or a camera's depth,
    /// with a scale and an offset ([`crate::model_config`]).
    pub range: RangeConfig,
    /// How the robot follows its odometry: a delay and a turn-rate scale (none by default).
    pub odometry: OdometryModelConfig,
    /// Measurement errors that persist over seconds, as considered states (none by default).
    pub correlated_noise: CorrelatedNoiseConfig,
}

/// `estimator.initial_error`: how far from the true start a simulated run's filter begins.
///
/// P0 claims that the initial estimate is off by a draw from N(0, P0). Starting every
/// Monte-Carlo run exactly at the truth makes that claim false, and the first seconds of
/// every run underconfident; so the default draws the initial estimate from N(start, P0),
/// one seeded draw per run (the scenario seed, its own noise stream), x, y then heading.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum InitialError {
    /// A draw from N(0, P0) added to the true start (default).
    #[default]
    Drawn,
    /// No error: the filter starts at the true start pose (the seed's behaviour).
    Zero,
}

/// The `[estimator.odometry_scale]` section: the optional scale state of the EKF
/// ([`crate::ekf::Ekf::with_odometry_scale`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct OdometryScaleConfig {
    /// Estimate it (off: the seed's three-state filter).
    pub estimate: bool,
    /// Its standard deviation at the start, around 1 \[-\].
    pub initial_std: f64,
    /// Its random walk per square root of a second \[1/√s\].
    pub walk_std: f64,
    /// Its random walk per m/s of change of the smoothed odometry speed \[s/m\]: the
    /// slip of a driven wheel changes when the speed does ([`crate::ekf`], "Odometry scale").
    pub speed_change_walk: f64,
    /// The time constant of that smoothing \[s\].
    pub speed_smoothing_s: f64,
}

impl Default for OdometryScaleConfig {
    /// On, ±5 % at the start, wandering 1 % per √s and 10 % of each m/s of (2 s smoothed)
    /// speed change. A real robot's scale also drifts at a steady speed (load, tyre
    /// pressure, wear), hence the walk with time; the seed mission sets it to 0, because the
    /// simulated tyre's slip changes only with the drive force, and with 0 its 50-seed NEES
    /// test passes (README, "Consistency over 50 seeds").
    fn default() -> Self {
        Self {
            estimate: true,
            initial_std: 0.05,
            walk_std: 0.01,
            speed_change_walk: 0.1,
            speed_smoothing_s: 2.0,
        }
    }
}

impl OdometryScaleConfig {
    /// The model, when the scale is estimated.
    pub fn model(&self) -> Option<crate::ekf::ScaleModel> {
        self.estimate.then_some(crate::ekf::ScaleModel {
            initial_std: self.initial_std,
            walk_std: self.walk_std,
            speed_change_walk: self.speed_change_walk,
            speed_smoothing_s: self.speed_smoothing_s,
        })
    }
}

impl Default for EstimatorConfig {
    /// The seed's filter: P0 = diag(1, 1, 0.1), Q = diag(0.01, 0.25),
    /// R = diag(0.01, 0.25) for landmarks 1-3 and diag(0.09, 0.25) for 4-6,
    /// plus the default soft 99 % gate the seed lacked ([`Gate::default`]).
    fn default() -> Self {
        Self {
            initial_covariance: [1.0, 1.0, 0.1],
            initial_error: InitialError::default(),
            v_var: 0.01,
            om_var: 0.25,
            r_var: PerLandmark::Each(vec![0.01, 0.01, 0.01, 0.09, 0.09, 0.09]),
            b_var: PerLandmark::All(0.25),
            gate: Gate::default(),
            lidar_offset_m: 0.0,
            divergence: crate::divergence::DivergenceConfig::default(),
            odometry_scale: OdometryScaleConfig::default(),
            range: RangeConfig::default(),
            odometry: OdometryModelConfig::default(),
            correlated_noise: CorrelatedNoiseConfig::default(),
        }
    }
}

impl EstimatorConfig {
    /// Checks every value; the error names the key and what is allowed.
    pub fn validate(&self) -> Result<(), ConfigError> {
        for (axis, value) in ["x", "y", "heading"].iter().zip(self.initial_covariance) {
            check_variance(&format!("estimator.initial_covariance ({axis})"), value)?;
        }
        check_variance("estimator.v_var", self.v_var)?;
        check_variance("estimator.om_var", self.om_var)?;
        self.r_var.validate("estimator.r_var")?;
        self.b_var.validate("estimator.b_var")?;
        check_gate("estimator.gate", &self.gate)?;
        if !self.lidar_offset_m.is_finite() {
            return Err(ConfigError::Invalid {
                key: "estimator.lidar_offset_m".to_owned(),
                requirement: "a finite distance in metres",
                got: self.lidar_offset_m.to_string(),
            });
        }
        self.divergence.validate()?;
        let scale = &self.odometry_scale;
        for (key, value) in [
            ("estimator.odometry_scale.initial_std", scale.initial_std),
            ("estimator.odometry_scale.walk_std", scale.walk_std),
            (
                "estimator.odometry_scale.speed_change_walk",
                scale.speed_change_walk,
            ),
        ] {
            if !(value.is_finite() && (0.0..=MAX_STD).contains(&value)) {
                return Err(ConfigError::Invalid {
                    key: key.to_owned(),
                    requirement: "a finite standard deviation >= 0 and <= 1e6",
                    got: value.to_string(),
                });
            }
        }
        if !(scale.speed_smoothing_s.is_finite() && scale.speed_smoothing_s > 0.0) {
            return Err(ConfigError::Invalid {
                key: "estimator.odometry_scale.speed_smoothing_s".to_owned(),
                requirement: "a finite time constant > 0 in seconds",
                got: scale.speed_smoothing_s.to_string(),
            });
        }
        if scale.estimate
            && scale.initial_std == 0.0
            && scale.walk_std == 0.0
            && scale.speed_change_walk == 0.0
        {
            return Err(ConfigError::Invalid {
                key: "estimator.odometry_scale".to_owned(),
                requirement: "initial_std, walk_std or speed_change_walk > 0 when estimate = true \
                              (or estimate = false)",
                got: "all 0".to_owned(),
            });
        }
        validate_models(&self.range, &self.odometry, &self.correlated_noise)
    }

    /// `(range_var, bearing_var)` of each of `n_landmarks` landmarks.
    ///
    /// A list whose length is not `n_landmarks` is an error that says how many
    /// landmarks there are and how to fix it.
    pub fn landmark_noise(&self, n_landmarks: usize) -> Result<Vec<(f64, f64)>, ConfigError> {
        let r_var = self.r_var.resolve("estimator.r_var", n_landmarks)?;
        let b_var = self.b_var.resolve("estimator.b_var", n_landmarks)?;
        Ok(r_var.into_iter().zip(b_var).collect())
    }

    /// P0 as a matrix.
    pub fn initial_covariance_matrix(&self) -> Matrix3<f64> {
        Matrix3::from_diagonal(&Vector3::from(self.initial_covariance))
    }

    /// The filter parameters of this section.
    pub fn ekf_params(&self) -> EkfParams {
        EkfParams {
            v_var: self.v_var,
            om_var: self.om_var,
            lidar_offset_m: self.lidar_offset_m,
            gate: self.gate,
        }
    }
}

/// A variance given for all landmarks at once or for each landmark.
#[derive(Debug, Clone, PartialEq)]
pub enum PerLandmark {
    /// One value for every landmark (a TOML number).
    All(f64),
    /// One value per landmark, indexed by landmark (a TOML list; landmark 1 first).
    Each(Vec<f64>),
}

impl PerLandmark {
    /// Checks that every value is a finite variance > 0 and a list is not empty;
    /// `key` names the setting in the message.
    pub fn validate(&self, key: &str) -> Result<(), ConfigError> {
        match self {
            PerLandmark::All(value) => check_variance(key, *value),
            PerLandmark::Each(values) => {
                if values.is_empty() {
                    return Err(ConfigError::Invalid {
                        key: key.to_owned(),
                        requirement: "a number or a non-empty list of numbers",
                        got: "[]".to_owned(),
                    });
                }
                for (index, value) in values.iter().enumerate() {
                    check_variance(
                        &format!("{key}[{}] (landmark {})", index, index + 1),
                        *value,
                    )?;
                }
                Ok(())
            }
        }
    }

    /// The value of each of `n_landmarks` landmarks, validated; `key` names the setting.
    pub fn resolve(&self, key: &str, n_landmarks: usize) -> Result<Vec<f64>, ConfigError> {
        self.validate(key)?;
        match self {
            PerLandmark::All(value) => Ok(vec![*value; n_landmarks]),
            PerLandmark::Each(values) if values.len() == n_landmarks => Ok(values.clone()),
            PerLandmark::Each(values) => Err(ConfigError::LandmarkCount {
                key: key.to_owned(),
                got: values.len(),
                n_landmarks,
            }),
        }
    }
}

/// `value` must be a finite variance > 0 and at most [`MAX_VARIANCE`].
pub(crate) fn check_variance(key: &str, value: f64) -> Result<(), ConfigError> {
    if value.is_finite() && value > 0.0 && value <= MAX_VARIANCE {
        Ok(())
    } else {
        Err(ConfigError::Invalid {
            key: key.to_owned(),
            requirement: "a finite variance > 0 and <= 1e12",
            got: value.to_string(),
        })
    }
}

/// A gate probability must be in the open interval (0, 1); a soft gate's reject
/// probability, when given, above its inflation probability and below 1.
pub(crate) fn check_gate(key: &str, gate: &Gate) -> Result<(), ConfigError> {
    let in_unit = |p: f64| p > 0.0 && p < 1.0;
    match *gate {
        Gate::Off => Ok(()),
        Gate::Probability(p) | Gate::Inflate { probability: p, .. } if !in_unit(p) => {
            Err(ConfigError::Invalid {
                key: key.to_owned(),
                requirement: "a probability in (0, 1) such as 0.99, \"inflate\" or \"off\"",
                got: p.to_string(),
            })
        }
        Gate::Inflate {
            probability,
            reject_probability: Some(reject),
            ..
        } if !(in_unit(reject) && reject > probability) => Err(ConfigError::Invalid {
            key: format!("{key}.reject"),
            requirement: "a probability above the inflation probability and below 1",
            got: reject.to_string(),
        }),
        Gate::Probability(_) | Gate::Inflate { .. } => Ok(()),
    }
}

impl Serialize for PerLandmark {
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        match self {
            PerLandmark::All(value) => serializer.serialize_f64(*value),
            PerLandmark::Each(values) => {
                let mut seq = serializer.serialize_seq(Some(values.len()))?;
                for value in values {
                    seq.serialize_element(value)?;
                }
                seq.end()
            }
        }
    }
}

impl<'de> Deserialize<'de> for PerLandmark {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        deserializer.deserialize_any(PerLandmarkVisitor)
    }
}

struct PerLandmarkVisitor;

impl<'de> Visitor<'de> for PerLandmarkVisitor {
    type Value = PerLandmark;

    fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("a number (the same variance for every landmark) or a list of numbers (one per landmark)")
    }

    fn visit_f64<E: de::Error>(self, value: f64) -> Result<PerLandmark, E> {
        Ok(PerLandmark::All(value))
    }

    fn visit_i64<E: de::Error>(self, value: i64) -> Result<PerLandmark, E> {
        Ok(PerLandmark::All(value as f64))
    }

    fn visit_u64<E: de::Error>(self, value: u64) -> Result<PerLandmark, E> {
        Ok(PerLandmark::All(value as f64))
    }

    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<PerLandmark, A::Error> {
        let mut values = Vec::with_capacity(seq.size_hint().unwrap_or(0));
        while let Some(value) = seq.next_element::<Number>()? {
            values.push(value.0);
        }
        Ok(PerLandmark::Each(values))
    }
}

/// A number that may be written as an integer (`1`) or a float (`1.0`).
struct Number(f64);

impl<'de> Deserialize<'de> for Number {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        struct NumberVisitor;
        impl Visitor<'_> for NumberVisitor {
            type Value = Number;
            fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str("a number")
            }
            fn visit_f64<E: de::Error>(self, value: f64) -> Result<Number, E> {
                Ok(Number(value))
            }
            fn visit_i64<E: de::Error>(self, value: i64) -> Result<Number, E> {
                Ok(Number(value as f64))
            }
            fn visit_u64<E: de::Error>(self, value: u64) -> Result<Number, E> {
                Ok(Number(value as f64))
            }
        }
        deserializer.deserialize_any(NumberVisitor)
    }
}

impl Serialize for Gate {
    /// A hard gate's probability as a number, [`Gate::Off`] as the string `"off"`, a
    /// soft gate as the table `{ inflate = p }` or `{ inflate = p, reject = q }`.
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        match *self {
            Gate::Off => serializer.serialize_str("off"),
            Gate::Probability(p) => serializer.serialize_f64(p),
            Gate::Inflate {
                probability,
                reject_probability,
                adaptive,
            } => {
                use serde::ser::SerializeMap;
                let mut map = serializer.serialize_map(None)?;
                map.serialize_entry("inflate", &probability)?;
                if let Some(reject) = reject_probability {
                    map.serialize_entry("reject", &reject)?;
                }
                map.serialize_entry("adaptive", &adaptive)?;
                map.end()
            }
        }
    }
}

impl<'de> Deserialize<'de> for Gate {
    /// From a probability (number: the hard gate), the string `"off"`, the string
    /// `"inflate"` (the default soft gate) or a table `{ inflate = p, reject = q }` (`reject`
    /// optional); anything else is an error that says what is allowed.
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        deserializer.deserialize_any(GateVisitor)
    }
}

struct GateVisitor;

impl<'de> Visitor<'de> for GateVisitor {
    type Value = Gate;

    fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(
            "a chi-square gate probability in (0, 1) such as 0.99 (hard gate), the string \"off\", \
             the string \"inflate\" or a table { inflate = 0.99, reject = 0.999999 } (soft gate)",
        )
    }

    fn visit_f64<E: de::Error>(self, value: f64) -> Result<Gate, E> {
        Ok(Gate::Probability(value))
    }

    fn visit_i64<E: de::Error>(self, value: i64) -> Result<Gate, E> {
        Ok(Gate::Probability(value as f64))
    }

    fn visit_u64<E: de::Error>(self, value: u64) -> Result<Gate, E> {
        Ok(Gate::Probability(value as f64))
    }

    fn visit_str<E: de::Error>(self, value: &str) -> Result<Gate, E> {
        match value {
            "off" => Ok(Gate::Off),
            "inflate" => Ok(Gate::default()),
            _ => Err(E::custom(format!(
                "gate must be a probability in (0, 1) such as 0.99 (hard gate), \"off\", \"inflate\" \
                 or {{ inflate = 0.99, reject = 0.999999 }} (got \"{value}\")"
            ))),
        }
    }

    fn visit_map<A: de::MapAccess<'de>>(self, mut map: A) -> Result<Gate, A::Error> {
        let mut probability = None;
        let mut reject_probability = None;
        let mut adaptive = true;
        while let Some(key) = map.next_key::<String>()? {
            match key.as_str() {
                "inflate" => probability = Some(map.next_value::<Number>()?.0),
                "reject" => reject_probability = Some(map.next_value::<Number>()?.0),
                "adaptive" => adaptive = map.next_value::<bool>()?,
                other => {
                    return Err(de::Error::unknown_field(
                        other,
                        &["inflate", "reject", "adaptive"],
                    ));
                }
            }
        }
        Ok(Gate::Inflate {
            probability: probability.ok_or_else(|| de::Error::missing_field("inflate"))?,
            reject_probability,
            adaptive,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The limits the messages state are the constants, and they hold at their ends.
    #[test]
    fn variances_and_deviations_are_bounded_as_the_messages_say() {
        assert!(check_variance("v", MAX_VARIANCE).is_ok());
        let err = check_variance("v", MAX_VARIANCE * 1.000_001).expect_err("above the limit");
        assert!(
            err.to_string().contains(&format!("<= {MAX_VARIANCE:e}")),
            "{err}"
        );
        let mut config = EstimatorConfig::default();
        config.odometry_scale.walk_std = MAX_STD;
        assert!(config.validate().is_ok());
        config.odometry_scale.walk_std = MAX_STD * 1.000_001;
        let err = config.validate().expect_err("above the limit");
        assert!(
            err.to_string().contains(&format!("<= {MAX_STD:e}")),
            "{err}"
        );
    }

    #[derive(Debug, Deserialize, Serialize)]
    #[serde(deny_unknown_fields)]
    struct Doc {
        #[serde(default)]
        estimator: EstimatorConfig,
    }

    fn parse(text: &str) -> Result<EstimatorConfig, String> {
        toml::from_str::<Doc>(text)
            .map(|d| d.estimator)
            .map_err(|e| e.to_string())
    }

    #[test]
    fn documented_section_parses_to_the_default() {
        let text = "[estimator]\ninitial_covariance = [1.0, 1.0, 0.1]\nv_var = 0.01\nom_var = 0.25\n\
                    r_var = [0.01, 0.01, 0.01, 0.09, 0.09, 0.09]\nb_var = 0.25\ngate = \"inflate\"\nlidar_offset_m = 0.0\n";
        let config = parse(text).unwrap();
        assert_eq!(config, EstimatorConfig::default());
        config.validate().unwrap();
        assert_eq!(parse("").unwrap(), EstimatorConfig::default());
    }

    #[test]
    fn gate_off_number_and_bad_string() {
        assert_eq!(
            parse("[estimator]\ngate = \"off\"").unwrap().gate,
            Gate::Off
        );
        assert_eq!(
            parse("[estimator]\ngate = 0.95").unwrap().gate,
            Gate::Probability(0.95)
        );
        assert_eq!(
            parse("[estimator]\ngate = \"inflate\"").unwrap().gate,
            Gate::default()
        );
        assert_eq!(
            parse("[estimator]\ngate = { inflate = 0.95, reject = 0.9999, adaptive = false }")
                .unwrap()
                .gate,
            Gate::Inflate {
                probability: 0.95,
                reject_probability: Some(0.9999),
                adaptive: false
            }
        );
        let err = parse("[estimator]\ngate = { inflate = 0.99, reject = 0.9 }")
            .unwrap()
            .validate()
            .unwrap_err()
            .to_string();
        assert!(err.contains("estimator.gate.reject"), "{err}");
        let err = parse("[estimator]\ngate = { reject = 0.9 }").unwrap_err();
        assert!(err.contains("inflate"), "{err}");
        let err = parse("[estimator]\ngate = \"none\"").unwrap_err();
        assert!(err.contains("\"off\"") && err.contains("none"), "{err}");
        let err = parse("[estimator]\ngate = 1")
            .unwrap()
            .validate()
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("estimator.gate") && err.contains("(0, 1)"),
            "{err}"
        );
    }

    #[test]
    fn round_trips_through_toml() {
        for gate in [
            Gate::Off,
            Gate::Probability(0.95),
            Gate::default(),
            Gate::Inflate {
                probability: 0.9,
                reject_probability: Some(0.999),
                adaptive: false,
            },
        ] {
            let config = EstimatorConfig {
                gate,
                r_var: PerLandmark::All(0.0225),
                ..EstimatorConfig::default()
            };
            let text = toml::to_string(&Doc {
                estimator: config.clone(),
            })
            .unwrap();
            assert_eq!(parse(&text).unwrap(), config, "{text}");
        }
    }

    #[test]
    fn unknown_key_is_an_error() {
        let err = parse("[estimator]\nr_varr = 0.1").unwrap_err();
        assert!(err.contains("r_varr"), "{err}");
    }

    #[test]
    fn validation_names_the_key() {
        let err = parse("[estimator]\nom_var = -1")
            .unwrap()
            .validate()
            .unwrap_err();
        assert_eq!(
            err.to_string(),
            "estimator.om_var must be a finite variance > 0 and <= 1e12 (got -1)"
        );
        let err = parse("[estimator]\nr_var = [0.1, 0.0]")
            .unwrap()
            .validate()
            .unwrap_err();
        assert!(
            err.to_string().contains("estimator.r_var[1] (landmark 2)"),
            "{err}"
        );
        let err = parse("[estimator]\ninitial_covariance = [1, 0, 1]")
            .unwrap()
            .validate()
            .unwrap_err();
        assert!(err.to_string().contains("initial_covariance (y)"), "{err}");
    }

    #[test]
    fn landmark_noise_by_number_or_list() {
        let config = EstimatorConfig::default();
        let noise = config.landmark_noise(6).unwrap();
        assert_eq!(noise[0], (0.01, 0.25));
        assert_eq!(noise[5], (0.09, 0.25));
        let err = config.landmark_noise(15).unwrap_err().to_string();
        assert_eq!(
            err,
            "estimator.r_var has 6 values but there are 15 landmarks; give a single number, or 15 values"
        );
        let all = EstimatorConfig {
            r_var: PerLandmark::All(0.02),
            ..config
        };
        assert_eq!(all.landmark_noise(15).unwrap(), vec![(0.02, 0.25); 15]);
    }
}
