//! Checks a receiver makes before trusting a message.

use std::fmt;

use crate::layout::layout_hash;
use crate::messages::{
    name_bytes, name_str, Command, Header, Kind, INTERFACE_VERSION, MAGIC, NAME_LEN,
};
use crate::{Message, Prim};

/// Why a message is refused. Copy and allocation-free (the checks run on every message);
/// its text (Display) names what was expected.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Rejected {
    /// Not a spacehil message.
    Magic(u32),
    /// The peer speaks another interface version.
    Version(u32),
    /// A message of another kind than the one expected here.
    Kind { got: u32, expected: Kind },
    /// A message of another run.
    Run {
        theirs: [u8; NAME_LEN],
        ours: [u8; NAME_LEN],
    },
    /// The peer's message layouts differ from ours.
    Layout { theirs: u64, ours: u64 },
    /// A command for another tick.
    Tick { got: u64, expected: u64 },
    /// A command for another number of joints.
    Joints { got: u32, robot: usize },
    /// A command value that is NaN or infinite: `field[index]` at `tick`.
    NotFinite {
        field: &'static str,
        index: usize,
        value: f64,
        tick: u64,
    },
}

impl fmt::Display for Rejected {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Rejected::Magic(m) => write!(
                f,
                "bad magic 0x{m:08x} (expected 0x{MAGIC:08x}): not a spacehil message"
            ),
            Rejected::Version(v) => write!(
                f,
                "peer speaks interface version {v}, this side speaks version {INTERFACE_VERSION}"
            ),
            Rejected::Kind { got, expected } => write!(
                f,
                "message kind {got} where {expected:?} ({}) was expected",
                *expected as u32
            ),
            Rejected::Run { theirs, ours } => write!(
                f,
                "message of run \"{}\" on run \"{}\"",
                name_str(theirs),
                name_str(ours)
            ),
            Rejected::Layout { theirs, ours } => write!(
                f,
                "peer's message layouts hash to 0x{theirs:016x}, this side's to 0x{ours:016x} \
                 (rebuild the peer against the same spacehil.h / spacehil-interface)"
            ),
            Rejected::Tick { got, expected } => {
                write!(f, "command for tick {got} at tick {expected}")
            }
            Rejected::Joints { got, robot } => {
                write!(f, "command for {got} joints; the robot has {robot}")
            }
            Rejected::NotFinite {
                field,
                index,
                value,
                tick,
            } => write!(f, "{field}[{index}] is {value} at tick {tick}"),
        }
    }
}

impl std::error::Error for Rejected {}

/// Whether a header comes from a peer that speaks this interface, naming both versions
/// if not.
pub fn check_header(h: &Header, kind: Kind, run_id: &str) -> Result<(), Rejected> {
    if h.magic != MAGIC {
        return Err(Rejected::Magic(h.magic));
    }
    if h.interface_version != INTERFACE_VERSION {
        return Err(Rejected::Version(h.interface_version));
    }
    if h.kind != kind as u32 {
        return Err(Rejected::Kind {
            got: h.kind,
            expected: kind,
        });
    }
    let end = h
        .run_id
        .iter()
        .position(|&c| c == 0)
        .unwrap_or(h.run_id.len());
    if &h.run_id[..end] != run_id.as_bytes() {
        return Err(Rejected::Run {
            theirs: h.run_id,
            ours: name_bytes(run_id),
        });
    }
    Ok(())
}

/// Whether a peer's layout hash equals ours.
pub fn check_layout(theirs: u64) -> Result<(), Rejected> {
    let ours = layout_hash();
    if theirs != ours {
        return Err(Rejected::Layout { theirs, ours });
    }
    Ok(())
}

/// Why a command is refused for tick `tick` of a robot with `n` joints.
pub fn check_command(c: &Command, tick: u64, n: usize, run_id: &str) -> Result<(), Rejected> {
    check_header(&c.header, Kind::Command, run_id)?;
    if c.header.tick != tick {
        return Err(Rejected::Tick {
            got: c.header.tick,
            expected: tick,
        });
    }
    if c.header.n as usize != n {
        return Err(Rejected::Joints {
            got: c.header.n,
            robot: n,
        });
    }
    let values = c.joint_effort[..n]
        .iter()
        .chain(&c.base_force_b)
        .chain(&c.base_torque_b);
    if let Some((i, &value)) = values.enumerate().find(|(_, v)| !v.is_finite()) {
        let (field, index) = if i < n {
            ("joint_effort", i)
        } else if i < n + 3 {
            ("base_force_b", i - n)
        } else {
            ("base_torque_b", i - n - 3)
        };
        return Err(Rejected::NotFinite {
            field,
            index,
            value,
            tick,
        });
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
