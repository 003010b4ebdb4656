//! Control laws: one small trait, no I/O inside.
//!
//! A law is called once per control period with what a controller on the rig
//! would know at that moment, and answers with the vibrator setting it wants.
//! SI units throughout (N, Hz, m/s^2, s).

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
}
