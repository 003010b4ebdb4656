//! The MCAP recording: what the recorder thread writes reads back exactly;
//! a file cut anywhere (a SIGKILL) still yields every whole chunk; the real
//! plant binary records a run, and leaves a readable file when killed.
//! Python `mcap` decodes them too (`pip install mcap mcap-ros2-support`;
//! .ci/run installs both).
//! Run in release: `cargo test --release -p surfvib-plant --test integration -- recording::`.

use std::path::{Path, PathBuf};
use std::process::{Command as Process, Stdio};
use std::sync::Mutex;
use std::time::{Duration, Instant};

use surfvib_plant::recording::{
    self, export_csv, read_recording, EventKind, McapRecorder, PayloadEncoding, RunMeta, FILE_NAME,
};
use surfvib_plant::rt::recorder::{self, Event, Record};
use surfvib_shared::wire::{
    Command, GroundTruth, PlantSample, FLAG_FINAL, FLAG_WATCHDOG, PROTOCOL_VERSION,
};

fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("surfvib-rec-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn meta() -> RunMeta {
    let mut m = RunMeta {
        version: "9.9.9-test".into(),
        config_toml: Some("[operation]\namplitude_kn = 20.0\n".into()),
        ..RunMeta::default()
    };
    m.metadata.insert("program".into(), "test".into());
    m
}

/// A run of `ticks` 1 ms ticks: a sample and a ground truth per tick, a
/// command every 100 ticks, the watchdog tripped for the first 300 ticks,
/// a rejection at tick 1500, a lockstep timeout event at 2000.
fn synthetic(ticks: u64) -> Vec<Record> {
    let mut out = Vec::new();
    let mut seq = 0;
    for k in 0..=ticks {
        let t = k as f64 * 1e-3;
        let mut flags = 0;
        if k < 300 {
            flags |= FLAG_WATCHDOG;
        }
        if k == ticks {
            flags |= FLAG_FINAL;
        }
        out.push(Record::Sample(PlantSample {
            protocol_version: PROTOCOL_VERSION,
            flags,
            tick: k,
            sim_time_s: t,
            send_time_ns: 1_000_000_000_000 + k * 1_000_123,
            hook_load_n: 180e3 + 5e3 * (t * 62.8).sin(),
            surface_accel_m_s2: (t * 62.8).cos() / 3.0,
            surface_rms_m_s2: 0.1 + t / 7.0,
            wob_n: 60e3 - t,
            wob_age_s: 0.25,
            downhole_rms_m_s2: if k % 2 == 0 { f64::NAN } else { 0.5 },
            downhole_rms_age_s: 1.0 / 3.0,
            applied_amplitude_n: 20e3,
            applied_frequency_hz: 10.0,
            applied_phase_rad: (t * 62.8) % std::f64::consts::TAU,
            last_command_seq: seq,
            rejected_commands: u64::from(k >= 1500),
            stroke_used_m: 0.01 * (t * 62.8).sin(),
            stroke_peak_m: 0.01,
            vibrator_limits: u32::from(k % 3 == 0),
            reserved: 0,
            envelope_stroke_m: 0.03,
            envelope_max_speed_m_s: 0.5,
            envelope_max_force_n: 60e3,
            envelope_max_power_w: 30e3,
            top_impedance_n_s_m: 138e3,
        }));
        out.push(Record::Truth(GroundTruth {
            protocol_version: PROTOCOL_VERSION,
            grade: (k % 8) as u32,
            tick: k,
            sim_time_s: t,
            wob_n: 61e3 + t.sin(),
            rop_m_s: 1e-3 / 3.0,
            bit_depth_m: 4200.0 + t * 1e-3,
            rms_max_m_s2: 2.0 + t,
            rms_max_md_m: 1234.5,
            section_rms_max_m_s2: [0.1, 0.2 + t, 1.0 / 7.0],
        }));
        if k % 100 == 0 {
            seq += 1;
            out.push(Record::Command(Command {
                protocol_version: PROTOCOL_VERSION,
                enable: 1,
                seq,
                answers_tick: k,
                amplitude_n: 20e3,
                frequency_hz: 10.0 + seq as f64 / 3.0,
                send_time_ns: 1_000_000_000_000 + k * 1_000_123 + 55_555,
                sample_send_time_ns: 1_000_000_000_000 + k * 1_000_123,
            }));
        }
        if k == 2000 {
            out.push(Record::Event(Event {
                tick: k,
                sim_time_s: t,
                kind: EventKind::LockstepTimeout,
                value: 1.0,
            }));
        }
    }
    out
}

/// Records `records` through the recorder thread into `dir`.
fn record(dir: &Path, records: &[Record], report: Option<String>) -> recorder::RecorderReport {
    record_as(dir, records, report, PayloadEncoding::default())
}

/// [`record`] with the payloads in `encoding`.
fn record_as(
    dir: &Path,
    records: &[Record],
    report: Option<String>,
    encoding: PayloadEncoding,
) -> recorder::RecorderReport {
    let meta = RunMeta { encoding, ..meta() };
    let (mut sink, mut rec) = recorder::start_with(Some(dir), &meta).unwrap();
    for r in records {
        sink.push(*r);
    }
    // The sink goes before the check: the recorder's handle waits for it
    // when dropped, so a failed check with the sink alive would hang.
    let dropped = sink.dropped;
    drop(sink);
    assert_eq!(dropped, 0, "records dropped by a full queue");
    let drained = rec.drained();
    assert_eq!(
        drained.samples,
        records
            .iter()
            .filter(|r| matches!(r, Record::Sample(_)))
            .count() as u64
    );
    rec.finish(report)
}

/// Same value, NaN equal to NaN.
fn same(a: &Record, b: &Record) -> bool {
    format!("{a:?}") == format!("{b:?}")
}

#[test]
fn records_read_back_exactly_with_config_version_report_and_events() {
    read_back_exactly(PayloadEncoding::Cdr);
}

/// Recordings made before the payloads became CDR still read, to the bit.
#[test]
fn json_recordings_read_back_exactly_too() {
    read_back_exactly(PayloadEncoding::Json);
}

fn read_back_exactly(encoding: PayloadEncoding) {
    let dir = temp_dir(&format!("roundtrip-{encoding:?}"));
    let records = synthetic(3000);
    let report = record_as(&dir, &records, Some(r#"{"ticks": 3001}"#.into()), encoding);
    assert_eq!(report.error, None);
    assert_eq!(report.files, vec![dir.join(FILE_NAME)]);
    assert_eq!(report.truths, 3001);
    assert_eq!(report.commands, 31);

    let rec = read_recording(&dir.join(FILE_NAME)).unwrap();
    assert!(rec.complete, "{:?}", rec.incomplete);
    assert_eq!(rec.incomplete, None);
    assert_eq!(rec.version(), Some("9.9.9-test"));
    assert_eq!(rec.meta("program"), Some("test"));
    assert_eq!(
        rec.config_toml(),
        Some("[operation]\namplitude_kn = 20.0\n")
    );
    assert_eq!(rec.plant_report().unwrap()["ticks"], 3001);

    // Every record, in order, bit for bit (the events the recorder derived
    // come in between).
    let got: Vec<&Record> = rec
        .messages
        .iter()
        .map(|m| &m.record)
        .filter(|r| !matches!(r, Record::Event(e) if e.kind.is_derived()))
        .collect();
    assert_eq!(got.len(), records.len());
    for (i, (a, b)) in got.iter().zip(&records).enumerate() {
        assert!(same(a, b), "message {i}: {a:?} != {b:?}");
    }
    let events: Vec<(EventKind, u64)> = rec.events().map(|e| (e.kind, e.tick)).collect();
    assert_eq!(
        events,
        [
            (EventKind::WatchdogTripped, 0),
            (EventKind::ControllerSeen, 0),
            (EventKind::WatchdogCleared, 300),
            (EventKind::CommandRejected, 1500),
            (EventKind::LockstepTimeout, 2000),
            (EventKind::RunFinished, 3000),
        ]
    );
    assert_eq!(report.events, 6);

    // Log time: simulated time; a command at the time of the latest sample.
    let mut last_sample_ns = 0;
    for m in &rec.messages {
        match &m.record {
            Record::Sample(s) => {
                assert_eq!(m.log_time_ns, s.tick * 1_000_000);
                last_sample_ns = m.log_time_ns;
            }
            Record::Truth(g) => assert_eq!(m.log_time_ns, g.tick * 1_000_000),
            Record::Command(_) => assert_eq!(m.log_time_ns, last_sample_ns),
            Record::Event(e) => assert_eq!(m.log_time_ns, e.tick * 1_000_000),
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn the_same_records_make_byte_identical_files() {
    let (a, b) = (temp_dir("det-a"), temp_dir("det-b"));
    let records = synthetic(1200);
    record(&a, &records, Some("{}".into()));
    record(&b, &records, Some("{}".into()));
    let (fa, fb) = (
        std::fs::read(a.join(FILE_NAME)).unwrap(),
        std::fs::read(b.join(FILE_NAME)).unwrap(),
    );
    assert!(fa == fb, "two recordings of the same records differ");
    let _ = std::fs::remove_dir_all(&a);
    let _ = std::fs::remove_dir_all(&b);
}

#[test]
fn the_mcap_crate_reads_the_recording_with_its_crcs_and_indexes_checked() {
    // surfvib writes its own MCAP records; the mcap crate (another
    // implementation) must agree on every byte it checks: the data and
    // summary CRCs, each chunk's CRC, the indexes and the statistics.
    let dir = temp_dir("mcap-crate");
    let records = synthetic(3000);
    record(&dir, &records, Some("{}".into()));
    let bytes = std::fs::read(dir.join(FILE_NAME)).unwrap();
    let ours = read_recording(&dir.join(FILE_NAME)).unwrap();

    let footer = &bytes[bytes.len() - 8 - 29..bytes.len() - 8];
    let summary_start = u64::from_le_bytes(footer[9..17].try_into().unwrap()) as usize;
    let summary_crc = u32::from_le_bytes(footer[25..29].try_into().unwrap());
    assert_eq!(
        crc32fast::hash(&bytes[summary_start..bytes.len() - 12]),
        summary_crc
    );
    let data_end = &bytes[summary_start - 13..summary_start];
    assert_eq!(data_end[0], 0x0F);
    let data_crc = u32::from_le_bytes(data_end[9..13].try_into().unwrap());
    assert_eq!(crc32fast::hash(&bytes[..summary_start - 13]), data_crc);

    let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
    let stats = summary.stats.as_ref().unwrap();
    assert_eq!(stats.message_count, ours.messages.len() as u64);
    assert_eq!(stats.channel_count, 4);
    assert_eq!(stats.chunk_count as usize, summary.chunk_indexes.len());
    assert_eq!(summary.attachment_indexes.len(), 2, "config and report");
    assert_eq!(summary.metadata_indexes.len(), 1);
    // Each chunk through its index: the messages its message indexes
    // point at, in log-time order, all of them once.
    let mut indexed = 0;
    for (i, c) in summary.chunk_indexes.iter().enumerate() {
        // The first chunk holds the schemas and channels only, no message
        // to index (the mcap crate reads no index there).
        if c.message_index_offsets.is_empty() {
            assert_eq!(i, 0, "chunk {i} has no message index");
            continue;
        }
        for (channel, entries) in summary.read_message_indexes(&bytes, c).unwrap() {
            for e in entries {
                let m = summary
                    .seek_message(&bytes, c, &e)
                    .unwrap_or_else(|err| panic!("{err} at {e:?} of {c:?}"));
                assert_eq!(m.channel.id, channel.id);
                assert_eq!(m.log_time, e.log_time);
                indexed += 1;
            }
        }
    }
    assert_eq!(indexed, ours.messages.len());
    // Linearly, every chunk's CRC checked, the same messages in order.
    let streamed: Vec<_> = mcap::MessageStream::new(&bytes)
        .unwrap()
        .map(|m| m.unwrap())
        .collect();
    assert_eq!(streamed.len(), ours.messages.len());
    for (m, o) in streamed.iter().zip(&ours.messages) {
        assert_eq!((m.log_time, m.sequence), (o.log_time_ns, o.sequence));
    }
    let topics: Vec<&str> = summary
        .channels
        .values()
        .map(|c| c.topic.as_str())
        .collect();
    assert_eq!(topics.len(), 4, "{topics:?}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_chunk_full_before_its_half_second_closes_and_the_next_one_goes_on() {
    // 40,000 ticks of 10 us: 0.4 s of simulated time, about 14 MB of
    // records, so chunks close on size (4 MiB) inside one half second.
    let dir = temp_dir("full-chunk");
    let mut records = synthetic(40_000);
    for r in &mut records {
        match r {
            Record::Sample(s) => s.sim_time_s *= 0.01,
            Record::Truth(g) => g.sim_time_s *= 0.01,
            Record::Event(e) => e.sim_time_s *= 0.01,
            Record::Command(_) => {}
        }
    }
    // The writer itself: the recorder thread's queue would drop a burst
    // this large.
    let mut w = McapRecorder::create(&dir.join(FILE_NAME), &meta()).unwrap();
    for r in &records {
        w.write(r).unwrap();
    }
    w.finish(None).unwrap();
    let bytes = std::fs::read(dir.join(FILE_NAME)).unwrap();
    let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
    let full = summary
        .chunk_indexes
        .iter()
        .filter(|c| c.uncompressed_size >= 4 << 20)
        .count();
    assert!(full >= 2, "{full} chunks closed on size");
    let rec = read_recording(&dir.join(FILE_NAME)).unwrap();
    assert!(rec.complete, "{:?}", rec.incomplete);
    assert_eq!(rec.messages.len(), records.len());
    assert!(rec
        .messages
        .iter()
        .zip(&records)
        .all(|(a, b)| same(&a.record, b)));
    assert_eq!(
        mcap::MessageStream::new(&bytes).unwrap().count(),
        rec.messages.len()
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn an_open_recording_is_a_valid_mcap_up_to_its_last_chunk() {
    // What a SIGKILL between two chunks leaves: chunks close at every half
    // second of simulated time, each followed by a provisional end.
    let dir = temp_dir("open");
    let path = dir.join(FILE_NAME);
    let mut w = McapRecorder::create(&path, &meta()).unwrap();
    let records = synthetic(1200);
    for r in &records {
        w.write(r).unwrap();
    }
    // The 1.0-1.2 s records are still in memory.
    let rec = read_recording(&path).unwrap();
    assert!(!rec.complete);
    assert!(
        rec.incomplete.as_deref().unwrap().contains("no summary"),
        "{:?}",
        rec.incomplete
    );
    assert_eq!(rec.samples().count(), 1000);
    assert_eq!(rec.samples().last().unwrap().tick, 999);
    assert_eq!(
        rec.config_toml(),
        Some("[operation]\namplitude_kn = 20.0\n")
    );
    assert!(rec.plant_report().is_none());
    python_reads(&path, 1000);
    w.flush().unwrap();
    assert_eq!(read_recording(&path).unwrap().samples().count(), 1201);
    w.finish(None).unwrap();
    let rec = read_recording(&path).unwrap();
    assert!(rec.complete);
    assert_eq!(rec.samples().count(), 1201);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_file_cut_anywhere_yields_every_whole_chunk() {
    let dir = temp_dir("cut");
    let records = synthetic(3000);
    record(&dir, &records, Some("{}".into()));
    let bytes = std::fs::read(dir.join(FILE_NAME)).unwrap();
    let full = read_recording(&dir.join(FILE_NAME)).unwrap();
    let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
    // (end offset, messages) of each chunk.
    let chunks: Vec<(u64, usize)> = summary
        .chunk_indexes
        .iter()
        .map(|c| {
            let n = summary.stream_chunk(&bytes, c).unwrap().count();
            (c.chunk_start_offset + c.chunk_length, n)
        })
        .collect();
    assert!(chunks.len() >= 6, "{} chunks", chunks.len());
    assert_eq!(
        chunks.iter().map(|c| c.1).sum::<usize>(),
        full.messages.len()
    );

    let mut cuts: Vec<u64> = (1..40).map(|i| bytes.len() as u64 * i / 40).collect();
    cuts.extend([0, 5, 8, 9, 30, 100]);
    for &(end, _) in &chunks {
        cuts.extend([end - 1, end, end + 1]);
    }
    let cut_path = dir.join("cut.mcap");
    for cut in cuts {
        std::fs::write(&cut_path, &bytes[..cut as usize]).unwrap();
        let expected: usize = chunks.iter().filter(|c| c.0 <= cut).map(|c| c.1).sum();
        match read_recording(&cut_path) {
            Ok(rec) => {
                assert!(!rec.complete, "cut at {cut}");
                assert!(rec.incomplete.is_some());
                assert_eq!(
                    rec.messages.len(),
                    expected,
                    "cut at {cut} of {}",
                    bytes.len()
                );
                assert_eq!(
                    format!("{:?}", rec.messages),
                    format!("{:?}", &full.messages[..expected]),
                    "cut at {cut}"
                );
            }
            // Too short to be recognised as MCAP at all.
            Err(e) => assert!(cut < 8, "cut at {cut}: {e}"),
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// A follower reading the file while the recorder writes it (chunk by
/// chunk, each followed by a provisional end that the next flush writes
/// over) hands over, across its calls and its finish, exactly the messages
/// and the recording a scan of the finished file gives.
#[test]
fn a_follower_reads_a_recording_being_written_as_a_scan_of_the_finished_file() {
    let dir = temp_dir("follow");
    let path = dir.join(FILE_NAME);
    let records = synthetic(20_000);
    let mut follower = recording::Follower::new(&path);
    let mut during = Vec::new();
    // Before the file exists: nothing, no error.
    follower
        .advance(|m| {
            during.push(m);
            Ok(())
        })
        .unwrap();
    assert!(during.is_empty());
    let writing = std::sync::atomic::AtomicBool::new(true);
    let mut calls = 0u64;
    std::thread::scope(|s| {
        s.spawn(|| {
            let mut w = McapRecorder::create(&path, &meta()).unwrap();
            for (i, r) in records.iter().enumerate() {
                w.write(r).unwrap();
                if i % 5000 == 0 {
                    std::thread::yield_now();
                }
            }
            w.finish(Some(b"{\"report\": 1}".as_slice())).unwrap();
            writing.store(false, std::sync::atomic::Ordering::SeqCst);
        });
        while writing.load(std::sync::atomic::Ordering::SeqCst) {
            follower
                .advance(|m| {
                    during.push(m);
                    Ok(())
                })
                .unwrap();
            calls += 1;
        }
    });
    let taken_while_writing = during.len();
    let mut all = during;
    let followed = follower
        .finish(|m| {
            all.push(m);
            Ok(())
        })
        .unwrap();
    let mut scanned = read_recording(&path).unwrap();
    assert!(
        followed.complete && scanned.complete,
        "{:?}",
        followed.incomplete
    );
    assert!(followed.damaged.is_empty(), "{:?}", followed.damaged);
    assert_eq!(all.len(), scanned.messages.len());
    assert_eq!(format!("{all:?}"), format!("{:?}", scanned.messages));
    scanned.messages.clear();
    assert_eq!(format!("{followed:?}"), format!("{scanned:?}"));
    assert!(calls > 1, "{calls} calls");
    eprintln!(
        "follower: {calls} calls while writing, {taken_while_writing} of {} messages taken then",
        all.len()
    );

    // Following a file that stays open (a killed run): whole chunks only,
    // never a record twice, then the same end as a scan.
    let open = dir.join("open.mcap");
    let mut w = McapRecorder::create(&open, &meta()).unwrap();
    for r in &records[..2500] {
        w.write(r).unwrap();
    }
    let mut f = recording::Follower::new(&open);
    let mut got = Vec::new();
    for _ in 0..3 {
        f.advance(|m| {
            got.push(m);
            Ok(())
        })
        .unwrap();
    }
    let scan = read_recording(&open).unwrap();
    assert_eq!(format!("{got:?}"), format!("{:?}", scan.messages));
    let rest = f
        .finish(|m| {
            got.push(m);
            Ok(())
        })
        .unwrap();
    assert_eq!(got.len(), scan.messages.len());
    assert_eq!(rest.incomplete, scan.incomplete);
    drop(w);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn export_writes_one_csv_per_channel() {
    let dir = temp_dir("export");
    record(&dir, &synthetic(1000), None);
    let out = dir.join("csv");
    let files = export_csv(&dir.join(FILE_NAME), &out).unwrap();
    let names: Vec<String> = files
        .iter()
        .map(|p| p.file_name().unwrap().to_string_lossy().into_owned())
        .collect();
    assert_eq!(
        names,
        [
            "samples.csv",
            "commands.csv",
            "ground_truth.csv",
            "events.csv"
        ]
    );
    let read = |n: &str| std::fs::read_to_string(out.join(n)).unwrap();
    let samples = read("samples.csv");
    let mut lines = samples.lines();
    assert_eq!(
        lines.next().unwrap(),
        "log_time_ns,protocol_version,flags,tick,sim_time_s,send_time_ns,hook_load_n,surface_accel_m_s2,\
         surface_rms_m_s2,wob_n,wob_age_s,downhole_rms_m_s2,downhole_rms_age_s,applied_amplitude_n,\
         applied_frequency_hz,applied_phase_rad,last_command_seq,rejected_commands,stroke_used_m,\
         stroke_peak_m,vibrator_limits,reserved,envelope_stroke_m,envelope_max_speed_m_s,\
         envelope_max_force_n,envelope_max_power_w,top_impedance_n_s_m"
    );
    let row1: Vec<&str> = lines.nth(1).unwrap().split(',').collect();
    assert_eq!(row1[0], "1000000");
    assert_eq!(row1[3], "1");
    assert_eq!(row1[4], "0.001");
    assert_eq!(row1[11], "0.5");
    assert_eq!(samples.lines().count(), 1 + 1001);
    let truth = read("ground_truth.csv");
    assert!(truth
        .lines()
        .next()
        .unwrap()
        .ends_with("section_rms_max_m_s2_0,section_rms_max_m_s2_1,section_rms_max_m_s2_2"));
    assert_eq!(truth.lines().count(), 1 + 1001);
    assert_eq!(read("commands.csv").lines().count(), 1 + 11);
    let events = read("events.csv");
    assert_eq!(
        events.lines().next().unwrap(),
        "log_time_ns,tick,sim_time_s,kind,value"
    );
    assert!(events.contains(",watchdog_cleared,"), "{events}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_full_queue_drops_and_counts_instead_of_blocking() {
    let (mut sink, handle) = recorder::start(None).unwrap();
    let n = 4 * recorder::QUEUE_CAPACITY as u64;
    let t0 = Instant::now();
    let sample = Record::Sample(PlantSample::default());
    for _ in 0..n {
        sink.push(sample);
    }
    let pushing = t0.elapsed();
    let dropped = sink.dropped;
    drop(sink);
    let report = handle.join().unwrap();
    assert_eq!(report.samples + dropped, n);
    assert!(pushing < Duration::from_secs(2), "pushing took {pushing:?}");
}

#[test]
fn an_unwritable_recording_is_an_error_at_start() {
    let dir = temp_dir("unwritable");
    std::fs::create_dir_all(dir.join(FILE_NAME)).unwrap(); // a directory in the way
    assert!(recorder::start_with(Some(&dir), &meta()).is_err());
    let _ = std::fs::remove_dir_all(&dir);
}

// ---- Python `mcap` (required: `python3 -m pip install mcap mcap-ros2-support`; .ci/run installs them) ----

fn python_has_mcap() -> bool {
    Process::new("python3")
        .args(["-c", "import mcap.reader, mcap_ros2.decoder"])
        .stderr(Stdio::null())
        .status()
        .is_ok_and(|s| s.success())
}

/// Runs a Python `script` on the recording at `path` (its argv[1]); its
/// stdout. A failing script fails the test with its stderr.
fn python(script: &str, path: &Path) -> String {
    let out = Process::new("python3")
        .args(["-c", script])
        .arg(path)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "python mcap on {}: {}",
        path.display(),
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// Python's `make_reader(...).iter_decoded_messages()` with the ROS 2
/// decoder (`mcap-ros2-support`, from the schemas in the file alone) reads
/// at least `min_samples` samples (and no exception) from `path`; the
/// last sample's tick, wob_n and downhole_rms_m_s2 as Python prints them.
fn python_reads(path: &Path, min_samples: usize) -> String {
    assert!(
        python_has_mcap(),
        "the Python MCAP reader is needed to check {}: python3 -m pip install mcap mcap-ros2-support",
        path.display()
    );
    let script = r#"
import sys, collections
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
r = make_reader(open(sys.argv[1], 'rb'), decoder_factories=[DecoderFactory()])
c = collections.Counter()
last = None
for schema, channel, message, m in r.iter_decoded_messages():
    assert schema.encoding == 'ros2msg' and channel.message_encoding == 'cdr'
    c[channel.topic] += 1
    if channel.topic == '/plant/sample':
        last = m
print(c['/plant/sample'])
print(last.tick, repr(last.wob_n), repr(last.downhole_rms_m_s2))
"#;
    let out = python(script, path);
    let (n, last) = out.trim().split_once('\n').unwrap();
    let n: usize = n.parse().unwrap();
    assert!(
        n >= min_samples,
        "python read {n} samples from {}",
        path.display()
    );
    last.to_string()
}

#[test]
fn python_mcap_reads_a_recording() {
    let dir = temp_dir("python");
    let records = synthetic(2000);
    record(&dir, &records, Some("{}".into()));
    let last = python_reads(&dir.join(FILE_NAME), 2001);
    let Some(Record::Sample(s)) = records
        .iter()
        .rev()
        .find(|r| matches!(r, Record::Sample(_)))
    else {
        unreachable!("synthetic records hold samples")
    };
    // Python's repr of a float is its shortest round trip, as Rust's Debug.
    let expect = format!(
        "{} {:?} {}",
        s.tick,
        s.wob_n,
        if s.downhole_rms_m_s2.is_nan() {
            "nan".to_string()
        } else {
            format!("{:?}", s.downhole_rms_m_s2)
        }
    );
    assert_eq!(last, expect);
    let _ = std::fs::remove_dir_all(&dir);
}

/// Python's stream reader with every CRC checked (chunks, data section)
/// plus the summary CRC of the footer: the attachment names in file order.
fn python_attachments(path: &Path) -> Vec<String> {
    let script = r#"
import sys, struct, zlib
from mcap.stream_reader import StreamReader
from mcap.records import Attachment
from mcap.reader import make_reader
names = [r.name for r in StreamReader(open(sys.argv[1], 'rb'), validate_crcs=True).records
         if isinstance(r, Attachment)]
b = open(sys.argv[1], 'rb').read()
foot = b[-8 - 29:-8]
assert foot[0] == 0x02, 'footer'
summary_start, _, crc = struct.unpack('<QQI', foot[9:])
assert zlib.crc32(b[summary_start:-8 - 4]) == crc, 'summary crc'
indexed = [a.name for a in make_reader(open(sys.argv[1], 'rb')).iter_attachments()]
assert indexed == names, (indexed, names)
print('\n'.join(names))
"#;
    python(script, path).lines().map(str::to_string).collect()
}

#[test]
fn an_appended_attachment_leaves_every_record_and_byte_of_the_data_in_place() {
    assert!(
        python_has_mcap(),
        "python3 -m pip install mcap mcap-ros2-support"
    );
    let dir = temp_dir("append");
    let records = synthetic(3000);
    record(&dir, &records, Some(r#"{"ticks": 3001}"#.into()));
    let path = dir.join(FILE_NAME);
    let before = std::fs::read(&path).unwrap();
    let first = read_recording(&path).unwrap();
    let names_before = python_attachments(&path);

    let mut pieces = 0;
    recording::append_attachment(
        &path,
        "run-report.json",
        "application/json",
        b"{\"a\": 1}",
        &mut |n| {
            pieces = n;
            true
        },
    )
    .unwrap();
    recording::append_attachment(
        &path,
        "run-report.json",
        "application/json",
        b"{\"a\": 2}",
        &mut |_| true,
    )
    .unwrap();
    let after = std::fs::read(&path).unwrap();
    assert!(pieces >= 1);

    // The data section up to its Data End is copied byte for byte.
    let summary_start =
        u64::from_le_bytes(before[before.len() - 8 - 20..][..8].try_into().unwrap());
    let data_end = summary_start as usize - 13;
    assert_eq!(before[..data_end], after[..data_end]);

    let rec = read_recording(&path).unwrap();
    assert!(rec.complete, "{:?}", rec.incomplete);
    assert!(rec.damaged.is_empty(), "{:?}", rec.damaged);
    assert_eq!(rec.messages.len(), first.messages.len());
    for (a, b) in rec.messages.iter().zip(&first.messages) {
        assert_eq!(a.log_time_ns, b.log_time_ns);
        assert!(same(&a.record, &b.record));
    }
    assert_eq!(
        rec.attachment("run-report.json").unwrap().data,
        b"{\"a\": 2}"
    );
    // At the time of the last message, like the recorder's own closing ones.
    let last_ns = first.messages.iter().map(|m| m.log_time_ns).max().unwrap();
    assert_eq!(
        rec.attachment("run-report.json").unwrap().log_time_ns,
        last_ns
    );
    assert_eq!(rec.plant_report().unwrap()["ticks"], 3001);
    assert_eq!(rec.config_toml(), first.config_toml());

    let mut names = names_before;
    names.extend(["run-report.json".to_string(), "run-report.json".to_string()]);
    assert_eq!(python_attachments(&path), names);
    python_reads(&path, 3001);

    // Abandoned: the original stays, nothing is left beside it.
    let kept = std::fs::read(&path).unwrap();
    let e = recording::append_attachment(&path, "x", "text/plain", b"x", &mut |_| false);
    assert!(matches!(e, Err(recording::AppendError::Abandoned)), "{e:?}");
    assert!(std::fs::read(&path).unwrap() == kept);
    let left: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(left, vec![std::ffi::OsString::from(FILE_NAME)]);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn an_attachment_is_refused_by_a_recording_without_its_summary() {
    let dir = temp_dir("append-cut");
    record(&dir, &synthetic(1000), None);
    let path = dir.join(FILE_NAME);
    let whole = std::fs::read(&path).unwrap();
    std::fs::write(&path, &whole[..whole.len() - 100]).unwrap();
    let e = recording::append_attachment(&path, "x", "text/plain", b"x", &mut |_| true);
    assert!(
        matches!(e, Err(recording::AppendError::Incomplete(_))),
        "{e:?}"
    );
    assert_eq!(std::fs::read(&path).unwrap(), whole[..whole.len() - 100]);
    let _ = std::fs::remove_dir_all(&dir);
}

// ---- The real plant binary (real time, no controller) ----

/// One real-time plant at a time (they pin to the same CPU).
static PLANT: Mutex<()> = Mutex::new(());

struct Plant {
    instance: String,
    dir: PathBuf,
}

impl Plant {
    fn spawn(name: &str, duration_s: u32) -> (Plant, std::process::Child) {
        Plant::spawn_with(name, duration_s, &[])
    }

    /// [`Plant::spawn`] with more flags.
    fn spawn_with(
        name: &str,
        duration_s: u32,
        extra: &[std::ffi::OsString],
    ) -> (Plant, std::process::Child) {
        let instance = format!("rectest{}{name}", std::process::id());
        let dir = temp_dir(&instance);
        let child = Process::new(env!("CARGO_BIN_EXE_surfvib-plant"))
            .args([
                "--instance",
                &instance,
                "--wait-for-controller-s",
                "0",
                "--duration",
            ])
            .arg(duration_s.to_string())
            .arg("--out")
            .arg(&dir)
            .args(extra)
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        (Plant { instance, dir }, child)
    }

    /// Waits for a plant that must succeed and reads its recording.
    fn finished(&self, child: std::process::Child) -> recording::Recording {
        let out = child.wait_with_output().unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        read_recording(&self.dir.join(FILE_NAME)).unwrap()
    }
}

impl Drop for Plant {
    fn drop(&mut self) {
        let prefix = format!("surfvib_{}_", self.instance);
        if let Ok(entries) = std::fs::read_dir("/dev/shm") {
            for e in entries.flatten() {
                if e.file_name().to_string_lossy().starts_with(&prefix) {
                    let _ = std::fs::remove_file(e.path());
                }
            }
        }
        let _ = std::fs::remove_dir_all(&self.dir);
    }
}

/// Samples are ticks 0, 1, 2, ... without a gap.
fn assert_contiguous(rec: &recording::Recording) {
    for (i, s) in rec.samples().enumerate() {
        assert_eq!(s.tick, i as u64);
    }
    for (i, g) in rec.truths().enumerate() {
        assert_eq!(g.tick, i as u64);
    }
}

#[test]
fn the_plant_records_a_run() {
    let _one = PLANT.lock().unwrap_or_else(|e| e.into_inner());
    let (plant, child) = Plant::spawn("run", 2);
    let rec = plant.finished(child);
    assert!(rec.complete, "{:?}", rec.incomplete);
    assert_eq!(rec.samples().count(), 2001);
    assert_eq!(rec.truths().count(), 2001);
    assert_contiguous(&rec);
    assert!(rec.events().any(|e| e.kind == EventKind::RunFinished));
    assert_eq!(rec.version(), Some(env!("CARGO_PKG_VERSION")));
    assert!(rec.config_toml().unwrap().contains("kickoff_md_m"));
    let report = rec.plant_report().expect("plant-report.json attached");
    assert_eq!(report["ticks"], 2000);
    assert_eq!(report["recorded"]["samples"], 2001);
    let on_disk: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(plant.dir.join("plant-report.json")).unwrap(),
    )
    .unwrap();
    assert_eq!(report, on_disk);
    python_reads(&plant.dir.join(FILE_NAME), 2001);
}

/// The drive limits come from the config's `[vibrator]` section, a flag
/// given replaces its key, and a flag that crosses the config's other
/// frequency key is a usage error naming both.
#[test]
fn the_plant_takes_its_drive_limits_from_the_config_and_a_flag_overrides_one() {
    let _one = PLANT.lock().unwrap_or_else(|e| e.into_inner());
    let cfg_dir = temp_dir("drive-config");
    std::fs::create_dir_all(&cfg_dir).unwrap();
    let cfg = cfg_dir.join("drive.toml");
    std::fs::write(
        &cfg,
        format!(
            "{}\n[vibrator]\nmax_amplitude_kn = 30\nmin_frequency_hz = 2\nfrequency_rate_hz_per_s = 1.5\n",
            surfvib_shared::config::PAPER_TOML
        ),
    )
    .unwrap();
    let flags = |max_f: &str| -> Vec<std::ffi::OsString> {
        vec![
            "--config".into(),
            cfg.clone().into(),
            "--max-frequency-hz".into(),
            max_f.into(),
        ]
    };
    let (plant, child) = Plant::spawn_with("drive", 1, &flags("25"));
    let rec = plant.finished(child);
    let settings: serde_json::Value = serde_json::from_str(
        rec.meta(surfvib_plant::replay::PLANT_SETTINGS_KEY)
            .expect("plant settings recorded"),
    )
    .unwrap();
    // From the config, from the flag, and the defaults of keys not given.
    assert_eq!(settings["max_amplitude_n"], 30e3, "{settings}");
    assert_eq!(settings["min_frequency_hz"], 2.0, "{settings}");
    assert_eq!(settings["frequency_rate_hz_per_s"], 1.5, "{settings}");
    assert_eq!(settings["max_frequency_hz"], 25.0, "{settings}");
    assert_eq!(settings["amplitude_rate_n_per_s"], 10e3, "{settings}");

    let (_bad, child) = Plant::spawn_with("drive-bad", 1, &flags("1"));
    let out = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.contains(
            "the config's vibrator.min_frequency_hz = 2 must not exceed --max-frequency-hz 1"
        ),
        "{err}"
    );
    let _ = std::fs::remove_dir_all(&cfg_dir);
}

#[test]
fn a_plant_killed_by_sigkill_leaves_a_readable_recording() {
    let _one = PLANT.lock().unwrap_or_else(|e| e.into_inner());
    let (plant, mut child) = Plant::spawn("kill", 30);
    std::thread::sleep(Duration::from_secs(3));
    child.kill().unwrap(); // SIGKILL
    child.wait().unwrap();
    let path = plant.dir.join(FILE_NAME);
    let rec = read_recording(&path).unwrap();
    assert!(!rec.complete);
    let n = rec.samples().count();
    eprintln!(
        "killed after 3 s: {n} samples, {} messages recovered ({:?})",
        rec.messages.len(),
        rec.incomplete
    );
    // About 3 s of ticks less start-up and at most the last half second.
    let min = if cfg!(debug_assertions) { 500 } else { 1500 };
    assert!(n >= min, "only {n} samples recovered");
    assert_contiguous(&rec);
    assert!(rec.config_toml().is_some());
    assert!(rec.plant_report().is_none());
    python_reads(&path, min);
}

#[test]
fn a_plant_stopped_by_sigterm_leaves_a_complete_recording() {
    let _one = PLANT.lock().unwrap_or_else(|e| e.into_inner());
    let (plant, child) = Plant::spawn("term", 30);
    std::thread::sleep(Duration::from_secs(2));
    // SAFETY: kill(2) on our own child's pid.
    assert_eq!(unsafe { libc::kill(child.id() as i32, libc::SIGTERM) }, 0);
    let out = child.wait_with_output().unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let rec = read_recording(&plant.dir.join(FILE_NAME)).unwrap();
    assert!(rec.complete, "{:?}", rec.incomplete);
    assert_contiguous(&rec);
    let report = rec.plant_report().expect("plant-report.json attached");
    assert_eq!(report["stopped_early"], true);
    assert_eq!(
        report["recorded"]["samples"].as_u64(),
        Some(rec.samples().count() as u64)
    );
}
