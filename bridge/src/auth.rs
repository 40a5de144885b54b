//! Who may take part in a run: a per-run secret that the launcher hands its children (and
//! `--gnc-cmd` controllers) in [`SECRET_ENV`], and the keyed BLAKE2b-64 tag that every
//! Hello and Ready carries in its `auth` field (over the message's bytes with `auth`
//! zeroed). A peer without the secret cannot produce a Hello or Ready the others accept.
//!
//! Threat model (bridge/README.md): another process of the same user that was not handed
//! the secret, and untrusted files. A same-user process that reads other processes'
//! memory or environment (ptrace, /proc/PID/environ) is out of reach of any in-band check;
//! run the bench under its own user for that.

use blake2::digest::consts::U8;
use blake2::digest::Mac;
use blake2::Blake2bMac;

use spacehil_interface::{bytes_of, Hello, Ready};

/// The environment variable that carries a run's secret: 32 hexadecimal digits.
pub const SECRET_ENV: &str = "SPACEHIL_RUN_SECRET";

/// Why there is no usable run secret.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum SecretError {
    /// The operating system has no random source to make one.
    NoRandomSource(String),
    /// [`SECRET_ENV`] holds something other than 32 hexadecimal digits.
    Malformed { chars: usize },
    /// [`SECRET_ENV`] is not text.
    NotText,
}

impl std::fmt::Display for SecretError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            SecretError::NoRandomSource(e) => {
                write!(f, "no random source for the run secret: {e}")
            }
            SecretError::Malformed { chars } => write!(
                f,
                "{SECRET_ENV} must be 32 hexadecimal digits (it has {chars} characters)"
            ),
            SecretError::NotText => write!(
                f,
                "{SECRET_ENV}: environment variable was not valid unicode"
            ),
        }
    }
}

impl std::error::Error for SecretError {}

/// A run's 128-bit secret.
#[derive(Clone, PartialEq, Eq)]
pub struct RunSecret([u8; 16]);

impl std::fmt::Debug for RunSecret {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("RunSecret(..)")
    }
}

impl RunSecret {
    /// A fresh secret from the operating system's random source.
    pub fn generate() -> Result<Self, SecretError> {
        let mut b = [0u8; 16];
        getrandom::fill(&mut b).map_err(|e| SecretError::NoRandomSource(e.to_string()))?;
        Ok(Self(b))
    }

    /// Parses 32 hexadecimal digits.
    pub fn from_hex(s: &str) -> Result<Self, SecretError> {
        let s = s.trim();
        let malformed = SecretError::Malformed { chars: s.len() };
        if s.len() != 32 || !s.bytes().all(|c| c.is_ascii_hexdigit()) {
            return Err(malformed);
        }
        let mut b = [0u8; 16];
        for (i, byte) in b.iter_mut().enumerate() {
            *byte = u8::from_str_radix(&s[2 * i..2 * i + 2], 16).map_err(|_| malformed.clone())?;
        }
        Ok(Self(b))
    }

    pub fn to_hex(&self) -> String {
        self.0.iter().map(|b| format!("{b:02x}")).collect()
    }

    /// The secret in [`SECRET_ENV`], if set.
    pub fn from_env() -> Result<Option<Self>, SecretError> {
        match std::env::var(SECRET_ENV) {
            Ok(v) if v.is_empty() => Ok(None),
            Ok(v) => Self::from_hex(&v).map(Some),
            Err(std::env::VarError::NotPresent) => Ok(None),
            Err(std::env::VarError::NotUnicode(_)) => Err(SecretError::NotText),
        }
    }

    /// Keyed BLAKE2b with an 8-byte digest over `bytes`, little-endian.
    pub fn tag(&self, bytes: &[u8]) -> u64 {
        let mut mac = Blake2bMac::<U8>::new_from_slice(&self.0).expect("a 16-byte key is valid");
        mac.update(bytes);
        u64::from_le_bytes(mac.finalize().into_bytes().into())
    }
}

/// A message that carries an authentication tag.
pub trait Sealed: bytemuck::Pod {
    fn auth_mut(&mut self) -> &mut u64;
    fn auth(&self) -> u64;
}

impl Sealed for Hello {
    fn auth_mut(&mut self) -> &mut u64 {
        &mut self.auth
    }
    fn auth(&self) -> u64 {
        self.auth
    }
}

impl Sealed for Ready {
    fn auth_mut(&mut self) -> &mut u64 {
        &mut self.auth
    }
    fn auth(&self) -> u64 {
        self.auth
    }
}

/// The tag of `m` (its `auth` field taken as zero).
pub fn tag_of<M: Sealed>(secret: &RunSecret, m: &M) -> u64 {
    let mut copy = *m;
    *copy.auth_mut() = 0;
    secret.tag(bytes_of(&copy))
}

/// Sets `m.auth` to its tag (0 without a secret: an unauthenticated run).
pub fn seal<M: Sealed>(secret: Option<&RunSecret>, m: &mut M) {
    *m.auth_mut() = match secret {
        Some(s) => tag_of(s, m),
        None => 0,
    };
}

/// Whether `m` was sealed with `secret` (any message passes without a secret).
pub fn verify<M: Sealed>(secret: Option<&RunSecret>, m: &M) -> bool {
    match secret {
        Some(s) => m.auth() == tag_of(s, m),
        None => true,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hex_round_trip_and_bad_secrets() {
        let s = RunSecret::generate().unwrap();
        assert_eq!(RunSecret::from_hex(&s.to_hex()).unwrap(), s);
        assert!(RunSecret::from_hex("abc").is_err());
        assert!(RunSecret::from_hex(&"g".repeat(32)).is_err());
        assert_ne!(RunSecret::generate().unwrap(), s);
    }

    #[test]
    fn blake2b_keyed_matches_rfc7693_keyed_mode() {
        // hashlib.blake2b(b"abc", digest_size=8, key=bytes(range(16))).digest()
        let key = RunSecret((0u8..16).collect::<Vec<_>>().try_into().unwrap());
        assert_eq!(key.tag(b"abc").to_le_bytes(), KNOWN_ABC);
    }

    /// Computed with Python's hashlib (an independent BLAKE2 implementation).
    const KNOWN_ABC: [u8; 8] = [84, 167, 120, 150, 142, 71, 131, 166];
}
