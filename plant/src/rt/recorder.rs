//! The recorder thread: everything the tick loop publishes also goes into a
//! bounded crossbeam queue that the tick loop never waits on (a full queue
//! drops the record and counts it); a named I/O thread drains it into files.
//!
//! Files (CSV, one row per record): `samples.csv`, `commands.csv`,
//! `ground_truth.csv`. A write error stops writing (and is reported) but the
//! queue keeps being drained, so a full disk never stalls the plant.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::thread::JoinHandle;

use crossbeam_channel::{bounded, Receiver, Sender, TrySendError};
use surfvib_shared::wire::{Command, GroundTruth, PlantSample};

/// Queue capacity: several seconds of 1 kHz records, so a slow disk is
/// absorbed without drops.
pub const QUEUE_CAPACITY: usize = 1 << 16;

/// One record (plain `Copy` data: sending it allocates nothing).
#[derive(Debug, Clone, Copy)]
pub enum Record {
    Sample(PlantSample),
    Command(Command),
    Truth(GroundTruth),
}

/// The tick loop's end of the queue.
pub struct RecordSink {
    tx: Sender<Record>,
    /// Records dropped because the queue was full.
    pub dropped: u64,
}

impl RecordSink {
    /// Queues a record without ever blocking.
    #[inline]
    pub fn push(&mut self, r: Record) {
        match self.tx.try_send(r) {
            Ok(()) => {}
            Err(TrySendError::Full(_)) | Err(TrySendError::Disconnected(_)) => self.dropped += 1,
        }
    }
}

/// What the recorder did.
#[derive(Debug, Clone, Default)]
pub struct RecorderReport {
    pub samples: u64,
    pub commands: u64,
    pub truths: u64,
    /// The first write error, if any.
    pub error: Option<String>,
    pub files: Vec<PathBuf>,
}

/// Starts the recorder thread writing into `dir` (or only draining, if `None`).
pub fn start(dir: Option<&Path>) -> std::io::Result<(RecordSink, JoinHandle<RecorderReport>)> {
    let (tx, rx) = bounded(QUEUE_CAPACITY);
    let files = match dir {
        Some(d) => Some(Files::create(d)?),
        None => None,
    };
    let handle = std::thread::Builder::new()
        .name("surfvib-recorder".into())
        .spawn(move || drain(rx, files))?;
    Ok((RecordSink { tx, dropped: 0 }, handle))
}

struct Files {
    samples: BufWriter<File>,
    commands: BufWriter<File>,
    truths: BufWriter<File>,
    paths: Vec<PathBuf>,
}

impl Files {
    fn create(dir: &Path) -> std::io::Result<Files> {
        let open = |name: &str, header: &str| -> std::io::Result<(BufWriter<File>, PathBuf)> {
            let path = dir.join(name);
            let mut w = BufWriter::with_capacity(1 << 16, File::create(&path)?);
            writeln!(w, "{header}")?;
            Ok((w, path))
        };
        let (samples, p1) = open(
            "samples.csv",
            "tick,sim_time_s,send_time_ns,flags,hook_load_n,surface_accel_m_s2,surface_rms_m_s2,wob_n,wob_age_s,downhole_rms_m_s2,downhole_rms_age_s,applied_amplitude_n,applied_frequency_hz,applied_phase_rad,last_command_seq,rejected_commands",
        )?;
        let (commands, p2) = open(
            "commands.csv",
            "seq,answers_tick,enable,amplitude_n,frequency_hz,send_time_ns,sample_send_time_ns",
        )?;
        let (truths, p3) = open(
            "ground_truth.csv",
            "tick,sim_time_s,grade,wob_n,rop_m_s,bit_depth_m,rms_max_m_s2,rms_max_md_m,rms_upper_m_s2,rms_middle_m_s2,rms_lower_m_s2",
        )?;
        Ok(Files {
            samples,
            commands,
            truths,
            paths: vec![p1, p2, p3],
        })
    }

    fn write(&mut self, r: &Record) -> std::io::Result<()> {
        match r {
            Record::Sample(s) => writeln!(
                self.samples,
                "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
                s.tick,
                s.sim_time_s,
                s.send_time_ns,
                s.flags,
                s.hook_load_n,
                s.surface_accel_m_s2,
                s.surface_rms_m_s2,
                s.wob_n,
                s.wob_age_s,
                s.downhole_rms_m_s2,
                s.downhole_rms_age_s,
                s.applied_amplitude_n,
                s.applied_frequency_hz,
                s.applied_phase_rad,
                s.last_command_seq,
                s.rejected_commands
            ),
            Record::Command(c) => writeln!(
                self.commands,
                "{},{},{},{},{},{},{}",
                c.seq,
                c.answers_tick,
                c.enable,
                c.amplitude_n,
                c.frequency_hz,
                c.send_time_ns,
                c.sample_send_time_ns
            ),
            Record::Truth(g) => writeln!(
                self.truths,
                "{},{},{},{},{},{},{},{},{},{},{}",
                g.tick,
                g.sim_time_s,
                g.grade,
                g.wob_n,
                g.rop_m_s,
                g.bit_depth_m,
                g.rms_max_m_s2,
                g.rms_max_md_m,
                g.section_rms_max_m_s2[0],
                g.section_rms_max_m_s2[1],
                g.section_rms_max_m_s2[2]
            ),
        }
    }

    fn flush(&mut self) -> std::io::Result<()> {
        self.samples.flush()?;
        self.commands.flush()?;
        self.truths.flush()
    }
}

fn drain(rx: Receiver<Record>, mut files: Option<Files>) -> RecorderReport {
    let mut report = RecorderReport {
        files: files.as_ref().map(|f| f.paths.clone()).unwrap_or_default(),
        ..RecorderReport::default()
    };
    // Ends when the tick loop drops its sender.
    for r in rx.iter() {
        match r {
            Record::Sample(_) => report.samples += 1,
            Record::Command(_) => report.commands += 1,
            Record::Truth(_) => report.truths += 1,
        }
        if let Some(f) = files.as_mut() {
            if let Err(e) = f.write(&r) {
                report.error = Some(format!("recording stopped: {e}"));
                files = None;
            }
        }
    }
    if let Some(mut f) = files {
        if let Err(e) = f.flush() {
            report.error = Some(format!("recording incomplete: {e}"));
        }
    }
    report
}
