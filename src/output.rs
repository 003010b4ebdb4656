//! Writing results: output directories, CSV files, JSON to stdout, progress.

use std::fs;
use std::io::{BufWriter, IsTerminal, Write};
use std::path::{Path, PathBuf};
use surfvib_shared::private_fs;
use surfvib_shared::{err, outln};

use crate::error::CliError;

/// Creates `dir` (mode 0700, like every directory a run creates; files are
/// 0600, see `surfvib_shared::private_fs`) and proves it writable before any
/// work starts, so a bad `--out` costs nothing.
pub fn prepare_dir(dir: &Path) -> Result<PathBuf, CliError> {
    private_fs::create_dir_all(dir).map_err(|e| {
        CliError::usage(format!(
            "--out {}: cannot create the directory: {e}",
            dir.display()
        ))
    })?;
    let probe = dir.join(".surfvib-write-test");
    private_fs::create_file(&probe)
        .and_then(|mut f| f.write_all(b"ok"))
        .map_err(|e| CliError::usage(format!("--out {}: not writable: {e}", dir.display())))?;
    let _ = fs::remove_file(&probe);
    Ok(dir.to_path_buf())
}

/// Writes a CSV file from a header and rows produced by `rows`.
pub fn write_csv(
    path: &Path,
    header: &str,
    rows: impl FnOnce(&mut dyn Write) -> std::io::Result<()>,
) -> Result<(), CliError> {
    let fail = |e: std::io::Error| CliError::failed(format!("writing {}: {e}", path.display()));
    let file = private_fs::create_file(path).map_err(fail)?;
    let mut w = BufWriter::new(file);
    writeln!(w, "{header}").map_err(fail)?;
    rows(&mut w).map_err(fail)?;
    w.flush().map_err(fail)
}

/// Writes a documentation page (e.g. `validate --markdown docs/validation.md`):
/// a file meant to be shared, so it keeps the usual umask mode, unlike the
/// run outputs.
pub fn write_doc(path: &Path, text: &str) -> Result<(), CliError> {
    fs::write(path, text).map_err(|e| CliError::failed(format!("writing {}: {e}", path.display())))
}

/// Writes text to a file (mode 0600).
pub fn write_text(path: &Path, text: &str) -> Result<(), CliError> {
    private_fs::write(path, text)
        .map_err(|e| CliError::failed(format!("writing {}: {e}", path.display())))
}

/// Prints a JSON value to stdout.
pub fn print_json<T: serde::Serialize + ?Sized>(v: &T) {
    outln!(
        "{}",
        serde_json::to_string_pretty(v).expect("JSON values serialize")
    );
}

/// A progress line on stderr, shown only when stderr is a terminal.
pub struct Progress {
    enabled: bool,
    label: String,
    total: f64,
}

impl Progress {
    pub fn new(label: &str, total: f64) -> Progress {
        Progress {
            enabled: std::io::stderr().is_terminal(),
            label: label.to_string(),
            total,
        }
    }

    pub fn update(&mut self, done: f64) {
        if self.enabled {
            let pct = 100.0 * done / self.total.max(1e-300);
            err!(
                "\r{}: {done:8.2} / {:.2} s ({pct:3.0}%)",
                self.label,
                self.total
            );
        }
    }

    pub fn finish(&mut self) {
        if self.enabled {
            err!("\r\x1b[2K");
        }
    }
}
