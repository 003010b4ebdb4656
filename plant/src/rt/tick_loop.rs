//! The plant's tick loop: read -> update -> write, once per tick.
//!
//! Per tick: wait for the absolute deadline (real time) -> drain commands
//! (newest valid wins; bad or stale ones are counted) -> watchdog -> move the
//! actuator at its rate limits -> step the solver `period / dt` times ->
//! sensors and telemetry -> publish the sample (and notify) and the ground
//! truth -> queue both for the recorder -> record lateness and compute time.
//! In lockstep the loop, at every control boundary, also waits for the
//! command answering that tick (a timeout leaves the watchdog to act).
//!
//! Nothing on this path blocks on I/O or logs: ports, buffers and histograms
//! are made before the first tick, the recorder queue is `try_send`, and
//! everything worth saying is counted (and queued as an event) and reported
//! at the end. The plant's own code allocates nothing per tick; iceoryx2
//! 0.10's `send_copy` makes one small allocation per published sample inside
//! the library (two per tick: sample and ground truth), measured by the
//! controller's allocation test for the same call.

use std::sync::atomic::{AtomicBool, Ordering};

use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use surfvib_shared::grade::{self, Grade};
use surfvib_shared::ipc::{Instance, Service as SvService};
use surfvib_shared::units::STANDARD_GRAVITY;
use surfvib_shared::wire::{self, Command, GroundTruth, PlantSample, PROTOCOL_VERSION};

use super::actuator::Actuator;
use super::clock::{nap, now_ns, sleep_until};
use super::metrics::{Latency, Running};
use super::recorder::{Record, RecordSink};
use super::surface::RunningRms;
use super::watchdog::Watchdog;
use crate::model::telemetry::Telemetry;
use crate::model::Model;
use crate::offline::NEAR_BIT_SPAN;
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
    /// No fresh command for this long -> safe state, ns (sim time in
    /// lockstep, wall time in real time).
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
    pub commands_applied: u64,
    pub commands_rejected: u64,
    pub commands_stale: u64,
    pub commands_wrong_version: u64,
    pub lockstep_timeouts: u64,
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
    pub stopped_early: bool,
}

/// Why the loop could not start.
#[derive(Debug, thiserror::Error)]
pub enum LoopError {
    #[error("iceoryx2: {0}")]
    Ipc(String),
}

fn ipc<E: std::fmt::Debug>(what: &str) -> impl FnOnce(E) -> LoopError + '_ {
    move |e| LoopError::Ipc(format!("{what}: {e:?}"))
}

struct Ports {
    samples: Publisher<ipc::Service, PlantSample, ()>,
    events: Notifier<ipc::Service>,
    commands: Subscriber<ipc::Service, Command, ()>,
    truth: Publisher<ipc::Service, GroundTruth, ()>,
    command_publishers: Box<dyn Fn() -> usize>,
}

fn open_ports(node: &Node<ipc::Service>, instance: &Instance) -> Result<Ports, LoopError> {
    let samples = node
        .service_builder(&instance.service_name(SvService::Samples))
        .publish_subscribe::<PlantSample>()
        .open_or_create()
        .map_err(ipc("samples service"))?;
    let events = node
        .service_builder(&instance.service_name(SvService::SampleEvents))
        .event()
        .open_or_create()
        .map_err(ipc("sample event service"))?;
    let commands = node
        .service_builder(&instance.service_name(SvService::Commands))
        .publish_subscribe::<Command>()
        .open_or_create()
        .map_err(ipc("commands service"))?;
    let truth = node
        .service_builder(&instance.service_name(SvService::GroundTruth))
        .publish_subscribe::<GroundTruth>()
        .open_or_create()
        .map_err(ipc("ground-truth service"))?;
    let ports = Ports {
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
            .create()
            .map_err(ipc("command subscriber"))?,
        truth: truth
            .publisher_builder()
            .create()
            .map_err(ipc("ground-truth publisher"))?,
        command_publishers: Box::new(move || commands.dynamic_config().number_of_publishers()),
    };
    Ok(ports)
}

/// The near-bit nodes (within [`NEAR_BIT_SPAN`] of the bit) and the section
/// boundaries for the ground truth.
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

/// The loop's state between ticks.
struct Plant<'a> {
    model: Model,
    telemetry: Telemetry,
    s: Settings,
    actuator: Actuator,
    watchdog: Watchdog,
    surface_rms: RunningRms,
    layout: Layout,
    sink: &'a mut RecordSink,
    report: LoopReport,
    last_seq: u64,
    last_send_ns: u64,
    tick_s: f64,
    steps_per_tick: u64,
    /// The RMS readings derived from the model's sensors, refreshed only when
    /// the sensors recompute their window (every window/20).
    rms: RmsReadings,
}

#[derive(Debug, Clone, Copy, Default)]
struct RmsReadings {
    seen_update: u64,
    near_bit: f64,
    max: f64,
    max_at: usize,
    sections: [f64; 3],
}

/// Runs the plant until `settings.ticks` or until `stop` is set.
#[allow(clippy::too_many_arguments)]
pub fn run(
    model: Model,
    telemetry: Telemetry,
    settings: Settings,
    actuator: Actuator,
    instance: &Instance,
    sink: &mut RecordSink,
    stop: &AtomicBool,
    on_ready: impl FnOnce(),
) -> Result<LoopReport, LoopError> {
    let node = instance.node("plant").map_err(ipc("plant node"))?;
    let ports = open_ports(&node, instance)?;
    on_ready();

    let tick_s = settings.tick_ns as f64 * 1e-9;
    let steps_per_tick = (tick_s / model.dt()).round() as u64;
    let layout = Layout::new(&model, settings.sections);
    let mut plant = Plant {
        surface_rms: RunningRms::new((1e9 / settings.tick_ns as f64).round() as usize),
        watchdog: Watchdog::new(settings.watchdog_ns),
        layout,
        model,
        telemetry,
        s: settings,
        actuator,
        sink,
        report: LoopReport::default(),
        last_seq: 0,
        last_send_ns: 0,
        tick_s,
        steps_per_tick,
        rms: RmsReadings {
            seen_update: u64::MAX,
            ..RmsReadings::default()
        },
    };

    // Give a controller the chance to connect before time starts.
    let wait_from = now_ns();
    while (ports.command_publishers)() == 0
        && now_ns() - wait_from < settings.wait_for_controller_ns
        && !stop.load(Ordering::Relaxed)
    {
        nap(1_000_000);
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
        let t0 = now_ns();
        plant.tick(k, &ports, t0, last);
        let t1 = now_ns();
        plant.report.tick_compute.record(t1 - t0);
        if !settings.lockstep && t1 > deadline + settings.tick_ns {
            plant.report.overruns += 1;
            let late_s = (t1 - deadline) as f64 * 1e-9;
            plant.event(k, EventKind::Overrun, late_s);
        }
        if last {
            plant.report.stopped_early = k < settings.ticks;
            if plant.report.stopped_early {
                plant.event(k, EventKind::StopRequested, 0.0);
            }
            break;
        }
        if settings.lockstep && k % settings.control_ticks == 0 {
            plant.await_answer(k, &ports, stop);
        }
        k += 1;
    }
    let mut report = plant.report;
    report.ticks = k;
    report.sim_time_s = k as f64 * tick_s;
    report.wall_time_s = (now_ns() - start) as f64 * 1e-9;
    report.watchdog_trips = plant.watchdog.trips;
    report.watchdog_time_s = plant.watchdog.tripped_ns as f64 * 1e-9;
    report.dropped_records = plant.sink.dropped;
    Ok(report)
}

impl Plant<'_> {
    /// The watchdog's clock: simulated time in lockstep, wall time otherwise.
    fn clock(&self, tick: u64, wall: u64) -> u64 {
        if self.s.lockstep {
            tick * self.s.tick_ns
        } else {
            wall
        }
    }

    /// Drains the command queue; returns true if a command answering
    /// `answering` arrived.
    fn drain_commands(&mut self, ports: &Ports, tick: u64, answering: Option<u64>) -> bool {
        let mut answered = false;
        while let Ok(Some(sample)) = ports.commands.receive() {
            let c = *sample;
            drop(sample);
            let now = now_ns();
            self.sink.push(Record::Command(c));
            self.report.controller_seen = true;
            if c.protocol_version != PROTOCOL_VERSION {
                self.report.commands_wrong_version += 1;
                self.report.commands_rejected += 1;
                continue;
            }
            // Stale: an answer to a sample older than the watchdog time (a
            // controller that hung and woke up sends what it meant long
            // ago), or a repeat of a command already seen. A lower sequence
            // number sent later than the last command is a restarted
            // controller, not a stale one.
            let too_old = tick.saturating_sub(c.answers_tick) * self.s.tick_ns > self.s.watchdog_ns;
            let repeat = c.seq <= self.last_seq && c.send_time_ns <= self.last_send_ns;
            if too_old || repeat {
                self.report.commands_stale += 1;
                self.event(tick, EventKind::CommandStale, c.seq as f64);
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
            match self
                .actuator
                .command(c.enable != 0, c.amplitude_n, c.frequency_hz)
            {
                Ok(()) => {
                    self.report.commands_applied += 1;
                    self.last_seq = c.seq;
                    self.last_send_ns = c.send_time_ns;
                    let clock = self.clock(tick, now);
                    self.watchdog.feed(clock);
                }
                Err(_) => self.report.commands_rejected += 1,
            }
        }
        answered
    }

    /// Lockstep: waits for the command answering tick `k`.
    fn await_answer(&mut self, k: u64, ports: &Ports, stop: &AtomicBool) {
        let from = now_ns();
        loop {
            if self.drain_commands(ports, k, Some(k)) {
                return;
            }
            if now_ns() - from > self.s.lockstep_timeout_ns || stop.load(Ordering::Relaxed) {
                self.report.lockstep_timeouts += 1;
                let n = self.report.lockstep_timeouts as f64;
                self.event(k, EventKind::LockstepTimeout, n);
                return;
            }
            // Leave the core to the controller: on two cores it may share ours.
            for _ in 0..64 {
                std::hint::spin_loop();
            }
            nap(20_000);
        }
    }

    /// Queues an event the recorder cannot derive from the stream itself.
    #[inline]
    fn event(&mut self, tick: u64, kind: EventKind, value: f64) {
        self.sink.push(Record::Event(Event {
            tick,
            sim_time_s: tick as f64 * self.tick_s,
            kind,
            value,
        }));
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

    fn tick(&mut self, k: u64, ports: &Ports, now: u64, last: bool) {
        self.drain_commands(ports, k, None);
        let tripped = self.watchdog.check(self.clock(k, now), self.s.tick_ns);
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
            send_time_ns: now_ns(),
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
            rejected_commands: self.report.commands_rejected,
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
        let _ = ports.samples.send_copy(sample);
        let _ = ports.events.notify();
        let _ = ports.truth.send_copy(truth);
        self.sink.push(Record::Sample(sample));
        self.sink.push(Record::Truth(truth));

        if k > 0 {
            self.report.time_in_grade_s[grade.index()] += self.tick_s;
        }
        self.report.rms_max_m_s2 = self.report.rms_max_m_s2.max(max);
        if k > self.s.settle_ticks {
            self.report.wob.add(out.wob);
            self.report.rop.add(out.rop);
        }
    }
}

/// Ages travel as finite numbers: "never delivered" is sent as a huge age
/// (the validity flag says the rest).
#[inline]
fn finite_age(age: f64) -> f64 {
    if age.is_finite() {
        age
    } else {
        f64::MAX
    }
}
