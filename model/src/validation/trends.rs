//! The paper's trends (sections 3.1-3.2): stick-slip against nominal WOB, the
//! effect of 20 kN at 10 Hz, lateral length and friction coefficients. Each
//! entry is Agrees or Departs; the notes give the numbers that explain a
//! departure.

use surfvib_shared::config::{Config, FrictionModel};

use super::probe::{probe, Probe, STUCK_SPEED};
use super::{
    friction_name, kn, model_of, num, paper_config, pct, spec_of, Entry, Quality, Verdict,
    SECTION_FRICTION, SECTION_LATERAL, SECTION_STICK_SLIP, SECTION_VIBRATION,
};
use crate::grid::Grid;
use crate::statics::slack_off;

/// WOB fluctuates "severely" when its std exceeds this fraction of nominal.
const SEVERE: f64 = 0.05;

/// A trend run: duration and settle time.
fn times(q: Quality) -> (f64, f64) {
    (q.pick(120.0, 20.0), q.pick(30.0, 5.0))
}

/// Dahl's pre-sliding displacement in the trend rows, m: the old default
/// (1 mm). At it Dahl shows the drift artefact these rows were written
/// about; the default law runs at the config's 20 um.
pub const DAHL_PRESLIDING: f64 = 1e-3;

/// What a note says about the law's set-up ("" unless it departs from the
/// config).
fn setup_text(model: FrictionModel) -> String {
    if model == FrictionModel::Dahl {
        format!(
            "; Dahl at pre-sliding {} mm (the old default, where it shows its drift artefact), \
             not the config's value",
            num(DAHL_PRESLIDING * 1e3)
        )
    } else {
        String::new()
    }
}

/// The paper config with a friction law, nominal WOB and excitation.
fn config(model: FrictionModel, nominal_kn: f64, amplitude_kn: f64) -> Config {
    let mut cfg = paper_config();
    cfg.friction.model = model;
    if model == FrictionModel::Dahl {
        cfg.friction.presliding_m = DAHL_PRESLIDING;
    }
    cfg.operation.nominal_wob_kn = nominal_kn;
    cfg.operation.amplitude_kn = amplitude_kn;
    cfg.operation.frequency_hz = 10.0;
    cfg
}

/// A probed run and the static/dynamic friction totals of its well.
struct Run {
    p: Probe,
    nominal: f64,
    static_total: f64,
    dynamic_total: f64,
    hook: f64,
    v_cri: f64,
}

fn run(cfg: &Config, q: Quality) -> Run {
    let spec = spec_of(cfg);
    let (duration, settle) = times(q);
    let mut m = model_of(&spec);
    let grid = Grid::new(&spec);
    let fr = &spec.friction;
    let mode = fr.normal_force;
    let st = slack_off(&grid, mode, fr.mu_static, spec.nominal_wob);
    let dy = slack_off(&grid, mode, fr.mu_dynamic, spec.nominal_wob);
    let p = probe(&mut m, duration, settle, fr.v_critical);
    Run {
        p,
        nominal: spec.nominal_wob,
        static_total: st.friction_total,
        dynamic_total: dy.friction_total,
        hook: st.hook_load,
        v_cri: fr.v_critical,
    }
}

fn period_text(p: &Probe) -> String {
    match p.fluctuation_period {
        Some(t) => format!("{t:.1} s"),
        None => "none".into(),
    }
}

/// "mean 60.0 kN, std 0.05 kN, 59.9..60.1 kN, period none"
fn wob_text(p: &Probe) -> String {
    format!(
        "mean {}, std {:.2} kN, {:.1}..{:.1} kN, period {}",
        kn(p.wob_mean),
        p.wob_std / 1e3,
        p.wob_min / 1e3,
        p.wob_max / 1e3,
        period_text(p)
    )
}

fn fluctuates(r: &Run) -> bool {
    r.p.wob_std > SEVERE * r.nominal && r.p.fluctuation_period.is_some()
}

/// The motion figures every note builds on.
fn motion(r: &Run) -> String {
    format!(
        "max node speed {:.1} mm/s (v_cri {} mm/s), contact samples at |v| >= v_cri {:.2}%, \
         stuck (|v| < {} mm/s) {:.1}%, moving uphole {:.1}%; mean ROP {:.2} mm/s; mean wall \
         friction {} (static total {}, dynamic {})",
        r.p.max_speed * 1e3,
        num(r.v_cri * 1e3),
        100.0 * r.p.fast_fraction,
        num(STUCK_SPEED * 1e3),
        100.0 * r.p.stuck_fraction,
        100.0 * r.p.reversed_fraction,
        r.p.rop_mean * 1e3,
        kn(r.p.friction_mean),
        kn(r.static_total),
        kn(r.dynamic_total)
    )
}

/// Why a run does or does not stick and slip, from its numbers.
fn mechanism(model: FrictionModel, r: &Run) -> String {
    let m = motion(r);
    let transfer = format!(
        "mean WOB {} = nominal {} {:+.1} kN",
        kn(r.p.wob_mean),
        kn(r.nominal),
        (r.p.wob_mean - r.nominal) / 1e3
    );
    match model {
        FrictionModel::Elastoplastic | FrictionModel::Paper if r.p.max_speed < r.v_cri => format!(
            "{m}. After the settle time no node moves faster than v_cri, so friction stays at its \
             static limit mu_s N wherever the string moves: the string creeps at the drilling \
             speed ({transfer}); stick-slip needs slips faster than v_cri and none is"
        ),
        FrictionModel::Elastoplastic | FrictionModel::Paper => format!(
            "{m}; {transfer}. Nodes do exceed v_cri, where the limit drops from mu_s N to mu_d N \
             (the static/dynamic jump that makes stick-slip)"
        ),
        FrictionModel::Dahl if r.p.max_speed < r.v_cri => format!(
            "{m}. After the settle time no node moves faster than v_cri, so the Dahl law never \
             switches to mu_d: the string creeps at the drilling speed with friction at its static \
             level, the level eq. (12) set the hook load for ({transfer}). The static/dynamic \
             switch can only make stick-slip if slips exceed v_cri; none does"
        ),
        FrictionModel::Dahl => format!(
            "{m}; {transfer}. Nodes do exceed v_cri, where Dahl uses mu_d (the static/dynamic jump)"
        ),
        FrictionModel::Lugre if fluctuates(r) => format!(
            "{m}; {transfer}. LuGre's Stribeck curve weakens friction with speed: a slip lowers \
             friction and feeds itself, the bit then drills off until the static level holds the \
             string again (period {})",
            period_text(&r.p)
        ),
        FrictionModel::Lugre => format!(
            "{m}; {transfer}. No repeating cycle within the {:.0} s statistics window",
            r.p.window
        ),
        FrictionModel::Coulomb if r.p.stuck_fraction < 0.01 => format!(
            "{m}; {transfer}. The string slides continuously faster than the Karnopp window, so \
             friction is dynamic everywhere: WOB settles near nominal + (static - dynamic) = {} \
             without sticking, hence no stick-slip",
            kn(r.nominal + r.static_total - r.dynamic_total)
        ),
        FrictionModel::Coulomb => format!(
            "{m}; {transfer}. Nodes stick inside the Karnopp window part of the time; the \
             static/dynamic jump is what can make stick-slip"
        ),
    }
}

/// The bit advance per stick-slip cycle over the WOB range (mm per kN) for
/// runs with a period, and whether it is about the same for all of them.
fn drill_off(labels: &[String], runs: &[&Run]) -> Option<(String, bool)> {
    let per: Vec<(f64, f64)> = runs
        .iter()
        .map(|r| {
            r.p.fluctuation_period
                .map(|p| (p * r.p.rop_mean * 1e3, (r.p.wob_max - r.p.wob_min) / 1e3))
        })
        .collect::<Option<_>>()?;
    let text = labels
        .iter()
        .zip(&per)
        .map(|(l, (d, w))| format!("{d:.0} mm / {w:.1} kN = {:.2} mm/kN at {l}", d / w))
        .collect::<Vec<_>>()
        .join(", ");
    let c: Vec<f64> = per.iter().map(|(d, w)| d / w).collect();
    let lo = c.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = c.iter().copied().fold(0.0, f64::max);
    Some((
        format!("Bit advance per cycle (period x mean ROP) over the WOB range: {text}"),
        hi < 1.25 * lo,
    ))
}

/// Check 6: WOB fluctuation at 60 vs 100 kN nominal, no vibration, one friction law.
pub fn stick_slip(model: FrictionModel, q: Quality) -> Vec<Entry> {
    let name = friction_name(model);
    let r60 = run(&config(model, 60.0, 0.0), q);
    let r100 = run(&config(model, 100.0, 0.0), q);
    let (duration, settle) = times(q);
    let window = format!(
        "{} s, statistics after {} s; std > {}% of nominal with a repeating cycle counts as \
         severe{}",
        num(duration),
        num(settle),
        num(SEVERE * 100.0),
        setup_text(model)
    );
    let mut out = vec![Entry::new(
        SECTION_STICK_SLIP,
        format!("{name}: WOB at 60 kN nominal, no vibration"),
        "\"the WOB fluctuates severely under a lower WOB, and the drill-string cannot move \
         continuously under 60 kN WOB\"",
        wob_text(&r60.p),
        Verdict::trend(fluctuates(&r60)),
        format!("{window}. {}", mechanism(model, &r60)),
    )];
    let (s60, s100) = (r60.p.wob_std, r100.p.wob_std);
    let freq_down = match (r60.p.fluctuation_period, r100.p.fluctuation_period) {
        (Some(a), Some(b)) => b > a,
        _ => false,
    };
    let agrees = fluctuates(&r60) && s100 < s60 && freq_down;
    let mut note = format!("100 kN: {}. {}", wob_text(&r100.p), mechanism(model, &r100));
    let labels = ["60 kN".to_string(), "100 kN".to_string()];
    if let Some((text, same)) = drill_off(&labels, &[&r60, &r100]) {
        note.push_str(&format!(". {text}"));
        if same && r100.p.rop_mean > r60.p.rop_mean {
            note.push_str(
                ": about the same, so a cycle lasts as long as the bit takes to drill off the WOB \
                 range at the mean ROP, and the higher ROP at 100 kN shortens it",
            );
        }
    }
    out.push(Entry::new(
        SECTION_STICK_SLIP,
        format!("{name}: fluctuation 60 -> 100 kN nominal"),
        "\"The amplitude and frequency of real WOB fluctuation decrease with the increase in the \
         nominal WOB\"",
        format!(
            "std {:.2} -> {:.2} kN, period {} -> {}",
            s60 / 1e3,
            s100 / 1e3,
            period_text(&r60.p),
            period_text(&r100.p)
        ),
        Verdict::trend(agrees),
        note,
    ));
    out.push(Entry::new(
        SECTION_STICK_SLIP,
        format!("{name}: real WOB 60 -> 100 kN nominal"),
        "\"the real WOB transmitted to the bit increases with the increase in the nominal WOB\"",
        format!(
            "mean {} -> {}; ROP {:.2} -> {:.2} m/h",
            kn(r60.p.wob_mean),
            kn(r100.p.wob_mean),
            r60.p.rop_mean * 3600.0,
            r100.p.rop_mean * 3600.0
        ),
        Verdict::trend(r100.p.wob_mean > r60.p.wob_mean),
        "",
    ));
    out
}

/// Check 7: 20 kN at 10 Hz against no vibration, 60 kN nominal, one friction law.
pub fn vibration(model: FrictionModel, q: Quality) -> Vec<Entry> {
    let name = friction_name(model);
    let none = run(&config(model, 60.0, 0.0), q);
    let vib = run(&config(model, 60.0, 20.0), q);
    let (duration, settle) = times(q);
    let window = format!(
        "{} s, statistics after {} s{}",
        num(duration),
        num(settle),
        setup_text(model)
    );
    let mut out = Vec::new();
    let rise = vib.p.wob_mean - none.p.wob_mean;
    out.push(Entry::new(
        SECTION_VIBRATION,
        format!("{name}: mean WOB with 20 kN at 10 Hz"),
        "\"the real WOB and ROP improve significantly after applying vibration at the surface\"",
        format!(
            "{} -> {} ({:+.0}%); ROP {:.2} -> {:.2} m/h",
            kn(none.p.wob_mean),
            kn(vib.p.wob_mean),
            pct(vib.p.wob_mean, none.p.wob_mean),
            none.p.rop_mean * 3600.0,
            vib.p.rop_mean * 3600.0
        ),
        Verdict::trend(rise > 0.01 * none.p.wob_mean),
        format!("{window}. With vibration: {}", motion(&vib)),
    ));
    out.push(Entry::new(
        SECTION_VIBRATION,
        format!("{name}: WOB smoothness with 20 kN at 10 Hz"),
        "\"the WOB curve becomes smoother\"",
        format!(
            "std {:.2} -> {:.2} kN; std of 1 s means {:.2} -> {:.2} kN",
            none.p.wob_std / 1e3,
            vib.p.wob_std / 1e3,
            none.p.wob_slow_std / 1e3,
            vib.p.wob_slow_std / 1e3
        ),
        Verdict::trend(vib.p.wob_std < none.p.wob_std),
        {
            let mut n = format!(
                "the verdict uses the std of WOB; the std of 1 s means removes the 10 Hz ripple \
                 the exciter itself puts on WOB. Without vibration: {}",
                wob_text(&none.p)
            );
            if vib.p.wob_std >= none.p.wob_std && !fluctuates(&none) {
                n.push_str(
                    ". Without vibration the WOB is already steady (no stick-slip), so there is \
                     nothing to smooth",
                );
                if vib.p.wob_slow_std < 0.5 * vib.p.wob_std {
                    n.push_str(
                        "; with vibration the std is the ripple at the excitation frequency \
                         (the 1 s means hardly vary)",
                    );
                }
            }
            n
        },
    ));
    // The paper bounds the release by static - dynamic friction.
    let released = none.p.friction_mean - vib.p.friction_mean;
    let bound = none.static_total - none.dynamic_total;
    let mut note = format!(
        "with vibration {:.1}% of contact samples move uphole, {:.2}% faster than v_cri",
        100.0 * vib.p.reversed_fraction,
        100.0 * vib.p.fast_fraction
    );
    if vib.p.friction_mean < vib.dynamic_total {
        note.push_str(&format!(
            ". The mean wall friction {} is below the dynamic total {}: as |F| <= mu F_n at every \
             node, that is only possible when friction points downhole part of the time, i.e. when \
             the sliding direction reverses; the static-to-dynamic switch alone releases at most {}",
            kn(vib.p.friction_mean),
            kn(vib.dynamic_total),
            kn(bound)
        ));
    }
    if !matches!(model, FrictionModel::Coulomb | FrictionModel::Paper) {
        note.push_str(
            ". In the compliant laws friction follows a reversal over the pre-sliding \
             displacement; section 11 shows the release against it (the default law)",
        );
    }
    out.push(Entry::new(
        SECTION_VIBRATION,
        format!("{name}: friction released by 20 kN at 10 Hz"),
        format!(
            "at most static - dynamic = {} (\"the maximal friction released by vibration equals \
             29 kN\")",
            kn(bound)
        ),
        format!(
            "mean wall friction {} -> {}: released {}; mean WOB {:+.1} kN",
            kn(none.p.friction_mean),
            kn(vib.p.friction_mean),
            kn(released),
            rise / 1e3
        ),
        Verdict::trend(released <= 1.05 * bound),
        note,
    ));
    out
}

/// Strictly decreasing (with a relative margin).
fn decreasing(xs: &[f64], margin: f64) -> bool {
    xs.windows(2).all(|w| w[1] < w[0] * (1.0 - margin))
}

fn increasing(xs: &[f64], margin: f64) -> bool {
    xs.windows(2).all(|w| w[1] > w[0] * (1.0 + margin))
}

/// The shared layout of sections 8 and 9: three wells or frictions at 100 kN.
fn transfer_entries(
    section: &'static str,
    model: FrictionModel,
    what: &str,
    labels: &[String],
    runs: &[Run],
    words_transfer: &str,
    words_fluct: &str,
) -> Vec<Entry> {
    let name = friction_name(model);
    let ratio: Vec<f64> = runs.iter().map(|r| r.p.wob_mean / r.nominal).collect();
    let std: Vec<f64> = runs.iter().map(|r| r.p.wob_std).collect();
    let periods: Vec<Option<f64>> = runs.iter().map(|r| r.p.fluctuation_period).collect();
    let list = |f: &dyn Fn(usize) -> String| {
        (0..runs.len())
            .map(|i| format!("{}: {}", labels[i], f(i)))
            .collect::<Vec<_>>()
            .join(", ")
    };
    let mut detail = (0..runs.len())
        .map(|i| {
            let r = &runs[i];
            format!(
                "{}: {}; hook load {}; mean ROP {:.2} mm/s; max node speed {:.1} mm/s, stuck {:.1}%",
                labels[i],
                wob_text(&r.p),
                kn(r.hook),
                r.p.rop_mean * 1e3,
                r.p.max_speed * 1e3,
                100.0 * r.p.stuck_fraction
            )
        })
        .collect::<Vec<_>>()
        .join("; ");
    let refs: Vec<&Run> = runs.iter().collect();
    if let Some((text, same)) = drill_off(labels, &refs) {
        detail.push_str(&format!(". {text}"));
        let rop: Vec<f64> = runs.iter().map(|r| r.p.rop_mean).collect();
        let shorter = periods.windows(2).all(|w| w[1] < w[0]);
        if same && shorter && increasing(&rop, 0.0) {
            detail.push_str(
                ": about the same, so a cycle lasts as long as the bit takes to drill off the \
                 WOB range at the mean ROP, and the rising ROP shortens it",
            );
        }
    } else if !runs.iter().all(fluctuates) {
        detail.push_str(
            ". Not every run has a repeating stick-slip cycle (section 6 gives the mechanism)",
        );
    }
    let sliding = (0..runs.len())
        .map(|i| {
            let r = &runs[i];
            format!(
                "{}: mean WOB {} vs nominal + (static - dynamic) = {}, mean wall friction {} \
                 (static {}, dynamic {}), max node speed {:.1} mm/s",
                labels[i],
                kn(r.p.wob_mean),
                kn(r.nominal + r.static_total - r.dynamic_total),
                kn(r.p.friction_mean),
                kn(r.static_total),
                kn(r.dynamic_total),
                r.p.max_speed * 1e3
            )
        })
        .collect::<Vec<_>>()
        .join("; ");
    let why = if runs.iter().all(|r| r.p.max_speed < r.v_cri) && model == FrictionModel::Dahl {
        "After the settle time no node exceeds v_cri, so Dahl friction stays at the static level \
         that eq. (12) sets the hook load for, and WOB stays at nominal whatever the well"
            .to_string()
    } else if ratio.windows(2).all(|w| w[1] > w[0]) {
        "The hook load of eq. (12) is set for static friction; once the string slides, friction \
         falls towards the dynamic level and WOB rises towards nominal + (static - dynamic), a \
         difference that grows with the friction total, so transfer (mean WOB / nominal) rises"
            .to_string()
    } else {
        String::new()
    };
    let transfer_note = if why.is_empty() {
        format!("{sliding}{}", setup_text(model))
    } else {
        format!("{sliding}{}. {why}", setup_text(model))
    };
    let period_up = periods.iter().all(Option::is_some)
        && periods
            .windows(2)
            .all(|w| w[1].unwrap_or(0.0) > w[0].unwrap_or(0.0));
    vec![
        Entry::new(
            section,
            format!("{name}: load transfer vs {what}"),
            words_transfer,
            format!(
                "mean WOB / nominal {}",
                list(&|i| format!("{:.3}", ratio[i]))
            ),
            Verdict::trend(decreasing(&ratio, 0.001)),
            transfer_note,
        ),
        Entry::new(
            section,
            format!("{name}: WOB fluctuation vs {what}"),
            words_fluct,
            format!(
                "std {}; period {}",
                list(&|i| format!("{:.2} kN", std[i] / 1e3)),
                list(&|i| period_text(&runs[i].p))
            ),
            Verdict::trend(increasing(&std, 0.0) && runs.iter().all(fluctuates) && period_up),
            detail,
        ),
    ]
}

/// Check 8: Longer laterals at 100 kN nominal: TD 4200, 5200, 6200 m.
pub fn lateral_length(model: FrictionModel, q: Quality) -> Vec<Entry> {
    let tds = [4200.0, 5200.0, 6200.0];
    let runs: Vec<Run> = tds
        .iter()
        .map(|&td| {
            let mut cfg = config(model, 100.0, 0.0);
            if let Some(p) = cfg.well.profile.as_mut() {
                p.td_md_m = td;
            }
            run(&cfg, q)
        })
        .collect();
    let labels: Vec<String> = tds.iter().map(|td| format!("TD {td:.0} m")).collect();
    transfer_entries(
        SECTION_LATERAL,
        model,
        "lateral length",
        &labels,
        &runs,
        "\"the load transfer efficiency decreases in a well with a longer horizontal section\"",
        "\"the amplitude of the downhole WOB fluctuation increases and the frequency decreases \
         with the increase in the horizontal section length\" (Fig. 4, 100 kN)",
    )
}

/// Check 9: Higher friction at 100 kN nominal: mu_s/mu_d 0.3/0.25, 0.4/0.333, 0.5/0.417.
pub fn friction_coefficients(model: FrictionModel, q: Quality) -> Vec<Entry> {
    let mus = [(0.3, 0.25), (0.4, 0.333), (0.5, 0.417)];
    let runs: Vec<Run> = mus
        .iter()
        .map(|&(s, d)| {
            let mut cfg = config(model, 100.0, 0.0);
            cfg.friction.mu_static = s;
            cfg.friction.mu_dynamic = d;
            run(&cfg, q)
        })
        .collect();
    let labels: Vec<String> = mus
        .iter()
        .map(|&(s, d)| format!("mu {}/{}", num(s), num(d)))
        .collect();
    transfer_entries(
        SECTION_FRICTION,
        model,
        "friction coefficients",
        &labels,
        &runs,
        "\"the load transfer efficiency decreases in a well with ... higher friction coefficients\"",
        "\"the amplitude of the downhole WOB fluctuation increases and the frequency decreases \
         with the increase in the ... friction coefficients\" (Fig. 5, 100 kN)",
    )
}
