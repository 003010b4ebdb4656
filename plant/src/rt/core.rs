//! The plant's per-tick logic with no I/O: what a tick does to the model,
//! the actuator, the watchdog and the telemetry, and the sample and ground
//! truth it produces. The real-time loop ([`super::tick_loop`]) wraps it with
//! iceoryx2 ports, clocks and the recorder; replay drives the same code from
//! a recording, which is why a lockstep or real-time run can be re-run bit
//! for bit.
//!
//! Determinism: everything here depends only on the commands (their
//! contents and the tick after which they arrived) and on simulated time.
//! The watchdog therefore runs on simulated time in both modes (in real time
//! simulated time follows the wall clock tick by tick, and a slip is counted
//! separately), and staleness is judged against the last published tick.

use surfvib_shared::grade::{self, Grade};
use surfvib_shared::units::STANDARD_GRAVITY;
use surfvib_shared::wire::{self, Command, GroundTruth, PlantSample, PROTOCOL_VERSION};

use super::actuator::Actuator;
use super::metrics::Running;
use super::surface::RunningRms;
use super::watchdog::Watchdog;
use crate::model::telemetry::Telemetry;
use crate::model::Model;
use crate::offline::NEAR_BIT_SPAN;

/// The settings the per-tick logic depends on.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CoreSettings {
    /// Tick period, ns.
    pub tick_ns: u64,
    /// No fresh command for this long (simulated time) -> safe state, ns.
    pub watchdog_ns: u64,
    /// Samples carry FLAG_LOCKSTEP.
    pub lockstep: bool,
    /// WOB and ROP statistics start after this tick.
    pub settle_ticks: u64,
    /// Kickoff and landing MD for the ground truth's sections (None: thirds).
    pub sections: Option<(f64, f64)>,
}

/// What became of a command.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CommandOutcome {
    Applied,
    /// Out of the actuator's limits or not finite: counted, the last good one stays.
    Rejected,
    /// Built by a peer of another protocol version.
    WrongVersion,
    /// An answer to a sample older than the watchdog time, or a repeat.
    Stale,
}

/// Counters and statistics of a run.
#[derive(Debug, Clone, Copy, Default)]
pub struct CoreStats {
    pub commands_applied: u64,
    pub commands_rejected: u64,
    pub commands_wrong_version: u64,
    pub commands_stale: u64,
    pub wob: Running,
    pub rop: Running,
    pub rms_max_m_s2: f64,
    pub time_in_grade_s: [f64; grade::COUNT],
}

/// The near-bit nodes and the section boundaries for the ground truth.
#[derive(Debug, Clone, Copy)]
struct Layout {
    near_bit_from: usize,
    upper_end: usize,
    middle_end: usize,
}

impl Layout {
    fn new(model: &Model, sections: Option<(f64, f64)>) -> Layout {
        let md = &model.grid().md;
        let n = md.len();
        let bit = md[n - 1];
        let near_bit_from = md
            .iter()
            .position(|&m| m >= bit - NEAR_BIT_SPAN)
            .unwrap_or(n - 1);
        let (a, b) = sections.unwrap_or((bit / 3.0, 2.0 * bit / 3.0));
        let upper_end = md.iter().position(|&m| m > a).unwrap_or(n);
        let middle_end = md.iter().position(|&m| m > b).unwrap_or(n).max(upper_end);
        Layout {
            near_bit_from,
            upper_end,
            middle_end,
        }
    }
}

/// RMS readings derived from the model's sensors, refreshed only when the
/// sensors recompute their window (every window/20).
#[derive(Debug, Clone, Copy, Default)]
struct RmsReadings {
    seen_update: u64,
    near_bit: f64,
    max: f64,
    max_at: usize,
    sections: [f64; 3],
}

/// The plant between ticks.
pub struct PlantCore {
    model: Model,
    telemetry: Telemetry,
    actuator: Actuator,
    watchdog: Watchdog,
    surface_rms: RunningRms,
    layout: Layout,
    rms: RmsReadings,
    s: CoreSettings,
    tick_s: f64,
    steps_per_tick: u64,
    last_seq: u64,
    last_send_ns: u64,
    /// The last tick whose sample was produced (commands arrive after it).
    last_tick: u64,
    stats: CoreStats,
}

impl PlantCore {
    /// `model` must divide a tick into a whole number of solver steps.
    pub fn new(
        model: Model,
        telemetry: Telemetry,
        actuator: Actuator,
        s: CoreSettings,
    ) -> PlantCore {
        let tick_s = s.tick_ns as f64 * 1e-9;
        PlantCore {
            steps_per_tick: (tick_s / model.dt()).round() as u64,
            surface_rms: RunningRms::new((1e9 / s.tick_ns as f64).round() as usize),
            watchdog: Watchdog::new(s.watchdog_ns),
            layout: Layout::new(&model, s.sections),
            rms: RmsReadings {
                seen_update: u64::MAX,
                ..RmsReadings::default()
            },
            model,
            telemetry,
            actuator,
            s,
            tick_s,
            last_seq: 0,
            last_send_ns: 0,
            last_tick: 0,
            stats: CoreStats::default(),
        }
    }

    /// A command that arrived after the last produced sample; it takes effect
    /// at the next tick boundary.
    pub fn command(&mut self, c: &Command) -> CommandOutcome {
        if c.protocol_version != PROTOCOL_VERSION {
            self.stats.commands_wrong_version += 1;
            self.stats.commands_rejected += 1;
            return CommandOutcome::WrongVersion;
        }
        // Stale: an answer to a sample older than the watchdog time (a
        // controller that hung and woke up sends what it meant long ago), or
        // a repeat of a command already seen. A lower sequence number sent
        // later than the last command is a restarted controller, not stale.
        let age_ns = self.last_tick.saturating_sub(c.answers_tick) * self.s.tick_ns;
        let repeat = c.seq <= self.last_seq && c.send_time_ns <= self.last_send_ns;
        if age_ns > self.s.watchdog_ns || repeat {
            self.stats.commands_stale += 1;
            return CommandOutcome::Stale;
        }
        match self
            .actuator
            .command(c.enable != 0, c.amplitude_n, c.frequency_hz)
        {
            Ok(()) => {
                self.stats.commands_applied += 1;
                self.last_seq = c.seq;
                self.last_send_ns = c.send_time_ns;
                self.watchdog.feed(self.last_tick * self.s.tick_ns);
                CommandOutcome::Applied
            }
            Err(_) => {
                self.stats.commands_rejected += 1;
                CommandOutcome::Rejected
            }
        }
    }

    /// Tick `k`: watchdog, actuator, `period / dt` solver steps (none at tick
    /// 0, the initial state), sensors and telemetry. Returns the sample (its
    /// `send_time_ns` is left 0 for the caller) and the ground truth.
    pub fn tick(&mut self, k: u64, last: bool) -> (PlantSample, GroundTruth) {
        let tripped = self.watchdog.check(k * self.s.tick_ns, self.s.tick_ns);
        if tripped {
            self.actuator.safe();
        }
        let (amplitude, frequency) = self.actuator.advance(self.tick_s);
        self.model.set_excitation(amplitude, frequency);
        if k > 0 {
            self.model.run_steps(self.steps_per_tick);
        }
        let out = self.model.outputs();
        let surface_rms = self.surface_rms.push(out.surface_acceleration);
        self.refresh_rms();
        let RmsReadings {
            near_bit,
            max,
            max_at,
            sections,
            ..
        } = self.rms;
        let grade = Grade::from_rms_g(max / STANDARD_GRAVITY);

        // Downhole values reach the surface through the telemetry channel.
        let sim_time_s = k as f64 * self.tick_s;
        self.telemetry.tick(sim_time_s, out.wob, near_bit);
        let wob = self.telemetry.wob(sim_time_s);
        let downhole_rms = self.telemetry.downhole_rms(sim_time_s);
        let mut flags = 0;
        if wob.valid {
            flags |= wire::FLAG_WOB_VALID;
        }
        if downhole_rms.valid {
            flags |= wire::FLAG_DOWNHOLE_RMS_VALID;
        }
        if tripped {
            flags |= wire::FLAG_WATCHDOG;
        }
        if self.s.lockstep {
            flags |= wire::FLAG_LOCKSTEP;
        }
        if last {
            flags |= wire::FLAG_FINAL;
        }
        let sample = PlantSample {
            protocol_version: PROTOCOL_VERSION,
            flags,
            tick: k,
            sim_time_s,
            send_time_ns: 0,
            hook_load_n: out.hook_load,
            surface_accel_m_s2: out.surface_acceleration,
            surface_rms_m_s2: surface_rms,
            wob_n: if wob.valid { wob.value } else { 0.0 },
            wob_age_s: finite_age(wob.age_s),
            downhole_rms_m_s2: if downhole_rms.valid {
                downhole_rms.value
            } else {
                0.0
            },
            downhole_rms_age_s: finite_age(downhole_rms.age_s),
            applied_amplitude_n: amplitude,
            applied_frequency_hz: frequency,
            applied_phase_rad: out.phase,
            last_command_seq: self.last_seq,
            rejected_commands: self.stats.commands_rejected,
        };
        let truth = GroundTruth {
            protocol_version: PROTOCOL_VERSION,
            grade: u32::from(grade.number()),
            tick: k,
            sim_time_s,
            wob_n: out.wob,
            rop_m_s: out.rop,
            bit_depth_m: out.bit_depth,
            rms_max_m_s2: max,
            rms_max_md_m: self.model.grid().md[max_at],
            section_rms_max_m_s2: sections,
        };
        if k > 0 {
            self.stats.time_in_grade_s[grade.index()] += self.tick_s;
        }
        self.stats.rms_max_m_s2 = self.stats.rms_max_m_s2.max(max);
        if k > self.s.settle_ticks {
            self.stats.wob.add(out.wob);
            self.stats.rop.add(out.rop);
        }
        self.last_tick = k;
        (sample, truth)
    }

    /// Rescans the per-node running RMS when the sensors have recomputed it.
    fn refresh_rms(&mut self) {
        let sensors = self.model.sensors();
        if sensors.updates() == self.rms.seen_update {
            return;
        }
        let rms = sensors.window_rms();
        let near_bit = rms[self.layout.near_bit_from..]
            .iter()
            .copied()
            .fold(0.0, f64::max);
        let (mut max, mut max_at) = (0.0, 0);
        for (i, &r) in rms.iter().enumerate() {
            if r > max {
                max = r;
                max_at = i;
            }
        }
        let section = |a: usize, b: usize| rms[a..b].iter().copied().fold(0.0, f64::max);
        let n = rms.len();
        self.rms = RmsReadings {
            seen_update: sensors.updates(),
            near_bit,
            max,
            max_at,
            sections: [
                section(0, self.layout.upper_end),
                section(self.layout.upper_end, self.layout.middle_end),
                section(self.layout.middle_end, n),
            ],
        };
    }

    pub fn stats(&self) -> &CoreStats {
        &self.stats
    }

    pub fn watchdog(&self) -> &Watchdog {
        &self.watchdog
    }

    pub fn tick_s(&self) -> f64 {
        self.tick_s
    }
}

/// Ages travel as finite numbers: "never delivered" is sent as the largest
/// f64 (the validity flag says the rest).
#[inline]
fn finite_age(age: f64) -> f64 {
    if age.is_finite() {
        age
    } else {
        f64::MAX
    }
}
