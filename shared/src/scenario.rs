//! Scenarios: a run configuration plus how to run it, what happens during
//! the run, and what outcome to expect. Pure data and validation: the plant
//! and the launcher apply the timeline.
//!
//! A scenario is an ordinary config file (see [`crate::config`]) with a
//! `[scenario]` table; the shipped library is `configs/scenarios/*.toml`.
//! Every key carries its unit in its name, unknown keys are refused, and
//! [`Config::validate`](crate::config::Config::validate) checks the scenario
//! with the rest of the file.
//!
//! ```toml
//! # One line saying what the scenario is (the library's convention).
//! [scenario]
//! name = "formation-change"      # [a-z0-9_-], at most 64 characters
//! description = "..."            # optional, free text
//! base = "../paper.toml"         # optional: inherit the sections not given here
//! mode = "lockstep"              # lockstep | real_time
//! duration_s = 60.0              # sim time, in (0, 86400] s
//! controller = "adaptive"        # fixed | scan | adaptive | external (default adaptive)
//! # fixed_amplitude_kn = 20.0    # only with controller = "fixed"
//! # fixed_frequency_hz = 10.0    # only with controller = "fixed"
//!
//! [scenario.expect]              # the outcome the test suite asserts; all optional
//! min_wob_gain_percent = 50.0    # mean WOB vs the same run without vibration
//! max_grade = 1                  # highest vibration grade anywhere (ground truth)
//! max_watchdog_trips = 0
//!
//! [[scenario.events]]
//! at_s = 30.0                    # trigger: sim time, s ...
//! kind = "rop_law"               # ... the event's name, then its fields
//! rop_coefficient_m_per_s_per_kn = 2.5e-5
//!
//! [[scenario.events]]
//! at_bit_depth_m = 4200.5        # ... or bit depth, m MD (exactly one trigger)
//! kind = "end"
//! ```
//!
//! # Base files
//!
//! `base` names another config file, relative to the scenario file. It must
//! be a complete config by itself (it may be a scenario, and may have a base
//! of its own); it is loaded and validated first, and errors in it name it.
//! Every top-level section the scenario does not give (`[well]`, `[fluid]`,
//! `[string]`, `[friction]`, `[bit]`, `[operation]`, `[numerics]`,
//! `[telemetry]`, `[vibrator]`) is taken whole from the base; a section the
//! scenario gives replaces the base's section whole (no key-by-key merge, so
//! what a section says is all in one file; its omitted keys take their
//! defaults, not the base's). A `[vibrator]` without `model` follows the
//! loaded config's own `operation.excitation`. The base's own `[scenario]` is not
//! inherited. A `well.survey` taken from the base stays relative to the
//! base file (it is rewritten relative to the scenario). The loaded
//! [`Config`](crate::config::Config) is complete and its `base` is `None`,
//! so writing it out (`Config::to_toml`) gives a standalone file.
//!
//! # Triggers
//!
//! Every event has exactly one trigger:
//!
//! - `at_s`: sim time, s, in `[0, duration_s)`. The event applies at the
//!   start of the first plant tick whose sim time is `>= at_s`.
//! - `at_bit_depth_m`: bit depth along the hole, m MD (the true bit depth,
//!   `GroundTruth::bit_depth_m`). The bit starts at TD, so it must be deeper
//!   than TD and at most [`DRILLING_ALLOWANCE_M`] beyond it. The event
//!   applies at the start of the first tick at which the bit depth is `>=`
//!   it.
//!
//! Each event applies once. Time-triggered events must be listed in the
//! order they happen (non-decreasing `at_s`), and so must depth-triggered
//! ones (non-decreasing `at_bit_depth_m`); the two kinds may interleave.
//! Events with the same trigger value apply in file order. An event listed
//! after an `end` with the same kind of trigger could never happen and is
//! refused.
//!
//! # Events
//!
//! `kind` names the event; its other keys are the event's. What the plant
//! (or the launcher, for the controller events) does:
//!
//! | kind | keys | effect |
//! |------|------|--------|
//! | `nominal_wob` | `nominal_wob_kn` (in [0, 10000]), optional `ramp_s` (in (0, 86400]) | the driller's setpoint changes: the hook load is reset for this nominal WOB, linearly over `ramp_s` seconds (a driller slacking off), or as a step without it (like `operation.nominal_wob_kn` at the start) |
//! | `friction` | `from_md_m`, `to_md_m`, `mu_static`, `mu_dynamic` | wall friction coefficients of the string between the two MDs (of the hole; `0 <= from < to <= TD`) change (a lubricant pill, a new formation); other friction parameters stay; a later event overrides an earlier one where they overlap |
//! | `rop_law` | any of `rop_coefficient_m_per_s_per_kn`, `wob_critical_kn`, `wob_exponent` (at least one) | the given constants of the bit's ROP law replace the current ones (harder rock); the others stay |
//! | `telemetry` | `mode` (required) and any `[telemetry]` key | the channel is replaced by the one this table describes, exactly as `[telemetry]` would (keys not given take their defaults for the new mode, not the old channel's values); what was in flight in the old channel is lost; the last delivered values keep their age |
//! | `telemetry_dropout` | `duration_s` | nothing reaches the surface during `[t, t + duration_s)`; transmissions in the window are lost |
//! | `sensor_fault` | `sensor`, `fault`, the fault's value, `seed`, `duration_s` | see [`SensorFault`] |
//! | `actuator_limits` | any of `max_amplitude_kn`, `min_frequency_hz`, `max_frequency_hz`, `amplitude_rate_kn_per_s`, `frequency_rate_hz_per_s` (at least one) | the vibrator's drive limits (the `[vibrator]` keys of the same names, which the plant's flags of the same names override at start) change; the current target is clamped into them and the drive follows at its rate limits; commands outside them are rejected as always |
//! | `command_loss` | `duration_s` | commands sent during `[t, t + duration_s)` never reach the plant (the watchdog sees no fresh command); in lockstep the plant does not wait for them |
//! | `controller_kill` | `restart_after_s` (optional) | the controller process is killed (SIGKILL); with `restart_after_s` a new one is started that much sim time later. Needs a controller the launcher starts (not `external`) |
//! | `controller_hang` | `duration_s` | the controller stops (SIGSTOP) and resumes (SIGCONT) `duration_s` of sim time later. Not with `external` |
//! | `end` | (none) | the run ends there, normally, as if `duration_s` had elapsed (an end condition by time or by bit depth) |
//!
//! # Validation
//!
//! Besides types and unknown keys (refused at parse time, naming the event
//! index, e.g. `scenario.events[3]: unknown variant `lubricate`, expected
//! one of ...`), [`Scenario`] checks, with the field as a dotted path
//! (`scenario.events[3].at_s`), the value and what is allowed: every number
//! finite and in range; exactly one trigger per event (at parse time);
//! triggers in order (naming both events and their values) and within the
//! run; depth triggers and friction intervals within the well's TD (for a
//! survey well the TD is only known from the config when every string
//! section has a length; otherwise [`Scenario::validate_for_td`] must be
//! called once the survey is read); fault values in the sensor's unit;
//! expectations consistent (min <= max).

use std::fmt;

use serde::de::{self, DeserializeSeed, SeqAccess, Visitor};
use serde::{Deserialize, Deserializer, Serialize, Serializer};

use crate::checks::{shown, Bound, Checks, Range};
use crate::config::{ConfigError, Telemetry};
use crate::units::{g_to_m_per_s2, kn_to_n};

/// How far beyond TD a depth trigger may be, m: more than any test or
/// demonstration run drills (at 30 m/h, over 3 h), little enough that a
/// trigger typed as TVD or in feet is caught.
pub const DRILLING_ALLOWANCE_M: f64 = 100.0;

/// Longest run or event window, s (a day).
pub const MAX_DURATION_S: f64 = 86_400.0;

/// Every event name (`kind`), in the order of [`Action`].
pub const EVENT_KINDS: [&str; 11] = [
    "nominal_wob",
    "friction",
    "rop_law",
    "telemetry",
    "telemetry_dropout",
    "sensor_fault",
    "actuator_limits",
    "command_loss",
    "controller_kill",
    "controller_hang",
    "end",
];

/// The `[scenario]` table.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// Short identifier: `[a-z0-9_-]`, 1 to 64 characters.
    pub name: String,
    /// Free text for people; no effect. Default "".
    #[serde(default, skip_serializing_if = "String::is_empty")]
    pub description: String,
    /// Another config file, relative to this one, that supplies every
    /// section this file does not give (see the module docs). `None` once
    /// loaded: the sections it supplied are in the config.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub base: Option<String>,
    /// How `surfvib run` runs it unless `--lockstep` / `--real-time` is given.
    pub mode: RunMode,
    /// Sim time to run, s, in (0, 86400]; `--duration` overrides it. Time
    /// triggers must lie before it.
    pub duration_s: f64,
    /// Control law `surfvib run` starts unless `--controller` is given.
    /// Default `"adaptive"`.
    #[serde(default)]
    pub controller: ControllerLaw,
    /// Amplitude of the fixed law, kN, in [0, 10000]; only with
    /// `controller = "fixed"` (`--amplitude` overrides it). Default: the
    /// law's own (20 kN).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fixed_amplitude_kn: Option<f64>,
    /// Frequency of the fixed law, Hz, in (0, 1000]; only with
    /// `controller = "fixed"` (`--frequency` overrides it). Default: the
    /// law's own (10 Hz).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fixed_frequency_hz: Option<f64>,
    /// The outcome the test suite checks on the run report.
    #[serde(default, skip_serializing_if = "Expect::is_empty")]
    pub expect: Expect,
    /// The timeline (`[[scenario.events]]`), in the order the events happen.
    #[serde(
        default,
        deserialize_with = "deserialize_events",
        skip_serializing_if = "Vec::is_empty"
    )]
    pub events: Vec<Event>,
}

/// Lockstep (deterministic, as fast as it goes) or real time.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RunMode {
    /// The plant waits for the command answering each control period.
    Lockstep,
    /// 1 ms ticks on the wall clock.
    RealTime,
}

/// Which controller `surfvib run` starts.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ControllerLaw {
    /// Constant amplitude and frequency.
    Fixed,
    /// Steps through a grid of settings.
    Scan,
    /// RMS governor plus extremum seeking on frequency.
    #[default]
    Adaptive,
    /// None: another iceoryx2 client (e.g. controller/python) connects.
    External,
}

impl ControllerLaw {
    /// The name `surfvib run --controller` takes.
    pub fn name(self) -> &'static str {
        match self {
            ControllerLaw::Fixed => "fixed",
            ControllerLaw::Scan => "scan",
            ControllerLaw::Adaptive => "adaptive",
            ControllerLaw::External => "external",
        }
    }
}

/// `[scenario.expect]`: what the run report must show. Every key is
/// optional; an absent key is not checked.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Expect {
    /// Lowest acceptable `wob_gain_percent` of the run report (mean WOB
    /// against the same config offline without vibration), %, in [-100, 100000].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub min_wob_gain_percent: Option<f64>,
    /// Highest acceptable `wob_gain_percent`, %, in [-100, 100000], >= the minimum.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_wob_gain_percent: Option<f64>,
    /// Highest vibration grade (0..=7, the paper's Table 1) that may occur
    /// anywhere along the string at any time (the report's `max_grade`,
    /// from the plant's ground truth).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_grade: Option<u32>,
    /// Fewest watchdog trips the run must show (e.g. 1 after a controller crash).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub min_watchdog_trips: Option<u64>,
    /// Most watchdog trips the run may show, >= the minimum.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_watchdog_trips: Option<u64>,
}

impl Expect {
    /// No expectation at all.
    pub fn is_empty(&self) -> bool {
        *self == Expect::default()
    }
}

/// One entry of the timeline: when, and what.
#[derive(Debug, Clone, PartialEq)]
pub struct Event {
    /// `at_s` or `at_bit_depth_m`.
    pub trigger: Trigger,
    /// `kind` and its keys.
    pub action: Action,
}

/// When an event applies (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Trigger {
    /// `at_s`: at this sim time, s.
    Time(f64),
    /// `at_bit_depth_m`: when the bit reaches this depth, m MD.
    BitDepth(f64),
}

impl Trigger {
    /// The TOML key.
    pub fn key(self) -> &'static str {
        match self {
            Trigger::Time(_) => "at_s",
            Trigger::BitDepth(_) => "at_bit_depth_m",
        }
    }

    /// The value, s or m.
    pub fn value(self) -> f64 {
        match self {
            Trigger::Time(x) | Trigger::BitDepth(x) => x,
        }
    }
}

/// What an event does; `kind` in the file. See the module docs for the
/// effect of each.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum Action {
    /// The nominal WOB the hook load is set for changes.
    NominalWob {
        /// New nominal WOB, kN, >= 0.
        nominal_wob_kn: f64,
        /// Time the driller takes to slack off (or pick up) to it, s, in
        /// (0, 86400]; absent: a step.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        ramp_s: Option<f64>,
    },
    /// Friction coefficients change over an MD interval.
    Friction {
        /// Top of the interval, m MD, >= 0.
        from_md_m: f64,
        /// Bottom of the interval, m MD, > from_md_m, <= TD.
        to_md_m: f64,
        /// Static coefficient, in [mu_dynamic, 2].
        mu_static: f64,
        /// Dynamic coefficient, in [0, 2].
        mu_dynamic: f64,
    },
    /// Constants of the ROP law change; absent ones stay.
    RopLaw {
        /// K', m/s per kN^a, >= 0 (like `bit.rop_coefficient_m_per_s_per_kn`).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        rop_coefficient_m_per_s_per_kn: Option<f64>,
        /// WOB below which the bit does not drill, kN, >= 0.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        wob_critical_kn: Option<f64>,
        /// Exponent a, in (0, 5].
        #[serde(default, skip_serializing_if = "Option::is_none")]
        wob_exponent: Option<f64>,
    },
    /// The telemetry channel is replaced by this one (`mode` required).
    Telemetry(Telemetry),
    /// Nothing reaches the surface for a while.
    TelemetryDropout {
        /// Length of the window, s, in (0, 86400].
        duration_s: f64,
    },
    /// A sensor goes wrong.
    SensorFault(SensorFault),
    /// The vibrator's limits change.
    ActuatorLimits(ActuatorLimits),
    /// Commands are lost for a while.
    CommandLoss {
        /// Length of the window, s, in (0, 86400].
        duration_s: f64,
    },
    /// The controller process is killed.
    ControllerKill {
        /// Start a new controller this long after, s, in (0, 86400]; absent: never.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        restart_after_s: Option<f64>,
    },
    /// The controller process stops for a while.
    ControllerHang {
        /// Sim time until it resumes, s, in (0, 86400].
        duration_s: f64,
    },
    /// The run ends.
    End {},
}

impl Action {
    /// The event's `kind`.
    pub fn kind(&self) -> &'static str {
        match self {
            Action::NominalWob { .. } => "nominal_wob",
            Action::Friction { .. } => "friction",
            Action::RopLaw { .. } => "rop_law",
            Action::Telemetry(_) => "telemetry",
            Action::TelemetryDropout { .. } => "telemetry_dropout",
            Action::SensorFault(_) => "sensor_fault",
            Action::ActuatorLimits(_) => "actuator_limits",
            Action::CommandLoss { .. } => "command_loss",
            Action::ControllerKill { .. } => "controller_kill",
            Action::ControllerHang { .. } => "controller_hang",
            Action::End {} => "end",
        }
    }
}

/// Which sensor a fault hits. Downhole sensors fail at the tool, before the
/// telemetry (which still quantises and delays what they read); surface
/// sensors before the plant derives anything from them (the surface RMS is
/// computed from the faulty acceleration).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Sensor {
    /// Downhole weight on bit (the value the MWD tool sends), kN.
    Wob,
    /// Downhole (near-bit) running RMS acceleration, g.
    DownholeRms,
    /// Hook load at the surface, kN.
    HookLoad,
    /// Surface acceleration, g.
    SurfaceAccel,
}

/// The unit a sensor's fault values are written in.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SensorUnit {
    /// Forces: keys end in `_kn`.
    Kn,
    /// Accelerations: keys end in `_g`.
    G,
}

impl Sensor {
    /// The unit its fault values take.
    pub fn unit(self) -> SensorUnit {
        match self {
            Sensor::Wob | Sensor::HookLoad => SensorUnit::Kn,
            Sensor::DownholeRms | Sensor::SurfaceAccel => SensorUnit::G,
        }
    }

    /// The name in the file.
    pub fn name(self) -> &'static str {
        match self {
            Sensor::Wob => "wob",
            Sensor::DownholeRms => "downhole_rms",
            Sensor::HookLoad => "hook_load",
            Sensor::SurfaceAccel => "surface_accel",
        }
    }

    /// Converts a value in the sensor's unit (kN or g) to SI (N or m/s^2).
    pub fn to_si(self, x: f64) -> f64 {
        match self.unit() {
            SensorUnit::Kn => kn_to_n(x),
            SensorUnit::G => g_to_m_per_s2(x),
        }
    }
}

/// How a faulty sensor reads.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FaultKind {
    /// The true value plus a constant offset (`bias_kn` / `bias_g`, required).
    Bias,
    /// A constant: `stuck_at_kn` / `stuck_at_g`, or, when absent, the
    /// sensor's last reading before the fault.
    Stuck,
    /// The true value plus Gaussian white noise of standard deviation
    /// `std_kn` / `std_g` (required, > 0), one independent draw per reading
    /// (per tick for surface sensors, per telemetry sample for downhole
    /// ones), from a generator seeded with `seed` (default 0), so a run is
    /// reproducible.
    Noise,
}

/// A `sensor_fault` event: from the trigger for `duration_s` (or to the end
/// of the run) the sensor reads wrong. A later fault on the same sensor
/// replaces an active one. Ground truth is unaffected.
///
/// Values are in the sensor's unit, which the key names: kN for `wob` and
/// `hook_load`, g for `downhole_rms` and `surface_accel`; only the keys of
/// the chosen `fault` may be given. [`SensorFault::spec`] gives the fault in SI.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SensorFault {
    /// `"wob"`, `"downhole_rms"`, `"hook_load"` or `"surface_accel"`.
    pub sensor: Sensor,
    /// `"bias"`, `"stuck"` or `"noise"`.
    pub fault: FaultKind,
    /// Bias of a force sensor, kN, in [-10000, 10000].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub bias_kn: Option<f64>,
    /// Bias of an acceleration sensor, g, in [-100, 100].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub bias_g: Option<f64>,
    /// Stuck value of a force sensor, kN, in [-10000, 10000] (WOB >= 0).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stuck_at_kn: Option<f64>,
    /// Stuck value of an acceleration sensor, g, in [-100, 100] (RMS >= 0).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stuck_at_g: Option<f64>,
    /// Noise standard deviation of a force sensor, kN, in (0, 10000].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub std_kn: Option<f64>,
    /// Noise standard deviation of an acceleration sensor, g, in (0, 100].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub std_g: Option<f64>,
    /// Seed of the noise generator (noise only). Default 0.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub seed: Option<u64>,
    /// How long the fault lasts, s, in (0, 86400]; absent: to the end of the run.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub duration_s: Option<f64>,
}

/// A validated sensor fault in SI (N, m/s^2), for the plant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum FaultSpec {
    /// Reads true + `offset`.
    Bias { offset: f64 },
    /// Reads `value`, or the last reading before the fault when `None`.
    Stuck { value: Option<f64> },
    /// Reads true + N(0, std^2), drawn from a generator seeded with `seed`.
    Noise { std: f64, seed: u64 },
}

impl SensorFault {
    /// The fault in SI. Meaningful once validated (the keys of the fault
    /// given in the sensor's unit); a missing required value reads as 0.
    pub fn spec(&self) -> FaultSpec {
        let (bias, stuck, std) = match self.sensor.unit() {
            SensorUnit::Kn => (self.bias_kn, self.stuck_at_kn, self.std_kn),
            SensorUnit::G => (self.bias_g, self.stuck_at_g, self.std_g),
        };
        let si = |x: Option<f64>| x.map(|v| self.sensor.to_si(v));
        match self.fault {
            FaultKind::Bias => FaultSpec::Bias {
                offset: si(bias).unwrap_or(0.0),
            },
            FaultKind::Stuck => FaultSpec::Stuck { value: si(stuck) },
            FaultKind::Noise => FaultSpec::Noise {
                std: si(std).unwrap_or(0.0),
                seed: self.seed.unwrap_or(0),
            },
        }
    }
}

/// An `actuator_limits` event: the limits given replace the current ones
/// (the `[vibrator]` keys of the same names, with the same ranges; at least
/// one key).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ActuatorLimits {
    /// Largest force amplitude, kN, in [0, 10000] (0: the vibrator is off).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_amplitude_kn: Option<f64>,
    /// Lowest frequency, Hz, in (0, 1000].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub min_frequency_hz: Option<f64>,
    /// Highest frequency, Hz, in (0, 1000], >= min_frequency_hz when both are given.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_frequency_hz: Option<f64>,
    /// Amplitude rate limit, kN/s, in (0, 1e6].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub amplitude_rate_kn_per_s: Option<f64>,
    /// Frequency rate limit, Hz/s, in (0, 1e4].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub frequency_rate_hz_per_s: Option<f64>,
}

// ---- (de)serialization of events ----

impl Serialize for Event {
    /// The event's table as it is written: the trigger, `kind`, then the
    /// kind's keys.
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        use serde::ser::{Error as _, SerializeMap as _};
        let table = toml::Table::try_from(&self.action).map_err(S::Error::custom)?;
        let mut m = s.serialize_map(Some(table.len() + 1))?;
        m.serialize_entry(self.trigger.key(), &self.trigger.value())?;
        if let Some(kind) = table.get("kind") {
            m.serialize_entry("kind", kind)?;
        }
        for (k, v) in table.iter().filter(|(k, _)| *k != "kind") {
            m.serialize_entry(k, v)?;
        }
        m.end()
    }
}

impl<'de> Deserialize<'de> for Event {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Event, D::Error> {
        EventSeed { index: None }.deserialize(d)
    }
}

/// Deserializes one event, knowing its index for messages.
struct EventSeed {
    index: Option<usize>,
}

impl<'de> DeserializeSeed<'de> for EventSeed {
    type Value = Event;

    fn deserialize<D: Deserializer<'de>>(self, d: D) -> Result<Event, D::Error> {
        let table = toml::Table::deserialize(d)?;
        Event::from_table(self.index, table).map_err(de::Error::custom)
    }
}

fn deserialize_events<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<Event>, D::Error> {
    struct Events;
    impl<'de> Visitor<'de> for Events {
        type Value = Vec<Event>;
        fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
            f.write_str("an array of event tables ([[scenario.events]])")
        }
        fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Vec<Event>, A::Error> {
            let mut events = Vec::new();
            while let Some(e) = seq.next_element_seed(EventSeed {
                index: Some(events.len()),
            })? {
                events.push(e);
            }
            Ok(events)
        }
    }
    d.deserialize_seq(Events)
}

impl Event {
    /// An event from its table (`at_s` or `at_bit_depth_m`, `kind`, the
    /// kind's keys); the message names the event by index when known.
    fn from_table(index: Option<usize>, mut table: toml::Table) -> Result<Event, String> {
        let name = match index {
            Some(i) => format!("scenario.events[{i}]"),
            None => "event".to_owned(),
        };
        let kind = table
            .get("kind")
            .and_then(toml::Value::as_str)
            .map(str::to_owned);
        let what = match &kind {
            Some(k) => format!("{name} (kind = {k:?})"),
            None => name.clone(),
        };
        let mut number = |key: &str| -> Result<Option<f64>, String> {
            table
                .remove(key)
                .map(|v| f64::deserialize(v).map_err(|e| format!("{name}.{key}: {}", e.message())))
                .transpose()
        };
        let trigger = match (number("at_s")?, number("at_bit_depth_m")?) {
            (Some(t), None) => Trigger::Time(t),
            (None, Some(d)) => Trigger::BitDepth(d),
            (Some(t), Some(d)) => {
                return Err(format!(
                    "{what} has two triggers, at_s = {} and at_bit_depth_m = {}: give exactly one",
                    shown(t),
                    shown(d)
                ))
            }
            (None, None) => {
                return Err(format!(
                    "{what} has no trigger: give exactly one of at_s (sim time, s) or \
                     at_bit_depth_m (bit depth, m MD)"
                ))
            }
        };
        if kind.is_none() {
            return Err(format!(
                "{name} has no kind: give kind = one of {}",
                EVENT_KINDS.join(", ")
            ));
        }
        if kind.as_deref() == Some("telemetry") && !table.contains_key("mode") {
            return Err(format!(
                "{what} needs mode = \"ideal\", \"wired\" or \"mud_pulse\": the event replaces \
                 the channel, and keys not given take that mode's defaults"
            ));
        }
        let action = Action::deserialize(toml::Value::Table(table))
            .map_err(|e| format!("{what}: {}", e.message().trim()))?;
        Ok(Event { trigger, action })
    }
}

// ---- validation ----

/// The TD the scenario is checked against and where it comes from (for messages).
#[derive(Debug, Clone)]
pub(crate) struct KnownTd {
    pub(crate) td_m: f64,
    pub(crate) source: String,
}

const DURATION: Range = Range::new(Bound::Excl(0.0), Bound::Incl(MAX_DURATION_S));
const KN_VALUE: Range = Range::closed(-10_000.0, 10_000.0);
const G_VALUE: Range = Range::closed(-100.0, 100.0);
const GAIN: Range = Range::closed(-100.0, 100_000.0);
const FREQUENCY: Range = Range::new(Bound::Excl(0.0), Bound::Incl(1000.0));

impl Scenario {
    /// Checks the scenario with the well's TD known to be `td_md_m` (e.g. a
    /// survey's last MD, once the survey is read); every failure, in order.
    /// [`Config::validate`](crate::config::Config::validate) already does
    /// this when the TD is known from the config itself.
    pub fn validate_for_td(&self, td_md_m: f64) -> Vec<ConfigError> {
        let mut c = Checks::default();
        self.check(
            &mut c,
            Some(&KnownTd {
                td_m: td_md_m,
                source: format!("the well's TD = {} m", shown(td_md_m)),
            }),
        );
        c.errors
    }

    /// Every rule of the module docs; `td` when the well's TD is known.
    pub(crate) fn check(&self, c: &mut Checks, td: Option<&KnownTd>) {
        let name_ok = !self.name.is_empty()
            && self.name.len() <= 64
            && self
                .name
                .bytes()
                .all(|b| b.is_ascii_lowercase() || b.is_ascii_digit() || b == b'-' || b == b'_');
        if !name_ok {
            c.fail(
                "scenario.name",
                format!("{:?}", self.name),
                "must be 1 to 64 characters of a-z, 0-9, '-' and '_'",
            );
        }
        if let Some(b) = &self.base {
            if b.trim().is_empty() {
                c.fail(
                    "scenario.base",
                    format!("{b:?}"),
                    "must name a config file, relative to this one",
                );
            }
        }
        let duration_ok = c.number("scenario.duration_s", self.duration_s, DURATION, " s", "");
        let fixed = self.controller == ControllerLaw::Fixed;
        if let Some(a) = self.fixed_amplitude_kn {
            self.fixed_only(c, "scenario.fixed_amplitude_kn", a, fixed);
            c.number(
                "scenario.fixed_amplitude_kn",
                a,
                Range::closed(0.0, 10_000.0),
                " kN",
                "",
            );
        }
        if let Some(f) = self.fixed_frequency_hz {
            self.fixed_only(c, "scenario.fixed_frequency_hz", f, fixed);
            c.number("scenario.fixed_frequency_hz", f, FREQUENCY, " Hz", "");
        }
        self.check_expect(c);
        let duration = duration_ok.then_some(self.duration_s);
        self.check_events(c, duration, td);
    }

    fn fixed_only(&self, c: &mut Checks, field: &str, x: f64, fixed: bool) {
        if !fixed {
            c.fail(
                field,
                shown(x),
                format!(
                    "is only allowed with scenario.controller = \"fixed\" (it is {:?})",
                    self.controller.name()
                ),
            );
        }
    }

    fn check_expect(&self, c: &mut Checks) {
        let e = &self.expect;
        let min = e
            .min_wob_gain_percent
            .filter(|&x| c.number("scenario.expect.min_wob_gain_percent", x, GAIN, " %", ""));
        let max = e
            .max_wob_gain_percent
            .filter(|&x| c.number("scenario.expect.max_wob_gain_percent", x, GAIN, " %", ""));
        if let (Some(lo), Some(hi)) = (min, max) {
            if hi < lo {
                c.fail(
                    "scenario.expect.max_wob_gain_percent",
                    shown(hi),
                    format!(
                        "must be at least scenario.expect.min_wob_gain_percent = {}",
                        shown(lo)
                    ),
                );
            }
        }
        if let Some(g) = e.max_grade {
            if g > 7 {
                c.fail(
                    "scenario.expect.max_grade",
                    g.to_string(),
                    "must be a vibration grade, 0 to 7 (the paper's Table 1)",
                );
            }
        }
        if let (Some(lo), Some(hi)) = (e.min_watchdog_trips, e.max_watchdog_trips) {
            if hi < lo {
                c.fail(
                    "scenario.expect.max_watchdog_trips",
                    hi.to_string(),
                    format!("must be at least scenario.expect.min_watchdog_trips = {lo}"),
                );
            }
        }
    }

    fn check_events(&self, c: &mut Checks, duration: Option<f64>, td: Option<&KnownTd>) {
        // The last valid trigger of each kind (index, value), and the first
        // `end` of each kind, for the order rules.
        let mut last_time: Option<(usize, f64)> = None;
        let mut last_depth: Option<(usize, f64)> = None;
        let mut end_time: Option<(usize, f64)> = None;
        let mut end_depth: Option<(usize, f64)> = None;
        for (i, e) in self.events.iter().enumerate() {
            let p = format!("scenario.events[{i}]");
            match e.trigger {
                Trigger::Time(t) => {
                    let field = format!("{p}.at_s");
                    let ok = match duration {
                        Some(d) => c.number(
                            &field,
                            t,
                            Range::new(Bound::Incl(0.0), Bound::Excl(d)),
                            " s",
                            " (before scenario.duration_s: the run ends there)",
                        ),
                        None => c.number(&field, t, Range::at_least(0.0), " s", ""),
                    };
                    if ok {
                        order(c, &field, "at_s", " s", i, t, &mut last_time, end_time);
                        if matches!(e.action, Action::End {}) && end_time.is_none() {
                            end_time = Some((i, t));
                        }
                    }
                }
                Trigger::BitDepth(d) => {
                    let field = format!("{p}.at_bit_depth_m");
                    let ok = match td {
                        Some(td) => {
                            let deepest = td.td_m + DRILLING_ALLOWANCE_M;
                            let ok = d.is_finite() && d > td.td_m && d <= deepest;
                            if !ok {
                                let why = if d.is_finite() && d > deepest {
                                    format!(
                                        "it is {} m beyond TD, more than a run drills",
                                        shown(d - td.td_m)
                                    )
                                } else if d.is_finite() {
                                    "the bit starts at TD, so a depth at or above it has \
                                     already passed (use at_s = 0 to act at the start)"
                                        .to_owned()
                                } else {
                                    "it must be a finite number".to_owned()
                                };
                                c.fail(
                                    &field,
                                    shown(d),
                                    format!(
                                        "must be in ({}, {}] m MD, below TD ({}) by at most {} m: \
                                         {why}",
                                        shown(td.td_m),
                                        shown(deepest),
                                        td.source,
                                        shown(DRILLING_ALLOWANCE_M),
                                    ),
                                );
                            }
                            ok
                        }
                        None => c.number(&field, d, Range::above(0.0), " m MD", ""),
                    };
                    if ok {
                        order(
                            c,
                            &field,
                            "at_bit_depth_m",
                            " m",
                            i,
                            d,
                            &mut last_depth,
                            end_depth,
                        );
                        if matches!(e.action, Action::End {}) && end_depth.is_none() {
                            end_depth = Some((i, d));
                        }
                    }
                }
            }
            self.check_action(c, &p, &e.action, td);
        }
    }

    fn check_action(&self, c: &mut Checks, p: &str, a: &Action, td: Option<&KnownTd>) {
        let f = |key: &str| format!("{p}.{key}");
        match a {
            Action::NominalWob {
                nominal_wob_kn,
                ramp_s,
            } => {
                c.number(
                    &f("nominal_wob_kn"),
                    *nominal_wob_kn,
                    Range::closed(0.0, crate::config::MAX_FORCE_KN),
                    " kN",
                    "",
                );
                if let Some(r) = ramp_s {
                    c.number(&f("ramp_s"), *r, DURATION, " s", "");
                }
            }
            Action::Friction {
                from_md_m,
                to_md_m,
                mu_static,
                mu_dynamic,
            } => {
                let from_ok = c.number(
                    &f("from_md_m"),
                    *from_md_m,
                    Range::at_least(0.0),
                    " m MD",
                    "",
                );
                if c.number(&f("to_md_m"), *to_md_m, Range::ANY, " m MD", "") {
                    if from_ok && to_md_m <= from_md_m {
                        c.fail(
                            f("to_md_m"),
                            shown(*to_md_m),
                            format!(
                                "must be greater than {} = {} (the interval runs down the hole)",
                                f("from_md_m"),
                                shown(*from_md_m)
                            ),
                        );
                    } else if let Some(td) = td.filter(|td| *to_md_m > td.td_m) {
                        c.fail(
                            f("to_md_m"),
                            shown(*to_md_m),
                            format!(
                                "must be at most TD = {} m MD ({}): the friction interval lies \
                                 beyond TD",
                                shown(td.td_m),
                                td.source
                            ),
                        );
                    }
                }
                crate::checks::friction_coefficients(c, p, *mu_static, *mu_dynamic);
            }
            Action::RopLaw {
                rop_coefficient_m_per_s_per_kn,
                wob_critical_kn,
                wob_exponent,
            } => {
                if rop_coefficient_m_per_s_per_kn.is_none()
                    && wob_critical_kn.is_none()
                    && wob_exponent.is_none()
                {
                    c.fail(
                        p,
                        "(kind = \"rop_law\" with no constant)",
                        "must give at least one of rop_coefficient_m_per_s_per_kn, \
                         wob_critical_kn, wob_exponent",
                    );
                }
                crate::checks::rop_law(
                    c,
                    p,
                    *rop_coefficient_m_per_s_per_kn,
                    *wob_critical_kn,
                    *wob_exponent,
                );
            }
            Action::Telemetry(t) => t.check(c, p),
            Action::TelemetryDropout { duration_s } | Action::CommandLoss { duration_s } => {
                c.number(&f("duration_s"), *duration_s, DURATION, " s", "");
            }
            Action::ControllerHang { duration_s } => {
                c.number(&f("duration_s"), *duration_s, DURATION, " s", "");
                self.not_external(c, p, "controller_hang");
            }
            Action::ControllerKill { restart_after_s } => {
                if let Some(r) = restart_after_s {
                    c.number(&f("restart_after_s"), *r, DURATION, " s", "");
                }
                self.not_external(c, p, "controller_kill");
            }
            Action::SensorFault(s) => check_sensor_fault(c, p, s),
            Action::ActuatorLimits(l) => check_actuator_limits(c, p, l),
            Action::End {} => {}
        }
    }

    fn not_external(&self, c: &mut Checks, p: &str, kind: &str) {
        if self.controller == ControllerLaw::External {
            c.fail(
                format!("{p}.kind"),
                format!("{kind:?}"),
                "needs a controller the launcher starts: scenario.controller = \"external\" \
                 is started by someone else",
            );
        }
    }
}

/// The order rules for one trigger kind: not before the previous trigger of
/// the kind, not after an `end` of the kind.
#[allow(clippy::too_many_arguments)]
fn order(
    c: &mut Checks,
    field: &str,
    key: &str,
    unit: &str,
    i: usize,
    x: f64,
    last: &mut Option<(usize, f64)>,
    end: Option<(usize, f64)>,
) {
    if let Some((k, at)) = end {
        c.fail(
            field,
            shown(x),
            format!(
                "comes after the end at scenario.events[{k}].{key} = {}{unit}: it would never \
                 happen (remove it, or move the end)",
                shown(at)
            ),
        );
    } else if let Some((j, prev)) = *last {
        if x < prev {
            c.fail(
                field,
                shown(x),
                format!(
                    "must be at least scenario.events[{j}].{key} = {}{unit}: events out of \
                     order (list events with {key} in the order they happen)",
                    shown(prev)
                ),
            );
            return;
        }
    }
    *last = Some((i, x));
}

fn check_sensor_fault(c: &mut Checks, p: &str, s: &SensorFault) {
    let f = |key: &str| format!("{p}.{key}");
    let unit = s.sensor.unit();
    let sensor = s.sensor.name();
    let fault = match s.fault {
        FaultKind::Bias => "bias",
        FaultKind::Stuck => "stuck",
        FaultKind::Noise => "noise",
    };
    // (key, value, its unit, the fault it belongs to)
    let keys = [
        ("bias_kn", s.bias_kn, SensorUnit::Kn, FaultKind::Bias),
        ("bias_g", s.bias_g, SensorUnit::G, FaultKind::Bias),
        (
            "stuck_at_kn",
            s.stuck_at_kn,
            SensorUnit::Kn,
            FaultKind::Stuck,
        ),
        ("stuck_at_g", s.stuck_at_g, SensorUnit::G, FaultKind::Stuck),
        ("std_kn", s.std_kn, SensorUnit::Kn, FaultKind::Noise),
        ("std_g", s.std_g, SensorUnit::G, FaultKind::Noise),
    ];
    let unit_name = |u: SensorUnit| match u {
        SensorUnit::Kn => "kN (keys ending in _kn)",
        SensorUnit::G => "g (keys ending in _g)",
    };
    for (key, value, u, k) in keys {
        let Some(x) = value else { continue };
        if k != s.fault {
            c.fail(
                f(key),
                shown(x),
                format!(
                    "is not a key of fault = {fault:?}: {}",
                    fault_keys(s.fault, unit)
                ),
            );
        } else if u != unit {
            c.fail(
                f(key),
                shown(x),
                format!(
                    "has the wrong unit: sensor = {sensor:?} reads {}; {}",
                    unit_name(unit),
                    fault_keys(s.fault, unit)
                ),
            );
        } else {
            let range = match (k, u) {
                (FaultKind::Noise, SensorUnit::Kn) => {
                    Range::new(Bound::Excl(0.0), Bound::Incl(10_000.0))
                }
                (FaultKind::Noise, SensorUnit::G) => {
                    Range::new(Bound::Excl(0.0), Bound::Incl(100.0))
                }
                (FaultKind::Stuck, _) if matches!(s.sensor, Sensor::Wob | Sensor::DownholeRms) => {
                    match u {
                        SensorUnit::Kn => Range::closed(0.0, 10_000.0),
                        SensorUnit::G => Range::closed(0.0, 100.0),
                    }
                }
                (_, SensorUnit::Kn) => KN_VALUE,
                (_, SensorUnit::G) => G_VALUE,
            };
            let u = match u {
                SensorUnit::Kn => " kN",
                SensorUnit::G => " g",
            };
            c.number(&f(key), x, range, u, "");
        }
    }
    let required = match (s.fault, unit) {
        (FaultKind::Bias, SensorUnit::Kn) => Some(("bias_kn", s.bias_kn)),
        (FaultKind::Bias, SensorUnit::G) => Some(("bias_g", s.bias_g)),
        (FaultKind::Noise, SensorUnit::Kn) => Some(("std_kn", s.std_kn)),
        (FaultKind::Noise, SensorUnit::G) => Some(("std_g", s.std_g)),
        (FaultKind::Stuck, _) => None,
    };
    if let Some((key, None)) = required {
        c.fail(
            f(key),
            "(absent)",
            format!("must be given for fault = {fault:?} on sensor = {sensor:?}"),
        );
    }
    if let (Some(seed), false) = (s.seed, s.fault == FaultKind::Noise) {
        c.fail(
            f("seed"),
            seed.to_string(),
            format!("is only for fault = \"noise\" (this is {fault:?})"),
        );
    }
    if let Some(d) = s.duration_s {
        c.number(
            &f("duration_s"),
            d,
            DURATION,
            " s",
            " (or omit it: to the end of the run)",
        );
    }
}

/// The keys a fault takes for a sensor of unit `u`, for messages.
fn fault_keys(k: FaultKind, u: SensorUnit) -> &'static str {
    match (k, u) {
        (FaultKind::Bias, SensorUnit::Kn) => "fault = \"bias\" takes bias_kn",
        (FaultKind::Bias, SensorUnit::G) => "fault = \"bias\" takes bias_g",
        (FaultKind::Stuck, SensorUnit::Kn) => "fault = \"stuck\" takes stuck_at_kn (optional)",
        (FaultKind::Stuck, SensorUnit::G) => "fault = \"stuck\" takes stuck_at_g (optional)",
        (FaultKind::Noise, SensorUnit::Kn) => "fault = \"noise\" takes std_kn and seed",
        (FaultKind::Noise, SensorUnit::G) => "fault = \"noise\" takes std_g and seed",
    }
}

fn check_actuator_limits(c: &mut Checks, p: &str, l: &ActuatorLimits) {
    if *l == ActuatorLimits::default() {
        c.fail(
            p,
            "(kind = \"actuator_limits\" with no limit)",
            "must give at least one of max_amplitude_kn, min_frequency_hz, max_frequency_hz, \
             amplitude_rate_kn_per_s, frequency_rate_hz_per_s",
        );
    }
    crate::vibrator::check_drive(c, p, l);
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::{Config, TelemetryMode, PAPER_TOML};
    use std::path::{Path, PathBuf};

    const ORIGIN: &str = "test.toml";

    /// The paper's config plus `scenario` (TOML text of the [scenario] table and its events).
    fn with(scenario: &str) -> String {
        format!("{PAPER_TOML}\n{scenario}")
    }

    fn parse(text: &str) -> Result<Config, ConfigError> {
        Config::from_toml_str(text, ORIGIN)
    }

    const HEAD: &str = "[scenario]\nname = \"t\"\nmode = \"lockstep\"\nduration_s = 60.0\n";

    /// A scenario with one event table per element of `events` (each the
    /// body of a `[[scenario.events]]`).
    fn events(events: &[&str]) -> String {
        let mut s = with(HEAD);
        for e in events {
            s.push_str("\n[[scenario.events]]\n");
            s.push_str(e);
            s.push('\n');
        }
        s
    }

    /// The first validation error: (field, value, whole message).
    fn invalid(text: &str) -> (String, String, String) {
        match parse(text) {
            Err(e @ ConfigError::Invalid { .. }) => {
                let shown = e.to_string();
                let ConfigError::Invalid { field, value, .. } = e else {
                    unreachable!()
                };
                (field, value, shown)
            }
            other => panic!("expected a validation error, got {other:?}"),
        }
    }

    /// A parse error: (line, whole message).
    fn parse_err(text: &str) -> (Option<usize>, String) {
        match parse(text) {
            Err(e @ ConfigError::Parse { .. }) => {
                let shown = e.to_string();
                let ConfigError::Parse { line, .. } = e else {
                    unreachable!()
                };
                (line, shown)
            }
            other => panic!("expected a parse error, got {other:?}"),
        }
    }

    fn line_of_nth(text: &str, needle: &str, n: usize) -> usize {
        text.lines()
            .enumerate()
            .filter(|(_, l)| l.trim() == needle)
            .nth(n)
            .map(|(i, _)| i + 1)
            .expect("needle present")
    }

    const EVERY_KIND: &[&str] = &[
        "at_s = 1.0\nkind = \"nominal_wob\"\nnominal_wob_kn = 80.0",
        "at_s = 2.0\nkind = \"friction\"\nfrom_md_m = 3000\nto_md_m = 4200\nmu_static = 0.2\nmu_dynamic = 0.15",
        "at_s = 3.0\nkind = \"rop_law\"\nwob_critical_kn = 30",
        "at_s = 4.0\nkind = \"telemetry\"\nmode = \"mud_pulse\"\nbit_rate_bps = 2",
        "at_s = 5.0\nkind = \"telemetry_dropout\"\nduration_s = 10",
        "at_s = 6.0\nkind = \"sensor_fault\"\nsensor = \"hook_load\"\nfault = \"noise\"\nstd_kn = 2\nseed = 42\nduration_s = 3",
        "at_s = 7.0\nkind = \"actuator_limits\"\nmax_amplitude_kn = 30\nmax_frequency_hz = 20",
        "at_s = 8.0\nkind = \"command_loss\"\nduration_s = 0.2",
        "at_bit_depth_m = 4200.5\nkind = \"controller_kill\"\nrestart_after_s = 2",
        "at_s = 9.0\nkind = \"controller_hang\"\nduration_s = 1",
        "at_s = 50.0\nkind = \"end\"",
    ];

    #[test]
    fn every_kind_parses_round_trips_and_is_listed() {
        let text = events(EVERY_KIND);
        let c = parse(&text).unwrap();
        let s = c.scenario.as_ref().unwrap();
        let kinds: Vec<&str> = s.events.iter().map(|e| e.action.kind()).collect();
        assert_eq!(kinds, EVENT_KINDS);
        assert_eq!(s.events[8].trigger, Trigger::BitDepth(4200.5));
        assert_eq!(s.events[0].trigger, Trigger::Time(1.0));
        assert_eq!(
            s.events[0].action,
            Action::NominalWob {
                nominal_wob_kn: 80.0,
                ramp_s: None
            }
        );
        assert_eq!(
            s.events[2].action,
            Action::RopLaw {
                rop_coefficient_m_per_s_per_kn: None,
                wob_critical_kn: Some(30.0),
                wob_exponent: None
            }
        );
        let Action::Telemetry(t) = &s.events[3].action else {
            panic!("{:?}", s.events[3])
        };
        // A telemetry event is a whole channel: the mode's defaults plus its keys.
        assert_eq!(
            *t,
            Telemetry {
                bit_rate_bps: 2.0,
                ..Telemetry::of_mode(TelemetryMode::MudPulse)
            }
        );
        let Action::SensorFault(f) = &s.events[5].action else {
            panic!()
        };
        assert_eq!(
            f.spec(),
            FaultSpec::Noise {
                std: 2000.0,
                seed: 42
            }
        );
        assert_eq!(s.controller, ControllerLaw::Adaptive);

        // Written out, it reads back equal, with each event's trigger and kind first.
        let out = c.to_toml();
        assert_eq!(parse(&out).unwrap(), c, "{out}");
        let first = out.find("[[scenario.events]]").unwrap();
        assert!(
            out[first..].starts_with("[[scenario.events]]\nat_s = 1.0\nkind = \"nominal_wob\"\n"),
            "{out}"
        );
        // And as JSON.
        let json = serde_json::to_string(&c).unwrap();
        assert_eq!(serde_json::from_str::<Config>(&json).unwrap(), c);
    }

    #[test]
    fn a_plain_config_has_no_scenario() {
        let c = Config::paper_default();
        assert!(c.scenario.is_none());
        assert!(!c.to_toml().contains("scenario"));
    }

    #[test]
    fn defaults_and_optional_keys() {
        let c = parse(&with(HEAD)).unwrap();
        let s = c.scenario.unwrap();
        assert_eq!(s.mode, RunMode::Lockstep);
        assert_eq!(s.controller, ControllerLaw::Adaptive);
        assert!(s.events.is_empty() && s.expect.is_empty() && s.description.is_empty());
        let c = parse(&with(
            "[scenario]\nname = \"f\"\nmode = \"real_time\"\nduration_s = 5\ncontroller = \"fixed\"\n\
             fixed_amplitude_kn = 15\nfixed_frequency_hz = 8\n[scenario.expect]\nmax_grade = 2\n",
        ))
        .unwrap();
        let s = c.scenario.unwrap();
        assert_eq!(
            (
                s.mode,
                s.controller,
                s.fixed_amplitude_kn,
                s.fixed_frequency_hz
            ),
            (
                RunMode::RealTime,
                ControllerLaw::Fixed,
                Some(15.0),
                Some(8.0)
            )
        );
        assert_eq!(s.expect.max_grade, Some(2));
        assert_eq!(s.duration_s, 5.0);
    }

    #[test]
    fn parse_errors_name_the_event_index_and_its_line() {
        let ok = "at_s = 1.0\nkind = \"end\"";
        for (second, needles) in [
            (
                "at_s = 10.0\nkind = \"lubricate\"",
                &["scenario.events[1]", "unknown variant `lubricate`", "nominal_wob"][..],
            ),
            (
                "at_s = 10.0\nkind = \"nominal_wob\"\nnominal_wob = 70",
                &["scenario.events[1]", "unknown field `nominal_wob`", "nominal_wob_kn"],
            ),
            (
                "at_s = 10.0\nkind = \"sensor_fault\"\nsensor = \"wob\"\nfault = \"bias\"\nbias = 3",
                &["scenario.events[1]", "unknown field `bias`", "bias_kn"],
            ),
            (
                "at_s = 10.0\nkind = \"end\"\nfoo = 1",
                &["scenario.events[1]", "unknown field `foo`"],
            ),
            (
                "at_s = 10.0\nat_bit_depth_m = 4200.5\nkind = \"end\"",
                &["scenario.events[1]", "two triggers", "at_s = 10", "at_bit_depth_m = 4200.5"],
            ),
            (
                "kind = \"end\"",
                &["scenario.events[1]", "no trigger", "at_s", "at_bit_depth_m"],
            ),
            ("at_s = 10.0", &["scenario.events[1]", "no kind", "controller_hang"]),
            (
                "at_s = 10.0\nkind = \"telemetry\"\nlatency_s = 2",
                &["scenario.events[1]", "needs mode"],
            ),
            (
                "at_s = \"ten\"\nkind = \"end\"",
                &["scenario.events[1].at_s", "invalid type"],
            ),
            (
                "at_s = 10.0\nkind = \"telemetry\"\nmode = \"smoke\"",
                &["scenario.events[1]", "mud_pulse"],
            ),
        ] {
            let text = events(&[ok, second]);
            let (line, shown) = parse_err(&text);
            for n in needles {
                assert!(shown.contains(n), "{n:?} not in {shown}");
            }
            assert_eq!(
                line,
                Some(line_of_nth(&text, "[[scenario.events]]", 1)),
                "{shown}"
            );
            assert!(shown.starts_with("test.toml:"), "{shown}");
            assert!(!shown.contains('\n'), "{shown}");
        }
    }

    #[test]
    fn order_rules_name_both_events() {
        let (field, value, shown) = invalid(&events(&[
            "at_s = 30.0\nkind = \"command_loss\"\nduration_s = 1",
            "at_bit_depth_m = 4200.2\nkind = \"nominal_wob\"\nnominal_wob_kn = 70",
            "at_s = 10.0\nkind = \"command_loss\"\nduration_s = 1",
        ]));
        assert_eq!(
            (field.as_str(), value.as_str()),
            ("scenario.events[2].at_s", "10")
        );
        assert!(shown.contains("scenario.events[0].at_s = 30"), "{shown}");
        assert!(shown.contains("out of order"), "{shown}");

        let (field, _, shown) = invalid(&events(&[
            "at_bit_depth_m = 4200.5\nkind = \"end\"",
            "at_bit_depth_m = 4200.3\nkind = \"end\"",
        ]));
        assert_eq!(field, "scenario.events[1].at_bit_depth_m");
        assert!(
            shown.contains("scenario.events[0].at_bit_depth_m = 4200.5"),
            "{shown}"
        );

        // Equal triggers and interleaved kinds are fine.
        parse(&events(&[
            "at_s = 10.0\nkind = \"command_loss\"\nduration_s = 1",
            "at_bit_depth_m = 4200.5\nkind = \"nominal_wob\"\nnominal_wob_kn = 70",
            "at_s = 10.0\nkind = \"telemetry_dropout\"\nduration_s = 1",
            "at_bit_depth_m = 4200.5\nkind = \"end\"",
            "at_s = 20.0\nkind = \"end\"",
        ]))
        .unwrap();

        // Nothing after an end of the same trigger kind.
        let (field, _, shown) = invalid(&events(&[
            "at_s = 20.0\nkind = \"end\"",
            "at_s = 20.0\nkind = \"command_loss\"\nduration_s = 1",
        ]));
        assert_eq!(field, "scenario.events[1].at_s");
        assert!(
            shown.contains("after the end at scenario.events[0]"),
            "{shown}"
        );
    }

    #[test]
    fn triggers_lie_within_the_run_and_the_well() {
        for (event, field, value, also) in [
            ("at_s = 60.0\nkind = \"end\"", "scenario.events[0].at_s", "60", "[0, 60) s"),
            ("at_s = -1.0\nkind = \"end\"", "scenario.events[0].at_s", "-1", "[0, 60) s"),
            ("at_s = nan\nkind = \"end\"", "scenario.events[0].at_s", "nan", "finite"),
            (
                "at_bit_depth_m = 4500.0\nkind = \"end\"",
                "scenario.events[0].at_bit_depth_m",
                "4500",
                "300 m beyond TD",
            ),
            (
                "at_bit_depth_m = 4200.0\nkind = \"end\"",
                "scenario.events[0].at_bit_depth_m",
                "4200",
                "already passed",
            ),
            (
                "at_bit_depth_m = inf\nkind = \"end\"",
                "scenario.events[0].at_bit_depth_m",
                "inf",
                "finite",
            ),
            (
                "at_s = 1\nkind = \"friction\"\nfrom_md_m = 4000\nto_md_m = 4300\nmu_static = 0.3\nmu_dynamic = 0.2",
                "scenario.events[0].to_md_m",
                "4300",
                "beyond TD",
            ),
            (
                "at_s = 1\nkind = \"friction\"\nfrom_md_m = 4000\nto_md_m = 4000\nmu_static = 0.3\nmu_dynamic = 0.2",
                "scenario.events[0].to_md_m",
                "4000",
                "greater than scenario.events[0].from_md_m = 4000",
            ),
            (
                "at_s = 1\nkind = \"friction\"\nfrom_md_m = -5\nto_md_m = 4000\nmu_static = 0.3\nmu_dynamic = 0.2",
                "scenario.events[0].from_md_m",
                "-5",
                ">= 0",
            ),
            (
                "at_s = 1\nkind = \"friction\"\nfrom_md_m = 0\nto_md_m = 4000\nmu_static = 0.2\nmu_dynamic = 0.3",
                "scenario.events[0].mu_static",
                "0.2",
                "at least scenario.events[0].mu_dynamic = 0.3",
            ),
        ] {
            let (f, v, shown) = invalid(&events(&[event]));
            assert_eq!((f.as_str(), v.as_str()), (field, value), "{shown}");
            assert!(shown.contains(also), "{also:?} not in {shown}");
            assert!(shown.starts_with("test.toml: "), "{shown}");
        }
    }

    #[test]
    fn every_value_is_checked() {
        for (event, field, value, also) in [
            ("kind = \"nominal_wob\"\nnominal_wob_kn = -1", "nominal_wob_kn", "-1", "[0, 10000] kN"),
            (
                "kind = \"nominal_wob\"\nnominal_wob_kn = 80\nramp_s = 0",
                "ramp_s",
                "0",
                "(0, 86400] s",
            ),
            ("kind = \"rop_law\"", "", "(kind = \"rop_law\" with no constant)", "at least one"),
            ("kind = \"rop_law\"\nwob_exponent = 6", "wob_exponent", "6", "(0, 5]"),
            ("kind = \"rop_law\"\nrop_coefficient_m_per_s_per_kn = -1e-5", "rop_coefficient_m_per_s_per_kn", "-1e-5", ">= 0"),
            ("kind = \"telemetry\"\nmode = \"mud_pulse\"\nbit_rate_bps = 100", "bit_rate_bps", "100", "[0.5, 20]"),
            ("kind = \"telemetry_dropout\"\nduration_s = 0", "duration_s", "0", "(0, 86400] s"),
            ("kind = \"command_loss\"\nduration_s = inf", "duration_s", "inf", "finite"),
            ("kind = \"controller_hang\"\nduration_s = -1", "duration_s", "-1", "(0, 86400]"),
            ("kind = \"controller_kill\"\nrestart_after_s = 0", "restart_after_s", "0", "(0, 86400]"),
            ("kind = \"actuator_limits\"", "", "(kind = \"actuator_limits\" with no limit)", "at least one"),
            ("kind = \"actuator_limits\"\nmax_amplitude_kn = -3", "max_amplitude_kn", "-3", "[0, 10000]"),
            ("kind = \"actuator_limits\"\nmin_frequency_hz = 20\nmax_frequency_hz = 10", "max_frequency_hz", "10", "at least scenario.events[0].min_frequency_hz = 20"),
            ("kind = \"actuator_limits\"\nfrequency_rate_hz_per_s = 0", "frequency_rate_hz_per_s", "0", "(0, 10000] Hz/s"),
            ("kind = \"sensor_fault\"\nsensor = \"wob\"\nfault = \"bias\"\nbias_g = 1", "bias_g", "1", "bias_kn"),
            ("kind = \"sensor_fault\"\nsensor = \"surface_accel\"\nfault = \"bias\"", "bias_g", "(absent)", "must be given"),
            ("kind = \"sensor_fault\"\nsensor = \"wob\"\nfault = \"noise\"\nstd_kn = 0", "std_kn", "0", "(0, 10000] kN"),
            ("kind = \"sensor_fault\"\nsensor = \"wob\"\nfault = \"stuck\"\nstd_kn = 1", "std_kn", "1", "not a key of fault = \"stuck\""),
            ("kind = \"sensor_fault\"\nsensor = \"downhole_rms\"\nfault = \"stuck\"\nstuck_at_g = -1", "stuck_at_g", "-1", "[0, 100] g"),
            ("kind = \"sensor_fault\"\nsensor = \"wob\"\nfault = \"bias\"\nbias_kn = 1\nseed = 3", "seed", "3", "only for fault = \"noise\""),
            ("kind = \"sensor_fault\"\nsensor = \"hook_load\"\nfault = \"stuck\"\nduration_s = 0", "duration_s", "0", "(0, 86400]"),
        ] {
            let text = events(&[&format!("at_s = 1\n{event}")]);
            let (f, v, shown) = invalid(&text);
            let want = if field.is_empty() {
                "scenario.events[0]".to_owned()
            } else {
                format!("scenario.events[0].{field}")
            };
            assert_eq!((f.as_str(), v.as_str()), (want.as_str(), value), "{shown}");
            assert!(shown.contains(also), "{also:?} not in {shown}");
        }
        // Stuck needs no value; its value is optional.
        parse(&events(&[
            "at_s = 1\nkind = \"sensor_fault\"\nsensor = \"wob\"\nfault = \"stuck\"",
        ]))
        .unwrap();
    }

    #[test]
    fn scenario_table_rules() {
        let base = "mode = \"lockstep\"\nduration_s = 60.0\n";
        for (table, field, value, also) in [
            (format!("name = \"Bad Name\"\n{base}"), "scenario.name", "\"Bad Name\"", "a-z"),
            (format!("name = \"\"\n{base}"), "scenario.name", "\"\"", "1 to 64"),
            ("name = \"t\"\nmode = \"lockstep\"\nduration_s = 0".to_owned(), "scenario.duration_s", "0", "(0, 86400] s"),
            ("name = \"t\"\nmode = \"lockstep\"\nduration_s = nan".to_owned(), "scenario.duration_s", "nan", "finite"),
            (format!("name = \"t\"\n{base}fixed_amplitude_kn = 10"), "scenario.fixed_amplitude_kn", "10", "only allowed with scenario.controller = \"fixed\""),
            (format!("name = \"t\"\n{base}controller = \"fixed\"\nfixed_frequency_hz = 0"), "scenario.fixed_frequency_hz", "0", "(0, 1000] Hz"),
            (format!("name = \"t\"\n{base}[scenario.expect]\nmax_grade = 8"), "scenario.expect.max_grade", "8", "0 to 7"),
            (format!("name = \"t\"\n{base}[scenario.expect]\nmin_wob_gain_percent = 50\nmax_wob_gain_percent = 40"), "scenario.expect.max_wob_gain_percent", "40", "at least scenario.expect.min_wob_gain_percent = 50"),
            (format!("name = \"t\"\n{base}[scenario.expect]\nmin_watchdog_trips = 2\nmax_watchdog_trips = 1"), "scenario.expect.max_watchdog_trips", "1", "at least"),
            (format!("name = \"t\"\n{base}[scenario.expect]\nmin_wob_gain_percent = -200"), "scenario.expect.min_wob_gain_percent", "-200", "[-100, 100000]"),
            (format!("name = \"t\"\n{base}controller = \"external\"\n[[scenario.events]]\nat_s = 5\nkind = \"controller_kill\""), "scenario.events[0].kind", "\"controller_kill\"", "launcher starts"),
        ] {
            let (f, v, shown) = invalid(&with(&format!("[scenario]\n{table}\n")));
            assert_eq!((f.as_str(), v.as_str()), (field, value), "{shown}");
            assert!(shown.contains(also), "{also:?} not in {shown}");
        }
        for (table, needle) in [
            ("name = \"t\"\nduration_s = 60.0\n", "missing field `mode`"),
            ("name = \"t\"\nmode = \"fast\"\nduration_s = 60.0\n", "real_time"),
            ("name = \"t\"\nmode = \"lockstep\"\nduration_s = 60.0\nlength_s = 3\n", "unknown field `length_s`"),
            ("name = \"t\"\nmode = \"lockstep\"\nduration_s = 60.0\ncontroller = \"pid\"\n", "adaptive"),
            ("name = \"t\"\nmode = \"lockstep\"\nduration_s = 60.0\n[scenario.expect]\nmax_grades = 1\n", "unknown field `max_grades`"),
        ] {
            let (_, shown) = parse_err(&with(&format!("[scenario]\n{table}")));
            assert!(shown.contains(needle), "{needle:?} not in {shown}");
        }
    }

    #[test]
    fn a_survey_well_checks_depths_once_its_td_is_known() {
        let survey = |sections: &str| {
            let text = events(&["at_bit_depth_m = 9000.0\nkind = \"end\""]);
            let text = text.replacen(
                "[well.profile]",
                "[well]\nsurvey = \"w.csv\"\n[well.profile]",
                1,
            );
            text.replacen(
                "youngs_modulus_pa = 2.1e11",
                &format!("youngs_modulus_pa = 2.1e11\n{sections}"),
                1,
            )
        };
        // Top section fills to the surface: the TD comes with the survey.
        let c = parse(&survey("")).unwrap();
        let errs = c.scenario.as_ref().unwrap().validate_for_td(4500.0);
        let shown: Vec<String> = errs.iter().map(|e| e.to_string()).collect();
        assert_eq!(shown.len(), 1, "{shown:?}");
        assert!(
            shown[0]
                .starts_with("scenario.events[0].at_bit_depth_m = 9000 must be in (4500, 4600]"),
            "{shown:?}"
        );
        assert!(c.scenario.unwrap().validate_for_td(8950.0).is_empty());
        // Every section has a length: their sum is the TD.
        let (f, _, shown) = invalid(&survey("length_m = 4500.0"));
        assert_eq!(f, "scenario.events[0].at_bit_depth_m");
        assert!(
            shown.contains("sum of string.sections[].length_m = 4500"),
            "{shown}"
        );
    }

    /// A scratch directory for one test.
    fn scratch(test: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("surfvib-shared-{test}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
        let p = dir.join(name);
        std::fs::create_dir_all(p.parent().unwrap()).unwrap();
        std::fs::write(&p, text).unwrap();
        p
    }

    #[test]
    fn base_supplies_the_missing_sections_whole() {
        let d = scratch("base");
        // A base with a survey next to it, in another directory.
        // Its presliding_m differs from the default, so inheriting it shows.
        let base_text = PAPER_TOML
            .replacen(
                "[well.profile]",
                "[well]\nsurvey = \"surveys/w.csv\"\n[well.profile]",
                1,
            )
            .replacen("presliding_m = 2.0e-5", "presliding_m = 5.0e-5", 1);
        assert!(base_text.contains("presliding_m = 5.0e-5"));
        write(&d, "wells/base.toml", &base_text);
        let child = write(
            &d,
            "scenarios/child.toml",
            "[scenario]\nname = \"c\"\nbase = \"../wells/base.toml\"\nmode = \"lockstep\"\nduration_s = 10\n\
             [friction]\nmodel = \"coulomb\"\nnormal_force = \"full\"\nmu_static = 0.4\nmu_dynamic = 0.3\n",
        );
        let c = Config::from_file(&child).unwrap();
        let paper = Config::paper_default();
        // The base's survey stays the base's file, now named from the child.
        assert_eq!(c.well.survey.as_deref(), Some("../wells/surveys/w.csv"));
        assert_eq!(c.well.profile, paper.well.profile);
        // A section the child gives replaces the base's whole (defaults, not the base's keys).
        assert_eq!(c.friction.mu_static, 0.4);
        assert_eq!(c.friction.presliding_m, 2e-5);
        assert_eq!(c.friction.normal_force, crate::config::NormalForce::Full);
        assert_eq!(
            (c.fluid, c.bit, c.operation),
            (paper.fluid, paper.bit, paper.operation)
        );
        let s = c.scenario.as_ref().unwrap();
        assert_eq!((s.name.as_str(), s.base.as_deref()), ("c", None));
        // Written out, it stands alone.
        assert_eq!(
            Config::from_toml_str(&c.to_toml(), "elsewhere/x.toml").unwrap(),
            c
        );

        // A scenario may be the base of another; its [scenario] is not inherited.
        let grandchild = write(
            &d,
            "scenarios/grandchild.toml",
            "[scenario]\nname = \"g\"\nbase = \"child.toml\"\nmode = \"real_time\"\nduration_s = 5\n",
        );
        let g = Config::from_file(&grandchild).unwrap();
        assert_eq!(g.friction, c.friction);
        assert_eq!(g.well.survey.as_deref(), Some("../wells/surveys/w.csv"));
        assert_eq!(g.scenario.unwrap().mode, RunMode::RealTime);
        let _ = std::fs::remove_dir_all(&d);
    }

    /// `[vibrator]` inherits like every other section: whole from the base
    /// when the scenario leaves it out, replaced whole when it gives it; an
    /// omitted `model` follows the loaded config's own excitation.
    #[test]
    fn base_supplies_the_vibrator_section_whole() {
        use crate::vibrator::{Vibrator, VibratorModel};
        let d = scratch("base-vibrator");
        let base_text = format!(
            "{PAPER_TOML}\n[vibrator]\nstroke_m = 0.05\nmax_amplitude_kn = 30\n\
             frequency_rate_hz_per_s = 2\n"
        );
        write(&d, "base.toml", &base_text);
        let head = |name: &str| {
            format!("[scenario]\nname = \"{name}\"\nbase = \"base.toml\"\nmode = \"lockstep\"\nduration_s = 10\n")
        };
        let inherits = write(&d, "inherits.toml", &head("i"));
        let c = Config::from_file(&inherits).unwrap();
        assert_eq!(c.vibrator.stroke_m, 0.05);
        assert_eq!(c.vibrator.max_amplitude_kn, 30.0);
        assert_eq!(c.vibrator.frequency_rate_hz_per_s, 2.0);
        assert_eq!(c.vibrator.max_frequency_hz, 40.0);
        assert_eq!(c.vibrator_model(), VibratorModel::Hydraulic);
        assert_eq!(
            Config::from_toml_str(&c.to_toml(), "elsewhere/x.toml").unwrap(),
            c
        );

        let replaces = write(
            &d,
            "replaces.toml",
            &format!("{}[vibrator]\nmin_frequency_hz = 2\n", head("r")),
        );
        let c = Config::from_file(&replaces).unwrap();
        assert_eq!(
            c.vibrator,
            Vibrator {
                min_frequency_hz: 2.0,
                ..Vibrator::default()
            }
        );

        // The base's section has no `model`: with the child's displacement
        // excitation it is ideal, not the base's hydraulic.
        let op = &PAPER_TOML[PAPER_TOML.find("[operation]").unwrap()..];
        let op = &op[..op[1..].find("\n[").map_or(op.len(), |i| i + 1)];
        let displaced = write(
            &d,
            "displaced.toml",
            &format!(
                "{}{}",
                head("d"),
                op.replace("excitation = \"force\"", "excitation = \"displacement\"")
            ),
        );
        let c = Config::from_file(&displaced).unwrap();
        assert_eq!(c.vibrator.max_amplitude_kn, 30.0);
        assert_eq!(c.vibrator_model(), VibratorModel::Ideal);
        let _ = std::fs::remove_dir_all(&d);
    }

    #[test]
    fn base_problems_name_the_right_file() {
        let d = scratch("base-errors");
        let head = |base: &str| {
            format!("[scenario]\nname = \"c\"\nbase = \"{base}\"\nmode = \"lockstep\"\nduration_s = 10\n")
        };
        let missing = write(&d, "missing.toml", &head("nope.toml"));
        let shown = Config::from_file(&missing).unwrap_err().to_string();
        assert!(
            shown.starts_with(&format!(
                "{}: scenario.base = \"nope.toml\"",
                missing.display()
            )),
            "{shown}"
        );
        assert!(shown.contains("cannot read"), "{shown}");

        write(
            &d,
            "broken.toml",
            &PAPER_TOML.replacen("mu_static = 0.30", "mu_static = 0.1", 1),
        );
        let child = write(&d, "child.toml", &head("broken.toml"));
        let shown = Config::from_file(&child).unwrap_err().to_string();
        assert!(
            shown.starts_with(&format!(
                "{}: friction.mu_static = 0.1",
                d.join("broken.toml").display()
            )),
            "{shown}"
        );

        write(&d, "a.toml", &head("b.toml"));
        let b = write(&d, "b.toml", &head("a.toml"));
        let shown = Config::from_file(&b).unwrap_err().to_string();
        assert!(shown.contains("must not lead back"), "{shown}");

        // An unknown key in the child is still a parse error with its line.
        let bad = write(
            &d,
            "bad.toml",
            &format!("{}\n[fluid]\nmud_density = 1\n", head("broken.toml")),
        );
        let shown = Config::from_file(&bad).unwrap_err().to_string();
        assert!(
            shown.starts_with(&format!("{}:8:", bad.display())),
            "{shown}"
        );
        assert!(shown.contains("mud_density"), "{shown}");

        // Without a base, every section is required as before.
        let (_, shown) =
            parse_err("[scenario]\nname = \"c\"\nmode = \"lockstep\"\nduration_s = 10\n");
        assert!(shown.contains("missing field `well`"), "{shown}");
        let _ = std::fs::remove_dir_all(&d);
    }

    #[test]
    fn fault_values_convert_to_si() {
        let f = SensorFault {
            sensor: Sensor::SurfaceAccel,
            fault: FaultKind::Bias,
            bias_kn: None,
            bias_g: Some(0.5),
            stuck_at_kn: None,
            stuck_at_g: None,
            std_kn: None,
            std_g: None,
            seed: None,
            duration_s: None,
        };
        assert_eq!(
            f.spec(),
            FaultSpec::Bias {
                offset: 0.5 * 9.80665
            }
        );
        let stuck = SensorFault {
            sensor: Sensor::Wob,
            fault: FaultKind::Stuck,
            stuck_at_kn: Some(50.0),
            bias_g: None,
            ..f
        };
        assert_eq!(
            stuck.spec(),
            FaultSpec::Stuck {
                value: Some(50_000.0)
            }
        );
        let last = SensorFault {
            stuck_at_kn: None,
            ..stuck
        };
        assert_eq!(last.spec(), FaultSpec::Stuck { value: None });
    }
}
