//! The rules of the scenario docs: numbers in range, triggers in order and
//! within the run and the well, fault keys matching their sensor.

use super::{
    Action, ControllerLaw, DriveLimitKeys, FaultKind, Scenario, Sensor, SensorFault, SensorUnit,
    Trigger, DRILLING_ALLOWANCE_M, MAX_DURATION_S,
};
use crate::checks::{shown, Bound, Checks, Range};
use crate::config::ConfigError;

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

fn check_actuator_limits(c: &mut Checks, p: &str, l: &DriveLimitKeys) {
    if *l == DriveLimitKeys::default() {
        c.fail(
            p,
            "(kind = \"actuator_limits\" with no limit)",
            "must give at least one of max_amplitude_kn, min_frequency_hz, max_frequency_hz, \
             amplitude_rate_kn_per_s, frequency_rate_hz_per_s",
        );
    }
    crate::vibrator::check_drive(c, p, l);
}
