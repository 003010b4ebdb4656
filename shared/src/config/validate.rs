//! The validation rules of a configuration (see the module docs of
//! [`crate::config`]): every number finite and in a plausible range, the
//! relations between fields, and the scenario checked against the well's TD.

use super::{Config, ConfigError, Profile, Telemetry, MAX_FORCE_KN};
use crate::checks::{shown, Bound, Checks, Range};
use crate::scenario::KnownTd;

impl Config {
    /// Checks every physical constraint (see the module docs) and returns the
    /// first failure, in file order. The error has no origin; the loaders add it.
    pub fn validate(&self) -> Result<(), ConfigError> {
        match self.validate_all().into_iter().next() {
            Some(e) => Err(e),
            None => Ok(()),
        }
    }

    /// Every constraint failure, in file order; empty when the configuration
    /// is valid. Every element is a [`ConfigError::Invalid`] without origin.
    pub fn validate_all(&self) -> Vec<ConfigError> {
        let mut c = Checks::default();
        let profile_td = self.check_well(&mut c);
        self.check_fluid(&mut c);
        self.check_string(&mut c, profile_td);
        self.check_friction(&mut c);
        self.check_bit(&mut c);
        self.check_operation(&mut c);
        self.check_numerics(&mut c);
        self.telemetry.check(&mut c, "telemetry");
        self.vibrator.check(&mut c, self.operation.excitation);
        if let Some(scenario) = &self.scenario {
            scenario.check(&mut c, self.known_td(profile_td).as_ref());
        }
        c.errors
    }

    /// The TD the scenario's depths are checked against, when the config
    /// alone fixes it: the profile's (without a survey), or with a survey
    /// the sum of the section lengths when every section has one (the plant
    /// requires it to match the survey's TD).
    fn known_td(&self, profile_td: Option<f64>) -> Option<KnownTd> {
        if let Some(td) = profile_td {
            return Some(KnownTd {
                td_m: td,
                source: format!("well.profile.td_md_m = {}", shown(td)),
            });
        }
        self.well.survey.as_ref()?;
        let lengths: Option<Vec<f64>> = self.string.sections.iter().map(|s| s.length_m).collect();
        let lengths = lengths?;
        if !lengths.iter().all(|l| l.is_finite() && *l > 0.0) {
            return None;
        }
        let td: f64 = lengths.iter().sum();
        Some(KnownTd {
            td_m: td,
            source: format!(
                "the sum of string.sections[].length_m = {}, which the survey's TD must equal",
                shown(td)
            ),
        })
    }

    /// Returns the TD the string must reach when the profile defines the
    /// well (no survey) and its TD is itself valid.
    fn check_well(&self, c: &mut Checks) -> Option<f64> {
        let w = &self.well;
        if w.profile.is_none() && w.survey.is_none() {
            c.fail(
                "well.profile",
                "(absent)",
                "must be given when well.survey is absent: add a [well.profile] table \
                 or well.survey = \"survey.csv\"",
            );
        }
        if let Some(s) = &w.survey {
            if s.trim().is_empty() {
                c.fail(
                    "well.survey",
                    format!("{s:?}"),
                    "must name a survey CSV file (md_m,inc_deg,azi_deg), relative to the config file",
                );
            }
        }
        let td = w.profile.as_ref().and_then(|p| check_profile(c, p));
        td.filter(|_| w.survey.is_none())
    }

    fn check_fluid(&self, c: &mut Checks) {
        let f = &self.fluid;
        let mud = f.mud_density_kg_m3;
        if c.number(
            "fluid.mud_density_kg_m3",
            mud,
            MUD_DENSITY,
            " kg/m3",
            " (water 1000, heaviest muds ~2600)",
        ) {
            // A section whose density is itself wrong is reported there, not here.
            let floating =
                self.string.sections.iter().enumerate().find(|(_, s)| {
                    SECTION_DENSITY.contains(s.density_kg_m3) && mud >= s.density_kg_m3
                });
            if let Some((i, s)) = floating {
                c.fail(
                    "fluid.mud_density_kg_m3",
                    shown(mud),
                    format!(
                        "must be less than string.sections[{i}].density_kg_m3 = {} \
                         (in mud this heavy the string would float)",
                        shown(s.density_kg_m3)
                    ),
                );
            }
        }
        c.number(
            "fluid.drag_n_s_per_m2",
            f.drag_n_s_per_m2,
            Range::at_least(0.0),
            " N s/m^2",
            "",
        );
    }

    fn check_string(&self, c: &mut Checks, profile_td: Option<f64>) {
        let sections = &self.string.sections;
        let Some(last) = sections.len().checked_sub(1) else {
            c.fail(
                "string.sections",
                "[]",
                "must list at least one section: add [[string.sections]] with od_m, id_m, \
                 density_kg_m3 and youngs_modulus_pa",
            );
            return;
        };
        let mut lengths_ok = true;
        let mut given_sum = 0.0;
        let mut top_omitted = false;
        for (i, s) in sections.iter().enumerate() {
            let p = format!("string.sections[{i}]");
            let od_ok = c.number(&format!("{p}.od_m"), s.od_m, OD, " m", "");
            let id_field = format!("{p}.id_m");
            if c.number(&id_field, s.id_m, Range::at_least(0.0), " m", "")
                && od_ok
                && s.id_m >= s.od_m
            {
                c.fail(
                    id_field,
                    shown(s.id_m),
                    format!("must be less than od_m = {}", shown(s.od_m)),
                );
            }
            let len_field = format!("{p}.length_m");
            match s.length_m {
                Some(l) => {
                    if c.number(&len_field, l, Range::above(0.0), " m", "") {
                        given_sum += l;
                    } else {
                        lengths_ok = false;
                    }
                }
                None if i == last => top_omitted = true,
                None => {
                    lengths_ok = false;
                    c.fail(
                        len_field,
                        "(absent)",
                        format!(
                            "may be omitted only on the last (top) section, string.sections[{last}], \
                             which fills to the surface; give a length in m"
                        ),
                    );
                }
            }
            c.number(
                &format!("{p}.density_kg_m3"),
                s.density_kg_m3,
                SECTION_DENSITY,
                " kg/m3",
                " (steel 7850)",
            );
            c.number(
                &format!("{p}.youngs_modulus_pa"),
                s.youngs_modulus_pa,
                YOUNGS_MODULUS,
                " Pa",
                " (steel 2.1e11, aluminium 7e10)",
            );
        }

        // With a survey the TD is only known once the file is read, so the
        // plant checks the total there.
        let Some(td) = profile_td.filter(|_| lengths_ok) else {
            return;
        };
        const FIELD: &str = "sum of string.sections[].length_m";
        if top_omitted {
            // The top section must keep a positive length, like any other.
            if given_sum >= td {
                c.fail(
                    FIELD,
                    shown(given_sum),
                    format!(
                        "must be less than well.profile.td_md_m = {} (by {} m too much) so that the \
                         top section string.sections[{last}], which omits length_m, has a positive \
                         length",
                        shown(td),
                        shown(given_sum - td)
                    ),
                );
            }
        } else {
            let diff = given_sum - td;
            if diff.abs() > LENGTH_TOLERANCE_M {
                c.fail(
                    FIELD,
                    shown(given_sum),
                    format!(
                        "must equal well.profile.td_md_m = {} when every section has a length \
                         (it is {} m too {}); or omit length_m on the top section \
                         string.sections[{last}] so that it fills to the surface",
                        shown(td),
                        shown(diff.abs()),
                        if diff > 0.0 { "long" } else { "short" }
                    ),
                );
            }
        }
    }

    fn check_friction(&self, c: &mut Checks) {
        let f = &self.friction;
        crate::checks::friction_coefficients(c, "friction", f.mu_static, f.mu_dynamic);
        c.number(
            "friction.v_critical_m_s",
            f.v_critical_m_s,
            Range::above(0.0),
            " m/s",
            "",
        );
        c.number(
            "friction.presliding_m",
            f.presliding_m,
            Range::open(0.0, 1.0),
            " m",
            " (default 2e-5; published proxies give 5e-6 to 1e-4)",
        );
        c.number(
            "friction.breakaway_ratio",
            f.breakaway_ratio,
            Range::new(Bound::Excl(0.0), Bound::Incl(1.0)),
            "",
            " (1 = spring-slider)",
        );
        c.number(
            "friction.contact_damping_ratio",
            f.contact_damping_ratio,
            Range::closed(0.0, 2.0),
            "",
            " (fraction of critical)",
        );
        c.number(
            "friction.stribeck_velocity_m_s",
            f.stribeck_velocity_m_s,
            Range::above(0.0),
            " m/s",
            "",
        );
        c.number(
            "friction.lugre_damping_ratio",
            f.lugre_damping_ratio,
            Range::closed(0.0, 2.0),
            "",
            " (fraction of critical)",
        );
        c.number(
            "friction.karnopp_window_m_s",
            f.karnopp_window_m_s,
            Range::above(0.0),
            " m/s",
            "",
        );
    }

    fn check_bit(&self, c: &mut Checks) {
        let b = &self.bit;
        crate::checks::rop_law(
            c,
            "bit",
            Some(b.rop_coefficient_m_per_s_per_kn),
            Some(b.wob_critical_kn),
            Some(b.wob_exponent),
        );
    }

    fn check_operation(&self, c: &mut Checks) {
        let o = &self.operation;
        // 10 MN (1000 t): far above any rig's setting, and low enough that
        // the solver's sums stay finite.
        c.number(
            "operation.nominal_wob_kn",
            o.nominal_wob_kn,
            Range::closed(0.0, MAX_FORCE_KN),
            " kN",
            "",
        );
        let amp_ok = c.number(
            "operation.amplitude_kn",
            o.amplitude_kn,
            Range::closed(0.0, MAX_FORCE_KN),
            " kN",
            "",
        );
        let disp_ok = c.number(
            "operation.displacement_amplitude_m",
            o.displacement_amplitude_m,
            Range::new(Bound::Incl(0.0), Bound::Excl(1.0)),
            " m",
            "",
        );
        let freq_ok = c.number(
            "operation.frequency_hz",
            o.frequency_hz,
            Range::closed(0.0, 1000.0),
            " Hz",
            "",
        );
        // Both amplitudes are checked whatever the excitation: a nonzero
        // amplitude without a frequency is a mistake either way.
        let driven = [
            ("operation.amplitude_kn", o.amplitude_kn, amp_ok),
            (
                "operation.displacement_amplitude_m",
                o.displacement_amplitude_m,
                disp_ok,
            ),
        ]
        .into_iter()
        .find(|&(_, a, ok)| ok && a > 0.0);
        if let (true, Some((name, a, _))) = (freq_ok && o.frequency_hz == 0.0, driven) {
            c.fail(
                "operation.frequency_hz",
                shown(o.frequency_hz),
                format!("must be > 0 Hz when {name} = {} is nonzero", shown(a)),
            );
        }
    }

    fn check_numerics(&self, c: &mut Checks) {
        let n = &self.numerics;
        c.number(
            "numerics.dx_m",
            n.dx_m,
            Range::new(Bound::Excl(0.0), Bound::Incl(100.0)),
            " m",
            " (the paper: 5)",
        );
        if let Some(dt) = n.dt_s {
            c.number(
                "numerics.dt_s",
                dt,
                Range::above(0.0),
                " s",
                " (or omit it to use the stability limit)",
            );
        }
        c.number(
            "numerics.rms_window_s",
            n.rms_window_s,
            Range::new(Bound::Excl(0.0), Bound::Incl(60.0)),
            " s",
            "",
        );
    }
}

impl Telemetry {
    /// Checks a telemetry table; `prefix` is its dotted path (`telemetry`,
    /// or `scenario.events[3]` for a telemetry event).
    pub(crate) fn check(&self, c: &mut Checks, prefix: &str) {
        let t = self;
        if let Some(latency) = t.latency_s {
            c.number(
                &format!("{prefix}.latency_s"),
                latency,
                Range::closed(0.0, 60.0),
                " s",
                " (mud pulse ~3, wired drill pipe sub-second)",
            );
        }
        c.number(
            &format!("{prefix}.sample_interval_s"),
            t.sample_interval_s,
            Range::closed(1e-3, 60.0),
            " s",
            "",
        );
        c.number(
            &format!("{prefix}.bit_rate_bps"),
            t.bit_rate_bps,
            Range::closed(0.5, 20.0),
            " bit/s",
            " (mud pulse runs 1-12 bit/s)",
        );
        c.count(&format!("{prefix}.sync_bits"), t.sync_bits, 1000);
        c.count(&format!("{prefix}.filler_bits"), t.filler_bits, 10_000);
        c.count(&format!("{prefix}.wob_bits"), t.wob_bits, 32);
        c.number(
            &format!("{prefix}.wob_range_kn"),
            t.wob_range_kn,
            Range::new(Bound::Excl(0.0), Bound::Incl(10_000.0)),
            " kN",
            "",
        );
        c.count(&format!("{prefix}.rms_bits"), t.rms_bits, 32);
        c.number(
            &format!("{prefix}.rms_range_g"),
            t.rms_range_g,
            Range::new(Bound::Excl(0.0), Bound::Incl(100.0)),
            " g",
            "",
        );
        if t.frame_bits() == 0 {
            c.fail(
                format!("{prefix}.sync_bits"),
                "0",
                "must be > 0 when wob_bits, rms_bits and filler_bits are all 0 \
             (a mud-pulse frame needs at least one bit)",
            );
        }
        if let Some(stale) = t.stale_after_s {
            c.number(
                &format!("{prefix}.stale_after_s"),
                stale,
                Range::new(Bound::Excl(0.0), Bound::Incl(3600.0)),
                " s",
                " (or omit it: 3 frame periods for mud_pulse, 1 s otherwise)",
            );
        }
        c.number(
            &format!("{prefix}.wob_average_s"),
            t.wob_average_s,
            Range::closed(0.0, 60.0),
            " s",
            " (0 sends the instantaneous WOB)",
        );
    }
}

/// Returns `td_md_m` when it passed its own checks.
fn check_profile(c: &mut Checks, p: &Profile) -> Option<f64> {
    const KICKOFF: &str = "well.profile.kickoff_md_m";
    const LANDING: &str = "well.profile.landing_md_m";
    const BUILD: &str = "well.profile.build_rate_deg_per_30m";
    const TD: &str = "well.profile.td_md_m";
    let (k, l, td, b) = (
        p.kickoff_md_m,
        p.landing_md_m,
        p.td_md_m,
        p.build_rate_deg_per_30m,
    );
    let k_ok = c.number(KICKOFF, k, Range::at_least(0.0), " m MD", "");
    let l_ok = c.number(LANDING, l, Range::ANY, " m MD", "");
    let order_ok = k_ok && l_ok && k < l;
    if k_ok && l_ok && !order_ok {
        c.fail(
            KICKOFF,
            shown(k),
            format!(
                "must be less than {LANDING} = {} (kickoff must be above landing)",
                shown(l)
            ),
        );
    }
    if c.number(BUILD, b, Range::above(0.0), " deg/30 m", "") && order_ok {
        let inclination = b * (l - k) / 30.0;
        if inclination > 180.0 {
            c.fail(
                BUILD,
                shown(b),
                format!(
                    "must be at most {} deg/30 m for this kickoff and landing: it builds {:.1} deg, \
                     more than 180",
                    shown(180.0 * 30.0 / (l - k)),
                    inclination
                ),
            );
        }
    }
    let mut td_ok = c.number(TD, td, Range::above(0.0), " m MD", "");
    if td_ok && l_ok && td < l {
        td_ok = false;
        c.fail(
            TD,
            shown(td),
            format!(
                "must be at least {LANDING} = {} (TD above landing)",
                shown(l)
            ),
        );
    }
    c.number(
        "well.profile.azimuth_deg",
        p.azimuth_deg,
        Range::new(Bound::Incl(0.0), Bound::Excl(360.0)),
        " deg",
        "",
    );
    td_ok.then_some(td)
}

/// How closely the section lengths must add up to TD when all are given, m:
/// enough for decimal round-off in the file, far below any mesh step.
const LENGTH_TOLERANCE_M: f64 = 1e-6;
const MUD_DENSITY: Range = Range::new(Bound::Incl(0.0), Bound::Excl(3000.0));
const SECTION_DENSITY: Range = Range::open(0.0, 25000.0);
/// Wide enough for aluminium to exotic composites, narrow enough to catch a
/// modulus written in GPa or MPa.
const YOUNGS_MODULUS: Range = Range::closed(1e9, 1e12);
const OD: Range = Range::new(Bound::Excl(0.0), Bound::Incl(1.0));
