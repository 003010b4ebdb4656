//! What a scenario says: the `[scenario]` table, its events (trigger plus
//! action) and the expected outcome, as plain data.

use serde::{Deserialize, Serialize};

use crate::config::Telemetry;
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
        deserialize_with = "super::parse::deserialize_events",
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

    /// Whether the trigger is reached at sim time `t` (s), counting a time
    /// trigger `early` seconds ahead, with the bit at `bit_depth` (m MD; a
    /// depth not known yet reads 0, never deeper than a trigger).
    pub fn is_reached(self, t: f64, early: f64, bit_depth: f64) -> bool {
        match self {
            Trigger::Time(at) => t >= at - early,
            Trigger::BitDepth(at) => bit_depth >= at,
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
    ActuatorLimits(DriveLimitKeys),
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

/// Drive-limit keys as written (kN, Hz), each optional: an
/// `actuator_limits` event, whose limits given replace the current ones
/// (the `[vibrator]` keys of the same names, with the same ranges; at least
/// one key), or `[vibrator]`'s own ([`crate::vibrator::Vibrator::drive`]).
/// The plant's drive limits in SI are `surfvib_plant::rt::actuator::DriveLimits`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DriveLimitKeys {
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
