//! Checks a receiver makes before trusting a message.

use crate::layout::layout_hash;
use crate::messages::{name_str, Command, Header, Kind, INTERFACE_VERSION, MAGIC};
use crate::{Message, Prim};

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

/// Replaces every non-finite `f64` of `m` by the same element of `fallback` (a receiver's
/// last good message); returns how many it replaced. Allocates nothing.
pub fn replace_non_finite<M: Message>(m: &mut M, fallback: &M) -> usize {
    let good = bytemuck::bytes_of(fallback);
    let bytes = bytemuck::bytes_of_mut(m);
    let mut replaced = 0;
    for f in M::INFO.fields.iter().filter(|f| f.prim == Prim::F64) {
        for i in 0..f.count.max(1) {
            let at = f.offset + 8 * i;
            let v = f64::from_ne_bytes(bytes[at..at + 8].try_into().expect("8 bytes"));
            if !v.is_finite() {
                bytes[at..at + 8].copy_from_slice(&good[at..at + 8]);
                replaced += 1;
            }
        }
    }
    replaced
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::messages::Measurement;
    use bytemuck::Zeroable;

    #[test]
    fn non_finite_values_are_replaced_by_the_fallbacks() {
        let mut m = Measurement::zeroed();
        let mut good = Measurement::zeroed();
        good.joint_position[3] = 0.25;
        good.base_rate_b[2] = -1.5;
        m.joint_position[3] = f64::NAN;
        m.base_rate_b[2] = f64::INFINITY;
        m.joint_rate[0] = 2.0;
        assert_eq!(replace_non_finite(&mut m, &good), 2);
        assert_eq!(m.joint_position[3], 0.25);
        assert_eq!(m.base_rate_b[2], -1.5);
        assert_eq!(m.joint_rate[0], 2.0, "finite values stay");
        assert_eq!(replace_non_finite(&mut m, &good), 0);
    }
}
