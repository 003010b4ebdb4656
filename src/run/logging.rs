//! The launcher's stderr: log lines through `tracing` (children's lines
//! carry a `[plant]` / `[controller]` prefix) and, on a terminal, one live
//! status line below them.
//!
//! Both write to stderr. A log line first erases the status line (carriage
//! return + "erase line"), so the status never garbles a log line; the next
//! status refresh (a few times a second) draws it again.

use std::io::{IsTerminal, Write};
use std::sync::atomic::{AtomicBool, Ordering};

/// Whether a status line may be on screen (set once stderr is known to be a
/// terminal and the run has started drawing).
static STATUS_SHOWN: AtomicBool = AtomicBool::new(false);

const ERASE_LINE: &str = "\r\x1b[2K";

/// Installs the `tracing` subscriber for `surfvib run` (level from
/// `RUST_LOG`, default info). A second call is a no-op.
pub fn init() {
    let filter = tracing_subscriber::EnvFilter::try_from_default_env()
        .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("info"));
    let _ = tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(|| EventWriter { erased: false })
        .without_time()
        .with_target(false)
        .with_ansi(std::io::stderr().is_terminal())
        .try_init();
}

/// One log event's writer: erases the status line before the first byte.
struct EventWriter {
    erased: bool,
}

impl Write for EventWriter {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        let mut err = std::io::stderr().lock();
        if !self.erased {
            self.erased = true;
            if STATUS_SHOWN.swap(false, Ordering::Relaxed) {
                err.write_all(ERASE_LINE.as_bytes())?;
            }
        }
        err.write(buf)
    }

    fn flush(&mut self) -> std::io::Result<()> {
        std::io::stderr().flush()
    }
}

/// The live status line, drawn only when stderr is a terminal.
pub struct StatusLine {
    enabled: bool,
}

impl StatusLine {
    pub fn new() -> StatusLine {
        StatusLine {
            enabled: std::io::stderr().is_terminal(),
        }
    }

    pub fn enabled(&self) -> bool {
        self.enabled
    }

    /// Replaces the status line with `text` (cut to the terminal's usual width).
    pub fn draw(&self, text: &str) {
        if !self.enabled {
            return;
        }
        let text: String = text.chars().take(119).collect();
        let mut err = std::io::stderr().lock();
        let _ = write!(err, "{ERASE_LINE}{text}");
        let _ = err.flush();
        STATUS_SHOWN.store(true, Ordering::Relaxed);
    }

    /// Removes the status line.
    pub fn clear(&self) {
        if self.enabled && STATUS_SHOWN.swap(false, Ordering::Relaxed) {
            let mut err = std::io::stderr().lock();
            let _ = write!(err, "{ERASE_LINE}");
            let _ = err.flush();
        }
    }
}
