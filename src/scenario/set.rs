//! `--set KEY=VALUE`: edit the TOML document before validation (SPEC.md "Commands").
//!
//! `KEY` is the dotted TOML path (`joint.stiffness`); `VALUE` is parsed as a TOML value, and if it
//! is not one (`--set input.kind=step`) it is taken as a string. The rest of the document is kept
//! as written (toml_edit), so errors in untouched keys still point at the file's lines.

use std::str::FromStr;

use toml_edit::{DocumentMut, Item, Table, Value};

use super::ScenarioError;

/// One edit of the document: a key, its new value, and the argument that asked for it.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Edit {
    /// Dotted key.
    pub key: String,
    /// The value as written (a TOML value, or else a string).
    pub value: String,
    /// How errors name the edit: `--set joint.order=2`, `--count 0`.
    pub origin: String,
}

impl Edit {
    /// Parse `--set KEY=VALUE`.
    pub fn parse_set(arg: &str) -> Result<Edit, ScenarioError> {
        let bad = |reason: &str| ScenarioError::BadSet {
            arg: format!("--set {arg}"),
            reason: reason.to_owned(),
        };
        let (key, value) = arg
            .split_once('=')
            .ok_or_else(|| bad("expected KEY=VALUE, for example --set joint.stiffness=2.5"))?;
        let key = key.trim();
        if key.is_empty() || key.split('.').any(str::is_empty) {
            return Err(bad(
                "the key must be a dotted TOML path such as joint.stiffness",
            ));
        }
        Ok(Edit {
            key: key.to_owned(),
            value: value.trim().to_owned(),
            origin: format!("--set {arg}"),
        })
    }
}

/// A value given by a command-line option rather than `--set`: `flexlink modes --count 0` is
/// `Override::new("modes.count", "0", "--count")`, and errors about it name `--count 0`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Override {
    /// Dotted key.
    pub key: String,
    /// The value as written.
    pub value: String,
    /// How errors name it: `--count 0`.
    pub origin: String,
}

impl Override {
    /// `option value` sets `key`; errors name `option value`.
    pub fn new(key: &str, value: impl Into<String>, option: &str) -> Self {
        let value = value.into();
        Override {
            key: key.to_owned(),
            origin: format!("{option} {value}"),
            value,
        }
    }
    /// `key = value`, named in errors by `origin` as given (`--vary joint.order=1.5`).
    pub fn with_origin(key: &str, value: impl Into<String>, origin: impl Into<String>) -> Self {
        Override {
            key: key.to_owned(),
            value: value.into(),
            origin: origin.into(),
        }
    }
    /// As an edit.
    pub fn edit(&self) -> Edit {
        Edit {
            key: self.key.clone(),
            value: self.value.clone(),
            origin: self.origin.clone(),
        }
    }
}

/// The edited document and which keys the edits wrote.
#[derive(Clone, Debug)]
pub struct Edited {
    /// The TOML text after every edit.
    pub text: String,
    /// `(dotted key, the argument)` for every edit, in order.
    pub set_keys: Vec<(String, String)>,
}

impl Edited {
    /// The index and argument of the edit that last wrote `key`, a table containing it, or (a
    /// table the edit created) a key below it.
    pub fn set_origin(&self, key: &str) -> Option<(usize, &str)> {
        self.set_keys
            .iter()
            .enumerate()
            .rev()
            .find(|(_, (k, _))| {
                key == k || key.starts_with(&format!("{k}.")) || k.starts_with(&format!("{key}."))
            })
            .map(|(i, (_, a))| (i, a.as_str()))
    }
}

/// Apply `edits` in order to `doc` (the scenario as parsed, which keeps the rest of the
/// text as written).
pub fn apply(mut doc: DocumentMut, edits: &[Edit]) -> Result<Edited, ScenarioError> {
    let mut set_keys = Vec::with_capacity(edits.len());
    for edit in edits {
        let bad = |reason: &str| ScenarioError::BadSet {
            arg: edit.origin.clone(),
            reason: reason.to_owned(),
        };
        let key = edit.key.as_str();
        let parts: Vec<&str> = key.split('.').collect();
        let value = edit.value.as_str();
        let parsed = match Value::from_str(value) {
            Ok(v) => v,
            // a number TOML refuses because it overflows a 64-bit float (`1e400`): say so,
            // rather than take it as a string and report a type error
            Err(_)
                if value.trim().parse::<f64>().is_ok_and(f64::is_infinite)
                    && !value.to_ascii_lowercase().contains("inf") =>
            {
                return Err(bad(&format!(
                    "{value} is out of range: numbers are 64-bit floats, at most about 1.8e308 in magnitude"
                )));
            }
            Err(_) => Value::from(value),
        };
        let mut table: &mut Table = doc.as_table_mut();
        for (depth, part) in parts[..parts.len() - 1].iter().enumerate() {
            let entry = table.entry(part).or_insert_with(|| {
                let mut t = Table::new();
                t.set_implicit(true);
                Item::Table(t)
            });
            if let Item::Value(Value::InlineTable(_)) = entry {
                let inline = std::mem::take(entry).into_table().ok();
                *entry = inline.map_or(Item::None, Item::Table);
            }
            table = match entry {
                Item::Table(t) => t,
                _ => {
                    return Err(bad(&format!(
                        "{} is a value, not a table",
                        parts[..=depth].join(".")
                    )))
                }
            };
        }
        let last = parts[parts.len() - 1];
        if let Some(Item::Table(_)) = table.get(last) {
            return Err(bad(&format!(
                "{key} is a table; set one of its keys instead"
            )));
        }
        table[last] = Item::Value(parsed);
        set_keys.push((key.to_owned(), edit.origin.clone()));
    }
    Ok(Edited {
        text: doc.to_string(),
        set_keys,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn doc(text: &str) -> DocumentMut {
        DocumentMut::from_str(text).unwrap()
    }

    #[test]
    fn edits_and_creates() {
        let edits: Vec<Edit> = ["beam.length=2.5", "joint.order=0.3", "input.kind=step"]
            .iter()
            .map(|a| Edit::parse_set(a).unwrap())
            .collect();
        let e = apply(
            doc("model = \"eb-fractional\"\n[beam]\nlength = 1.0\n"),
            &edits,
        )
        .unwrap();
        let v: toml::Value = toml::from_str(&e.text).unwrap();
        assert_eq!(v["beam"]["length"].as_float(), Some(2.5));
        assert_eq!(v["joint"]["order"].as_float(), Some(0.3));
        assert_eq!(v["input"]["kind"].as_str(), Some("step"));
        assert_eq!(
            e.set_origin("joint.order"),
            Some((1, "--set joint.order=0.3"))
        );
        assert_eq!(e.set_origin("joint"), Some((1, "--set joint.order=0.3")));
    }

    #[test]
    fn refuses_malformed() {
        assert!(Edit::parse_set("nokey").is_err());
        assert!(Edit::parse_set("a..b=1").is_err());
        let one = |a: &str| [Edit::parse_set(a).unwrap()];
        assert!(apply(doc("[beam]\nlength = 1\n"), &one("beam.length.x=1")).is_err());
        assert!(apply(doc("[beam]\nlength = 1\n"), &one("beam=1")).is_err());
    }
}
