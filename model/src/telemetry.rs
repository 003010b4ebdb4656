//! The downhole-to-surface telemetry channel: what reaches the surface, and when.
//!
//! Surface sensors (hook load, surface acceleration) are read every tick; the
//! downhole values a controller wants most, weight on bit and the near-bit
//! RMS acceleration, come up through a channel that delays, thins out and
//! (for mud pulse) quantises them. The plant feeds [`TelemetryChannel::tick`] every
//! tick with the true downhole values and reads what has been delivered with
//! [`TelemetryChannel::wob`] and [`TelemetryChannel::downhole_rms`].
//!
//! # Modes
//!
//! - **ideal**: every tick, age 0.
//! - **wired** (wired drill pipe): a sample every `sample_interval_s`, taken
//!   at the first tick at or after each multiple of the interval and
//!   delivered `latency_s` later, unquantised.
//! - **mud pulse**: frames repeat back to back from t = 0. A frame is
//!   `sync_bits`, then the WOB field (`wob_bits`), then the RMS field
//!   (`rms_bits`), then `filler_bits` of other MWD data, at `bit_rate_bps`. A
//!   value is sampled at the first tick at or after its field starts
//!   transmitting, quantised uniformly over `[0, range]` with `2^bits` levels
//!   (clamped; error at most half a step), and delivered at frame end plus
//!   `latency_s` (pulse travel up the mud column). Its age at delivery is
//!   `latency + (frame end - sample time)`. With the defaults a frame is
//!   122 bits, 30.5 s at 4 bit/s, and WOB arrives 27.5 s old.
//!
//! # What the tool measures
//!
//! The WOB that gets sampled is the running mean over `wob_average_s`
//! (default 1 s; 0: the instantaneous WOB), as downhole WOB subs report it:
//! WOB ripples at the excitation frequency, and one instantaneous sample every
//! 30 s (or every control period, at a 10 Hz drive) would alias that ripple
//! into the mean. The mean is kept in 20 blocks per window and covers the
//! last 19 to 20 blocks (O(1) per tick). The RMS passed in is already a
//! windowed RMS and is sampled as is.
//!
//! # Dropout
//!
//! [`TelemetryChannel::set_dropout`] switches the surface receiver off and on. A
//! delivery is lost when the receiver was off at any tick while it was being
//! received (a whole frame for mud pulse, the arrival tick otherwise); the
//! downhole schedule carries on regardless, so the channel comes back in step.
//! A delivered value stays `valid` until `stale_after_s` has passed without
//! an arrival of that field.
//!
//! # Cost
//!
//! `tick` allocates nothing and does O(1) work: in-flight deliveries sit in a
//! ring sized at construction for the most that can be in flight at once
//! (latency over the sample or frame period, plus two).
//!
//! Times are simulated seconds, forces N, accelerations m/s^2.

use surfvib_shared::config::{self, TelemetryMode};
use surfvib_shared::units::{g_to_m_per_s2, kn_to_n};

/// Slack on schedule comparisons, s: a tick time computed as `steps * dt`
/// may land an ulp short of a sample instant and must still count as on it.
const SCHEDULE_EPS: f64 = 1e-9;

/// Blocks per WOB averaging window.
const AVERAGE_BLOCKS: usize = 20;

/// The telemetry channel's parameters, SI, with every default resolved.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TelemetryConfig {
    pub mode: TelemetryMode,
    /// Arrival delay after the end of a transmission, s (0 for ideal).
    pub latency_s: f64,
    /// Wired: time between samples, s.
    pub sample_interval_s: f64,
    /// Mud pulse: bit rate, bit/s.
    pub bit_rate_bps: f64,
    /// Mud pulse: synchronisation bits opening each frame.
    pub sync_bits: u32,
    /// Mud pulse: other MWD bits closing each frame.
    pub filler_bits: u32,
    /// Mud pulse: WOB field width, bits (0: not transmitted).
    pub wob_bits: u32,
    /// Mud pulse: WOB full scale, N.
    pub wob_range_n: f64,
    /// Mud pulse: RMS field width, bits (0: not transmitted).
    pub rms_bits: u32,
    /// Mud pulse: RMS full scale, m/s^2.
    pub rms_range_m_s2: f64,
    /// Time without an arrival after which a value is no longer valid, s.
    pub stale_after_s: f64,
    /// Running-mean window of the WOB the tool reports, s (0: instantaneous).
    pub wob_average_s: f64,
}

impl TelemetryConfig {
    /// From the `[telemetry]` section, defaults per mode resolved, kN and g
    /// converted to SI.
    pub fn from_config(t: &config::Telemetry) -> TelemetryConfig {
        TelemetryConfig {
            mode: t.mode,
            latency_s: t.effective_latency_s(),
            sample_interval_s: t.sample_interval_s,
            bit_rate_bps: t.bit_rate_bps,
            sync_bits: t.sync_bits,
            filler_bits: t.filler_bits,
            wob_bits: t.wob_bits,
            wob_range_n: kn_to_n(t.wob_range_kn),
            rms_bits: t.rms_bits,
            rms_range_m_s2: g_to_m_per_s2(t.rms_range_g),
            stale_after_s: t.effective_stale_after_s(),
            wob_average_s: t.wob_average_s,
        }
    }

    /// The defaults of a mode (as an otherwise empty `[telemetry]` section gives).
    pub fn of_mode(mode: TelemetryMode) -> TelemetryConfig {
        TelemetryConfig::from_config(&config::Telemetry::of_mode(mode))
    }

    /// Every tick, age 0.
    pub fn ideal() -> TelemetryConfig {
        TelemetryConfig::of_mode(TelemetryMode::Ideal)
    }

    /// Wired drill pipe: every 0.01 s, 0.05 s latency.
    pub fn wired() -> TelemetryConfig {
        TelemetryConfig::of_mode(TelemetryMode::Wired)
    }

    /// Mud pulse: 122-bit frames at 4 bit/s (30.5 s), 3 s latency.
    pub fn mud_pulse() -> TelemetryConfig {
        TelemetryConfig::of_mode(TelemetryMode::MudPulse)
    }

    /// Bits in one mud-pulse frame.
    pub fn frame_bits(&self) -> u64 {
        u64::from(self.sync_bits)
            + u64::from(self.wob_bits)
            + u64::from(self.rms_bits)
            + u64::from(self.filler_bits)
    }

    /// How often a downhole value is refreshed, s: 0 for ideal (every tick),
    /// the sample interval for wired, the frame period for mud pulse.
    pub fn refresh_interval_s(&self) -> f64 {
        match self.mode {
            TelemetryMode::Ideal => 0.0,
            TelemetryMode::Wired => self.sample_interval_s,
            TelemetryMode::MudPulse => self.frame_bits() as f64 / self.bit_rate_bps,
        }
    }

    /// Checks what [`TelemetryChannel::new`] relies on (the config validation
    /// checks the same and more for a config file).
    fn check(&self) -> Result<(), TelemetryError> {
        let bad = |field: &'static str, value: f64, allowed: &'static str| {
            Err(TelemetryError {
                field,
                value,
                allowed,
            })
        };
        let positive = |x: f64| x.is_finite() && x > 0.0;
        let non_negative = |x: f64| x.is_finite() && x >= 0.0;
        if !(non_negative(self.latency_s) && self.latency_s <= 60.0) {
            return bad("latency_s", self.latency_s, "must be in [0, 60] s");
        }
        if !positive(self.stale_after_s) {
            return bad("stale_after_s", self.stale_after_s, "must be > 0 s");
        }
        if !non_negative(self.wob_average_s) {
            return bad("wob_average_s", self.wob_average_s, "must be >= 0 s");
        }
        match self.mode {
            TelemetryMode::Ideal => {}
            TelemetryMode::Wired => {
                if !(self.sample_interval_s.is_finite() && self.sample_interval_s >= 1e-3) {
                    return bad(
                        "sample_interval_s",
                        self.sample_interval_s,
                        "must be at least 0.001 s",
                    );
                }
            }
            TelemetryMode::MudPulse => {
                if !(self.bit_rate_bps.is_finite() && self.bit_rate_bps >= 0.5) {
                    return bad(
                        "bit_rate_bps",
                        self.bit_rate_bps,
                        "must be at least 0.5 bit/s",
                    );
                }
                if self.frame_bits() == 0 {
                    return bad("frame_bits", 0.0, "must be > 0 (a frame needs a bit)");
                }
                if self.refresh_interval_s() < 1e-3 {
                    return bad(
                        "bit_rate_bps",
                        self.bit_rate_bps,
                        "must leave a frame of at least 1 ms",
                    );
                }
                if self.wob_bits > 32 {
                    return bad("wob_bits", self.wob_bits.into(), "must be at most 32");
                }
                if self.rms_bits > 32 {
                    return bad("rms_bits", self.rms_bits.into(), "must be at most 32");
                }
                if !positive(self.wob_range_n) {
                    return bad("wob_range_n", self.wob_range_n, "must be > 0 N");
                }
                if !positive(self.rms_range_m_s2) {
                    return bad("rms_range_m_s2", self.rms_range_m_s2, "must be > 0 m/s^2");
                }
            }
        }
        Ok(())
    }
}

impl Default for TelemetryConfig {
    fn default() -> Self {
        TelemetryConfig::ideal()
    }
}

/// A telemetry configuration built in code that the channel cannot run.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("telemetry {field} = {value} {allowed}")]
pub struct TelemetryError {
    pub field: &'static str,
    pub value: f64,
    pub allowed: &'static str,
}

/// A downhole value as the surface has it.
///
/// The same fields as `surfvib_controller::law::Delivered` (the controller
/// does not depend on the plant; the process glue converts).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Delivered {
    /// The value: N for WOB, m/s^2 for RMS (quantised for mud pulse). 0
    /// before anything arrived.
    pub value: f64,
    /// Seconds since the value was measured downhole; infinite before
    /// anything arrived.
    pub age_s: f64,
    /// False before the first arrival and once `stale_after_s` passed
    /// without one.
    pub valid: bool,
}

impl Delivered {
    /// What the surface has before anything arrived.
    pub const NOTHING: Delivered = Delivered {
        value: 0.0,
        age_s: f64::INFINITY,
        valid: false,
    };
}

impl Default for Delivered {
    fn default() -> Self {
        Delivered::NOTHING
    }
}

/// One measured value on its way up.
#[derive(Debug, Clone, Copy, Default)]
struct Sample {
    value: f64,
    /// When it was measured, s.
    t: f64,
    present: bool,
}

/// One transmission in flight.
#[derive(Debug, Clone, Copy, Default)]
struct Pending {
    /// Arrival time, s.
    deliver_t: f64,
    /// When its reception at the surface starts, s: a dropout from then
    /// until `deliver_t` loses it.
    receive_from_t: f64,
    wob: Sample,
    rms: Sample,
}

/// The latest arrival of one field.
#[derive(Debug, Clone, Copy, Default)]
struct Latest {
    sample: Sample,
    arrival_t: f64,
}

/// Running mean over a window kept in blocks: O(1) per push, no drift (the
/// sum over the ring is recomputed when a block closes).
#[derive(Debug, Clone, Copy)]
struct BlockMean {
    block_s: f64,
    /// Index of the block being filled (block k covers [k, k+1) * block_s).
    block_k: u64,
    sum: f64,
    count: u64,
    ring_sum: [f64; AVERAGE_BLOCKS - 1],
    ring_count: [u64; AVERAGE_BLOCKS - 1],
    ring_pos: usize,
    total_sum: f64,
    total_count: u64,
    /// Instantaneous mode: the last value; block mode: the last mean seen
    /// when a block closed.
    last: f64,
}

impl BlockMean {
    fn new(window_s: f64) -> BlockMean {
        BlockMean {
            block_s: window_s / AVERAGE_BLOCKS as f64,
            block_k: 0,
            sum: 0.0,
            count: 0,
            ring_sum: [0.0; AVERAGE_BLOCKS - 1],
            ring_count: [0; AVERAGE_BLOCKS - 1],
            ring_pos: 0,
            total_sum: 0.0,
            total_count: 0,
            last: 0.0,
        }
    }

    /// Adds the value at time `t`; non-finite values are skipped.
    fn push(&mut self, t: f64, x: f64) {
        if self.block_s <= 0.0 {
            if x.is_finite() {
                self.last = x;
            }
            return;
        }
        let k = (t / self.block_s + SCHEDULE_EPS).floor().max(0.0) as u64;
        if k > self.block_k {
            // Close the current block, and enter the blocks a gap in the
            // ticks skipped as empty (at most a ring's worth matters).
            let closed = k - self.block_k;
            let ring = self.ring_sum.len() as u64;
            let keep_current = closed <= ring;
            if self.count > 0 {
                self.last = self.value();
            }
            for i in 0..closed.min(ring) {
                let (sum, count) = if i == 0 && keep_current {
                    (self.sum, self.count)
                } else {
                    (0.0, 0)
                };
                self.ring_sum[self.ring_pos] = sum;
                self.ring_count[self.ring_pos] = count;
                self.ring_pos = (self.ring_pos + 1) % self.ring_sum.len();
            }
            self.total_sum = self.ring_sum.iter().sum();
            self.total_count = self.ring_count.iter().sum();
            self.sum = 0.0;
            self.count = 0;
            self.block_k = k;
        }
        if x.is_finite() {
            self.sum += x;
            self.count += 1;
        }
    }

    /// The mean of the window now; the last mean when the window holds no
    /// value (a gap in the ticks), 0 before any finite value.
    fn value(&self) -> f64 {
        if self.block_s <= 0.0 {
            return self.last;
        }
        let n = self.total_count + self.count;
        if n == 0 {
            self.last
        } else {
            (self.total_sum + self.sum) / n as f64
        }
    }
}

/// The channel: feed it every tick, read what has arrived.
#[derive(Debug, Clone)]
pub struct TelemetryChannel {
    cfg: TelemetryConfig,
    /// In-flight deliveries, oldest first from `head`.
    ring: Vec<Pending>,
    head: usize,
    len: usize,
    /// Wired: index of the next sample instant (multiples of the interval).
    next_sample_k: u64,
    /// Mud pulse: frame period and field offsets into the frame, s.
    frame_s: f64,
    wob_offset_s: f64,
    rms_offset_s: f64,
    /// Mud pulse: the frame being transmitted and what it has sampled.
    frame_k: u64,
    building: Pending,
    wob_mean: BlockMean,
    dropout: bool,
    /// Time of the last tick with the receiver off, s.
    last_dropout_t: f64,
    wob: Latest,
    rms: Latest,
    delivered: u64,
    lost: u64,
}

impl TelemetryChannel {
    /// A channel with nothing sent yet; frames and sample instants count
    /// from t = 0.
    pub fn new(cfg: TelemetryConfig) -> Result<TelemetryChannel, TelemetryError> {
        cfg.check()?;
        let refresh = cfg.refresh_interval_s();
        let capacity = match cfg.mode {
            TelemetryMode::Ideal => 1,
            _ => (cfg.latency_s / refresh).ceil() as usize + 2,
        };
        let rate = cfg.bit_rate_bps;
        Ok(TelemetryChannel {
            cfg,
            ring: vec![Pending::default(); capacity],
            head: 0,
            len: 0,
            next_sample_k: 0,
            frame_s: refresh,
            wob_offset_s: f64::from(cfg.sync_bits) / rate,
            rms_offset_s: (f64::from(cfg.sync_bits) + f64::from(cfg.wob_bits)) / rate,
            frame_k: 0,
            building: Pending::default(),
            wob_mean: BlockMean::new(cfg.wob_average_s),
            dropout: false,
            last_dropout_t: f64::NEG_INFINITY,
            wob: Latest::default(),
            rms: Latest::default(),
            delivered: 0,
            lost: 0,
        })
    }

    pub fn config(&self) -> &TelemetryConfig {
        &self.cfg
    }

    /// Switches the surface receiver off (`true`) or back on, from the next
    /// tick on.
    pub fn set_dropout(&mut self, off: bool) {
        self.dropout = off;
    }

    pub fn dropout(&self) -> bool {
        self.dropout
    }

    /// Transmissions (samples or frames) that arrived so far.
    pub fn delivered_count(&self) -> u64 {
        self.delivered
    }

    /// Transmissions lost to a dropout so far.
    pub fn lost_count(&self) -> u64 {
        self.lost
    }

    /// One plant tick at time `t` (s, increasing): the true WOB (N) and
    /// near-bit running RMS (m/s^2) now. Samples what is due, delivers what
    /// has arrived by `t`.
    pub fn tick(&mut self, t: f64, wob_n: f64, rms_m_s2: f64) {
        if self.dropout {
            self.last_dropout_t = t;
        }
        self.wob_mean.push(t, wob_n);
        let wob = self.wob_mean.value();
        match self.cfg.mode {
            TelemetryMode::Ideal => {
                if !self.dropout {
                    let sample = |value| Sample {
                        value,
                        t,
                        present: true,
                    };
                    self.wob = Latest {
                        sample: sample(wob),
                        arrival_t: t,
                    };
                    self.rms = Latest {
                        sample: sample(rms_m_s2),
                        arrival_t: t,
                    };
                    self.delivered += 1;
                }
            }
            TelemetryMode::Wired => {
                let interval = self.cfg.sample_interval_s;
                if t + SCHEDULE_EPS >= self.next_sample_k as f64 * interval {
                    let sample = |value| Sample {
                        value,
                        t,
                        present: true,
                    };
                    let at = t + self.cfg.latency_s;
                    self.send(Pending {
                        deliver_t: at,
                        receive_from_t: at,
                        wob: sample(wob),
                        rms: sample(rms_m_s2),
                    });
                    self.next_sample_k = (t / interval + SCHEDULE_EPS).floor().max(0.0) as u64 + 1;
                }
                self.receive(t);
            }
            TelemetryMode::MudPulse => {
                self.transmit_frames(t, wob, rms_m_s2);
                self.receive(t);
            }
        }
    }

    /// Mud pulse: samples the fields whose turn has come and closes the
    /// frame when its last bit is out.
    fn transmit_frames(&mut self, t: f64, wob: f64, rms: f64) {
        let c = self.cfg;
        loop {
            let start = self.frame_k as f64 * self.frame_s;
            if c.wob_bits > 0
                && !self.building.wob.present
                && t + SCHEDULE_EPS >= start + self.wob_offset_s
            {
                self.building.wob = Sample {
                    value: quantise(wob, c.wob_range_n, c.wob_bits),
                    t,
                    present: true,
                };
            }
            if c.rms_bits > 0
                && !self.building.rms.present
                && t + SCHEDULE_EPS >= start + self.rms_offset_s
            {
                self.building.rms = Sample {
                    value: quantise(rms, c.rms_range_m_s2, c.rms_bits),
                    t,
                    present: true,
                };
            }
            let end = start + self.frame_s;
            if t + SCHEDULE_EPS < end {
                return;
            }
            let frame = Pending {
                deliver_t: end + c.latency_s,
                receive_from_t: start + c.latency_s,
                ..self.building
            };
            self.send(frame);
            self.building = Pending::default();
            // A gap in the ticks longer than a frame: the tool had nothing
            // to send in the frames it missed; resume with the current one.
            let now_k = (t / self.frame_s + SCHEDULE_EPS).floor().max(0.0) as u64;
            self.frame_k = (self.frame_k + 1).max(now_k);
        }
    }

    fn send(&mut self, p: Pending) {
        if self.len == self.ring.len() {
            // Cannot happen: the ring holds latency / period + 2 entries.
            // Should it ever, the oldest transmission is the one lost.
            self.head = (self.head + 1) % self.ring.len();
            self.len -= 1;
            self.lost += 1;
        }
        let at = (self.head + self.len) % self.ring.len();
        self.ring[at] = p;
        self.len += 1;
    }

    fn receive(&mut self, t: f64) {
        while self.len > 0 {
            let p = self.ring[self.head];
            if p.deliver_t > t + SCHEDULE_EPS {
                break;
            }
            self.head = (self.head + 1) % self.ring.len();
            self.len -= 1;
            if self.last_dropout_t + SCHEDULE_EPS >= p.receive_from_t {
                self.lost += 1;
                continue;
            }
            self.delivered += 1;
            if p.wob.present {
                self.wob = Latest {
                    sample: p.wob,
                    arrival_t: t,
                };
            }
            if p.rms.present {
                self.rms = Latest {
                    sample: p.rms,
                    arrival_t: t,
                };
            }
        }
    }

    fn read(&self, field: &Latest, t: f64) -> Delivered {
        if !field.sample.present {
            return Delivered::NOTHING;
        }
        Delivered {
            value: field.sample.value,
            age_s: (t - field.sample.t).max(0.0),
            valid: t - field.arrival_t <= self.cfg.stale_after_s,
        }
    }

    /// The weight on bit the surface has at time `t` (the latest tick), N.
    pub fn wob(&self, t: f64) -> Delivered {
        self.read(&self.wob, t)
    }

    /// The near-bit running RMS acceleration the surface has at `t`, m/s^2.
    pub fn downhole_rms(&self, t: f64) -> Delivered {
        self.read(&self.rms, t)
    }
}

/// Uniform quantisation over `[0, range]` with `2^bits` levels, clamped. NaN
/// reads as full scale: a value that cannot be trusted is not reported as
/// harmless.
pub fn quantise(x: f64, range: f64, bits: u32) -> f64 {
    let levels = ((1u64 << bits.min(52)) - 1) as f64;
    let step = range / levels;
    let x = if x.is_nan() {
        range
    } else {
        x.clamp(0.0, range)
    };
    (x / step).round() * step
}

#[cfg(test)]
mod tests {
    use super::*;

    const TICK: f64 = 1e-3;

    /// Ticks from the first tick after `from` up to `to` (tick k at k * TICK).
    fn run(tm: &mut TelemetryChannel, from_k: u64, to_k: u64, f: impl Fn(f64) -> (f64, f64)) {
        for k in from_k..to_k {
            let t = k as f64 * TICK;
            let (w, r) = f(t);
            tm.tick(t, w, r);
        }
    }

    fn instant(mut cfg: TelemetryConfig) -> TelemetryConfig {
        cfg.wob_average_s = 0.0;
        cfg
    }

    #[test]
    fn ideal_passes_through_with_age_zero() {
        let mut tm = TelemetryChannel::new(instant(TelemetryConfig::ideal())).unwrap();
        assert_eq!(tm.wob(0.0), Delivered::NOTHING);
        for k in 1..1000u64 {
            let t = k as f64 * TICK;
            let (w, r) = (60e3 + (t * 37.0).sin() * 1e4, 0.5 + t);
            tm.tick(t, w, r);
            let d = tm.wob(t);
            assert_eq!((d.value, d.age_s, d.valid), (w, 0.0, true));
            let d = tm.downhole_rms(t);
            assert_eq!((d.value, d.age_s, d.valid), (r, 0.0, true));
        }
    }

    #[test]
    fn wob_is_the_running_mean_over_the_window() {
        // A 10 Hz ripple of +-20 kN around 150 kN averages out over 1 s.
        let mut tm = TelemetryChannel::new(TelemetryConfig::ideal()).unwrap();
        let mut worst: f64 = 0.0;
        for k in 1..5000u64 {
            let t = k as f64 * TICK;
            tm.tick(
                t,
                150e3 + 20e3 * (std::f64::consts::TAU * 10.0 * t).sin(),
                1.0,
            );
            if t > 1.0 {
                worst = worst.max((tm.wob(t).value - 150e3).abs());
            }
        }
        // A window of 19-20 blocks of 0.05 s: at most half a cycle of ripple
        // uncovered, 20 kN / (pi * 10 Hz * 0.95 s) ~ 0.7 kN.
        assert!(worst < 1e3, "ripple left {worst} N");
    }

    #[test]
    fn wob_mean_forgets_what_is_older_than_the_window() {
        let mut m = BlockMean::new(1.0);
        for k in 1..2000u64 {
            m.push(k as f64 * TICK, 100.0);
        }
        assert_eq!(m.value(), 100.0);
        // A 0.5 s gap, then a new level: after one window only it counts.
        for k in 2500..3600u64 {
            m.push(k as f64 * TICK, 50.0);
        }
        assert_eq!(m.value(), 50.0);
        m.push(3.6, f64::NAN);
        assert_eq!(m.value(), 50.0, "non-finite input is skipped");
        // A gap longer than the window: nothing in it, the last mean stays.
        m.push(10.0, f64::NAN);
        assert_eq!(m.value(), 50.0);
        m.push(10.001, 20.0);
        assert_eq!(m.value(), 20.0, "the old blocks are gone");
        let mut instant = BlockMean::new(0.0);
        instant.push(0.1, 7.0);
        assert_eq!(instant.value(), 7.0);
    }

    #[test]
    fn wired_delays_by_the_latency_within_one_sample() {
        let cfg = instant(TelemetryConfig::wired());
        assert_eq!((cfg.latency_s, cfg.sample_interval_s), (0.05, 0.01));
        let mut tm = TelemetryChannel::new(cfg).unwrap();
        // The value is the time it was measured: the delay is read off directly.
        let mut seen_first = None;
        for k in 1..3000u64 {
            let t = k as f64 * TICK;
            tm.tick(t, t * 1e3, t);
            let d = tm.wob(t);
            if d.valid {
                seen_first.get_or_insert(t);
                let measured = d.value / 1e3;
                let delay = t - measured;
                assert!((delay - d.age_s).abs() < 1e-9);
                assert!(
                    (0.05 - 1e-9..=0.05 + 0.01 + 1e-9).contains(&delay),
                    "t {t}: delay {delay}"
                );
            }
        }
        let first = seen_first.unwrap();
        // Sample instant 0 is taken at the first tick (1 ms), arriving 50 ms later.
        assert!((first - 0.051).abs() < 1e-9, "first arrival {first}");
        // Unquantised: an arbitrary value comes through bit for bit.
        let mut tm = TelemetryChannel::new(cfg).unwrap();
        run(&mut tm, 1, 100, |_| (123_456.789_012_3, 0.123_456_789));
        assert_eq!(tm.wob(0.1).value, 123_456.789_012_3);
        assert_eq!(tm.downhole_rms(0.1).value, 0.123_456_789);
    }

    #[test]
    fn mud_pulse_frame_timing_age_and_refresh() {
        let cfg = instant(TelemetryConfig::mud_pulse());
        assert_eq!(cfg.frame_bits(), 122);
        assert_eq!(cfg.refresh_interval_s(), 30.5);
        assert_eq!(cfg.latency_s, 3.0);
        let mut tm = TelemetryChannel::new(cfg).unwrap();
        // The WOB "measures" the time, so each arrival tells when it was sampled.
        let mut arrivals = Vec::new();
        let mut last_value = f64::NAN;
        for k in 1..=200_000u64 {
            let t = k as f64 * TICK;
            tm.tick(t, t * 1e3, 0.0);
            let d = tm.wob(t);
            if d.valid && d.value != last_value {
                last_value = d.value;
                arrivals.push((t, d.age_s));
            }
        }
        // Frames end at 30.5 k; arrival 3 s later. WOB sampled 24 bits in (6 s).
        assert!(arrivals.len() >= 6, "{arrivals:?}");
        for (i, &(t, age)) in arrivals.iter().enumerate() {
            let frame_end = 30.5 * (i + 1) as f64;
            assert!(
                (t - (frame_end + 3.0)).abs() < 1.5 * TICK,
                "arrival {i} at {t}"
            );
            let sample_t = frame_end - 30.5 + 6.0;
            let want_age = 3.0 + (frame_end - sample_t);
            assert!(
                (age - want_age).abs() < 1.5 * TICK,
                "age {age} vs {want_age}"
            );
        }
        for w in arrivals.windows(2) {
            assert!((w[1].0 - w[0].0 - 30.5).abs() < 1.5 * TICK, "refresh {w:?}");
        }
        // The RMS field follows the WOB field: sampled 10 bits (2.5 s) later.
        let d = tm.downhole_rms(200.0);
        assert!(d.valid);
        let want = 3.0 + 30.5 - (6.0 + 2.5);
        let since_arrival = 200.0 - (30.5 * 6.0 + 3.0);
        assert!((d.age_s - want - since_arrival).abs() < 1.5 * TICK, "{d:?}");
    }

    #[test]
    fn mud_pulse_quantises_within_half_a_step_and_clamps() {
        let cfg = instant(TelemetryConfig::mud_pulse());
        let wob_step = 400e3 / 1023.0;
        let rms_step = 5.0 * 9.80665 / 255.0;
        for i in 0..2000 {
            let x = i as f64 * 217.3;
            let q = quantise(x, cfg.wob_range_n, cfg.wob_bits);
            if x <= 400e3 {
                assert!((q - x).abs() <= 0.5 * wob_step + 1e-9, "{x} -> {q}");
            }
            let r = i as f64 * 0.0271;
            let q = quantise(r, cfg.rms_range_m_s2, cfg.rms_bits);
            if r <= cfg.rms_range_m_s2 {
                assert!((q - r).abs() <= 0.5 * rms_step + 1e-12, "{r} -> {q}");
            }
        }
        assert_eq!(quantise(-5e3, 400e3, 10), 0.0);
        assert_eq!(quantise(1e9, 400e3, 10), 400e3);
        assert_eq!(quantise(f64::INFINITY, 400e3, 10), 400e3);
        assert_eq!(quantise(f64::NAN, 49.0, 8), 49.0);
        // Through the channel: out-of-range values arrive clamped.
        let mut tm = TelemetryChannel::new(cfg).unwrap();
        run(&mut tm, 1, 40_000, |_| (1e6, 100.0));
        assert_eq!(tm.wob(40.0).value, 400e3);
        assert_eq!(tm.downhole_rms(40.0).value, cfg.rms_range_m_s2);
        let mut tm = TelemetryChannel::new(cfg).unwrap();
        run(&mut tm, 1, 40_000, |_| (-1e3, -1.0));
        assert_eq!(
            (tm.wob(40.0).value, tm.downhole_rms(40.0).value),
            (0.0, 0.0)
        );
        let mut tm = TelemetryChannel::new(cfg).unwrap();
        run(&mut tm, 1, 40_000, |_| (184_321.0, 0.6 * 9.80665));
        let d = tm.wob(40.0);
        assert!(
            d.valid && (d.value - 184_321.0).abs() <= 0.5 * wob_step,
            "{d:?}"
        );
        assert_eq!(d.value, (184_321.0 / wob_step).round() * wob_step);
    }

    #[test]
    fn fields_with_no_bits_are_not_sent() {
        let mut cfg = instant(TelemetryConfig::mud_pulse());
        cfg.rms_bits = 0;
        let mut tm = TelemetryChannel::new(cfg).unwrap();
        run(&mut tm, 1, 100_000, |_| (100e3, 1.0));
        assert!(tm.wob(100.0).valid);
        assert_eq!(tm.downhole_rms(100.0), Delivered::NOTHING);
        // The frame is 8 bits shorter (114 bits, 28.5 s).
        assert_eq!(cfg.refresh_interval_s(), 28.5);
    }

    #[test]
    fn dropout_invalidates_after_stale_after_and_recovers() {
        for cfg in [
            instant(TelemetryConfig::ideal()),
            instant(TelemetryConfig::wired()),
            instant(TelemetryConfig::mud_pulse()),
        ] {
            let stale = cfg.stale_after_s;
            let expected = if cfg.mode == TelemetryMode::MudPulse {
                91.5
            } else {
                1.0
            };
            assert_eq!(stale, expected, "{:?}", cfg.mode);
            let mut tm = TelemetryChannel::new(cfg).unwrap();
            let steady = 100_000u64; // 100 s: several mud-pulse frames
            run(&mut tm, 1, steady, |t| (t, 1.0));
            let t_off = steady as f64 * TICK;
            assert!(tm.wob(t_off).valid, "{:?}", cfg.mode);
            // The WOB fed in is the time, so a value tells when it was measured.
            let last_seen = tm.wob(t_off).value;
            tm.set_dropout(true);
            let off_k = steady + (stale * 3.0 / TICK) as u64;
            let mut invalid_at = None;
            for k in steady..off_k {
                let t = k as f64 * TICK;
                tm.tick(t, t, 1.0);
                let d = tm.wob(t);
                assert_eq!(d.value, last_seen, "nothing new arrives during a dropout");
                if !d.valid && invalid_at.is_none() {
                    invalid_at = Some(t);
                }
            }
            let invalid_at = invalid_at.expect("goes invalid");
            // Stale counts from the last arrival, which was at most one
            // refresh (plus latency for mud pulse) before the dropout.
            assert!(
                invalid_at <= t_off + stale + 2.0 * TICK,
                "{:?}: {invalid_at}",
                cfg.mode
            );
            assert!(invalid_at >= t_off + stale - cfg.refresh_interval_s() - 1.5 * TICK);
            assert!(tm.lost_count() > 0 || cfg.mode == TelemetryMode::Ideal);
            tm.set_dropout(false);
            let back_k =
                off_k + ((cfg.refresh_interval_s() * 2.0 + cfg.latency_s) / TICK) as u64 + 10;
            run(&mut tm, off_k, back_k, |t| (t, 1.0));
            let t_back = back_k as f64 * TICK;
            let d = tm.wob(t_back);
            assert!(d.valid, "{:?} recovers", cfg.mode);
            assert!(
                d.value > off_k as f64 * TICK,
                "{:?}: a sample from after the dropout",
                cfg.mode
            );
        }
    }

    #[test]
    fn a_frame_partly_received_during_a_dropout_is_lost() {
        let cfg = instant(TelemetryConfig::mud_pulse());
        let mut tm = TelemetryChannel::new(cfg).unwrap();
        // Frame 0 is received over [3, 33.5] s; a 0.1 s dropout at 20 s kills it.
        run(&mut tm, 1, 20_000, |t| (t, 0.0));
        tm.set_dropout(true);
        run(&mut tm, 20_000, 20_100, |t| (t, 0.0));
        tm.set_dropout(false);
        run(&mut tm, 20_100, 40_000, |t| (t, 0.0));
        assert_eq!(tm.wob(40.0), Delivered::NOTHING);
        assert_eq!(tm.lost_count(), 1);
        // Frame 1 (received over [33.5, 64] s) is intact.
        run(&mut tm, 40_000, 64_100, |t| (t, 0.0));
        assert!(tm.wob(64.1).valid);
        assert_eq!(tm.delivered_count(), 1);
    }

    #[test]
    fn deterministic() {
        let signal = |t: f64| (1e5 + 3e4 * (t * 7.3).sin(), 3.0 + (t * 1.1).cos());
        for cfg in [
            TelemetryConfig::ideal(),
            TelemetryConfig::wired(),
            TelemetryConfig::mud_pulse(),
        ] {
            let trace = || {
                let mut tm = TelemetryChannel::new(cfg).unwrap();
                let mut out = Vec::new();
                for k in 1..80_000u64 {
                    let t = k as f64 * TICK;
                    let (w, r) = signal(t);
                    tm.set_dropout((40_000..45_000).contains(&k));
                    tm.tick(t, w, r);
                    if k % 100 == 0 {
                        out.push((tm.wob(t), tm.downhole_rms(t)));
                    }
                }
                out
            };
            assert_eq!(trace(), trace(), "{:?}", cfg.mode);
        }
    }

    #[test]
    fn ticks_with_gaps_and_coarse_ticks_still_deliver() {
        // 10 ms ticks with a 1 ms-class wired interval, and a 100 s jump.
        let mut cfg = instant(TelemetryConfig::wired());
        cfg.sample_interval_s = 0.001;
        cfg.latency_s = 0.5;
        let mut tm = TelemetryChannel::new(cfg).unwrap();
        for k in 1..1000u64 {
            let t = k as f64 * 0.01;
            tm.tick(t, t, 0.0);
        }
        let d = tm.wob(9.99);
        assert!(d.valid && (d.age_s - 0.5).abs() < 0.011, "{d:?}");
        assert_eq!(tm.lost_count(), 0);
        let mut tm = TelemetryChannel::new(instant(TelemetryConfig::mud_pulse())).unwrap();
        tm.tick(0.001, 1.0, 0.0);
        tm.tick(1000.0, 2.0, 0.0);
        tm.tick(1040.0, 2.0, 0.0);
        assert!(tm.wob(1040.0).valid);
    }

    #[test]
    fn from_config_resolves_units_and_defaults() {
        let mut t = config::Telemetry::of_mode(TelemetryMode::MudPulse);
        t.wob_range_kn = 300.0;
        t.rms_range_g = 2.0;
        let c = TelemetryConfig::from_config(&t);
        assert_eq!(c.wob_range_n, 300e3);
        assert_eq!(c.rms_range_m_s2, 2.0 * 9.80665);
        assert_eq!((c.latency_s, c.stale_after_s), (3.0, 91.5));
        // Nothing built in code can make the ring huge or overflow the offsets.
        let mut huge = TelemetryConfig::mud_pulse();
        huge.bit_rate_bps = 1e12;
        assert_eq!(
            TelemetryChannel::new(huge).unwrap_err().field,
            "bit_rate_bps"
        );
        huge.bit_rate_bps = 4.0;
        huge.sync_bits = u32::MAX;
        huge.wob_bits = 32;
        assert!(TelemetryChannel::new(huge).is_ok());
        huge.latency_s = 1e9;
        assert_eq!(TelemetryChannel::new(huge).unwrap_err().field, "latency_s");
        let mut bad = TelemetryConfig::wired();
        bad.sample_interval_s = 0.0;
        let e = TelemetryChannel::new(bad).unwrap_err();
        assert_eq!(e.field, "sample_interval_s");
        assert!(
            e.to_string()
                .starts_with("telemetry sample_interval_s = 0 "),
            "{e}"
        );
    }
}
