//! The controller's iceoryx2 side: open the plant's services, then receive
//! samples, hand them to a [`Runner`] and publish its commands until the run
//! ends.
//!
//! Three ways to wait for a sample ([`Wait`]):
//!
//! - **busy**: spin on `Subscriber::receive` with `spin_loop` hints, yielding
//!   the core every few thousand empty polls (lowest latency, one core);
//! - **event**: sleep in a `WaitSet` on the plant's `SampleEvents` listener
//!   (the plant notifies after each send), woken at least every
//!   [`EVENT_POLL`] to look at the stop flag and the plant's liveness;
//! - **listener**: the same notifications, waited for with the listener's
//!   own `timed_wait` instead of a WaitSet.
//!
//! The loop logs nothing on the sample path (the rare events, a restarted
//! plant, go through [`Hooks`]) and allocates nothing itself. iceoryx2 0.10
//! does allocate in two places: every `Publisher::send_copy` (any loan)
//! makes one small `Rc`, so one allocation per command sent, and a
//! `WaitSet` wake-up collects the triggered descriptors in a fresh `Vec`
//! (about two allocations per wake-up in `event` mode). `busy` and
//! `listener` make only the per-command one (tests/e2e/run.rs measures this).
//!
//! A dead plant: when no sample has come for the plant timeout, the run asks
//! iceoryx2 whether a node with the role "plant" is still alive (its monitor
//! lock); none alive ends the run with [`Ending::PlantGone`].

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use iceoryx2::port::listener::{Listener, ListenerWaitError};
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use iceoryx2::service::builder::event::EventOpenError;
use iceoryx2::service::builder::publish_subscribe::PublishSubscribeOpenError;
use surfvib_shared::ipc::{Backoff, Instance, Service};
use surfvib_shared::wire::{Command, PlantSample, PlantSettings};

use crate::runner::{Runner, SampleError};

/// Longest sleep of the event-driven wait before it looks at the stop flag
/// and the plant's liveness again.
pub const EVENT_POLL: Duration = Duration::from_millis(50);
/// Empty polls of the busy wait between two yields of the core.
const SPINS_PER_YIELD: u32 = 4096;

/// How the controller waits for the next sample.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Wait {
    Busy,
    Event,
    Listener,
}

impl Wait {
    pub fn name(self) -> &'static str {
        match self {
            Wait::Busy => "busy",
            Wait::Event => "event",
            Wait::Listener => "listener",
        }
    }
}

/// Why the loop stopped.
#[derive(Debug, Clone, PartialEq)]
pub enum Ending {
    /// The plant's last sample (FLAG_FINAL) arrived.
    Final,
    /// The stop flag was raised (SIGINT/SIGTERM).
    Stopped,
    /// No sample for the plant timeout and no live plant node.
    PlantGone { silent_s: f64 },
    /// The plant speaks another protocol.
    Protocol(SampleError),
    /// iceoryx2 failed.
    Failed(String),
}

/// Why the plant's services could not be opened.
#[derive(Debug, Clone, PartialEq)]
pub enum OpenError {
    /// Not there within the startup timeout.
    Timeout { waited_s: f64, missing: String },
    /// There, but with a payload layout (type name) other than ours.
    Incompatible(String),
    /// Anything else iceoryx2 refused.
    Failed(String),
}

impl std::fmt::Display for OpenError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            OpenError::Timeout { waited_s, missing } => write!(
                f,
                "no plant: service {missing} did not appear within {waited_s:.1} s (is surfvib-plant running with the same --instance?)"
            ),
            OpenError::Incompatible(m) | OpenError::Failed(m) => f.write_str(m),
        }
    }
}

/// Notifications from the loop about rare events (never called per sample).
pub trait Hooks {
    /// The tick went backwards: a new plant under the same instance.
    fn plant_restarted(&mut self, previous_tick: u64, tick: u64);
}

/// The controller's node and ports.
pub struct Ports {
    instance: Instance,
    _node: Node<ipc::Service>,
    samples: Subscriber<ipc::Service, PlantSample, ()>,
    /// The command service; its publisher is made by [`Ports::connect`].
    command_service: CommandService,
    /// None until [`Ports::connect`]: the plant starts its clock once a
    /// command publisher exists, so a controller that turns out not to
    /// agree with the plant's settings must not have made one.
    commands: Option<Publisher<ipc::Service, Command, ()>>,
    events: Option<Listener<ipc::Service>>,
    /// The plant's settings (the service keeps the newest as history).
    settings: Subscriber<ipc::Service, PlantSettings, ()>,
    /// Fault injection ([`Ports::fault_stop_before_command`]).
    stop_before_seq: Option<u64>,
}

/// CLOCK_MONOTONIC in nanoseconds (the clock of every `*_send_ns` field).
pub fn monotonic_ns() -> u64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: clock_gettime writes into the timespec we own.
    unsafe { libc::clock_gettime(libc::CLOCK_MONOTONIC, &mut ts) };
    ts.tv_sec as u64 * 1_000_000_000 + ts.tv_nsec as u64
}

/// Quiets iceoryx2 to warnings and worse.
pub fn quiet_iceoryx2() {
    set_log_level(LogLevel::Warn);
}

impl Ports {
    /// Creates the controller's node and opens the plant's services (never
    /// creates them: the plant owns their settings), retrying until they
    /// appear or `startup` has passed or `stop` is raised.
    pub fn open(
        instance: &Instance,
        wait: Wait,
        startup: Duration,
        stop: &AtomicBool,
    ) -> Result<Ports, OpenError> {
        let node = instance
            .node("controller")
            .map_err(|e| OpenError::Failed(format!("cannot create the iceoryx2 node: {e:?}")))?;
        let started = std::time::Instant::now();
        let mut missing;
        // Short at first: the launcher starts the controller with the
        // plant, so these sleeps are on the run's start-up path.
        let mut backoff = Backoff::up_to(Duration::from_millis(2));
        loop {
            match try_open(instance, &node, wait) {
                Ok((samples, command_service, events, settings)) => {
                    return Ok(Ports {
                        instance: instance.clone(),
                        _node: node,
                        samples,
                        command_service,
                        commands: None,
                        events,
                        settings,
                        stop_before_seq: None,
                    })
                }
                Err(Retry::Later(what)) => missing = what,
                Err(Retry::Never(e)) => return Err(e),
            }
            if started.elapsed() >= startup || stop.load(Ordering::Relaxed) {
                return Err(OpenError::Timeout {
                    waited_s: started.elapsed().as_secs_f64(),
                    missing,
                });
            }
            backoff.sleep();
        }
    }

    /// Creates the command publisher: from now on the plant counts this
    /// controller as connected (it starts its clock for the first one).
    pub fn connect(&mut self) -> Result<(), OpenError> {
        if self.commands.is_some() {
            return Ok(());
        }
        // Never block on a plant that stopped reading: a command it misses
        // is superseded by the next one anyway.
        let publisher = self
            .command_service
            .publisher_builder()
            .backpressure_strategy(BackpressureStrategy::DiscardData)
            .create()
            .map_err(|e| {
                OpenError::Failed(format!(
                    "cannot publish on {}: {e:?}",
                    self.instance.service_name(Service::Commands).as_str()
                ))
            })?;
        self.commands = Some(publisher);
        Ok(())
    }

    /// The plant's settings: the newest it published (delivered as history
    /// when the plant next updates its connections, which it does while it
    /// waits for a controller and at every control boundary), waiting up to
    /// `timeout` or until `stop` is raised.
    pub fn plant_settings(
        &self,
        timeout: Duration,
        stop: &AtomicBool,
    ) -> Result<PlantSettings, OpenError> {
        let started = std::time::Instant::now();
        let mut backoff = Backoff::up_to(Duration::from_millis(1));
        loop {
            if let Some(s) = self.newest_settings()? {
                return Ok(s);
            }
            if started.elapsed() >= timeout || stop.load(Ordering::Relaxed) {
                return Err(OpenError::Timeout {
                    waited_s: started.elapsed().as_secs_f64(),
                    missing: format!(
                        "{} (its first message)",
                        self.instance.service_name(Service::Settings).as_str()
                    ),
                });
            }
            backoff.sleep();
        }
    }

    /// The newest settings received since the last call, if any.
    pub fn newest_settings(&self) -> Result<Option<PlantSettings>, OpenError> {
        let mut newest = None;
        loop {
            match self.settings.receive() {
                Ok(Some(s)) => newest = Some(*s),
                Ok(None) => return Ok(newest),
                Err(e) => {
                    return Err(OpenError::Failed(format!(
                        "receiving the plant's settings: {e:?}"
                    )))
                }
            }
        }
    }

    /// Fault injection: the process stops itself (SIGSTOP) after building
    /// the command with sequence number `seq` and before sending it, so a
    /// hang holds an answer to an old sample, which it sends on SIGCONT:
    /// what a controller that hangs at the worst moment does. Only
    /// `surfvib-controller --fault-stop-before-command` sets it.
    pub fn fault_stop_before_command(&mut self, seq: u64) {
        self.stop_before_seq = Some(seq);
    }

    /// Runs until the plant's last sample, the stop flag, a dead plant or an
    /// error. `plant_timeout`: silence after which the plant's liveness is
    /// checked.
    pub fn run(
        &self,
        runner: &mut Runner,
        wait: Wait,
        plant_timeout: Duration,
        stop: &AtomicBool,
        hooks: &mut dyn Hooks,
    ) -> Ending {
        let mut watch = Silence::new(plant_timeout);
        match wait {
            Wait::Busy => self.run_busy(runner, &mut watch, stop, hooks),
            Wait::Event | Wait::Listener => {
                let Some(listener) = &self.events else {
                    return Ending::Failed("event wait without a listener".into());
                };
                // Either way the notifications are consumed and the samples
                // are read after the wait; a timeout or a signal (EINTR)
                // just loops.
                if wait == Wait::Listener {
                    let mut wait_once = || match listener.timed_wait(|_| {}, EVENT_POLL) {
                        Ok(_) | Err(ListenerWaitError::InterruptSignal) => Ok(()),
                        Err(e) => Err(format!("waiting on the sample listener: {e:?}")),
                    };
                    return self.run_notified(&mut wait_once, runner, &mut watch, stop, hooks);
                }
                // Signals are ours (the stop flag); the WaitSet must not
                // install its own.
                let waitset = match WaitSetBuilder::new()
                    .signal_handling_mode(SignalHandlingMode::Disabled)
                    .create::<ipc::Service>()
                {
                    Ok(w) => w,
                    Err(e) => return Ending::Failed(format!("creating the WaitSet: {e:?}")),
                };
                let guard = match waitset.attach_notification(listener) {
                    Ok(g) => g,
                    Err(e) => {
                        return Ending::Failed(format!("attaching the sample listener: {e:?}"))
                    }
                };
                let mut wait_once = || {
                    waitset
                        .wait_and_process_once_with_timeout(
                            |id| {
                                if id.has_event_from(&guard) {
                                    let _ = listener.try_wait(|_| {});
                                }
                                CallbackProgression::Continue
                            },
                            EVENT_POLL,
                        )
                        .map(drop)
                        .map_err(|e| format!("waiting on the WaitSet: {e:?}"))
                };
                self.run_notified(&mut wait_once, runner, &mut watch, stop, hooks)
            }
        }
    }

    fn run_busy(
        &self,
        runner: &mut Runner,
        watch: &mut Silence,
        stop: &AtomicBool,
        hooks: &mut dyn Hooks,
    ) -> Ending {
        let mut spins: u32 = 0;
        loop {
            match self.samples.receive() {
                Ok(Some(sample)) => {
                    let now = monotonic_ns();
                    let s = *sample;
                    drop(sample);
                    watch.heard(now);
                    if let Some(end) = self.handle(runner, &s, now, hooks) {
                        return end;
                    }
                    spins = 0;
                    continue;
                }
                Ok(None) => {}
                Err(e) => return Ending::Failed(format!("receiving a sample: {e:?}")),
            }
            spins = spins.wrapping_add(1);
            if spins % 256 == 0 && stop.load(Ordering::Relaxed) {
                return Ending::Stopped;
            }
            if spins % SPINS_PER_YIELD == 0 {
                if let Some(end) = watch.check(monotonic_ns(), &self.instance) {
                    return end;
                }
                std::thread::yield_now();
            } else {
                std::hint::spin_loop();
            }
        }
    }

    /// The event-driven loop: `wait_once` sleeps until a notification or
    /// [`EVENT_POLL`].
    fn run_notified(
        &self,
        wait_once: &mut dyn FnMut() -> Result<(), String>,
        runner: &mut Runner,
        watch: &mut Silence,
        stop: &AtomicBool,
        hooks: &mut dyn Hooks,
    ) -> Ending {
        loop {
            if stop.load(Ordering::Relaxed) {
                return Ending::Stopped;
            }
            if let Err(e) = wait_once() {
                return Ending::Failed(e);
            }
            loop {
                match self.samples.receive() {
                    Ok(Some(sample)) => {
                        let now = monotonic_ns();
                        let s = *sample;
                        drop(sample);
                        watch.heard(now);
                        if let Some(end) = self.handle(runner, &s, now, hooks) {
                            return end;
                        }
                    }
                    Ok(None) => break,
                    Err(e) => return Ending::Failed(format!("receiving a sample: {e:?}")),
                }
            }
            if let Some(end) = watch.check(monotonic_ns(), &self.instance) {
                return end;
            }
        }
    }

    /// One sample: run the law if due and publish the answer.
    fn handle(
        &self,
        runner: &mut Runner,
        s: &PlantSample,
        now: u64,
        hooks: &mut dyn Hooks,
    ) -> Option<Ending> {
        let step = match runner.on_sample(s, now) {
            Ok(step) => step,
            Err(e) => return Some(Ending::Protocol(e)),
        };
        if let Some(prev) = step.restarted_from {
            hooks.plant_restarted(prev, s.tick);
        }
        if let Some(mut cmd) = step.command {
            if self.stop_before_seq == Some(cmd.seq) {
                // SAFETY: raise(2) with a valid signal number.
                unsafe { libc::raise(libc::SIGSTOP) };
            }
            cmd.send_time_ns = monotonic_ns();
            let Some(commands) = &self.commands else {
                return Some(Ending::Failed(
                    "a command to send before Ports::connect".into(),
                ));
            };
            if let Err(e) = commands.send_copy(cmd) {
                return Some(Ending::Failed(format!("sending a command: {e:?}")));
            }
        }
        step.last.then_some(Ending::Final)
    }
}

/// How long the plant has been silent, and whether it is still alive.
struct Silence {
    timeout_ns: u64,
    since_ns: u64,
}

impl Silence {
    fn new(timeout: Duration) -> Silence {
        Silence {
            timeout_ns: timeout.as_nanos() as u64,
            since_ns: monotonic_ns(),
        }
    }

    fn heard(&mut self, now: u64) {
        self.since_ns = now;
    }

    /// After a silence of the timeout: gone if no plant node is alive;
    /// otherwise it is merely quiet (e.g. paused), and the clock restarts.
    fn check(&mut self, now: u64, instance: &Instance) -> Option<Ending> {
        let silent = now.saturating_sub(self.since_ns);
        if silent < self.timeout_ns {
            return None;
        }
        // Only a listing that saw every node counts: one it could not read
        // (no descriptors left) may be the plant, which is then not gone.
        if instance.live_nodes_checked("plant") == Some(0) {
            return Some(Ending::PlantGone {
                silent_s: silent as f64 * 1e-9,
            });
        }
        self.since_ns = now;
        None
    }
}

enum Retry {
    /// Not there yet: the named service.
    Later(String),
    Never(OpenError),
}

type CommandService =
    iceoryx2::service::port_factory::publish_subscribe::PortFactory<ipc::Service, Command, ()>;

type Opened = (
    Subscriber<ipc::Service, PlantSample, ()>,
    CommandService,
    Option<Listener<ipc::Service>>,
    Subscriber<ipc::Service, PlantSettings, ()>,
);

fn try_open(instance: &Instance, node: &Node<ipc::Service>, wait: Wait) -> Result<Opened, Retry> {
    let samples_name = instance.service_name(Service::Samples);
    let samples = node
        .service_builder(&samples_name)
        .publish_subscribe::<PlantSample>()
        .open()
        .map_err(|e| pubsub_error(e, instance, Service::Samples, "PlantSample"))?;
    let commands_name = instance.service_name(Service::Commands);
    let commands = node
        .service_builder(&commands_name)
        .publish_subscribe::<Command>()
        .open()
        .map_err(|e| pubsub_error(e, instance, Service::Commands, "Command"))?;
    let events = match wait {
        Wait::Busy => None,
        Wait::Event | Wait::Listener => {
            let name = instance.service_name(Service::SampleEvents);
            let service = node
                .service_builder(&name)
                .event()
                .open()
                .map_err(|e| event_error(e, &name))?;
            Some(service.listener_builder().create().map_err(|e| {
                Retry::Never(OpenError::Failed(format!(
                    "cannot listen on {}: {e:?}",
                    name.as_str()
                )))
            })?)
        }
    };
    let subscriber = samples.subscriber_builder().create().map_err(|e| {
        Retry::Never(OpenError::Failed(format!(
            "cannot subscribe to {}: {e:?}",
            samples_name.as_str()
        )))
    })?;
    // The plant creates the settings service last: once it is there, so
    // is everything else.
    let settings_name = instance.service_name(Service::Settings);
    let settings = node
        .service_builder(&settings_name)
        .publish_subscribe::<PlantSettings>()
        .open()
        .map_err(|e| pubsub_error(e, instance, Service::Settings, "PlantSettings"))?
        .subscriber_builder()
        .create()
        .map_err(|e| {
            Retry::Never(OpenError::Failed(format!(
                "cannot subscribe to {}: {e:?}",
                settings_name.as_str()
            )))
        })?;
    Ok((subscriber, commands, events, settings))
}

fn pubsub_error(
    e: PublishSubscribeOpenError,
    instance: &Instance,
    service: Service,
    payload: &str,
) -> Retry {
    use PublishSubscribeOpenError as E;
    let name = instance.service_name(service);
    match e {
        E::DoesNotExist
        | E::HangsInCreation
        | E::IsMarkedForDestruction
        | E::ServiceInCorruptedState
        | E::Interrupt => Retry::Later(name.as_str().to_string()),
        E::IncompatibleTypes => Retry::Never(OpenError::Incompatible(format!(
            "service {} carries payload type {} but this controller speaks {} (protocol version {}): \
             the plant was built with another protocol version; nothing was read",
            name.as_str(),
            instance
                .payload_type_of(service)
                .unwrap_or_else(|| "(unknown)".into()),
            // SAFETY: type_name only returns the derive's constant string.
            unsafe { payload_type_name(payload) },
            surfvib_shared::wire::PROTOCOL_VERSION,
        ))),
        other => Retry::Never(OpenError::Failed(format!(
            "cannot open service {}: {other:?}",
            name.as_str()
        ))),
    }
}

/// # Safety
/// Calls `ZeroCopySend::type_name`, which only returns a constant.
unsafe fn payload_type_name(payload: &str) -> &'static str {
    use iceoryx2::prelude::ZeroCopySend;
    match payload {
        "PlantSample" => PlantSample::type_name(),
        "PlantSettings" => PlantSettings::type_name(),
        _ => Command::type_name(),
    }
}

fn event_error(e: EventOpenError, name: &ServiceName) -> Retry {
    use EventOpenError as E;
    match e {
        E::DoesNotExist | E::HangsInCreation | E::ServiceInCorruptedState | E::Interrupt => {
            Retry::Later(name.as_str().to_string())
        }
        other => Retry::Never(OpenError::Failed(format!(
            "cannot open event service {}: {other:?}",
            name.as_str()
        ))),
    }
}
