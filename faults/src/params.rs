//! Parameter values on their way in and out: [`ParamValue`] (a typed value as printed and
//! serialised), and, privately, `RawValue` (a value as the user wrote it, in TOML or in a
//! SPEC), `Params` (the reader that turns raw values into typed ones, filling defaults
//! from the catalogue), `ParamType` (how a field's Rust type is read and printed: the
//! kind table names only the type) and the `Word` trait of the enumerated parameters.
//!
//! One reader serves both the scenario's `[[faults]]` tables and `--fault` SPECs, so the
//! two accept exactly the same parameters with the same defaults and the same messages.
//! Range checks are not done here (that is validation, [`crate::FaultConfig::validate`]).

use std::collections::BTreeMap;
use std::fmt;

use serde::de::{self, Deserialize, Deserializer, IgnoredAny, MapAccess, SeqAccess, Visitor};
use serde::ser::{Serialize, Serializer};

use crate::fault_error::FaultError;
use crate::kind_info::KindInfo;

/// A typed parameter value, as a SPEC prints it and as `summary.json` records it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ParamValue {
    /// A real number (SI unit or degrees, as the parameter's name says).
    Number(f64),
    /// A non-negative integer (ticks, landmark ids).
    Count(u64),
    /// One of a parameter's words (`lidar`, `rear`, `estimator`).
    Word(&'static str),
}

impl fmt::Display for ParamValue {
    /// The SPEC form; numbers print in Rust's shortest form that parses back exactly.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ParamValue::Number(value) => write!(f, "{value}"),
            ParamValue::Count(value) => write!(f, "{value}"),
            ParamValue::Word(word) => f.write_str(word),
        }
    }
}

impl Serialize for ParamValue {
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        match *self {
            ParamValue::Number(value) => serializer.serialize_f64(value),
            ParamValue::Count(value) => serializer.serialize_u64(value),
            ParamValue::Word(word) => serializer.serialize_str(word),
        }
    }
}

/// A parameter's Rust type, as the kind table declares it: how it is read from the raw
/// values and how it prints. Numbers are `f64`, counts `u64` (ticks) or `usize` (ids),
/// words any [`Word`].
pub(crate) trait ParamType: Copy {
    /// The parameter `name` of the kind `params` reads.
    fn read(params: &Params, name: &'static str) -> Result<Self, FaultError>;
    /// The value as printed and serialised.
    fn value(self) -> ParamValue;
}

impl ParamType for f64 {
    fn read(params: &Params, name: &'static str) -> Result<Self, FaultError> {
        params.number(name)
    }

    fn value(self) -> ParamValue {
        ParamValue::Number(self)
    }
}

impl ParamType for u64 {
    fn read(params: &Params, name: &'static str) -> Result<Self, FaultError> {
        params.count(name)
    }

    fn value(self) -> ParamValue {
        ParamValue::Count(self)
    }
}

impl ParamType for usize {
    fn read(params: &Params, name: &'static str) -> Result<Self, FaultError> {
        let count = params.count(name)?;
        usize::try_from(count)
            .map_err(|_| params.bad_value(name, format!("is too large (got {count})")))
    }

    fn value(self) -> ParamValue {
        ParamValue::Count(self as u64)
    }
}

impl<W: Word> ParamType for W {
    fn read(params: &Params, name: &'static str) -> Result<Self, FaultError> {
        params.word(name)
    }

    fn value(self) -> ParamValue {
        ParamValue::Word(self.word())
    }
}

/// An enumerated parameter: a closed set of kebab-case words.
pub(crate) trait Word: Copy + 'static {
    /// Every value, in the order error messages list them.
    const ALL: &'static [Self];
    /// The value's word.
    fn word(self) -> &'static str;
}

/// A value as written: TOML keeps its type, a SPEC gives text only.
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum RawValue {
    /// A TOML float.
    Number(f64),
    /// A TOML integer.
    Integer(i128),
    /// A TOML string.
    Text(String),
    /// The text after `=` in a SPEC (or a catalogue default): parsed by the reader.
    Spec(String),
    /// Anything else, by its type's name (`boolean`, `array`, `table`).
    Other(&'static str),
}

impl fmt::Display for RawValue {
    /// How error messages quote a value.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            RawValue::Number(value) => write!(f, "{value}"),
            RawValue::Integer(value) => write!(f, "{value}"),
            RawValue::Text(text) => write!(f, "the string \"{text}\""),
            RawValue::Spec(text) => write!(f, "`{text}`"),
            RawValue::Other(what) => write!(f, "a {what}"),
        }
    }
}

impl<'de> Deserialize<'de> for RawValue {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        deserializer.deserialize_any(RawValueVisitor)
    }
}

struct RawValueVisitor;

impl<'de> Visitor<'de> for RawValueVisitor {
    type Value = RawValue;

    fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("a number or a string")
    }

    fn visit_bool<E: de::Error>(self, _value: bool) -> Result<RawValue, E> {
        Ok(RawValue::Other("boolean"))
    }

    fn visit_i64<E: de::Error>(self, value: i64) -> Result<RawValue, E> {
        Ok(RawValue::Integer(i128::from(value)))
    }

    fn visit_u64<E: de::Error>(self, value: u64) -> Result<RawValue, E> {
        Ok(RawValue::Integer(i128::from(value)))
    }

    fn visit_f64<E: de::Error>(self, value: f64) -> Result<RawValue, E> {
        Ok(RawValue::Number(value))
    }

    fn visit_str<E: de::Error>(self, value: &str) -> Result<RawValue, E> {
        Ok(RawValue::Text(value.to_owned()))
    }

    fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<RawValue, A::Error> {
        while seq.next_element::<IgnoredAny>()?.is_some() {}
        Ok(RawValue::Other("array"))
    }

    fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<RawValue, A::Error> {
        while map.next_entry::<IgnoredAny, IgnoredAny>()?.is_some() {}
        Ok(RawValue::Other("table"))
    }
}

/// Reads one kind's parameters out of the given raw values, with the catalogue's defaults.
pub(crate) struct Params {
    info: &'static KindInfo,
    values: BTreeMap<String, RawValue>,
}

impl Params {
    /// The reader, after checking that every key is a parameter of `info`.
    /// `other_keys` are the keys the caller has already taken (`kind`, `start_s`, `end_s`)
    /// and are only listed as allowed in the error.
    pub(crate) fn new(
        info: &'static KindInfo,
        values: BTreeMap<String, RawValue>,
        other_keys: &[&str],
    ) -> Result<Self, FaultError> {
        let unknown: Vec<&str> = values
            .keys()
            .map(String::as_str)
            .filter(|key| info.param(key).is_none())
            .collect();
        if !unknown.is_empty() {
            let mut allowed: Vec<&str> = other_keys.to_vec();
            allowed.extend(info.params.iter().map(|param| param.name));
            let allowed = if allowed.is_empty() {
                "none".to_owned()
            } else {
                allowed.join(", ")
            };
            return Err(FaultError::UnknownParameter {
                kind: info.name,
                param: unknown.join("`, `"),
                allowed,
            });
        }
        Ok(Self { info, values })
    }

    /// The real-valued parameter `name` (a TOML integer is accepted too).
    pub(crate) fn number(&self, name: &'static str) -> Result<f64, FaultError> {
        let raw = self.raw(name)?;
        number_from(self.info.name, name, &raw)
    }

    /// The non-negative integer parameter `name`.
    pub(crate) fn count(&self, name: &'static str) -> Result<u64, FaultError> {
        let bad = |reason: String| self.bad_value(name, reason);
        match self.raw(name)? {
            RawValue::Integer(value) => u64::try_from(value)
                .map_err(|_| bad(format!("must be a non-negative integer (got {value})"))),
            RawValue::Spec(text) => text
                .trim()
                .parse::<u64>()
                .map_err(|_| bad(format!("must be a non-negative integer (got `{text}`)"))),
            other => Err(bad(format!("must be a non-negative integer (got {other})"))),
        }
    }

    /// The enumerated parameter `name`.
    pub(crate) fn word<W: Word>(&self, name: &'static str) -> Result<W, FaultError> {
        let raw = self.raw(name)?;
        let text = match &raw {
            RawValue::Text(text) | RawValue::Spec(text) => Some(text.trim()),
            _ => None,
        };
        text.and_then(|text| W::ALL.iter().copied().find(|w| w.word() == text))
            .ok_or_else(|| {
                let words: Vec<&str> = W::ALL.iter().map(|w| w.word()).collect();
                self.bad_value(
                    name,
                    format!("must be one of {} (got {raw})", words.join("|")),
                )
            })
    }

    /// A value of the wrong type for the parameter `name`: what was expected and given.
    pub(crate) fn bad_value(&self, name: &'static str, reason: String) -> FaultError {
        FaultError::BadValue {
            kind: self.info.name,
            param: name.to_owned(),
            reason,
        }
    }

    /// The given value, else the catalogue's default, else a missing-parameter error.
    fn raw(&self, name: &'static str) -> Result<RawValue, FaultError> {
        if let Some(value) = self.values.get(name) {
            return Ok(value.clone());
        }
        match self.info.param(name).and_then(|param| param.default) {
            Some(default) => Ok(RawValue::Spec(default.to_owned())),
            None => Err(FaultError::MissingParameter {
                kind: self.info.name,
                param: name,
            }),
        }
    }
}

/// A real number from a raw value: TOML floats and integers, SPEC text that parses.
pub(crate) fn number_from(
    kind: &'static str,
    param: &str,
    raw: &RawValue,
) -> Result<f64, FaultError> {
    let parsed = match raw {
        RawValue::Number(value) => Some(*value),
        // Integers beyond 2^53 are not meaningful parameters; the rounding is harmless.
        RawValue::Integer(value) => Some(*value as f64),
        RawValue::Spec(text) => text.trim().parse::<f64>().ok(),
        RawValue::Text(_) | RawValue::Other(_) => None,
    };
    parsed.ok_or_else(|| FaultError::BadValue {
        kind,
        param: param.to_owned(),
        reason: format!("must be a number (got {raw})"),
    })
}
