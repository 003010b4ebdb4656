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

// One job per file: `schema` is the data (what a scenario says), `parse`
// reads an event table (its trigger, kind and keys, with the event's index
// in every message), `validate` holds the rules of the docs above.

mod controller_events;
mod parse;
mod schema;
mod validate;

#[cfg(test)]
mod tests;

pub use controller_events::{ControllerAction, ControllerEvent, ControllerEvents};
pub use schema::*;
pub(crate) use validate::KnownTd;
