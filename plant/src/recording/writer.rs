//! [`McapRecorder`]: writes records into `recording.mcap` (used by the
//! recorder thread only; never by the tick thread).

use std::borrow::Cow;
use std::collections::BTreeMap;
use std::fs::File;
use std::io::{Seek, SeekFrom, Write};
use std::os::unix::fs::FileExt;
use std::path::{Path, PathBuf};

use mcap::records::{MessageHeader, Metadata};
use mcap::{Attachment, McapError, WriteOptions, Writer};
use surfvib_shared::wire::{Command, GroundTruth, PlantSample};

use super::channels::ChannelMessage;
use super::event::Event;
use super::{sim_ns, PayloadEncoding, ATTACHMENT_CONFIG, ATTACHMENT_PLANT_REPORT, METADATA_NAME};
use crate::rt::recorder::Record;

/// A chunk is closed (and flushed to the file) when a record reaches the
/// next multiple of this much simulated time, ns: chunk boundaries depend on
/// the records only, and a SIGKILL in real time loses about this much.
pub const CHUNK_SIM_NS: u64 = 500_000_000;
/// Upper bound of a chunk's uncompressed size, bytes (reached only by runs
/// with far more records per simulated second than a 1 ms tick makes).
pub const CHUNK_MAX_BYTES: u64 = 4 << 20;

/// What goes into the file besides the records.
#[derive(Debug, Clone, Default)]
pub struct RunMeta {
    /// Version of the program writing the file (metadata `surfvib`, key
    /// `version`).
    pub version: String,
    /// The resolved config as TOML: attachment `config.toml` and metadata
    /// key `config.toml`.
    pub config_toml: Option<String>,
    /// More keys of the `surfvib` metadata record (e.g. `program`,
    /// `config_origin`).
    pub metadata: BTreeMap<String, String>,
    /// More attachments written at the start: (name, media type, bytes),
    /// e.g. the survey CSV.
    pub attachments: Vec<(String, String, Vec<u8>)>,
    /// How the payloads are encoded.
    pub encoding: PayloadEncoding,
}

/// Writing the recording failed.
#[derive(Debug, thiserror::Error)]
pub enum WriteError {
    /// The file could not be created.
    #[error("cannot create {}: {source}", path.display())]
    Create {
        path: PathBuf,
        source: std::io::Error,
    },
    /// Writing into it failed (disk full, I/O error); the file holds what
    /// was flushed before.
    #[error("writing {}: {}", path.display(), cause(source))]
    Write { path: PathBuf, source: McapError },
}

/// The OS error behind an mcap one ("No space left on device"), which the
/// mcap error's own message leaves out.
fn cause(e: &McapError) -> String {
    match e {
        McapError::Io(io) => io.to_string(),
        other => other.to_string(),
    }
}

/// Channel index: sample, command, ground truth, events.
const SAMPLE: usize = 0;
const COMMAND: usize = 1;
const TRUTH: usize = 2;
const EVENT: usize = 3;

/// An open recording.
pub struct McapRecorder {
    w: Writer<TailFile>,
    path: PathBuf,
    channel: [u16; 4],
    sequence: [u32; 4],
    messages: [u64; 4],
    buf: Vec<u8>,
    encoding: PayloadEncoding,
    /// Simulated time of the latest sample / ground truth / event, ns.
    now_ns: u64,
    next_chunk_ns: u64,
    /// Messages written since the last flush.
    dirty: bool,
}

impl McapRecorder {
    /// Creates (or truncates) `path` and writes schemas, channels, the
    /// metadata and the start attachments, flushed to the file.
    pub fn create(path: &Path, meta: &RunMeta) -> Result<McapRecorder, WriteError> {
        let file =
            surfvib_shared::private_fs::create_file(path).map_err(|source| WriteError::Create {
                path: path.to_path_buf(),
                source,
            })?;
        McapRecorder::on_file(file, path, meta)
    }

    /// Like [`McapRecorder::create`] on a file already open for writing
    /// (an unnamed one: `path` is then only the name in messages).
    fn on_file(file: File, path: &Path, meta: &RunMeta) -> Result<McapRecorder, WriteError> {
        let opts = WriteOptions::new()
            .compression(Some(mcap::Compression::Zstd))
            // Level 1: on CDR payloads it packs as tight as the default
            // level 3 (3.29x against 3.27x on a 60 s run) at 1.6x its speed.
            .compression_level(1)
            .chunk_size(Some(CHUNK_MAX_BYTES))
            // Buffered chunks: a chunk reaches the file whole, never a
            // half-written one with placeholder lengths.
            .disable_seeking(true)
            // No zstd worker threads next to the tick thread.
            .compression_threads(0);
        let wrap = |source| WriteError::Write {
            path: path.to_path_buf(),
            source,
        };
        let w = opts.create(TailFile::new(file)).map_err(wrap)?;
        let mut r = McapRecorder {
            w,
            path: path.to_path_buf(),
            channel: [0; 4],
            sequence: [0; 4],
            messages: [0; 4],
            buf: Vec::with_capacity(1024),
            encoding: meta.encoding,
            now_ns: 0,
            next_chunk_ns: CHUNK_SIM_NS,
            dirty: false,
        };
        r.start(meta).map_err(wrap)?;
        Ok(r)
    }

    fn start(&mut self, meta: &RunMeta) -> Result<(), McapError> {
        let mut m = BTreeMap::new();
        m.insert("version".to_string(), meta.version.clone());
        for (k, v) in &meta.metadata {
            m.insert(k.clone(), v.clone());
        }
        if let Some(c) = &meta.config_toml {
            m.insert(ATTACHMENT_CONFIG.to_string(), c.clone());
        }
        self.w.write_metadata(&Metadata {
            name: METADATA_NAME.to_string(),
            metadata: m,
        })?;
        let mut attach = |name: &str, media_type: &str, data: &[u8]| {
            self.w.attach(&Attachment {
                log_time: 0,
                create_time: 0,
                name: name.to_string(),
                media_type: media_type.to_string(),
                data: Cow::Borrowed(data),
            })
        };
        if let Some(c) = &meta.config_toml {
            attach(ATTACHMENT_CONFIG, "application/toml", c.as_bytes())?;
        }
        for (name, media_type, data) in &meta.attachments {
            attach(name, media_type, data)?;
        }
        self.channel[SAMPLE] = self.add_channel::<PlantSample>()?;
        self.channel[COMMAND] = self.add_channel::<Command>()?;
        self.channel[TRUTH] = self.add_channel::<GroundTruth>()?;
        self.channel[EVENT] = self.add_channel::<Event>()?;
        self.w.flush()
    }

    fn add_channel<T: ChannelMessage>(&mut self) -> Result<u16, McapError> {
        let (message_encoding, schema_encoding) = self.encoding.mcap_names();
        let schema = match self.encoding {
            PayloadEncoding::Cdr => self.w.add_schema(
                &T::ros2msg_name(),
                schema_encoding,
                T::ros2msg_schema().as_bytes(),
            )?,
            PayloadEncoding::Json => {
                self.w
                    .add_schema(T::SCHEMA_NAME, schema_encoding, T::json_schema().as_bytes())?
            }
        };
        self.w
            .add_channel(schema, T::TOPIC, message_encoding, &BTreeMap::new())
    }

    /// `m` into the buffer; its channel index `ch`.
    fn encode<T: ChannelMessage>(&mut self, m: &T, ch: usize) -> usize {
        match self.encoding {
            PayloadEncoding::Cdr => m.write_cdr(&mut self.buf),
            PayloadEncoding::Json => m.write_json(&mut self.buf),
        }
        ch
    }

    /// Path of the file.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Messages written so far per channel: samples, commands, ground
    /// truth, events.
    pub fn messages(&self) -> [u64; 4] {
        self.messages
    }

    /// Writes one record.
    pub fn write(&mut self, r: &Record) -> Result<(), WriteError> {
        self.write_inner(r).map_err(|source| WriteError::Write {
            path: self.path.clone(),
            source,
        })
    }

    fn write_inner(&mut self, r: &Record) -> Result<(), McapError> {
        let t = match r {
            Record::Sample(s) => sim_ns(s.sim_time_s),
            Record::Truth(g) => sim_ns(g.sim_time_s),
            Record::Event(e) => sim_ns(e.sim_time_s),
            // A command has no simulated time of its own.
            Record::Command(_) => self.now_ns,
        };
        if t >= self.next_chunk_ns {
            if self.dirty {
                self.w.flush()?;
                self.dirty = false;
            }
            self.next_chunk_ns = (t / CHUNK_SIM_NS + 1) * CHUNK_SIM_NS;
        }
        self.now_ns = self.now_ns.max(t);
        self.buf.clear();
        let ch = match r {
            Record::Sample(s) => self.encode(s, SAMPLE),
            Record::Command(c) => self.encode(c, COMMAND),
            Record::Truth(g) => self.encode(g, TRUTH),
            Record::Event(e) => self.encode(e, EVENT),
        };
        self.sequence[ch] = self.sequence[ch].wrapping_add(1);
        self.w.write_to_known_channel(
            &MessageHeader {
                channel_id: self.channel[ch],
                sequence: self.sequence[ch],
                log_time: t,
                publish_time: t,
            },
            &self.buf,
        )?;
        self.messages[ch] += 1;
        self.dirty = true;
        Ok(())
    }

    /// Closes the open chunk and flushes it to the file, if anything was
    /// written since the last flush (the recorder calls this when no record
    /// came for a while).
    pub fn flush(&mut self) -> Result<(), WriteError> {
        if self.dirty {
            self.dirty = false;
            self.w.flush().map_err(|source| WriteError::Write {
                path: self.path.clone(),
                source,
            })?;
        }
        Ok(())
    }

    /// Attaches the plant report (if any), writes the summary and footer and
    /// flushes the file. Returns its path.
    pub fn finish(self, plant_report_json: Option<&[u8]>) -> Result<PathBuf, WriteError> {
        let extra: Vec<(&str, &str, &[u8])> = plant_report_json
            .map(|r| (ATTACHMENT_PLANT_REPORT, "application/json", r))
            .into_iter()
            .collect();
        self.finish_with(&extra)
    }

    /// Like [`McapRecorder::finish`], with any closing attachments
    /// (name, media type, bytes).
    pub fn finish_with(self, attachments: &[(&str, &str, &[u8])]) -> Result<PathBuf, WriteError> {
        let path = self.path.clone();
        self.finish_with_file(attachments)?;
        Ok(path)
    }

    /// Like [`McapRecorder::finish_with`]; returns the file, still open.
    fn finish_with_file(mut self, attachments: &[(&str, &str, &[u8])]) -> Result<File, WriteError> {
        let path = self.path.clone();
        let wrap = |source| WriteError::Write {
            path: path.clone(),
            source,
        };
        for (name, media_type, data) in attachments {
            self.w
                .attach(&Attachment {
                    log_time: self.now_ns,
                    create_time: self.now_ns,
                    name: name.to_string(),
                    media_type: media_type.to_string(),
                    data: Cow::Borrowed(data),
                })
                .map_err(wrap)?;
        }
        self.w.finish().map_err(wrap)?;
        self.w.into_inner().close().map_err(|e| wrap(e.into()))
    }
}

/// The file under the mcap writer. Keeps what is written since the last
/// flush in memory; a flush writes it, followed by a provisional end of file
/// (a Data End, a Footer without summary, the magic), in one positional
/// write at the end of the data so far, and the next flush overwrites that
/// end. So the file on disk is, at every moment but during that write, a
/// valid MCAP without summary: a reader that wants the footer first (Python
/// `mcap.reader.make_reader`, Foxglove) opens a killed run's file and falls
/// back to reading it linearly. [`TailFile::close`] writes the real end.
struct TailFile {
    file: File,
    /// Bytes of real data on disk (the provisional end starts here).
    pos: u64,
    buf: Vec<u8>,
}

/// Data End (crc 0: not computed), Footer (no summary), magic.
const PROVISIONAL_END: [u8; 50] = {
    let mut t = [0u8; 50];
    t[0] = 0x0f; // DATA_END
    t[1] = 4; // length 4: data_section_crc = 0
    t[13] = 0x02; // FOOTER
    t[14] = 20; // length 20: summary_start, summary_offset_start, summary_crc = 0
    let magic = mcap::MAGIC;
    let mut i = 0;
    while i < 8 {
        t[42 + i] = magic[i];
        i += 1;
    }
    t
};

impl TailFile {
    fn new(file: File) -> TailFile {
        TailFile {
            file,
            pos: 0,
            buf: Vec::with_capacity(1 << 20),
        }
    }

    /// Writes what is buffered without a provisional end, and cuts the file
    /// there (after the real summary, footer and magic).
    fn close(mut self) -> std::io::Result<File> {
        self.file.write_all_at(&self.buf, self.pos)?;
        self.pos += self.buf.len() as u64;
        self.file.set_len(self.pos)?;
        Ok(self.file)
    }
}

impl Write for TailFile {
    fn write(&mut self, data: &[u8]) -> std::io::Result<usize> {
        self.buf.extend_from_slice(data);
        Ok(data.len())
    }

    fn flush(&mut self) -> std::io::Result<()> {
        let n = self.buf.len();
        self.buf.extend_from_slice(&PROVISIONAL_END);
        let written = self.file.write_all_at(&self.buf, self.pos);
        self.buf.truncate(n);
        written?;
        self.pos += n as u64;
        self.buf.clear();
        Ok(())
    }
}

impl Seek for TailFile {
    /// Only reports the position: with `disable_seeking` the mcap writer
    /// never moves it.
    fn seek(&mut self, to: SeekFrom) -> std::io::Result<u64> {
        let here = self.pos + self.buf.len() as u64;
        match to {
            SeekFrom::Current(0) => Ok(here),
            SeekFrom::Start(p) if p == here => Ok(here),
            _ => Err(std::io::Error::new(
                std::io::ErrorKind::Unsupported,
                "the recording is written append-only",
            )),
        }
    }
}
