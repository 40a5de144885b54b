//! Why a run failed, typed: what kind of failure, which participant, and the sentence for
//! people. The plant's port, the supervisor, the CLI, the campaign and Python all carry
//! this one type; whether a campaign retries a run is a property of the kind
//! ([`FailureKind::retryable`]), never of the text.

use std::fmt;

use serde::{Deserialize, Serialize};

/// How a run failed. Serialized in snake case (`"never_joined"`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FailureKind {
    /// A participant's process ended without saying why (a crash, an exit code alone), or
    /// vanished under its peers.
    Died,
    /// A participant was killed by a signal that nobody in the run sent (the OOM killer,
    /// `kill -9`).
    Killed,
    /// A participant was stopped (SIGSTOP, Ctrl-Z, a debugger) for longer than its peers
    /// wait.
    Stopped,
    /// A participant was alive but silent for longer than its peers wait (the recorder:
    /// its buffer stayed full).
    Stalled,
    /// A participant did not join the run within the startup bound.
    NeverJoined,
    /// The machine refused something: shared memory, a process start, a run id in use.
    Infrastructure,
    /// A participant ended with an error of its own (its words are the message).
    Failed,
    /// The plant's state stopped being finite.
    Diverged,
    /// The flight software sent a command that was rejected, and the policy is to abort.
    BadCommand,
    /// A participant speaks another interface version or layout.
    Mismatch,
    /// A process that is not part of the run tried to take part.
    Intruder,
    /// The scenario, its overrides or the options cannot make a run.
    Input,
    /// Stopped by SIGINT, SIGTERM or SIGHUP (or a campaign's stop).
    Interrupted,
}

impl FailureKind {
    /// Whether the run failed for the machine it ran on (run it again), not for what it
    /// simulates or for the flight software under test (it would fail the same way).
    pub fn retryable(self) -> bool {
        match self {
            FailureKind::Died
            | FailureKind::Killed
            | FailureKind::Stopped
            | FailureKind::Stalled
            | FailureKind::NeverJoined
            | FailureKind::Infrastructure => true,
            FailureKind::Failed
            | FailureKind::Diverged
            | FailureKind::BadCommand
            | FailureKind::Mismatch
            | FailureKind::Intruder
            | FailureKind::Input
            | FailureKind::Interrupted => false,
        }
    }

    /// Its name as serialized (`"never_joined"`).
    pub fn name(self) -> &'static str {
        match self {
            FailureKind::Died => "died",
            FailureKind::Killed => "killed",
            FailureKind::Stopped => "stopped",
            FailureKind::Stalled => "stalled",
            FailureKind::NeverJoined => "never_joined",
            FailureKind::Infrastructure => "infrastructure",
            FailureKind::Failed => "failed",
            FailureKind::Diverged => "diverged",
            FailureKind::BadCommand => "bad_command",
            FailureKind::Mismatch => "mismatch",
            FailureKind::Intruder => "intruder",
            FailureKind::Input => "input",
            FailureKind::Interrupted => "interrupted",
        }
    }
}

impl fmt::Display for FailureKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// Why a run failed.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct RunError {
    pub kind: FailureKind,
    /// The participant that failed ("plant", "gnc" or "recorder"), when one did.
    pub role: Option<String>,
    /// Why, for people (what `spacehil run` prints).
    pub message: String,
}

impl RunError {
    pub fn new(kind: FailureKind, role: Option<&str>, message: impl Into<String>) -> Self {
        Self {
            kind,
            role: role.map(str::to_string),
            message: message.into(),
        }
    }

    /// The same failure with `prefix` before its message (`"plant: "`).
    pub fn prefixed(mut self, prefix: &str) -> Self {
        self.message.insert_str(0, prefix);
        self
    }

    /// The one-line JSON form (`{"kind":…,"role":…,"message":…}`).
    pub fn to_json(&self) -> String {
        serde_json::to_string(self).expect("a RunError serializes")
    }
}

impl fmt::Display for RunError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.message)
    }
}

impl std::error::Error for RunError {}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn kinds_serialize_by_their_names_and_say_whether_to_retry() {
        let all = [
            FailureKind::Died,
            FailureKind::Killed,
            FailureKind::Stopped,
            FailureKind::Stalled,
            FailureKind::NeverJoined,
            FailureKind::Infrastructure,
            FailureKind::Failed,
            FailureKind::Diverged,
            FailureKind::BadCommand,
            FailureKind::Mismatch,
            FailureKind::Intruder,
            FailureKind::Input,
            FailureKind::Interrupted,
        ];
        for k in all {
            let json = serde_json::to_string(&k).unwrap();
            assert_eq!(json, format!("\"{}\"", k.name()));
            assert_eq!(serde_json::from_str::<FailureKind>(&json).unwrap(), k);
        }
        let retried: Vec<_> = all.iter().filter(|k| k.retryable()).collect();
        assert_eq!(retried.len(), 6);
        assert!(!FailureKind::Diverged.retryable() && FailureKind::Killed.retryable());
    }

    #[test]
    fn an_error_round_trips_through_json() {
        let e = RunError::new(FailureKind::Stalled, Some("gnc"), "peer gnc stalled")
            .prefixed("plant: ");
        assert_eq!(e.to_string(), "plant: peer gnc stalled");
        let back: RunError = serde_json::from_str(&e.to_json()).unwrap();
        assert_eq!(back, e);
    }
}
