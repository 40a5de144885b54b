//! Where a log's records go while the writer sets it up: its channels on the file, the
//! live view or both (the same ids), and the file's run metadata and attachments.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::Path;

use spacehil_config::Scenario;

use crate::error::RecordError;
use crate::live::LiveView;
use crate::metadata::RUN_METADATA;

/// Where the channels go while they are made: the file, the live view, or both.
pub(crate) struct Sinks {
    pub(crate) mcap: Option<mcap::Writer<BufWriter<File>>>,
    pub(crate) live: Option<LiveView>,
    pub(crate) n_channels: u16,
}

impl Sinks {
    /// A channel with its schema on every sink; the id is the file's (the same order).
    pub(crate) fn channel(
        &mut self,
        topic: &str,
        schema_name: &str,
        schema_encoding: &str,
        schema: &[u8],
        message_encoding: &str,
    ) -> Result<u16, RecordError> {
        let id = match self.mcap.as_mut() {
            Some(mcap) => {
                let none = BTreeMap::new();
                let schema_id = mcap
                    .add_schema(schema_name, schema_encoding, schema)
                    .map_err(RecordError::from)?;
                mcap.add_channel(schema_id, topic, message_encoding, &none)
                    .map_err(RecordError::from)?
            }
            None => self.n_channels,
        };
        self.n_channels += 1;
        if let Some(live) = self.live.as_mut() {
            live.add_channel(
                id,
                topic,
                schema_name,
                schema_encoding,
                schema,
                message_encoding,
            )?;
        }
        Ok(id)
    }
}

/// The run metadata and the attachments (the scenario and its robot files).
pub(crate) fn write_records(
    mcap: &mut mcap::Writer<BufWriter<File>>,
    scenario: &Scenario,
    metadata: &BTreeMap<String, String>,
) -> Result<(), RecordError> {
    mcap.write_metadata(&mcap::records::Metadata {
        name: RUN_METADATA.into(),
        metadata: metadata.clone(),
    })
    .map_err(RecordError::from)?;
    let mut attach = |name: &str, media: &str, data: &[u8]| {
        mcap.attach(&mcap::Attachment {
            log_time: 0,
            create_time: 0,
            name: name.into(),
            media_type: media.into(),
            data: std::borrow::Cow::Borrowed(data),
        })
        .map_err(RecordError::from)
    };
    let scenario_name = metadata.get("scenario").cloned().unwrap_or_default();
    attach(&scenario_name, "application/toml", scenario.text.as_bytes())?;
    let dir = scenario.path.parent().unwrap_or(Path::new("."));
    let mut robots = vec![scenario.spec.run.robot.clone()];
    if let Some(r) = &scenario.spec.gnc.robot {
        if !robots.contains(r) {
            robots.push(r.clone());
        }
    }
    for r in robots {
        let data = std::fs::read(dir.join(&r))
            .map_err(|e| RecordError::Write(format!("robot {r}: {e}")))?;
        attach(&r, "application/xml", &data)?;
    }
    Ok(())
}
