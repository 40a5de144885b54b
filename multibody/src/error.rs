//! Errors raised while building a [`crate::Model`] from URDF.

use std::fmt;

/// What went wrong, for programs (tests assert on it); the message says it for people.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ModelErrorKind {
    FileMissing,
    Xml,
    NoLinks,
    DuplicateName,
    UnknownLink,
    TwoParents,
    Cycle,
    SeveralRoots,
    Unreachable,
    UnsupportedJoint,
    MimicJoint,
    ZeroAxis,
    NotFinite,
    MissingInertial,
    NonPositiveMass,
    InertiaNotPositiveDefinite,
    TriangleInequality,
    InvalidLimits,
    /// A `[[flex]]` link that cannot be made a beam.
    FlexibleLink,
    /// A `<collision>` geometry that cannot be used.
    CollisionGeometry,
}

/// The element an error is about.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Subject {
    Robot,
    Link(String),
    Joint(String),
}

/// An error with the file and line it comes from, when known.
#[derive(Clone, Debug)]
pub struct ModelError {
    pub kind: ModelErrorKind,
    pub subject: Subject,
    pub file: Option<String>,
    pub line: Option<usize>,
    pub message: String,
}

impl ModelError {
    pub(crate) fn new(kind: ModelErrorKind, subject: Subject, message: impl Into<String>) -> Self {
        Self {
            kind,
            subject,
            file: None,
            line: None,
            message: message.into(),
        }
    }

    pub(crate) fn at_line(mut self, line: Option<usize>) -> Self {
        if self.line.is_none() {
            self.line = line;
        }
        self
    }

    pub(crate) fn in_file(mut self, file: &str) -> Self {
        self.file = Some(file.to_string());
        self
    }
}

impl fmt::Display for ModelError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match (&self.file, self.line) {
            (Some(file), Some(line)) => write!(f, "{file}:{line}: ")?,
            (Some(file), None) => write!(f, "{file}: ")?,
            (None, Some(line)) => write!(f, "line {line}: ")?,
            (None, None) => {}
        }
        match &self.subject {
            Subject::Robot => {}
            Subject::Link(name) => write!(f, "link \"{name}\": ")?,
            Subject::Joint(name) => write!(f, "joint \"{name}\": ")?,
        }
        write!(f, "{}", self.message)
    }
}

impl std::error::Error for ModelError {}
