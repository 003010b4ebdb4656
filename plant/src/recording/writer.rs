//! [`McapRecorder`]: writes records into `recording.mcap` (used by the
//! recorder thread only; never by the tick thread).

use std::collections::BTreeMap;
use std::fs::File;
use std::os::unix::fs::FileExt;
use std::path::{Path, PathBuf};

use surfvib_shared::wire::{Command, GroundTruth, PlantSample};

use super::channels::ChannelMessage;
use super::event::Event;
use super::format::{
    self, op, put_record, put_str, put_str_map, put_u16, put_u32, put_u64, record, set_u32_len,
    MAGIC, MESSAGE_HEADER_LEN,
};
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
    #[error("writing {}: {source}", path.display())]
    Write {
        path: PathBuf,
        source: std::io::Error,
    },
}

/// Channel index: sample, command, ground truth, events. Channel and schema
/// ids are these plus one.
const SAMPLE: usize = 0;
const COMMAND: usize = 1;
const TRUTH: usize = 2;
const EVENT: usize = 3;
const CHANNELS: usize = 4;

/// Chunks are compressed with zstd at this level, one of its fast levels:
/// the recorder shares the cores with the tick and (in a lockstep run) the
/// plots' reading, and both ends of the file cost CPU. A 60 s lockstep run:
/// 8.49 MB of file against 7.91 MB at level 1, its three processes' CPU
/// 0.314 s against 0.335 s (medians of 10 alternating runs on a 2-core
/// Zen 5 EPYC). Negative levels change the encoder only: every zstd
/// decoder reads them.
const ZSTD_LEVEL: i32 = -3;

/// An open recording.
///
/// The writer is surfvib's own (the MCAP layout in [`super::format`]): a
/// chunk's records are put in a buffer and compressed in one call when the
/// chunk closes, where a streaming compressor fed each record's fields one
/// write at a time took twice as long for the same bytes (the recorder
/// thread was a quarter of a lockstep run's CPU).
pub struct McapRecorder {
    out: TailFile,
    path: PathBuf,
    sequence: [u32; CHANNELS],
    messages: [u64; CHANNELS],
    /// The payload being encoded.
    buf: Vec<u8>,
    encoding: PayloadEncoding,
    /// Simulated time of the latest sample / ground truth / event, ns.
    now_ns: u64,
    next_chunk_ns: u64,
    /// Messages written since the last flush.
    dirty: bool,
    chunk: OpenChunk,
    zstd: zstd::bulk::Compressor<'static>,
    compressed: Vec<u8>,
    summary: Summary,
}

/// The records of the chunk being filled, uncompressed.
#[derive(Default)]
struct OpenChunk {
    records: Vec<u8>,
    /// Log times of its first-to-last messages (min, max), ns.
    times: Option<(u64, u64)>,
    /// Per channel: (log time, offset in `records`) of each message.
    index: [Vec<(u64, u64)>; CHANNELS],
}

/// What the summary section repeats or indexes, kept as record bytes.
#[derive(Default)]
struct Summary {
    schemas: Vec<u8>,
    channels: Vec<u8>,
    chunk_indexes: Vec<u8>,
    attachment_indexes: Vec<u8>,
    metadata_indexes: Vec<u8>,
    chunks: u32,
    attachments: u32,
    metadata: u32,
    times: Option<(u64, u64)>,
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
        let wrap = |source| WriteError::Write {
            path: path.to_path_buf(),
            source,
        };
        let mut r = McapRecorder {
            out: TailFile::new(file),
            path: path.to_path_buf(),
            sequence: [0; CHANNELS],
            messages: [0; CHANNELS],
            buf: Vec::with_capacity(1024),
            encoding: meta.encoding,
            now_ns: 0,
            next_chunk_ns: CHUNK_SIM_NS,
            dirty: false,
            chunk: OpenChunk::default(),
            zstd: zstd::bulk::Compressor::new(ZSTD_LEVEL).map_err(wrap)?,
            compressed: Vec::new(),
            summary: Summary::default(),
        };
        r.start(meta).map_err(wrap)?;
        Ok(r)
    }

    fn start(&mut self, meta: &RunMeta) -> std::io::Result<()> {
        self.out.put(MAGIC);
        let mut header = Vec::new();
        put_str(&mut header, "");
        put_str(&mut header, &format!("surfvib {}", meta.version));
        self.out.put(&record(op::HEADER, &header));

        let mut m = BTreeMap::new();
        m.insert("version", meta.version.as_str());
        for (k, v) in &meta.metadata {
            m.insert(k, v);
        }
        if let Some(c) = &meta.config_toml {
            m.insert(ATTACHMENT_CONFIG, c);
        }
        let mut body = Vec::new();
        put_str(&mut body, METADATA_NAME);
        put_str_map(&mut body, m);
        let offset = self.out.offset();
        let metadata = record(op::METADATA, &body);
        self.out.put(&metadata);
        let mut index = Vec::new();
        put_u64(&mut index, offset);
        put_u64(&mut index, metadata.len() as u64);
        put_str(&mut index, METADATA_NAME);
        put_record(
            &mut self.summary.metadata_indexes,
            op::METADATA_INDEX,
            &index,
        );
        self.summary.metadata += 1;

        if let Some(c) = &meta.config_toml {
            self.attach(0, ATTACHMENT_CONFIG, "application/toml", c.as_bytes());
        }
        for (name, media_type, data) in &meta.attachments {
            self.attach(0, name, media_type, data);
        }
        // The schemas and channels open the first chunk, as readers that
        // stream chunks expect to meet them.
        self.add_channel::<PlantSample>(SAMPLE);
        self.add_channel::<Command>(COMMAND);
        self.add_channel::<GroundTruth>(TRUTH);
        self.add_channel::<Event>(EVENT);
        self.close_chunk()?;
        self.out.flush()
    }

    /// Writes an attachment record (after closing the open chunk: it is a
    /// top-level record) and indexes it.
    fn attach(&mut self, log_time: u64, name: &str, media_type: &str, data: &[u8]) {
        let offset = self.out.offset();
        let a = format::attachment(log_time, name, media_type, data);
        self.out.put(&a);
        let index = format::attachment_index(
            offset,
            a.len() as u64,
            log_time,
            name,
            media_type,
            data.len() as u64,
        );
        self.summary.attachment_indexes.extend_from_slice(&index);
        self.summary.attachments += 1;
    }

    /// The schema and channel of message type `T` (channel index `ch`),
    /// into the open chunk and the summary.
    fn add_channel<T: ChannelMessage>(&mut self, ch: usize) {
        let id = ch as u16 + 1;
        let (message_encoding, schema_encoding) = self.encoding.mcap_names();
        let mut schema = Vec::new();
        put_u16(&mut schema, id);
        let (name, text) = match self.encoding {
            PayloadEncoding::Cdr => (T::ros2msg_name(), T::ros2msg_schema()),
            PayloadEncoding::Json => (T::SCHEMA_NAME.to_string(), T::json_schema()),
        };
        put_str(&mut schema, &name);
        put_str(&mut schema, schema_encoding);
        put_u32(&mut schema, text.len() as u32);
        schema.extend_from_slice(text.as_bytes());
        let mut channel = Vec::new();
        put_u16(&mut channel, id);
        put_u16(&mut channel, id);
        put_str(&mut channel, T::TOPIC);
        put_str(&mut channel, message_encoding);
        put_str_map(&mut channel, []);
        for (op, body, summary) in [
            (op::SCHEMA, &schema, &mut self.summary.schemas),
            (op::CHANNEL, &channel, &mut self.summary.channels),
        ] {
            put_record(&mut self.chunk.records, op, body);
            put_record(summary, op, body);
        }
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

    fn wrap(&self) -> impl Fn(std::io::Error) -> WriteError + '_ {
        |source| WriteError::Write {
            path: self.path.clone(),
            source,
        }
    }

    /// Writes one record.
    pub fn write(&mut self, r: &Record) -> Result<(), WriteError> {
        let t = match r {
            Record::Sample(s) => sim_ns(s.sim_time_s),
            Record::Truth(g) => sim_ns(g.sim_time_s),
            Record::Event(e) => sim_ns(e.sim_time_s),
            // A command has no simulated time of its own.
            Record::Command(_) => self.now_ns,
        };
        if t >= self.next_chunk_ns {
            if self.dirty {
                self.flush()?;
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
        let c = &mut self.chunk;
        let at = c.records.len() as u64;
        c.records.push(op::MESSAGE);
        put_u64(&mut c.records, (MESSAGE_HEADER_LEN + self.buf.len()) as u64);
        put_u16(&mut c.records, ch as u16 + 1);
        put_u32(&mut c.records, self.sequence[ch]);
        put_u64(&mut c.records, t);
        put_u64(&mut c.records, t);
        c.records.extend_from_slice(&self.buf);
        c.index[ch].push((t, at));
        c.times = Some(c.times.map_or((t, t), |(a, b)| (a.min(t), b.max(t))));
        self.messages[ch] += 1;
        self.dirty = true;
        if c.records.len() as u64 >= CHUNK_MAX_BYTES {
            self.close_chunk().map_err(self.wrap())?;
        }
        Ok(())
    }

    /// Compresses the open chunk into a chunk record, followed by its
    /// message indexes, into the file's pending bytes, and indexes it.
    fn close_chunk(&mut self) -> std::io::Result<()> {
        let c = &mut self.chunk;
        if c.records.is_empty() {
            return Ok(());
        }
        let (start, end) = c.times.unwrap_or((0, 0));
        self.compressed.clear();
        self.compressed
            .reserve(zstd::zstd_safe::compress_bound(c.records.len()));
        self.zstd
            .compress_to_buffer(&c.records, &mut self.compressed)?;
        let mut head = Vec::with_capacity(64);
        put_u64(&mut head, start);
        put_u64(&mut head, end);
        put_u64(&mut head, c.records.len() as u64);
        put_u32(&mut head, crc32fast::hash(&c.records));
        put_str(&mut head, "zstd");
        put_u64(&mut head, self.compressed.len() as u64);
        let chunk_at = self.out.offset();
        self.out.put(&[op::CHUNK]);
        self.out
            .put(&((head.len() + self.compressed.len()) as u64).to_le_bytes());
        self.out.put(&head);
        self.out.put(&self.compressed);
        let chunk_len = self.out.offset() - chunk_at;

        let mut offsets = Vec::new();
        put_u32(&mut offsets, 0);
        let indexes_at = self.out.offset();
        for (ch, entries) in c.index.iter_mut().enumerate() {
            if entries.is_empty() {
                continue;
            }
            put_u16(&mut offsets, ch as u16 + 1);
            put_u64(&mut offsets, self.out.offset());
            let mut body = Vec::with_capacity(6 + 16 * entries.len());
            put_u16(&mut body, ch as u16 + 1);
            put_u32(&mut body, (16 * entries.len()) as u32);
            for &(t, at) in entries.iter() {
                put_u64(&mut body, t);
                put_u64(&mut body, at);
            }
            self.out.put(&record(op::MESSAGE_INDEX, &body));
            entries.clear();
        }
        set_u32_len(&mut offsets, 0);
        let indexes_len = self.out.offset() - indexes_at;

        let mut index = Vec::with_capacity(96);
        put_u64(&mut index, start);
        put_u64(&mut index, end);
        put_u64(&mut index, chunk_at);
        put_u64(&mut index, chunk_len);
        index.extend_from_slice(&offsets);
        put_u64(&mut index, indexes_len);
        put_str(&mut index, "zstd");
        put_u64(&mut index, self.compressed.len() as u64);
        put_u64(&mut index, c.records.len() as u64);
        put_record(&mut self.summary.chunk_indexes, op::CHUNK_INDEX, &index);
        self.summary.chunks += 1;
        if let Some((a, b)) = c.times {
            let s = &mut self.summary;
            s.times = Some(s.times.map_or((a, b), |(x, y)| (x.min(a), y.max(b))));
        }
        c.records.clear();
        c.times = None;
        Ok(())
    }

    /// Closes the open chunk and flushes it to the file, if anything was
    /// written since the last flush (the recorder calls this when no record
    /// came for a while).
    pub fn flush(&mut self) -> Result<(), WriteError> {
        if self.dirty {
            self.dirty = false;
            self.close_chunk()
                .and_then(|()| self.out.flush())
                .map_err(self.wrap())?;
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
        self.close_chunk().map_err(wrap)?;
        for (name, media_type, data) in attachments {
            self.attach(self.now_ns, name, media_type, data);
        }
        let data_crc = self.out.crc.clone().finalize();
        self.out.put(&record(op::DATA_END, &data_crc.to_le_bytes()));
        let summary_start = self.out.offset();
        let tail = self.summary_bytes(summary_start);
        self.out.put(&tail);
        self.out.close().map_err(wrap)
    }

    /// The summary section (from `start` in the file), its offsets, the
    /// footer and the magic.
    fn summary_bytes(&self, start: u64) -> Vec<u8> {
        let s = &self.summary;
        let mut stats = Vec::with_capacity(96);
        put_u64(&mut stats, self.messages.iter().sum());
        put_u16(&mut stats, CHANNELS as u16);
        put_u32(&mut stats, CHANNELS as u32);
        put_u32(&mut stats, s.attachments);
        put_u32(&mut stats, s.metadata);
        put_u32(&mut stats, s.chunks);
        let (first, last) = s.times.unwrap_or((0, 0));
        put_u64(&mut stats, first);
        put_u64(&mut stats, last);
        let at = stats.len();
        put_u32(&mut stats, 0);
        for (ch, &n) in self.messages.iter().enumerate() {
            if n > 0 {
                put_u16(&mut stats, ch as u16 + 1);
                put_u64(&mut stats, n);
            }
        }
        set_u32_len(&mut stats, at);
        let stats = record(op::STATISTICS, &stats);

        let mut tail = Vec::new();
        let mut offsets = Vec::new();
        for (group, bytes) in [
            (op::SCHEMA, &s.schemas),
            (op::CHANNEL, &s.channels),
            (op::STATISTICS, &stats),
            (op::CHUNK_INDEX, &s.chunk_indexes),
            (op::ATTACHMENT_INDEX, &s.attachment_indexes),
            (op::METADATA_INDEX, &s.metadata_indexes),
        ] {
            if bytes.is_empty() {
                continue;
            }
            let at = start + tail.len() as u64;
            offsets.extend_from_slice(&format::summary_offset(group, at, bytes.len() as u64));
            tail.extend_from_slice(bytes);
        }
        let offsets_start = start + tail.len() as u64;
        tail.extend_from_slice(&offsets);
        format::end_summary(&mut tail, start, offsets_start);
        tail
    }
}

/// The file under the writer. Keeps what is written since the last flush
/// in memory; a flush writes it, followed by a provisional end of file (a
/// Data End, a Footer without summary, the magic), in one positional write
/// at the end of the data so far, and the next flush overwrites that end.
/// So the file on disk is, at every moment but during that write, a valid
/// MCAP without summary: a reader that wants the footer first (Python
/// `mcap.reader.make_reader`, Foxglove) opens a killed run's file and falls
/// back to reading it linearly. [`TailFile::close`] writes the real end.
struct TailFile {
    file: File,
    /// Bytes of real data on disk (the provisional end starts here).
    pos: u64,
    buf: Vec<u8>,
    /// CRC of every byte put so far (the data section's, until Data End).
    crc: crc32fast::Hasher,
}

/// Data End (crc 0: not computed), Footer (no summary), magic.
const PROVISIONAL_END: [u8; 50] = {
    let mut t = [0u8; 50];
    t[0] = op::DATA_END;
    t[1] = 4; // length 4: data_section_crc = 0
    t[13] = op::FOOTER;
    t[14] = 20; // length 20: summary_start, summary_offset_start, summary_crc = 0
    let mut i = 0;
    while i < 8 {
        t[42 + i] = MAGIC[i];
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
            crc: crc32fast::Hasher::new(),
        }
    }

    /// Appends `data` to the pending bytes.
    fn put(&mut self, data: &[u8]) {
        self.crc.update(data);
        self.buf.extend_from_slice(data);
    }

    /// The file offset of the next byte put.
    fn offset(&self) -> u64 {
        self.pos + self.buf.len() as u64
    }

    /// Writes the pending bytes and a provisional end after them.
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

    /// Writes what is pending without a provisional end, and cuts the file
    /// there (after the real summary, footer and magic).
    fn close(mut self) -> std::io::Result<File> {
        self.file.write_all_at(&self.buf, self.pos)?;
        self.pos += self.buf.len() as u64;
        self.file.set_len(self.pos)?;
        Ok(self.file)
    }
}
