//! The live view: the recording's four channels served over the Foxglove
//! WebSocket protocol (the `foxglove` crate's server, subprotocol
//! `foxglove.sdk.v1`) while the run runs, behind a front door
//! ([`super::live_front`]) that also serves the dashboard page and the
//! Foxglove layout on the same address.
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
use super::live_front::Front;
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
    front: Option<Front>,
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
        // The user's address is the front door's (the page and the
        // layout over HTTP, WebSocket upgrades passed on to this server).
        let server = WebSocketServer::new()
            .name(format!("surfvib {}", env!("CARGO_PKG_VERSION")))
            .context(&ctx)
            .bind("127.0.0.1", 0)
            .message_backlog_size(BACKLOG)
            .start_blocking()
            .map_err(|e| format!("the WebSocket server: {e}"))?;
        let backend = SocketAddr::from(([127, 0, 0, 1], server.port()));
        let front =
            Front::start(listen, backend).map_err(|e| format!("cannot listen there: {e}"))?;
        let addr = front.addr;
        let min_gap_ns = if max_rate_hz > 0.0 {
            (1e9 / max_rate_hz) as u64
        } else {
            0
        };
        Ok(LiveServer {
            server: Some(server),
            front: Some(front),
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
        if let Some(f) = self.front.take() {
            f.stop();
        }
        if let Some(s) = self.server.take() {
            s.stop().wait_blocking();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::Value;
    use surfvib_shared::grade::LOWER_G;
    use surfvib_shared::units::STANDARD_GRAVITY;

    use crate::recording::live_front::{dashboard, LAYOUT};

    fn fields<T: ChannelMessage>() -> (&'static str, Vec<&'static str>) {
        (T::TOPIC, T::FIELDS.iter().map(|f| f.name).collect())
    }

    /// Every plot of the shipped Foxglove layout names a field the live
    /// view and the recording carry, and the RMS plot's title states the
    /// grade table's bands.
    #[test]
    fn the_foxglove_layout_plots_fields_that_exist() {
        let layout: Value = serde_json::from_str(LAYOUT).expect("the layout is JSON");
        let channels = [
            fields::<PlantSample>(),
            fields::<Command>(),
            fields::<GroundTruth>(),
            fields::<Event>(),
        ];
        let panels = layout["configById"].as_object().expect("configById");
        let mut paths = 0;
        for (id, panel) in panels {
            for p in panel["paths"].as_array().expect("paths") {
                let v = p["value"].as_str().expect("a path value");
                let (topic, field) = v.split_once('.').expect("/topic.field");
                let (_, names) = channels
                    .iter()
                    .find(|(t, _)| *t == topic)
                    .unwrap_or_else(|| panic!("{id}: no channel {topic}"));
                assert!(names.contains(&field), "{id}: {topic} has no field {field}");
                paths += 1;
            }
        }
        assert!(paths >= 10, "{paths} paths");
        // Every panel the layout tree shows is configured, and vice versa.
        let tree = layout["layout"].to_string();
        for id in panels.keys() {
            assert!(tree.contains(&format!("\"{id}\"")), "{id} not placed");
        }
        let lower: Vec<String> = LOWER_G[1..].iter().map(|g| format!("{g}")).collect();
        let ms: Vec<String> = LOWER_G[1..]
            .iter()
            .map(|g| format!("{:.1}", g * STANDARD_GRAVITY))
            .collect();
        let title = panels["Plot!rms"]["title"].as_str().unwrap();
        let want = format!(
            "grades 1-7 start at {} g = {} m/s2",
            lower.join(", "),
            ms.join(", ")
        );
        assert!(title.contains(&want), "{title:?} should say {want:?}");
    }

    /// The page's grade bands are the grade table's.
    #[test]
    fn the_dashboard_carries_the_grade_table() {
        let page = dashboard();
        assert!(!page.contains("__"), "a placeholder left in the page");
        assert!(
            page.contains("const GRADES_G = [0, 0.5, 1, 2, 3, 5, 8, 15];"),
            "grades"
        );
        assert_eq!(LOWER_G, [0.0, 0.5, 1.0, 2.0, 3.0, 5.0, 8.0, 15.0]);
    }
}
