//! Recording of a run as one MCAP file, and reading it back.
//!
//! The plant's recorder thread ([`crate::rt::recorder`]) writes
//! `recording.mcap` into `--out` with [`McapRecorder`]; [`read_recording`]
//! reads one back (also a truncated one: a run killed by SIGKILL); and
//! [`export_csv`] writes its channels as CSV for `surfvib export`.
//!
//! # The file
//!
//! | topic | payload | log time |
//! |-------|---------|----------|
//! | `/plant/sample` | [`PlantSample`](surfvib_shared::wire::PlantSample) | its `sim_time_s`, ns |
//! | `/controller/command` | [`Command`](surfvib_shared::wire::Command) | sim time of the latest sample recorded before it, ns |
//! | `/plant/ground_truth` | [`GroundTruth`](surfvib_shared::wire::GroundTruth) | its `sim_time_s`, ns |
//! | `/events` | [`Event`] | its `sim_time_s`, ns |
//!
//! Every channel has message encoding `cdr` (plain little-endian CDR, as
//! ROS 2 writes it) and a `ros2msg` schema, named like
//! `surfvib/msg/PlantSample`, whose fields are those of
//! `surfvib_shared::wire` (units in the names, each described in a comment),
//! so Foxglove, the mcap CLI and Python `mcap` with `mcap-ros2-support`
//! decode and plot them from the file alone; floats keep their bits, NaN
//! included. A 60 s run's payloads are 17 MB in CDR against 61 MB in the
//! JSON that older recordings hold (message encoding `json`,
//! JSON Schemas, non-finite floats as `null`): writing and reading them
//! was most of the recorder's and the plots' time. The reader takes both;
//! [`RunMeta::encoding`] still writes JSON.
//!
//! ```python
//! from mcap.reader import make_reader
//! from mcap_ros2.decoder import DecoderFactory
//! r = make_reader(open("recording.mcap", "rb"), decoder_factories=[DecoderFactory()])
//! for schema, channel, message, sample in r.iter_decoded_messages(topics=["/plant/sample"]):
//!     print(sample.tick, sample.wob_n)
//! ```
//!
//! Publish time equals log time: no wall-clock time enters the file
//! except the `send_time_ns` fields the wire contract carries, so two lockstep
//! runs of the same config differ only there (and in the wall-clock fields of
//! the plant report).
//!
//! Besides the messages: a metadata record `surfvib` (version, config origin,
//! ..., and the resolved config as `config.toml`), an attachment
//! `config.toml` at the start and, at a clean close, an attachment
//! `plant-report.json`.
//!
//! Chunks are zstd-compressed and closed every half second of simulated time
//! (and after a second without records, and at 4 MiB). Each closed chunk is
//! written to the file followed by a provisional end (Data End, a Footer
//! without summary, magic) that the next chunk overwrites: a run killed by
//! SIGKILL leaves a valid MCAP without summary holding everything up to its
//! last closed chunk (about half a second lost), which Python
//! `make_reader(...).iter_messages()` and Foxglove read as it is; a clean
//! close writes the summary (indexes, statistics) instead. Chunk boundaries
//! depend on the records only, so the same records make the same bytes.
//!
//! ```no_run
//! let rec = surfvib_plant::recording::read_recording("out/recording.mcap".as_ref()).unwrap();
//! println!("{} samples, complete: {}", rec.samples().count(), rec.complete);
//! surfvib_plant::recording::export_csv("out/recording.mcap".as_ref(), "csv".as_ref()).unwrap();
//! ```

mod append;
mod cdr;
mod channels;
mod event;
mod export;
mod format;
mod live;
mod live_front;
mod reader;
mod series;
mod writer;

pub use append::{append_attachment, prepare_append, AppendError, PreparedAppend, COPY_PIECE};
pub use event::{Event, EventDeriver, EventKind};
pub use export::{export_csv, export_recording_csv, ExportError};
pub use live::{
    LiveCounts, LiveServer, BACKLOG as LIVE_BACKLOG,
    DEFAULT_MAX_RATE_HZ as LIVE_DEFAULT_MAX_RATE_HZ,
};
pub use reader::{
    read_recording, scan_recording, Follower, ReadError, RecordedAttachment, RecordedMessage,
    Recording,
};
pub use series::{
    read_series, series_path, write_series, MinMaxStream, RecordCounts, RunSeries, SERIES_FILE,
};
pub use writer::{McapRecorder, RunMeta, WriteError};

/// How the messages' payloads are encoded.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub enum PayloadEncoding {
    /// Plain CDR with a `ros2msg` schema (what the recorder writes): under
    /// a third of JSON's bytes, and no text to format or parse.
    #[default]
    Cdr,
    /// JSON with a JSON Schema: what older recordings hold;
    /// still read, and written on request.
    Json,
}

impl PayloadEncoding {
    /// The channel's message encoding and its schema's encoding, as MCAP
    /// names them.
    pub fn mcap_names(self) -> (&'static str, &'static str) {
        match self {
            PayloadEncoding::Cdr => ("cdr", "ros2msg"),
            PayloadEncoding::Json => ("json", "jsonschema"),
        }
    }
}

/// File name of the recording in `--out`.
pub const FILE_NAME: &str = "recording.mcap";

/// Topic of the plant's samples.
pub const TOPIC_SAMPLE: &str = "/plant/sample";
/// Topic of the controllers' commands, as the plant received them.
pub const TOPIC_COMMAND: &str = "/controller/command";
/// Topic of the ground truth.
pub const TOPIC_GROUND_TRUTH: &str = "/plant/ground_truth";
/// Topic of the run's events.
pub const TOPIC_EVENTS: &str = "/events";

/// Name of the metadata record holding version, config origin and config.
pub const METADATA_NAME: &str = "surfvib";
/// Attachment holding the resolved config.
pub const ATTACHMENT_CONFIG: &str = "config.toml";
/// Attachment holding the plant report (clean close only).
pub const ATTACHMENT_PLANT_REPORT: &str = "plant-report.json";

/// Simulated time in ns (log time of a record).
pub(crate) fn sim_ns(sim_time_s: f64) -> u64 {
    if sim_time_s.is_finite() && sim_time_s > 0.0 {
        (sim_time_s * 1e9).round() as u64
    } else {
        0
    }
}
