//! What the run pictures need of a recording, gathered one record at a
//! time in memory that does not grow with the run: every series decimated
//! on the fly to its envelope ([`MinMaxStream`]); only the commands (a few
//! per second) are kept whole, for their staircase.
//!
//! The recorder thread gathers them from the records it writes, in the
//! order it writes them, and at a clean close puts them beside the
//! recording ([`SERIES_FILE`]), so `surfvib run` draws its pictures
//! without reading the recording back: decompressing and decoding every
//! message again was a tenth of a lockstep run's CPU and, after a
//! real-time run, 40 ms per simulated minute after the run. A scan of the
//! finished file gives the same series ([`RunSeries::push`] of each
//! message's record): that is what the launcher does when the file is
//! missing, incomplete or another run's (a recording that stopped on a
//! write error, a file left by an earlier run).
//!
//! The file is a hand-off between the two processes, not an output: the
//! launcher removes it once the pictures are drawn. It is postcard (serde's
//! compact binary form: an f64 is its 8 bytes, NaN included), not JSON:
//! a 60 s run's 1.5 MB of JSON took longer to write and parse than the
//! series took to gather.

use std::collections::VecDeque;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};
use surfvib_shared::units::{m_per_s2_to_g, m_per_s_to_m_per_h, n_to_kn};
use surfvib_shared::wire::{GroundTruth, PlantSample};

use crate::rt::recorder::Record;

/// The series file, in the recording's directory.
pub const SERIES_FILE: &str = "plot-series.bin";

/// Points kept per series (the pictures draw at most 1600 per line).
const KEPT_BUCKETS: usize = 4000;
/// Most "where the peak was" markers kept; their spacing doubles past it.
const MAX_PEAK_MARKERS: usize = 8000;

/// A series that arrives a point at a time and may be of any length,
/// decimated to its envelope: it keeps each bucket's minimum and maximum,
/// and when there are more than `max_buckets` buckets it merges neighbours
/// in pairs (doubling the bucket), so memory stays at `max_buckets`
/// buckets.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MinMaxStream {
    max_buckets: usize,
    /// Points per bucket now.
    per: usize,
    /// Finished buckets: (min point, max point).
    buckets: Vec<((f64, f64), (f64, f64))>,
    open: Option<((f64, f64), (f64, f64))>,
    in_open: usize,
}

impl MinMaxStream {
    pub fn new(max_buckets: usize) -> MinMaxStream {
        MinMaxStream {
            max_buckets: max_buckets.max(2),
            per: 1,
            buckets: Vec::new(),
            open: None,
            in_open: 0,
        }
    }

    pub fn push(&mut self, x: f64, y: f64) {
        let p = (x, y);
        let b = self.open.get_or_insert((p, p));
        if y < b.0 .1 {
            b.0 = p;
        }
        if y > b.1 .1 {
            b.1 = p;
        }
        self.in_open += 1;
        if self.in_open == self.per {
            self.buckets.extend(self.open.take());
            self.in_open = 0;
            if self.buckets.len() >= self.max_buckets {
                self.halve();
            }
        }
    }

    fn halve(&mut self) {
        let merged = self
            .buckets
            .chunks(2)
            .map(|pair| {
                pair.iter().skip(1).fold(pair[0], |(lo, hi), &(l, h)| {
                    (
                        if l.1 < lo.1 { l } else { lo },
                        if h.1 > hi.1 { h } else { hi },
                    )
                })
            })
            .collect();
        self.buckets = merged;
        self.per *= 2;
    }

    /// The kept points in order of x (each bucket's min and max, in the
    /// order they came).
    pub fn points(&self) -> Vec<(f64, f64)> {
        let mut out = Vec::with_capacity(2 * (self.buckets.len() + 1));
        for &(lo, hi) in self.buckets.iter().chain(self.open.as_ref()) {
            let (a, b) = if lo.0 <= hi.0 { (lo, hi) } else { (hi, lo) };
            out.push(a);
            if b != a {
                out.push(b);
            }
        }
        out
    }
}

/// The run pictures' series, in the units they are drawn in (kN, m/h, Hz,
/// g, m, s).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunSeries {
    pub wob_true: MinMaxStream,
    pub wob_telemetry: MinMaxStream,
    pub rop: MinMaxStream,
    pub hook: MinMaxStream,
    /// The hook load's 1 s trailing mean.
    pub hook_mean: MinMaxStream,
    pub amplitude_applied: MinMaxStream,
    pub frequency_applied: MinMaxStream,
    /// (answers tick, enabled, amplitude kN, frequency Hz).
    pub commands: Vec<(u64, bool, f64, f64)>,
    /// Tick length, s (from a sample).
    pub tick_s: Option<f64>,
    /// Samples taken in, and the last one's time, s.
    pub samples: u64,
    pub t_end: f64,
    /// Ground-truth messages taken in.
    pub truths: u64,
    /// Largest running RMS per section of the string over the run, g.
    pub section_peak: [f64; 3],
    pub bit_md_m: f64,
    /// (MD of the string's largest RMS, that RMS in g) every `peak_step_s`.
    pub where_peak: Vec<(f64, f64)>,
    pub peak_step_s: f64,
    next_peak_t: f64,
    /// The trailing mean's window: its values, sum and length.
    hook_window: VecDeque<f64>,
    hook_sum: f64,
    hook_window_len: usize,
    first_sample_t: Option<f64>,
}

impl Default for RunSeries {
    fn default() -> Self {
        let stream = || MinMaxStream::new(KEPT_BUCKETS);
        RunSeries {
            wob_true: stream(),
            wob_telemetry: stream(),
            rop: stream(),
            hook: stream(),
            hook_mean: stream(),
            amplitude_applied: stream(),
            frequency_applied: stream(),
            commands: Vec::new(),
            tick_s: None,
            samples: 0,
            t_end: 0.0,
            truths: 0,
            section_peak: [0.0; 3],
            bit_md_m: 0.0,
            where_peak: Vec::new(),
            peak_step_s: 0.1,
            next_peak_t: 0.0,
            hook_window: VecDeque::new(),
            hook_sum: 0.0,
            hook_window_len: 1,
            first_sample_t: None,
        }
    }
}

impl RunSeries {
    /// Takes in one record (events add nothing).
    pub fn push(&mut self, r: &Record) {
        match r {
            Record::Sample(x) => self.sample(x),
            Record::Truth(x) => self.truth(x),
            Record::Command(c) => self.commands.push((
                c.answers_tick,
                c.enable != 0,
                n_to_kn(c.amplitude_n),
                c.frequency_hz,
            )),
            Record::Event(_) => {}
        }
    }

    fn sample(&mut self, x: &PlantSample) {
        let t = x.sim_time_s;
        if self.tick_s.is_none() && x.tick > 0 {
            self.tick_s = Some(t / x.tick as f64);
        }
        match self.first_sample_t {
            None => self.first_sample_t = Some(t),
            // A window of 1 s in samples of the first step.
            Some(t0) if self.samples == 1 => {
                self.hook_window_len = (1.0 / (t - t0).max(1e-9)).round().max(1.0) as usize;
            }
            Some(_) => {}
        }
        self.samples += 1;
        self.t_end = t;
        self.wob_telemetry.push(t, n_to_kn(x.wob_n));
        let hook = n_to_kn(x.hook_load_n);
        self.hook.push(t, hook);
        self.hook_window.push_back(hook);
        self.hook_sum += hook;
        while self.hook_window.len() > self.hook_window_len {
            self.hook_sum -= self.hook_window.pop_front().unwrap_or(0.0);
        }
        self.hook_mean
            .push(t, self.hook_sum / self.hook_window.len() as f64);
        self.amplitude_applied
            .push(t, n_to_kn(x.applied_amplitude_n));
        self.frequency_applied.push(t, x.applied_frequency_hz);
    }

    fn truth(&mut self, x: &GroundTruth) {
        let t = x.sim_time_s;
        self.truths += 1;
        self.wob_true.push(t, n_to_kn(x.wob_n));
        self.rop.push(t, m_per_s_to_m_per_h(x.rop_m_s));
        self.bit_md_m = x.bit_depth_m;
        for (p, v) in self.section_peak.iter_mut().zip(x.section_rms_max_m_s2) {
            if v.is_finite() {
                *p = p.max(m_per_s2_to_g(v));
            }
        }
        if t >= self.next_peak_t {
            self.where_peak
                .push((x.rms_max_md_m, m_per_s2_to_g(x.rms_max_m_s2)));
            self.next_peak_t = t + self.peak_step_s;
            if self.where_peak.len() > MAX_PEAK_MARKERS {
                let kept = self.where_peak.iter().copied().step_by(2).collect();
                self.where_peak = kept;
                self.peak_step_s *= 2.0;
            }
        }
    }
}

/// Records a recording holds, per channel (the plant report's `recorded`
/// counts).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct RecordCounts {
    pub samples: u64,
    pub commands: u64,
    pub ground_truth: u64,
}

impl RecordCounts {
    /// What `series` took in.
    fn of(series: &RunSeries) -> RecordCounts {
        RecordCounts {
            samples: series.samples,
            commands: series.commands.len() as u64,
            ground_truth: series.truths,
        }
    }
}

/// The file's contents: the series and whose run they are.
#[derive(Serialize, Deserialize)]
struct SeriesFile {
    /// The run's instance id.
    instance: String,
    series: RunSeries,
}

/// Where the series of the recording in `dir` go.
pub fn series_path(dir: &Path) -> PathBuf {
    dir.join(SERIES_FILE)
}

/// Writes `series` of instance `instance`'s recording in `dir`, owner-only.
pub fn write_series(dir: &Path, instance: &str, series: &RunSeries) -> std::io::Result<()> {
    let file = SeriesFile {
        instance: instance.to_string(),
        series: series.clone(),
    };
    let bytes = postcard::to_stdvec(&file).map_err(std::io::Error::other)?;
    surfvib_shared::private_fs::write(&series_path(dir), bytes)
}

/// The series in `dir` if they are instance `instance`'s and took in
/// exactly the records `counts` says the recording holds (`None`: no file,
/// unreadable, another run's or not all of it: then scan the recording).
pub fn read_series(dir: &Path, instance: &str, counts: RecordCounts) -> Option<RunSeries> {
    let bytes = std::fs::read(series_path(dir)).ok()?;
    let file: SeriesFile = postcard::from_bytes(&bytes).ok()?;
    (file.instance == instance && RecordCounts::of(&file.series) == counts).then_some(file.series)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_stream_keeps_the_envelope_in_bounded_memory() {
        // 10 Hz for 600 s at 1 kHz, with a slow trend: 600k points.
        let mut s = MinMaxStream::new(4000);
        for i in 0..600_000 {
            let t = i as f64 * 1e-3;
            s.push(t, (2.0 * std::f64::consts::PI * 10.0 * t).sin() + t / 600.0);
        }
        let d = s.points();
        assert!(d.len() <= 2 * 4000 + 2, "{} points", d.len());
        assert!(s.buckets.len() < 4000);
        let lo = d.iter().map(|p| p.1).fold(f64::INFINITY, f64::min);
        let hi = d.iter().map(|p| p.1).fold(f64::NEG_INFINITY, f64::max);
        assert!(lo < -0.99 && hi > 1.99, "envelope {lo}..{hi}");
        assert!(d.windows(2).all(|w| w[0].0 <= w[1].0), "x stays sorted");
        // The last seconds are there: the open bucket is kept.
        assert!(d.last().unwrap().0 > 599.9, "{:?}", d.last());
        // A short series passes through whole.
        let mut short = MinMaxStream::new(4000);
        for i in 0..5 {
            short.push(f64::from(i), f64::from(i));
        }
        assert_eq!(short.points().len(), 5);
    }

    fn series(ticks: u64) -> RunSeries {
        let mut s = RunSeries::default();
        for k in 0..ticks {
            let t = k as f64 * 1e-3;
            s.push(&Record::Sample(PlantSample {
                tick: k,
                sim_time_s: t,
                hook_load_n: 1e6 + (k as f64 * 0.37).sin() * 1e3,
                wob_n: 1e3 * t,
                ..PlantSample::default()
            }));
            s.push(&Record::Truth(GroundTruth {
                tick: k,
                sim_time_s: t,
                wob_n: 2e3 * t + 0.1,
                section_rms_max_m_s2: [1.0 / 3.0, 2.0, 0.1 * t],
                ..GroundTruth::default()
            }));
        }
        s
    }

    /// The file gives back the series to the bit, only for its run and
    /// its counts.
    #[test]
    fn the_file_gives_back_the_same_series_for_its_run_only() {
        let dir = std::env::temp_dir().join(format!("surfvib-series-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let s = series(9000);
        let counts = RecordCounts {
            samples: 9000,
            commands: 0,
            ground_truth: 9000,
        };
        assert_eq!(read_series(&dir, "r1", counts), None, "no file yet");
        write_series(&dir, "r1", &s).unwrap();
        assert_eq!(read_series(&dir, "r1", counts), Some(s.clone()));
        assert_eq!(read_series(&dir, "r2", counts), None, "another run's");
        assert_eq!(
            read_series(
                &dir,
                "r1",
                RecordCounts {
                    samples: 9001,
                    ..counts
                }
            ),
            None,
            "not all records"
        );
        // The recording holds fewer records than the series took in (it is
        // another recording), or a command the series never saw.
        for fewer in [
            RecordCounts {
                samples: 10,
                ground_truth: 10,
                ..counts
            },
            RecordCounts {
                commands: 1,
                ..counts
            },
        ] {
            assert_eq!(read_series(&dir, "r1", fewer), None, "{fewer:?}");
        }
        // A diverged run's NaN comes back as NaN, bit for bit.
        let mut diverged = s.clone();
        diverged.hook.push(9.0, f64::NAN);
        diverged.t_end = f64::NAN;
        write_series(&dir, "r1", &diverged).unwrap();
        let back = read_series(&dir, "r1", counts).unwrap();
        assert_eq!(back.t_end.to_bits(), f64::NAN.to_bits());
        assert_eq!(format!("{back:?}"), format!("{diverged:?}"));
        let bytes = std::fs::read(series_path(&dir)).unwrap();
        std::fs::write(series_path(&dir), &bytes[..bytes.len() / 2]).unwrap();
        assert_eq!(read_series(&dir, "r1", counts), None, "cut short");
        let _ = std::fs::remove_dir_all(&dir);
    }
}
