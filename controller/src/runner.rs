//! The controller's per-sample logic, free of iceoryx2 and of clocks: turn a
//! [`PlantSample`] into an [`Observation`], decide whether this sample is a
//! control step, run the law, and build the [`Command`] that answers it.
//! The process ([`crate::ipc`]) feeds it samples with their receive time and
//! publishes what it returns.
//!
//! Control steps are scheduled in simulated time (the plant's clock), not on
//! the wall clock, so a real-time run and a lockstep run of the same plant
//! call the law at the same simulated instants: the first sample at or past
//! each multiple of the control period is answered. The plant publishes a
//! sample every tick in both modes; in lockstep it waits at each control
//! boundary for the command answering that tick, so the boundary sample is
//! always the newest one and is never lost.
//!
//! Nothing here allocates after [`Runner::new`]; the latency histogram has
//! fixed bounds and saturates instead of growing.
//!
//! ```
//! use surfvib_controller::law::{by_name, LawArgs};
//! use surfvib_controller::runner::Runner;
//! use surfvib_shared::wire::{PlantSample, FLAG_LOCKSTEP, PROTOCOL_VERSION};
//! let law = by_name("fixed", &LawArgs::default()).unwrap();
//! let mut runner = Runner::new(law, 0.1);
//! let sample = PlantSample { protocol_version: PROTOCOL_VERSION, flags: FLAG_LOCKSTEP, ..PlantSample::default() };
//! let step = runner.on_sample(&sample, 1_000).unwrap();
//! assert_eq!(step.command.unwrap().answers_tick, 0);
//! ```

use hdrhistogram::Histogram;
use surfvib_shared::report::controller::SampleLatency;
use surfvib_shared::wire::{
    Command, PlantSample, FLAG_DOWNHOLE_RMS_VALID, FLAG_ENVELOPE, FLAG_FINAL, FLAG_WATCHDOG,
    FLAG_WOB_VALID, PROTOCOL_VERSION,
};

use crate::law::{ControlLaw, Delivered, Envelope, Observation};

/// Slack when comparing simulated times, s (ticks are >= 1e-4 s apart).
const TIME_EPS: f64 = 1e-6;
/// Largest latency the histogram holds, ns (larger values are clamped).
const LATENCY_MAX_NS: u64 = 100_000_000_000;

/// What one sample asked of the process.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Step {
    /// Publish this (its `send_time_ns` is filled in by the caller).
    pub command: Option<Command>,
    /// The plant marked this sample as its last: the run is over.
    pub last: bool,
    /// The tick went backwards: the plant restarted; the previous tick.
    pub restarted_from: Option<u64>,
}

/// A sample the controller must not act on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SampleError {
    /// The plant speaks another protocol version.
    Version { plant: u32 },
}

impl std::fmt::Display for SampleError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            SampleError::Version { plant } => write!(
                f,
                "protocol version mismatch: the plant sends version {plant}, this controller speaks version {PROTOCOL_VERSION}"
            ),
        }
    }
}

/// Counters of a run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Counts {
    /// Samples received.
    pub samples_seen: u64,
    /// Samples the plant published that never reached us (gaps in the tick
    /// sequence; the plant publishes every tick). In lockstep most are
    /// missed by design: between two boundaries the plant runs ahead.
    pub samples_missed: u64,
    /// Commands built (= published by the process).
    pub commands_sent: u64,
    /// Times the tick went backwards.
    pub plant_restarts: u64,
}

/// The controller's state between samples.
pub struct Runner {
    law: Box<dyn ControlLaw>,
    period_s: f64,
    next_due_s: f64,
    last_tick: Option<u64>,
    /// Sim time of the newest sample, s.
    last_time_s: f64,
    seq: u64,
    counts: Counts,
    latency_ns: Histogram<u64>,
}

impl Runner {
    /// A runner calling `law` every `period_s` of simulated time.
    pub fn new(law: Box<dyn ControlLaw>, period_s: f64) -> Runner {
        Runner {
            law,
            period_s,
            next_due_s: 0.0,
            last_tick: None,
            last_time_s: 0.0,
            seq: 0,
            counts: Counts::default(),
            latency_ns: Histogram::new_with_bounds(1, LATENCY_MAX_NS, 3)
                .expect("constant histogram bounds are valid"),
        }
    }

    /// The law's name.
    pub fn law_name(&self) -> &'static str {
        self.law.name()
    }

    pub fn counts(&self) -> Counts {
        self.counts
    }

    /// The newest sample's tick and sim time (s), if any came.
    pub fn last_sample(&self) -> Option<(u64, f64)> {
        self.last_tick.map(|t| (t, self.last_time_s))
    }

    /// Plant-to-controller latency of every sample received, ns.
    pub fn latency_ns(&self) -> &Histogram<u64> {
        &self.latency_ns
    }

    /// Handles one sample received at `received_ns` (CLOCK_MONOTONIC).
    pub fn on_sample(&mut self, s: &PlantSample, received_ns: u64) -> Result<Step, SampleError> {
        if s.protocol_version != PROTOCOL_VERSION {
            return Err(SampleError::Version {
                plant: s.protocol_version,
            });
        }
        self.latency_ns
            .saturating_record(received_ns.saturating_sub(s.send_time_ns).max(1));
        self.counts.samples_seen += 1;
        let last = s.flags & FLAG_FINAL != 0;

        let mut restarted_from = None;
        match self.last_tick {
            Some(prev) if s.tick < prev => {
                // A new plant under the same instance: start the schedule over.
                restarted_from = Some(prev);
                self.counts.plant_restarts += 1;
                self.next_due_s = 0.0;
            }
            Some(prev) => self.counts.samples_missed += (s.tick - prev).saturating_sub(1),
            None => {}
        }
        self.last_tick = Some(s.tick);
        self.last_time_s = s.sim_time_s;

        let due = s.sim_time_s + TIME_EPS >= self.next_due_s;
        // The last sample needs no answer: the plant has stopped.
        let control = due && !last;
        if due {
            let periods = ((s.sim_time_s + TIME_EPS) / self.period_s).floor();
            self.next_due_s = (periods + 1.0) * self.period_s;
        }
        let obs = observation(s);
        self.law.observe(&obs, last);
        let command = control.then(|| self.law.decide(&obs)).flatten().map(|set| {
            self.seq += 1;
            self.counts.commands_sent += 1;
            Command {
                protocol_version: PROTOCOL_VERSION,
                enable: u32::from(set.enable),
                seq: self.seq,
                answers_tick: s.tick,
                amplitude_n: set.amplitude_n,
                frequency_hz: set.frequency_hz,
                send_time_ns: 0,
                sample_send_time_ns: s.send_time_ns,
            }
        });
        Ok(Step {
            command,
            last,
            restarted_from,
        })
    }
}

/// What the law sees of a sample.
pub fn observation(s: &PlantSample) -> Observation {
    Observation {
        tick: s.tick,
        time_s: s.sim_time_s,
        hook_load_n: s.hook_load_n,
        surface_accel_m_s2: s.surface_accel_m_s2,
        surface_rms_m_s2: s.surface_rms_m_s2,
        wob: Delivered {
            value: s.wob_n,
            age_s: s.wob_age_s,
            valid: s.flags & FLAG_WOB_VALID != 0,
        },
        downhole_rms: Delivered {
            value: s.downhole_rms_m_s2,
            age_s: s.downhole_rms_age_s,
            valid: s.flags & FLAG_DOWNHOLE_RMS_VALID != 0,
        },
        applied_amplitude_n: s.applied_amplitude_n,
        applied_frequency_hz: s.applied_frequency_hz,
        watchdog_tripped: s.flags & FLAG_WATCHDOG != 0,
        rejected_commands: s.rejected_commands,
        envelope: (s.flags & FLAG_ENVELOPE != 0).then_some(Envelope {
            stroke_m: s.envelope_stroke_m,
            max_speed_m_s: s.envelope_max_speed_m_s,
            max_force_n: s.envelope_max_force_n,
            max_power_w: s.envelope_max_power_w,
            impedance_n_s_m: s.top_impedance_n_s_m,
        }),
        last_command_seq: s.last_command_seq,
        sent_ns: s.send_time_ns,
    }
}

/// Percentiles of a nanosecond histogram in microseconds, as the reports
/// write them: `{p50, p90, p99, p999, max, count}` (all `None` when empty).
pub fn percentiles_us(h: &Histogram<u64>) -> SampleLatency {
    if h.is_empty() {
        return SampleLatency::default();
    }
    let us = |ns: u64| Some(ns as f64 / 1e3);
    SampleLatency {
        p50: us(h.value_at_quantile(0.5)),
        p90: us(h.value_at_quantile(0.9)),
        p99: us(h.value_at_quantile(0.99)),
        p999: us(h.value_at_quantile(0.999)),
        max: us(h.max()),
        count: h.len(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::law::{by_name, LawArgs};
    use surfvib_shared::wire::FLAG_LOCKSTEP;

    fn runner() -> Runner {
        Runner::new(by_name("fixed", &LawArgs::default()).unwrap(), 0.1)
    }

    fn sample(tick: u64, flags: u32) -> PlantSample {
        PlantSample {
            protocol_version: PROTOCOL_VERSION,
            flags,
            tick,
            sim_time_s: tick as f64 * 1e-3,
            send_time_ns: 1_000,
            ..PlantSample::default()
        }
    }

    #[test]
    fn real_time_commands_once_per_period_in_sim_time() {
        let mut r = runner();
        let mut answered = Vec::new();
        for tick in 0..=350 {
            let step = r.on_sample(&sample(tick, 0), 3_000).unwrap();
            if let Some(c) = step.command {
                answered.push(c.answers_tick);
                assert_eq!(c.seq, answered.len() as u64);
                assert_eq!(c.sample_send_time_ns, 1_000);
            }
        }
        assert_eq!(answered, [0, 100, 200, 300]);
        assert_eq!(r.counts().samples_seen, 351);
        assert_eq!(r.counts().samples_missed, 0);
        assert_eq!(r.latency_ns().len(), 351);
        assert_eq!(r.latency_ns().max(), 2_000);
    }

    #[test]
    fn a_missed_boundary_sample_is_answered_by_the_next_one() {
        let mut r = runner();
        r.on_sample(&sample(99, 0), 0).unwrap();
        let step = r.on_sample(&sample(103, 0), 0).unwrap();
        assert_eq!(step.command.unwrap().answers_tick, 103);
        assert_eq!(r.counts().samples_missed, 3);
        assert!(r.on_sample(&sample(104, 0), 0).unwrap().command.is_none());
    }

    #[test]
    fn lockstep_answers_the_boundaries_but_not_the_last_sample() {
        let mut r = runner();
        let mut answered = Vec::new();
        for tick in (0..=300).step_by(50) {
            let flags = if tick == 300 {
                FLAG_LOCKSTEP | FLAG_FINAL
            } else {
                FLAG_LOCKSTEP
            };
            let step = r.on_sample(&sample(tick, flags), 0).unwrap();
            assert_eq!(step.last, tick == 300);
            answered.extend(step.command.map(|c| c.answers_tick));
        }
        assert_eq!(answered, [0, 100, 200]);
        assert_eq!(r.counts().commands_sent, 3);
        assert_eq!(r.counts().samples_missed, 6 * 49);
    }

    #[test]
    fn a_tick_going_backwards_is_a_restart() {
        let mut r = runner();
        r.on_sample(&sample(500, 0), 0).unwrap();
        let step = r.on_sample(&sample(0, 0), 0).unwrap();
        assert_eq!(step.restarted_from, Some(500));
        assert_eq!(step.command.unwrap().answers_tick, 0);
        assert_eq!(r.counts().plant_restarts, 1);
    }

    #[test]
    fn another_protocol_version_is_refused_by_name() {
        let mut r = runner();
        let mut s = sample(0, 0);
        s.protocol_version = PROTOCOL_VERSION + 1;
        let e = r.on_sample(&s, 0).unwrap_err();
        let msg = e.to_string();
        assert!(
            msg.contains(&format!("version {}", PROTOCOL_VERSION + 1)),
            "{msg}"
        );
        assert!(
            msg.contains(&format!("version {PROTOCOL_VERSION}")),
            "{msg}"
        );
        assert_eq!(r.counts().samples_seen, 0);
    }

    #[test]
    fn observation_carries_validity_and_ages() {
        let mut s = sample(7, FLAG_WOB_VALID | FLAG_WATCHDOG);
        s.wob_n = 50e3;
        s.wob_age_s = 12.0;
        s.downhole_rms_m_s2 = 3.0;
        let o = observation(&s);
        assert!(o.wob.valid && !o.downhole_rms.valid && o.watchdog_tripped);
        assert_eq!((o.wob.value, o.wob.age_s, o.tick), (50e3, 12.0, 7));
    }
}
