//! The run's plot series, read from the recording while the plant writes
//! it (lockstep runs).
//!
//! The pictures need every message of the recording; scanning a 60 s
//! lockstep run's file after the run took about 40 ms of the 60 ms the
//! pictures cost (120 000 messages to decompress and decode). A lockstep
//! run leaves a core mostly idle (the controller sleeps between control
//! boundaries), so a thread reads the chunks the plant's recorder flushes
//! while the run goes on ([`Follower`]); after the run only the last
//! chunks are left. The series are the same either way: the follower hands
//! over exactly the messages, in the same order, that a scan of the
//! finished file gives (a test in the plant's recording tests), so the
//! pictures are the same to the byte.
//!
//! Not in real time, for the reason the baseline is not computed beside a
//! real-time run ([`super::baseline`]): the run lasts its simulated time
//! anyway, and the thread would take CPU from the tick or a busy-polling
//! controller.

use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::Duration;

use surfvib_plant::recording::{Follower, ReadError};

use super::plan::RunPlan;
use crate::plot::sources::RunSeries;

/// How often the follower looks for new chunks (the plant flushes one per
/// half second of simulated time, every few ms of wall time in lockstep).
const POLL: Duration = Duration::from_millis(5);

/// The follower thread of a running lockstep run.
pub struct Following {
    done: Arc<AtomicBool>,
    thread: JoinHandle<Result<(Follower, RunSeries), ReadError>>,
}

/// Starts following the plan's recording (`None`: a real-time run).
pub fn start(plan: &RunPlan) -> Option<Following> {
    if !plan.plant.lockstep {
        return None;
    }
    follow(&plan.out.join(surfvib_plant::recording::FILE_NAME))
}

/// The series of the finished `recording`: the rest of what `following`
/// read during the run, or, without one, the whole file now (a
/// [`Follower`] that never advanced reads it as `scan_recording` does).
pub fn series(recording: &Path, following: Option<Following>) -> Result<RunSeries, String> {
    match following {
        Some(f) => f.finish(),
        None => {
            let mut series = RunSeries::default();
            Follower::new(recording)
                .finish(|m| {
                    series.push(&m);
                    Ok(())
                })
                .map_err(|e| e.to_string())?;
            Ok(series)
        }
    }
}

/// Follows `recording` on a thread of its own until [`Following::finish`].
fn follow(recording: &Path) -> Option<Following> {
    let done = Arc::new(AtomicBool::new(false));
    let ended = done.clone();
    let mut follower = Follower::new(recording);
    let path = recording.to_path_buf();
    // With --overwrite an earlier run's recording is still there until the
    // plant opens (truncates) it: not a byte of it is read.
    let earlier = identity(&path);
    let thread = std::thread::Builder::new()
        .name("plot-series".into())
        .spawn(move || {
            super::baseline::lower_priority();
            let mut series = RunSeries::default();
            let mut fresh = earlier.is_none();
            while !ended.load(Ordering::Acquire) {
                fresh = fresh || identity(&path) != earlier;
                if fresh {
                    follower.advance(|m| {
                        series.push(&m);
                        Ok(())
                    })?;
                }
                // Woken early by `finish` or `stop` (see `end`).
                std::thread::park_timeout(POLL);
            }
            Ok((follower, series))
        })
        .ok()?;
    Some(Following { done, thread })
}

/// What changes when a file is truncated or written: inode, size, change
/// and modification times.
fn identity(path: &Path) -> Option<(u64, u64, i64, i64, i64, i64)> {
    use std::os::unix::fs::MetadataExt;
    let m = std::fs::metadata(path).ok()?;
    Some((
        m.ino(),
        m.len(),
        m.mtime(),
        m.mtime_nsec(),
        m.ctime(),
        m.ctime_nsec(),
    ))
}

impl Following {
    /// The series of the whole recording, once the plant has closed it: the
    /// rest read now, as [`surfvib_plant::recording::scan_recording`]
    /// would.
    fn finish(self) -> Result<RunSeries, String> {
        self.end();
        let (follower, mut series) = self
            .thread
            .join()
            .map_err(|_| "the recording's follower thread panicked".to_string())?
            .map_err(|e| e.to_string())?;
        follower
            .finish(|m| {
                series.push(&m);
                Ok(())
            })
            .map_err(|e| e.to_string())?;
        Ok(series)
    }

    /// Stops following (no pictures wanted).
    pub fn stop(self) {
        self.end();
        let _ = self.thread.join();
    }

    /// Tells the thread to end and wakes it from its poll, so that joining
    /// it does not wait out the rest of a poll (up to [`POLL`], all of it
    /// on the run's post-run path).
    fn end(&self) {
        self.done.store(true, Ordering::Release);
        self.thread.thread().unpark();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use surfvib_plant::recording::{scan_recording, McapRecorder, RunMeta};
    use surfvib_plant::rt::recorder::Record;
    use surfvib_shared::wire::{GroundTruth, PlantSample};

    /// A recording of `ticks` ticks whose hook load is `hook_n`.
    fn write(path: &Path, ticks: u64, hook_n: f64) {
        let mut w = McapRecorder::create(path, &RunMeta::default()).unwrap();
        for k in 0..ticks {
            let t = k as f64 * 1e-3;
            w.write(&Record::Sample(PlantSample {
                tick: k,
                sim_time_s: t,
                hook_load_n: hook_n + k as f64,
                wob_n: 1e3 * t,
                ..PlantSample::default()
            }))
            .unwrap();
            w.write(&Record::Truth(GroundTruth {
                tick: k,
                sim_time_s: t,
                wob_n: 2e3 * t,
                ..GroundTruth::default()
            }))
            .unwrap();
        }
        w.finish(None).unwrap();
    }

    fn scanned(path: &Path) -> String {
        let mut series = RunSeries::default();
        scan_recording(path, |m| {
            series.push(&m);
            Ok(())
        })
        .unwrap();
        format!("{series:?}")
    }

    /// An earlier run's recording at the path (--overwrite) is not read:
    /// the series are those of the file written after the follower
    /// started, as a scan of it gives them.
    #[test]
    fn the_series_are_the_new_recordings_not_an_earlier_runs() {
        let dir = std::env::temp_dir().join(format!("surfvib-follow-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("recording.mcap");
        write(&path, 3000, 1e6);
        let old = scanned(&path);
        let f = follow(&path).unwrap();
        std::thread::sleep(Duration::from_millis(30));
        write(&path, 4000, 2e5);
        let followed = format!("{:?}", f.finish().unwrap());
        let new = scanned(&path);
        assert_ne!(new, old);
        assert_eq!(followed, new);
        // No run followed (real time): the whole file read at the end.
        assert_eq!(format!("{:?}", series(&path, None).unwrap()), new);
        // Stopped without pictures: nothing left running.
        follow(&path).unwrap().stop();
        let _ = std::fs::remove_dir_all(&dir);
    }
}
