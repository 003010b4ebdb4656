//! The run's plot series: the ones the plant gathered while it recorded
//! (`OUT/plot-series.bin`, [`surfvib_plant::recording::RunSeries`]), or,
//! when those are missing or not this run's complete ones (a recording
//! that stopped on a write error, a hand-off the plant could not write),
//! read from the recording. Either way the same series: the plant gathers them from the
//! records it writes, in the order it writes them, and the scan takes the
//! same records back from the file (a test below). The file is removed
//! once read: it is the plant's hand-off, not one of the run's outputs.
//!
//! Reading the recording back after every run cost a lockstep run a tenth
//! of its CPU (a thread decompressing and decoding its 120 000 messages
//! per simulated minute beside the run) and a real-time run 40 ms per
//! simulated minute after it.

use std::path::Path;

use surfvib_plant::recording::{read_series, scan_recording, series_path, RecordCounts, RunSeries};
use surfvib_shared::report::PlantReport;

/// The series of the finished run in `out` of instance `instance`.
pub fn series(
    out: &Path,
    recording: &Path,
    instance: &str,
    plant: &PlantReport,
) -> Result<RunSeries, String> {
    let handed = read_series(out, instance, recorded(plant));
    discard(out);
    if let (None, Some(series)) = (&plant.recorded.error, handed) {
        return Ok(series);
    }
    tracing::debug!("the plant's plot series are not this run's: reading the recording");
    scanned(recording)
}

/// Removes the plant's hand-off unread (no pictures wanted: a stopped run).
pub fn discard(out: &Path) {
    let _ = std::fs::remove_file(series_path(out));
}

/// The records the plant says its recording holds.
fn recorded(plant: &PlantReport) -> RecordCounts {
    let r = &plant.recorded;
    RecordCounts {
        samples: r.samples,
        commands: r.commands,
        ground_truth: r.ground_truth,
    }
}

/// The series of `recording`, read from the file.
fn scanned(recording: &Path) -> Result<RunSeries, String> {
    let mut series = RunSeries::default();
    scan_recording(recording, |m| {
        series.push(&m.record);
        Ok(())
    })
    .map_err(|e| e.to_string())?;
    Ok(series)
}

#[cfg(test)]
mod tests {
    use super::*;
    use surfvib_plant::recording::RunMeta;
    use surfvib_plant::rt::recorder::{self, Options, Record};
    use surfvib_shared::wire::{Command, GroundTruth, PlantSample};

    /// Records `ticks` ticks (a command every 100) through the plant's
    /// recorder thread, gathering the series for `instance`; the plant
    /// report's counts.
    fn record(dir: &Path, ticks: u64, instance: &str, hook_n: f64) -> PlantReport {
        let options = Options {
            series_of: Some(instance.to_string()),
            ..Options::default()
        };
        let (mut sink, mut rec) =
            recorder::start_with_options(Some(dir), &RunMeta::default(), options).unwrap();
        sink.wait_when_full();
        for k in 0..ticks {
            let t = k as f64 * 1e-3;
            sink.push(Record::Sample(PlantSample {
                tick: k,
                sim_time_s: t,
                hook_load_n: hook_n + (k as f64 * 0.37).sin() * 1e4,
                wob_n: 1e3 * t,
                applied_amplitude_n: 2e4,
                applied_frequency_hz: 10.0 + t,
                ..PlantSample::default()
            }));
            if k % 100 == 0 {
                sink.push(Record::Command(Command {
                    answers_tick: k,
                    enable: 1,
                    amplitude_n: 1e3 * t,
                    frequency_hz: 12.0,
                    ..Command::default()
                }));
            }
            sink.push(Record::Truth(GroundTruth {
                tick: k,
                sim_time_s: t,
                wob_n: 2e3 * t,
                rop_m_s: 1e-3 / 3.0,
                section_rms_max_m_s2: [1.0, 2.0 / 3.0, t],
                rms_max_m_s2: t,
                rms_max_md_m: 1000.0 + t,
                ..GroundTruth::default()
            }));
        }
        drop(sink);
        let counts = rec.drained();
        rec.finish(None);
        let mut plant = PlantReport::default();
        plant.recorded.samples = counts.samples;
        plant.recorded.commands = counts.commands;
        plant.recorded.ground_truth = counts.truths;
        plant
    }

    /// The plant's series are those a scan of its recording gives, to the
    /// bit; another run's file, or a plant whose recording stopped, sends
    /// the launcher to the recording.
    #[test]
    fn the_plants_series_are_the_recordings() {
        let dir = std::env::temp_dir().join(format!("surfvib-plot-series-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let recording = dir.join(surfvib_plant::recording::FILE_NAME);
        let plant = record(&dir, 25_000, "r1", 1e6);
        let from_plant =
            read_series(&dir, "r1", recorded(&plant)).expect("the plant wrote this run's series");
        let from_file = scanned(&recording).unwrap();
        assert_eq!(from_plant, from_file);
        assert_eq!(from_plant.samples, 25_000);
        assert_eq!(from_plant.commands.len(), 250);
        assert_eq!(series(&dir, &recording, "r1", &plant).unwrap(), from_file);
        assert!(
            !series_path(&dir).exists(),
            "the hand-off is removed once read"
        );

        // A later run in the same directory whose series file is missing
        // (a crashed plant) or names another run: its recording is read.
        let later = record(&dir, 3_000, "r2", 2e5);
        let new = scanned(&recording).unwrap();
        assert_ne!(new, from_file);
        assert_eq!(series(&dir, &recording, "r3", &later).unwrap(), new);
        assert_eq!(series(&dir, &recording, "r2", &later).unwrap(), new);
        // This run's file is what is drawn (marked here to tell it from the
        // scan), unless the plant's recording stopped on a write error.
        let mut marked = new.clone();
        marked.bit_md_m = -1.0;
        let hand_off = || surfvib_plant::recording::write_series(&dir, "r2", &marked).unwrap();
        hand_off();
        assert_eq!(series(&dir, &recording, "r2", &later).unwrap(), marked);
        hand_off();
        let mut stopped = later.clone();
        stopped.recorded.error = Some("recording stopped: disk full".into());
        assert_eq!(series(&dir, &recording, "r2", &stopped).unwrap(), new);
        let _ = std::fs::remove_dir_all(&dir);
    }
}
