//! [`SetArg`]: one `--set KEY=V1,V2,...` flag, and setting a dotted key in a TOML tree.
//!
//! Values are read as TOML literals (`5` an integer, `2.5` and `1e6` floats, `true` a
//! boolean, `"x"` a string); anything that is not a TOML literal (`off`, `nlgl`) is a
//! string. Where the scenario already holds a float at the key, an integer becomes a float,
//! so `carrot_distance=1` means 1.0. This file does not validate values: the scenario's own
//! `from_toml` does, so every error names the key the way `bikeloop check` does.

use super::SweepError;

/// One `--set KEY=V1,V2,...` flag.
#[derive(Debug, Clone, PartialEq)]
pub struct SetArg {
    /// Dotted path into the scenario (`controller.carrot_distance`).
    pub key: String,
    /// The values, in the order given.
    pub values: Vec<SetValue>,
}

/// One value of a `--set` list.
#[derive(Debug, Clone, PartialEq)]
pub struct SetValue {
    /// As typed (labels, CSV cells).
    pub text: String,
    /// As a TOML value.
    pub value: toml::Value,
}

impl SetArg {
    /// Parses `KEY=V1,V2,...`: a non-empty key of `.`-separated names (letters, digits, `_`)
    /// and at least one non-empty value.
    pub fn parse(arg: &str) -> Result<SetArg, SweepError> {
        let syntax = |message: &str| SweepError::SetSyntax {
            arg: arg.to_owned(),
            message: message.to_owned(),
        };
        let (key, list) = arg
            .split_once('=')
            .ok_or_else(|| syntax("expected KEY=V1,V2,... (e.g. controller.gain=1,2,4)"))?;
        let key = key.trim();
        let name_ok = |name: &str| {
            !name.is_empty()
                && name
                    .chars()
                    .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
        };
        if !key.split('.').all(name_ok) {
            return Err(syntax(
                "the key must be a dotted path of names (letters, digits, '_'), e.g. controller.carrot_distance",
            ));
        }
        let values = list
            .split(',')
            .map(str::trim)
            .map(|text| {
                if text.is_empty() {
                    Err(syntax("empty value in the list"))
                } else {
                    Ok(SetValue {
                        text: text.to_owned(),
                        value: literal(text),
                    })
                }
            })
            .collect::<Result<Vec<_>, _>>()?;
        Ok(SetArg {
            key: key.to_owned(),
            values,
        })
    }
}

impl SetValue {
    /// The value as a number, if it is one.
    pub fn as_f64(&self) -> Option<f64> {
        match self.value {
            toml::Value::Integer(i) => Some(i as f64),
            toml::Value::Float(x) => Some(x),
            _ => None,
        }
    }
}

/// Sets `key` (dotted) to `value` in `table`, creating missing tables on the way. An integer
/// replacing a float stays a float. Returns whether the key existed.
pub fn set_path(table: &mut toml::Table, key: &str, value: &toml::Value) -> Result<bool, String> {
    let mut names: Vec<&str> = key.split('.').collect();
    let last = names.pop().ok_or_else(|| "empty key".to_owned())?;
    let mut current = table;
    let mut walked = String::new();
    for name in names {
        if !walked.is_empty() {
            walked.push('.');
        }
        walked.push_str(name);
        let entry = current
            .entry(name.to_owned())
            .or_insert_with(|| toml::Value::Table(toml::Table::new()));
        current = match entry {
            toml::Value::Table(inner) => inner,
            other => {
                return Err(format!(
                    "`{walked}` is a {}, not a section: it has no key `{last}`",
                    other.type_str()
                ));
            }
        };
    }
    let existed = current.get(last).is_some();
    let value = match (current.get(last), value) {
        (Some(toml::Value::Float(_)), toml::Value::Integer(i)) => toml::Value::Float(*i as f64),
        _ => value.clone(),
    };
    current.insert(last.to_owned(), value);
    Ok(existed)
}

/// A TOML literal, or the text as a string when it is not one.
fn literal(text: &str) -> toml::Value {
    match toml::from_str::<toml::Table>(&format!("v = {text}")) {
        Ok(table) if table.len() == 1 => match table.get("v") {
            Some(value) => value.clone(),
            None => toml::Value::String(text.to_owned()),
        },
        _ => toml::Value::String(text.to_owned()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_stay_numbers_and_words_become_strings() {
        let arg = SetArg::parse("controller.carrot_distance=1,2.5,1e6").expect("parse");
        assert_eq!(arg.key, "controller.carrot_distance");
        let values: Vec<_> = arg.values.iter().map(|v| v.value.clone()).collect();
        assert_eq!(
            values,
            vec![
                toml::Value::Integer(1),
                toml::Value::Float(2.5),
                toml::Value::Float(1e6)
            ]
        );
        assert_eq!(arg.values[2].text, "1e6");
        let law = SetArg::parse("controller.law=carrot, nlgl").expect("parse");
        assert_eq!(law.values[1].value, toml::Value::String("nlgl".into()));
        assert_eq!(law.values[1].as_f64(), None);
        let gate = SetArg::parse("estimator.gate=off,0.95").expect("parse");
        assert_eq!(gate.values[0].value, toml::Value::String("off".into()));
        assert_eq!(gate.values[1].as_f64(), Some(0.95));
        let flag = SetArg::parse("a.b=true").expect("parse");
        assert_eq!(flag.values[0].value, toml::Value::Boolean(true));
    }

    #[test]
    fn malformed_flags_are_errors() {
        for bad in [
            "controller.gain",
            "=1,2",
            "controller..gain=1",
            "controller.gain=1,,2",
            "controller.gain=",
            "contr oller.gain=1",
        ] {
            assert!(SetArg::parse(bad).is_err(), "{bad} must fail");
        }
    }

    #[test]
    fn set_path_creates_sections_and_keeps_floats_floats() {
        let mut table: toml::Table = toml::from_str("[controller]\ngain = 2.0\n").expect("toml");
        let existed =
            set_path(&mut table, "controller.gain", &toml::Value::Integer(4)).expect("set");
        assert!(existed);
        assert_eq!(table["controller"]["gain"], toml::Value::Float(4.0));
        let existed = set_path(
            &mut table,
            "sim.friction.default_mu",
            &toml::Value::Float(0.5),
        )
        .expect("set");
        assert!(!existed);
        assert_eq!(
            table["sim"]["friction"]["default_mu"],
            toml::Value::Float(0.5)
        );
        let err = set_path(&mut table, "controller.gain.x", &toml::Value::Integer(1))
            .expect_err("gain is not a section");
        assert!(err.contains("controller.gain"), "{err}");
    }
}
