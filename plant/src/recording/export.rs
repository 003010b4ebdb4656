//! [`export_csv`]: the channels of a recording as CSV files (for
//! `surfvib export RECORDING --csv DIR`).

use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use surfvib_shared::private_fs;
use surfvib_shared::wire::{Command, GroundTruth, PlantSample};

use super::channels::ChannelMessage;
use super::event::Event;
use super::reader::{read_recording, ReadError, Recording};
use crate::rt::recorder::Record;

/// Exporting a recording failed.
#[derive(Debug, thiserror::Error)]
pub enum ExportError {
    /// The recording could not be read.
    #[error(transparent)]
    Read(#[from] ReadError),
    /// A CSV file (or the directory) could not be written.
    #[error("cannot write {}: {source}", path.display())]
    Write {
        path: PathBuf,
        source: std::io::Error,
    },
}

/// Reads the recording at `mcap_path` (a truncated one too: what it
/// recovers) and writes `samples.csv`, `commands.csv`, `ground_truth.csv`
/// and `events.csv` into `out_dir` (created if missing). Each has a header
/// line, then one row per message in file order: `log_time_ns`, then the
/// fields as in `surfvib_shared::wire` (`section_rms_max_m_s2` as three
/// columns `_0`, `_1`, `_2`). Returns the paths written.
pub fn export_csv(mcap_path: &Path, out_dir: &Path) -> Result<Vec<PathBuf>, ExportError> {
    let rec = read_recording(mcap_path)?;
    export_recording_csv(&rec, out_dir)
}

/// [`export_csv`] of a recording already read.
pub fn export_recording_csv(rec: &Recording, out_dir: &Path) -> Result<Vec<PathBuf>, ExportError> {
    surfvib_shared::private_fs::create_dir_all(out_dir).map_err(|source| ExportError::Write {
        path: out_dir.to_path_buf(),
        source,
    })?;
    Ok(vec![
        write_channel::<PlantSample>(rec, out_dir, |r| match r {
            Record::Sample(s) => Some(s),
            _ => None,
        })?,
        write_channel::<Command>(rec, out_dir, |r| match r {
            Record::Command(c) => Some(c),
            _ => None,
        })?,
        write_channel::<GroundTruth>(rec, out_dir, |r| match r {
            Record::Truth(g) => Some(g),
            _ => None,
        })?,
        write_channel::<Event>(rec, out_dir, |r| match r {
            Record::Event(e) => Some(e),
            _ => None,
        })?,
    ])
}

fn write_channel<T: ChannelMessage>(
    rec: &Recording,
    dir: &Path,
    pick: impl Fn(&Record) -> Option<&T>,
) -> Result<PathBuf, ExportError> {
    let path = dir.join(T::CSV_FILE);
    let write = || -> std::io::Result<()> {
        let mut w = BufWriter::with_capacity(1 << 16, private_fs::create_file(&path)?);
        writeln!(w, "{}", T::csv_header())?;
        let mut line = String::with_capacity(512);
        for m in &rec.messages {
            if let Some(v) = pick(&m.record) {
                line.clear();
                line.push_str(&m.log_time_ns.to_string());
                line.push(',');
                v.write_csv(&mut line);
                line.push('\n');
                w.write_all(line.as_bytes())?;
            }
        }
        w.flush()
    };
    write().map_err(|source| ExportError::Write {
        path: path.clone(),
        source,
    })?;
    Ok(path)
}
