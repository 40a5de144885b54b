//! What crosses the link: one interface message (or a short text) per frame, numbered and
//! sealed with the run's secret.
//!
//! Layout, little-endian: `magic` u32 ("SHGW"), `version` u16, `kind` u8, `dir` u8
//! ([`Dir`]), `seq` u64 (1, 2, 3, ... per sender and key; heartbeats count on their own),
//! `len` u32 (payload bytes), `flags` u32 (bit 0: sealed), the payload, then `mac` u64:
//! the keyed BLAKE2b-64 of everything before it (0 when unsealed). Interface messages
//! travel as their C layout, so both hosts must share a byte order (the magic tells).

use bytemuck::Pod;
use spacehil_bridge::auth::RunSecret;
use spacehil_interface::{bytes_of, Command, End, Hello, Measurement, Ready, Telemetry};

const MAGIC: u32 = 0x5747_4853;
const VERSION: u16 = 1;
const HEADER: usize = 24;
const MAC: usize = 8;
/// Longest payload accepted (the largest interface message is a few kB).
const MAX_PAYLOAD: usize = 64 * 1024;
/// Longest text in a [`Frame::Lost`] or [`Frame::Done`].
pub const MAX_TEXT: usize = 512;
const SEALED: u32 = 1;

/// Which way a frame goes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Dir {
    /// Bench (plant) to flight host.
    ToFlight = 1,
    /// Flight host to bench.
    ToBench = 2,
}

impl Dir {
    pub fn key(self) -> &'static str {
        match self {
            Dir::ToFlight => "to-flight",
            Dir::ToBench => "to-bench",
        }
    }
}

/// One frame's content.
// Frames are moved between threads by value, once per tick.
#[allow(clippy::large_enum_variant)]
#[derive(Clone, Debug)]
pub enum Frame {
    Hello(Hello),
    Ready(Ready),
    Measurement(Measurement),
    Command(Command),
    Telemetry(Telemetry),
    End(End),
    /// The sender's side of the run is lost (its peer died, stalled or never came): why.
    Lost(String),
    /// The flight host delivered End and its flight software is done: how it ended.
    Done(String),
    Heartbeat,
}

impl Frame {
    fn kind(&self) -> u8 {
        match self {
            Frame::Hello(_) => 1,
            Frame::Ready(_) => 2,
            Frame::Measurement(_) => 3,
            Frame::Command(_) => 5,
            Frame::End(_) => 7,
            Frame::Telemetry(_) => 8,
            Frame::Lost(_) => 20,
            Frame::Done(_) => 21,
            Frame::Heartbeat => 22,
        }
    }

    fn payload(&self) -> &[u8] {
        match self {
            Frame::Hello(m) => bytes_of(m),
            Frame::Ready(m) => bytes_of(m),
            Frame::Measurement(m) => bytes_of(m),
            Frame::Command(m) => bytes_of(m),
            Frame::Telemetry(m) => bytes_of(m),
            Frame::End(m) => bytes_of(m),
            Frame::Lost(t) | Frame::Done(t) => t.as_bytes(),
            Frame::Heartbeat => &[],
        }
    }

    /// The frame's name, for messages.
    pub fn name(&self) -> &'static str {
        match self {
            Frame::Hello(_) => "Hello",
            Frame::Ready(_) => "Ready",
            Frame::Measurement(_) => "Measurement",
            Frame::Command(_) => "Command",
            Frame::Telemetry(_) => "Telemetry",
            Frame::End(_) => "End",
            Frame::Lost(_) => "Lost",
            Frame::Done(_) => "Done",
            Frame::Heartbeat => "Heartbeat",
        }
    }
}

/// Encodes `frame` as frame number `seq` going `dir`, sealed with `secret` when there is
/// one.
pub fn encode(frame: &Frame, dir: Dir, seq: u64, secret: Option<&RunSecret>) -> Vec<u8> {
    let payload = frame.payload();
    let len = payload.len().min(MAX_PAYLOAD);
    let mut out = Vec::with_capacity(HEADER + len + MAC);
    out.extend_from_slice(&MAGIC.to_le_bytes());
    out.extend_from_slice(&VERSION.to_le_bytes());
    out.push(frame.kind());
    out.push(dir as u8);
    out.extend_from_slice(&seq.to_le_bytes());
    out.extend_from_slice(&(len as u32).to_le_bytes());
    let flags = if secret.is_some() { SEALED } else { 0 };
    out.extend_from_slice(&flags.to_le_bytes());
    out.extend_from_slice(&payload[..len]);
    let mac = secret.map(|s| s.tag(&out)).unwrap_or(0);
    out.extend_from_slice(&mac.to_le_bytes());
    out
}

/// Why a frame was refused.
#[derive(Debug, PartialEq)]
pub enum Refused {
    /// Not a frame of this protocol, version or byte order, or cut short: names what.
    Malformed(String),
    /// Sealed with another secret, or not sealed where this side holds one (or the
    /// reverse): says which.
    Unsealed(String),
}

fn u32_at(b: &[u8], at: usize) -> u32 {
    u32::from_le_bytes(b[at..at + 4].try_into().expect("4 bytes"))
}

fn u64_at(b: &[u8], at: usize) -> u64 {
    u64::from_le_bytes(b[at..at + 8].try_into().expect("8 bytes"))
}

fn message<M: Pod>(payload: &[u8], what: &str) -> Result<M, Refused> {
    if payload.len() != std::mem::size_of::<M>() {
        return Err(Refused::Malformed(format!(
            "a {what} of {} bytes where this side's interface has {} (the two hosts run \
             different spacehil versions)",
            payload.len(),
            std::mem::size_of::<M>()
        )));
    }
    Ok(bytemuck::pod_read_unaligned(payload))
}

/// Decodes a frame going `dir`: its number and content. Checks the layout, the direction
/// and the seal (not the number: see [`Sequence`]).
pub fn decode(bytes: &[u8], dir: Dir, secret: Option<&RunSecret>) -> Result<(u64, Frame), Refused> {
    if bytes.len() < HEADER + MAC {
        return Err(Refused::Malformed(format!(
            "{} bytes, shorter than any frame",
            bytes.len()
        )));
    }
    let magic = u32_at(bytes, 0);
    if magic == MAGIC.swap_bytes() {
        return Err(Refused::Malformed(
            "the other host has the opposite byte order; spacehil's messages travel as \
             their C layout, so both hosts must share it"
                .into(),
        ));
    }
    if magic != MAGIC {
        return Err(Refused::Malformed(format!(
            "magic {magic:#010x}, not a spacehil gateway frame"
        )));
    }
    let version = u16::from_le_bytes([bytes[4], bytes[5]]);
    if version != VERSION {
        return Err(Refused::Malformed(format!(
            "gateway protocol version {version}, this side speaks {VERSION}"
        )));
    }
    let (kind, frame_dir) = (bytes[6], bytes[7]);
    if frame_dir != dir as u8 {
        return Err(Refused::Malformed(format!(
            "a frame going the other way (direction {frame_dir})"
        )));
    }
    let seq = u64_at(bytes, 8);
    let len = u32_at(bytes, 16) as usize;
    let flags = u32_at(bytes, 20);
    if len > MAX_PAYLOAD || bytes.len() != HEADER + len + MAC {
        return Err(Refused::Malformed(format!(
            "a payload of {len} bytes in a frame of {} bytes",
            bytes.len()
        )));
    }
    let body = &bytes[..HEADER + len];
    let mac = u64_at(bytes, HEADER + len);
    match (secret, flags & SEALED != 0) {
        (Some(s), true) if s.tag(body) != mac => {
            return Err(Refused::Unsealed(
                "sealed with another secret (another run, or an intruder)".into(),
            ))
        }
        (Some(_), false) => {
            return Err(Refused::Unsealed(format!(
                "not sealed: the other side has no {} (export the same value on both hosts)",
                spacehil_bridge::auth::SECRET_ENV
            )))
        }
        (None, true) => {
            return Err(Refused::Unsealed(format!(
                "sealed, but this side has no {} (export the same value on both hosts)",
                spacehil_bridge::auth::SECRET_ENV
            )))
        }
        _ => {}
    }
    let payload = &body[HEADER..];
    let text = |what: &str| -> Result<String, Refused> {
        if payload.len() > MAX_TEXT {
            return Err(Refused::Malformed(format!(
                "a {what} text of {} bytes",
                payload.len()
            )));
        }
        Ok(String::from_utf8_lossy(payload).into_owned())
    };
    let frame = match kind {
        1 => Frame::Hello(message(payload, "Hello")?),
        2 => Frame::Ready(message(payload, "Ready")?),
        3 => Frame::Measurement(message(payload, "Measurement")?),
        5 => Frame::Command(message(payload, "Command")?),
        7 => Frame::End(message(payload, "End")?),
        8 => Frame::Telemetry(message(payload, "Telemetry")?),
        20 => Frame::Lost(text("Lost")?),
        21 => Frame::Done(text("Done")?),
        22 if payload.is_empty() => Frame::Heartbeat,
        k => return Err(Refused::Malformed(format!("unknown frame kind {k}"))),
    };
    Ok((seq, frame))
}

/// The numbering of one sender's frames on one key: from the first heard (what was sent
/// before the link came up is gone), one by one with no gap and no repeat (the link is
/// reliable and ordered; a gap means frames were lost, a repeat a replay or a second
/// sender).
#[derive(Default)]
pub struct Sequence {
    last: u64,
}

impl Sequence {
    pub fn accept(&mut self, seq: u64) -> Result<(), String> {
        if seq == self.last + 1 || (self.last == 0 && seq > 0) {
            self.last = seq;
            return Ok(());
        }
        Err(if seq <= self.last {
            format!(
                "frame {seq} after frame {}: a replay, or a second gateway on this run",
                self.last
            )
        } else {
            format!(
                "frame {seq} after frame {}: the link lost {} frames",
                self.last,
                seq - self.last - 1
            )
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use spacehil_interface::{Header, Kind};

    fn secret(b: u8) -> RunSecret {
        RunSecret::from_hex(&format!("{b:02x}").repeat(16)).unwrap()
    }

    fn command(tick: u64) -> Command {
        let mut c = Command::zero(tick, 7);
        c.header = Header::new(Kind::Command, "r1", 7, tick, tick as i64 * 10_000_000);
        c.joint_effort[3] = -1.25;
        c
    }

    #[test]
    fn a_sealed_frame_comes_back_whole() {
        let s = secret(7);
        let bytes = encode(&Frame::Command(command(42)), Dir::ToBench, 5, Some(&s));
        let (seq, f) = decode(&bytes, Dir::ToBench, Some(&s)).unwrap();
        assert_eq!(seq, 5);
        match f {
            Frame::Command(c) => assert_eq!(bytes_of(&c), bytes_of(&command(42))),
            other => panic!("{other:?}"),
        }
        let bytes = encode(&Frame::Lost("gnc died".into()), Dir::ToFlight, 1, None);
        assert!(matches!(
            decode(&bytes, Dir::ToFlight, None),
            Ok((1, Frame::Lost(t))) if t == "gnc died"
        ));
    }

    #[test]
    fn forged_cut_or_misdirected_frames_are_refused() {
        let (s, other) = (secret(7), secret(8));
        let good = encode(&Frame::Command(command(1)), Dir::ToBench, 1, Some(&s));
        assert!(matches!(
            decode(&good, Dir::ToBench, Some(&other)),
            Err(Refused::Unsealed(_))
        ));
        assert!(matches!(
            decode(&good, Dir::ToBench, None),
            Err(Refused::Unsealed(_))
        ));
        let plain = encode(&Frame::Command(command(1)), Dir::ToBench, 1, None);
        assert!(matches!(
            decode(&plain, Dir::ToBench, Some(&s)),
            Err(Refused::Unsealed(_))
        ));
        assert!(matches!(
            decode(&good, Dir::ToFlight, Some(&s)),
            Err(Refused::Malformed(_))
        ));
        // Every single flipped bit is caught by the seal or the layout checks.
        for i in 0..good.len() {
            let mut bad = good.clone();
            bad[i] ^= 0x10;
            assert!(decode(&bad, Dir::ToBench, Some(&s)).is_err(), "byte {i}");
        }
        for cut in [0, 10, HEADER, good.len() - 1] {
            assert!(decode(&good[..cut], Dir::ToBench, Some(&s)).is_err());
        }
        let mut swapped = good.clone();
        swapped[..4].copy_from_slice(&MAGIC.swap_bytes().to_le_bytes());
        match decode(&swapped, Dir::ToBench, Some(&s)) {
            Err(Refused::Malformed(m)) => assert!(m.contains("byte order"), "{m}"),
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn a_message_of_another_size_is_named() {
        let s = secret(1);
        let mut bytes = encode(&Frame::Heartbeat, Dir::ToBench, 1, Some(&s));
        bytes[6] = 5; // a "Command" with no payload
        let n = bytes.len() - MAC;
        let mac = s.tag(&bytes[..n]);
        bytes[n..].copy_from_slice(&mac.to_le_bytes());
        match decode(&bytes, Dir::ToBench, Some(&s)) {
            Err(Refused::Malformed(m)) => assert!(m.contains("different spacehil versions"), "{m}"),
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn sequences_have_no_gaps_and_no_repeats() {
        let mut q = Sequence::default();
        assert!(q.accept(0).is_err());
        assert!(q.accept(1).is_ok());
        assert!(q.accept(2).is_ok());
        assert!(q.accept(2).unwrap_err().contains("replay"));
        assert!(q.accept(5).unwrap_err().contains("lost 2 frames"));
        assert!(q.accept(3).is_ok());
        let mut late = Sequence::default();
        assert!(
            late.accept(7).is_ok(),
            "frames sent before the link came up are gone"
        );
        assert!(late.accept(8).is_ok());
    }
}
