//! The Modbus TCP server: tokio-modbus on a thread of its own, one
//! service per connection, every request answered by the shared [`Bank`].
//! The controller's sample loop and the server meet only at the bank's
//! mutex, held for a copy of a few registers on either side.

use std::future::{ready, Ready};
use std::net::SocketAddr;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;

use tokio::net::TcpListener;
use tokio_modbus::server::tcp::{accept_tcp_connection, Server};
use tokio_modbus::server::Service;
use tokio_modbus::{ExceptionCode, Request, Response};

use super::map::Bank;

/// The bank as the server's connections and the controller share it.
pub type SharedBank = Arc<Mutex<Bank>>;

/// Locks the bank; a connection task that panicked while holding it left
/// registers that are still whole words, so the poison is ignored.
pub fn lock(bank: &SharedBank) -> std::sync::MutexGuard<'_, Bank> {
    bank.lock().unwrap_or_else(|p| p.into_inner())
}

/// One connection's service.
struct Connection {
    id: u64,
    bank: SharedBank,
    /// Monotonic time of the last accepted setpoint write, ns (for the
    /// write-to-command latency).
    last_write_ns: Arc<AtomicU64>,
}

impl Service for Connection {
    type Request = Request<'static>;
    type Response = Response;
    type Exception = ExceptionCode;
    type Future = Ready<Result<Response, ExceptionCode>>;

    fn call(&self, req: Self::Request) -> Self::Future {
        let mut bank = lock(&self.bank);
        let version = bank.written().setpoint_version;
        let answer = bank.handle(self.id, &req);
        if bank.written().setpoint_version != version {
            self.last_write_ns
                .store(crate::ipc::monotonic_ns(), Ordering::Release);
        }
        ready(answer)
    }
}

impl Drop for Connection {
    fn drop(&mut self) {
        lock(&self.bank).disconnected(self.id);
    }
}

/// A running server.
pub struct Running {
    pub addr: SocketAddr,
    pub last_write_ns: Arc<AtomicU64>,
    stop: Option<tokio::sync::oneshot::Sender<()>>,
    thread: Option<JoinHandle<()>>,
}

impl Running {
    /// Stops accepting and closes every connection.
    pub fn stop(mut self) {
        self.shutdown();
    }

    fn shutdown(&mut self) {
        if let Some(s) = self.stop.take() {
            let _ = s.send(());
        }
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

impl Drop for Running {
    fn drop(&mut self) {
        self.shutdown();
    }
}

/// Binds `listen` and serves the bank on a thread of its own; a bind that
/// fails is an error here, before the controller connects to the plant.
pub fn start(listen: SocketAddr, bank: SharedBank) -> std::io::Result<Running> {
    let rt = tokio::runtime::Builder::new_current_thread()
        .enable_io()
        .build()?;
    let std_listener = std::net::TcpListener::bind(listen)?;
    std_listener.set_nonblocking(true)?;
    let addr = std_listener.local_addr()?;
    let (stop_tx, stop_rx) = tokio::sync::oneshot::channel::<()>();
    let last_write_ns = Arc::new(AtomicU64::new(0));
    let writes = last_write_ns.clone();
    let thread = std::thread::Builder::new()
        .name("modbus".into())
        .spawn(move || {
            rt.block_on(async move {
                let listener = match TcpListener::from_std(std_listener) {
                    Ok(l) => l,
                    Err(e) => {
                        surfvib_shared::errln!("surfvib-controller: modbus: {e}");
                        return;
                    }
                };
                let next = AtomicU64::new(1);
                let new_service = |_peer: SocketAddr| {
                    Ok(Some(Connection {
                        id: next.fetch_add(1, Ordering::Relaxed),
                        bank: bank.clone(),
                        last_write_ns: writes.clone(),
                    }))
                };
                let on_connected = |stream, peer| {
                    let accepted = accept_tcp_connection(stream, peer, &new_service);
                    async move { accepted }
                };
                let server = Server::new(listener);
                // A client that breaks its connection ends only its own task.
                let _ = server
                    .serve_until(&on_connected, |_e| {}, async move {
                        let _ = stop_rx.await;
                    })
                    .await;
            });
        })?;
    Ok(Running {
        addr,
        last_write_ns,
        stop: Some(stop_tx),
        thread: Some(thread),
    })
}
