//! Replay: re-run the plant on a recording's config, feed it the recorded
//! commands after the ticks they arrived after, and check that every sample
//! and ground-truth message comes out bit-identical.
//!
//! The plant's per-tick logic ([`crate::rt::core::PlantCore`]) depends only
//! on the commands and simulated time, so this holds for real-time runs as
//! much as for lockstep ones: the recording fixes what arrived when (in tick
//! terms), and the wall clock enters nothing but the `send_time_ns` fields,
//! which replay and the digest leave out.
//!
//! The digest (FNV-1a, 64 bit, over every sample and ground-truth field but
//! the send times, in order) is the same for two lockstep runs of the same
//! scenario: the determinism check.

use surfvib_shared::config::{Config, VibratorModel};
use surfvib_shared::wire::{GroundTruth, PlantSample, FLAG_FINAL};

use crate::model::trajectory::Trajectory;
use crate::recording::Recording;
use crate::rt::actuator::DriveLimits;
use crate::rt::core::{CoreSettings, PlantCore};
use crate::rt::recorder::Record;
use crate::setup::{Loaded, PlantOptions, PlantSetup, SetupError};

/// Metadata key holding the plant's settings (JSON), written by the plant.
pub const PLANT_SETTINGS_KEY: &str = "plant_settings";

/// The plant settings replay needs, as the plant records them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RecordedSettings {
    pub core: CoreSettings,
    pub limits: DriveLimits,
    pub idle_frequency_hz: f64,
}

/// [`RecordedSettings`] as the recording's metadata holds them (JSON, SI
/// units in the key names).
#[derive(Debug, serde::Serialize, serde::Deserialize)]
struct SettingsJson {
    tick_ns: u64,
    watchdog_ns: u64,
    #[serde(default)]
    lockstep: bool,
    settle_ticks: u64,
    max_amplitude_n: f64,
    min_frequency_hz: f64,
    max_frequency_hz: f64,
    amplitude_rate_n_per_s: f64,
    frequency_rate_hz_per_s: f64,
    idle_frequency_hz: f64,
}

impl RecordedSettings {
    /// The settings a recording's plant ran with (`None`: the recording has
    /// none, or they do not parse).
    pub fn of_recording(rec: &Recording) -> Option<RecordedSettings> {
        RecordedSettings::from_json(rec.meta(PLANT_SETTINGS_KEY)?).ok()
    }

    /// As JSON for the recording's metadata.
    pub fn to_json(&self) -> String {
        let (c, l) = (&self.core, &self.limits);
        serde_json::to_string(&SettingsJson {
            tick_ns: c.tick_ns,
            watchdog_ns: c.watchdog_ns,
            lockstep: c.lockstep,
            settle_ticks: c.settle_ticks,
            max_amplitude_n: l.max_amplitude,
            min_frequency_hz: l.min_frequency,
            max_frequency_hz: l.max_frequency,
            amplitude_rate_n_per_s: l.amplitude_rate,
            frequency_rate_hz_per_s: l.frequency_rate,
            idle_frequency_hz: self.idle_frequency_hz,
        })
        .expect("plain numbers serialize")
    }

    /// The sections are left `None`: the plant takes them from its config.
    fn from_json(text: &str) -> Result<RecordedSettings, ReplayError> {
        let j: SettingsJson = serde_json::from_str(text)
            .map_err(|e| ReplayError::Setup(format!("{PLANT_SETTINGS_KEY}: {e}")))?;
        Ok(RecordedSettings {
            core: CoreSettings {
                tick_ns: j.tick_ns,
                watchdog_ns: j.watchdog_ns,
                lockstep: j.lockstep,
                settle_ticks: j.settle_ticks,
                sections: None,
            },
            limits: DriveLimits {
                max_amplitude: j.max_amplitude_n,
                min_frequency: j.min_frequency_hz,
                max_frequency: j.max_frequency_hz,
                amplitude_rate: j.amplitude_rate_n_per_s,
                frequency_rate: j.frequency_rate_hz_per_s,
            },
            idle_frequency_hz: j.idle_frequency_hz,
        })
    }

    /// The plant options that give these settings' tick, watchdog and mode
    /// (whole nanoseconds, so the ms round trip is exact); every other
    /// option keeps its default.
    fn options(&self) -> PlantOptions {
        let ms = |ns: u64| ns as f64 * 1e-6;
        PlantOptions {
            tick_ms: ms(self.core.tick_ns),
            watchdog_ms: ms(self.core.watchdog_ns),
            lockstep: self.core.lockstep,
            ..PlantOptions::default()
        }
    }
}

/// Why a recording cannot be replayed.
#[derive(Debug, thiserror::Error)]
pub enum ReplayError {
    /// The recording lacks what replay needs, or it does not build a plant.
    #[error("cannot replay: {0}")]
    Setup(String),
    /// Records are missing (the recorder dropped some, or the file was cut).
    #[error("cannot replay: the recording has no sample for tick {0} (records were dropped or the file ends early)")]
    Gap(u64),
}

/// The outcome of a replay.
#[derive(Debug, Clone, PartialEq)]
pub enum Verdict {
    /// Every sample and ground-truth message matched.
    Identical { samples: u64, digest: u64 },
    /// The recording is damaged ([`Recording::damaged`]): the ticks whose
    /// samples were lost were stepped without comparing, and every sample
    /// read was compared until the replay departed after a loss (the lost
    /// records held commands the recorded plant applied).
    Partial {
        /// Samples compared, all bit-identical.
        compared: u64,
        /// Ticks whose sample is missing (lost with the damaged records).
        lost: u64,
        /// Samples read but not compared: those from where the replay
        /// departed after a loss on.
        not_compared: u64,
        /// The tick and field where it departed, if it did.
        departs_at: Option<(u64, &'static str)>,
        /// Digest of the compared samples and ground truth.
        digest: u64,
    },
    /// The first mismatch.
    Differs {
        tick: u64,
        message: &'static str,
        field: &'static str,
        recorded: String,
        replayed: String,
    },
}

/// The digest of a recording's samples and ground truth (no replay).
pub fn digest(rec: &Recording) -> u64 {
    let mut h = Fnv::new();
    for m in &rec.messages {
        match &m.record {
            Record::Sample(s) => sample_fields(s).iter().for_each(|(_, v)| h.add(*v)),
            Record::Truth(g) => truth_fields(g).iter().for_each(|(_, v)| h.add(*v)),
            _ => {}
        }
    }
    h.0
}

/// Re-runs the plant of `rec` and compares. A recording with a gap in its
/// ticks is an error ([`ReplayError::Gap`]) unless it is damaged
/// ([`Recording::damaged`] not empty): then the missing ticks are stepped
/// over and the verdict, if nothing differs before the first loss, is
/// [`Verdict::Partial`].
pub fn replay(rec: &Recording) -> Result<Verdict, ReplayError> {
    let damaged = !rec.damaged.is_empty();
    let mut core = build_core(rec)?;
    let mut hash = Fnv::new();
    let mut expected_tick = 0u64;
    let mut samples = 0u64;
    let mut lost = 0u64;
    let mut not_compared = 0u64;
    let mut departs_at = None;
    let mut pending_truth: Option<GroundTruth> = None;
    for m in &rec.messages {
        if departs_at.is_some() {
            if let Record::Sample(_) = m.record {
                not_compared += 1;
            }
            continue;
        }
        match &m.record {
            Record::Command(c) => {
                core.command(c);
            }
            Record::Sample(recorded) => {
                if recorded.tick != expected_tick {
                    if !damaged || recorded.tick < expected_tick {
                        return Err(ReplayError::Gap(expected_tick));
                    }
                    // Lost with a damaged chunk: step over.
                    while expected_tick < recorded.tick {
                        core.tick(expected_tick, false);
                        expected_tick += 1;
                        lost += 1;
                    }
                    pending_truth = None;
                }
                let last = recorded.flags & FLAG_FINAL != 0;
                let (mine, truth) = core.tick(recorded.tick, last);
                expected_tick += 1;
                if let Some(d) = compare(
                    "sample",
                    &sample_fields(recorded),
                    &sample_fields(&mine),
                    recorded.tick,
                ) {
                    if lost == 0 {
                        return Ok(d);
                    }
                    departs_at = Some((recorded.tick, differing_field(&d)));
                    not_compared += 1;
                    continue;
                }
                sample_fields(recorded)
                    .iter()
                    .for_each(|(_, v)| hash.add(*v));
                pending_truth = Some(truth);
                samples += 1;
            }
            Record::Truth(recorded) => {
                let Some(mine) = pending_truth.take() else {
                    if damaged {
                        // Its sample was lost.
                        continue;
                    }
                    return Err(ReplayError::Gap(recorded.tick));
                };
                if let Some(d) = compare(
                    "ground truth",
                    &truth_fields(recorded),
                    &truth_fields(&mine),
                    recorded.tick,
                ) {
                    if lost == 0 {
                        return Ok(d);
                    }
                    departs_at = Some((recorded.tick, differing_field(&d)));
                    continue;
                }
                truth_fields(recorded)
                    .iter()
                    .for_each(|(_, v)| hash.add(*v));
            }
            Record::Event(_) => {}
        }
    }
    if damaged {
        return Ok(Verdict::Partial {
            compared: samples,
            lost,
            not_compared,
            departs_at,
            digest: hash.0,
        });
    }
    Ok(Verdict::Identical {
        samples,
        digest: hash.0,
    })
}

fn differing_field(v: &Verdict) -> &'static str {
    match v {
        Verdict::Differs { field, .. } => field,
        _ => "",
    }
}

/// Whether a recorded config comes from a plant before the envelope became
/// the default: every later plant writes the resolved `[vibrator]` table
/// into the recording, so a config without one is older.
fn predates_vibrator_section(toml: &str) -> bool {
    toml::from_str::<toml::Table>(toml).is_ok_and(|t| !t.contains_key("vibrator"))
}

/// What [`Loaded::origin`] says of a recording's config; the setup's spec
/// errors start with it, replay's messages never did.
const RECORDED_ORIGIN: &str = "recording config.toml";

/// The recorded plant, built by the one plant setup.
fn build_core(rec: &Recording) -> Result<PlantCore, ReplayError> {
    let loaded = recorded_source(rec)?;
    let settings_json = rec.meta(PLANT_SETTINGS_KEY).ok_or_else(|| {
        ReplayError::Setup(format!(
            "the recording holds no `{PLANT_SETTINGS_KEY}` metadata (written by an older plant?)"
        ))
    })?;
    let s = RecordedSettings::from_json(settings_json)?;
    let unprefixed = |e: SetupError| {
        let m =
            e.0.strip_prefix(&format!("{RECORDED_ORIGIN}: "))
                .map(str::to_string);
        ReplayError::Setup(m.unwrap_or(e.0))
    };
    let mut plant = PlantSetup::new(&loaded, &s.options()).map_err(unprefixed)?;
    // What the recorded plant derived is taken as recorded, bit for bit: the
    // settle tick (from a run duration the recording does not keep), the
    // drive limits (its flags are in kN, the recording in N, and they may
    // have replaced the config's keys) and the idle frequency.
    plant.settings.settle_ticks = s.core.settle_ticks;
    plant.limits = s.limits;
    plant.idle_frequency = s.idle_frequency_hz;
    plant.into_core().map_err(|e| ReplayError::Setup(e.0))
}

/// The recording's config (with replay's compatibility rules) and survey.
fn recorded_source(rec: &Recording) -> Result<Loaded, ReplayError> {
    let setup = |m: String| ReplayError::Setup(m);
    let toml = rec
        .config_toml()
        .ok_or_else(|| setup("the recording holds no config.toml".into()))?;
    let mut config =
        Config::from_toml_str(toml, RECORDED_ORIGIN).map_err(|e| setup(e.to_string()))?;
    if predates_vibrator_section(toml) {
        // Recorded before `[vibrator]` was always written out: that plant
        // had no envelope without the section, so replay it as it ran.
        config.vibrator.model = Some(VibratorModel::Ideal);
    }
    let (survey, survey_csv) = match rec.attachment("survey.csv") {
        Some(a) => {
            let text =
                std::str::from_utf8(&a.data).map_err(|e| setup(format!("survey.csv: {e}")))?;
            let t =
                Trajectory::from_survey_csv(text).map_err(|e| setup(format!("survey.csv: {e}")))?;
            (Some(t), Some(text.to_string()))
        }
        None => (None, None),
    };
    Ok(Loaded {
        config,
        origin: RECORDED_ORIGIN.to_string(),
        survey,
        survey_csv,
    })
}

fn compare(
    message: &'static str,
    recorded: &[(&'static str, u64)],
    replayed: &[(&'static str, u64)],
    tick: u64,
) -> Option<Verdict> {
    recorded
        .iter()
        .zip(replayed)
        .find(|(a, b)| a.1 != b.1)
        .map(|(a, b)| Verdict::Differs {
            tick,
            message,
            field: a.0,
            recorded: show(a.1, a.0),
            replayed: show(b.1, b.0),
        })
}

/// A field's bits shown as the number it is (floats as f64, the rest as integers).
fn show(bits: u64, field: &str) -> String {
    const INTEGERS: &[&str] = &[
        "protocol_version",
        "flags",
        "tick",
        "last_command_seq",
        "rejected_commands",
        "vibrator_limits",
        "grade",
    ];
    if INTEGERS.contains(&field) {
        bits.to_string()
    } else {
        format!("{:e}", f64::from_bits(bits))
    }
}

/// Every field of a sample but `send_time_ns` (wall clock), as bits.
fn sample_fields(s: &PlantSample) -> [(&'static str, u64); 24] {
    [
        ("protocol_version", u64::from(s.protocol_version)),
        ("flags", u64::from(s.flags)),
        ("tick", s.tick),
        ("sim_time_s", s.sim_time_s.to_bits()),
        ("hook_load_n", s.hook_load_n.to_bits()),
        ("surface_accel_m_s2", s.surface_accel_m_s2.to_bits()),
        ("surface_rms_m_s2", s.surface_rms_m_s2.to_bits()),
        ("wob_n", s.wob_n.to_bits()),
        ("wob_age_s", s.wob_age_s.to_bits()),
        ("downhole_rms_m_s2", s.downhole_rms_m_s2.to_bits()),
        ("downhole_rms_age_s", s.downhole_rms_age_s.to_bits()),
        ("applied_amplitude_n", s.applied_amplitude_n.to_bits()),
        ("applied_frequency_hz", s.applied_frequency_hz.to_bits()),
        ("applied_phase_rad", s.applied_phase_rad.to_bits()),
        ("last_command_seq", s.last_command_seq),
        ("rejected_commands", s.rejected_commands),
        ("stroke_used_m", s.stroke_used_m.to_bits()),
        ("stroke_peak_m", s.stroke_peak_m.to_bits()),
        ("vibrator_limits", u64::from(s.vibrator_limits)),
        ("envelope_stroke_m", s.envelope_stroke_m.to_bits()),
        ("envelope_max_speed_m_s", s.envelope_max_speed_m_s.to_bits()),
        ("envelope_max_force_n", s.envelope_max_force_n.to_bits()),
        ("envelope_max_power_w", s.envelope_max_power_w.to_bits()),
        ("top_impedance_n_s_m", s.top_impedance_n_s_m.to_bits()),
    ]
}

fn truth_fields(g: &GroundTruth) -> [(&'static str, u64); 13] {
    [
        ("protocol_version", u64::from(g.protocol_version)),
        ("grade", u64::from(g.grade)),
        ("tick", g.tick),
        ("sim_time_s", g.sim_time_s.to_bits()),
        ("wob_n", g.wob_n.to_bits()),
        ("rop_m_s", g.rop_m_s.to_bits()),
        ("bit_depth_m", g.bit_depth_m.to_bits()),
        ("rms_max_m_s2", g.rms_max_m_s2.to_bits()),
        ("rms_max_md_m", g.rms_max_md_m.to_bits()),
        (
            "section_rms_upper_m_s2",
            g.section_rms_max_m_s2[0].to_bits(),
        ),
        (
            "section_rms_middle_m_s2",
            g.section_rms_max_m_s2[1].to_bits(),
        ),
        (
            "section_rms_lower_m_s2",
            g.section_rms_max_m_s2[2].to_bits(),
        ),
        ("section_count", 3),
    ]
}

/// FNV-1a over 64-bit words, byte by byte (stable across machines).
struct Fnv(u64);

impl Fnv {
    fn new() -> Fnv {
        Fnv(0xcbf2_9ce4_8422_2325)
    }
    fn add(&mut self, word: u64) {
        for b in word.to_le_bytes() {
            self.0 ^= u64::from(b);
            self.0 = self.0.wrapping_mul(0x0000_0100_0000_01b3);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::predates_vibrator_section;
    use surfvib_shared::config::Config;

    #[test]
    fn only_a_config_without_a_vibrator_table_predates_it() {
        // What a plant records now always has the table, defaults included.
        let now = Config::paper_default().to_toml();
        assert!(!predates_vibrator_section(&now));
        let old: String = now
            .split("\n[")
            .filter(|t| !t.starts_with("vibrator]"))
            .collect::<Vec<_>>()
            .join("\n[");
        assert!(!old.contains("[vibrator]"), "{old}");
        assert!(Config::from_toml_str(&old, "old.toml").is_ok());
        assert!(predates_vibrator_section(&old));
    }
}
