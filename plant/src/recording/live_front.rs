//! The live view's front door: one address for both a browser and
//! Foxglove. A plain HTTP request gets the dashboard page (`/`) or the
//! Foxglove layout (`/layout.json`), both embedded in the binary; a
//! WebSocket upgrade is passed through, bytes as they are, to the
//! `foxglove` server on a private loopback port (that server answers
//! WebSocket upgrades only).
//!
//! One thread accepts; each connection gets a thread (two for a passed-
//! through one, a direction each). A viewer that stops reading blocks only
//! its own copying thread; the server behind then drops that viewer's
//! oldest messages, as it would for a direct connection.

use std::io::{self, Read, Write};
use std::net::{Shutdown, SocketAddr, TcpListener, TcpStream};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::Duration;

use surfvib_shared::grade::LOWER_G;
use surfvib_shared::wire::{FLAG_DOWNHOLE_RMS_VALID, FLAG_WATCHDOG, FLAG_WOB_VALID};

/// The dashboard page; `__GRADES_G__` becomes the grade table's lower
/// bounds and `__FLAG_*__` the sample's flag bits, so the page reads the
/// run with the constants every report uses.
const DASHBOARD: &str = include_str!("dashboard.html");
/// The Foxglove layout shipped in docs/foxglove/.
pub(crate) const LAYOUT: &str = include_str!("../../../docs/foxglove/surfvib-layout.json");

/// Longest request head read before giving up on a connection.
const MAX_HEAD: usize = 16 * 1024;

/// The page as served.
pub(crate) fn dashboard() -> String {
    let grades: Vec<String> = LOWER_G.iter().map(|g| format!("{g}")).collect();
    DASHBOARD
        .replace("__GRADES_G__", &format!("[{}]", grades.join(", ")))
        .replace("__FLAG_WATCHDOG__", &FLAG_WATCHDOG.to_string())
        .replace("__FLAG_WOB_VALID__", &FLAG_WOB_VALID.to_string())
        .replace(
            "__FLAG_DOWNHOLE_RMS_VALID__",
            &FLAG_DOWNHOLE_RMS_VALID.to_string(),
        )
}

/// A running front door.
pub(crate) struct Front {
    pub addr: SocketAddr,
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<()>>,
}

impl Front {
    /// Listens on `listen`, passing WebSocket upgrades to `backend`.
    pub fn start(listen: SocketAddr, backend: SocketAddr) -> io::Result<Front> {
        let listener = TcpListener::bind(listen)?;
        let addr = listener.local_addr()?;
        listener.set_nonblocking(true)?;
        let stop = Arc::new(AtomicBool::new(false));
        let stopping = stop.clone();
        let thread = std::thread::Builder::new()
            .name("surfvib-live".into())
            .spawn(move || {
                while !stopping.load(Ordering::Relaxed) {
                    match listener.accept() {
                        Ok((s, _)) => {
                            let _ = std::thread::Builder::new()
                                .name("surfvib-viewer".into())
                                .spawn(move || serve(s, backend));
                        }
                        Err(e) if e.kind() == io::ErrorKind::WouldBlock => {
                            std::thread::sleep(Duration::from_millis(20));
                        }
                        Err(_) => std::thread::sleep(Duration::from_millis(20)),
                    }
                }
            })?;
        Ok(Front {
            addr,
            stop,
            thread: Some(thread),
        })
    }

    /// Stops accepting (connections passed through end when the server
    /// behind closes them).
    pub fn stop(mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

/// The request head (up to the blank line) and whatever came after it.
fn read_head(s: &mut TcpStream) -> io::Result<Vec<u8>> {
    let mut buf = Vec::with_capacity(1024);
    let mut chunk = [0u8; 2048];
    loop {
        let n = s.read(&mut chunk)?;
        if n == 0 {
            return Err(io::ErrorKind::UnexpectedEof.into());
        }
        buf.extend_from_slice(&chunk[..n]);
        if buf.windows(4).any(|w| w == b"\r\n\r\n") {
            return Ok(buf);
        }
        if buf.len() > MAX_HEAD {
            return Err(io::ErrorKind::InvalidData.into());
        }
    }
}

fn serve(mut s: TcpStream, backend: SocketAddr) {
    let _ = s.set_nonblocking(false);
    let _ = s.set_read_timeout(Some(Duration::from_secs(10)));
    let Ok(head) = read_head(&mut s) else {
        return;
    };
    let text = String::from_utf8_lossy(&head).to_ascii_lowercase();
    if text
        .lines()
        .any(|l| l.starts_with("upgrade:") && l.contains("websocket"))
    {
        let _ = s.set_read_timeout(None);
        let _ = pass_through(s, &head, backend);
        return;
    }
    let path = text.split_whitespace().nth(1).unwrap_or("/").to_string();
    let (status, kind, body) = match path.split('?').next().unwrap_or("/") {
        "/" | "/index.html" => ("200 OK", "text/html; charset=utf-8", dashboard()),
        "/layout.json" => ("200 OK", "application/json", LAYOUT.to_string()),
        _ => (
            "404 Not Found",
            "text/plain; charset=utf-8",
            "not here: / is the dashboard, /layout.json the Foxglove layout; Foxglove connects with a WebSocket to this address\n".to_string(),
        ),
    };
    let _ = write!(
        s,
        "HTTP/1.1 {status}\r\nContent-Type: {kind}\r\nContent-Length: {}\r\nCache-Control: no-store\r\nConnection: close\r\n\r\n{body}",
        body.len()
    );
    let _ = s.flush();
    let _ = s.shutdown(Shutdown::Both);
}

/// Copies both ways between the viewer and the server behind, starting
/// with the request head already read.
fn pass_through(viewer: TcpStream, head: &[u8], backend: SocketAddr) -> io::Result<()> {
    let mut server = TcpStream::connect(backend)?;
    let _ = server.set_nodelay(true);
    let _ = viewer.set_nodelay(true);
    server.write_all(head)?;
    let (mut v_read, mut s_write) = (viewer.try_clone()?, server.try_clone()?);
    let up = std::thread::Builder::new()
        .name("surfvib-viewer-up".into())
        .spawn(move || {
            let _ = io::copy(&mut v_read, &mut s_write);
            let _ = s_write.shutdown(Shutdown::Write);
        })?;
    let (mut s_read, mut v_write) = (server, viewer);
    let _ = io::copy(&mut s_read, &mut v_write);
    let _ = v_write.shutdown(Shutdown::Both);
    let _ = s_read.shutdown(Shutdown::Both);
    let _ = up.join();
    Ok(())
}
