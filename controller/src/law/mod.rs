//! Control laws: one small trait, no I/O inside.
//!
//! A law is called once per control period with what a controller on the rig
//! would know at that moment, and answers with the vibrator setting it wants.
//! SI units throughout (N, Hz, m/s^2, s).
//!
//! The built-in laws, each with a `Params` struct of documented defaults:
//!
//! - [`fixed`]: one amplitude and frequency (the paper's open-loop practice);
//! - [`scan`]: steps through a grid of settings, scores each by its mean
//!   delivered WOB among those whose RMS stayed safe, then holds the best;
//! - [`adaptive`]: an amplitude governor that keeps the RMS in a safe band
//!   plus extremum seeking on frequency for the most WOB, built for
//!   delayed, sparse (mud-pulse) downhole data.
//!
//! Shared pieces: [`actuator`] (the vibrator's ranges and slew rates, which
//! every law respects) and [`input`] (a law's own clock, reading downhole
//! samples and their freshness, distrusting NaN and negative numbers).
//! [`registry`] builds a law from its name ([`by_name`], `--law NAME`).
//!
//! What every law does with an observation it cannot trust: a non-finite or
//! negative RMS counts as unsafe, a downhole value that is invalid,
//! non-finite or negative is ignored, a non-finite time advances the law by
//! one period. While `watchdog_tripped` is set a law commands nothing
//! (amplitude 0, disabled) and afterwards ramps up again from 0.
//!
//! Laws slew from their own last setpoint, not from `applied_*` (which can
//! lag a control period behind); those fields are there for logs and for
//! laws that want to compare.

pub mod actuator;
pub mod adaptive;
pub mod fixed;
pub mod input;
pub mod registry;
pub mod scan;

pub use actuator::{ActuatorLimits, Envelope};
pub use adaptive::Adaptive;
pub use fixed::Fixed;
pub use registry::{by_name, LawArgs, LAW_NAMES};
pub use scan::Scan;

/// A downhole value as the telemetry delivered it.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Delivered {
    /// The value (unit depends on the field).
    pub value: f64,
    /// Seconds since the value was measured downhole (telemetry latency plus
    /// time since the last refresh).
    pub age_s: f64,
    /// False until the first value arrives, and during a telemetry dropout.
    pub valid: bool,
}

/// What the controller knows at one control step.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Observation {
    /// Plant tick this observation belongs to.
    pub tick: u64,
    /// Simulated time, s.
    pub time_s: f64,
    /// Surface hook load, N (every tick).
    pub hook_load_n: f64,
    /// Surface acceleration now, m/s^2 (every tick).
    pub surface_accel_m_s2: f64,
    /// Running RMS of the surface acceleration, m/s^2 (every tick).
    pub surface_rms_m_s2: f64,
    /// Downhole weight on bit, N.
    pub wob: Delivered,
    /// Downhole (near-bit) running RMS acceleration, m/s^2.
    pub downhole_rms: Delivered,
    /// Amplitude the vibrator is applying now, N.
    pub applied_amplitude_n: f64,
    /// Frequency the vibrator is applying now, Hz.
    pub applied_frequency_hz: f64,
    /// True while the plant's watchdog holds the vibrator in its safe state.
    pub watchdog_tripped: bool,
    /// Commands the plant has refused so far (outside the actuator's
    /// limits, e.g. a derated vibrator): a rise means the last setpoint was
    /// refused and the plant kept an older one.
    pub rejected_commands: u64,
    /// The vibrator's envelope as the plant publishes it (`None`: an ideal
    /// force source). The built-in laws cap their amplitude to it
    /// ([`ActuatorLimits::envelope`]).
    pub envelope: Option<Envelope>,
    /// Sequence number of the last command the plant applied (0: none
    /// yet); the runner numbers commands 1, 2, ... in the order the law
    /// answers.
    pub last_command_seq: u64,
    /// When the plant sent this sample, CLOCK_MONOTONIC ns (in lockstep a
    /// simulated clock).
    pub sent_ns: u64,
}

/// The vibrator setting a law asks for.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Setpoint {
    /// Force amplitude, N.
    pub amplitude_n: f64,
    /// Frequency, Hz.
    pub frequency_hz: f64,
    /// False asks for no vibration.
    pub enable: bool,
}

/// A control law. `update` must be deterministic: the same sequence of
/// observations gives the same sequence of setpoints (replay relies on it).
pub trait ControlLaw: Send {
    /// Short name (`fixed`, `scan`, `adaptive`, ...).
    fn name(&self) -> &'static str;
    /// The setpoint for this control step.
    fn update(&mut self, obs: &Observation) -> Setpoint;
    /// What to answer a control step with: `None` sends no command, and
    /// the plant's watchdog acts when commands stop. The built-in laws
    /// always answer (`update`); a bridge to an outside controller (the
    /// Modbus device) goes quiet when the outside one does.
    fn decide(&mut self, obs: &Observation) -> Option<Setpoint> {
        Some(self.update(obs))
    }
    /// Every sample, not only at control steps (`last`: the plant's final
    /// one); the built-in laws ignore it, a bridge publishes it.
    fn observe(&mut self, _obs: &Observation, _last: bool) {}
}
