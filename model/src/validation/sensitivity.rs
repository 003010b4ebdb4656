//! Check 11: Sensitivity to the parameters the paper does not give: the fluid
//! drag c, the pre-sliding displacement (which sets the tangential stiffness
//! K = mu_d F_n / delta) and the default law's own parameters (its
//! pre-sliding displacement over the proxies' 5-100 um, breakaway_ratio and
//! contact_damping_ratio). Info entries.

use surfvib_shared::config::Config;

use super::probe::probe;
use super::{
    friction_name, kn, model_of, num, paper_config, spec_of, Entry, Quality, Verdict,
    SECTION_SENSITIVITY,
};

/// Fluid drag values, N s/m^2.
pub const DRAGS: [f64; 5] = [0.0, 2.0, 5.0, 10.0, 20.0];

/// Pre-sliding displacements, m.
pub const PRESLIDING: [f64; 5] = [1e-4, 3e-4, 1e-3, 3e-3, 1e-2];

fn times(q: Quality) -> (f64, f64) {
    (q.pick(30.0, 8.0), q.pick(10.0, 3.0))
}

/// The two operating points: no vibration and 20 kN at 10 Hz, 60 kN nominal.
const POINTS: [(f64, &str); 2] = [(0.0, "no vibration"), (20.0, "20 kN @ 10 Hz")];

/// The default law's table adds 5 kN, where the wave dies in the build.
const LAW_POINTS: [(f64, &str); 3] = [
    (0.0, "no vibration"),
    (5.0, "5 kN @ 10 Hz"),
    (20.0, "20 kN @ 10 Hz"),
];

/// The default law's pre-sliding displacements, m: the proxies' range
/// (field notes, "Contact compliance").
pub const LAW_PRESLIDING: [f64; 5] = [5e-6, 1e-5, 2e-5, 5e-5, 1e-4];

/// Breakaway ratios (1 = the spring-slider) and contact damping ratios.
pub const BREAKAWAY: [f64; 3] = [0.5, 0.8, 1.0];
pub const CONTACT_DAMPING: [f64; 3] = [0.0, 0.5, 1.0];

fn row(param: String, point: &str, cfg: &Config, q: Quality, with_note: bool) -> Entry {
    let spec = spec_of(cfg);
    let mut m = model_of(&spec);
    let (duration, settle) = times(q);
    let p = probe(&mut m, duration, settle, spec.friction.v_critical);
    let rms_max_g = m
        .sensors()
        .peak_window_rms()
        .iter()
        .copied()
        .fold(0.0, f64::max)
        / surfvib_shared::units::STANDARD_GRAVITY;
    Entry::new(
        SECTION_SENSITIVITY,
        format!("{param}, {point}"),
        "",
        format!(
            "mean WOB: {} | WOB std: {:.2} kN | rms max: {:.3} g | mean wall friction: {}",
            kn(p.wob_mean),
            p.wob_std / 1e3,
            rms_max_g,
            kn(p.friction_mean)
        ),
        Verdict::Info,
        if with_note {
            format!(
                "every row: paper case ({} unless the row names another, 60 kN nominal), {} s, \
                 statistics after {} s; rms max: the largest 1 s RMS acceleration anywhere on the \
                 string",
                friction_name(paper_config().friction.model),
                num(duration),
                num(settle)
            )
        } else {
            String::new()
        },
    )
}

/// Mean WOB and its std, rms max for drag c in [`DRAGS`].
pub fn drag(q: Quality) -> Vec<Entry> {
    let mut out = Vec::new();
    for (amp, point) in POINTS {
        for c in DRAGS {
            let mut cfg = paper_config();
            cfg.fluid.drag_n_s_per_m2 = c;
            cfg.operation.amplitude_kn = amp;
            cfg.operation.frequency_hz = 10.0;
            let first = out.is_empty();
            out.push(row(
                format!("c = {} N s/m^2", num(c)),
                point,
                &cfg,
                q,
                first,
            ));
        }
    }
    out
}

/// The same for the pre-sliding displacement in [`PRESLIDING`].
pub fn presliding(q: Quality) -> Vec<Entry> {
    let mut out = Vec::new();
    for (amp, point) in POINTS {
        for d in PRESLIDING {
            let mut cfg = paper_config();
            cfg.friction.presliding_m = d;
            cfg.operation.amplitude_kn = amp;
            cfg.operation.frequency_hz = 10.0;
            let first = out.is_empty();
            out.push(row(
                format!("pre-sliding {} mm", num(d * 1e3)),
                point,
                &cfg,
                q,
                first,
            ));
        }
    }
    out
}

/// The default law's parameters, one at a time from the default config:
/// pre-sliding displacement in [`LAW_PRESLIDING`], breakaway_ratio in
/// [`BREAKAWAY`], contact_damping_ratio in [`CONTACT_DAMPING`], at no
/// vibration, 5 and 20 kN at 10 Hz.
pub fn default_law(q: Quality) -> Vec<Entry> {
    let base = paper_config();
    let law = friction_name(base.friction.model);
    let mut variants: Vec<(String, Config)> = Vec::new();
    for d in LAW_PRESLIDING {
        let mut cfg = base.clone();
        cfg.friction.presliding_m = d;
        variants.push((format!("{law}: pre-sliding {} um", num(d * 1e6)), cfg));
    }
    for b in BREAKAWAY {
        let mut cfg = base.clone();
        cfg.friction.breakaway_ratio = b;
        variants.push((format!("{law}: breakaway_ratio {}", num(b)), cfg));
    }
    for z in CONTACT_DAMPING {
        let mut cfg = base.clone();
        cfg.friction.contact_damping_ratio = z;
        variants.push((format!("{law}: contact_damping_ratio {}", num(z)), cfg));
    }
    let mut out = Vec::new();
    for (param, cfg) in &variants {
        for (amp, point) in LAW_POINTS {
            let mut c = cfg.clone();
            c.operation.amplitude_kn = amp;
            c.operation.frequency_hz = 10.0;
            out.push(row(param.clone(), point, &c, q, false));
        }
    }
    out
}
