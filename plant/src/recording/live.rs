//! The live view: the recording's four channels served over the Foxglove
//! WebSocket protocol (the `foxglove` crate's server, subprotocol
//! `foxglove.sdk.v1`) while the run runs.
//!
//! Same topics, same fields and the same log times (simulated time, ns) as
//! `recording.mcap`; the payloads are JSON with the JSON Schemas of the same
//! field tables (the recording keeps CDR for its size; a viewer, and the
//! dashboard page, read JSON as it is). Field paths such as
//! `/plant/sample.wob_n` are therefore the same in a live view and in a
//! recording, and one Foxglove layout serves both.
//!
//! Decimation: samples and ground truth, one per plant tick (1 to 10 kHz),
//! are sent at most `max_rate_hz` times per wall-clock second each (the
//! newest one when its turn comes: in lockstep, where simulated time runs
//! a hundred times faster, the viewer sees the run at that rate, sparser in
//! simulated time); commands (10 per simulated second) and events go out
//! all. `max_rate_hz` 0 sends everything.
//!
//! Nothing here waits for a viewer. It runs on the recorder's I/O thread,
//! never the tick thread; each viewer has a queue of its own in the
//! server (`message_backlog_size` messages) from which the oldest are
//! dropped when it falls behind, so a slow or dead viewer loses its own
//! messages and nothing else.

use std::net::SocketAddr;
use std::sync::Arc;
use std::time::Instant;

use foxglove::{
    Context, PartialMetadata, RawChannel, Schema, WebSocketServer, WebSocketServerHandle,
};
use surfvib_shared::wire::{Command, GroundTruth, PlantSample};

use super::channels::ChannelMessage;
use super::event::Event;
use super::sim_ns;
use crate::rt::recorder::Record;

/// Default bound on samples (and ground-truth messages) per wall second.
pub const DEFAULT_MAX_RATE_HZ: f64 = 50.0;

/// Messages a viewer's queue holds before its oldest are dropped.
pub const BACKLOG: usize = 1024;

/// What the live view sent.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct LiveCounts {
    /// Messages handed to the server per channel: samples, commands,
    /// ground truth, events.
    pub sent: [u64; 4],
    /// Samples and ground-truth messages left out by the rate bound.
    pub decimated: u64,
}

/// A running live server.
pub struct LiveServer {
    server: Option<WebSocketServerHandle>,
    /// The channels' context: the server and the channels hold it weakly.
    _context: Arc<Context>,
    addr: SocketAddr,
    channels: [Arc<RawChannel>; 4],
    buf: Vec<u8>,
    /// Simulated time of the latest sample, ground truth or event, ns: a
    /// command's log time, as in the recording.
    now_ns: u64,
    min_gap_ns: u64,
    started: Instant,
    /// Wall time (since `started`) of the last sample and truth sent, ns.
    last_sent_ns: [Option<u64>; 2],
    pub counts: LiveCounts,
}

fn channel<T: ChannelMessage>(ctx: &Arc<Context>) -> Result<Arc<RawChannel>, String> {
    foxglove::ChannelBuilder::new(T::TOPIC)
        .context(ctx)
        .message_encoding("json")
        .schema(Schema::new(
            T::SCHEMA_NAME,
            "jsonschema",
            T::json_schema().into_bytes(),
        ))
        .build_raw()
        .map_err(|e| format!("live view: channel {}: {e}", T::TOPIC))
}

impl LiveServer {
    /// Listens on `listen` (port 0: one the OS picks; [`LiveServer::addr`]
    /// says which) with the four channels advertised.
    pub fn start(listen: SocketAddr, max_rate_hz: f64) -> Result<LiveServer, String> {
        let ctx = Context::new();
        let channels = [
            channel::<PlantSample>(&ctx)?,
            channel::<Command>(&ctx)?,
            channel::<GroundTruth>(&ctx)?,
            channel::<Event>(&ctx)?,
        ];
        let server = WebSocketServer::new()
            .name(format!("surfvib {}", env!("CARGO_PKG_VERSION")))
            .context(&ctx)
            .bind(listen.ip().to_string(), listen.port())
            .message_backlog_size(BACKLOG)
            .start_blocking()
            .map_err(|e| format!("cannot listen on {listen}: {e}"))?;
        let addr = SocketAddr::new(listen.ip(), server.port());
        let min_gap_ns = if max_rate_hz > 0.0 {
            (1e9 / max_rate_hz) as u64
        } else {
            0
        };
        Ok(LiveServer {
            server: Some(server),
            _context: ctx,
            addr,
            channels,
            buf: Vec::with_capacity(1024),
            now_ns: 0,
            min_gap_ns,
            started: Instant::now(),
            last_sent_ns: [None; 2],
            counts: LiveCounts::default(),
        })
    }

    /// The address viewers connect to.
    pub fn addr(&self) -> SocketAddr {
        self.addr
    }

    /// Offers one record to the viewers (decimated, see the module doc).
    pub fn publish(&mut self, r: &Record) {
        let (index, t) = match r {
            Record::Sample(s) => (0, sim_ns(s.sim_time_s)),
            Record::Command(_) => (1, self.now_ns),
            Record::Truth(g) => (2, sim_ns(g.sim_time_s)),
            Record::Event(e) => (3, sim_ns(e.sim_time_s)),
        };
        self.now_ns = self.now_ns.max(t);
        if let Some(slot) = match index {
            0 => Some(0),
            2 => Some(1),
            _ => None,
        } {
            let wall = self.started.elapsed().as_nanos() as u64;
            if let Some(last) = self.last_sent_ns[slot] {
                if wall.saturating_sub(last) < self.min_gap_ns {
                    self.counts.decimated += 1;
                    return;
                }
            }
            self.last_sent_ns[slot] = Some(wall);
        }
        let ch = &self.channels[index];
        // Encoding costs only when someone listens.
        if !ch.has_sinks() {
            return;
        }
        self.buf.clear();
        match r {
            Record::Sample(s) => s.write_json(&mut self.buf),
            Record::Command(c) => c.write_json(&mut self.buf),
            Record::Truth(g) => g.write_json(&mut self.buf),
            Record::Event(e) => e.write_json(&mut self.buf),
        }
        ch.log_with_meta(&self.buf, PartialMetadata::with_log_time(t));
        self.counts.sent[index] += 1;
    }

    /// Disconnects the viewers and stops listening.
    pub fn stop(mut self) {
        if let Some(s) = self.server.take() {
            s.stop().wait_blocking();
        }
    }
}
