//! The hard checks: the paper's friction totals, the axial wave speed, the
//! fixed-free natural frequencies, the discrete energy invariant and
//! convergence in dx and dt. Each is Pass or Fail.

use surfvib_shared::config::{Excitation, NormalForce, VibratorModel};

use super::{
    frictionless, kn, kn2, model_of, num, paper_config, pct, run_offline, spec_of,
    vertical_spec_of, Entry, Quality, Verdict, SECTION_CONVERGENCE, SECTION_ENERGY, SECTION_MODES,
    SECTION_TOTALS, SECTION_WAVE,
};
use crate::grid::Grid;
use crate::solver::TICK;
use crate::statics::slack_off;
use crate::{Model, DEFAULT_COURANT};

/// The paper's totals, kN (section 3.1).
const PAPER_STATIC_KN: f64 = 173.0;
const PAPER_DYNAMIC_KN: f64 = 144.0;
/// Tolerances.
const TOTALS_TOL: f64 = 0.02;
const WAVE_TOL: f64 = 0.01;
const MODE_TOL: f64 = 0.01;
const ENERGY_TOL: f64 = 1e-3;
const CONVERGENCE_TOL: f64 = 0.01;
/// The paper's time step, s.
pub const PAPER_TAU: f64 = 5e-5;

/// Check 1: The paper's static and dynamic friction totals (gravity normal force),
/// and the full eq. (10) totals and hook loads for reference.
pub fn paper_totals(_q: Quality) -> Vec<Entry> {
    let cfg = paper_config();
    let spec = spec_of(&cfg);
    let grid = Grid::new(&spec);
    let (mu_s, mu_d) = (spec.friction.mu_static, spec.friction.mu_dynamic);
    let s = SECTION_TOTALS;
    let mut out = Vec::new();
    let stat = slack_off(&grid, NormalForce::Gravity, mu_s, 60e3);
    let dynm = slack_off(&grid, NormalForce::Gravity, mu_d, 60e3);
    let w = grid.buoyant_weight(&spec);
    let basis = format!(
        "slack_off at 60 kN nominal, normal force w sin(alpha) with w = {:.1} N/m (mud {} kg/m3); \
         the gravity-only totals do not depend on WOB",
        w / spec.length(),
        num(spec.mud_density)
    );
    for (label, total, paper, mu) in [
        (
            "total static friction",
            stat.friction_total,
            PAPER_STATIC_KN,
            mu_s,
        ),
        (
            "total dynamic friction",
            dynm.friction_total,
            PAPER_DYNAMIC_KN,
            mu_d,
        ),
    ] {
        let rel = pct(total / 1e3, paper);
        out.push(Entry::new(
            s,
            format!("{label}, gravity normal force, mu = {}", num(mu)),
            format!(
                "{paper:.0} kN within {:.0}% (paper, section 3.1)",
                TOTALS_TOL * 100.0
            ),
            format!("{} ({rel:+.2}%)", kn(total)),
            Verdict::hard(rel.abs() <= TOTALS_TOL * 100.0),
            basis.clone(),
        ));
    }
    out.push(Entry::new(
        s,
        "releasable friction (static - dynamic), gravity normal force",
        "29 kN (\"the maximal friction released by vibration equals 29 kN\")",
        kn(stat.friction_total - dynm.friction_total),
        Verdict::Info,
        "",
    ));
    out.push(Entry::new(
        s,
        "buoyant weight and its axial part G_t",
        "223.1 N/m (field notes: reproduces the paper's totals)",
        format!(
            "{:.1} N/m, {} in all; G_t = {}",
            w / spec.length(),
            kn(w),
            kn(grid.axial_weight_total())
        ),
        Verdict::Info,
        "",
    ));
    for wob in [60e3, 100e3] {
        let st = slack_off(&grid, NormalForce::Gravity, mu_s, wob);
        out.push(Entry::new(
            s,
            format!(
                "hook load of eq. (12), gravity normal force, {} nominal",
                kn(wob)
            ),
            "G_t - WOB - F_fs",
            kn(st.hook_load),
            Verdict::Info,
            "",
        ));
    }
    for wob in [60e3, 100e3] {
        let st = slack_off(&grid, NormalForce::Full, mu_s, wob);
        let dy = slack_off(&grid, NormalForce::Full, mu_d, wob);
        out.push(Entry::new(
            s,
            format!("full eq. (10) normal force, {} nominal", kn(wob)),
            "depends on WOB (tension x curvature term)",
            format!(
                "static {}, dynamic {}, hook load {}",
                kn(st.friction_total),
                kn(dy.friction_total),
                kn(st.hook_load)
            ),
            Verdict::Info,
            "slack_off with N = |T kappa + w g_perp| per cell; compression in the build presses \
             the pipe onto the low side",
        ));
    }
    out
}

/// Arrival time, the closed form L / c, the time step and its Courant number.
type Arrival = (f64, f64, f64, f64);

/// The time a 10 kN compressive step entering at the top takes to double at
/// the fixed bit, and the run's time step and Courant number.
fn wave_arrival(dx: f64, dt: Option<f64>) -> Arrival {
    let mut cfg = paper_config();
    cfg.operation.nominal_wob_kn = 60.0;
    cfg.numerics.dx_m = dx;
    let mut spec = vertical_spec_of(&cfg);
    frictionless(&mut spec);
    spec.nominal_wob = 60e3;
    spec.dt = dt;
    let expected = spec.length() / spec.sections[0].wave_speed();
    let mut m = model_of(&spec);
    m.set_nominal_wob(70e3);
    let (mut t_prev, mut w_prev) = (0.0, m.outputs().wob - 60e3);
    let mut arrival = f64::NAN;
    while m.time() < 2.0 * expected {
        m.step();
        let o = m.outputs();
        let w = o.wob - 60e3;
        if w >= 10e3 {
            arrival = t_prev + (10e3 - w_prev) / (w - w_prev) * (o.time - t_prev);
            break;
        }
        (t_prev, w_prev) = (o.time, w);
    }
    (arrival, expected, m.dt(), m.dt() / m.stability_limit())
}

/// Check 2: Axial wave travel time top to bit, L / sqrt(E / rho).
pub fn wave_travel(_q: Quality) -> Vec<Entry> {
    let runs: Vec<(&str, Arrival)> = [
        ("default dt", None),
        ("dt = 5e-5 s (the paper's tau)", Some(PAPER_TAU)),
    ]
    .into_iter()
    .map(|(label, dt)| (label, wave_arrival(5.0, dt)))
    .collect();
    let rels: Vec<f64> = runs.iter().map(|(_, (t, e, _, _))| pct(*t, *e)).collect();
    let spread = (rels[0] - rels[1]).abs();
    let mut note = "vertical 4200 m hole, paper pipe, mu = 0, drag 0, rock fixed, nominal 60 kN; \
                    set_nominal_wob(70 kN) at t = 0 lowers the hook load by 10 kN; the compressive \
                    step doubles at the fixed bit, so it arrives when WOB - 60 kN first reaches \
                    10 kN (linear interpolation between steps)"
        .to_string();
    let (t_fine, expected, dt_fine, _) = wave_arrival(2.5, None);
    let rel_fine = pct(t_fine, expected);
    if spread < 0.2 * rels[0].abs().max(rels[1].abs()) && rel_fine.abs() < rels[0].abs() {
        note.push_str(&format!(
            ". Both time steps give nearly the same delay ({:+.3}% and {:+.3}%) and dx 2.5 m \
             reduces it to {rel_fine:+.3}%: it comes from the space step (the discrete string \
             spreads the front over a few cells), not from dt",
            rels[0], rels[1]
        ));
    }
    let fine_entry = Entry::new(
        SECTION_WAVE,
        format!("travel time top to bit, dx 2.5 m, default dt ({dt_fine:.4e} s)"),
        format!("L / sqrt(E/rho) = {expected:.5} s"),
        format!("{t_fine:.5} s ({rel_fine:+.3}%)"),
        Verdict::Info,
        "as above with half the space step",
    );
    let mut out: Vec<Entry> = runs
        .iter()
        .zip(&rels)
        .map(|((label, (t, expected, dt_used, courant)), rel)| {
            Entry::new(
                SECTION_WAVE,
                format!("travel time top to bit, {label} ({dt_used:.4e} s, Courant {courant:.3})"),
                format!(
                    "L / sqrt(E/rho) = {expected:.5} s within {:.0}%",
                    WAVE_TOL * 100.0
                ),
                format!("{t:.5} s ({rel:+.3}%)"),
                Verdict::hard(rel.abs() <= WAVE_TOL * 100.0),
                note.clone(),
            )
        })
        .collect();
    out.push(fine_entry);
    out
}

/// The measured period of mode `n` (1-based) and the closed form's.
fn mode_period(n: u32, periods: f64) -> (f64, f64, usize) {
    let mut cfg = paper_config();
    cfg.operation.excitation = Excitation::Displacement;
    cfg.operation.displacement_amplitude_m = 0.0;
    cfg.operation.amplitude_kn = 0.0;
    cfg.operation.nominal_wob_kn = 0.0;
    let mut spec = vertical_spec_of(&cfg);
    frictionless(&mut spec);
    spec.nominal_wob = 0.0;
    let length = spec.length();
    let c = spec.sections[0].wave_speed();
    let odd = f64::from(2 * n - 1);
    let f_expected = odd * c / (4.0 * length);
    let mut m = model_of(&spec);
    m.lift_off_bottom(1.0);
    let eq = m.initial_state().displacement.clone();
    let md = m.grid().md.clone();
    let k = odd * std::f64::consts::PI / (2.0 * length);
    {
        let (u, v) = m.state_mut();
        for p in 0..u.len() {
            u[p] = eq[p] + 1e-3 * (k * md[p]).sin();
            v[p] = 0.0;
        }
    }
    let bit = md.len() - 1;
    let x_of = |m: &Model| m.displacement()[bit] - eq[bit];
    let (mut t_prev, mut x_prev) = (0.0, x_of(&m));
    let mut crossings = Vec::new();
    let end = periods / f_expected;
    while m.time() < end {
        m.step();
        let (t, x) = (m.time(), x_of(&m));
        if (x_prev < 0.0 && x >= 0.0) || (x_prev > 0.0 && x <= 0.0) {
            crossings.push(t_prev + x_prev / (x_prev - x) * (t - t_prev));
        }
        (t_prev, x_prev) = (t, x);
    }
    let measured = if crossings.len() >= 2 {
        2.0 * (crossings[crossings.len() - 1] - crossings[0]) / (crossings.len() - 1) as f64
    } else {
        f64::NAN
    };
    (measured, 1.0 / f_expected, crossings.len())
}

/// Check 3: The first three natural frequencies of a frictionless vertical string
/// fixed at the top and free at the bit: f_n = (2n - 1) c / (4 L).
pub fn natural_frequencies(q: Quality) -> Vec<Entry> {
    let periods = q.pick(6.0, 3.0);
    (1..=3)
        .map(|n| {
            let (measured, expected, crossings) = mode_period(n, periods);
            let rel = pct(measured, expected);
            Entry::new(
                SECTION_MODES,
                format!("mode {n} period"),
                format!(
                    "1/f_{n} = 4L/((2n-1)c) = {expected:.5} s ({:.4} Hz) within {:.0}%",
                    1.0 / expected,
                    MODE_TOL * 100.0
                ),
                format!("{measured:.5} s ({rel:+.3}%)"),
                Verdict::hard(rel.abs() <= MODE_TOL * 100.0),
                format!(
                    "vertical 4200 m, mu = 0, drag 0, top held (displacement excitation, amplitude 0), \
                     bit lifted 1 m off bottom; hanging equilibrium + 1 mm x sin((2n-1) pi s / 2L), \
                     v = 0, default dt; period from {crossings} zero crossings of the bit \
                     displacement over {} periods",
                    num(periods)
                ),
            )
        })
        .collect()
}

/// The discrete energy of the leapfrog scheme along a run: (max |E_k - E_0|,
/// peak kinetic energy, E_end - E_0, largest E_k - E_0, off-bottom steps,
/// landings, lowest WOB).
struct EnergyRun {
    drift: f64,
    peak_kinetic: f64,
    net: f64,
    rise: f64,
    off_bottom_steps: u64,
    landings: u64,
    wob_min: f64,
    steps: u64,
}

fn energy_run(new_nominal: f64, duration: f64) -> EnergyRun {
    let mut cfg = paper_config();
    // The invariant is for linear forces: the hydraulic envelope (the
    // default) holds the stroke by cutting the hook force, which does work.
    cfg.vibrator.model = Some(VibratorModel::Ideal);
    let mut spec = spec_of(&cfg);
    frictionless(&mut spec);
    let mut m = model_of(&spec);
    m.set_nominal_wob(new_nominal);
    let grid = m.grid().clone();
    let n = grid.len();
    let mut u_k = vec![0.0; n];
    let mut v_prev = vec![0.0; n];
    let steps = (duration / m.dt()).round() as u64;
    let mut r = EnergyRun {
        drift: 0.0,
        peak_kinetic: 0.0,
        net: 0.0,
        rise: f64::NEG_INFINITY,
        off_bottom_steps: 0,
        landings: 0,
        wob_min: f64::INFINITY,
        steps,
    };
    let mut e0 = 0.0;
    let mut was_off = false;
    for k in 0..steps {
        u_k.copy_from_slice(m.displacement());
        v_prev.copy_from_slice(m.velocity());
        m.step();
        let o = m.outputs();
        let v = m.velocity();
        let mut cross = 0.0;
        let mut kinetic = 0.0;
        let mut weight = 0.0;
        for p in 0..n {
            cross += grid.mass[p] * v_prev[p] * v[p];
            kinetic += grid.mass[p] * v[p] * v[p];
            weight += grid.axial_weight[p] * u_k[p];
        }
        let strain: f64 = (0..n - 1)
            .map(|j| {
                let d = u_k[j + 1] - u_k[j];
                grid.seg_stiffness[j] * d * d
            })
            .sum();
        let e = 0.5 * cross + 0.5 * strain - weight + o.hook_load * u_k[0];
        if k == 0 {
            e0 = e;
        }
        r.drift = r.drift.max((e - e0).abs());
        r.rise = r.rise.max(e - e0);
        r.net = e - e0;
        r.peak_kinetic = r.peak_kinetic.max(0.5 * kinetic);
        r.wob_min = r.wob_min.min(o.wob);
        if o.off_bottom {
            r.off_bottom_steps += 1;
        } else if was_off {
            r.landings += 1;
        }
        was_off = o.off_bottom;
    }
    r
}

/// Check 4: The scheme's quadratic energy invariant with friction and drag off.
pub fn energy_balance(q: Quality) -> Vec<Entry> {
    let duration = q.pick(10.0, 3.0);
    let r = energy_run(40e3, duration);
    let ratio = r.drift / r.peak_kinetic;
    let mut out = vec![Entry::new(
        SECTION_ENERGY,
        format!("energy drift over {} s, bit on bottom", num(duration)),
        format!(
            "max |E_k - E_0| / peak kinetic energy < {}%",
            num(ENERGY_TOL * 100.0)
        ),
        format!(
            "{ratio:.2e} (max |E_k - E_0| = {:.3e} J, peak kinetic {:.1} J; lowest WOB {}, off bottom {} of {} steps)",
            r.drift,
            r.peak_kinetic,
            kn(r.wob_min),
            r.off_bottom_steps,
            r.steps
        ),
        Verdict::hard(ratio < ENERGY_TOL && r.off_bottom_steps == 0),
        "paper's curved well, mu = 0, drag 0, rock fixed, no excitation; set_nominal_wob(40 kN) at \
         t = 0 raises the hook load by 20 kN. E_k = 1/2 sum m_p v_{k-1/2} v_{k+1/2} + 1/2 sum k_j \
         (u_{j+1} - u_j)^2 - sum g_p u_p + F_hook u_0 (all at u_k) is the exact quadratic \
         invariant of the leapfrog scheme for linear forces; the bit node held on the rock is a \
         constraint that does no work",
    )];
    // With lift-off and landings: the contact can only take energy out.
    let r = energy_run(10e3, duration);
    out.push(Entry::new(
        SECTION_ENERGY,
        format!("energy with bit lift-off and landings over {} s", num(duration)),
        "no energy gain from the contact (landings are perfectly plastic: the bit node takes the \
         rock's velocity)",
        format!(
            "E_end - E_0 = {:.3e} J ({:+.3}% of peak kinetic {:.1} J); largest E_k - E_0 = {:.3e} J; \
             {} landing(s), off bottom {} of {} steps",
            r.net,
            100.0 * r.net / r.peak_kinetic,
            r.peak_kinetic,
            r.rise,
            r.landings,
            r.off_bottom_steps,
            r.steps
        ),
        Verdict::Info,
        "as above with set_nominal_wob(10 kN): the hook load rises by 50 kN, the doubled \
         tension step lifts the bit off the rock",
    ));
    out
}

/// Mean WOB after the settle time, the time step and the stability limit.
fn mean_wob(
    amplitude_kn: f64,
    dx: f64,
    dt: Option<f64>,
    duration: f64,
    settle: f64,
) -> (f64, f64, f64) {
    let mut cfg = paper_config();
    cfg.operation.amplitude_kn = amplitude_kn;
    cfg.operation.frequency_hz = 10.0;
    cfg.numerics.dx_m = dx;
    cfg.numerics.dt_s = dt;
    let (r, m) = run_offline(&spec_of(&cfg), duration, settle);
    (r.stats.wob_mean, m.dt(), m.stability_limit())
}

/// Check 5: Mean WOB of the paper case (60 kN nominal, Dahl) against dx and dt.
/// `amplitude_kn` 0 is the case without vibration; otherwise at 10 Hz.
pub fn convergence(amplitude_kn: f64, q: Quality) -> Vec<Entry> {
    let (duration, settle) = (q.pick(30.0, 8.0), q.pick(10.0, 3.0));
    let case = if amplitude_kn == 0.0 {
        "no vibration".to_string()
    } else {
        format!("{} kN at 10 Hz", num(amplitude_kn))
    };
    let (base, dt, limit) = mean_wob(amplitude_kn, 5.0, None, duration, settle);
    let (fine, dt_fine, _) = mean_wob(amplitude_kn, 2.5, Some(0.5 * dt), duration, settle);
    let (tau, _, _) = mean_wob(amplitude_kn, 5.0, Some(PAPER_TAU), duration, settle);
    let basis = format!(
        "paper case, 60 kN nominal, {case}; {} s, statistics after {} s",
        num(duration),
        num(settle)
    );
    let mut out = Vec::new();
    let rel = pct(fine, base);
    out.push(Entry::new(
        SECTION_CONVERGENCE,
        format!("{case}: dx 5 m -> 2.5 m with dt halved ({dt:.3e} -> {dt_fine:.3e} s)"),
        format!(
            "mean WOB changes by less than {:.0}%",
            CONVERGENCE_TOL * 100.0
        ),
        format!("{} -> {} ({rel:+.3}%)", kn2(base), kn2(fine)),
        Verdict::hard(rel.abs() < CONVERGENCE_TOL * 100.0),
        basis.clone(),
    ));
    let rel = pct(tau, base);
    out.push(Entry::new(
        SECTION_CONVERGENCE,
        format!("{case}: default dt {dt:.3e} s -> the paper's tau 5e-5 s, dx 5 m"),
        format!("mean WOB within {:.0}%", CONVERGENCE_TOL * 100.0),
        format!("{} -> {} ({rel:+.3}%)", kn2(base), kn2(tau)),
        Verdict::hard(rel.abs() < CONVERGENCE_TOL * 100.0),
        basis,
    ));
    if amplitude_kn == 0.0 {
        out.push(Entry::new(
            SECTION_CONVERGENCE,
            "default time step at dx 5 m",
            format!(
                "DEFAULT_COURANT {} of the stability limit, rounded down to a whole divisor of the {} ms tick",
                num(DEFAULT_COURANT),
                num(TICK * 1e3)
            ),
            format!(
                "{dt:.4e} s = Courant {:.3} (limit {limit:.4e} s); the paper's tau is Courant {:.3}",
                dt / limit,
                PAPER_TAU / limit
            ),
            Verdict::Info,
            "",
        ));
    }
    out
}
