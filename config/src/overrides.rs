//! Numbers of a scenario replaced at dotted keys, keeping the file's text and comments.

use std::collections::BTreeMap;

use crate::{ConfigError, Scenario};

/// A number to put at a key of a scenario ([`Scenario::with_overrides`]).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(untagged)]
pub enum Override {
    Integer(i64),
    Float(f64),
    Floats(Vec<f64>),
}

impl Scenario {
    /// This scenario with numbers replaced at dotted keys (`servicer.joint_positions.joint2`,
    /// `target.angular_velocity_body_deg_s`, `run.seed`): the text is edited, keeping its
    /// comments and layout, then parsed and validated again. Missing tables and keys are
    /// created. Floats are written in their shortest exact form, so the result is exact.
    pub fn with_overrides(
        &self,
        overrides: &BTreeMap<String, Override>,
    ) -> Result<Scenario, ConfigError> {
        let err = |key: &str, message: String| ConfigError {
            file: self.path.display().to_string(),
            line: None,
            key: Some(key.to_string()),
            message,
        };
        let mut doc: toml_edit::DocumentMut = self
            .text
            .parse()
            .map_err(|e| err("", format!("cannot edit the scenario: {e}")))?;
        for (key, value) in overrides {
            let parts: Vec<&str> = key.split('.').collect();
            let (last, tables) = parts
                .split_last()
                .ok_or_else(|| err(key, "empty key".into()))?;
            let v = match value {
                Override::Float(x) => toml_edit::value(*x),
                Override::Integer(i) => toml_edit::value(*i),
                Override::Floats(xs) => {
                    let mut a = toml_edit::Array::new();
                    for x in xs {
                        a.push(*x);
                    }
                    toml_edit::value(a)
                }
            };
            let table =
                match override_target(doc.as_table_mut(), tables).map_err(|m| err(key, m))? {
                    Target::Table(t) => t,
                    Target::Inline(it) => {
                        let value = v.into_value().expect("a value");
                        let decor = it.get(last).map(|old| old.decor().clone());
                        it.insert(*last, value);
                        if let (Some(decor), Some(v)) = (decor, it.get_mut(last)) {
                            *v.decor_mut() = decor;
                        }
                        continue;
                    }
                };
            let keep = table
                .get(last)
                .and_then(|i| i.as_value())
                .map(|v| v.decor().clone());
            table[*last] = v;
            if let (Some(decor), Some(v)) = (keep, table[*last].as_value_mut()) {
                *v.decor_mut() = decor;
            }
        }
        Scenario::from_str_at(&doc.to_string(), &self.path)
    }
}

/// Where an override's value goes.
enum Target<'a> {
    Table(&'a mut toml_edit::Table),
    Inline(&'a mut toml_edit::InlineTable),
}

/// Walks `parts` from `table`: tables by name (created when missing), `name[i]` for the
/// i-th of an array of tables, and an inline table as the last part
/// (`flex[0].stiffness.ea_n`).
fn override_target<'a>(
    table: &'a mut toml_edit::Table,
    parts: &[&str],
) -> Result<Target<'a>, String> {
    let Some((t, rest)) = parts.split_first() else {
        return Ok(Target::Table(table));
    };
    let (name, index) = match t.split_once('[') {
        Some((name, i)) => {
            let i = i
                .strip_suffix(']')
                .and_then(|i| i.parse::<usize>().ok())
                .ok_or_else(|| format!("`{t}`: expected name[index]"))?;
            (name, Some(i))
        }
        None => (*t, None),
    };
    let item = match index {
        None => table
            .entry(name)
            .or_insert_with(|| toml_edit::Item::Table(toml_edit::Table::new())),
        Some(_) => table
            .get_mut(name)
            .ok_or_else(|| format!("no `{name}` entries"))?,
    };
    match (item, index) {
        (toml_edit::Item::Table(t), None) => override_target(t, rest),
        (toml_edit::Item::ArrayOfTables(a), Some(i)) => {
            let len = a.len();
            let t = a
                .get_mut(i)
                .ok_or_else(|| format!("`{name}` has {len} entries, not {}", i + 1))?;
            override_target(t, rest)
        }
        (toml_edit::Item::Value(toml_edit::Value::InlineTable(it)), None) if rest.is_empty() => {
            Ok(Target::Inline(it))
        }
        _ => Err(format!("`{t}` is not a table")),
    }
}
