//! FNV-1a: the stream digest of a run (and the layout hash).

use bytemuck::Pod;

use crate::messages::{Header, NAME_LEN};

/// FNV-1a's offset basis: the hash of nothing.
pub const FNV_START: u64 = 0xcbf2_9ce4_8422_2325;

/// The digest of an empty stream.
pub const DIGEST_START: u64 = FNV_START;

/// FNV-1a, continued from `h`, over `bytes`.
pub fn fnv1a(mut h: u64, bytes: &[u8]) -> u64 {
    for &b in bytes {
        h ^= b as u64;
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

/// [`fnv1a`] under the name the stream digest uses.
pub fn digest(h: u64, bytes: &[u8]) -> u64 {
    fnv1a(h, bytes)
}

/// The bytes of a message (every message is `Pod`: `repr(C)`, padding-free, any bit
/// pattern valid).
pub fn bytes_of<T: Pod>(m: &T) -> &[u8] {
    bytemuck::bytes_of(m)
}

/// [`digest`] over a message's bytes except the run id (so runs of the same stream under
/// different ids agree).
pub fn digest_message<T: crate::Message>(h: u64, m: &T) -> u64 {
    let b = bytes_of(m);
    let run_id = std::mem::offset_of!(Header, run_id);
    digest(digest(h, &b[..run_id]), &b[run_id + NAME_LEN..])
}
