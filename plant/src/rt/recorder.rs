//! The recorder thread: everything the tick loop publishes also goes into a
//! bounded crossbeam queue that the real-time tick loop never waits on (a
//! full queue drops the record and counts it; in lockstep, where there is no
//! deadline to keep, the tick waits for room instead, so a lockstep
//! recording is complete however fast the plant runs); a named I/O thread drains it into
//! `recording.mcap` (see [`crate::recording`]), deriving the events it can
//! see in the stream on the way.
//!
//! A write error stops writing (and is reported) but the queue keeps being
//! drained, so a full disk never stalls the plant; with
//! [`Options::stop_on_error`] it also raises the plant's stop flag, so the
//! run ends cleanly at once instead of running on unrecorded.
//!
//! Fault injection (tests, `docs/reliability.md`): [`Options::write_delay`]
//! sleeps before each record is written, a disk slower than the plant on
//! purpose, and [`Options::queue_capacity`] shrinks the queue so that a
//! short run fills it. The plant binary sets them from the environment
//! variables `SURFVIB_FAULT_RECORD_DELAY_US` and
//! `SURFVIB_FAULT_RECORD_QUEUE`; nothing else does. Chunks reach the file
//! every half second of simulated time and after a second without records,
//! so a SIGKILL loses about the last half second.
//!
//! The I/O thread polls the queue ([`POLL`]) instead of blocking on it: a
//! receiver blocked in the queue makes every `try_send` wake it (a futex
//! call, about 6 us of a real-time tick on a 2-core VM, `surfvib bench
//! tick`), while a polled queue costs the tick an atomic or two per record
//! and the I/O thread drains each batch at once.
//!
//! ```no_run
//! # use surfvib_plant::rt::recorder::{self, Record};
//! # use surfvib_plant::recording::RunMeta;
//! let meta = RunMeta { version: "0.1.0".into(), ..RunMeta::default() };
//! let (mut sink, mut recorder) = recorder::start_with(Some("out".as_ref()), &meta).unwrap();
//! // ... the tick thread pushes records, then drops the sink ...
//! # sink.push(Record::Sample(Default::default()));
//! drop(sink);
//! let counts = recorder.drained(); // all records are written
//! let report = recorder.finish(Some(format!("{{\"samples\": {}}}", counts.samples)));
//! ```

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};
use surfvib_shared::errln;

use crossbeam_channel::{bounded, Receiver, Sender, TryRecvError, TrySendError};
use surfvib_shared::wire::{Command, GroundTruth, PlantSample, PROTOCOL_VERSION};

use crate::recording::{
    write_series, EventDeriver, LiveCounts, LiveServer, McapRecorder, RunMeta, RunSeries,
    WriteError, FILE_NAME,
};
pub use crate::recording::{Event, EventKind};

/// Queue capacity: several seconds of 1 kHz records, so a slow disk is
/// absorbed without drops.
pub const QUEUE_CAPACITY: usize = 1 << 16;

/// Queue capacity in lockstep, where a full queue makes the tick wait
/// instead of dropping: a few [`POLL`]s of the fastest plant (two records
/// per tick every 3 us or so). The real-time queue's 13 MB (a record is
/// about 200 bytes) would all be faulted in at start (mlockall) for
/// nothing: 12% of the plant process's start-up.
pub const LOCKSTEP_QUEUE_CAPACITY: usize = 1 << 13;

/// With no record for this long, the open chunk is flushed to the file.
pub const IDLE_FLUSH: Duration = Duration::from_secs(1);

/// How long the I/O thread sleeps when it finds the queue empty: at the
/// fastest lockstep about 1500 records arrive meanwhile, a fifth of
/// [`LOCKSTEP_QUEUE_CAPACITY`].
pub const POLL: Duration = Duration::from_millis(2);

/// How the recorder thread runs (see the module doc for the fault knobs).
#[derive(Debug, Clone)]
pub struct Options {
    /// Records the queue holds ([`QUEUE_CAPACITY`] normally).
    pub queue_capacity: usize,
    /// Fault injection: sleep this long before writing each record.
    pub write_delay: Duration,
    /// Raised on the first write error (the plant's stop flag).
    pub stop_on_error: Option<&'static AtomicBool>,
    /// Gather the run pictures' series from the records written and, at a
    /// clean close, write them beside the recording
    /// ([`crate::recording::SERIES_FILE`]) for this instance id.
    pub series_of: Option<String>,
}

impl Default for Options {
    fn default() -> Self {
        Options {
            queue_capacity: QUEUE_CAPACITY,
            write_delay: Duration::ZERO,
            stop_on_error: None,
            series_of: None,
        }
    }
}

/// One record (plain `Copy` data: sending it allocates nothing).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Record {
    Sample(PlantSample),
    Command(Command),
    Truth(GroundTruth),
    /// An event only the tick loop knows about (see
    /// [`EventKind::is_derived`]: the derived ones the recorder adds).
    Event(Event),
}

/// The tick loop's end of the queue.
pub struct RecordSink {
    tx: Sender<Record>,
    /// Records dropped because the queue was full (or the I/O thread gone).
    pub dropped: u64,
    /// Wait for room instead of dropping ([`RecordSink::wait_when_full`]).
    wait_when_full: bool,
}

impl RecordSink {
    /// Queues a record: without ever blocking (a full queue drops it and
    /// counts it), or, after [`RecordSink::wait_when_full`], waiting for
    /// room. Only a gone I/O thread then drops records.
    #[inline]
    pub fn push(&mut self, r: Record) {
        let sent = if self.wait_when_full {
            self.tx.send(r).is_ok()
        } else {
            match self.tx.try_send(r) {
                Ok(()) => true,
                Err(TrySendError::Full(_)) | Err(TrySendError::Disconnected(_)) => false,
            }
        };
        if !sent {
            self.dropped += 1;
        }
    }

    /// Lockstep: a full queue makes [`RecordSink::push`] wait for the I/O
    /// thread. The plant keeps no deadline there and, stepping at the
    /// kernel's speed after a dead controller, produces records faster than
    /// JSON and zstd write them (25 samples were lost at tick 110507 of
    /// `a_dead_controller_in_lockstep_costs_three_timeouts_not_one_per_boundary`
    /// on a 2-core VM). The I/O thread drains even after a write error, so
    /// this never stalls the plant for good.
    pub fn wait_when_full(&mut self) {
        self.wait_when_full = true;
    }
}

/// What the recorder did.
#[derive(Debug, Clone, Default)]
pub struct RecorderReport {
    pub samples: u64,
    pub commands: u64,
    pub truths: u64,
    /// Events: sent by the tick loop plus derived.
    pub events: u64,
    /// The first write error, if any.
    pub error: Option<String>,
    /// The recording (`recording.mcap`), if one was written.
    pub files: Vec<PathBuf>,
    /// What the live view sent, if one ran.
    pub live: Option<LiveCounts>,
}

/// Starts the recorder thread writing `dir/recording.mcap` (or only
/// draining, if `None`), with no config and no plant report in the file;
/// the file is closed as soon as the sink is dropped and the queue drained.
/// See [`start_with`] for the full recording.
pub fn start(dir: Option<&Path>) -> std::io::Result<(RecordSink, JoinHandle<RecorderReport>)> {
    let meta = RunMeta {
        version: env!("CARGO_PKG_VERSION").to_string(),
        ..RunMeta::default()
    };
    let (sink, parts) =
        spawn(dir, &meta, Options::default(), None).map_err(std::io::Error::other)?;
    // Dropping the closing sender: the thread closes the file right after
    // draining.
    Ok((sink, parts.handle))
}

/// Starts the recorder thread writing `dir/recording.mcap` with `meta`
/// (version, resolved config, ...), or only draining if `dir` is `None`.
/// Close it with [`Recorder::drained`] then [`Recorder::finish`] (or drop
/// it: the file is then closed without a plant report).
pub fn start_with(
    dir: Option<&Path>,
    meta: &RunMeta,
) -> Result<(RecordSink, Recorder), WriteError> {
    start_with_options(dir, meta, Options::default())
}

/// [`start_with`] with [`Options`].
pub fn start_with_options(
    dir: Option<&Path>,
    meta: &RunMeta,
    options: Options,
) -> Result<(RecordSink, Recorder), WriteError> {
    start_with_live(dir, meta, options, None)
}

/// [`start_with_options`] that also offers every record to a live view
/// (on the I/O thread: the tick loop never sees it).
pub fn start_with_live(
    dir: Option<&Path>,
    meta: &RunMeta,
    options: Options,
    live: Option<LiveServer>,
) -> Result<(RecordSink, Recorder), WriteError> {
    let (sink, parts) = spawn(dir, meta, options, live)?;
    Ok((
        sink,
        Recorder {
            handle: Some(parts.handle),
            drained_rx: parts.drained_rx,
            closing_tx: Some(parts.closing_tx),
            drained: None,
        },
    ))
}

struct Parts {
    handle: JoinHandle<RecorderReport>,
    drained_rx: Receiver<RecorderReport>,
    closing_tx: Sender<Option<String>>,
}

fn spawn(
    dir: Option<&Path>,
    meta: &RunMeta,
    options: Options,
    live: Option<LiveServer>,
) -> Result<(RecordSink, Parts), WriteError> {
    let (tx, rx) = bounded(options.queue_capacity.max(1));
    let out = match dir {
        Some(d) => Some(McapRecorder::create(&d.join(FILE_NAME), meta)?),
        None => None,
    };
    let (drained_tx, drained_rx) = bounded(1);
    let (closing_tx, closing_rx) = bounded(1);
    let handle = std::thread::Builder::new()
        .name("surfvib-recorder".into())
        .stack_size(super::os::THREAD_STACK_BYTES)
        .spawn(move || {
            super::os::batch_priority();
            drain(rx, out, live, drained_tx, closing_rx, options)
        })
        .map_err(|source| WriteError::Create {
            path: PathBuf::from("(recorder thread)"),
            source,
        })?;
    Ok((
        RecordSink {
            tx,
            dropped: 0,
            wait_when_full: false,
        },
        Parts {
            handle,
            drained_rx,
            closing_tx,
        },
    ))
}

/// The owner's end of the recorder thread.
pub struct Recorder {
    handle: Option<JoinHandle<RecorderReport>>,
    drained_rx: Receiver<RecorderReport>,
    closing_tx: Option<Sender<Option<String>>>,
    drained: Option<RecorderReport>,
}

impl Recorder {
    /// Waits until the sink is dropped and every queued record is written;
    /// returns the counts so far. The file is still open.
    pub fn drained(&mut self) -> RecorderReport {
        if self.drained.is_none() {
            // The thread polls an empty queue with a timed park. Callers
            // drop the sink first, so woken now it finds the queue
            // disconnected at once instead of after its poll.
            if let Some(h) = &self.handle {
                h.thread().unpark();
            }
            self.drained = Some(self.drained_rx.recv().unwrap_or_else(|_| RecorderReport {
                error: Some("the recorder thread ended early".into()),
                ..RecorderReport::default()
            }));
        }
        self.drained.clone().unwrap_or_default()
    }

    /// Attaches `plant_report_json` (as `plant-report.json`), closes the
    /// file and returns the final report. Waits for the sink to be dropped
    /// first.
    pub fn finish(mut self, plant_report_json: Option<String>) -> RecorderReport {
        if let Some(tx) = self.closing_tx.take() {
            let _ = tx.send(plant_report_json);
        }
        self.join()
    }

    fn join(&mut self) -> RecorderReport {
        self.closing_tx = None;
        match self.handle.take().map(JoinHandle::join) {
            Some(Ok(report)) => report,
            Some(Err(_)) => RecorderReport {
                error: Some("the recorder thread panicked".into()),
                ..self.drained.clone().unwrap_or_default()
            },
            None => self.drained.clone().unwrap_or_default(),
        }
    }
}

impl Drop for Recorder {
    /// Closes the file (without a plant report) so that it is complete even
    /// when the owner gives up early.
    fn drop(&mut self) {
        if self.handle.is_some() {
            let _ = self.join();
        }
    }
}

fn drain(
    rx: Receiver<Record>,
    mut out: Option<McapRecorder>,
    mut live: Option<LiveServer>,
    drained_tx: Sender<RecorderReport>,
    closing_rx: Receiver<Option<String>>,
    options: Options,
) -> RecorderReport {
    let failed = |report: &mut RecorderReport, e: String| {
        report.error = Some(e);
        if let Some(stop) = options.stop_on_error {
            stop.store(true, Ordering::Relaxed);
        }
    };
    let mut report = RecorderReport {
        files: out.iter().map(|w| w.path().to_path_buf()).collect(),
        ..RecorderReport::default()
    };
    let mut deriver = EventDeriver::new();
    let mut derived = Vec::with_capacity(4);
    // Only for a recording, and only while it gets every record.
    let mut series = options
        .series_of
        .as_ref()
        .filter(|_| out.is_some())
        .map(|_| RunSeries::default());
    let mut said_version = false;
    // Since when the queue has been found empty (`None` while records
    // come): read at the first empty poll, not per record (a clock read
    // per record was a tenth of this thread's time in a lockstep run).
    let mut idle_since: Option<Instant> = None;
    // Ends when the tick loop drops its sender.
    loop {
        let r = match rx.try_recv() {
            Ok(r) => r,
            Err(TryRecvError::Empty) => {
                let since = *idle_since.get_or_insert_with(Instant::now);
                if since.elapsed() >= IDLE_FLUSH {
                    idle_since = Some(Instant::now());
                    if let Some(Err(e)) = out.as_mut().map(McapRecorder::flush) {
                        failed(&mut report, format!("recording stopped: {e}"));
                        out = None;
                    }
                }
                // Woken early by `Recorder::drained` once the sink is
                // gone, so the end of a run does not wait out a poll.
                std::thread::park_timeout(POLL);
                continue;
            }
            Err(TryRecvError::Disconnected) => break,
        };
        idle_since = None;
        derived.clear();
        match &r {
            Record::Sample(s) => {
                report.samples += 1;
                deriver.on_sample(s, &mut |e| derived.push(e));
            }
            Record::Command(c) => {
                report.commands += 1;
                // The tick thread only counts these; this I/O thread says
                // so, once (the plant rejects every such command).
                if c.protocol_version != PROTOCOL_VERSION && !said_version {
                    said_version = true;
                    errln!(
                        "surfvib-plant: error: a controller sends commands of protocol version {}, this plant speaks version {PROTOCOL_VERSION}: they are rejected, counted and never applied",
                        c.protocol_version
                    );
                }
                deriver.on_command(c, &mut |e| derived.push(e));
            }
            Record::Truth(_) => report.truths += 1,
            Record::Event(_) => report.events += 1,
        }
        report.events += derived.len() as u64;
        if let Some(l) = live.as_mut() {
            l.publish(&r);
            derived.iter().for_each(|e| l.publish(&Record::Event(*e)));
        }
        if let Some(w) = out.as_mut() {
            if !options.write_delay.is_zero() {
                std::thread::sleep(options.write_delay);
            }
            let written = std::iter::once(r)
                .chain(derived.iter().map(|e| Record::Event(*e)))
                .try_for_each(|r| w.write(&r));
            match written {
                Ok(()) => {
                    if let Some(s) = series.as_mut() {
                        s.push(&r);
                    }
                }
                Err(e) => {
                    failed(&mut report, format!("recording stopped: {e}"));
                    out = None;
                    series = None;
                }
            }
        }
    }
    // The run is over: the viewers are let go before the report waits.
    if let Some(l) = live {
        let c = l.counts;
        report.live = Some(c);
        l.stop();
        errln!(
            "surfvib-plant: live: offered {} samples, {} commands, {} ground truths, {} events to the viewers ({} samples and ground truths left out by the rate bound)",
            c.sent[0],
            c.sent[1],
            c.sent[2],
            c.sent[3],
            c.decimated
        );
    }
    let _ = drained_tx.send(report.clone());
    // Wait for the plant report (or for the owner to give up on it).
    let plant_report = closing_rx.recv().ok().flatten();
    if let Some(w) = out {
        match w.finish(plant_report.as_deref().map(str::as_bytes)) {
            Err(e) => {
                report
                    .error
                    .get_or_insert(format!("recording incomplete: {e}"));
            }
            Ok(path) => {
                let dir = path.parent();
                if let (Some(s), Some(dir), Some(instance)) = (&series, dir, &options.series_of) {
                    // The pictures can still be drawn from the recording.
                    if let Err(e) = write_series(dir, instance, s) {
                        errln!("surfvib-plant: warning: the pictures' series not written: {e}");
                    }
                }
            }
        }
    }
    report
}
