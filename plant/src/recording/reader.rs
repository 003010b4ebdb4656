//! [`read_recording`]: reads a recording back from start to end, record by
//! record (streaming), so a file without summary and footer (a run killed
//! by SIGKILL) yields every message of its complete chunks, and a damaged
//! record (a flipped byte, a wrong length) is skipped and reported in
//! [`Recording::damaged`] while every intact chunk after it is read. [`scan_recording`] hands the messages over one at a time
//! instead of keeping them: what reads an hour-long recording (the run's
//! pictures, adding the run report) stays within a chunk's memory.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::Read;
use std::os::unix::fs::FileExt;
use std::path::{Path, PathBuf};

use mcap::records::Record as McapRecord;
use serde_json::Value;
use surfvib_shared::wire::{Command, GroundTruth, PlantSample};

use super::channels::ChannelMessage;
use super::event::Event;
use super::format::{op, MAGIC};
use super::PayloadEncoding;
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
    /// Messages of surfvib's channels read (given to the caller).
    pub read_messages: u64,
    /// The damaged records skipped, in file order (empty for an intact
    /// file, also for one merely cut short between chunks).
    pub damaged: Vec<Damage>,
    /// Messages the file's statistics count (a cleanly closed file).
    pub expected_messages: Option<u64>,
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

/// A damaged part of a recording, skipped: what it held is lost, what comes
/// after it is read.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Damage {
    /// Byte offset of the damaged record in the file.
    pub offset: u64,
    /// Bytes skipped: from [`Damage::offset`] to where reading resumed (the
    /// next readable record, or the end of the file).
    pub length: u64,
    /// The damaged record was a chunk (or its opcode says so): its
    /// 1-based number among the file's chunks. `None`: another record.
    pub chunk: Option<u64>,
    /// Log time range (ns) of its messages from its chunk header, when that
    /// is readable.
    pub time_range_ns: Option<(u64, u64)>,
    /// Log time (ns) of the last message read before it and of the first
    /// read after it, whichever exist: the lost messages lie between.
    pub between_ns: (Option<u64>, Option<u64>),
    /// Messages it held, when known (from the message index records the
    /// writer puts after each chunk).
    pub lost_messages: Option<u64>,
    /// What is wrong with it.
    pub reason: String,
}

impl Damage {
    /// `chunk 4 at byte 81234 (1502 bytes, log time 1.500-1.999 s, 1201
    /// messages): reason`.
    pub fn describe(&self) -> String {
        let what = match self.chunk {
            Some(n) => format!("chunk {n}"),
            None => "record".to_string(),
        };
        let s = |ns: u64| ns as f64 * 1e-9;
        let time = match (self.time_range_ns, self.between_ns) {
            (Some((a, b)), _) => format!("log time {:.3}-{:.3} s", s(a), s(b)),
            (None, (Some(a), Some(b))) => {
                format!("between log times {:.3} and {:.3} s", s(a), s(b))
            }
            (None, (Some(a), None)) => format!("after log time {:.3} s", s(a)),
            (None, (None, Some(b))) => format!("before log time {:.3} s", s(b)),
            (None, (None, None)) => "no message read around it".to_string(),
        };
        let lost = match self.lost_messages {
            Some(n) => format!("{n} messages"),
            None => "messages unknown".to_string(),
        };
        format!(
            "{what} at byte {} ({} bytes, {time}, {lost}): {}",
            self.offset, self.length, self.reason
        )
    }
}

impl Recording {
    /// Damaged chunks (the other damaged records are in
    /// [`Recording::damaged`] too).
    pub fn damaged_chunks(&self) -> usize {
        self.damaged.iter().filter(|d| d.chunk.is_some()).count()
    }

    /// Messages lost in damaged or cut records: from the file's statistics
    /// (written at a clean close) when it has them, else the sum of what the
    /// message indexes after the damaged chunks say. The bool is true when
    /// this is exact (statistics, or every damaged chunk's count known).
    pub fn lost_messages(&self) -> (u64, bool) {
        if let Some(n) = self.expected_messages {
            return (
                n.saturating_sub(self.read_messages + self.skipped_messages),
                true,
            );
        }
        let known = self.damaged.iter().filter_map(|d| d.lost_messages).sum();
        let exact = self
            .damaged
            .iter()
            .all(|d| d.lost_messages.is_some() || d.chunk.is_none());
        (known, exact)
    }

    /// One line naming what was lost (`None` when nothing was): the number
    /// of damaged chunks and other records, lost messages, and the first
    /// few damaged places.
    pub fn loss_report(&self) -> Option<String> {
        if self.damaged.is_empty() {
            return None;
        }
        let chunks = self.damaged_chunks();
        let others = self.damaged.len() - chunks;
        let (lost, exact) = self.lost_messages();
        let mut s = format!(
            "{chunks} damaged chunk{}",
            if chunks == 1 { "" } else { "s" }
        );
        if others > 0 {
            s.push_str(&format!(
                " and {others} other damaged record{}",
                if others == 1 { "" } else { "s" }
            ));
        }
        s.push_str(&format!(
            ", {}{lost} messages lost: ",
            if exact { "" } else { "at least " }
        ));
        let shown: Vec<String> = self.damaged.iter().take(4).map(Damage::describe).collect();
        s.push_str(&shown.join("; "));
        if self.damaged.len() > 4 {
            s.push_str(&format!("; and {} more", self.damaged.len() - 4));
        }
        Some(s)
    }
}

/// A channel surfvib reads: which payload, how it is encoded.
#[derive(Clone, Copy)]
enum Topic {
    Sample(PayloadEncoding),
    Command(PayloadEncoding),
    Truth(PayloadEncoding),
    Event(PayloadEncoding),
    Other,
}

/// One payload; the error names the field.
fn decode<T: ChannelMessage>(data: &[u8], encoding: PayloadEncoding) -> Result<T, String> {
    match encoding {
        PayloadEncoding::Cdr => T::from_cdr_bytes(data),
        // Straight into the struct; what that does not take goes through
        // the Value tree, whose error names the field.
        PayloadEncoding::Json => match T::from_json_bytes(data) {
            Some(v) => Ok(v),
            None => {
                let v: Value = serde_json::from_slice(data).map_err(|e| e.to_string())?;
                T::from_json(v.as_object().ok_or("not a JSON object")?)
            }
        },
    }
}

/// Reads `path`. An incomplete file (a run killed by SIGKILL, a truncated
/// file) is not an error: [`Recording::incomplete`] says what is missing and
/// [`Recording::messages`] holds every message of its whole chunks. Nor is
/// a damaged one: [`Recording::damaged`] says what was skipped.
pub fn read_recording(path: &Path) -> Result<Recording, ReadError> {
    let mut messages = Vec::new();
    let mut rec = scan_recording(path, |m| {
        messages.push(m);
        Ok(())
    })?;
    rec.messages = messages;
    Ok(rec)
}

/// The most a chunk may decompress to: 16 times the writer's largest chunk
/// ([`super::writer::CHUNK_MAX_BYTES`]); a chunk header saying more is
/// damage, and nothing is allocated for it.
pub const MAX_CHUNK_UNCOMPRESSED: u64 = 16 * super::writer::CHUNK_MAX_BYTES;
/// Fixed part of a chunk record's body: three times, a CRC, the compression
/// string's length and the records' length.
const CHUNK_FIXED: u64 = 8 + 8 + 8 + 4 + 4 + 8;
/// A record other than a chunk found while looking for the next readable
/// record after damage is believed only up to this length (and only if it
/// parses).
const RESYNC_MAX_RECORD: u64 = 1 << 20;

/// Reads `path` as [`read_recording`] does, but gives each message to
/// `on_message` in file order instead of keeping it: the returned
/// [`Recording`] has no messages. An error from `on_message` stops the
/// scan and is returned as [`ReadError::Visit`].
///
/// Every length in the file is checked against the file's size before
/// anything is allocated for it, so no record makes the reader allocate
/// more than the file holds (a chunk's decompressed data: at most its
/// declared size and `MAX_CHUNK_UNCOMPRESSED`). A record that does not
/// check out (an unknown opcode, a length past the end of the file, a chunk
/// whose CRC, compression or inner records are wrong) is skipped and
/// recorded in [`Recording::damaged`]: by its length when that fits, else
/// up to the next plausible record found by scanning the bytes after it.
pub fn scan_recording(
    path: &Path,
    mut on_message: impl FnMut(RecordedMessage) -> Result<(), String>,
) -> Result<Recording, ReadError> {
    let mut s = Scan::open(path)?;
    s.run(&mut on_message, false).map_err(|e| s.stop(e))?;
    Ok(s.finish())
}

/// Reads a recording while the plant still writes it, so that what
/// [`scan_recording`] would do after the run is mostly done during it:
/// [`Follower::advance`] hands over the messages of every chunk written
/// since its last call, [`Follower::finish`] the rest once the writer is
/// done, and returns the same [`Recording`] with the same messages in the
/// same order as [`scan_recording`] of the finished file.
///
/// While following, only what is certainly final is taken: a whole chunk
/// whose lengths, CRC and records check out, and the records outside
/// chunks before it. The writer's provisional end (Data End, Footer), a
/// record that runs past the end of the file so far, and anything that
/// does not check out (a chunk being written over the provisional end may
/// be read half old, half new) wait for the next call; damage is judged by
/// [`Follower::finish`] alone, as [`scan_recording`] judges it.
pub struct Follower {
    path: PathBuf,
    scan: Option<Scan>,
    /// Where the next call goes on from (the first byte not yet taken).
    pos: u64,
}

impl Follower {
    /// Follows `path` (it need not exist yet).
    pub fn new(path: &Path) -> Follower {
        Follower {
            path: path.to_path_buf(),
            scan: None,
            pos: 8,
        }
    }

    /// Hands over the messages of the chunks that became final since the
    /// last call. Not an error: the file not there yet, or not yet an MCAP
    /// file's first bytes.
    pub fn advance(
        &mut self,
        mut on_message: impl FnMut(RecordedMessage) -> Result<(), String>,
    ) -> Result<(), ReadError> {
        let s = match &mut self.scan {
            Some(s) => s,
            None => match Scan::open(&self.path) {
                Ok(s) => self.scan.insert(s),
                Err(ReadError::NotMcap { .. }) => return Ok(()),
                Err(ReadError::Io { source, .. })
                    if source.kind() == std::io::ErrorKind::NotFound =>
                {
                    return Ok(())
                }
                Err(e) => return Err(e),
            },
        };
        s.size = s.file.metadata().map_err(|e| s.stop(Stop::Io(e)))?.len();
        s.pos = self.pos;
        let r = s.run(&mut on_message, true);
        self.pos = s.pos;
        r.map_err(|e| s.stop(e))
    }

    /// Reads the rest of the finished file as [`scan_recording`] would.
    pub fn finish(
        mut self,
        mut on_message: impl FnMut(RecordedMessage) -> Result<(), String>,
    ) -> Result<Recording, ReadError> {
        let mut s = match self.scan.take() {
            Some(s) => s,
            None => Scan::open(&self.path)?,
        };
        s.size = s.file.metadata().map_err(|e| s.stop(Stop::Io(e)))?.len();
        s.pos = self.pos;
        s.run(&mut on_message, false).map_err(|e| s.stop(e))?;
        Ok(s.finish())
    }
}

enum Stop {
    Io(std::io::Error),
    Read(ReadError),
}

impl From<std::io::Error> for Stop {
    fn from(e: std::io::Error) -> Stop {
        Stop::Io(e)
    }
}

struct Scan {
    file: File,
    size: u64,
    path: PathBuf,
    /// The next record's offset.
    pos: u64,
    rec: Recording,
    channels: BTreeMap<u16, (Topic, String)>,
    footer: Option<mcap::records::Footer>,
    /// Chunk records met so far (damaged ones too).
    chunks: u64,
    last_log_ns: Option<u64>,
    /// Index in `rec.damaged` of a damage still waiting for the log time of
    /// the first message after it.
    open_damage: Option<usize>,
    /// The record before was damaged: message indexes now count its
    /// messages.
    after_damage: bool,
    /// One zstd context for every chunk (made lazily), and the buffer the
    /// chunks decompress into: a 60 s run has 120 chunks, and a context
    /// and a buffer for each were a tenth of the plots' reading.
    zstd: Option<zstd::bulk::Decompressor<'static>>,
    chunk_data: Vec<u8>,
}

fn u64_at(b: &[u8], at: usize) -> Option<u64> {
    b.get(at..at.checked_add(8)?)
        .map(|x| u64::from_le_bytes(x.try_into().unwrap()))
}

fn u32_at(b: &[u8], at: usize) -> Option<u32> {
    b.get(at..at.checked_add(4)?)
        .map(|x| u32::from_le_bytes(x.try_into().unwrap()))
}

impl Scan {
    /// Opens `path` (checking the magic) for a scan from its first record.
    fn open(path: &Path) -> Result<Scan, ReadError> {
        let io = |source| ReadError::Io {
            path: path.to_path_buf(),
            source,
        };
        let file = File::open(path).map_err(io)?;
        let size = file.metadata().map_err(io)?.len();
        let mut magic = [0u8; 8];
        if size < 8 || file.read_exact_at(&mut magic, 0).is_err() || magic[..] != *MAGIC {
            return Err(ReadError::NotMcap {
                path: path.to_path_buf(),
            });
        }
        Ok(Scan {
            file,
            size,
            path: path.to_path_buf(),
            pos: 8,
            rec: Recording::default(),
            channels: BTreeMap::new(),
            footer: None,
            chunks: 0,
            last_log_ns: None,
            open_damage: None,
            after_damage: false,
            zstd: None,
            chunk_data: Vec::new(),
        })
    }

    fn stop(&self, e: Stop) -> ReadError {
        match e {
            Stop::Io(source) => ReadError::Io {
                path: self.path.clone(),
                source,
            },
            Stop::Read(e) => e,
        }
    }

    /// The recording read, with what its end says is missing.
    fn finish(self) -> Recording {
        let mut rec = self.rec;
        if rec.incomplete.is_none() {
            rec.incomplete = match self.footer {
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
        rec
    }

    fn read_at(&self, offset: u64, len: u64) -> std::io::Result<Vec<u8>> {
        // Callers checked offset + len <= size.
        let mut buf = vec![0u8; len as usize];
        self.file.read_exact_at(&mut buf, offset)?;
        Ok(buf)
    }

    /// The file was cut inside `what` at `pos`: it holds everything up to
    /// its last whole chunk, and the chunk it cut into (if one) is damaged.
    fn cut_at(&mut self, pos: u64, what: &str, chunk: Option<u64>) {
        self.rec.incomplete = Some(format!(
            "the file ends in the middle of {what} at byte {pos} (truncated); it holds \
             everything up to its last whole chunk"
        ));
        if let Some(n) = chunk {
            self.damage(
                pos,
                self.size - pos,
                Some(n),
                "the file ends inside it".into(),
            );
        }
    }

    fn damage(&mut self, offset: u64, length: u64, chunk: Option<u64>, reason: String) {
        self.damage_in(offset, length, chunk, None, reason);
    }

    fn damage_in(
        &mut self,
        offset: u64,
        length: u64,
        chunk: Option<u64>,
        time_range_ns: Option<(u64, u64)>,
        reason: String,
    ) {
        // Damage right after damage (a length that was wrong but fitted
        // lands reading in the middle of the record): one place.
        if let Some(last) = self.rec.damaged.last_mut() {
            if self.after_damage && last.offset + last.length == offset {
                last.length += length;
                return;
            }
        }
        self.rec.damaged.push(Damage {
            offset,
            length,
            chunk,
            time_range_ns,
            between_ns: (self.last_log_ns, None),
            lost_messages: None,
            reason,
        });
        self.open_damage = Some(self.rec.damaged.len() - 1);
        self.after_damage = true;
    }

    /// Reads records from `self.pos` on, leaving `self.pos` after the last
    /// one taken. `follow`: the file is still being written; stop, without
    /// judging it, at the first record that is not certainly final (see
    /// [`Follower`]).
    fn run(
        &mut self,
        on_message: &mut impl FnMut(RecordedMessage) -> Result<(), String>,
        follow: bool,
    ) -> Result<(), Stop> {
        loop {
            let pos = self.pos;
            if pos >= self.size {
                return Ok(());
            }
            if self.size - pos < 9 {
                if follow {
                    return Ok(());
                }
                let mut b = [0u8; 1];
                self.file.read_exact_at(&mut b, pos)?;
                let chunk_no = (b[0] == op::CHUNK).then(|| {
                    self.chunks += 1;
                    self.chunks
                });
                self.cut_at(pos, "a record header", chunk_no);
                return Ok(());
            }
            let mut head = [0u8; 9];
            self.file.read_exact_at(&mut head, pos)?;
            let opcode = head[0];
            let len = u64::from_le_bytes(head[1..].try_into().unwrap());
            let room = self.size - pos - 9;
            let known = (op::HEADER..=op::DATA_END).contains(&opcode);
            // The writer's provisional end is written over by its next
            // flush; anything that does not check out yet may be a record
            // still being written.
            if follow && (!known || len > room || opcode == op::DATA_END || opcode == op::FOOTER) {
                return Ok(());
            }
            let chunk_no = (opcode == op::CHUNK).then(|| self.chunks + 1);
            if opcode == op::CHUNK {
                self.chunks += 1;
            }
            if !known || len > room {
                let reason = if !known {
                    format!("unknown opcode {opcode:#04x}")
                } else {
                    format!("its length field says {len} bytes, only {room} follow in the file")
                };
                // An unknown opcode with a length that fits: skip by it
                // (the opcode byte was hit). Otherwise look for the next
                // record.
                let next = if !known && len <= room {
                    Some(pos + 9 + len)
                } else {
                    self.resync(pos + 1)?
                };
                match next {
                    Some(next) => {
                        self.damage(pos, next - pos, chunk_no, reason);
                        self.pos = next;
                        continue;
                    }
                    None if known && len <= self.size => {
                        // Nothing readable after it: the file was cut.
                        self.cut_at(pos, "a record", chunk_no);
                        return Ok(());
                    }
                    None => {
                        self.damage(pos, self.size - pos, chunk_no, reason);
                        self.rec.incomplete = Some(format!(
                            "nothing readable after the damaged record at byte {pos}"
                        ));
                        return Ok(());
                    }
                }
            }
            let end = pos + 9 + len;
            // A record outside a chunk has no CRC: while following, taken
            // only once the next record's header is there too, so it is not
            // the one the writer's next flush may be writing.
            if follow && opcode != op::CHUNK && end + 9 > self.size {
                return Ok(());
            }
            let body = self.read_at(pos + 9, len)?;
            if opcode == op::CHUNK {
                let n = self.chunks;
                match self.chunk(&body, on_message) {
                    Ok(()) => self.after_damage = false,
                    Err(ChunkError::Damaged(..)) if follow => {
                        // Perhaps read while being written: again later.
                        self.chunks -= 1;
                        return Ok(());
                    }
                    Err(ChunkError::Damaged(reason, times)) => {
                        self.damage_in(pos, end - pos, Some(n), times, reason)
                    }
                    Err(ChunkError::Stop(s)) => return Err(s),
                }
            } else if opcode == op::MESSAGE_INDEX {
                // Channel id (u16), then the entries' byte length (u32) and
                // 16 bytes per entry: the damaged chunk's messages.
                if self.after_damage {
                    if let (Some(n), Some(d)) = (u32_at(&body, 2), self.rec.damaged.last_mut()) {
                        *d.lost_messages.get_or_insert(0) += u64::from(n / 16);
                    }
                }
            } else {
                match parse(opcode, &body) {
                    Ok(r) => {
                        self.after_damage = false;
                        if self.record(r, on_message)? {
                            return Ok(());
                        }
                    }
                    Err(_) if follow => return Ok(()),
                    Err(e) => self.damage(
                        pos,
                        end - pos,
                        None,
                        format!("unreadable record (opcode {opcode:#04x}): {e}"),
                    ),
                }
            }
            self.pos = end;
        }
    }

    /// The next offset at or after `from` where a plausible record starts:
    /// a known opcode, a length that fits in the file, and a chunk header
    /// that adds up (or, for another record, a body that parses).
    fn resync(&self, from: u64) -> std::io::Result<Option<u64>> {
        const BLOCK: u64 = 1 << 16;
        const LOOK: u64 = 9 + CHUNK_FIXED + 8;
        let mut at = from;
        while at + 9 <= self.size {
            let n = (BLOCK + LOOK).min(self.size - at);
            let buf = self.read_at(at, n)?;
            let last = if at + n == self.size { n } else { BLOCK.min(n) };
            for i in 0..last as usize {
                let q = at + i as u64;
                if self.plausible(q, &buf[i..])? {
                    return Ok(Some(q));
                }
            }
            at += last;
        }
        Ok(None)
    }

    fn plausible(&self, q: u64, b: &[u8]) -> std::io::Result<bool> {
        let opcode = b[0];
        if !(op::FOOTER..=op::DATA_END).contains(&opcode) {
            return Ok(false);
        }
        let Some(len) = u64_at(b, 1) else {
            return Ok(false);
        };
        if len > self.size - q - 9 {
            return Ok(false);
        }
        match opcode {
            op::CHUNK => {
                let h = &b[9..];
                let (Some(clen), true) = (u32_at(h, 28), len >= CHUNK_FIXED) else {
                    return Ok(false);
                };
                let clen = u64::from(clen);
                if clen > 8 || CHUNK_FIXED + clen > len {
                    return Ok(false);
                }
                let c = &h[32..32 + clen as usize];
                if !matches!(c, b"" | b"zstd" | b"lz4") {
                    return Ok(false);
                }
                Ok(u64_at(h, 32 + clen as usize) == Some(len - CHUNK_FIXED - clen))
            }
            op::FOOTER if len != 20 => Ok(false),
            op::DATA_END if len != 4 => Ok(false),
            _ if len > RESYNC_MAX_RECORD => Ok(false),
            _ => {
                let body = self.read_at(q + 9, len)?;
                Ok(parse(opcode, &body).is_ok())
            }
        }
    }

    /// One chunk: checked whole (lengths, decompression, CRC, every inner
    /// record) before any of its messages is used.
    fn chunk(
        &mut self,
        body: &[u8],
        on_message: &mut impl FnMut(RecordedMessage) -> Result<(), String>,
    ) -> Result<(), ChunkError> {
        let bad = |r: String| ChunkError::Damaged(r, None);
        let (Some(start), Some(end), Some(declared), Some(crc), Some(clen)) = (
            u64_at(body, 0),
            u64_at(body, 8),
            u64_at(body, 16),
            u32_at(body, 24),
            u32_at(body, 28),
        ) else {
            return Err(bad("its header is cut short".into()));
        };
        let clen = clen as usize;
        let times = Some((start, end)).filter(|(a, b)| a <= b);
        let bad = |r: String| ChunkError::Damaged(r, times);
        let Some(compression) = body.get(32..32 + clen) else {
            return Err(bad(format!(
                "its compression name of {clen} bytes is past its end"
            )));
        };
        let records_at = 32 + clen + 8;
        let Some(records_len) = u64_at(body, 32 + clen) else {
            return Err(bad("its header is cut short".into()));
        };
        let compressed = &body[records_at.min(body.len())..];
        if records_len != compressed.len() as u64 {
            return Err(bad(format!(
                "its records' length field says {records_len} bytes, the chunk holds {}",
                compressed.len()
            )));
        }
        if declared > MAX_CHUNK_UNCOMPRESSED {
            return Err(bad(format!(
                "its header says it decompresses to {declared} bytes, more than the {MAX_CHUNK_UNCOMPRESSED} allowed"
            )));
        }
        let mut data_buf = std::mem::take(&mut self.chunk_data);
        let data: &[u8] = match compression {
            b"" => compressed,
            b"zstd" => {
                self.decompress(compressed, declared, &mut data_buf)
                    .map_err(bad)?;
                &data_buf
            }
            other => {
                return Err(bad(format!(
                    "compression {:?} is not read by surfvib",
                    String::from_utf8_lossy(other)
                )))
            }
        };
        if data.len() as u64 != declared {
            return Err(bad(format!(
                "it holds {} bytes of records, its header says {declared}",
                data.len()
            )));
        }
        if crc != 0 && crc32fast::hash(data) != crc {
            return Err(bad("its CRC does not match its data".into()));
        }
        let mut records = Vec::new();
        let mut i = 0usize;
        while i < data.len() {
            let (Some(&opcode), Some(len)) = (data.get(i), u64_at(data, i + 1)) else {
                return Err(bad(format!(
                    "a record header cut short at byte {i} of its data"
                )));
            };
            let room = (data.len() - i - 9) as u64;
            if len > room {
                return Err(bad(format!(
                    "a record at byte {i} of its data says {len} bytes, only {room} follow"
                )));
            }
            let b = &data[i + 9..i + 9 + len as usize];
            let r = parse(opcode, b).map_err(|e| {
                bad(format!(
                    "unreadable record (opcode {opcode:#04x}) at byte {i} of its data: {e}"
                ))
            })?;
            records.push(r);
            i += 9 + len as usize;
        }
        for r in records {
            self.record(r, on_message).map_err(ChunkError::Stop)?;
        }
        self.chunk_data = data_buf;
        Ok(())
    }

    /// A zstd chunk's records, `declared` bytes, into `out`. The buffer is
    /// not made the declared size up front (a wrong one would allocate it)
    /// but what zstd plausibly makes of this much data; a chunk that does
    /// not fit, or is not the size declared, goes again through a stream
    /// that grows the buffer as real data comes, up to `declared`, and says
    /// what is wrong.
    fn decompress(
        &mut self,
        compressed: &[u8],
        declared: u64,
        out: &mut Vec<u8>,
    ) -> Result<(), String> {
        out.clear();
        let guess = (compressed.len() as u64).saturating_mul(8) + 4096;
        out.reserve(declared.min(guess) as usize);
        let zstd = match &mut self.zstd {
            Some(z) => z,
            None => self
                .zstd
                .insert(zstd::bulk::Decompressor::new().map_err(|e| format!("zstd: {e}"))?),
        };
        if zstd.decompress_to_buffer(compressed, out).is_ok() && out.len() as u64 == declared {
            return Ok(());
        }
        out.clear();
        let mut dec =
            zstd::stream::read::Decoder::new(compressed).map_err(|e| format!("zstd: {e}"))?;
        (&mut dec)
            .take(declared + 1)
            .read_to_end(out)
            .map_err(|e| format!("zstd: {e}"))?;
        if out.len() as u64 != declared {
            return Err(format!(
                "it decompresses to {}{} bytes, its header says {declared}",
                if out.len() as u64 > declared {
                    "more than "
                } else {
                    ""
                },
                out.len().min(declared as usize)
            ));
        }
        Ok(())
    }

    /// One record; true at the footer (the end).
    fn record(
        &mut self,
        parsed: McapRecord<'_>,
        on_message: &mut impl FnMut(RecordedMessage) -> Result<(), String>,
    ) -> Result<bool, Stop> {
        let rec = &mut self.rec;
        match parsed {
            McapRecord::Channel(c) => {
                let encoding = match c.message_encoding.as_str() {
                    "cdr" => Some(PayloadEncoding::Cdr),
                    "json" => Some(PayloadEncoding::Json),
                    _ => None,
                };
                let topic = match (c.topic.as_str(), encoding) {
                    (_, None) => Topic::Other,
                    (super::TOPIC_SAMPLE, Some(e)) => Topic::Sample(e),
                    (super::TOPIC_COMMAND, Some(e)) => Topic::Command(e),
                    (super::TOPIC_GROUND_TRUTH, Some(e)) => Topic::Truth(e),
                    (super::TOPIC_EVENTS, Some(e)) => Topic::Event(e),
                    _ => Topic::Other,
                };
                self.channels.insert(c.id, (topic, c.topic));
            }
            McapRecord::Message { header, data } => {
                if let Some(i) = self.open_damage.take() {
                    rec.damaged[i].between_ns.1 = Some(header.log_time);
                }
                self.last_log_ns = Some(header.log_time);
                let Some((topic, name)) = self.channels.get(&header.channel_id) else {
                    rec.skipped_messages += 1;
                    return Ok(false);
                };
                let decode = || -> Result<Option<Record>, String> {
                    Ok(Some(match *topic {
                        Topic::Sample(e) => Record::Sample(decode(&data, e)?),
                        Topic::Command(e) => Record::Command(decode(&data, e)?),
                        Topic::Truth(e) => Record::Truth(decode(&data, e)?),
                        Topic::Event(e) => Record::Event(decode(&data, e)?),
                        Topic::Other => return Ok(None),
                    }))
                };
                match decode() {
                    Ok(Some(record)) => {
                        rec.read_messages += 1;
                        on_message(RecordedMessage {
                            log_time_ns: header.log_time,
                            sequence: header.sequence,
                            record,
                        })
                        .map_err(|reason| {
                            Stop::Read(ReadError::Visit {
                                path: self.path.to_path_buf(),
                                reason,
                            })
                        })?
                    }
                    Ok(None) => rec.skipped_messages += 1,
                    Err(reason) => {
                        return Err(Stop::Read(ReadError::Message {
                            path: self.path.to_path_buf(),
                            topic: name.clone(),
                            sequence: header.sequence,
                            reason,
                        }))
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
            McapRecord::Statistics(st) => rec.expected_messages = Some(st.message_count),
            McapRecord::Footer(f) => {
                self.footer = Some(f);
                return Ok(true);
            }
            _ => {}
        }
        Ok(false)
    }
}

enum ChunkError {
    Damaged(String, Option<(u64, u64)>),
    Stop(Stop),
}

/// `mcap::parse_record`, after checking that every length prefix inside the
/// record (strings, maps, arrays) fits in it: the mcap crate allocates what
/// a string's length prefix says before reading it (up to 4 GiB for one
/// flipped byte), and slices an attachment's body without checking it is
/// long enough.
fn parse(opcode: u8, body: &[u8]) -> Result<McapRecord<'_>, String> {
    layout_fits(opcode, body).ok_or_else(|| "a length inside it runs past its end".to_string())?;
    mcap::parse_record(opcode, body).map_err(|e| e.to_string())
}

fn layout_fits(opcode: u8, body: &[u8]) -> Option<()> {
    struct Cur<'a> {
        b: &'a [u8],
        i: usize,
    }
    impl Cur<'_> {
        fn skip(&mut self, n: usize) -> Option<()> {
            let end = self.i.checked_add(n)?;
            (end <= self.b.len()).then(|| self.i = end)
        }
        fn u32(&mut self) -> Option<usize> {
            let v = u32_at(self.b, self.i)?;
            self.i += 4;
            Some(v as usize)
        }
        fn str(&mut self) -> Option<()> {
            let n = self.u32()?;
            self.skip(n)
        }
        /// A map or array with its byte length: skipped whole.
        fn sized(&mut self) -> Option<()> {
            let n = self.u32()?;
            self.skip(n)
        }
        /// A map of strings: each string within the map.
        fn str_map(&mut self) -> Option<()> {
            let n = self.u32()?;
            let end = self.i.checked_add(n)?;
            let mut m = Cur {
                b: self.b.get(..end)?,
                i: self.i,
            };
            while m.i < end {
                m.str()?;
                m.str()?;
            }
            self.i = end;
            Some(())
        }
    }
    let mut c = Cur { b: body, i: 0 };
    match opcode {
        0x01 => {
            c.str()?;
            c.str()
        }
        0x02 => c.skip(20),
        0x03 => {
            c.skip(2)?;
            c.str()?;
            c.str()?;
            c.skip(4)
        }
        0x04 => {
            c.skip(4)?;
            c.str()?;
            c.str()?;
            c.str_map()
        }
        0x05 => c.skip(22),
        0x06 => {
            c.skip(28)?;
            c.str()?;
            c.skip(8)
        }
        0x07 => {
            c.skip(2)?;
            c.sized()
        }
        0x08 => {
            c.skip(32)?;
            c.sized()?;
            c.skip(8)?;
            c.str()?;
            c.skip(16)
        }
        0x09 => {
            c.skip(16)?;
            c.str()?;
            c.str()?;
            c.skip(8 + 4)
        }
        0x0A => {
            c.skip(40)?;
            c.str()?;
            c.str()
        }
        0x0B => {
            c.skip(8 + 2 + 4 * 4 + 16)?;
            c.sized()
        }
        0x0C => {
            c.str()?;
            c.str_map()
        }
        0x0D => {
            c.skip(16)?;
            c.str()
        }
        0x0E => c.skip(17),
        0x0F => c.skip(4),
        _ => Some(()),
    }
}
