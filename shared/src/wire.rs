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

/// Version of the payload layouts below; bumped on any change.
pub const PROTOCOL_VERSION: u32 = 1;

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

/// What the rig's sensors show the controller, once per control period.
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[repr(C)]
#[type_name("surfvib_PlantSample_v1")]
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
    /// Commands rejected so far (out of range, non-finite, wrong version).
    pub rejected_commands: u64,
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

#[cfg(test)]
mod tests {
    use super::*;
    use iceoryx2::prelude::ZeroCopySend;

    #[test]
    fn layouts_are_what_other_languages_expect() {
        // Field order and sizes are the contract with e.g. Python ctypes.
        assert_eq!(std::mem::size_of::<PlantSample>(), 8 + 8 * 15);
        assert_eq!(std::mem::size_of::<Command>(), 8 + 8 * 6);
        assert_eq!(std::mem::size_of::<GroundTruth>(), 8 + 8 * 10);
        assert_eq!(std::mem::align_of::<PlantSample>(), 8);
        // SAFETY: type_name only returns the attribute's string.
        unsafe {
            assert_eq!(PlantSample::type_name(), "surfvib_PlantSample_v1");
            assert_eq!(Command::type_name(), "surfvib_Command_v1");
            assert_eq!(GroundTruth::type_name(), "surfvib_GroundTruth_v1");
        }
    }
}
