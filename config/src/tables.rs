//! The scenario's top-level tables, checked in file order before serde sees them: a
//! misspelt table is named as such (serde would instead report the table it left
//! incomplete, or a later mistake first).

use crate::{line_of, ConfigError};

/// The top-level tables of [`crate::ScenarioFile`], in its order.
pub(crate) const TABLES: &[&str] = &[
    "run",
    "orbit",
    "servicer",
    "target",
    "actuators",
    "limits",
    "sensors",
    "disturbances",
    "faults",
    "flex",
    "contact",
    "gnc",
    "success",
    "montecarlo",
];

/// The first top-level key of the file (by position) that is not one of [`TABLES`].
pub(crate) fn unknown_table(text: &str, file: &str) -> Option<ConfigError> {
    let doc = toml_edit::Document::parse(text).ok()?;
    let root = doc.as_table();
    let first_unknown = root
        .iter()
        .map(|(name, _)| name)
        .filter(|name| !TABLES.contains(name))
        .map(|name| {
            let at = root.key(name).and_then(|k| k.span()).map(|s| s.start);
            (at.unwrap_or(usize::MAX), name)
        })
        .min();
    let (at, name) = first_unknown?;
    let hint = match closest(name) {
        Some(t) => format!("did you mean `[{t}]`?"),
        None => format!("expected one of {}", TABLES.join(", ")),
    };
    Some(ConfigError {
        file: file.to_string(),
        line: (at != usize::MAX).then(|| line_of(text, at)),
        key: Some(name.to_string()),
        message: format!(
            "unknown table `{name}`; {hint} (check the spelling; unknown tables are errors)"
        ),
    })
}

/// The known table `name` is a misspelling of: at most two edits away.
fn closest(name: &str) -> Option<&'static str> {
    TABLES
        .iter()
        .map(|t| (edits(name, t), *t))
        .filter(|(d, _)| *d <= 2)
        .min()
        .map(|(_, t)| t)
}

/// Levenshtein distance (insertions, deletions, substitutions) between `a` and `b`.
fn edits(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut row: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut diagonal = row[0];
        row[0] = i + 1;
        for (j, cb) in b.iter().enumerate() {
            let substitute = diagonal + usize::from(ca != *cb);
            diagonal = row[j + 1];
            row[j + 1] = substitute.min(row[j] + 1).min(diagonal + 1);
        }
    }
    row[b.len()]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_table_of_the_schema_is_known() {
        // A scenario with every table parses: TABLES lists no name serde does not know,
        // and the schema has no table TABLES lacks (serde rejects unknown keys).
        let unknown = toml::from_str::<crate::ScenarioFile>("bogus = 1")
            .unwrap_err()
            .message()
            .to_string();
        for t in TABLES {
            assert!(unknown.contains(&format!("`{t}`")), "{t}: {unknown}");
        }
        let expected = unknown.matches('`').count() / 2 - 1;
        assert_eq!(expected, TABLES.len(), "{unknown}");
    }

    #[test]
    fn misspellings_are_matched() {
        assert_eq!(edits("targt", "target"), 1);
        assert_eq!(edits("", "run"), 3);
        assert_eq!(closest("targt"), Some("target"));
        assert_eq!(closest("servcer"), Some("servicer"));
        assert_eq!(closest("weather"), None);
    }
}
