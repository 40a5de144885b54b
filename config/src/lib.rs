//! spacehil's scenario configuration: the TOML schema ([`schema`]), validation, defaults
//! and errors that name the file, the line and the key and say what was expected.
//! No physics here: checks that need the robot (joint names) are made by whoever loads it,
//! with [`Scenario::error_at`] to point at the offending key.

mod epoch;
mod error;
mod numbers;
mod overrides;
pub mod schema;
mod tables;
mod validate;

use std::path::{Path, PathBuf};

use epoch::parse_utc;
use error::{expected_hint, key_at, line_of, locate, path_string};
pub use error::{ConfigError, Seg};
use numbers::check_numbers;
pub use overrides::Override;
pub use schema::*;
use tables::unknown_table;
pub use validate::{MAX_FAULTS, MAX_FAULT_DELAY_TICKS};

/// A validated scenario with its source kept for error reporting and for logs.
#[derive(Clone, Debug)]
pub struct Scenario {
    pub spec: ScenarioFile,
    /// The scenario file as given.
    pub path: PathBuf,
    /// Its text, verbatim (recorded in logs).
    pub text: String,
    /// The robot URDF, resolved against the scenario's folder.
    pub robot_path: PathBuf,
}

/// Longest run a scenario may ask for [s] (its tick buffers are sized up front).
pub const MAX_DURATION_S: f64 = 1e6;

impl Scenario {
    /// Reads, parses and validates a scenario file.
    pub fn from_file(path: impl AsRef<Path>) -> Result<Scenario, ConfigError> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|e| ConfigError {
            file: path.display().to_string(),
            line: None,
            key: None,
            message: format!("cannot read the scenario file: {e}"),
        })?;
        Self::from_str_at(&text, path)
    }

    /// Parses and validates scenario text that came from `path` (for messages and for
    /// resolving the robot path).
    pub fn from_str_at(text: &str, path: &Path) -> Result<Scenario, ConfigError> {
        let file = path.display().to_string();
        check_numbers(text, &file)?;
        let spec: ScenarioFile = toml::from_str(text).map_err(|e| {
            let parsed = ConfigError {
                file: file.clone(),
                line: e.span().map(|s| line_of(text, s.start)),
                key: e.span().and_then(|s| key_at(text, s.start)),
                message: e.message().trim().replace('\n', "; ") + expected_hint(e.message()),
            };
            // A misspelt table first, unless serde found an earlier mistake that is not
            // the table it left incomplete.
            match unknown_table(text, &file) {
                Some(t)
                    if e.message().contains("missing field")
                        || parsed.line.is_none_or(|l| t.line.unwrap_or(0) <= l) =>
                {
                    t
                }
                _ => parsed,
            }
        })?;
        let dir = path.parent().unwrap_or(Path::new("."));
        let robot_path = dir.join(&spec.run.robot);
        let s = Scenario {
            spec,
            path: path.to_path_buf(),
            text: text.to_string(),
            robot_path,
        };
        s.validate()?;
        Ok(s)
    }

    /// An error pointing at the key `path` of this scenario's file.
    pub fn error_at(&self, path: &[Seg], message: impl Into<String>) -> ConfigError {
        ConfigError {
            file: self.path.display().to_string(),
            line: locate(&self.text, path).map(|b| line_of(&self.text, b)),
            key: Some(path_string(path)),
            message: message.into(),
        }
    }

    /// `[orbit] epoch_utc` in nanoseconds since 1970-01-01T00:00:00Z (0 without one;
    /// checked when the scenario was read).
    pub fn epoch_unix_ns(&self) -> i64 {
        self.spec
            .orbit
            .epoch_utc
            .as_deref()
            .and_then(|t| parse_utc(t).ok())
            .unwrap_or(0)
    }

    /// Number of plant steps per control period.
    pub fn steps_per_control(&self) -> u64 {
        self.spec.run.control_period_ns / self.spec.run.dt_ns
    }

    /// Sets the run's duration [s] (`--duration`), checked like the file's.
    pub fn set_duration_s(&mut self, d: f64) -> Result<(), DurationError> {
        if !(d.is_finite() && d > 0.0 && d <= MAX_DURATION_S) {
            return Err(DurationError(d));
        }
        self.spec.run.duration_s = d;
        Ok(())
    }

    /// Number of control periods in the run.
    pub fn control_ticks(&self) -> u64 {
        let period_s = self.spec.run.control_period_ns as f64 * 1e-9;
        (self.spec.run.duration_s / period_s).round() as u64
    }

    /// The files the scenario reads besides itself and its robot (target feature meshes).
    pub fn input_files(&self) -> Vec<PathBuf> {
        self.spec
            .target
            .features
            .iter()
            .filter_map(|f| f.mesh.as_deref())
            .map(|m| self.resolve(m))
            .collect()
    }

    /// A path given in the scenario, relative to the scenario file.
    pub fn resolve(&self, relative: &str) -> PathBuf {
        self.path
            .parent()
            .unwrap_or(std::path::Path::new("."))
            .join(relative)
    }
}

/// A run duration out of range (`--duration`, `duration_s=`) [s].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DurationError(pub f64);

impl std::fmt::Display for DurationError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "duration {}: expected a positive number of seconds, at most {MAX_DURATION_S}",
            self.0
        )
    }
}

impl std::error::Error for DurationError {}
