//! FNV-1a: the layout hash, and (over 8-byte words) the stream digest of a run.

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
        h = h.wrapping_mul(FNV_PRIME);
    }
    h
}

/// The stream digest, continued from `h`, over `bytes`: FNV-1a's step over each 8-byte
/// little-endian word (then the bytes left over), eight times fewer multiplications than
/// over bytes. Each step is a bijection of the hash, so one changed word always changes
/// the digest.
pub fn digest(mut h: u64, bytes: &[u8]) -> u64 {
    let mut words = bytes.chunks_exact(8);
    for w in &mut words {
        h ^= u64::from_le_bytes(w.try_into().expect("8 bytes"));
        h = h.wrapping_mul(FNV_PRIME);
    }
    fnv1a(h, words.remainder())
}

/// FNV-1a's 64-bit prime.
const FNV_PRIME: u64 = 0x0000_0100_0000_01b3;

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
