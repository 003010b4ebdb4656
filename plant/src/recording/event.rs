//! Events of a run: small `Copy` records on the `/events` channel.
//!
//! Some are derived by the recorder thread from the stream it records
//! ([`EventDeriver`]: watchdog transitions, the first command, rejected
//! commands, the final sample), so the tick loop does not have to send them.
//! The others only the tick loop knows about ([`EventKind::is_derived`] is
//! false for them); it sends them as
//! [`Record::Event`](crate::rt::recorder::Record::Event).

use surfvib_shared::wire::{Command, PlantSample, FLAG_FINAL, FLAG_WATCHDOG};

/// One event. Plain `Copy` data: sending it from the tick thread allocates
/// nothing.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Event {
    /// Plant tick when it happened.
    pub tick: u64,
    /// Simulated time when it happened, s.
    pub sim_time_s: f64,
    /// What happened.
    pub kind: EventKind,
    /// A number that goes with it (see [`EventKind`]; 0 if none).
    pub value: f64,
}

macro_rules! event_kinds {
    ($($(#[$doc:meta])* $variant:ident = $name:literal, derived: $derived:literal;)*) => {
        /// What an [`Event`] reports. Written as its snake_case name.
        #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
        pub enum EventKind {
            $($(#[$doc])* $variant,)*
        }

        impl EventKind {
            /// Every kind, in declaration order.
            pub const ALL: &'static [EventKind] = &[$(EventKind::$variant),*];

            /// The name written into the recording.
            pub fn name(self) -> &'static str {
                match self {
                    $(EventKind::$variant => $name,)*
                }
            }

            /// The kind with this name.
            pub fn from_name(name: &str) -> Option<EventKind> {
                match name {
                    $($name => Some(EventKind::$variant),)*
                    _ => None,
                }
            }

            /// Whether the recorder derives it from the recorded stream (the
            /// tick loop must not send it too).
            pub fn is_derived(self) -> bool {
                match self {
                    $(EventKind::$variant => $derived,)*
                }
            }
        }
    };
}

event_kinds! {
    /// The watchdog put the vibrator into its safe state. Value: 0.
    WatchdogTripped = "watchdog_tripped", derived: true;
    /// A fresh command released the watchdog. Value: 0.
    WatchdogCleared = "watchdog_cleared", derived: true;
    /// The first command from a controller arrived. Value: its `seq`.
    ControllerSeen = "controller_seen", derived: true;
    /// Commands were rejected since the last sample. Value: rejected so far.
    CommandRejected = "command_rejected", derived: true;
    /// The last sample of the run was recorded. Value: 0.
    RunFinished = "run_finished", derived: true;
    /// A command was ignored as stale. Value: its `seq`. (Tick loop.)
    CommandStale = "command_stale", derived: false;
    /// A command was refused: amplitude or frequency NaN or infinite.
    /// Value: its `seq`. (Tick loop; one event per refused command, the
    /// reason in the name, as in `commands_rejected_by_reason`.)
    CommandRefusedNotFinite = "command_refused_not_finite", derived: false;
    /// A command was refused: amplitude negative or above the drive's limit.
    /// Value: its `seq`. (Tick loop.)
    CommandRefusedAmplitude = "command_refused_amplitude_out_of_range", derived: false;
    /// A command was refused: an enabled frequency outside the drive's
    /// limits. Value: its `seq`. (Tick loop.)
    CommandRefusedFrequency = "command_refused_frequency_out_of_range", derived: false;
    /// A command was refused: `enable` neither 0 nor 1. Value: its `seq`.
    /// (Tick loop.)
    CommandRefusedBadEnable = "command_refused_bad_enable", derived: false;
    /// A command was refused: it answers a tick the plant has not sent yet.
    /// Value: its `seq`. (Tick loop.)
    CommandRefusedFutureTick = "command_refused_future_tick", derived: false;
    /// A command was refused: another protocol version. Value: its `seq`.
    /// (Tick loop.)
    CommandRefusedWrongVersion = "command_refused_wrong_version", derived: false;
    /// A command was dropped by a scenario's `command_loss` window. Value:
    /// its `seq`. (Tick loop.)
    CommandLost = "command_lost", derived: false;
    /// Commands were overwritten in the plant's buffer before it read them
    /// (a gap in `seq` before this command). Value: how many. (Tick loop.)
    CommandsOverwritten = "commands_overwritten", derived: false;
    /// Lockstep: no answering command within the timeout. Value: timeouts so
    /// far. (Tick loop.)
    LockstepTimeout = "lockstep_timeout", derived: false;
    /// Lockstep: after `LOCKSTEP_GIVE_UP` timeouts in a row the plant stops
    /// waiting for the controller and runs on at full speed (safe state by
    /// the watchdog) until a command arrives again. Value: 0. (Tick loop.)
    LockstepGaveUp = "lockstep_gave_up", derived: false;
    /// Lockstep: a command arrived after the plant gave up waiting; it waits
    /// at every control boundary again. Value: the command's `seq`. (Tick loop.)
    LockstepResumed = "lockstep_resumed", derived: false;
    /// A tick finished more than a tick late. Value: lateness, s. (Tick loop.)
    Overrun = "overrun", derived: false;
    /// SIGINT / SIGTERM asked the run to stop early. Value: 0. (Tick loop.)
    StopRequested = "stop_requested", derived: false;
    /// A scenario event (`[[scenario.events]]`) was reached at the start
    /// of this tick: applied by the plant, or, for the launcher's
    /// `controller_kill` / `controller_hang`, only marked. Value: its index
    /// in the timeline. (Tick loop.)
    ScenarioEvent = "scenario_event", derived: false;
    /// The vibrator's stroke limit began to bind after at least
    /// `QUIET_S` (1 s) of not binding. Value: 0.
    /// (Tick loop; the rule is in [`crate::rt::saturation`].)
    StrokeLimitBound = "stroke_limit_bound", derived: false;
    /// The stroke limit has not bound for `QUIET_S` (or the run ended).
    /// Value: seconds it bound since its `stroke_limit_bound`. (Tick loop.)
    StrokeLimitReleased = "stroke_limit_released", derived: false;
    /// As `stroke_limit_bound`, for the piston speed (flow) limit.
    SpeedLimitBound = "speed_limit_bound", derived: false;
    /// As `stroke_limit_released`, for the piston speed (flow) limit.
    SpeedLimitReleased = "speed_limit_released", derived: false;
    /// As `stroke_limit_bound`, for the force limit.
    ForceLimitBound = "force_limit_bound", derived: false;
    /// As `stroke_limit_released`, for the force limit.
    ForceLimitReleased = "force_limit_released", derived: false;
    /// As `stroke_limit_bound`, for the hydraulic power limit.
    PowerLimitBound = "power_limit_bound", derived: false;
    /// As `stroke_limit_released`, for the hydraulic power limit.
    PowerLimitReleased = "power_limit_released", derived: false;
}

impl std::fmt::Display for EventKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// Derives the [`EventKind::is_derived`] events from the recorded stream.
/// Deterministic: it looks only at the records' contents, in their order.
#[derive(Debug, Clone, Default)]
pub struct EventDeriver {
    last_sample: Option<(u64, f64, u32, u64)>, // tick, sim time, flags, rejected
    seen_command: bool,
}

impl EventDeriver {
    pub fn new() -> Self {
        Self::default()
    }

    /// Events caused by this sample (at most three).
    pub fn on_sample(&mut self, s: &PlantSample, out: &mut impl FnMut(Event)) {
        let ev = |kind, value| Event {
            tick: s.tick,
            sim_time_s: s.sim_time_s,
            kind,
            value,
        };
        let (was_tripped, rejected_before) = match self.last_sample {
            Some((_, _, flags, rejected)) => (flags & FLAG_WATCHDOG != 0, rejected),
            None => (false, 0),
        };
        let tripped = s.flags & FLAG_WATCHDOG != 0;
        if tripped && !was_tripped {
            out(ev(EventKind::WatchdogTripped, 0.0));
        } else if !tripped && was_tripped {
            out(ev(EventKind::WatchdogCleared, 0.0));
        }
        if s.rejected_commands > rejected_before {
            out(ev(EventKind::CommandRejected, s.rejected_commands as f64));
        }
        if s.flags & FLAG_FINAL != 0 {
            out(ev(EventKind::RunFinished, 0.0));
        }
        self.last_sample = Some((s.tick, s.sim_time_s, s.flags, s.rejected_commands));
    }

    /// Events caused by this command (at most one).
    pub fn on_command(&mut self, c: &Command, out: &mut impl FnMut(Event)) {
        if !self.seen_command {
            self.seen_command = true;
            let (tick, sim_time_s) = match self.last_sample {
                Some((tick, t, _, _)) => (tick, t),
                None => (0, 0.0),
            };
            out(Event {
                tick,
                sim_time_s,
                kind: EventKind::ControllerSeen,
                value: c.seq as f64,
            });
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip() {
        for &k in EventKind::ALL {
            assert_eq!(EventKind::from_name(k.name()), Some(k));
        }
        assert_eq!(EventKind::from_name("nope"), None);
    }

    #[test]
    fn watchdog_transitions_and_rejections_become_events() {
        let mut d = EventDeriver::new();
        let mut got = Vec::new();
        let mut s = PlantSample {
            flags: FLAG_WATCHDOG,
            ..PlantSample::default()
        };
        d.on_sample(&s, &mut |e| got.push(e.kind));
        s.tick = 1;
        d.on_sample(&s, &mut |e| got.push(e.kind));
        d.on_command(
            &Command {
                seq: 1,
                ..Command::default()
            },
            &mut |e| got.push(e.kind),
        );
        d.on_command(
            &Command {
                seq: 2,
                ..Command::default()
            },
            &mut |e| got.push(e.kind),
        );
        s.tick = 2;
        s.flags = FLAG_FINAL;
        s.rejected_commands = 2;
        d.on_sample(&s, &mut |e| got.push(e.kind));
        assert_eq!(
            got,
            [
                EventKind::WatchdogTripped,
                EventKind::ControllerSeen,
                EventKind::WatchdogCleared,
                EventKind::CommandRejected,
                EventKind::RunFinished
            ]
        );
    }
}
