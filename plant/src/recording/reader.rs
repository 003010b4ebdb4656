//! [`read_recording`]: reads a recording back from start to end, with the
//! mcap crate's linear (streaming) reader, so a file without summary and
//! footer (a run killed by SIGKILL) yields every message of its complete
//! chunks. [`scan_recording`] hands the messages over one at a time
//! instead of keeping them: what reads an hour-long recording (the run's
//! pictures, adding the run report) stays within a chunk's memory.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::Read;
use std::path::{Path, PathBuf};

use mcap::records::Record as McapRecord;
use mcap::sans_io::linear_reader::{LinearReadEvent, LinearReader, LinearReaderOptions};
use mcap::McapError;
use serde_json::Value;
use surfvib_shared::wire::{Command, GroundTruth, PlantSample};

use super::channels::JsonMessage;
use super::event::Event;
use super::{ATTACHMENT_CONFIG, ATTACHMENT_PLANT_REPORT, METADATA_NAME};
use crate::rt::recorder::Record;

/// One recorded message.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RecordedMessage {
    /// Its log time, ns (simulated time; see [`super`]).
    pub log_time_ns: u64,
    /// Its channel's sequence number (1, 2, ... per channel).
    pub sequence: u32,
    pub record: Record,
}

/// One attachment.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RecordedAttachment {
    pub name: String,
    pub media_type: String,
    pub log_time_ns: u64,
    pub data: Vec<u8>,
}

/// What a recording holds.
#[derive(Debug, Clone, Default)]
pub struct Recording {
    /// Every message of the four channels, in file order (the order the
    /// recorder received them).
    pub messages: Vec<RecordedMessage>,
    /// Metadata records by name (`surfvib`: version, config, ...).
    pub metadata: BTreeMap<String, BTreeMap<String, String>>,
    pub attachments: Vec<RecordedAttachment>,
    /// The file ends with its summary, footer and magic: a clean close.
    pub complete: bool,
    /// Why the file is not complete (`None` if it is): it ends with the
    /// provisional end the recorder writes after each chunk (the run was
    /// killed between two chunks), or in the middle of a record (killed
    /// while writing, disk full, or cut short otherwise). Either way
    /// [`Recording::messages`] holds every message of its whole chunks.
    pub incomplete: Option<String>,
    /// Messages on other channels (not written by surfvib), skipped.
    pub skipped_messages: u64,
}

impl Recording {
    pub fn samples(&self) -> impl Iterator<Item = &PlantSample> {
        self.messages.iter().filter_map(|m| match &m.record {
            Record::Sample(s) => Some(s),
            _ => None,
        })
    }

    pub fn commands(&self) -> impl Iterator<Item = &Command> {
        self.messages.iter().filter_map(|m| match &m.record {
            Record::Command(c) => Some(c),
            _ => None,
        })
    }

    pub fn truths(&self) -> impl Iterator<Item = &GroundTruth> {
        self.messages.iter().filter_map(|m| match &m.record {
            Record::Truth(g) => Some(g),
            _ => None,
        })
    }

    pub fn events(&self) -> impl Iterator<Item = &Event> {
        self.messages.iter().filter_map(|m| match &m.record {
            Record::Event(e) => Some(e),
            _ => None,
        })
    }

    /// The attachment with this name (the last, if several).
    pub fn attachment(&self, name: &str) -> Option<&RecordedAttachment> {
        self.attachments.iter().rev().find(|a| a.name == name)
    }

    /// The `surfvib` metadata value of `key`.
    pub fn meta(&self, key: &str) -> Option<&str> {
        self.metadata
            .get(METADATA_NAME)
            .and_then(|m| m.get(key))
            .map(String::as_str)
    }

    /// Version of the program that wrote the file.
    pub fn version(&self) -> Option<&str> {
        self.meta("version")
    }

    /// The resolved config TOML the run used.
    pub fn config_toml(&self) -> Option<&str> {
        self.attachment(ATTACHMENT_CONFIG)
            .and_then(|a| std::str::from_utf8(&a.data).ok())
            .or_else(|| self.meta(ATTACHMENT_CONFIG))
    }

    /// The plant report (present after a clean close).
    pub fn plant_report(&self) -> Option<Value> {
        self.attachment(ATTACHMENT_PLANT_REPORT)
            .and_then(|a| serde_json::from_slice(&a.data).ok())
    }
}

/// Reading a recording failed.
#[derive(Debug, thiserror::Error)]
pub enum ReadError {
    /// The file could not be opened or read.
    #[error("cannot read {}: {source}", path.display())]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    /// What a [`scan_recording`] caller did with a message failed.
    #[error("{}: {reason}", path.display())]
    Visit { path: PathBuf, reason: String },
    /// It does not start with the MCAP magic.
    #[error("{} is not an MCAP file", path.display())]
    NotMcap { path: PathBuf },
    /// A message of a surfvib channel does not decode (a complete chunk, so
    /// not truncation: a file from another version, or damage).
    #[error("{}: message {sequence} on {topic}: {reason}", path.display())]
    Message {
        path: PathBuf,
        topic: String,
        sequence: u32,
        reason: String,
    },
}

#[derive(Clone, Copy)]
enum Topic {
    Sample,
    Command,
    Truth,
    Event,
    Other,
}

/// Reads `path`. An incomplete file (a run killed by SIGKILL, a truncated
/// file) is not an error: [`Recording::incomplete`] says what is missing and
/// [`Recording::messages`] holds every message of its whole chunks.
pub fn read_recording(path: &Path) -> Result<Recording, ReadError> {
    let mut messages = Vec::new();
    let mut rec = scan_recording(path, |m| {
        messages.push(m);
        Ok(())
    })?;
    rec.messages = messages;
    Ok(rec)
}

/// Reads `path` as [`read_recording`] does, but gives each message to
/// `on_message` in file order instead of keeping it: the returned
/// [`Recording`] has no messages. An error from `on_message` stops the
/// scan and is returned as [`ReadError::Visit`].
pub fn scan_recording(
    path: &Path,
    mut on_message: impl FnMut(RecordedMessage) -> Result<(), String>,
) -> Result<Recording, ReadError> {
    let io = |source| ReadError::Io {
        path: path.to_path_buf(),
        source,
    };
    let mut file = File::open(path).map_err(io)?;
    let mut magic = [0u8; 8];
    if file.read_exact(&mut magic).is_err() || magic[..] != *mcap::MAGIC {
        return Err(ReadError::NotMcap {
            path: path.to_path_buf(),
        });
    }
    // Chunks are checked whole before their messages are used: a chunk cut
    // short yields none, not a prefix of its messages.
    let mut reader = LinearReader::new_with_options(
        LinearReaderOptions::default()
            .with_skip_start_magic(true)
            .with_prevalidate_chunk_crcs(true),
    );
    let mut rec = Recording::default();
    let mut channels: BTreeMap<u16, (Topic, String)> = BTreeMap::new();
    let mut footer = None;
    while let Some(event) = reader.next_event() {
        let (opcode, data) = match event {
            Ok(LinearReadEvent::ReadRequest(n)) => {
                let got = file.read(reader.insert(n)).map_err(io)?;
                reader.notify_read(got);
                continue;
            }
            Ok(LinearReadEvent::Record { opcode, data }) => (opcode, data),
            Err(e) => {
                rec.incomplete = Some(stop_reason(&e));
                break;
            }
        };
        let parsed = match mcap::parse_record(opcode, data) {
            Ok(r) => r,
            Err(e) => {
                rec.incomplete = Some(format!("unreadable record (opcode {opcode:#04x}): {e}"));
                break;
            }
        };
        match parsed {
            McapRecord::Channel(c) => {
                let topic = match (c.topic.as_str(), c.message_encoding.as_str()) {
                    (super::TOPIC_SAMPLE, "json") => Topic::Sample,
                    (super::TOPIC_COMMAND, "json") => Topic::Command,
                    (super::TOPIC_GROUND_TRUTH, "json") => Topic::Truth,
                    (super::TOPIC_EVENTS, "json") => Topic::Event,
                    _ => Topic::Other,
                };
                channels.insert(c.id, (topic, c.topic));
            }
            McapRecord::Message { header, data } => {
                let Some((topic, name)) = channels.get(&header.channel_id) else {
                    rec.skipped_messages += 1;
                    continue;
                };
                let decode = || -> Result<Option<Record>, String> {
                    let v: Value = serde_json::from_slice(&data).map_err(|e| e.to_string())?;
                    let o = v.as_object().ok_or("not a JSON object")?;
                    Ok(Some(match topic {
                        Topic::Sample => Record::Sample(PlantSample::from_json(o)?),
                        Topic::Command => Record::Command(Command::from_json(o)?),
                        Topic::Truth => Record::Truth(GroundTruth::from_json(o)?),
                        Topic::Event => Record::Event(Event::from_json(o)?),
                        Topic::Other => return Ok(None),
                    }))
                };
                match decode() {
                    Ok(Some(record)) => on_message(RecordedMessage {
                        log_time_ns: header.log_time,
                        sequence: header.sequence,
                        record,
                    })
                    .map_err(|reason| ReadError::Visit {
                        path: path.to_path_buf(),
                        reason,
                    })?,
                    Ok(None) => rec.skipped_messages += 1,
                    Err(reason) => {
                        return Err(ReadError::Message {
                            path: path.to_path_buf(),
                            topic: name.clone(),
                            sequence: header.sequence,
                            reason,
                        })
                    }
                }
            }
            McapRecord::Metadata(m) => {
                rec.metadata.insert(m.name, m.metadata);
            }
            McapRecord::Attachment { header, data, .. } => {
                rec.attachments.push(RecordedAttachment {
                    name: header.name,
                    media_type: header.media_type,
                    log_time_ns: header.log_time,
                    data: data.into_owned(),
                })
            }
            McapRecord::Footer(f) => footer = Some(f),
            _ => {}
        }
    }
    if rec.incomplete.is_none() {
        rec.incomplete = match footer {
            None => Some("the file ends without a footer".into()),
            Some(f) if f.summary_start == 0 => Some(
                "the file has no summary: the run did not close it (killed?); \
                 it holds everything up to its last chunk"
                    .into(),
            ),
            Some(_) => None,
        };
    }
    rec.complete = rec.incomplete.is_none();
    Ok(rec)
}

fn stop_reason(e: &McapError) -> String {
    match e {
        McapError::UnexpectedEof => "the file ends in the middle of a record (truncated); \
             it holds everything up to its last whole chunk"
            .into(),
        e => e.to_string(),
    }
}
