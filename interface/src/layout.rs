//! Every message's layout, derived from the declarations, and the hash peers compare at
//! connect.

use crate::digest::{fnv1a, FNV_START};
use crate::messages::*;
use crate::{Message, MessageInfo};

/// Every message, in the fixed order the layout hash and the C header follow.
pub const MESSAGES: &[MessageInfo] = &[
    Header::INFO,
    Hello::INFO,
    Ready::INFO,
    Command::INFO,
    Measurement::INFO,
    Truth::INFO,
    Telemetry::INFO,
    Event::INFO,
    End::INFO,
];

/// The messages a log holds, in the log's channel order.
pub const LOGGED: &[MessageInfo] = &[
    Hello::INFO,
    Measurement::INFO,
    Truth::INFO,
    Command::INFO,
    Telemetry::INFO,
    Event::INFO,
    End::INFO,
];

/// `(type, size, [(field, offset)])` of one message.
pub type Layout = (&'static str, usize, Vec<(&'static str, usize)>);

/// `(type, size, [(field, offset)])` of every message, in [`MESSAGES`] order: what the
/// layout hash covers and what the C header reproduces.
pub fn layouts() -> Vec<Layout> {
    MESSAGES
        .iter()
        .map(|m| {
            let fields = m.fields.iter().map(|f| (f.name, f.offset)).collect();
            (m.name, m.size, fields)
        })
        .collect()
}

/// FNV-1a over [`INTERFACE_VERSION`], the capacities and every message's size and field
/// offsets: equal hashes mean peers agree on every byte.
pub fn layout_hash() -> u64 {
    let mut h = FNV_START;
    h = fnv1a(h, &INTERFACE_VERSION.to_le_bytes());
    for capacity in [MAX_JOINTS, MAX_FLEX_LINKS, MAX_ELASTIC, MAX_CONTACTS] {
        h = fnv1a(h, &(capacity as u64).to_le_bytes());
    }
    for m in MESSAGES {
        h = fnv1a(h, m.name.as_bytes());
        h = fnv1a(h, &(m.size as u64).to_le_bytes());
        for f in m.fields {
            h = fnv1a(h, f.name.as_bytes());
            h = fnv1a(h, &(f.offset as u64).to_le_bytes());
        }
    }
    h
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The field tables cover every byte of every message, in order, with no gap: the
    /// messages have no padding, so digests over their bytes are well defined.
    #[test]
    fn fields_tile_every_message() {
        for m in MESSAGES {
            let mut at = 0;
            for f in m.fields {
                assert_eq!(
                    f.offset, at,
                    "{}.{} starts where the previous ends",
                    m.name, f.name
                );
                at += f.size();
            }
            assert_eq!(at, m.size, "{}: the fields add up to the struct", m.name);
        }
    }

    #[test]
    fn the_layout_hash_is_the_published_one() {
        // Changing any layout changes this number; bump INTERFACE_VERSION with it.
        assert_eq!(layout_hash(), 0x6feb_c656_eed4_d8c2);
    }

    #[test]
    fn every_logged_message_has_a_channel() {
        for m in LOGGED {
            let log = m.log.expect("a log channel");
            assert_eq!(log.schema_name, format!("spacehil/msg/{}", m.name));
        }
        assert_eq!(
            MESSAGES.iter().filter(|m| m.log.is_some()).count(),
            LOGGED.len()
        );
    }
}
