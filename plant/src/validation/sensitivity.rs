//! Check 11: Sensitivity to the two parameters the paper does not give: the fluid
//! drag c and the Dahl pre-sliding displacement (which sets the tangential
//! stiffness K = mu_d F_n / delta). Info entries.

use surfvib_shared::config::Config;

use super::probe::probe;
use super::{
    kn, model_of, num, paper_config, spec_of, Entry, Quality, Verdict, SECTION_SENSITIVITY,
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
                "every row: paper case (Dahl, 60 kN nominal), {} s, statistics after {} s",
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
