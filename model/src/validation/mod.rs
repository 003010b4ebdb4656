//! The validation suite: hard checks of the numerics against closed forms and
//! the paper's totals, and the paper's qualitative trends, as data.
//!
//! Pure: no I/O, no threads, no clocks. Every check is a function of a
//! [`Quality`] that returns [`Entry`]s; [`all_cases`] lists them so that a
//! caller (the `surfvib validate` command) can run them in parallel and
//! report them.
//!
//! - [`Verdict::Pass`] / [`Verdict::Fail`]: hard checks (closed forms, the
//!   paper's totals, convergence). A failure is a bug in the model.
//! - [`Verdict::Agrees`] / [`Verdict::Departs`]: the paper's trends, quoted in
//!   `expected`. A departure is reported with the reason as far as a run in
//!   the suite establishes it (the numbers are in the note), never as a failure.
//! - [`Verdict::Info`]: figures (the sweep, the sensitivity to the
//!   parameters the paper does not give).
//!
//! Entries meant to be tabulated ([`SECTION_SWEEP`] cells, the sensitivity
//! rows) write `obtained` as `key: value | key: value ...` ([`fields`]), and
//! the sweep cells are named by [`sweep_cell_name`] ([`parse_sweep_cell`]).

pub mod contact;
pub mod envelope;
pub mod hard;
pub mod probe;
pub mod sensitivity;
pub mod sweep;
pub mod trends;

use surfvib_shared::config::{Config, FrictionModel};

use crate::trajectory::{Station, Trajectory};
use crate::{Model, ModelSpec};

/// The outcome of one entry.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Verdict {
    /// A hard check holds.
    Pass,
    /// A hard check does not hold.
    Fail,
    /// surfvib shows the paper's trend.
    Agrees,
    /// surfvib does not show the paper's trend (the note says why).
    Departs,
    /// A figure, no verdict.
    Info,
}

impl Verdict {
    /// Lower-case name, as in JSON.
    pub fn as_str(self) -> &'static str {
        match self {
            Verdict::Pass => "pass",
            Verdict::Fail => "fail",
            Verdict::Agrees => "agrees",
            Verdict::Departs => "departs",
            Verdict::Info => "info",
        }
    }

    /// Upper-case label for text reports.
    pub fn label(self) -> &'static str {
        match self {
            Verdict::Pass => "PASS",
            Verdict::Fail => "FAIL",
            Verdict::Agrees => "AGREES",
            Verdict::Departs => "DEPARTS",
            Verdict::Info => "INFO",
        }
    }

    /// True for Pass and Fail.
    pub fn is_hard(self) -> bool {
        matches!(self, Verdict::Pass | Verdict::Fail)
    }

    /// Pass if `ok`, else Fail.
    pub fn hard(ok: bool) -> Verdict {
        if ok {
            Verdict::Pass
        } else {
            Verdict::Fail
        }
    }

    /// Agrees if `ok`, else Departs.
    pub fn trend(ok: bool) -> Verdict {
        if ok {
            Verdict::Agrees
        } else {
            Verdict::Departs
        }
    }
}

/// One line of the validation report.
#[derive(Debug, Clone, PartialEq)]
pub struct Entry {
    /// The section (one per check), e.g. [`SECTION_TOTALS`].
    pub section: &'static str,
    pub name: String,
    /// What is expected: a closed form with its tolerance, or the paper's words.
    pub expected: String,
    pub obtained: String,
    pub verdict: Verdict,
    /// How it was obtained and, for a departure, why (with the numbers).
    pub note: String,
}

impl Entry {
    pub fn new(
        section: &'static str,
        name: impl Into<String>,
        expected: impl Into<String>,
        obtained: impl Into<String>,
        verdict: Verdict,
        note: impl Into<String>,
    ) -> Entry {
        Entry {
            section,
            name: name.into(),
            expected: expected.into(),
            obtained: obtained.into(),
            verdict,
            note: note.into(),
        }
    }
}

/// How long the dynamic cases run.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Quality {
    /// The durations the report is made with.
    Full,
    /// Shortened durations, for tests.
    Quick,
}

impl Quality {
    /// `full` or `quick` depending on the quality.
    pub fn pick(self, full: f64, quick: f64) -> f64 {
        match self {
            Quality::Full => full,
            Quality::Quick => quick,
        }
    }
}

/// A named validation case: `run` is independent of every other case.
#[derive(Debug, Clone, Copy)]
pub struct Case {
    pub name: &'static str,
    pub run: fn(Quality) -> Vec<Entry>,
}

/// Counts of each verdict.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Tally {
    pub passed: usize,
    pub failed: usize,
    pub agrees: usize,
    pub departs: usize,
    pub info: usize,
}

/// Counts the verdicts of `entries`.
pub fn tally(entries: &[Entry]) -> Tally {
    let mut t = Tally::default();
    for e in entries {
        match e.verdict {
            Verdict::Pass => t.passed += 1,
            Verdict::Fail => t.failed += 1,
            Verdict::Agrees => t.agrees += 1,
            Verdict::Departs => t.departs += 1,
            Verdict::Info => t.info += 1,
        }
    }
    t
}

pub const SECTION_TOTALS: &str = "1. Paper totals (eq. 12)";
pub const SECTION_WAVE: &str = "2. Axial wave travel time";
pub const SECTION_MODES: &str = "3. Natural frequencies (fixed-free)";
pub const SECTION_ENERGY: &str = "4. Energy balance (no friction, no drag)";
pub const SECTION_CONVERGENCE: &str = "5. Convergence in dx and dt";
pub const SECTION_STICK_SLIP: &str = "6. Stick-slip vs nominal WOB";
pub const SECTION_VIBRATION: &str = "7. Surface vibration 20 kN at 10 Hz";
pub const SECTION_LATERAL: &str = "8. Lateral length at 100 kN";
pub const SECTION_FRICTION: &str = "9. Friction coefficients at 100 kN";
pub const SECTION_SWEEP: &str = "10. Amplitude x frequency sweep";
pub const SECTION_SENSITIVITY: &str = "11. Sensitivity to parameters the paper does not give";
pub const SECTION_KINEMATIC: &str =
    "12. Kinematic closed form: mean friction under a prescribed velocity";
pub const SECTION_DRIFT: &str = "13. No drift under a bias plus a small ripple";
pub const SECTION_AUDIT: &str =
    "14. Energy audit: released friction power vs power injected at the top";
pub const SECTION_REACH: &str = "15. Reach of the surface wave and the WOB it adds";
pub const SECTION_ENVELOPE: &str = "16. The vibrator's envelope: sensitivity to its assumed limits";

/// Every section in report order.
pub const SECTIONS: [&str; 16] = [
    SECTION_TOTALS,
    SECTION_WAVE,
    SECTION_MODES,
    SECTION_ENERGY,
    SECTION_CONVERGENCE,
    SECTION_STICK_SLIP,
    SECTION_VIBRATION,
    SECTION_LATERAL,
    SECTION_FRICTION,
    SECTION_SWEEP,
    SECTION_SENSITIVITY,
    SECTION_KINEMATIC,
    SECTION_DRIFT,
    SECTION_AUDIT,
    SECTION_REACH,
    SECTION_ENVELOPE,
];

/// Every case, hard checks first. Each is independent: run them in any order
/// or in parallel; concatenating their entries in this order gives the report.
pub fn all_cases() -> Vec<Case> {
    use FrictionModel::{Coulomb, Dahl, Elastoplastic, Lugre, Paper};
    vec![
        Case {
            name: "paper totals",
            run: hard::paper_totals,
        },
        Case {
            name: "wave travel time",
            run: hard::wave_travel,
        },
        Case {
            name: "natural frequencies",
            run: hard::natural_frequencies,
        },
        Case {
            name: "energy balance",
            run: hard::energy_balance,
        },
        Case {
            name: "convergence, no vibration",
            run: |q| hard::convergence(0.0, q),
        },
        Case {
            name: "convergence, 20 kN at 10 Hz",
            run: |q| hard::convergence(20.0, q),
        },
        Case {
            name: "stick-slip, elastoplastic",
            run: |q| trends::stick_slip(Elastoplastic, q),
        },
        Case {
            name: "stick-slip, paper",
            run: |q| trends::stick_slip(Paper, q),
        },
        Case {
            name: "stick-slip, dahl",
            run: |q| trends::stick_slip(Dahl, q),
        },
        Case {
            name: "stick-slip, lugre",
            run: |q| trends::stick_slip(Lugre, q),
        },
        Case {
            name: "stick-slip, coulomb",
            run: |q| trends::stick_slip(Coulomb, q),
        },
        Case {
            name: "vibration, elastoplastic",
            run: |q| trends::vibration(Elastoplastic, q),
        },
        Case {
            name: "vibration, paper",
            run: |q| trends::vibration(Paper, q),
        },
        Case {
            name: "vibration, dahl",
            run: |q| trends::vibration(Dahl, q),
        },
        Case {
            name: "vibration, lugre",
            run: |q| trends::vibration(Lugre, q),
        },
        Case {
            name: "vibration, coulomb",
            run: |q| trends::vibration(Coulomb, q),
        },
        Case {
            name: "lateral length, elastoplastic",
            run: |q| trends::lateral_length(Elastoplastic, q),
        },
        Case {
            name: "lateral length, paper",
            run: |q| trends::lateral_length(Paper, q),
        },
        Case {
            name: "lateral length, dahl",
            run: |q| trends::lateral_length(Dahl, q),
        },
        Case {
            name: "lateral length, lugre",
            run: |q| trends::lateral_length(Lugre, q),
        },
        Case {
            name: "lateral length, coulomb",
            run: |q| trends::lateral_length(Coulomb, q),
        },
        Case {
            name: "friction coefficients, elastoplastic",
            run: |q| trends::friction_coefficients(Elastoplastic, q),
        },
        Case {
            name: "friction coefficients, paper",
            run: |q| trends::friction_coefficients(Paper, q),
        },
        Case {
            name: "friction coefficients, dahl",
            run: |q| trends::friction_coefficients(Dahl, q),
        },
        Case {
            name: "friction coefficients, lugre",
            run: |q| trends::friction_coefficients(Lugre, q),
        },
        Case {
            name: "friction coefficients, coulomb",
            run: |q| trends::friction_coefficients(Coulomb, q),
        },
        Case {
            name: "sweep, no vibration",
            run: sweep::baseline,
        },
        Case {
            name: "sweep, 10 kN",
            run: |q| sweep::amplitude(10.0, q),
        },
        Case {
            name: "sweep, 20 kN",
            run: |q| sweep::amplitude(20.0, q),
        },
        Case {
            name: "sweep, 30 kN",
            run: |q| sweep::amplitude(30.0, q),
        },
        Case {
            name: "sensitivity, fluid drag",
            run: sensitivity::drag,
        },
        Case {
            name: "sensitivity, pre-sliding displacement",
            run: sensitivity::presliding,
        },
        Case {
            name: "sensitivity, default law parameters",
            run: sensitivity::default_law,
        },
        Case {
            name: "kinematic closed form",
            run: contact::kinematic,
        },
        Case {
            name: "no drift",
            run: contact::no_drift,
        },
        Case {
            name: "energy audit",
            run: contact::energy_audit,
        },
        Case {
            name: "wave reach, coulomb",
            run: |q| contact::wave_reach(Coulomb, q),
        },
        Case {
            name: "wave reach, elastoplastic",
            run: |q| contact::wave_reach(Elastoplastic, q),
        },
        Case {
            name: "envelope, ideal and default",
            run: |q| envelope::group(0, q),
        },
        Case {
            name: "envelope, stroke",
            run: |q| envelope::group(1, q),
        },
        Case {
            name: "envelope, piston speed",
            run: |q| envelope::group(2, q),
        },
        Case {
            name: "envelope, force",
            run: |q| envelope::group(3, q),
        },
        Case {
            name: "envelope, power",
            run: |q| envelope::group(4, q),
        },
    ]
}

/// Runs every case in order on this thread.
pub fn run_all(quality: Quality) -> Vec<Entry> {
    all_cases().iter().flat_map(|c| (c.run)(quality)).collect()
}

// ---- formats shared with the report writer ----

/// The name of a sweep cell: `"20 kN @ 10 Hz"`.
pub fn sweep_cell_name(amplitude_kn: f64, frequency_hz: f64) -> String {
    format!("{} kN @ {} Hz", num(amplitude_kn), num(frequency_hz))
}

/// Amplitude (kN) and frequency (Hz) of a sweep cell name.
pub fn parse_sweep_cell(name: &str) -> Option<(f64, f64)> {
    let (a, f) = name.split_once(" kN @ ")?;
    let f = f.strip_suffix(" Hz")?;
    Some((a.trim().parse().ok()?, f.trim().parse().ok()?))
}

/// The `key: value` fields of an `obtained` written as `k: v | k: v`, or
/// `None` if it is not written so.
pub fn fields(obtained: &str) -> Option<Vec<(&str, &str)>> {
    obtained
        .split(" | ")
        .map(|f| f.split_once(": ").map(|(k, v)| (k.trim(), v.trim())))
        .collect()
}

/// A number without trailing zeros: 10, 0.5, 2.5.
pub(crate) use surfvib_shared::checks::trimmed as num;

/// kN with one decimal.
pub(crate) fn kn(newtons: f64) -> String {
    format!("{:.1} kN", newtons / 1e3)
}

/// kN with two decimals.
pub(crate) fn kn2(newtons: f64) -> String {
    format!("{:.2} kN", newtons / 1e3)
}

/// Signed relative difference in percent, `(a - b) / b`.
pub(crate) fn pct(a: f64, b: f64) -> f64 {
    100.0 * (a - b) / b
}

pub(crate) fn friction_name(m: FrictionModel) -> &'static str {
    m.name()
}

// ---- model set-ups ----

/// The paper's configuration (the embedded configs/paper.toml).
pub(crate) fn paper_config() -> Config {
    Config::paper_default()
}

/// The spec of a (valid) config on its own profile.
pub(crate) fn spec_of(cfg: &Config) -> ModelSpec {
    ModelSpec::from_config(cfg, None).expect("validation configs are valid")
}

/// The spec of a config on a vertical hole as deep as its profile's TD.
pub(crate) fn vertical_spec_of(cfg: &Config) -> ModelSpec {
    let td = cfg.well.profile.as_ref().map_or(4200.0, |p| p.td_md_m);
    let at = |md: f64| Station {
        md,
        inc: 0.0,
        azi: 0.0,
    };
    let path = Trajectory::from_stations(vec![at(0.0), at(td)]).expect("a vertical hole is valid");
    ModelSpec::from_config(cfg, Some(path)).expect("validation configs are valid")
}

/// Builds a model; validation set-ups are stable by construction.
pub(crate) fn model_of(spec: &ModelSpec) -> Model {
    Model::new(spec).expect("validation set-ups have a stable time step")
}

/// An offline run of `spec` for `duration` s with statistics after
/// `settle` s and no time series; returns the result and the model.
pub(crate) fn run_offline(
    spec: &ModelSpec,
    duration: f64,
    settle: f64,
) -> (crate::offline::RunResult, Model) {
    let mut m = model_of(spec);
    let opts = crate::offline::RunOptions {
        duration,
        settle,
        sample_interval: 0.0,
    };
    let r = crate::offline::run(&mut m, &opts, &mut |_| {});
    (r, m)
}

/// No friction, no drag, no drilling, no excitation.
pub(crate) fn frictionless(spec: &mut ModelSpec) {
    spec.friction.mu_static = 0.0;
    spec.friction.mu_dynamic = 0.0;
    spec.drag = 0.0;
    spec.bit.rop_coefficient = 0.0;
    spec.amplitude = 0.0;
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sweep_names_round_trip() {
        let n = sweep_cell_name(20.0, 0.5);
        assert_eq!(n, "20 kN @ 0.5 Hz");
        assert_eq!(parse_sweep_cell(&n), Some((20.0, 0.5)));
        assert_eq!(parse_sweep_cell("mean WOB"), None);
    }

    #[test]
    fn fields_split() {
        assert_eq!(
            fields("mean WOB: 60.0 kN | std: 0.1 kN"),
            Some(vec![("mean WOB", "60.0 kN"), ("std", "0.1 kN")])
        );
        assert_eq!(fields("172.8 kN (-0.1%)"), None);
    }
}
