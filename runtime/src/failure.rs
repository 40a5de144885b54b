//! The transport's errors as run failures: which kind ([`FailureKind`]) and which
//! participant each [`BridgeError`] names. The text stays the transport's; what a run's
//! failure means (retry it or not) comes from the kind alone.

use spacehil_bridge::BridgeError;
use spacehil_mission::{FailureKind, RunError};
use spacehil_recorder::RecordError;

/// `e` as a run failure.
pub fn run_error(e: &BridgeError) -> RunError {
    let (kind, role) = match e {
        BridgeError::Ipc(_) => (FailureKind::Infrastructure, None),
        BridgeError::PeerDied(p) => (FailureKind::Died, Some(p.role)),
        BridgeError::Stalled { peer, .. } => (FailureKind::Stalled, Some(peer.role)),
        BridgeError::Frozen { peer, .. } => (FailureKind::Stopped, Some(peer.role)),
        BridgeError::Intruder(_) => (FailureKind::Intruder, None),
        BridgeError::RunIdInUse { .. } => (FailureKind::Infrastructure, None),
        BridgeError::NoPeer { role, .. } => (FailureKind::NeverJoined, Some(*role)),
        BridgeError::Mismatch(_) | BridgeError::Rejected(_) => (FailureKind::Mismatch, None),
        BridgeError::NotDraining { .. } => (FailureKind::Stalled, Some("recorder")),
    };
    RunError::new(kind, role, e.to_string())
}

/// The recorder's `e` as a run failure.
pub fn record_error(e: &RecordError) -> RunError {
    let (kind, role) = match e {
        RecordError::Transport(b) => return run_error(b),
        RecordError::NoPlant { .. } => (FailureKind::NeverJoined, Some("plant")),
        RecordError::Hello(_) => (FailureKind::Mismatch, Some("plant")),
        RecordError::Scene(_) | RecordError::Live(_) => (FailureKind::Input, Some("recorder")),
        RecordError::Write(_) | RecordError::Incomplete(_) => {
            (FailureKind::Failed, Some("recorder"))
        }
    };
    RunError::new(kind, role, e.to_string())
}

#[cfg(test)]
mod tests {
    use super::*;
    use spacehil_bridge::Peer;

    #[test]
    fn machine_failures_are_told_from_the_others() {
        let peer = Peer {
            role: "gnc",
            pid: 42,
            last_tick: 7,
        };
        let machine = [
            BridgeError::Ipc("create service: out of memory".into()),
            BridgeError::PeerDied(peer.clone()),
            BridgeError::Stalled {
                peer: peer.clone(),
                waited_ms: 2000,
            },
            BridgeError::Frozen {
                peer: peer.clone(),
                waited_ms: 2000,
            },
            BridgeError::RunIdInUse {
                run_id: "r".into(),
                role: "plant".into(),
                pid: 1,
            },
            BridgeError::NoPeer {
                role: "gnc",
                waited_ms: 10_000,
            },
            BridgeError::NotDraining {
                topic: "rec/truth".into(),
                waited_ms: 1000,
            },
        ];
        for e in machine {
            let r = run_error(&e);
            assert!(r.kind.retryable(), "{e}");
            assert_eq!(r.message, e.to_string());
            assert_eq!(r.role.as_deref(), e.blamed_role(), "{e}");
        }
        for e in [
            BridgeError::Mismatch("peer speaks interface version 4".into()),
            BridgeError::Intruder("pid 9 published on rec/command".into()),
        ] {
            assert!(!run_error(&e).kind.retryable(), "{e}");
        }
    }
}
