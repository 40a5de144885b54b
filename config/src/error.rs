//! Configuration errors and where they point: the file, the line and the dotted key.

use std::fmt;

/// A configuration error: where (file, line, key) and what was expected.
#[derive(Clone, Debug, PartialEq)]
pub struct ConfigError {
    pub file: String,
    pub line: Option<usize>,
    /// Dotted key path, e.g. `run.dt_ns` or `disturbances[1].link`.
    pub key: Option<String>,
    pub message: String,
}

impl fmt::Display for ConfigError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.file)?;
        if let Some(l) = self.line {
            write!(f, ":{l}")?;
        }
        write!(f, ": ")?;
        if let Some(k) = &self.key {
            write!(f, "key `{k}`: ")?;
        }
        write!(f, "{}", self.message)
    }
}

impl std::error::Error for ConfigError {}

pub(crate) fn line_of(text: &str, byte: usize) -> usize {
    text.as_bytes()[..byte.min(text.len())]
        .iter()
        .filter(|&&b| b == b'\n')
        .count()
        + 1
}

/// One segment of a key path.
#[derive(Clone, Copy, Debug)]
pub enum Seg<'a> {
    Key(&'a str),
    Index(usize),
}

pub(crate) fn path_string(path: &[Seg]) -> String {
    let mut s = String::new();
    for seg in path {
        match seg {
            Seg::Key(k) => {
                if !s.is_empty() {
                    s.push('.');
                }
                s.push_str(k);
            }
            Seg::Index(i) => s.push_str(&format!("[{i}]")),
        }
    }
    s
}

/// Byte offset of the key at `path` (or of the deepest part of it that exists).
pub(crate) fn locate(text: &str, path: &[Seg]) -> Option<usize> {
    let doc = toml_edit::Document::parse(text).ok()?;
    find_in_table(doc.as_table(), path, None)
}

fn find_in_table(t: &toml_edit::Table, path: &[Seg], best: Option<usize>) -> Option<usize> {
    let Some((Seg::Key(k), rest)) = path.split_first() else {
        return best;
    };
    let best = t
        .key(k)
        .and_then(|key| key.span())
        .map(|s| s.start)
        .or(best);
    match t.get(k) {
        Some(item) => find_in_item(item, rest, best),
        None => best,
    }
}

fn find_in_item(item: &toml_edit::Item, path: &[Seg], best: Option<usize>) -> Option<usize> {
    use toml_edit::{Item, Value};
    let Some((seg, rest)) = path.split_first() else {
        return best;
    };
    match (*seg, item) {
        (Seg::Key(_), Item::Table(t)) => find_in_table(t, path, best),
        (Seg::Key(k), Item::Value(Value::InlineTable(t))) => {
            let best = t
                .key(k)
                .and_then(|key| key.span())
                .map(|s| s.start)
                .or(best);
            match t.get(k) {
                Some(v) => find_in_item(&Item::Value(v.clone()), rest, best),
                None => best,
            }
        }
        (Seg::Index(i), Item::ArrayOfTables(a)) => match a.get(i) {
            Some(t) => find_in_table(t, rest, t.span().map(|s| s.start).or(best)),
            None => best,
        },
        _ => best,
    }
}

/// The dotted key written on the line holding byte `at` (or the table it heads).
pub(crate) fn key_at(text: &str, at: usize) -> Option<String> {
    let line_start = text[..at.min(text.len())].rfind('\n').map_or(0, |i| i + 1);
    let line = text[line_start..].lines().next().unwrap_or("");
    let code = line.split('#').next().unwrap_or("").trim();
    let table_of = |l: &str| {
        l.trim()
            .trim_start_matches('[')
            .trim_end_matches(']')
            .trim()
            .to_string()
    };
    if code.starts_with('[') {
        return Some(table_of(code));
    }
    let key = code.split('=').next()?.trim();
    if key.is_empty() {
        return None;
    }
    let table = text[..line_start]
        .lines()
        .rev()
        .map(|l| l.split('#').next().unwrap_or("").trim())
        .find(|l| l.starts_with('['))
        .map(table_of);
    Some(match table {
        Some(t) => format!("{t}.{key}"),
        None => key.to_string(),
    })
}

/// A short hint for the commonest TOML mistakes.
pub(crate) fn expected_hint(message: &str) -> &'static str {
    if message.contains("unknown field") {
        " (check the spelling; unknown keys are errors)"
    } else {
        ""
    }
}
