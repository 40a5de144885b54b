//! Whether a failed run failed for its physics or flight software (it would fail the same
//! way again: a diverged state, a rejected command, a bad scenario) or for the machine it
//! ran on (a peer that never joined or went silent, a process killed from outside, a
//! transport error), which a campaign retries. Reads the texts spacehil itself writes
//! (`BridgeError`'s and the launcher's); the tests tie the two together.

/// What a run that would fail the same way again says.
const DETERMINISTIC: &[&str] = &["command rejected", "diverged", "interface mismatch"];

/// What a run that failed for the machine says.
const INFRASTRUCTURE: &[&str] = &[
    "iceoryx2: ",
    " died",
    " stalled: no answer",
    " is stopped (SIGSTOP",
    " was stopped (SIGSTOP",
    "is in use: its ",
    " joined the run within ",
    "recorder stopped draining",
    " was killed by ",
    "cannot start the ",
];

/// Whether a run that failed with `reason` failed for the machine (retry it), not for what
/// it simulates.
pub fn infrastructure_failure(reason: &str) -> bool {
    !DETERMINISTIC.iter().any(|m| reason.contains(m))
        && INFRASTRUCTURE.iter().any(|m| reason.contains(m))
}

#[cfg(test)]
mod tests {
    use super::*;
    use spacehil_bridge::{BridgeError, Peer};

    #[test]
    fn machine_failures_are_told_from_physics_ones() {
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
            assert!(infrastructure_failure(&format!("plant: {e}")), "{e}");
        }
        let physics = [
            BridgeError::BadCommand("joint_effort[0] is NaN at tick 5 (policy: abort)".into()),
            BridgeError::Diverged("the simulation diverged at t = 1.000 s".into()),
            BridgeError::Mismatch("peer speaks interface version 4".into()),
        ];
        for e in physics {
            assert!(!infrastructure_failure(&format!("plant: {e}")), "{e}");
        }
        assert!(infrastructure_failure(
            "gnc (pid 9) was killed by SIGKILL (not by spacehil)"
        ));
        assert!(!infrastructure_failure("interrupted"));
        assert!(!infrastructure_failure(
            "scenario: servicer.mass_kg must be positive"
        ));
    }
}
