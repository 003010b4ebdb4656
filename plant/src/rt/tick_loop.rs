//! The plant's tick loop: read -> update -> write, once per tick.
//!
//! Per tick: wait for the absolute deadline (real time) -> drain commands
//! (newest valid wins; bad or stale ones are counted) -> watchdog -> move the
//! actuator at its rate limits -> step the solver `period / dt` times ->
//! sensors and telemetry -> publish the sample (and notify) and the ground
//! truth -> queue both for the recorder -> record lateness and compute time.
//! In lockstep the loop, at every control boundary, also waits for the
//! command answering that tick (a timeout leaves the watchdog to act), and
//! publishes only the samples a controller's queue holds when it wakes
//! there: the boundary's and the one before it (every sample is recorded).
//!
//! Nothing on this path blocks on I/O or logs: ports, buffers and histograms
//! are made before the first tick, the recorder queue is `try_send`, and
//! everything worth saying is counted (and queued as an event) and reported
//! at the end. The plant's own code allocates nothing per tick; iceoryx2
//! 0.10's `send_copy` makes one small allocation per published sample inside
//! the library (one per sample sent, one more per tick while the ground
//! truth has a subscriber), measured by the controller's allocation test
//! for the same call.

use crate::model::solver::Divergence;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::port::update_connections::UpdateConnections;
use iceoryx2::prelude::*;
use iceoryx2::service::builder::publish_subscribe::{
    PublishSubscribeOpenError, PublishSubscribeOpenOrCreateError,
};
use surfvib_shared::grade;
use surfvib_shared::ipc::{Backoff, Instance, Service as SvService};
use surfvib_shared::scenario;
use surfvib_shared::wire::{
    Command, GroundTruth, PlantSample, PlantSettings, FLAG_FINAL, PROTOCOL_VERSION,
};

use super::actuator::Actuator;
use super::clock::{nap, now_ns, sleep_until, Stamp};
use super::core::{CommandOutcome, CoreSettings, PlantCore, Refusal, Rejections};
use super::metrics::{Latency, Running};
use super::recorder::{Record, RecordSink};
use super::stages::{self, Laps, Stage, StageHistograms, TickTimes};
use super::watchdog::Outages;
use crate::model::telemetry::TelemetryChannel;
use crate::model::vibrator::{VibratorSaturation, VibratorSpec};
use crate::model::Model;
use crate::recording::{Event, EventKind};

/// How the loop runs (SI and ns).
#[derive(Debug, Clone, Copy)]
pub struct Settings {
    /// Tick period, ns.
    pub tick_ns: u64,
    /// Ticks to run (the run ends after tick `ticks`).
    pub ticks: u64,
    /// Ticks per control period.
    pub control_ticks: u64,
    /// Lockstep (deterministic, as fast as both processes go) or real time.
    pub lockstep: bool,
    /// Lockstep: how long to wait for the answering command, ns.
    pub lockstep_timeout_ns: u64,
    /// No fresh command for this long -> safe state, ns of simulated time
    /// (which follows the wall clock tick by tick in real time).
    pub watchdog_ns: u64,
    /// Spin this long before each deadline instead of sleeping, ns.
    pub spin_guard_ns: u64,
    /// A tick later than this many periods is not caught up: sim time slips.
    pub max_catchup_ticks: u64,
    /// Wait this long for a controller to appear before tick 0, ns.
    pub wait_for_controller_ns: u64,
    /// Statistics of WOB and ROP start after this tick.
    pub settle_ticks: u64,
    /// Kickoff and landing MD for the ground truth's sections (None: thirds).
    pub sections: Option<(f64, f64)>,
    /// Fault injection: a NaN put into the model's state at this tick.
    pub fault_nan_at_tick: Option<u64>,
}

/// Everything the loop counted.
#[derive(Debug, Clone, Default)]
pub struct LoopReport {
    pub ticks: u64,
    pub sim_time_s: f64,
    pub wall_time_s: f64,
    pub overruns: u64,
    pub slipped_ticks: u64,
    pub watchdog_trips: u64,
    pub watchdog_time_s: f64,
    /// Controller outages (watchdog trips after the first command), sim time.
    pub outages: Outages,
    pub commands_applied: u64,
    pub commands_rejected: u64,
    /// The actuator's refusals by reason (not finite, out of range).
    pub rejections: Rejections,
    pub commands_stale: u64,
    pub commands_wrong_version: u64,
    pub lockstep_timeouts: u64,
    /// Commands lost to a scenario's `command_loss` window.
    pub commands_lost: u64,
    /// Lockstep: times the plant gave up waiting for a silent controller.
    pub lockstep_gave_up: u64,
    /// Commands sent but overwritten in the plant's buffer (gaps in seq).
    pub commands_overwritten: u64,
    pub dropped_records: u64,
    pub controller_seen: bool,
    pub wob: Running,
    pub rop: Running,
    pub rms_max_m_s2: f64,
    pub time_in_grade_s: [f64; grade::COUNT],
    pub tick_lateness: Latency,
    pub tick_compute: Latency,
    pub command_latency: Latency,
    pub round_trip: Latency,
    /// The tick's time per stage (core and loop; waits per boundary).
    pub stages: StageHistograms,
    pub stopped_early: bool,
    /// The tick at which the model's state stopped being finite (the run
    /// ended there), and where.
    pub diverged: Option<(u64, Divergence)>,
    /// The vibrator's envelope and what it did (`None`: no `[vibrator]`).
    pub vibrator: Option<(VibratorSpec, VibratorSaturation)>,
}

/// Why the loop could not start.
#[derive(Debug, thiserror::Error)]
pub enum LoopError {
    #[error("iceoryx2: {0}")]
    Ipc(String),
    #[error("{0}")]
    Scenario(String),
}

fn ipc<E: std::fmt::Debug>(what: &str) -> impl FnOnce(E) -> LoopError + '_ {
    move |e| LoopError::Ipc(format!("{what}: {e:?}"))
}

struct Ports {
    samples: Publisher<ipc::Service, PlantSample, ()>,
    events: Notifier<ipc::Service>,
    commands: Subscriber<ipc::Service, Command, ()>,
    truth: Publisher<ipc::Service, GroundTruth, ()>,
    /// The plant's [`PlantSettings`]; the service keeps the newest as
    /// history ([`SETTINGS_HISTORY`]) for controllers that connect later.
    settings: Publisher<ipc::Service, PlantSettings, ()>,
    command_publishers: Box<dyn Fn() -> usize>,
    /// Subscribers of the ground truth (the launcher's monitor, a user's
    /// tool). The service keeps no history, so a truth sent to nobody
    /// reaches nobody, now or later: with none it is not sent (a loan, copy
    /// and release of ~0.15 us a tick otherwise).
    truth_subscribers: Box<dyn Fn() -> usize>,
}

/// Settings messages the settings service keeps for late subscribers: the
/// newest is all a controller needs.
pub const SETTINGS_HISTORY: usize = 1;

/// Commands the plant's subscriber holds between two ticks. iceoryx2's
/// default (2) with safe overflow silently replaces the oldest: a
/// controller waking from a hang sends its held (stale) command and at once
/// answers the newest samples, and the stale one vanished uncounted.
pub const COMMAND_BUFFER: usize = 16;

/// Samples a subscriber keeps (iceoryx2's default, set here so that the
/// lockstep rule in [`Plant::tick`] follows it): a slow reader keeps the
/// newest.
pub const SAMPLE_BUFFER: usize = 2;

/// A publish-subscribe service could not be opened: with another payload
/// type (a peer of another protocol version made it), say which.
fn pubsub<'a, T: ZeroCopySend + ?Sized>(
    instance: &'a Instance,
    service: SvService,
    what: &'static str,
) -> impl FnOnce(PublishSubscribeOpenOrCreateError) -> LoopError + 'a {
    move |e| {
        match e {
        PublishSubscribeOpenOrCreateError::PublishSubscribeOpenError(
            PublishSubscribeOpenError::IncompatibleTypes,
        ) => LoopError::Ipc(format!(
            "{what} {} exists with payload type {} but this plant speaks {} (protocol version {PROTOCOL_VERSION}): \
             a peer built with another protocol version created it; nothing was read",
            instance.service_name(service).as_str(),
            instance
                .payload_type_of(service)
                .unwrap_or_else(|| "(unknown)".into()),
            // SAFETY: type_name only returns the derive's constant string.
            unsafe { <T as ZeroCopySend>::type_name() },
        )),
        other => LoopError::Ipc(format!("{what}: {other:?}")),
    }
    }
}

fn open_ports(node: &Node<ipc::Service>, instance: &Instance) -> Result<Ports, LoopError> {
    let samples = node
        .service_builder(&instance.service_name(SvService::Samples))
        .publish_subscribe::<PlantSample>()
        .subscriber_max_buffer_size(SAMPLE_BUFFER)
        .open_or_create()
        .map_err(pubsub::<PlantSample>(
            instance,
            SvService::Samples,
            "samples service",
        ))?;
    let events = node
        .service_builder(&instance.service_name(SvService::SampleEvents))
        .event()
        .open_or_create()
        .map_err(ipc("sample event service"))?;
    let commands = node
        .service_builder(&instance.service_name(SvService::Commands))
        .publish_subscribe::<Command>()
        .subscriber_max_buffer_size(COMMAND_BUFFER)
        .open_or_create()
        .map_err(pubsub::<Command>(
            instance,
            SvService::Commands,
            "commands service",
        ))?;
    let truth = node
        .service_builder(&instance.service_name(SvService::GroundTruth))
        .publish_subscribe::<GroundTruth>()
        .open_or_create()
        .map_err(pubsub::<GroundTruth>(
            instance,
            SvService::GroundTruth,
            "ground-truth service",
        ))?;
    let settings = node
        .service_builder(&instance.service_name(SvService::Settings))
        .publish_subscribe::<PlantSettings>()
        .history_size(SETTINGS_HISTORY)
        .open_or_create()
        .map_err(pubsub::<PlantSettings>(
            instance,
            SvService::Settings,
            "settings service",
        ))?;
    let ports = Ports {
        settings: settings
            .publisher_builder()
            .create()
            .map_err(ipc("settings publisher"))?,
        samples: samples
            .publisher_builder()
            .create()
            .map_err(ipc("sample publisher"))?,
        events: events
            .notifier_builder()
            .create()
            .map_err(ipc("sample notifier"))?,
        commands: commands
            .subscriber_builder()
            .buffer_size(COMMAND_BUFFER)
            .create()
            .map_err(ipc("command subscriber"))?,
        truth: truth
            .publisher_builder()
            .create()
            .map_err(ipc("ground-truth publisher"))?,
        command_publishers: Box::new(move || commands.dynamic_config().number_of_publishers()),
        truth_subscribers: Box::new(move || truth.dynamic_config().number_of_subscribers()),
    };
    Ok(ports)
}

/// The loop's state between ticks: the I/O-free core plus what only the
/// live loop has (the recorder, wall-clock metrics).
struct Plant<'a> {
    core: PlantCore,
    s: Settings,
    sink: &'a mut RecordSink,
    report: LoopReport,
    /// Lockstep: timeouts in a row without an answer.
    timeouts_in_a_row: u64,
    /// Lockstep: waiting at control boundaries (false after giving up, until
    /// a command arrives again).
    waiting: bool,
    /// Lockstep, after giving up: the `seq` of the last command that
    /// arrived since (at a tick start or a boundary): the controller is back.
    heard_since_give_up: Option<u64>,
    /// The settings last published (they hold the drive limits).
    published: PlantSettings,
}

/// Lockstep: timeouts in a row after which the plant stops waiting for a
/// controller that is gone (a 300 s run with a dead controller would
/// otherwise wait its timeout at each of 3000 control boundaries).
pub const LOCKSTEP_GIVE_UP: u64 = 3;

/// Lockstep: how long the tick thread polls for the controller's answer
/// before it naps between polls. Napping at once let the scheduler pull a
/// config's first run's baseline (a SCHED_IDLE thread of the launcher)
/// onto the tick thread's core at every control boundary and leave it
/// queued there behind the tick, the other core idle.
const SPIN_FOR_ANSWER_NS: u64 = 200_000;

/// Runs the plant until `settings.ticks`, a scenario's `end` event, or
/// until `stop` is set. `events` is the scenario timeline
/// (`scenario.events`; empty for none).
#[allow(clippy::too_many_arguments)]
pub fn run(
    model: Model,
    telemetry: TelemetryChannel,
    events: &[scenario::Event],
    settings: Settings,
    actuator: Actuator,
    instance: &Instance,
    sink: &mut RecordSink,
    stop: &AtomicBool,
    on_ready: impl FnOnce(),
) -> Result<LoopReport, LoopError> {
    let node = instance.node("plant").map_err(ipc("plant node"))?;
    let ports = open_ports(&node, instance)?;
    if settings.lockstep {
        sink.wait_when_full();
    }
    on_ready();

    let published = super::settings::at_start(
        &settings,
        &actuator.limits,
        actuator.applied().1,
        telemetry.config(),
        &model,
    );
    // Before the controller is waited for: it reads them on connecting.
    let _ = ports.settings.send_copy(published);
    let mut core = PlantCore::new(model, telemetry, actuator, settings.core());
    core.set_scenario(events).map_err(LoopError::Scenario)?;
    if let Some(k) = settings.fault_nan_at_tick {
        core.poison_at(k);
    }
    let mut plant = Plant {
        core,
        s: settings,
        sink,
        report: LoopReport::default(),
        timeouts_in_a_row: 0,
        waiting: true,
        heard_since_give_up: None,
        published,
    };

    // Give a controller the chance to connect before time starts.
    let wait_from = now_ns();
    let mut backoff = Backoff::up_to(Duration::from_millis(1));
    while (ports.command_publishers)() == 0
        && now_ns() - wait_from < settings.wait_for_controller_ns
        && !stop.load(Ordering::Relaxed)
    {
        // Hands the settings (history) to a controller that subscribed.
        let _ = ports.settings.update_connections();
        backoff.sleep();
    }

    let start = now_ns();
    let mut slip_ns: u64 = 0;
    let mut k: u64 = 0;
    loop {
        let last = k == settings.ticks || stop.load(Ordering::Relaxed);
        let deadline = start + slip_ns + k * settings.tick_ns;
        if !settings.lockstep {
            let woke = sleep_until(deadline, settings.spin_guard_ns);
            let late = woke - deadline;
            plant.report.tick_lateness.record(late);
            if late > settings.max_catchup_ticks * settings.tick_ns {
                // Too far behind to catch up: let simulated time slip.
                let behind = late / settings.tick_ns;
                slip_ns += behind * settings.tick_ns;
                plant.report.slipped_ticks += behind;
            }
        }
        // Where tick k is in its control period (0: a boundary), once per
        // tick for every rule that depends on it.
        let phase = k % settings.control_ticks;
        let start = Stamp::now();
        let mut times = plant.tick(k, phase, &ports, last, &start);
        let ended = plant.core.ended() || plant.core.diverged().is_some();
        let last = last || ended;
        let end = Stamp::now();
        let t1 = end.ns;
        plant.core.close_times(&start, &end);
        plant.report.stages.record_core(plant.core.times());
        plant.report.tick_compute.record(t1 - start.ns);
        times.cycles_to_ns(&stages::LOOP, &start, &end);
        for s in stages::LOOP {
            plant.report.stages.record(s, times.get(s));
        }
        if !settings.lockstep && t1 > deadline + settings.tick_ns {
            plant.report.overruns += 1;
            let late_s = (t1 - deadline) as f64 * 1e-9;
            plant.event(k, EventKind::Overrun, late_s);
        }
        if last {
            plant.report.stopped_early = k < settings.ticks && !ended;
            if plant.report.stopped_early {
                plant.event(k, EventKind::StopRequested, 0.0);
            }
            break;
        }
        if settings.lockstep && phase == 0 {
            let wait_from = now_ns();
            if plant.waiting {
                plant.await_answer(k, &ports, stop);
            } else {
                plant.drain_commands(&ports, k, None);
                if let Some(seq) = plant.heard_since_give_up.take() {
                    // The controller is back (restarted, or it was only slow).
                    plant.waiting = true;
                    plant.timeouts_in_a_row = 0;
                    plant.event(k, EventKind::LockstepResumed, seq as f64);
                }
            }
            let waited = now_ns().saturating_sub(wait_from);
            plant.report.stages.record(Stage::Wait, waited);
        }
        k += 1;
    }
    let mut report = plant.report;
    let stats = *plant.core.stats();
    report.ticks = k;
    report.sim_time_s = settings.sim_time_s(k);
    report.wall_time_s = (now_ns() - start) as f64 * 1e-9;
    report.watchdog_trips = plant.core.watchdog().trips;
    report.watchdog_time_s = plant.core.watchdog().tripped_ns as f64 * 1e-9;
    report.outages = plant.core.watchdog().outages(k * settings.tick_ns);
    report.dropped_records = plant.sink.dropped;
    report.commands_applied = stats.commands_applied;
    report.commands_rejected = stats.commands_rejected;
    report.rejections = stats.rejections;
    report.commands_stale = stats.commands_stale;
    report.commands_wrong_version = stats.commands_wrong_version;
    report.commands_lost = stats.commands_lost;
    report.commands_overwritten = stats.commands_overwritten;
    report.wob = stats.wob;
    report.rop = stats.rop;
    report.rms_max_m_s2 = stats.rms_max_m_s2;
    report.time_in_grade_s = stats.time_in_grade_s;
    report.diverged = plant.core.diverged();
    let model = plant.core.model();
    report.vibrator = model.vibrator_spec().zip(model.vibrator_saturation());
    Ok(report)
}

impl Settings {
    /// One tick, s.
    pub fn tick_s(&self) -> f64 {
        self.tick_ns as f64 * 1e-9
    }

    /// Simulated time after `ticks` ticks, s: the report's `sim_time_s`. The
    /// launcher computes the baseline of a run of full length with it before
    /// the plant starts, and uses it only if the report's is bitwise equal,
    /// so both must come from here.
    pub fn sim_time_s(&self, ticks: u64) -> f64 {
        ticks as f64 * self.tick_s()
    }

    /// When the statistics start, s: the report's `settle_s` (see
    /// [`Settings::sim_time_s`]).
    pub fn settle_s(&self) -> f64 {
        self.settle_ticks as f64 * self.tick_ns as f64 * 1e-9
    }

    /// Solver steps per tick for a model stepping `dt_s`, as
    /// [`PlantCore`] steps them.
    pub fn steps_per_tick(&self, dt_s: f64) -> u64 {
        super::core::steps_per_tick(self.tick_s(), dt_s)
    }

    /// The part of the settings the per-tick logic depends on.
    pub fn core(&self) -> CoreSettings {
        CoreSettings {
            tick_ns: self.tick_ns,
            watchdog_ns: self.watchdog_ns,
            lockstep: self.lockstep,
            settle_ticks: self.settle_ticks,
            sections: self.sections,
        }
    }
}

/// The event that records a command the plant did not apply (`None`:
/// applied).
fn refusal_event(outcome: CommandOutcome) -> Option<EventKind> {
    Some(match outcome {
        CommandOutcome::Applied => return None,
        CommandOutcome::Stale => EventKind::CommandStale,
        CommandOutcome::Lost => EventKind::CommandLost,
        CommandOutcome::WrongVersion => EventKind::CommandRefusedWrongVersion,
        CommandOutcome::Rejected(why) => match why {
            Refusal::NotFinite => EventKind::CommandRefusedNotFinite,
            Refusal::AmplitudeOutOfRange => EventKind::CommandRefusedAmplitude,
            Refusal::FrequencyOutOfRange => EventKind::CommandRefusedFrequency,
            Refusal::BadEnable => EventKind::CommandRefusedBadEnable,
            Refusal::FutureTick => EventKind::CommandRefusedFutureTick,
        },
    })
}

impl Plant<'_> {
    /// Drains the command queue: whether a command answering `answering`
    /// arrived.
    fn drain_commands(&mut self, ports: &Ports, tick: u64, answering: Option<u64>) -> bool {
        let mut answered = false;
        while let Ok(Some(sample)) = ports.commands.receive() {
            let c: Command = *sample;
            drop(sample);
            if !self.waiting {
                // Most commands are read at a tick's start, not at the
                // boundary: remember any, so the next boundary resumes.
                self.heard_since_give_up = Some(c.seq);
            }
            let now = now_ns();
            self.sink.push(Record::Command(c));
            self.report.controller_seen = true;
            let overwritten_before = self.core.stats().commands_overwritten;
            let outcome = self.core.command(&c);
            let overwritten = self.core.stats().commands_overwritten - overwritten_before;
            if overwritten > 0 {
                self.event(tick, EventKind::CommandsOverwritten, overwritten as f64);
            }
            if let Some(kind) = refusal_event(outcome) {
                self.event(tick, kind, c.seq as f64);
            }
            if matches!(
                outcome,
                CommandOutcome::Stale | CommandOutcome::WrongVersion | CommandOutcome::Lost
            ) {
                continue;
            }
            self.report
                .command_latency
                .record(now.saturating_sub(c.send_time_ns));
            if c.sample_send_time_ns > 0 {
                self.report
                    .round_trip
                    .record(now.saturating_sub(c.sample_send_time_ns));
            }
            if answering == Some(c.answers_tick) {
                answered = true;
            }
        }
        answered
    }

    /// Lockstep: waits for the command answering tick `k` (not during a
    /// scenario's command-loss window: it would never come).
    fn await_answer(&mut self, k: u64, ports: &Ports, stop: &AtomicBool) {
        let from = now_ns();
        loop {
            if self.core.commands_lost_now() {
                self.drain_commands(ports, k, Some(k));
                return;
            }
            if self.drain_commands(ports, k, Some(k)) {
                self.timeouts_in_a_row = 0;
                return;
            }
            let waited = now_ns() - from;
            if waited > self.s.lockstep_timeout_ns || stop.load(Ordering::Relaxed) {
                self.report.lockstep_timeouts += 1;
                let n = self.report.lockstep_timeouts as f64;
                self.event(k, EventKind::LockstepTimeout, n);
                self.timeouts_in_a_row += 1;
                if self.timeouts_in_a_row >= LOCKSTEP_GIVE_UP {
                    self.waiting = false;
                    self.report.lockstep_gave_up += 1;
                    self.event(k, EventKind::LockstepGaveUp, 0.0);
                }
                return;
            }
            for _ in 0..64 {
                std::hint::spin_loop();
            }
            // Leave the core to the controller once it is late: on two cores
            // it may share ours.
            if waited > SPIN_FOR_ANSWER_NS {
                nap(20_000);
            }
        }
    }

    /// Publishes a new revision of the settings when a scenario changed the
    /// drive limits (before the sample of that tick, so a controller sees
    /// the new limits no later than their effect), and at each control
    /// boundary hands the newest to controllers that subscribed since: a
    /// restarted controller reads them within a control period.
    /// `update_connections` compares a counter unless a subscriber came or
    /// went; a new revision is one `send_copy`, as a sample is.
    #[inline]
    fn publish_settings(&mut self, boundary: bool, ports: &Ports) {
        let limits = self.core.actuator().limits;
        if limits != super::settings::limits_of(&self.published) {
            let revision = self.published.revision + 1;
            self.published = super::settings::with_limits(&self.published, &limits, revision);
            let _ = ports.settings.send_copy(self.published);
        } else if boundary {
            let _ = ports.settings.update_connections();
        }
    }

    /// Queues an event the recorder cannot derive from the stream itself.
    #[inline]
    fn event(&mut self, tick: u64, kind: EventKind, value: f64) {
        self.sink.push(Record::Event(Event {
            tick,
            sim_time_s: tick as f64 * self.core.tick_s(),
            kind,
            value,
        }));
    }

    /// One tick from `start` (`phase`: k mod the control period, 0 at a
    /// boundary): commands, the core, publishing and the recorder hand-off
    /// (publishing and recording interleave to keep the recording's order:
    /// events, then sample and truth). The core's stages and the loop's own,
    /// returned, stay in cycles up to the caller's end stamp, which turns
    /// them into ns.
    fn tick(&mut self, k: u64, phase: u64, ports: &Ports, last: bool, start: &Stamp) -> TickTimes {
        let mut times = TickTimes::default();
        let mut laps = Laps::from(start);
        self.drain_commands(ports, k, None);
        times.set(Stage::Commands, laps.lap());
        let (mut sample, truth): (PlantSample, GroundTruth) =
            self.core.tick_in_cycles(k, last, laps.mark());
        laps.lap(); // the core's own time, timed by the core
        self.publish_settings(phase == 0, ports);
        let mut publish = laps.lap();
        for i in 0..self.core.fired().len() {
            let index = self.core.fired()[i];
            self.event(k, EventKind::ScenarioEvent, f64::from(index));
        }
        for i in 0..self.core.saturation_events().len() {
            let (kind, value) = self.core.saturation_events()[i];
            self.event(k, kind, value);
        }
        // A real clock reading: the controller measures the sample's
        // one-way latency against it.
        sample.send_time_ns = now_ns();
        let mut record = laps.lap();
        let final_sample = sample.flags & FLAG_FINAL != 0;
        let to_boundary = if phase == 0 {
            0
        } else {
            self.s.control_ticks - phase
        };
        // In lockstep only a control boundary's sample (and the last) is
        // answered, and a controller reads what its queue holds when the
        // boundary's notify wakes it, the plant waiting for the answer: the
        // boundary's sample and the one before it (SAMPLE_BUFFER). Samples
        // further from a boundary were overwritten unread, so they are not
        // sent (they are recorded all the same): a send per tick was 6% of
        // a 60 s lockstep run's plant time with the AVX-512 kernel.
        if !self.s.lockstep || (to_boundary as usize) < SAMPLE_BUFFER || final_sample {
            let _ = ports.samples.send_copy(sample);
        }
        // A notify per tick would cost the tick a system call and the
        // controller a wake-up 99 times in 100 for nothing (at 2 cores, half
        // of a lockstep run's wall time; `surfvib bench tick`).
        if !self.s.lockstep || to_boundary == 0 || final_sample {
            let _ = ports.events.notify();
        }
        if (ports.truth_subscribers)() > 0 {
            let _ = ports.truth.send_copy(truth);
        }
        publish += laps.lap();
        self.sink.push(Record::Sample(sample));
        self.sink.push(Record::Truth(truth));
        record += laps.lap();
        times.set(Stage::Publish, publish);
        times.set(Stage::Record, record);
        times
    }
}
