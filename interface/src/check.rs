//! Checks a receiver makes before trusting a message.

use crate::layout::layout_hash;
use crate::messages::{name_str, Command, Header, Kind, INTERFACE_VERSION, MAGIC};

/// Whether a header comes from a peer that speaks this interface, naming both versions
/// if not. Allocates nothing unless it fails (it runs on every message).
pub fn check_header(h: &Header, kind: Kind, run_id: &str) -> Result<(), String> {
    if h.magic != MAGIC {
        return Err(format!(
            "bad magic 0x{:08x} (expected 0x{MAGIC:08x}): not a spacehil message",
            h.magic
        ));
    }
    if h.interface_version != INTERFACE_VERSION {
        return Err(format!(
            "peer speaks interface version {}, this side speaks version {INTERFACE_VERSION}",
            h.interface_version
        ));
    }
    if h.kind != kind as u32 {
        return Err(format!(
            "message kind {} where {:?} ({}) was expected",
            h.kind, kind, kind as u32
        ));
    }
    let end = h
        .run_id
        .iter()
        .position(|&c| c == 0)
        .unwrap_or(h.run_id.len());
    if &h.run_id[..end] != run_id.as_bytes() {
        let theirs = name_str(&h.run_id);
        return Err(format!("message of run \"{theirs}\" on run \"{run_id}\""));
    }
    Ok(())
}

/// Whether a peer's layout hash equals ours.
pub fn check_layout(theirs: u64) -> Result<(), String> {
    let ours = layout_hash();
    if theirs != ours {
        return Err(format!(
            "peer's message layouts hash to 0x{theirs:016x}, this side's to 0x{ours:016x} \
             (rebuild the peer against the same spacehil.h / spacehil-interface)"
        ));
    }
    Ok(())
}

/// Why a command is refused for tick `tick` of a robot with `n` joints.
pub fn check_command(c: &Command, tick: u64, n: usize, run_id: &str) -> Result<(), String> {
    check_header(&c.header, Kind::Command, run_id)?;
    if c.header.tick != tick {
        return Err(format!("command for tick {} at tick {tick}", c.header.tick));
    }
    if c.header.n as usize != n {
        return Err(format!(
            "command for {} joints; the robot has {n}",
            c.header.n
        ));
    }
    let values = c.joint_effort[..n]
        .iter()
        .chain(&c.base_force_b)
        .chain(&c.base_torque_b);
    if let Some((i, v)) = values.enumerate().find(|(_, v)| !v.is_finite()) {
        let what = if i < n {
            format!("joint_effort[{i}]")
        } else if i < n + 3 {
            format!("base_force_b[{}]", i - n)
        } else {
            format!("base_torque_b[{}]", i - n - 3)
        };
        return Err(format!("{what} is {v} at tick {tick}"));
    }
    Ok(())
}
