//! Checks 12-15: friction under vibration (field notes, "Friction under
//! vibration"). The laws are driven directly where a closed form needs a
//! prescribed motion (the kinematic mean friction, the drift of one node
//! under a bias plus a ripple); the paper case is run for the energy audit
//! and the reach of the surface wave.

use std::f64::consts::{FRAC_2_PI, PI, SQRT_2, TAU};

use surfvib_shared::config::FrictionModel;

use super::{
    friction_name, model_of, num, paper_config, spec_of, Entry, Quality, Verdict, SECTION_AUDIT,
    SECTION_DRIFT, SECTION_KINEMATIC, SECTION_REACH,
};
use crate::friction::FrictionLaw;
use crate::grid::Grid;
use crate::spec::FrictionSpec;
use crate::statics::slack_off;
use crate::Model;

// ---- closed forms ----

/// Mean friction of a rigid Coulomb contact forced at `v = v_s + V cos(wt)`,
/// in units of mu N: `(2/pi) arcsin(v_s / V)` for `V > v_s`, else 1 (the
/// contact never reverses).
pub fn kinematic_mean_friction(v_s: f64, amplitude: f64) -> f64 {
    if amplitude <= v_s {
        1.0
    } else {
        FRAC_2_PI * (v_s / amplitude).asin()
    }
}

/// Where a surface wave of force amplitude `f_a` dies under rigid Coulomb
/// friction, which takes `(2/pi) mu_d` of the normal force per unit length
/// off it (dF/ds = -(2/pi) mu_d w sin(alpha)): the MD of the first node at
/// which the amplitude reaches 0, and the normal force summed over the nodes
/// down to it (N). `normal` is each node's normal force (N), `md` its MD.
/// `None` if the wave reaches the bit.
pub fn linear_decay_reach(md: &[f64], normal: &[f64], mu_d: f64, f_a: f64) -> Option<(f64, f64)> {
    let mut f = f_a;
    let mut reached = 0.0;
    for (&s, &n) in md.iter().zip(normal) {
        let take = FRAC_2_PI * mu_d * n;
        if take >= f && take > 0.0 {
            // Linear within the node's cell: only the part the wave still had.
            reached += n * f / take;
            return Some((s, reached));
        }
        f -= take;
        reached += n;
    }
    None
}

/// The same reach on a vertical-build-horizontal profile in closed form:
/// kickoff `s_k`, build radius `r`, landing `s_l`, buoyant weight `w` (N/m).
/// In the build `sin(alpha) = sin((s - s_k)/r)`, so the amplitude is
/// `F_a - (2/pi) mu_d w r (1 - cos((s - s_k)/r))`; past the landing it falls
/// at `(2/pi) mu_d w` per metre.
pub fn build_profile_reach(s_k: f64, r: f64, s_l: f64, w: f64, mu_d: f64, f_a: f64) -> f64 {
    let rate = FRAC_2_PI * mu_d * w;
    let in_build = (s_l - s_k) / r;
    let lost_in_build = rate * r * (1.0 - in_build.cos());
    if f_a <= lost_in_build {
        s_k + r * (1.0 - f_a / (rate * r)).acos()
    } else {
        s_l + (f_a - lost_in_build) / rate
    }
}

// ---- 12. kinematic closed form ----

/// Sliding speed and the V / v_s ratios of the kinematic check.
const KINEMATIC_SLIDING: f64 = 2e-3;
const KINEMATIC_RATIOS: [f64; 5] = [1.5, 2.0, 5.0, 10.0, 20.0];
const KINEMATIC_HZ: f64 = 10.0;
/// Fine step of the kinematic check, s: the sign changes are resolved to
/// 1e-4 of a period (the default 5e-4 s would quantise the mean of a sign to
/// 1% of mu N).
const KINEMATIC_DT: f64 = 1e-5;
const COULOMB_TOL: f64 = 0.002;
const DEFAULT_TOL: f64 = 0.01;
/// Periods run; the first is discarded (the contact's initial state).
const KINEMATIC_PERIODS: usize = 5;

/// A lateral node of the paper case: its mass and normal force (so that the
/// elastoplastic contact damper has the size it has there).
fn lateral_node() -> (f64, f64) {
    let spec = spec_of(&paper_config());
    let grid = Grid::new(&spec);
    let p = grid.len() - 2;
    (grid.mass[p], grid.gravity_normal[p])
}

/// The paper case's friction spec with one coefficient (mu_s = mu_d) and the
/// given law.
fn single_coefficient(model: FrictionModel) -> FrictionSpec {
    let mut f = spec_of(&paper_config()).friction;
    f.model = model;
    f.mu_static = f.mu_dynamic;
    f
}

/// One friction law at a node with a prescribed velocity history: the
/// force for each step given the step's velocity.
struct Contact {
    law: FrictionLaw,
    state: f64,
    normal: f64,
    mass: f64,
}

impl Contact {
    fn new(spec: &FrictionSpec, dt: f64, mass: f64, normal: f64) -> Contact {
        Contact {
            law: FrictionLaw::new(spec, dt),
            state: 0.0,
            normal,
            mass,
        }
    }

    /// The friction over a step at velocity `v` (uphole positive).
    fn force(&mut self, v: f64) -> f64 {
        let (n, m) = (self.normal, self.mass);
        match self.law.model {
            FrictionModel::Elastoplastic => self.law.elastoplastic(&mut self.state, v, n, m),
            FrictionModel::Paper => self.law.paper(v, n),
            FrictionModel::Dahl => {
                self.state = self.law.dahl(self.state, v, n);
                self.state
            }
            FrictionModel::Lugre => self.law.lugre(&mut self.state, v, n, m),
            // Karnopp needs the other forces on the node: no prescribed form.
            FrictionModel::Coulomb => (self.law.mu_dynamic * n).copysign(v),
        }
    }
}

/// Mean friction / (mu_d N) at `v = v_s + V cos(2 pi f t)`, the velocity of
/// each step taken at its midpoint (the solver holds v_{k-1/2} over a step).
/// `presliding` overrides the config's pre-sliding displacement.
fn kinematic_mean(model: FrictionModel, ratio: f64, presliding: Option<f64>) -> f64 {
    let mut spec = single_coefficient(model);
    if let Some(d) = presliding {
        spec.presliding = d;
    }
    let (mass, normal) = lateral_node();
    let mut c = Contact::new(&spec, KINEMATIC_DT, mass, normal);
    let per_period = (1.0 / (KINEMATIC_HZ * KINEMATIC_DT)).round() as usize;
    let amplitude = ratio * KINEMATIC_SLIDING;
    let mut sum = 0.0;
    for k in 0..per_period * KINEMATIC_PERIODS {
        let t = (k as f64 + 0.5) * KINEMATIC_DT;
        let v = KINEMATIC_SLIDING + amplitude * (TAU * KINEMATIC_HZ * t).cos();
        let f = c.force(v);
        if k >= per_period {
            sum += f;
        }
    }
    sum / ((per_period * (KINEMATIC_PERIODS - 1)) as f64 * spec.mu_dynamic * normal)
}

/// How far a contact forced at `v = v_s + V cos(w t)` moves back (uphole)
/// in each period, m: `(2/w) (V sin(phi) - v_s phi)`, `phi = arccos(v_s/V)`
/// (0 if it never reverses). A compliant contact needs `2 delta` of it to
/// cross its elastic range before it slides the other way.
pub fn reversal_travel(v_s: f64, amplitude: f64, omega: f64) -> f64 {
    if amplitude <= v_s {
        return 0.0;
    }
    let phi = (v_s / amplitude).acos();
    2.0 / omega * (amplitude * phi.sin() - v_s * phi)
}

/// A compliant law is held to the rigid closed form only where the reverse
/// travel per period is at least this many pre-sliding displacements (five
/// crossings of the 2 delta elastic range): below that the contact spends a
/// good part of each reversal elastic, and friction stays nearer +mu N (the
/// "compliant contact releases less" of Leus and Gutowski 2008).
const RIGID_TRAVEL: f64 = 10.0;

/// Check 12: the kinematic mean friction of the paper scheme (rigid Coulomb
/// with mu_s = mu_d) and the default law against the closed form.
pub fn kinematic(_q: Quality) -> Vec<Entry> {
    let default = paper_config().friction.model;
    let (mass, normal) = lateral_node();
    let inputs = format!(
        "a node forced at v = v_s + V cos(2 pi {} t), v_s = {} mm/s, the law driven directly \
         at dt = {} s (midpoint velocity of each step), {} periods with the first discarded; \
         mu_s = mu_d = {} (the closed form has one coefficient, so the v_cri switch does not \
         enter); the node's mass {:.1} kg and normal force {:.1} N are a lateral node of the \
         paper case (they set the elastoplastic contact damper)",
        num(KINEMATIC_HZ),
        num(KINEMATIC_SLIDING * 1e3),
        num(KINEMATIC_DT),
        KINEMATIC_PERIODS,
        num(paper_config().friction.mu_dynamic),
        mass,
        normal
    );
    let rigid = "rigid Coulomb: the `paper` law with mu_s = mu_d is sgn(v) mu_d N (Karnopp needs \
                 the node's other forces, so it has no prescribed-motion form)";
    let mut out = Vec::new();
    for ratio in KINEMATIC_RATIOS {
        let got = kinematic_mean(FrictionModel::Paper, ratio, None);
        out.push(kinematic_entry(
            FrictionModel::Paper,
            ratio,
            got,
            Some(COULOMB_TOL),
            format!("{rigid}; {inputs}"),
        ));
    }
    let delta = spec_of(&paper_config()).friction.presliding;
    for ratio in KINEMATIC_RATIOS {
        let got = kinematic_mean(default, ratio, None);
        let travel = reversal_travel(
            KINEMATIC_SLIDING,
            ratio * KINEMATIC_SLIDING,
            TAU * KINEMATIC_HZ,
        ) / delta;
        let travel_text = format!(
            "reverse travel per period {travel:.1} delta (delta = {} um)",
            num(delta * 1e6)
        );
        let (tol, note) = if travel >= RIGID_TRAVEL {
            (
                Some(DEFAULT_TOL),
                format!(
                    "the default law; {travel_text}, at least {} delta, so the contact is \
                     held to the rigid form; {inputs}",
                    num(RIGID_TRAVEL)
                ),
            )
        } else {
            let finer = kinematic_mean(default, ratio, Some(delta / 10.0));
            (
                None,
                format!(
                    "INFO, not a hard check: {travel_text}, under {} delta, so the compliant \
                     contact spends much of each reversal elastic (crossing its range takes \
                     2 delta) and its friction stays nearer +mu N: it releases less than rigid \
                     Coulomb, which is physics, not numerics (the step is already {} s); the \
                     same law at delta / 10 = {} um gives {finer:.4}; {inputs}",
                    num(RIGID_TRAVEL),
                    num(KINEMATIC_DT),
                    num(delta * 1e5)
                ),
            )
        };
        out.push(kinematic_entry(default, ratio, got, tol, note));
    }
    out
}

/// One kinematic row: hard within `tol`, or INFO when `tol` is `None`.
fn kinematic_entry(
    model: FrictionModel,
    ratio: f64,
    got: f64,
    tol: Option<f64>,
    note: String,
) -> Entry {
    let want = kinematic_mean_friction(KINEMATIC_SLIDING, ratio * KINEMATIC_SLIDING);
    let (expected, verdict) = match tol {
        Some(t) => (
            format!("(2/pi) arcsin(v_s / V) = {want:.4} within {}", num(t)),
            Verdict::hard((got - want).abs() <= t),
        ),
        None => (
            format!("(2/pi) arcsin(v_s / V) = {want:.4} (rigid contact)"),
            Verdict::Info,
        ),
    };
    Entry::new(
        SECTION_KINEMATIC,
        format!(
            "{}: mean friction / (mu_d N) at V/v_s = {}",
            friction_name(model),
            num(ratio)
        ),
        expected,
        format!("{got:.4} ({:+.4})", got - want),
        verdict,
        note,
    )
}

// ---- 13. no drift ----

/// Bias and ripple of the drift check, fractions of the friction limit.
const DRIFT_BIAS: f64 = 0.8;
const DRIFT_RIPPLE: f64 = 0.05;
const DRIFT_HZ: f64 = 1.0;
const DRIFT_CYCLES: usize = 10;
const DRIFT_TOL: f64 = 1e-3;

/// Drift per cycle of one force-driven node, in pre-sliding displacements:
/// `m x'' = F_ext(t) - friction`, `F_ext = L (bias + ripple sin(2 pi t))`
/// with L = mu_s N (every speed stays below v_cri), the bias ramped in over
/// a first cycle that is not counted. The drift is the change of the
/// cycle-mean displacement from the first to the last counted cycle over
/// the cycles between (a cycle mean, so the ripple itself does not count).
fn drift_per_cycle(spec: &FrictionSpec, dt: f64) -> f64 {
    let (mass, normal) = lateral_node();
    let mut c = Contact::new(spec, dt, mass, normal);
    let limit = spec.mu_static * normal;
    let per_cycle = (1.0 / (DRIFT_HZ * dt)).round() as usize;
    let (mut x, mut v) = (0.0, 0.0);
    let mut means = Vec::new();
    let mut acc = 0.0;
    for k in 0..per_cycle * (DRIFT_CYCLES + 1) {
        let t = k as f64 * dt;
        let ramp = (t * DRIFT_HZ).min(1.0);
        let ext = limit * (DRIFT_BIAS * ramp + DRIFT_RIPPLE * (TAU * DRIFT_HZ * t).sin());
        // The solver's order: friction from the velocity of the last step.
        let f = c.force(v);
        v += dt * (ext - f) / mass;
        x += dt * v;
        acc += x;
        if (k + 1) % per_cycle == 0 {
            means.push(acc / per_cycle as f64);
            acc = 0.0;
        }
    }
    let counted = &means[1..];
    (counted[counted.len() - 1] - counted[0]) / (counted.len() - 1) as f64 / spec.presliding
}

/// Check 13: the default law does not drift under a bias below breakaway
/// plus a small ripple; Dahl and an elastoplastic law with breakaway_ratio
/// 0.5 do (INFO, beside it).
pub fn no_drift(_q: Quality) -> Vec<Entry> {
    let cfg = paper_config();
    let base = spec_of(&cfg).friction;
    let dt = model_of(&spec_of(&cfg)).dt();
    let (mass, normal) = lateral_node();
    let inputs = format!(
        "one node (m = {mass:.1} kg, N = {normal:.1} N: a lateral node of the paper case) on the \
         wall contact, m x'' = F_ext(t) - friction, F_ext = L ({} + {} sin(2 pi {} t)), \
         L = mu_s N, the bias ramped in over one cycle, then {} cycles at dt = {:.1e} s; drift = \
         change of the cycle-mean displacement per cycle, in pre-sliding displacements delta = \
         {} um (every law here at that delta, so the figures compare)",
        num(DRIFT_BIAS),
        num(DRIFT_RIPPLE),
        num(DRIFT_HZ),
        DRIFT_CYCLES,
        dt,
        num(base.presliding * 1e6)
    );
    let mut half = base;
    half.model = FrictionModel::Elastoplastic;
    half.breakaway_ratio = 0.5;
    let mut dahl = base;
    dahl.model = FrictionModel::Dahl;
    let default = drift_per_cycle(&base, dt);
    vec![
        Entry::new(
            SECTION_DRIFT,
            format!(
                "{} (breakaway_ratio {}): drift per cycle",
                friction_name(base.model),
                num(base.breakaway_ratio)
            ),
            format!("no drift: |drift| < {} delta per cycle", num(DRIFT_TOL)),
            format!("{default:+.2e} delta per cycle"),
            Verdict::hard(default.abs() < DRIFT_TOL),
            inputs.clone(),
        ),
        Entry::new(
            SECTION_DRIFT,
            "dahl: drift per cycle",
            "drifts (Dupont et al. 2002: dF/du never vanishes below the limit)",
            format!("{:+.3} delta per cycle", drift_per_cycle(&dahl, dt)),
            Verdict::Info,
            inputs.clone(),
        ),
        Entry::new(
            SECTION_DRIFT,
            "elastoplastic, breakaway_ratio 0.5: drift per cycle",
            "drifts (field notes: ~0.13 delta per cycle under a 5% ripple)",
            format!("{:+.3} delta per cycle", drift_per_cycle(&half, dt)),
            Verdict::Info,
            inputs,
        ),
    ]
}

// ---- 14-15. paper-case runs: energy audit and wave reach ----

/// What a vibrated (or plain) paper-case run measured after the settle time.
struct Vibrated {
    wob_mean: f64,
    rop_mean: f64,
    friction_mean: f64,
    static_total: f64,
    /// -<(F_hook - F_hook_static) v_top>, W.
    injected: f64,
    /// RMS of each node's velocity about its mean, m/s.
    rms: Vec<f64>,
    /// RMS of each node's velocity component at the excitation frequency
    /// (a lock-in over whole periods): the wave alone, m/s.
    tone_rms: Vec<f64>,
    md: Vec<f64>,
}

/// Duration and settle time of the paper-case runs, s. Quick mode keeps the
/// 10 s settle: the audit and the gain compare means, and before the string
/// settles its stored energy and the friction it holds are still changing.
fn times(q: Quality) -> (f64, f64) {
    (q.pick(30.0, 20.0), 10.0)
}

/// The paper case with a law and an excitation at 10 Hz; `single` sets
/// mu_s = mu_d (no v_cri switch), to separate the switch from the wave.
fn vibrated(model: FrictionModel, amplitude_kn: f64, single: bool, q: Quality) -> Vibrated {
    let mut cfg = paper_config();
    cfg.friction.model = model;
    if single {
        cfg.friction.mu_static = cfg.friction.mu_dynamic;
    }
    cfg.operation.amplitude_kn = amplitude_kn;
    cfg.operation.frequency_hz = 10.0;
    let mut m = model_of(&spec_of(&cfg));
    let (duration, settle) = times(q);
    measure(&mut m, duration, settle, 10.0)
}

/// Runs `m` for `duration` s and measures after `settle` s; `frequency` (Hz)
/// is the tone the lock-in picks out.
fn measure(m: &mut Model, duration: f64, settle: f64, frequency: f64) -> Vibrated {
    let dt = m.dt();
    let block = ((1.0 / (frequency * dt)).round() as u64).max(1);
    let total = (duration / dt).round() as u64;
    let settle_steps = (settle / dt).round() as u64;
    let n = m.nodes();
    let (mut sum_v, mut sum_v2) = (vec![0.0; n], vec![0.0; n]);
    let (mut tone_c, mut tone_s) = (vec![0.0; n], vec![0.0; n]);
    let omega = 2.0 * PI * frequency;
    let (mut wob, mut rop, mut fric, mut power) = (0.0, 0.0, 0.0, 0.0);
    let hook_static = m.hook_static();
    for _ in 0..settle_steps {
        m.step();
    }
    let count = total - settle_steps;
    // The lock-in sums only over whole periods, where cos and sin are orthogonal
    // to a constant velocity.
    let tone_steps = count / block * block;
    for k in 1..=count {
        m.step();
        let o = m.outputs();
        wob += o.wob;
        rop += o.rop;
        fric += m.applied_friction().iter().sum::<f64>();
        // v is positive downhole and the hook pulls uphole: the hook's
        // power into the string is -F_hook v_top; its static part only
        // balances the string's weight, so only the oscillating part counts.
        power -= (o.hook_load - hook_static) * o.surface_velocity;
        let (sin, cos) = if k <= tone_steps {
            (omega * m.time()).sin_cos()
        } else {
            (0.0, 0.0)
        };
        for (p, &v) in m.velocity().iter().enumerate() {
            tone_c[p] += v * cos;
            tone_s[p] += v * sin;
            sum_v[p] += v;
            sum_v2[p] += v * v;
        }
    }
    let c = count.max(1) as f64;
    let rms = sum_v
        .iter()
        .zip(&sum_v2)
        .map(|(s, s2)| (s2 / c - (s / c) * (s / c)).max(0.0).sqrt())
        .collect();
    // Amplitude 2/N |sum v e^(-i omega t)|, RMS = amplitude / sqrt 2.
    let tone_scale = SQRT_2 / tone_steps.max(1) as f64;
    Vibrated {
        tone_rms: tone_c
            .iter()
            .zip(&tone_s)
            .map(|(c, s)| tone_scale * c.hypot(*s))
            .collect(),
        wob_mean: wob / c,
        rop_mean: rop / c,
        friction_mean: fric / c,
        static_total: m.static_friction_total(),
        injected: power / c,
        rms,
        md: m.grid().md.clone(),
    }
}

/// Energy audit tolerance, fraction of the injected power (the window's
/// change of stored energy is not exactly zero).
const AUDIT_TOL: f64 = 0.02;

/// Check 14: released friction power never exceeds the power put in at the
/// top, on the default law at 5 and 20 kN, 10 Hz.
pub fn energy_audit(q: Quality) -> Vec<Entry> {
    let model = paper_config().friction.model;
    let (duration, settle) = times(q);
    [5.0, 20.0]
        .iter()
        .map(|&amp| {
            let r = vibrated(model, amp, false, q);
            let released = (r.static_total - r.friction_mean) * r.rop_mean;
            Entry::new(
                SECTION_AUDIT,
                format!(
                    "{}: energy audit, {} kN at 10 Hz",
                    friction_name(model),
                    num(amp)
                ),
                format!(
                    "friction power released <= power injected at the top (within {}% of it)",
                    num(AUDIT_TOL * 100.0)
                ),
                format!(
                    "released {:.1} W <= injected {:.1} W (ratio {:.3})",
                    released,
                    r.injected,
                    released / r.injected
                ),
                Verdict::hard(released <= r.injected * (1.0 + AUDIT_TOL)),
                format!(
                    "paper case, {} s, means after {} s. Injected = -<(F_hook - F_hook_static) \
                     v_top>, v positive downhole (the hook pulls uphole; its static part only \
                     holds the string's weight); released = (static friction total {:.1} kN - \
                     mean wall friction {:.1} kN) x mean sliding speed (ROP) {:.3} mm/s",
                    num(duration),
                    num(settle),
                    r.static_total / 1e3,
                    r.friction_mean / 1e3,
                    r.rop_mean * 1e3
                ),
            )
        })
        .collect()
}

/// The MD where an RMS profile (`r.rms` or `r.tone_rms`) first falls to
/// twice the sliding speed, searching down from the surface.
fn measured_reach(r: &Vibrated, rms: &[f64]) -> Option<f64> {
    let threshold = 2.0 * r.rop_mean;
    rms.iter()
        .zip(&r.md)
        .find(|(&rms, _)| rms <= threshold)
        .map(|(_, &md)| md)
}

const REACH_TOL: f64 = 0.15;
const GAIN_TOL: f64 = 0.25;

/// Check 15: how far the surface wave reaches and the WOB it adds, against
/// the linear decay under rigid Coulomb friction, for one law at 5 and 20 kN.
/// The reach is measured on the velocity's component at the excitation
/// frequency, so a slow stick-slip of the string does not count as wave.
/// The gain is hard for a law without a static-to-dynamic switch at v_cri
/// (Coulomb-Karnopp has its own stick window); for the default law the
/// switch sets off a slow stick-slip of the lateral that adds to the gain, so
/// its row is INFO and the same law with mu_s = mu_d is checked beside it.
pub fn wave_reach(model: FrictionModel, q: Quality) -> Vec<Entry> {
    let cfg = paper_config();
    let spec = spec_of(&cfg);
    let grid = Grid::new(&spec);
    let (mu_s, mu_d) = (spec.friction.mu_static, spec.friction.mu_dynamic);
    let (duration, settle) = times(q);
    let switch = model != FrictionModel::Coulomb && mu_s > mu_d;
    let plain = vibrated(model, 0.0, false, q);
    let plain_single = switch.then(|| vibrated(model, 0.0, true, q));
    let dynamic_total =
        slack_off(&grid, spec.friction.normal_force, mu_d, spec.nominal_wob).friction_total;
    let still_static = |plain: &Vibrated| {
        ((plain.friction_mean - dynamic_total) / (plain.static_total - dynamic_total))
            .clamp(0.0, 1.0)
    };
    let name = friction_name(model);
    let mut out = Vec::new();
    for amp in [5.0, 20.0] {
        let r = vibrated(model, amp, false, q);
        let f_a = amp * 1e3;
        let predicted = linear_decay_reach(&grid.md, &grid.gravity_normal, mu_d, f_a);
        let want = predicted.map(|p| p.0);
        let note = format!(
            "paper case, {} s, statistics after {} s; measured reach: the first MD where the RMS \
             of the node velocity's 10 Hz component (a lock-in over whole periods) falls to 2 x \
             the sliding speed (mean ROP {:.2} mm/s); predicted: dF/ds = -(2/pi) mu_d w \
             sin(alpha) from F = F_a at the kickoff until F = 0. The RMS of the whole velocity \
             about its mean, which also holds any slow stick-slip of the string, falls there at \
             {}",
            num(duration),
            num(settle),
            r.rop_mean * 1e3,
            md_text(measured_reach(&r, &r.rms), want)
        );
        out.push(reach_entry(
            name,
            amp,
            want,
            measured_reach(&r, &r.tone_rms),
            note,
        ));
        let reached_normal = predicted.map_or(grid.gravity_normal.iter().sum(), |p| p.1);
        let why_info = switch.then(|| {
            "INFO, not a hard check: the mu_s -> mu_d switch at v_cri lets the lateral beyond \
             the wave's reach stick and slip once the vibration starts (a period of about 20 s: \
             the plain run creeps at exactly mu_s N, a state any slip faster than v_cri upsets), \
             and a string that comes to rest after a slip holds less than mu_s N, which adds to \
             the gain; the next row checks the same law without the switch"
                .to_string()
        });
        out.push(gain_entry(
            name.to_string(),
            amp,
            Gain {
                gain: r.wob_mean - plain.wob_mean,
                estimate: gain_estimate(f_a, mu_s - mu_d, reached_normal, still_static(&plain)),
                reached_normal,
                still_static: still_static(&plain),
                dynamic_total,
                why_info,
            },
            &plain,
            &r,
        ));
        if let Some(ps) = &plain_single {
            let rs = vibrated(model, amp, true, q);
            out.push(gain_entry(
                format!("{name} with mu_s = mu_d"),
                amp,
                Gain {
                    gain: rs.wob_mean - ps.wob_mean,
                    estimate: gain_estimate(f_a, 0.0, reached_normal, still_static(ps)),
                    reached_normal,
                    still_static: still_static(ps),
                    dynamic_total,
                    why_info: None,
                },
                ps,
                &rs,
            ));
        }
    }
    out
}

/// "MD 1650 m (-2.9%)" against the prediction, or "reaches the bit".
fn md_text(got: Option<f64>, want: Option<f64>) -> String {
    match (got, want) {
        (Some(g), Some(w)) => format!("MD {g:.0} m ({:+.1}%)", 100.0 * (g - w) / w),
        (Some(g), None) => format!("MD {g:.0} m"),
        (None, _) => "reaches the bit".into(),
    }
}

fn reach_entry(name: &str, amp: f64, want: Option<f64>, got: Option<f64>, note: String) -> Entry {
    let expected = match want {
        Some(w) => format!("MD {w:.0} m within {}%", num(REACH_TOL * 100.0)),
        None => "reaches the bit".into(),
    };
    let ok = match (got, want) {
        (Some(g), Some(w)) => (g - w).abs() <= REACH_TOL * w,
        (None, None) => true,
        _ => false,
    };
    Entry::new(
        SECTION_REACH,
        format!("{name}: wave reach, {} kN at 10 Hz", num(amp)),
        expected,
        md_text(got, want),
        Verdict::hard(ok),
        note,
    )
}

/// The WOB a surface wave of amplitude `f_a` adds: the kinematic release
/// (pi/2) F_a (the integral of the rigid Coulomb release along the linear
/// decay) plus the static-to-dynamic release `(mu_s - mu_d) N` over the
/// reached normal force `reached_normal`, scaled by `still_static`, the part
/// of that release the plain run still held (1 for a string that sticks at
/// mu_s without vibration, as the issue's estimate assumes; 0 for one that
/// already slides at mu_d, as Coulomb-Karnopp does).
pub fn gain_estimate(f_a: f64, mu_jump: f64, reached_normal: f64, still_static: f64) -> f64 {
    PI / 2.0 * f_a + mu_jump * reached_normal * still_static.clamp(0.0, 1.0)
}

/// The WOB-gain figures of one run.
struct Gain {
    gain: f64,
    estimate: f64,
    reached_normal: f64,
    still_static: f64,
    dynamic_total: f64,
    /// Why the row is INFO rather than a hard check, if it is.
    why_info: Option<String>,
}

fn gain_entry(name: String, amp: f64, g: Gain, plain: &Vibrated, r: &Vibrated) -> Entry {
    let within = (g.gain - g.estimate).abs() <= GAIN_TOL * g.estimate;
    let hard = g.why_info.is_none();
    let mut note = format!(
        "mean WOB {:.1} kN with vibration, {:.1} kN without; estimate (pi/2) F_a + (mu_s - mu_d) \
         x the normal force down to the predicted reach ({:.1} kN) x the part of static - dynamic \
         the plain run still holds ({:.2}: where its mean wall friction {:.1} kN lies between the \
         dynamic total {:.1} kN, 0, and the static {:.1} kN, 1; the issue's (pi/2) F_a + \
         (mu_s - mu_d) N assumes 1, a string stuck at mu_s, and Coulomb-Karnopp already slides \
         at mu_d without vibration)",
        r.wob_mean / 1e3,
        plain.wob_mean / 1e3,
        g.reached_normal / 1e3,
        g.still_static,
        plain.friction_mean / 1e3,
        g.dynamic_total / 1e3,
        plain.static_total / 1e3
    );
    if let Some(why) = &g.why_info {
        note.push_str(". ");
        note.push_str(why);
    }
    Entry::new(
        SECTION_REACH,
        format!("{name}: WOB gain, {} kN at 10 Hz", num(amp)),
        format!(
            "{:.1} kN within {}%",
            g.estimate / 1e3,
            num(GAIN_TOL * 100.0)
        ),
        format!(
            "{:+.1} kN ({:+.0}%)",
            g.gain / 1e3,
            100.0 * (g.gain - g.estimate) / g.estimate
        ),
        if hard {
            Verdict::hard(within)
        } else {
            Verdict::Info
        },
        note,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn kinematic_closed_form_matches_the_issue() {
        let want = [0.4646, 0.3333, 0.1282, 0.0638, 0.0318];
        for (ratio, w) in KINEMATIC_RATIOS.iter().zip(want) {
            let got = kinematic_mean_friction(1.0, *ratio);
            assert!((got - w).abs() < 1e-4, "{ratio}: {got}");
        }
        assert_eq!(kinematic_mean_friction(2.0, 1.0), 1.0);
        assert_eq!(kinematic_mean_friction(2.0, 2.0), 1.0);
    }

    #[test]
    fn gain_estimate_counts_the_switch_only_where_it_is_held() {
        // 5 kN: (pi/2) 5 kN = 7.854 kN, plus 0.05 x 31.4 kN when stuck.
        assert!((gain_estimate(5e3, 0.05, 31.4e3, 1.0) - 9424.0).abs() < 1.0);
        assert!((gain_estimate(5e3, 0.05, 31.4e3, 0.0) - 7854.0).abs() < 1.0);
        assert_eq!(
            gain_estimate(5e3, 0.05, 31.4e3, 2.0),
            gain_estimate(5e3, 0.05, 31.4e3, 1.0)
        );
    }

    #[test]
    fn reversal_travel_is_the_negative_area() {
        // Integrate v < 0 numerically over one period.
        let (v_s, amp, w) = (2e-3, 3e-3, TAU * 10.0);
        let n = 1_000_000;
        let dt = TAU / w / n as f64;
        let back: f64 = (0..n)
            .map(|k| (v_s + amp * (w * (k as f64 + 0.5) * dt).cos()).min(0.0) * dt)
            .sum();
        let got = reversal_travel(v_s, amp, w);
        assert!((got + back).abs() < 1e-9, "{got} vs {}", -back);
        assert!((got - 17.6e-6).abs() < 0.1e-6, "{got}");
        assert_eq!(reversal_travel(2.0, 2.0, w), 0.0);
    }

    #[test]
    fn linear_decay_on_a_uniform_lateral() {
        // 100 N per node, 1 m apart, mu_d = 0.5: (2/pi) 50 N per node, so
        // 1000 N dies after 31.4 nodes.
        let md: Vec<f64> = (0..100).map(f64::from).collect();
        let normal = vec![100.0; 100];
        let (s, reached) = linear_decay_reach(&md, &normal, 0.5, 1000.0).unwrap();
        assert_eq!(s, 31.0);
        assert!(
            (reached - 1000.0 * PI / 2.0 / 0.5).abs() < 1e-6,
            "{reached}"
        );
        assert!(linear_decay_reach(&md, &normal, 0.5, 1e6).is_none());
    }

    #[test]
    fn node_sum_matches_the_build_closed_form() {
        let spec = spec_of(&paper_config());
        let grid = Grid::new(&spec);
        let mu_d = spec.friction.mu_dynamic;
        let w = grid.buoyant_weight(&spec) / spec.length();
        let (s_k, s_l) = spec.kickoff_landing.unwrap();
        let r = (s_l - s_k) / (PI / 2.0);
        for f_a in [5e3, 20e3, 30e3] {
            let (s, _) = linear_decay_reach(&grid.md, &grid.gravity_normal, mu_d, f_a).unwrap();
            let exact = build_profile_reach(s_k, r, s_l, w, mu_d, f_a);
            assert!((s - exact).abs() < 2.0 * grid.h, "{f_a}: {s} vs {exact}");
        }
    }
}
