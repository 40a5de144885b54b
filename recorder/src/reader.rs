//! Reads a log front to back, record by record, so that a truncated file (a killed
//! recorder) yields everything up to its last complete chunk and says what was lost.

use std::collections::BTreeMap;
use std::path::Path;

use mcap::read::{ChunkFlattener, Options};
use mcap::records::Record;

use crate::error::LogError;
use crate::metadata::{RUN_METADATA, SUMMARY_METADATA};
use crate::schema::{decode_cdr, message_schemas, MessageSchema};

/// A channel of a log.
#[derive(Clone, Debug)]
pub struct ChannelInfo {
    pub id: u16,
    pub topic: String,
    pub schema_name: String,
    pub schema_encoding: String,
    pub schema_text: String,
    pub message_encoding: String,
}

/// One message.
#[derive(Clone, Debug)]
pub struct LogMessage {
    pub channel: u16,
    pub log_time_ns: u64,
    pub data: Vec<u8>,
}

/// An attachment.
#[derive(Clone, Debug)]
pub struct LogAttachment {
    pub name: String,
    pub media_type: String,
    pub data: Vec<u8>,
}

/// Everything readable in a log file.
#[derive(Clone, Debug, Default)]
pub struct Log {
    pub channels: BTreeMap<u16, ChannelInfo>,
    pub messages: Vec<LogMessage>,
    pub attachments: Vec<LogAttachment>,
    pub metadata: BTreeMap<String, BTreeMap<String, String>>,
    /// Why reading stopped before the file's proper end (None: the file is complete).
    pub truncated: Option<String>,
    pub file_bytes: u64,
}

impl Log {
    /// Reads `path`; fails only when nothing at all can be read.
    pub fn read(path: &Path) -> Result<Log, LogError> {
        let buf = std::fs::read(path).map_err(|e| LogError::io(path, e))?;
        Self::from_bytes(&buf).map_err(|e| e.in_file(path))
    }

    pub fn from_bytes(buf: &[u8]) -> Result<Log, LogError> {
        if buf.len() < 8 || &buf[..8] != mcap::MAGIC {
            return Err(LogError::Malformed(
                "not an MCAP file (no MCAP magic at the start)".into(),
            ));
        }
        let mut log = Log {
            file_bytes: buf.len() as u64,
            ..Default::default()
        };
        let mut schemas: BTreeMap<u16, (String, String, String)> = BTreeMap::new();
        let mut saw_footer = false;
        // Lengths in a damaged file are not trusted: read only up to the first record whose
        // lengths do not fit (the mcap crate would allocate whatever a chunk claims).
        let (valid, damage) = check_records(buf);
        let buf = &buf[..valid];
        log.truncated = damage;
        let reader = ChunkFlattener::new_with_options(buf, Options::IgnoreEndMagic.into())
            .map_err(|e| LogError::Malformed(e.to_string()))?;
        for record in reader {
            let record = match record {
                Ok(r) => r,
                Err(e) => {
                    log.truncated.get_or_insert(format!(
                        "the file stops inside a record, as a killed writer leaves it ({e})"
                    ));
                    break;
                }
            };
            match record {
                Record::Schema { header, data } => {
                    schemas.insert(
                        header.id,
                        (
                            header.name.clone(),
                            header.encoding.clone(),
                            String::from_utf8_lossy(&data).to_string(),
                        ),
                    );
                }
                Record::Channel(c) => {
                    let (name, enc, text) = schemas.get(&c.schema_id).cloned().unwrap_or_default();
                    log.channels.insert(
                        c.id,
                        ChannelInfo {
                            id: c.id,
                            topic: c.topic.clone(),
                            schema_name: name,
                            schema_encoding: enc,
                            schema_text: text,
                            message_encoding: c.message_encoding.clone(),
                        },
                    );
                }
                Record::Message { header, data } => log.messages.push(LogMessage {
                    channel: header.channel_id,
                    log_time_ns: header.log_time,
                    data: data.into_owned(),
                }),
                Record::Attachment { header, data, .. } => log.attachments.push(LogAttachment {
                    name: header.name.clone(),
                    media_type: header.media_type.clone(),
                    data: data.into_owned(),
                }),
                Record::Metadata(m) => {
                    log.metadata.insert(m.name.clone(), m.metadata.clone());
                }
                Record::Footer(_) => saw_footer = true,
                _ => {}
            }
        }
        if log.truncated.is_none() && !saw_footer {
            log.truncated = Some("the file ends without its summary and footer".into());
        }
        if log.truncated.is_some() && log.messages.is_empty() && log.channels.is_empty() {
            return Err(LogError::Malformed(log.truncated.unwrap_or_default()));
        }
        Ok(log)
    }

    /// The run metadata (`spacehil.run`).
    pub fn run(&self) -> Option<&BTreeMap<String, String>> {
        self.metadata.get(RUN_METADATA)
    }

    /// The UTC instant of t = 0 the log's times count from [ns since 1970] (0 for a run
    /// without `[orbit] epoch_utc`).
    pub fn epoch_ns(&self) -> u64 {
        self.run()
            .and_then(|r| r.get("epoch_ns"))
            .and_then(|e| e.parse().ok())
            .unwrap_or(0)
    }

    /// The simulation time of a message's log time [ns].
    pub fn sim_time_ns(&self, log_time_ns: u64) -> u64 {
        log_time_ns.saturating_sub(self.epoch_ns())
    }

    /// The summary metadata (`spacehil.summary`, written when the log was closed).
    pub fn summary(&self) -> Option<&BTreeMap<String, String>> {
        self.metadata.get(SUMMARY_METADATA)
    }

    /// The channel on `topic`.
    pub fn channel(&self, topic: &str) -> Option<&ChannelInfo> {
        self.channels.values().find(|c| c.topic == topic)
    }

    /// The messages on `topic`, in file order.
    pub fn on<'a>(&'a self, topic: &str) -> impl Iterator<Item = &'a LogMessage> + 'a {
        let id = self.channel(topic).map(|c| c.id);
        self.messages.iter().filter(move |m| Some(m.channel) == id)
    }

    /// The interface messages on `topic`, decoded (checked against this build's schema).
    pub fn decoded<T: bytemuck::Pod>(&self, topic: &str) -> Result<Vec<T>, LogError> {
        let Some(ch) = self.channel(topic) else {
            return Ok(Vec::new());
        };
        let ours = interface_schema(topic).ok_or_else(|| {
            LogError::Malformed(format!("{topic} is not an interface message channel"))
        })?;
        if ch.schema_text != ours.ros2msg() {
            return Err(LogError::Malformed(format!(
                "{topic}: the log's schema differs from this build's (written by another interface version?)"
            )));
        }
        self.on(topic)
            .map(|m| {
                decode_cdr::<T>(&m.data).ok_or_else(|| {
                    LogError::Malformed(format!(
                        "{topic}: a message of {} bytes at t = {} ns does not decode",
                        m.data.len(),
                        m.log_time_ns
                    ))
                })
            })
            .collect()
    }

    /// Message count per topic.
    pub fn counts(&self) -> BTreeMap<u16, u64> {
        let mut c = BTreeMap::new();
        for m in &self.messages {
            *c.entry(m.channel).or_insert(0) += 1;
        }
        c
    }

    pub fn attachment(&self, name: &str) -> Option<&LogAttachment> {
        self.attachments.iter().find(|a| a.name == name)
    }
}

/// The interface message stored on `topic`.
/// Largest chunk the reader decompresses [bytes] (the recorder's are ~100 kB).
const MAX_CHUNK_BYTES: u64 = 256 << 20;

/// Whether a chunk's records decompress to the size it claims, match its CRC (when it has
/// one) and tile it with records whose lengths fit.
fn chunk_is_whole(compression: &[u8], records: &[u8], size: u64, crc: u32) -> bool {
    let owned;
    let data: &[u8] = match compression {
        b"" => records,
        b"zstd" => match zstd::bulk::decompress(records, size as usize) {
            Ok(d) => {
                owned = d;
                &owned
            }
            Err(_) => return false,
        },
        _ => return false,
    };
    if data.len() as u64 != size || (crc != 0 && crc32fast::hash(data) != crc) {
        return false;
    }
    let mut at = 0usize;
    while at < data.len() {
        let Some(len) = data
            .get(at + 1..at + 9)
            .map(|b| u64::from_le_bytes(b.try_into().expect("8 bytes")))
        else {
            return false;
        };
        match (at + 9).checked_add(len as usize) {
            Some(end) if len <= data.len() as u64 && end <= data.len() => at = end,
            _ => return false,
        }
    }
    true
}

/// Walks the top-level records of an MCAP file and checks every length against the bytes
/// that are there (and a chunk's claimed uncompressed size against [`MAX_CHUNK_BYTES`]).
/// Returns how many bytes hold whole, plausible records and, if it stopped early, why.
fn check_records(buf: &[u8]) -> (usize, Option<String>) {
    let u64_at = |at: usize| -> Option<u64> {
        buf.get(at..at + 8)
            .map(|b| u64::from_le_bytes(b.try_into().expect("8 bytes")))
    };
    let u32_at = |at: usize| -> Option<u64> {
        buf.get(at..at + 4)
            .map(|b| u32::from_le_bytes(b.try_into().expect("4 bytes")) as u64)
    };
    let mut at = 8; // after the magic
    while at < buf.len() {
        let Some(len) = u64_at(at + 1) else {
            return (at, None); // a torn record header: the reader says so
        };
        let body = at + 9;
        let left = (buf.len() - body.min(buf.len())) as u64;
        if len > left {
            // A torn last record (killed writer) or a damaged length: stop before it.
            return (at, None);
        }
        let end = body + len as usize;
        if buf[at] == 0x06 {
            // Chunk: start u64, end u64, uncompressed_size u64, crc u32, compression
            // (u32 length + text), records_length u64, records.
            let usize_claim = u64_at(body + 16).unwrap_or(u64::MAX);
            let comp_len = u32_at(body + 28).unwrap_or(u64::MAX);
            let records_at = (body as u64 + 32).saturating_add(comp_len);
            let records_len = usize::try_from(records_at)
                .ok()
                .and_then(&u64_at)
                .unwrap_or(u64::MAX);
            let fits = records_at.saturating_add(8).saturating_add(records_len) <= end as u64;
            let inner = fits && usize_claim <= MAX_CHUNK_BYTES;
            let inner = inner && {
                let from = records_at as usize + 8;
                let comp = &buf[body + 32..body + 32 + comp_len as usize];
                chunk_is_whole(
                    comp,
                    &buf[from..from + records_len as usize],
                    usize_claim,
                    u32_at(body + 24).unwrap_or(0) as u32,
                )
            };
            if !inner {
                return (
                    at,
                    Some(format!(
                        "the file is damaged at byte {at}: a chunk claims {usize_claim} bytes \
                         uncompressed and {records_len} compressed in a record of {len}; \
                         read up to there"
                    )),
                );
            }
        }
        at = end;
    }
    (at, None)
}

pub fn interface_schema(topic: &str) -> Option<MessageSchema> {
    message_schemas().into_iter().find(|s| s.topic == topic)
}
