//! [`append_attachment`]: a closing attachment (the launcher's run report)
//! added to a complete recording without decoding or recompressing it.
//!
//! An MCAP file is its data section, a Data End record, the summary, the
//! summary offsets, the footer and the magic. An attachment may be the last
//! record of the data section, so adding one needs only the bytes before
//! Data End copied as they are (in the kernel: `copy_file_range`), then the
//! attachment, a new Data End (its CRC continued over the attachment) and
//! the old summary with one more attachment index, the statistics' count
//! raised and the offsets moved. Every message, chunk and index keeps its
//! bytes and its offset, so replay and readers see the same records.

use std::fs::File;
use std::io::{Read, Write};
use std::os::unix::fs::FileExt;
use std::path::{Path, PathBuf};

use super::writer::WriteError;
use super::ReadError;

/// Copied in pieces of this many bytes; the caller's `go_on` is asked
/// after each, so a stop signal abandons the copy soon.
pub const COPY_PIECE: u64 = 256 << 10;

use super::format::{self, op, record, u64_at};

/// Footer record (opcode, length, 20 bytes) and the closing magic.
const FOOTER_AND_MAGIC: u64 = 1 + 8 + 20 + 8;
/// Data End record: opcode, length, CRC.
const DATA_END_LEN: u64 = 1 + 8 + 4;

/// Adds a closing attachment (e.g. the launcher's run report) to a complete
/// recording: a copy is written beside it with the same bytes up to the end
/// of its data section, then this attachment and the summary, and renamed
/// over the original, so a failure at any point leaves the original as it
/// was. An attachment of the same name already there stays; the reader's
/// [`Recording::attachment`](super::Recording::attachment) gives the newest.
///
/// The new file is unnamed while it is written (O_TMPFILE in the same
/// directory) and gets its name only when complete: linked as
/// `recording.mcap.tmp`, then renamed over the original. So a kill at any
/// moment of the copy, SIGKILL included, leaves nothing behind; only one
/// between those two last system calls leaves a complete `.tmp` (which
/// `surfvib run --overwrite` removes). On a filesystem without O_TMPFILE
/// the copy is the named `.tmp` from the start, removed on any failure.
///
/// `go_on(n)` is asked after each of the `n` pieces of [`COPY_PIECE`]
/// bytes copied: false abandons the copy ([`AppendError::Abandoned`]), the
/// original untouched.
///
/// The same as [`prepare_append`] then [`PreparedAppend::finish`], which a
/// caller with other work to do runs apart, the copy first.
pub fn append_attachment(
    path: &Path,
    name: &str,
    media_type: &str,
    data: &[u8],
    go_on: &mut dyn FnMut(u64) -> bool,
) -> Result<(), AppendError> {
    prepare_append(path, go_on)?.finish(name, media_type, data)
}

/// The first half of [`append_attachment`]: the copy of a complete
/// recording's data section, on disk (the bytes it copied are flushed, so
/// the second half only flushes the attachment and the summary), waiting
/// for the attachment. The copy is the most of the time an append takes
/// (a 60 s lockstep run's 8.5 MB: 5 ms to copy, 5 ms to flush), so the
/// launcher makes it while it draws the plots. Dropped unfinished, it
/// leaves the original as it was and nothing behind.
pub struct PreparedAppend {
    path: PathBuf,
    tmp: PathBuf,
    end: End,
    file: File,
    /// The named copy (no O_TMPFILE) to remove if this is not finished.
    named: Option<PathBuf>,
}

/// Copies `path`'s data section beside it and flushes it: see
/// [`append_attachment`] (whose `go_on` this takes).
pub fn prepare_append(
    path: &Path,
    go_on: &mut dyn FnMut(u64) -> bool,
) -> Result<PreparedAppend, AppendError> {
    let io = |source| {
        AppendError::Read(ReadError::Io {
            path: path.to_path_buf(),
            source,
        })
    };
    let mut src = File::open(path).map_err(io)?;
    let end = End::read(&src, path)?;
    let tmp = path.with_extension("mcap.tmp");
    let new = NewFile::open(path, &tmp)?;
    // From here a failure drops it: a named copy goes (Drop).
    let mut prepared = PreparedAppend {
        path: path.to_path_buf(),
        tmp,
        end,
        file: new.file,
        named: new.named,
    };
    let write_err = |source: std::io::Error, tmp: &Path| {
        AppendError::Write(WriteError::Write {
            path: tmp.to_path_buf(),
            source,
        })
    };
    let data_end = prepared.end.data_end;
    let mut copied = 0u64;
    let mut n = 0u64;
    while copied < data_end {
        let piece = COPY_PIECE.min(data_end - copied);
        // std's File-to-File copy is copy_file_range on Linux: no bytes
        // pass through this process.
        let got = std::io::copy(&mut (&mut src).take(piece), &mut prepared.file)
            .map_err(|e| write_err(e, &prepared.tmp))?;
        if got != piece {
            return Err(AppendError::Incomplete(format!(
                "{} ended at byte {} while it was copied",
                path.display(),
                copied + got
            )));
        }
        copied += piece;
        n += 1;
        if !go_on(n) {
            return Err(AppendError::Abandoned);
        }
    }
    prepared
        .file
        .sync_data()
        .map_err(|e| write_err(e, &prepared.tmp))?;
    Ok(prepared)
}

impl PreparedAppend {
    /// The second half of [`append_attachment`]: the attachment and the
    /// summary after the copied data, on disk, then the copy renamed over
    /// the original.
    pub fn finish(mut self, name: &str, media_type: &str, data: &[u8]) -> Result<(), AppendError> {
        let tail = self.end.new_tail(name, media_type, data);
        self.file.write_all(&tail).map_err(|source| {
            AppendError::Write(WriteError::Write {
                path: self.tmp.clone(),
                source,
            })
        })?;
        let rename = |source| AppendError::Rename {
            path: self.path.clone(),
            source,
        };
        // On disk before it has a name: a crash after the rename must not
        // leave an empty recording.
        self.file.sync_all().map_err(rename)?;
        if self.named.is_none() {
            link_unnamed(&self.file, &self.tmp).map_err(rename)?;
        }
        std::fs::rename(&self.tmp, &self.path).map_err(|e| {
            let _ = std::fs::remove_file(&self.tmp);
            rename(e)
        })?;
        // Renamed: nothing is left to remove.
        self.named = None;
        Ok(())
    }
}

impl Drop for PreparedAppend {
    fn drop(&mut self) {
        if let Some(t) = &self.named {
            let _ = std::fs::remove_file(t);
        }
    }
}

/// The end of a complete recording: where its data section ends, its CRC,
/// and its summary as records.
struct End {
    /// Offset of the Data End record (= bytes of data to copy).
    data_end: u64,
    data_crc: u32,
    /// Summary records (opcode, whole record bytes), in file order.
    summary: Vec<(u8, Vec<u8>)>,
    /// Opcodes the summary offsets name, in order.
    offset_groups: Vec<u8>,
}

impl End {
    fn read(f: &File, path: &Path) -> Result<End, AppendError> {
        let bad = |why: &str| AppendError::Incomplete(why.to_string());
        let io = |source| {
            AppendError::Read(ReadError::Io {
                path: path.to_path_buf(),
                source,
            })
        };
        let len = f.metadata().map_err(io)?.len();
        if len < 8 + FOOTER_AND_MAGIC + DATA_END_LEN {
            return Err(bad("too short for a summary"));
        }
        let mut foot = [0u8; FOOTER_AND_MAGIC as usize];
        f.read_exact_at(&mut foot, len - FOOTER_AND_MAGIC)
            .map_err(io)?;
        if foot[29..] != format::MAGIC[..] || foot[0] != op::FOOTER || u64_at(&foot, 1) != 20 {
            return Err(bad("no footer"));
        }
        let summary_start = u64_at(&foot, 9);
        let offsets_start = u64_at(&foot, 17);
        let footer_pos = len - FOOTER_AND_MAGIC;
        if summary_start == 0 || summary_start < 8 + DATA_END_LEN || summary_start > footer_pos {
            return Err(bad("no summary"));
        }
        let summary_end = if offsets_start == 0 {
            footer_pos
        } else {
            offsets_start
        };
        if summary_end < summary_start || summary_end > footer_pos {
            return Err(bad("summary offsets out of the file"));
        }
        let data_end = summary_start - DATA_END_LEN;
        let mut de = [0u8; DATA_END_LEN as usize];
        f.read_exact_at(&mut de, data_end).map_err(io)?;
        if de[0] != op::DATA_END || u64_at(&de, 1) != 4 {
            return Err(bad("no Data End before the summary"));
        }
        let data_crc = u32::from_le_bytes(de[9..13].try_into().expect("4 bytes"));
        let mut bytes = vec![0u8; (footer_pos - summary_start) as usize];
        f.read_exact_at(&mut bytes, summary_start).map_err(io)?;
        let split = (summary_end - summary_start) as usize;
        let summary = records(&bytes[..split]).ok_or_else(|| bad("a damaged summary"))?;
        let offset_groups = records(&bytes[split..])
            .ok_or_else(|| bad("damaged summary offsets"))?
            .into_iter()
            .filter(|(code, r)| *code == op::SUMMARY_OFFSET && r.len() > 9)
            .map(|(_, r)| r[9])
            .collect();
        Ok(End {
            data_end,
            data_crc,
            summary,
            offset_groups,
        })
    }

    /// What follows the copied data: the attachment, Data End, the summary
    /// with its index, the offsets, the footer and the magic.
    fn new_tail(&self, name: &str, media_type: &str, data: &[u8]) -> Vec<u8> {
        // The time of the last message, as the recorder's closing
        // attachments have (0 would read as a start attachment).
        let t = self.message_end_time();
        let attachment = format::attachment(t, name, media_type, data);

        let mut out = Vec::with_capacity(attachment.len() + 4096);
        out.extend_from_slice(&attachment);
        // 0 means "not computed" and stays so; else continue it over the
        // attachment, as if the writer had written it.
        let data_crc = if self.data_crc == 0 {
            0
        } else {
            let mut h = crc32fast::Hasher::new_with_initial_len(self.data_crc, self.data_end);
            h.update(&attachment);
            h.finalize()
        };
        out.extend_from_slice(&record(op::DATA_END, &data_crc.to_le_bytes()));

        let index = format::attachment_index(
            self.data_end,
            attachment.len() as u64,
            t,
            name,
            media_type,
            data.len() as u64,
        );

        let mut summary: Vec<(u8, Vec<u8>)> = Vec::with_capacity(self.summary.len() + 1);
        let mut placed = false;
        let last_index = self
            .summary
            .iter()
            .rposition(|(code, _)| *code == op::ATTACHMENT_INDEX);
        for (i, (code, r)) in self.summary.iter().enumerate() {
            let mut r = r.clone();
            if *code == op::STATISTICS && r.len() >= 9 + 18 {
                // attachment_count: after message_count u64, schema_count
                // u16, channel_count u32.
                let at = 9 + 14;
                let n = u32::from_le_bytes(r[at..at + 4].try_into().expect("4 bytes"));
                r[at..at + 4].copy_from_slice(&(n + 1).to_le_bytes());
            }
            summary.push((*code, r));
            if Some(i) == last_index {
                summary.push((op::ATTACHMENT_INDEX, index.clone()));
                placed = true;
            }
        }
        if !placed {
            summary.push((op::ATTACHMENT_INDEX, index));
        }

        let summary_start = self.data_end + attachment.len() as u64 + DATA_END_LEN;
        let mut tail = Vec::new();
        // Groups: runs of one opcode, each with its offset record when the
        // original had offsets for that opcode (or it is the new index).
        let mut groups: Vec<(u8, u64, u64)> = Vec::new();
        for (code, r) in &summary {
            let at = summary_start + tail.len() as u64;
            match groups.last_mut() {
                Some(g) if g.0 == *code => g.2 += r.len() as u64,
                _ => groups.push((*code, at, r.len() as u64)),
            }
            tail.extend_from_slice(r);
        }
        let with_offsets = !self.offset_groups.is_empty();
        let offsets_start = if with_offsets {
            summary_start + tail.len() as u64
        } else {
            0
        };
        if with_offsets {
            for (code, start, len) in groups {
                if self.offset_groups.contains(&code) || code == op::ATTACHMENT_INDEX {
                    tail.extend_from_slice(&format::summary_offset(code, start, len));
                }
            }
        }
        format::end_summary(&mut tail, summary_start, offsets_start);
        out.extend_from_slice(&tail);
        out
    }

    /// The statistics' `message_end_time`, ns (0 without statistics).
    fn message_end_time(&self) -> u64 {
        self.summary
            .iter()
            .find(|(code, r)| *code == op::STATISTICS && r.len() >= 9 + 42)
            .map_or(0, |(_, r)| u64_at(r, 9 + 34))
    }
}

/// `bytes` as whole records (opcode, the record's bytes); `None` if one
/// runs past the end.
fn records(mut bytes: &[u8]) -> Option<Vec<(u8, Vec<u8>)>> {
    let mut out = Vec::new();
    while !bytes.is_empty() {
        if bytes.len() < 9 {
            return None;
        }
        let len = usize::try_from(u64_at(bytes, 1)).ok()?.checked_add(9)?;
        if len > bytes.len() {
            return None;
        }
        out.push((bytes[0], bytes[..len].to_vec()));
        bytes = &bytes[len..];
    }
    Some(out)
}

/// The copy being written: unnamed (`named` None) or the `.tmp` itself.
struct NewFile {
    file: File,
    named: Option<PathBuf>,
}

impl NewFile {
    fn open(path: &Path, tmp: &Path) -> Result<NewFile, WriteError> {
        use std::os::unix::fs::{OpenOptionsExt, PermissionsExt};
        let dir = match path.parent() {
            Some(d) if !d.as_os_str().is_empty() => d,
            _ => Path::new("."),
        };
        let unnamed = std::fs::OpenOptions::new()
            .read(true)
            .write(true)
            .mode(0o600)
            .custom_flags(libc::O_TMPFILE)
            .open(dir);
        match unnamed {
            Ok(file) => {
                // 0600 whatever the umask, as every file of a run.
                file.set_permissions(std::fs::Permissions::from_mode(0o600))
                    .map_err(|source| WriteError::Create {
                        path: tmp.to_path_buf(),
                        source,
                    })?;
                Ok(NewFile { file, named: None })
            }
            // The filesystem has no O_TMPFILE (EOPNOTSUPP; EISDIR or EINVAL
            // from kernels that do not know the flag): a named copy.
            Err(e)
                if matches!(
                    e.raw_os_error(),
                    Some(libc::EOPNOTSUPP | libc::EISDIR | libc::EINVAL)
                ) =>
            {
                let file = surfvib_shared::private_fs::create_file(tmp).map_err(|source| {
                    WriteError::Create {
                        path: tmp.to_path_buf(),
                        source,
                    }
                })?;
                Ok(NewFile {
                    file,
                    named: Some(tmp.to_path_buf()),
                })
            }
            Err(source) => Err(WriteError::Create {
                path: tmp.to_path_buf(),
                source,
            }),
        }
    }
}

/// Gives the unnamed file `file` the name `tmp` (linkat through
/// /proc/self/fd, which needs no privilege, unlike AT_EMPTY_PATH). A `.tmp`
/// already there is a leftover of an earlier rewrite killed at its very
/// end: it is replaced.
fn link_unnamed(file: &File, tmp: &Path) -> std::io::Result<()> {
    use std::os::fd::AsRawFd;
    use std::os::unix::ffi::OsStrExt;
    let from = std::ffi::CString::new(format!("/proc/self/fd/{}", file.as_raw_fd()))
        .map_err(std::io::Error::other)?;
    let to = std::ffi::CString::new(tmp.as_os_str().as_bytes()).map_err(std::io::Error::other)?;
    let link = || {
        // SAFETY: both paths are NUL-terminated C strings that outlive the call.
        let rc = unsafe {
            libc::linkat(
                libc::AT_FDCWD,
                from.as_ptr(),
                libc::AT_FDCWD,
                to.as_ptr(),
                libc::AT_SYMLINK_FOLLOW,
            )
        };
        if rc == 0 {
            Ok(())
        } else {
            Err(std::io::Error::last_os_error())
        }
    };
    match link() {
        Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {
            std::fs::remove_file(tmp)?;
            link()
        }
        r => r,
    }
}

/// Why an attachment could not be added.
#[derive(Debug, thiserror::Error)]
pub enum AppendError {
    #[error(transparent)]
    Read(#[from] ReadError),
    #[error(transparent)]
    Write(#[from] WriteError),
    /// The recording was not closed cleanly; it is left as it is.
    #[error("the recording is incomplete ({0}); left as it is")]
    Incomplete(String),
    /// The caller asked to stop (a signal) while the copy was written.
    #[error("stopped before the copy was complete; the recording is left as it was")]
    Abandoned,
    #[error("cannot replace {}: {source}", path.display())]
    Rename {
        path: PathBuf,
        source: std::io::Error,
    },
}
