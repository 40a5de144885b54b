//! Every number of a scenario, checked on the raw TOML before serde or any physics sees
//! it: finite, and within a bound chosen by its key, with file:line:key.

use crate::{line_of, ConfigError};

/// Largest magnitude a scenario number may have, by key: beyond it a value is a typo (or
/// a fuzzer) and would overflow the physics to infinity.
fn magnitude_bound(key: &str, parent: &str) -> (f64, &'static str) {
    if key == "mu_m3_s2" {
        (1e21, "a gravitational parameter up to 1e21 m^3/s^2")
    } else if key.ends_with("_kg") || key.ends_with("_kg_m2") {
        (1e18, "a mass or inertia up to 1e18")
    } else if key.ends_with("_pa") {
        (1e15, "a modulus up to 1e15 Pa")
    } else if key.ends_with("_deg") || key.ends_with("_deg_s") || parent == "joint_positions" {
        (1e5, "an angle up to 1e5 deg in magnitude")
    } else {
        (1e12, "a magnitude up to 1e12")
    }
}

/// Every number in the document is finite and within [`magnitude_bound`] (checked on the
/// raw TOML, before any value reaches a rotation or a square root).
pub(crate) fn check_numbers(text: &str, file: &str) -> Result<(), ConfigError> {
    use toml_edit::{Item, Value};
    let Ok(doc) = toml_edit::Document::parse(text) else {
        return Ok(()); // the parser's own error follows, with its line
    };
    fn walk(
        v: &Value,
        key: &str,
        parent: &str,
        path: &str,
        text: &str,
        file: &str,
    ) -> Result<(), ConfigError> {
        match v {
            Value::Float(f) => {
                let x = *f.value();
                let (bound, what) = magnitude_bound(key, parent);
                if !x.is_finite() || x.abs() > bound {
                    return Err(ConfigError {
                        file: file.to_string(),
                        line: f.span().map(|s| line_of(text, s.start)),
                        key: Some(path.to_string()),
                        message: format!("is {}; expected a finite number, {what}", shown(x)),
                    });
                }
            }
            Value::Integer(i) => {
                let x = *i.value() as f64;
                let (bound, what) = magnitude_bound(key, parent);
                if x.abs() > bound && !key.ends_with("_ns") && key != "seed" && key != "runs" {
                    return Err(ConfigError {
                        file: file.to_string(),
                        line: i.span().map(|s| line_of(text, s.start)),
                        key: Some(path.to_string()),
                        message: format!("is {}; expected {what}", shown(x)),
                    });
                }
            }
            Value::Array(a) => {
                for (i, e) in a.iter().enumerate() {
                    walk(e, key, parent, &format!("{path}[{i}]"), text, file)?;
                }
            }
            Value::InlineTable(t) => {
                for (k, e) in t.iter() {
                    walk(e, k, key, &format!("{path}.{k}"), text, file)?;
                }
            }
            _ => {}
        }
        Ok(())
    }
    fn table(
        t: &toml_edit::Table,
        name: &str,
        path: &str,
        text: &str,
        file: &str,
    ) -> Result<(), ConfigError> {
        for (k, item) in t.iter() {
            let p = if path.is_empty() {
                k.to_string()
            } else {
                format!("{path}.{k}")
            };
            match item {
                Item::Value(v) => walk(v, k, name, &p, text, file)?,
                Item::Table(t) => table(t, k, &p, text, file)?,
                Item::ArrayOfTables(a) => {
                    for (i, t) in a.iter().enumerate() {
                        table(t, k, &format!("{p}[{i}]"), text, file)?;
                    }
                }
                Item::None => {}
            }
        }
        Ok(())
    }
    table(doc.as_table(), "", "", text, file)
}

/// A number as a person reads it: as written for ordinary magnitudes, in exponent form
/// for huge or tiny ones (`1e300`, not its 301 digits).
pub fn shown(x: f64) -> String {
    if x == 0.0 || !x.is_finite() || (1e-4..1e15).contains(&x.abs()) {
        format!("{x}")
    } else {
        format!("{x:e}")
    }
}

#[cfg(test)]
mod tests {
    use super::shown;

    #[test]
    fn huge_and_tiny_numbers_are_shown_in_exponent_form() {
        assert_eq!(shown(1e300), "1e300");
        assert_eq!(shown(-2.5e-9), "-2.5e-9");
        assert_eq!(shown(60.0), "60");
        assert_eq!(shown(0.05), "0.05");
        assert_eq!(shown(0.0), "0");
    }
}
