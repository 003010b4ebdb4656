//! The wire contract between the plant and its controllers: shared-memory
//! payloads exchanged over iceoryx2.
//!
//! Every payload is `#[repr(C)]`, fixed-size, plain old data, derives
//! `ZeroCopySend` and carries a `#[type_name]` that names its layout version,
//! so a peer written in another language (e.g. Python ctypes with the same
//! field order and a `type_name()` of the same string) opens the same
//! service, and a peer built against another layout cannot open it at all.
//! Each payload also starts with [`PROTOCOL_VERSION`], checked by the receiver.
//!
//! Booleans travel as `u32` flags (no `bool` layout questions across
//! languages). Times: `sim_time_s` is simulated time; `*_send_ns` are
//! CLOCK_MONOTONIC nanoseconds of the sending process (one clock on one
//! machine, so one-way latency is a subtraction).

use iceoryx2::prelude::ZeroCopySend;

/// Version of the payload layouts below; bumped on any change (and the
/// changed payload's `#[type_name]` takes the new number).
///
/// 2: `PlantSample` gained the vibrator envelope fields (stroke used, the
/// limits that bound, the envelope and the top's impedance) and
/// [`FLAG_SATURATING`], [`FLAG_ENVELOPE`]; `Command` and `GroundTruth` keep
/// their v1 layouts. [`PlantSettings`] (v1) was added under version 2: a new
/// payload on a new service changes no existing layout.
pub const PROTOCOL_VERSION: u32 = 2;

/// `PlantSample::flags`: the watchdog holds the vibrator in its safe state.
pub const FLAG_WATCHDOG: u32 = 1 << 0;
/// `PlantSample::flags`: `wob_n` holds a delivered value.
pub const FLAG_WOB_VALID: u32 = 1 << 1;
/// `PlantSample::flags`: `downhole_rms_m_s2` holds a delivered value.
pub const FLAG_DOWNHOLE_RMS_VALID: u32 = 1 << 2;
/// `PlantSample::flags`: the plant runs in lockstep and waits for a command
/// answering this sample's tick.
pub const FLAG_LOCKSTEP: u32 = 1 << 3;
/// `PlantSample::flags`: this is the last sample of the run.
pub const FLAG_FINAL: u32 = 1 << 4;
/// `PlantSample::flags`: an envelope limit bound during this tick
/// (`vibrator_limits != 0`).
pub const FLAG_SATURATING: u32 = 1 << 5;
/// `PlantSample::flags`: the plant has a vibrator envelope (`[vibrator]`);
/// the `envelope_*` fields hold it. Clear: an ideal force source, and the
/// `envelope_*`, `stroke_*` and `vibrator_limits` fields are 0.
pub const FLAG_ENVELOPE: u32 = 1 << 6;

/// `PlantSample::vibrator_limits`: the stroke limit cut the force.
pub const LIMIT_STROKE: u32 = 1 << 0;
/// `PlantSample::vibrator_limits`: the piston speed (flow) limit cut the force.
pub const LIMIT_SPEED: u32 = 1 << 1;
/// `PlantSample::vibrator_limits`: the force limit cut the force.
pub const LIMIT_FORCE: u32 = 1 << 2;
/// `PlantSample::vibrator_limits`: the hydraulic power limit cut the force.
pub const LIMIT_POWER: u32 = 1 << 3;
/// `PlantSample::vibrator_limits`: force or power left too little force to
/// hold the stroke or speed limit, and the piston went past it.
pub const LIMIT_OVERRUN: u32 = 1 << 4;

/// What the rig's sensors show the controller, once per tick.
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[repr(C)]
#[type_name("surfvib_PlantSample_v2")]
pub struct PlantSample {
    /// [`PROTOCOL_VERSION`] of the sender.
    pub protocol_version: u32,
    /// `FLAG_*` bits.
    pub flags: u32,
    /// Plant tick (tick period apart).
    pub tick: u64,
    /// Simulated time, s.
    pub sim_time_s: f64,
    /// CLOCK_MONOTONIC when the plant sent this, ns.
    pub send_time_ns: u64,
    /// Hook load, N (surface, every tick).
    pub hook_load_n: f64,
    /// Surface acceleration, m/s^2 (every tick).
    pub surface_accel_m_s2: f64,
    /// Running RMS of the surface acceleration, m/s^2 (every tick).
    pub surface_rms_m_s2: f64,
    /// Downhole WOB as the telemetry delivered it, N.
    pub wob_n: f64,
    /// Age of `wob_n`, s.
    pub wob_age_s: f64,
    /// Downhole (near-bit) running RMS acceleration as delivered, m/s^2.
    pub downhole_rms_m_s2: f64,
    /// Age of `downhole_rms_m_s2`, s.
    pub downhole_rms_age_s: f64,
    /// Force amplitude being applied, N.
    pub applied_amplitude_n: f64,
    /// Frequency being applied, Hz.
    pub applied_frequency_hz: f64,
    /// Exciter phase, rad.
    pub applied_phase_rad: f64,
    /// Sequence number of the last command applied (0: none yet).
    pub last_command_seq: u64,
    /// Commands refused so far, every reason (not stale or lost ones).
    pub rejected_commands: u64,
    /// Piston position relative to its mount at the end of the tick, m,
    /// signed (downhole positive); 0 without an envelope.
    pub stroke_used_m: f64,
    /// Largest |piston position| over the tick's solver steps, m; 0
    /// without an envelope.
    pub stroke_peak_m: f64,
    /// `LIMIT_*` bits: the envelope limits that bound in any solver step of
    /// this tick; 0 without an envelope.
    pub vibrator_limits: u32,
    /// Reserved, 0 (keeps the next field 8-byte aligned).
    pub reserved: u32,
    /// The envelope (`[vibrator]`, see [`FLAG_ENVELOPE`]): half-stroke, m.
    pub envelope_stroke_m: f64,
    /// The envelope: peak piston speed, m/s.
    pub envelope_max_speed_m_s: f64,
    /// The envelope: largest dynamic force, N.
    pub envelope_max_force_n: f64,
    /// The envelope: largest hydraulic power, W.
    pub envelope_max_power_w: f64,
    /// Characteristic impedance of the string at the top, A sqrt(E rho) of
    /// the top section, N s/m (always set). On a wave (resistive) load the
    /// envelope allows an amplitude of
    /// `min(F_max, Z 2 pi f X_max, Z v_max, sqrt(P_max Z))` at `f`.
    pub top_impedance_n_s_m: f64,
}

/// A controller's answer: the vibrator setting it wants.
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[repr(C)]
#[type_name("surfvib_Command_v1")]
pub struct Command {
    /// [`PROTOCOL_VERSION`] of the sender.
    pub protocol_version: u32,
    /// 1: vibrate at the setting below; 0: no vibration.
    pub enable: u32,
    /// Increases by one per command from a controller (first is 1).
    pub seq: u64,
    /// The plant tick of the sample this command answers.
    pub answers_tick: u64,
    /// Force amplitude, N.
    pub amplitude_n: f64,
    /// Frequency, Hz.
    pub frequency_hz: f64,
    /// CLOCK_MONOTONIC when the controller sent this, ns.
    pub send_time_ns: u64,
    /// `send_time_ns` of the sample answered (for the round trip).
    pub sample_send_time_ns: u64,
}

/// What is really happening along the string: for scoring and recording
/// only. Controllers must work without it.
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[repr(C)]
#[type_name("surfvib_GroundTruth_v1")]
pub struct GroundTruth {
    /// [`PROTOCOL_VERSION`] of the sender.
    pub protocol_version: u32,
    /// Largest vibration grade along the string now (0..=7).
    pub grade: u32,
    /// Plant tick.
    pub tick: u64,
    /// Simulated time, s.
    pub sim_time_s: f64,
    /// True weight on bit now, N.
    pub wob_n: f64,
    /// Rate of penetration now, m/s.
    pub rop_m_s: f64,
    /// Bit depth along the hole, m.
    pub bit_depth_m: f64,
    /// Largest running RMS acceleration along the string, m/s^2.
    pub rms_max_m_s2: f64,
    /// MD where it occurs, m.
    pub rms_max_md_m: f64,
    /// Largest running RMS per section, m/s^2: vertical (above kickoff),
    /// build, lateral (below landing). For a survey well: upper, middle and
    /// lower third of the string.
    pub section_rms_max_m_s2: [f64; 3],
}

/// `PlantSettings::telemetry_mode`: every tick, no delay (a test bench).
pub const TELEMETRY_IDEAL: u32 = 0;
/// `PlantSettings::telemetry_mode`: wired drill pipe.
pub const TELEMETRY_WIRED: u32 = 1;
/// `PlantSettings::telemetry_mode`: mud-pulse MWD.
pub const TELEMETRY_MUD_PULSE: u32 = 2;

/// How the plant runs, published once before tick 0 on the settings
/// service (and again, with `revision` + 1, whenever a scenario changes the
/// drive limits). The service keeps the newest one as history, so a
/// controller that connects at any time (or restarts) reads it at once:
/// no flag has to repeat what the plant already knows. SI units.
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[repr(C)]
#[type_name("surfvib_PlantSettings_v1")]
pub struct PlantSettings {
    /// [`PROTOCOL_VERSION`] of the sender.
    pub protocol_version: u32,
    /// [`FLAG_LOCKSTEP`] and [`FLAG_ENVELOPE`], as in [`PlantSample::flags`].
    pub flags: u32,
    /// 1 for the settings at start; + 1 at each change during the run.
    pub revision: u64,
    /// Plant tick (sample period), s.
    pub tick_s: f64,
    /// Control period, s: the plant expects an answer to the first sample
    /// at or past each multiple of it (tick 0 included); in lockstep it
    /// waits for it.
    pub control_period_s: f64,
    /// The control period in ticks (`control_period_s / tick_s`).
    pub control_period_ticks: u64,
    /// Ticks of the run: the last sample (FLAG_FINAL) has this tick unless
    /// the run ends early.
    pub ticks: u64,
    /// Simulated time of the run, s (`ticks * tick_s`).
    pub duration_s: f64,
    /// Without a fresh command for this long (simulated time) the watchdog
    /// puts the vibrator into its safe state; a command answering a sample
    /// older than this is stale, s.
    pub watchdog_s: f64,
    /// Lockstep: how long the plant waits for the answering command, s of
    /// wall time (0 in real time).
    pub lockstep_timeout_s: f64,
    /// Lockstep: timeouts in a row after which the plant stops waiting
    /// (until a command arrives again).
    pub lockstep_give_up: u64,
    /// Largest amplitude a command may ask for, N.
    pub max_amplitude_n: f64,
    /// Lowest frequency of an enabled command, Hz.
    pub min_frequency_hz: f64,
    /// Highest frequency of an enabled command, Hz.
    pub max_frequency_hz: f64,
    /// The drive slews its amplitude at most this fast, N/s.
    pub amplitude_rate_n_per_s: f64,
    /// The drive slews its frequency at most this fast, Hz/s.
    pub frequency_rate_hz_per_s: f64,
    /// Frequency of the drive at rest, before the first command, Hz.
    pub idle_frequency_hz: f64,
    /// `TELEMETRY_*`: the channel that carries downhole WOB and RMS.
    pub telemetry_mode: u32,
    /// Reserved, 0 (keeps the next field 8-byte aligned).
    pub reserved: u32,
    /// How often a downhole value is refreshed, s (0: every tick).
    pub telemetry_refresh_s: f64,
    /// Delay from the end of a transmission to its arrival, s.
    pub telemetry_latency_s: f64,
    /// A downhole value with no arrival for this long is no longer valid
    /// (its `FLAG_*_VALID` clears), s.
    pub telemetry_stale_after_s: f64,
    /// Window of the running mean of the downhole WOB the tool sends, s.
    pub wob_average_s: f64,
    /// Window of every running RMS acceleration, s.
    pub rms_window_s: f64,
    /// The g of the grade table, m/s^2 (standard gravity, 9.80665).
    pub gravity_m_s2: f64,
    /// The envelope (see [`FLAG_ENVELOPE`]): half-stroke, m; 0 without.
    pub envelope_stroke_m: f64,
    /// The envelope: peak piston speed, m/s; 0 without.
    pub envelope_max_speed_m_s: f64,
    /// The envelope: largest dynamic force, N; 0 without.
    pub envelope_max_force_n: f64,
    /// The envelope: largest hydraulic power, W; 0 without.
    pub envelope_max_power_w: f64,
    /// Characteristic impedance of the string's top, N s/m.
    pub top_impedance_n_s_m: f64,
}

#[cfg(test)]
mod tests {
    use super::*;
    use iceoryx2::prelude::ZeroCopySend;

    #[test]
    fn layouts_are_what_other_languages_expect() {
        // Field order and sizes are the contract with e.g. Python ctypes.
        assert_eq!(
            std::mem::size_of::<PlantSample>(),
            8 + 8 * 15 + 8 * 2 + 8 + 8 * 5
        );
        assert_eq!(std::mem::size_of::<Command>(), 8 + 8 * 6);
        assert_eq!(std::mem::size_of::<GroundTruth>(), 8 + 8 * 10);
        assert_eq!(
            std::mem::size_of::<PlantSettings>(),
            8 + 8 * 15 + 8 + 8 * 11
        );
        assert_eq!(std::mem::align_of::<PlantSample>(), 8);
        // SAFETY: type_name only returns the attribute's string.
        unsafe {
            assert_eq!(PlantSample::type_name(), "surfvib_PlantSample_v2");
            assert_eq!(Command::type_name(), "surfvib_Command_v1");
            assert_eq!(GroundTruth::type_name(), "surfvib_GroundTruth_v1");
            assert_eq!(PlantSettings::type_name(), "surfvib_PlantSettings_v1");
        }
    }
}
