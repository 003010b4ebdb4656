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
//!
//! Scenario events (`[[scenario.events]]`, [`PlantCore::set_scenario`]) are
//! applied here too, at the start of the tick that triggers them, so a live
//! run and its replay apply them identically. Everything an event needs is
//! built when the scenario is set (telemetry channels included); firing one
//! allocates nothing. The launcher's events (`controller_kill`,
//! `controller_hang`) are ignored here.

use surfvib_shared::config::TelemetryMode;
use surfvib_shared::grade::{self, Grade};
use surfvib_shared::scenario::{self, Action, FaultSpec, Sensor};
use surfvib_shared::units::{kn_to_n, STANDARD_GRAVITY};
use surfvib_shared::wire::{self, Command, GroundTruth, PlantSample, PROTOCOL_VERSION};

use super::actuator::{Actuator, Rejection};
use super::clock::Stamp;
use super::metrics::Running;
use super::saturation::SaturationEvents;
use super::stages::{Laps, Stage, TickTimes, CORE};
use super::surface::RunningRms;
use super::watchdog::Watchdog;
use crate::model::solver::Divergence;
use crate::model::telemetry::{Delivered, TelemetryChannel, TelemetryConfig};
use crate::model::timeline::{self, Effect, Physical, Timeline};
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
    /// Refused (why: the [`Refusal`]): counted, the last good one stays.
    Rejected(Refusal),
    /// Built by a peer of another protocol version.
    WrongVersion,
    /// An answer to a sample older than the watchdog time, or a repeat.
    Stale,
    /// Lost to a scenario's `command_loss` window: never reached the plant.
    Lost,
}

/// Most scenario events [`PlantCore::fired`] lists for one tick (more in
/// one tick are applied all the same, but not listed).
pub const MAX_FIRED_PER_TICK: usize = timeline::MAX_FIRED_PER_CALL;

/// Why a command of the right protocol version was refused.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Refusal {
    /// NaN or infinite amplitude or frequency.
    NotFinite,
    /// Amplitude negative or above the limit.
    AmplitudeOutOfRange,
    /// Frequency outside the limits (only checked when enabled).
    FrequencyOutOfRange,
    /// `enable` neither 0 nor 1.
    BadEnable,
    /// `answers_tick` after the last sample sent.
    FutureTick,
}

impl From<Rejection> for Refusal {
    fn from(r: Rejection) -> Refusal {
        match r {
            Rejection::NotFinite => Refusal::NotFinite,
            Rejection::AmplitudeOutOfRange => Refusal::AmplitudeOutOfRange,
            Rejection::FrequencyOutOfRange => Refusal::FrequencyOutOfRange,
        }
    }
}

/// Commands the actuator refused, by reason (their sum plus the
/// wrong-version ones is [`CoreStats::commands_rejected`]).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Rejections {
    /// NaN or infinite amplitude or frequency.
    pub not_finite: u64,
    /// Amplitude negative or above the limit.
    pub amplitude_out_of_range: u64,
    /// Frequency outside the limits (only checked when enabled).
    pub frequency_out_of_range: u64,
    /// `enable` neither 0 nor 1.
    pub bad_enable: u64,
    /// `answers_tick` after the last sample sent: it answers nothing yet.
    pub future_tick: u64,
}

impl Rejections {
    fn count(&mut self, r: Refusal) {
        match r {
            Refusal::NotFinite => self.not_finite += 1,
            Refusal::AmplitudeOutOfRange => self.amplitude_out_of_range += 1,
            Refusal::FrequencyOutOfRange => self.frequency_out_of_range += 1,
            Refusal::BadEnable => self.bad_enable += 1,
            Refusal::FutureTick => self.future_tick += 1,
        }
    }
}

/// Counters and statistics of a run.
#[derive(Debug, Clone, Copy, Default)]
pub struct CoreStats {
    pub commands_applied: u64,
    /// Refused: out of the actuator's limits, not finite, or of another
    /// protocol version.
    pub commands_rejected: u64,
    /// The actuator's refusals by reason.
    pub rejections: Rejections,
    pub commands_wrong_version: u64,
    pub commands_stale: u64,
    /// Commands lost to a `command_loss` window.
    pub commands_lost: u64,
    /// Commands a controller sent that never reached the plant: gaps in
    /// `seq` (which rises by one per command), i.e. the subscriber's buffer
    /// overflowed between two ticks.
    pub commands_overwritten: u64,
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

/// What a scenario event does outside the model (the model's part is the
/// shared [`Timeline`]'s), made ready to apply without allocating.
enum PlantEvent {
    /// The new channel, swapped in when the event fires (the old one takes
    /// its place and is dropped with the core).
    Telemetry(Box<TelemetryChannel>),
    Dropout(f64),
    Fault {
        sensor: usize,
        spec: FaultSpec,
        duration: Option<f64>,
    },
    DriveLimits(scenario::DriveLimitKeys),
    CommandLoss(f64),
    /// The launcher's (controller_kill, controller_hang).
    Ignored,
}

/// Sensor slots for faults.
const WOB: usize = 0;
const DOWNHOLE_RMS: usize = 1;
const HOOK_LOAD: usize = 2;
const SURFACE_ACCEL: usize = 3;

fn slot(s: Sensor) -> usize {
    match s {
        Sensor::Wob => WOB,
        Sensor::DownholeRms => DOWNHOLE_RMS,
        Sensor::HookLoad => HOOK_LOAD,
        Sensor::SurfaceAccel => SURFACE_ACCEL,
    }
}

/// splitmix64: a tiny deterministic generator (any seed, 0 included).
#[derive(Debug, Clone, Copy)]
struct SplitMix64(u64);

impl SplitMix64 {
    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    /// Uniform in (0, 1].
    fn uniform(&mut self) -> f64 {
        ((self.next_u64() >> 11) as f64 + 1.0) * (1.0 / (1u64 << 53) as f64)
    }

    /// Standard normal (Box-Muller, one draw per call).
    fn gaussian(&mut self) -> f64 {
        let (u1, u2) = (self.uniform(), self.uniform());
        (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    }
}

/// A sensor fault in force.
#[derive(Debug, Clone, Copy)]
struct ActiveFault {
    spec: FaultSpec,
    /// Sim time it ends, s (infinite: never).
    until: f64,
    /// Stuck: the value read.
    stuck: f64,
    rng: SplitMix64,
}

/// The last delivered values of a replaced telemetry channel: they keep
/// their age until the new channel delivers its own.
#[derive(Debug, Clone, Copy)]
struct Carried {
    wob: Delivered,
    rms: Delivered,
    /// When the channel was replaced, s.
    t: f64,
}

/// What the scenario's events have set in force outside the model.
struct Signals {
    faults: [Option<ActiveFault>; 4],
    /// The last reading of each sensor (what a stuck sensor keeps).
    last_reading: [f64; 4],
    dropout_until: Option<f64>,
    loss_from: f64,
    loss_until: f64,
    carried: Option<Carried>,
}

impl Signals {
    fn none() -> Signals {
        Signals {
            faults: [None; 4],
            last_reading: [0.0; 4],
            dropout_until: None,
            loss_from: f64::INFINITY,
            loss_until: f64::NEG_INFINITY,
            carried: None,
        }
    }

    /// Sensor `s` reads `x` truly at `t`: what it reports.
    #[inline]
    fn read(&mut self, s: usize, t: f64, x: f64) -> f64 {
        let out = match &mut self.faults[s] {
            None => x,
            Some(f) if t >= f.until => {
                self.faults[s] = None;
                x
            }
            Some(f) => match f.spec {
                FaultSpec::Bias { offset } => x + offset,
                FaultSpec::Stuck { .. } => f.stuck,
                FaultSpec::Noise { std, .. } => x + std * f.rng.gaussian(),
            },
        };
        self.last_reading[s] = out;
        out
    }

    fn in_loss(&self, t: f64) -> bool {
        t >= self.loss_from && t < self.loss_until
    }

    /// Applies a non-physical event at `t`.
    fn apply(
        &mut self,
        event: &mut PlantEvent,
        t: f64,
        telemetry: &mut TelemetryChannel,
        actuator: &mut Actuator,
        tick_s: f64,
    ) {
        match event {
            PlantEvent::Telemetry(new) => {
                let carried = Carried {
                    wob: telemetry.wob(t),
                    rms: telemetry.downhole_rms(t),
                    t,
                };
                // Keep what the old channel delivered unless it was itself
                // still showing values carried from an earlier one.
                self.carried = Some(match self.carried {
                    Some(c) if !carried.wob.age_s.is_finite() => c,
                    _ => carried,
                });
                std::mem::swap(telemetry, new);
                let dropout = self.dropout_until.is_some();
                if telemetry.config().mode == TelemetryMode::MudPulse && t > 0.0 {
                    // A fresh channel counts frames from t = 0: bring its
                    // frame clock to now with the receiver off, so that
                    // nothing "sent" before the switch arrives.
                    telemetry.set_dropout(true);
                    telemetry.tick(
                        t - tick_s,
                        self.last_reading[WOB],
                        self.last_reading[DOWNHOLE_RMS],
                    );
                }
                telemetry.set_dropout(dropout);
            }
            PlantEvent::Dropout(d) => {
                let until = t + *d;
                self.dropout_until = Some(self.dropout_until.map_or(until, |u| u.max(until)));
                telemetry.set_dropout(true);
            }
            PlantEvent::Fault {
                sensor,
                spec,
                duration,
            } => {
                let (stuck, seed) = match *spec {
                    FaultSpec::Stuck { value } => (value.unwrap_or(self.last_reading[*sensor]), 0),
                    FaultSpec::Noise { seed, .. } => (0.0, seed),
                    FaultSpec::Bias { .. } => (0.0, 0),
                };
                self.faults[*sensor] = Some(ActiveFault {
                    spec: *spec,
                    until: duration.map_or(f64::INFINITY, |d| t + d),
                    stuck,
                    rng: SplitMix64(seed),
                });
            }
            PlantEvent::DriveLimits(l) => {
                let mut limits = actuator.limits;
                if let Some(x) = l.max_amplitude_kn {
                    limits.max_amplitude = kn_to_n(x);
                }
                if let Some(x) = l.min_frequency_hz {
                    limits.min_frequency = x;
                }
                if let Some(x) = l.max_frequency_hz {
                    limits.max_frequency = x;
                }
                if let Some(x) = l.amplitude_rate_kn_per_s {
                    limits.amplitude_rate = kn_to_n(x);
                }
                if let Some(x) = l.frequency_rate_hz_per_s {
                    limits.frequency_rate = x;
                }
                actuator.set_limits(limits);
            }
            PlantEvent::CommandLoss(d) => {
                if !(t >= self.loss_from && t < self.loss_until) {
                    self.loss_from = t;
                }
                self.loss_until = self.loss_until.max(t + *d);
            }
            PlantEvent::Ignored => {}
        }
    }
}

/// The plant between ticks.
pub struct PlantCore {
    model: Model,
    telemetry: TelemetryChannel,
    actuator: Actuator,
    watchdog: Watchdog,
    surface_rms: RunningRms,
    layout: Layout,
    rms: RmsReadings,
    s: CoreSettings,
    tick_s: f64,
    steps_per_tick: u64,
    last_seq: u64,
    /// `answers_tick` of the last command applied.
    last_answered: u64,
    /// `seq` of the last command received of this protocol version.
    last_seen_seq: u64,
    /// The last tick whose sample was produced (commands arrive after it).
    last_tick: u64,
    stats: CoreStats,
    /// The scenario's events; the physics they change is applied by it.
    timeline: Timeline<PlantEvent>,
    signals: Signals,
    /// The tick at which the model's state was found not finite, and where.
    diverged: Option<(u64, Divergence)>,
    /// Fault injection: a NaN put into one node's velocity at this tick.
    poison_tick: Option<u64>,
    saturation: SaturationEvents,
    /// The last tick's time per stage (only read by the loops' metrics).
    times: TickTimes,
}

/// Solver steps in one tick of `tick_s` for a model stepping `dt_s` (the
/// setup checks that the tick is a whole number of them).
pub fn steps_per_tick(tick_s: f64, dt_s: f64) -> u64 {
    (tick_s / dt_s).round() as u64
}

impl PlantCore {
    /// `model` must divide a tick into a whole number of solver steps.
    pub fn new(
        model: Model,
        telemetry: TelemetryChannel,
        actuator: Actuator,
        s: CoreSettings,
    ) -> PlantCore {
        let tick_s = s.tick_ns as f64 * 1e-9;
        PlantCore {
            steps_per_tick: steps_per_tick(tick_s, model.dt()),
            // The surface accelerometer's running RMS over the same window
            // as the string's (`numerics.rms_window_s`), one value per tick.
            surface_rms: RunningRms::new((model.rms_window_s() / tick_s).round().max(1.0) as usize),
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
            last_answered: 0,
            last_seen_seq: 0,
            last_tick: 0,
            stats: CoreStats::default(),
            timeline: Timeline::default(),
            signals: Signals::none(),
            diverged: None,
            poison_tick: None,
            saturation: SaturationEvents::new(),
            times: TickTimes::default(),
        }
    }

    /// Sets the scenario timeline (a validated config's
    /// `scenario.events`), before the first tick. Builds everything the
    /// events need now, so that applying them allocates nothing.
    pub fn set_scenario(&mut self, events: &[scenario::Event]) -> Result<(), String> {
        let mut prepared = Vec::with_capacity(events.len());
        for (i, e) in events.iter().enumerate() {
            let effect = match Physical::of(&e.action) {
                Some(p) => Effect::Physical(p),
                None => Effect::Other(match &e.action {
                    Action::Telemetry(t) => PlantEvent::Telemetry(Box::new(
                        TelemetryChannel::new(TelemetryConfig::from_config(t))
                            .map_err(|e| format!("scenario.events[{i}] (telemetry): {e}"))?,
                    )),
                    Action::TelemetryDropout { duration_s } => PlantEvent::Dropout(*duration_s),
                    Action::SensorFault(f) => PlantEvent::Fault {
                        sensor: slot(f.sensor),
                        spec: f.spec(),
                        duration: f.duration_s,
                    },
                    Action::ActuatorLimits(l) => PlantEvent::DriveLimits(*l),
                    Action::CommandLoss { duration_s } => PlantEvent::CommandLoss(*duration_s),
                    // The launcher's; and the physical ones, taken above.
                    _ => PlantEvent::Ignored,
                }),
            };
            prepared.push((e.trigger, effect));
        }
        let timeline = Timeline::new(prepared);
        self.model
            .reserve_friction_intervals(timeline.friction_events());
        self.timeline = timeline;
        Ok(())
    }

    /// Applies the events due at the start of tick `k` (sim time `t`).
    fn fire_events(&mut self, t: f64) {
        let signals = &mut self.signals;
        if let Some(until) = signals.dropout_until {
            if t >= until {
                signals.dropout_until = None;
                self.telemetry.set_dropout(false);
            }
        }
        let (telemetry, actuator, tick_s) = (&mut self.telemetry, &mut self.actuator, self.tick_s);
        self.timeline.fire(&mut self.model, t, 0.0, |_, event| {
            signals.apply(event, t, telemetry, actuator, tick_s)
        });
    }

    /// The indices (in the timeline) of the scenario events applied at the
    /// start of the last tick, in the order applied.
    pub fn fired(&self) -> &[u32] {
        self.timeline.fired()
    }

    /// The tick at which the model's state stopped being finite, and where;
    /// that tick's sample carries FLAG_FINAL and the run ends there.
    pub fn diverged(&self) -> Option<(u64, Divergence)> {
        self.diverged
    }

    /// Fault injection for tests: puts a NaN into the middle node's velocity
    /// at tick `k`, so the divergence guard can be seen to work.
    pub fn poison_at(&mut self, k: u64) {
        self.poison_tick = Some(k);
    }

    /// The vibrator saturation events of the last tick (kind and value;
    /// the rule is in [`super::saturation`]); empty without an envelope.
    pub fn saturation_events(&self) -> &[(crate::recording::EventKind, f64)] {
        self.saturation.events()
    }

    /// An `end` event has ended the run (its tick was the last, FLAG_FINAL).
    pub fn ended(&self) -> bool {
        self.timeline.ended()
    }

    /// Commands arriving now (after the last produced tick) are lost to a
    /// `command_loss` window; in lockstep the loop must not wait for them.
    pub fn commands_lost_now(&self) -> bool {
        self.signals.in_loss(self.last_tick as f64 * self.tick_s)
    }

    /// The actuator now (limits, target, applied setting).
    pub fn actuator(&self) -> &Actuator {
        &self.actuator
    }

    /// The model now.
    pub fn model(&self) -> &Model {
        &self.model
    }

    /// The telemetry channel now.
    pub fn telemetry(&self) -> &TelemetryChannel {
        &self.telemetry
    }

    /// Counts the commands missing before `seq`: a controller numbers its
    /// commands 1, 2, 3, ..., so a gap is commands that were overwritten in
    /// the subscriber's buffer. A lower seq is a restart; a jump beyond
    /// anything a buffer could lose is a controller's own numbering, not
    /// counted.
    fn count_overwritten(&mut self, seq: u64) {
        const MAX_GAP: u64 = 1 << 20;
        let gap = seq.wrapping_sub(self.last_seen_seq).wrapping_sub(1);
        if self.last_seen_seq > 0 && seq > self.last_seen_seq && gap <= MAX_GAP {
            self.stats.commands_overwritten += gap;
        }
        self.last_seen_seq = seq;
    }

    /// A command that arrived after the last produced sample; it takes effect
    /// at the next tick boundary.
    pub fn command(&mut self, c: &Command) -> CommandOutcome {
        if c.protocol_version == PROTOCOL_VERSION {
            self.count_overwritten(c.seq);
        }
        // Lost: it arrived during a command-loss window, or answers a
        // sample sent during one (so it was sent in it, whenever it comes).
        if self.commands_lost_now()
            || (c.answers_tick <= self.last_tick
                && self.signals.in_loss(c.answers_tick as f64 * self.tick_s))
        {
            self.stats.commands_lost += 1;
            return CommandOutcome::Lost;
        }
        if c.protocol_version != PROTOCOL_VERSION {
            self.stats.commands_wrong_version += 1;
            self.stats.commands_rejected += 1;
            return CommandOutcome::WrongVersion;
        }
        // Refused before the actuator: a flag that is not a flag, and an
        // answer to a sample not sent yet.
        if c.enable > 1 || c.answers_tick > self.last_tick {
            let why = if c.enable > 1 {
                Refusal::BadEnable
            } else {
                Refusal::FutureTick
            };
            self.stats.commands_rejected += 1;
            self.stats.rejections.count(why);
            return CommandOutcome::Rejected(why);
        }
        // Stale: an answer to a sample older than the watchdog time (a
        // controller that hung and woke up sends what it meant long ago), or
        // a repeat: a seq not above the last applied one that answers no
        // newer sample than that one did. A lower seq answering a newer
        // sample is a restarted controller, not stale. Both rules use only
        // what the plant checked itself (answers_tick <= last tick), so one
        // command with seq = u64::MAX cannot make every later one stale.
        let age_ns = (self.last_tick - c.answers_tick) * self.s.tick_ns;
        let repeat = c.seq <= self.last_seq && c.answers_tick <= self.last_answered;
        if age_ns > self.s.watchdog_ns || repeat {
            self.stats.commands_stale += 1;
            return CommandOutcome::Stale;
        }
        match self
            .actuator
            .command(c.enable == 1, c.amplitude_n, c.frequency_hz)
        {
            Ok(()) => {
                self.stats.commands_applied += 1;
                self.last_seq = c.seq;
                self.last_answered = c.answers_tick;
                self.watchdog.feed(self.last_tick * self.s.tick_ns);
                CommandOutcome::Applied
            }
            Err(why) => {
                let why = Refusal::from(why);
                self.stats.commands_rejected += 1;
                self.stats.rejections.count(why);
                CommandOutcome::Rejected(why)
            }
        }
    }

    /// Tick `k`: watchdog, actuator, `period / dt` solver steps (none at tick
    /// 0, the initial state), sensors and telemetry. Returns the sample (its
    /// `send_time_ns` is left 0 for the caller) and the ground truth.
    pub fn tick(&mut self, k: u64, last: bool) -> (PlantSample, GroundTruth) {
        let start = Stamp::now();
        let out = self.tick_in_cycles(k, last, start.cycles);
        self.close_times(&start, &Stamp::now());
        out
    }

    /// [`PlantCore::tick`] without reading the clock: its stages, timed from
    /// the cycle count `from`, stay in cycles until the caller, who stamps
    /// a span around the tick anyway, gives that span to
    /// [`PlantCore::close_times`]: two clock reads fewer per tick (the
    /// process loop read the clock five times a tick, 4% of the tick
    /// thread's time in a lockstep run under `perf record`).
    pub fn tick_in_cycles(&mut self, k: u64, last: bool, from: u64) -> (PlantSample, GroundTruth) {
        let mut laps = Laps::from_cycles(from);
        let sim_time_s = k as f64 * self.tick_s;
        self.fire_events(sim_time_s);
        let last = last || self.timeline.ended();
        let tripped = self.watchdog.check(k * self.s.tick_ns, self.s.tick_ns);
        if tripped {
            self.actuator.safe();
        }
        let (amplitude, frequency) = self.actuator.advance(self.tick_s);
        self.model.set_excitation(amplitude, frequency);
        self.times.set(Stage::Events, laps.lap());
        if k > 0 {
            if self.poison_tick == Some(k) {
                let (_, v) = self.model.state_mut();
                let mid = v.len() / 2;
                v[mid] = f64::NAN;
            }
            self.model.run_steps(self.steps_per_tick);
            // One pass over the velocities: a diverged state would put NaN
            // into every sample, report and record from here on.
            if self.diverged.is_none() && !self.model.state_is_finite() {
                self.diverged = self.model.divergence().map(|d| (k, d));
            }
        }
        self.times.set(Stage::Solver, laps.lap());
        let diverged = self.diverged.is_some();
        let last = last || diverged;
        // Reads only the model's sensors: its place among the readings
        // below changes nothing they give.
        self.refresh_rms();
        let RmsReadings {
            near_bit,
            max,
            max_at,
            sections,
            ..
        } = self.rms;
        let grade = Grade::from_rms_g(max / STANDARD_GRAVITY);
        self.times.set(Stage::Rms, laps.lap());
        let out = self.model.outputs();
        let tl = &mut self.signals;
        let surface_accel = tl.read(SURFACE_ACCEL, sim_time_s, out.surface_acceleration);
        let hook_load = tl.read(HOOK_LOAD, sim_time_s, out.hook_load);
        let surface_rms = self.surface_rms.push(surface_accel);

        // Downhole values (as the tool reads them) reach the surface through
        // the telemetry channel.
        let tl = &mut self.signals;
        let wob_read = tl.read(WOB, sim_time_s, out.wob);
        let rms_read = tl.read(DOWNHOLE_RMS, sim_time_s, near_bit);
        self.telemetry.tick(sim_time_s, wob_read, rms_read);
        let (mut wob, mut downhole_rms) = (
            self.telemetry.wob(sim_time_s),
            self.telemetry.downhole_rms(sim_time_s),
        );
        if let Some(c) = self.signals.carried {
            let stale_after = self.telemetry.config().stale_after_s;
            let carry = |now: Delivered, old: Delivered| {
                if now.age_s.is_finite() || !old.age_s.is_finite() {
                    return now;
                }
                let since = sim_time_s - c.t;
                Delivered {
                    value: old.value,
                    age_s: old.age_s + since,
                    valid: old.valid && since <= stale_after,
                }
            };
            wob = carry(wob, c.wob);
            downhole_rms = carry(downhole_rms, c.rms);
        }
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
        // The vibrator over this tick's steps.
        let mut vib = VibratorFields::default();
        if let Some(spec) = self.model.vibrator_spec() {
            let w = self.model.take_vibrator_window().unwrap_or_default();
            let state = self.model.vibrator_state().unwrap_or_default();
            let sat = self.model.vibrator_saturation().unwrap_or_default();
            self.saturation.tick(sim_time_s, w.binding, &sat, last);
            flags |= wire::FLAG_ENVELOPE;
            if w.binding != 0 {
                flags |= wire::FLAG_SATURATING;
            }
            vib = VibratorFields {
                stroke_used: state.stroke_used,
                stroke_peak: w.peak_stroke,
                limits: u32::from(w.binding),
                envelope: [spec.stroke, spec.max_speed, spec.max_force, spec.max_power],
            };
        }
        let sample = PlantSample {
            protocol_version: PROTOCOL_VERSION,
            flags,
            tick: k,
            sim_time_s,
            send_time_ns: 0,
            hook_load_n: hook_load,
            surface_accel_m_s2: surface_accel,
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
            stroke_used_m: vib.stroke_used,
            stroke_peak_m: vib.stroke_peak,
            vibrator_limits: vib.limits,
            reserved: 0,
            envelope_stroke_m: vib.envelope[0],
            envelope_max_speed_m_s: vib.envelope[1],
            envelope_max_force_n: vib.envelope[2],
            envelope_max_power_w: vib.envelope[3],
            top_impedance_n_s_m: self.model.top_impedance(),
        };
        self.times.set(Stage::Sensors, laps.lap());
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
        if diverged {
            // The last sample ends the run (FLAG_FINAL); what it carries must
            // stay numbers for every reader, and the statistics keep the last
            // finite tick.
            self.last_tick = k;
            let out = (finite_sample(sample), finite_truth(truth));
            self.times.set(Stage::Truth, laps.lap());
            return out;
        }
        if k > 0 {
            self.stats.time_in_grade_s[grade.index()] += self.tick_s;
        }
        self.stats.rms_max_m_s2 = self.stats.rms_max_m_s2.max(max);
        if k > self.s.settle_ticks {
            self.stats.wob.add(out.wob);
            self.stats.rop.add(out.rop);
        }
        self.last_tick = k;
        self.times.set(Stage::Truth, laps.lap());
        (sample, truth)
    }

    /// Turns the last tick's stages from cycles into ns at the rate the
    /// span from `start` to `end` (around the tick) gives.
    #[inline]
    pub fn close_times(&mut self, start: &Stamp, end: &Stamp) {
        self.times.cycles_to_ns(&CORE, start, end);
    }

    /// The last tick's time per stage of the core (the process loop's
    /// stages are 0 here).
    pub fn times(&self) -> &TickTimes {
        &self.times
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

/// The sample's vibrator fields (all 0 without an envelope).
#[derive(Debug, Clone, Copy, Default)]
struct VibratorFields {
    stroke_used: f64,
    stroke_peak: f64,
    limits: u32,
    /// Stroke m, speed m/s, force N, power W.
    envelope: [f64; 4],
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

/// `x`, or 0 where it is NaN or infinite.
fn finite_or_zero(x: f64) -> f64 {
    if x.is_finite() {
        x
    } else {
        0.0
    }
}

/// The sample with every non-finite value set to 0 (the tick that diverged).
fn finite_sample(mut s: PlantSample) -> PlantSample {
    for x in [
        &mut s.hook_load_n,
        &mut s.surface_accel_m_s2,
        &mut s.surface_rms_m_s2,
        &mut s.wob_n,
        &mut s.downhole_rms_m_s2,
        &mut s.applied_phase_rad,
    ] {
        *x = finite_or_zero(*x);
    }
    s
}

/// The ground truth with every non-finite value set to 0.
fn finite_truth(mut t: GroundTruth) -> GroundTruth {
    for x in [
        &mut t.wob_n,
        &mut t.rop_m_s,
        &mut t.bit_depth_m,
        &mut t.rms_max_m_s2,
        &mut t.rms_max_md_m,
    ] {
        *x = finite_or_zero(*x);
    }
    for x in t.section_rms_max_m_s2.iter_mut() {
        *x = finite_or_zero(*x);
    }
    t
}
