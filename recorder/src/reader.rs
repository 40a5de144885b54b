//! Reads a log front to back, record by record, so that a truncated file (a killed
//! recorder) yields everything up to its last complete chunk and says what was lost.

use std::collections::BTreeMap;
use std::path::Path;

use mcap::read::{ChunkFlattener, Options};
use mcap::records::Record;

use crate::schema::{decode_cdr, message_schemas, MessageSchema};
use crate::writer::{RUN_METADATA, SUMMARY_METADATA};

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
    pub fn read(path: &Path) -> Result<Log, String> {
        let buf = std::fs::read(path).map_err(|e| format!("{}: {e}", path.display()))?;
        Self::from_bytes(&buf).map_err(|e| format!("{}: {e}", path.display()))
    }

    pub fn from_bytes(buf: &[u8]) -> Result<Log, String> {
        if buf.len() < 8 || &buf[..8] != mcap::MAGIC {
            return Err("not an MCAP file (no MCAP magic at the start)".into());
        }
        let mut log = Log {
            file_bytes: buf.len() as u64,
            ..Default::default()
        };
        let mut schemas: BTreeMap<u16, (String, String, String)> = BTreeMap::new();
        let mut saw_footer = false;
        let reader = ChunkFlattener::new_with_options(buf, Options::IgnoreEndMagic.into())
            .map_err(|e| e.to_string())?;
        for record in reader {
            let record = match record {
                Ok(r) => r,
                Err(e) => {
                    log.truncated = Some(format!(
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
            return Err(log.truncated.unwrap_or_default());
        }
        Ok(log)
    }

    /// The run metadata (`spacehil.run`).
    pub fn run(&self) -> Option<&BTreeMap<String, String>> {
        self.metadata.get(RUN_METADATA)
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
    pub fn decoded<T: Copy + 'static>(&self, topic: &str) -> Result<Vec<T>, String> {
        let Some(ch) = self.channel(topic) else {
            return Ok(Vec::new());
        };
        let ours = interface_schema(topic)
            .ok_or_else(|| format!("{topic} is not an interface message channel"))?;
        if ch.schema_text != ours.ros2msg() {
            return Err(format!(
                "{topic}: the log's schema differs from this build's (written by another interface version?)"
            ));
        }
        self.on(topic)
            .map(|m| {
                decode_cdr::<T>(&m.data).ok_or_else(|| {
                    format!(
                        "{topic}: a message of {} bytes at t = {} ns does not decode",
                        m.data.len(),
                        m.log_time_ns
                    )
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
pub fn interface_schema(topic: &str) -> Option<MessageSchema> {
    message_schemas().into_iter().find(|s| s.topic == topic)
}
