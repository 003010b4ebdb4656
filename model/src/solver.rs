//! The explicit finite-difference scheme of eq. (22), with its boundaries.
//!
//! Eq. (22) is the central-difference (leapfrog) scheme for
//! `m u'' = T_{p+1/2} - T_{p-1/2} + g_p - F_f - c u'`. Written with velocities
//! at half steps it reads, per node,
//!
//! ```text
//! v_{k+1/2} = ca v_{k-1/2} + cb F_k,   ca = (m/tau - C/2) / (m/tau + C/2),  cb = 1 / (m/tau + C/2)
//! u_{k+1}   = u_k + tau v_{k+1/2}
//! ```
//!
//! which is algebraically eq. (22) (drag centred in time, friction from the
//! sign of `u_k - u_{k-1}`, i.e. `v_{k-1/2}`), but needs two arrays instead of
//! three levels of u and gives the velocity and acceleration the sensors need.
//!
//! Boundaries:
//! - surface, force mode: the hook load of eq. (12) acts upward on node 0,
//!   `F_top = (G_t - WOB_nom - F_fs) + F_a sin(phase)`; with a vibrator
//!   envelope ([`super::vibrator`]) the oscillating part is what the
//!   actuator's stroke, piston speed, force and power allow;
//! - surface, displacement mode: node 0 follows `u_0(0) + U_a sin(phase)`;
//! - bit (eq. 13): the rock face `r` advances at `ROP(WOB)`; the bit node may
//!   not pass it. Each step the bit is first advanced with no WOB; if it would
//!   pass the rock, the contact force that puts it exactly on the rock is the
//!   WOB (always compressive); otherwise the bit is off bottom and WOB = 0
//!   (lift-off instead of tension).
//!
//! State is struct-of-arrays, every buffer is allocated in [`Model::new`] and
//! the step allocates nothing.

use surfvib_shared::config::{FrictionModel, NormalForce};

use super::excitation::Exciter;
use super::friction::FrictionLaw;
use super::grid::{full_normal, Grid};
use super::sensors::Accelerometers;
use super::spec::{BitSpec, ModelSpec, TopDrive};
use super::statics::{slack_off, StaticState};
use super::vibrator::{Envelope, VibratorSaturation, VibratorSpec, VibratorState, VibratorWindow};

/// Default time step as a fraction of the stability limit, rounded down to a
/// whole divisor of [`TICK`] so a real-time tick is a whole number of steps.
/// On the paper's grid that is 5e-4 s (Courant number 0.52), ten times the
/// paper's tau; docs/validation.md shows it keeps mean WOB within 1% of the
/// paper's tau for every friction law.
pub const DEFAULT_COURANT: f64 = 0.8;

/// Most nodes whose acceleration can be probed every step.
pub const MAX_PROBES: usize = 16;

/// The real-time tick the default time step divides, s.
pub const TICK: f64 = 1e-3;

/// Why a model could not be built.
#[derive(Debug, thiserror::Error)]
pub enum ModelError {
    /// The time step is beyond the stability limit of eq. (23).
    #[error(
        "dt = {dt:.3e} s exceeds the stability limit of eq. (23), dt <= h/sqrt(E/rho) = {limit:.3e} s \
         at dx = {h} m; use a dt of at most {limit:.3e} s (or a larger dx)"
    )]
    Unstable { dt: f64, limit: f64, h: f64 },
    /// The time step is not a positive finite number.
    #[error("dt = {0} s is not allowed: the time step must be a positive number of seconds")]
    BadTimeStep(f64),
    /// The time step is so small that the scheme's coefficients lose all
    /// precision (and a second of simulation would take years).
    #[error("dt = {0:e} s is not allowed: the time step must be at least {MIN_DT_S:e} s")]
    TimeStepTooSmall(f64),
    /// The elastoplastic wall contact is so stiff that the explicit scheme
    /// would be unstable at this time step.
    #[error(
        "friction.presliding_m = {presliding:e} m makes the wall contact too stiff for dt = {dt:.3e} s \
         (the explicit scheme would be unstable): at this dt presliding_m must be at least \
         {min_presliding:.3e} m (or use a dt of at most {max_dt:.3e} s)"
    )]
    ContactUnstable {
        presliding: f64,
        dt: f64,
        min_presliding: f64,
        max_dt: f64,
    },
    /// dx makes more nodes than the model will hold in memory.
    #[error(
        "dx = {dx:e} m on a {length} m string makes {nodes:.3e} nodes; at most {MAX_NODES} are allowed: \
         use a dx of at least {min_dx:.3e} m"
    )]
    TooManyNodes {
        dx: f64,
        length: f64,
        nodes: f64,
        min_dx: f64,
    },
}

/// Most nodes a model may have (a 50k-node string is a load test; a
/// million nodes take about 150 MB).
pub const MAX_NODES: usize = 1_000_000;

/// Smallest time step accepted, s.
pub const MIN_DT_S: f64 = 1e-9;

/// What the sensors at surface and bit read now (SI).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Outputs {
    /// Simulated time, s.
    pub time: f64,
    /// Weight on bit, N (compressive positive; 0 when off bottom).
    pub wob: f64,
    /// Rate of penetration, m/s.
    pub rop: f64,
    /// Hook load, N (upward force on the top of the string).
    pub hook_load: f64,
    /// Bit depth along the hole, m.
    pub bit_depth: f64,
    /// Acceleration of the top node, m/s^2.
    pub surface_acceleration: f64,
    /// Velocity of the top node, m/s.
    pub surface_velocity: f64,
    /// Excitation now: force (N) or displacement (m) amplitude times sin(phase).
    pub excitation: f64,
    /// Excitation phase, rad.
    pub phase: f64,
    /// True while the bit is off bottom.
    pub off_bottom: bool,
}

/// The drill-string model: grid, parameters and state.
#[derive(Debug, Clone)]
pub struct Model {
    grid: Grid,
    law: FrictionLaw,
    normal_mode: NormalForce,
    bit: BitSpec,
    top_drive: TopDrive,
    tau: f64,
    inv_tau: f64,
    stability_limit: f64,
    /// Velocity update coefficients per node.
    ca: Vec<f64>,
    cb: Vec<f64>,
    /// Gravity-mode normal force per node (N); unused in full mode.
    normal: Vec<f64>,
    /// Gravity mode: each node's damping coefficient
    /// ([`FrictionLaw::node_damping`] of its law and gravity normal force),
    /// kept so the node loop has no square root or division for it. Full
    /// mode computes it per step from the normal force of the step.
    node_damping: Vec<f64>,
    // State.
    u: Vec<f64>,
    v: Vec<f64>,
    /// Friction force per node (Dahl, Coulomb) or bristle force (LuGre), N.
    friction: Vec<f64>,
    /// LuGre only: the friction force applied per node, N (bristle force plus
    /// bristle damping); the other laws apply `friction` itself.
    applied_friction: Vec<f64>,
    /// Displacements being written by the current step (swapped with `u`
    /// at its end): the node loop reads only old displacements, so segment
    /// tensions are formed inline and never stored.
    u_next: Vec<f64>,
    time: f64,
    steps: u64,
    rock: f64,
    wob: f64,
    rop: f64,
    hook_load: f64,
    top_accel: f64,
    exciter: Exciter,
    /// Constant part of the hook load in force mode, N.
    hook_static: f64,
    /// Total static friction used in eq. (12), N.
    static_friction_total: f64,
    axial_weight_total: f64,
    nominal_wob: f64,
    top_rest: f64,
    sensors: Accelerometers,
    initial: StaticState,
    simd: Simd,
    probes: Probes,
    /// Friction coefficients by node range once a friction interval was set
    /// ([`Model::set_friction_interval`]): zone `i` covers nodes from its
    /// `start` to the next zone's. Empty: `law` everywhere (the default path).
    zones: Vec<FrictionZone>,
    /// The vibrator's envelope; `None`: an ideal force source.
    vibrator: Option<Envelope>,
    /// A sqrt(E rho) of the top section, N s/m.
    top_impedance: f64,
}

/// Nodes from `start` (to the next zone's start) feel `law`.
#[derive(Debug, Clone, Copy)]
struct FrictionZone {
    start: usize,
    law: FrictionLaw,
}

/// Nodes whose displacement, velocity and acceleration are read every step.
/// Fixed-size so that probing allocates nothing.
#[derive(Debug, Clone, Copy)]
struct Probes {
    count: usize,
    node: [usize; MAX_PROBES],
    velocity_before: [f64; MAX_PROBES],
    acceleration: [f64; MAX_PROBES],
}

/// One probed node now.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ProbeReading {
    /// Node index (0 = surface).
    pub node: usize,
    /// MD of the node, m.
    pub md: f64,
    /// Displacement, m.
    pub displacement: f64,
    /// Velocity, m/s.
    pub velocity: f64,
    /// Acceleration over the last step, m/s^2.
    pub acceleration: f64,
}

impl Model {
    /// Builds the grid, checks the time step, and puts the string in its
    /// static equilibrium under static friction (eq. 14).
    pub fn new(spec: &ModelSpec) -> Result<Model, ModelError> {
        // Checked before anything is allocated: a tiny dx from a config or
        // a flag must be an error, not an out-of-memory abort.
        let length = spec.length();
        let nodes = (length / spec.dx).round() + 1.0;
        if nodes.is_nan() || nodes > MAX_NODES as f64 {
            return Err(ModelError::TooManyNodes {
                dx: spec.dx,
                length,
                nodes,
                min_dx: length / (MAX_NODES - 1) as f64,
            });
        }
        if let Some(dt) = spec.dt {
            if dt.is_finite() && dt > 0.0 && dt < MIN_DT_S {
                return Err(ModelError::TimeStepTooSmall(dt));
            }
        }
        let grid = Grid::new(spec);
        let limit = grid.stability_limit();
        let tau = match spec.dt {
            Some(dt) if !(dt.is_finite() && dt > 0.0) => return Err(ModelError::BadTimeStep(dt)),
            Some(dt) if dt > limit * (1.0 + 1e-12) => {
                return Err(ModelError::Unstable {
                    dt,
                    limit,
                    h: grid.h,
                })
            }
            Some(dt) => dt,
            None => default_time_step(limit),
        };
        let n = grid.len();
        let (ca, cb): (Vec<f64>, Vec<f64>) = (0..n)
            .map(|p| {
                let m_over_tau = grid.mass[p] / tau;
                let half_c = 0.5 * spec.drag * grid.cell_length[p];
                (
                    (m_over_tau - half_c) / (m_over_tau + half_c),
                    1.0 / (m_over_tau + half_c),
                )
            })
            .unzip();
        let fr = &spec.friction;
        let initial = slack_off(&grid, fr.normal_force, fr.mu_static, spec.nominal_wob);
        let law = FrictionLaw::new(fr, tau);
        if fr.model == FrictionModel::Elastoplastic {
            check_contact_stability(&grid, &law, &initial, tau)?;
        }
        let friction = initial.friction.clone();
        let axial_weight_total = grid.axial_weight_total();
        let top_at_rest = initial.displacement[0];
        let node_damping = (0..n)
            .map(|p| law.node_damping(grid.gravity_normal[p], grid.mass[p]))
            .collect();
        let mut model = Model {
            normal: grid.gravity_normal.clone(),
            node_damping,
            ca,
            cb,
            law,
            normal_mode: fr.normal_force,
            bit: spec.bit,
            top_drive: spec.top_drive,
            tau,
            inv_tau: 1.0 / tau,
            stability_limit: limit,
            u: initial.displacement.clone(),
            v: vec![0.0; n],
            applied_friction: friction.clone(),
            friction,
            u_next: initial.displacement.clone(),
            time: 0.0,
            steps: 0,
            rock: 0.0,
            wob: spec.nominal_wob,
            rop: spec.bit.rop(spec.nominal_wob),
            hook_load: initial.hook_load,
            top_accel: 0.0,
            exciter: Exciter::new(spec.amplitude, spec.frequency),
            hook_static: initial.hook_load,
            static_friction_total: initial.friction_total,
            axial_weight_total,
            nominal_wob: spec.nominal_wob,
            top_rest: initial.displacement[0],
            sensors: Accelerometers::new(n, spec.rms_window, tau),
            initial,
            grid,
            simd: Simd::detect(),
            probes: Probes {
                count: 0,
                node: [0; MAX_PROBES],
                velocity_before: [0.0; MAX_PROBES],
                acceleration: [0.0; MAX_PROBES],
            },
            zones: Vec::new(),
            vibrator: spec.vibrator.map(|v| Envelope::new(v, top_at_rest)),
            // Sections run from the bit up: the last is at the surface.
            top_impedance: spec
                .sections
                .last()
                .map_or(0.0, |s| s.area() * (s.youngs_modulus * s.density).sqrt()),
        };
        if model.law.model == FrictionModel::Coulomb {
            // Karnopp holds what is needed; the stored value is only an output.
            model.applied_friction.clone_from(&model.friction);
        }
        model.hook_load = model.hook_static;
        Ok(model)
    }

    /// Advances one time step.
    pub fn step(&mut self) {
        for i in 0..self.probes.count {
            self.probes.velocity_before[i] = self.v[self.probes.node[i]];
        }
        self.step_top();
        match (self.law.model, self.normal_mode) {
            // Every zone's law has the global one's breakaway ratio
            // (`FrictionLaw::with_coefficients`).
            (FrictionModel::Elastoplastic, NormalForce::Gravity) if self.law.is_spring_slider() => {
                self.interior::<SPRING_SLIDER, false>()
            }
            (FrictionModel::Elastoplastic, NormalForce::Full) if self.law.is_spring_slider() => {
                self.interior::<SPRING_SLIDER, true>()
            }
            (FrictionModel::Elastoplastic, NormalForce::Gravity) => {
                self.interior::<ELASTOPLASTIC, false>()
            }
            (FrictionModel::Elastoplastic, NormalForce::Full) => {
                self.interior::<ELASTOPLASTIC, true>()
            }
            (FrictionModel::Paper, NormalForce::Gravity) => self.interior::<PAPER, false>(),
            (FrictionModel::Paper, NormalForce::Full) => self.interior::<PAPER, true>(),
            (FrictionModel::Dahl, NormalForce::Gravity) => self.interior::<DAHL, false>(),
            (FrictionModel::Dahl, NormalForce::Full) => self.interior::<DAHL, true>(),
            (FrictionModel::Lugre, NormalForce::Gravity) => self.interior::<LUGRE, false>(),
            (FrictionModel::Lugre, NormalForce::Full) => self.interior::<LUGRE, true>(),
            (FrictionModel::Coulomb, NormalForce::Gravity) => self.interior::<COULOMB, false>(),
            (FrictionModel::Coulomb, NormalForce::Full) => self.interior::<COULOMB, true>(),
        }
        self.step_bit();
        std::mem::swap(&mut self.u, &mut self.u_next);
        self.exciter.advance(self.tau);
        self.time = (self.steps + 1) as f64 * self.tau;
        self.steps += 1;
        self.sensors.end_step(&self.v, self.inv_tau, self.simd);
        for i in 0..self.probes.count {
            let dv = self.v[self.probes.node[i]] - self.probes.velocity_before[i];
            self.probes.acceleration[i] = dv * self.inv_tau;
        }
    }

    /// Advances `n` steps.
    pub fn run_steps(&mut self, n: u64) {
        for _ in 0..n {
            self.step();
        }
    }

    /// Tension of segment j (nodes j, j+1) now, N.
    #[inline(always)]
    pub fn segment_tension(&self, j: usize) -> f64 {
        self.grid.seg_stiffness[j] * (self.u[j + 1] - self.u[j])
    }

    /// Normal force of an end node now (its tension is that of its one segment).
    #[inline(always)]
    fn end_normal(&self, p: usize, tension: f64) -> f64 {
        match self.normal_mode {
            NormalForce::Gravity => self.normal[p],
            NormalForce::Full => self.grid.full_normal(p, tension),
        }
    }

    /// Friction of an end node (scalar path), given the other forces on it.
    fn end_node_friction(&mut self, p: usize, other: f64, tension: f64) -> f64 {
        let v = self.v[p];
        let normal = self.end_normal(p, tension);
        let law = self.law_at(p);
        let f = match law.model {
            FrictionModel::Elastoplastic => {
                let mut z = self.friction[p];
                let f = law.elastoplastic(&mut z, v, normal, self.grid.mass[p]);
                self.friction[p] = z;
                f
            }
            FrictionModel::Paper => {
                let f = law.paper(v, normal);
                self.friction[p] = f;
                f
            }
            FrictionModel::Dahl => {
                let f = law.dahl(self.friction[p], v, normal);
                self.friction[p] = f;
                f
            }
            FrictionModel::Lugre => {
                let mut z = self.friction[p];
                let f = law.lugre(&mut z, v, normal, self.grid.mass[p]);
                self.friction[p] = z;
                f
            }
            FrictionModel::Coulomb => {
                let f = law.karnopp(v, other, normal, self.ca[p], self.cb[p]);
                self.friction[p] = f;
                f
            }
        };
        self.applied_friction[p] = f;
        f
    }

    fn step_top(&mut self) {
        let p = 0;
        let tension = self.segment_tension(0);
        let other_no_hook = tension + self.grid.axial_weight[0];
        let v_old = self.v[p];
        match self.top_drive {
            TopDrive::Force => {
                let command = self.exciter.value();
                let mut hook = self.hook_static + command;
                let mut f = self.end_node_friction(p, other_no_hook - hook, tension);
                let Some(mut envelope) = self.vibrator else {
                    let v_new = self.ca[p] * v_old + self.cb[p] * (other_no_hook - hook - f);
                    self.finish_node(p, v_old, v_new);
                    self.hook_load = hook;
                    self.top_accel = (self.v[p] - v_old) * self.inv_tau;
                    return;
                };
                // The actuator delivers what its envelope allows: v' = a - cb F.
                let cb = self.cb[p];
                let a = self.ca[p] * v_old + cb * (other_no_hook - self.hook_static - f);
                let delivered = envelope.limit(command, self.u[p], a, cb, self.tau);
                if delivered != command {
                    hook = self.hook_static + delivered;
                    if self.law_at(p).model == FrictionModel::Coulomb {
                        // Karnopp's stick decision depends on the applied force.
                        f = self.end_node_friction(p, other_no_hook - hook, tension);
                    }
                }
                let v_new = self.ca[p] * v_old + cb * (other_no_hook - hook - f);
                self.finish_node(p, v_old, v_new);
                envelope.record(self.u_next[p], v_new, delivered, self.tau);
                self.vibrator = Some(envelope);
                self.hook_load = hook;
            }
            TopDrive::Displacement => {
                // Prescribed motion: the hook supplies whatever force that takes.
                let mut next = self.exciter;
                next.advance(self.tau);
                let target = self.top_rest + next.value();
                let v_new = (target - self.u[p]) * self.inv_tau;
                let f = self.end_node_friction(p, other_no_hook - self.hook_load, tension);
                // v_new = ca v + cb (other - f - hook)  =>  hook.
                self.hook_load = other_no_hook - f - (v_new - self.ca[p] * v_old) / self.cb[p];
                self.finish_node(p, v_old, v_new);
            }
        }
        self.top_accel = (self.v[p] - v_old) * self.inv_tau;
    }

    fn step_bit(&mut self) {
        let p = self.grid.len() - 1;
        let tension = self.segment_tension(p - 1);
        let other = -tension + self.grid.axial_weight[p];
        let v_old = self.v[p];
        let f = self.end_node_friction(p, other, tension);
        let v_free = self.ca[p] * v_old + self.cb[p] * (other - f);
        let u_free = self.u[p] + self.tau * v_free;
        let rock_next = self.rock + self.tau * self.rop;
        let v_new = if u_free > rock_next {
            let v_contact = (rock_next - self.u[p]) * self.inv_tau;
            self.wob = (v_free - v_contact) / self.cb[p];
            v_contact
        } else {
            self.wob = 0.0;
            v_free
        };
        self.finish_node(p, v_old, v_new);
        self.rock = rock_next;
        self.rop = self.bit.rop(self.wob);
    }

    #[inline(always)]
    fn finish_node(&mut self, p: usize, v_old: f64, v_new: f64) {
        let a = (v_new - v_old) * self.inv_tau;
        self.sensors.block_sum_sq[p] += a * a;
        self.sensors.peak_abs[p] = self.sensors.peak_abs[p].max(a.abs());
        self.v[p] = v_new;
        self.u_next[p] = self.u[p] + self.tau * v_new;
    }

    /// The node loop, monomorphized per friction law and normal-force mode,
    /// and compiled for the baseline target, AVX2 and AVX-512, chosen at
    /// run time. Both use the same IEEE operations in the same order (Rust
    /// never contracts a * b + c into an FMA on its own), so they give
    /// bit-identical results; the other copies only have wider vectors.
    #[inline(always)]
    fn interior<const LAW: u8, const FULL: bool>(&mut self) {
        match self.simd {
            // SAFETY: `Simd::Avx512` and `Simd::Avx2` are only chosen when the
            // CPU reports those features (`Simd::detect`).
            #[cfg(target_arch = "x86_64")]
            Simd::Avx512 => unsafe { self.interior_avx512::<LAW, FULL>() },
            #[cfg(target_arch = "x86_64")]
            Simd::Avx2 => unsafe { self.interior_avx2::<LAW, FULL>() },
            _ => self.interior_baseline::<LAW, FULL>(),
        }
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx512f,avx512vl,avx512dq")]
    #[inline(never)]
    unsafe fn interior_avx512<const LAW: u8, const FULL: bool>(&mut self) {
        self.interior_zones::<LAW, FULL>();
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    #[inline(never)]
    unsafe fn interior_avx2<const LAW: u8, const FULL: bool>(&mut self) {
        self.interior_zones::<LAW, FULL>();
    }

    #[inline(never)]
    fn interior_baseline<const LAW: u8, const FULL: bool>(&mut self) {
        self.interior_zones::<LAW, FULL>();
    }

    /// The interior nodes: in one pass with the global law (no friction
    /// interval set: the default path), or zone by zone, each with its own
    /// coefficients (the same loop over a shorter range).
    #[inline(always)]
    fn interior_zones<const LAW: u8, const FULL: bool>(&mut self) {
        let n = self.grid.len();
        if n < 3 {
            return;
        }
        if self.zones.is_empty() {
            self.interior_body::<LAW, FULL>(1, n - 1, self.law);
            return;
        }
        for z in 0..self.zones.len() {
            let law = self.zones[z].law;
            let lo = self.zones[z].start.max(1);
            let hi = self
                .zones
                .get(z + 1)
                .map_or(n, |next| next.start)
                .min(n - 1);
            if lo < hi {
                self.interior_body::<LAW, FULL>(lo, hi, law);
            }
        }
    }

    /// The friction law node `p` feels.
    #[inline]
    fn law_at(&self, p: usize) -> FrictionLaw {
        match self.zones.iter().rposition(|z| z.start <= p) {
            Some(i) => self.zones[i].law,
            None => self.law,
        }
    }

    /// Nodes `lo..hi` (interior: `1 <= lo < hi <= n - 1`) with `law`.
    /// Written over equal-length slices so that bounds checks disappear and the
    /// loop vectorizes.
    #[inline(always)]
    fn interior_body<const LAW: u8, const FULL: bool>(
        &mut self,
        lo: usize,
        hi: usize,
        law: FrictionLaw,
    ) {
        let m = hi - lo;
        let tau = self.tau;
        let inv_tau = self.inv_tau;
        let r = lo..hi;
        let k_above = &self.grid.seg_stiffness[lo - 1..hi - 1];
        let k_below = &self.grid.seg_stiffness[r.clone()];
        let u_above = &self.u[lo - 1..hi - 1];
        let u_here = &self.u[r.clone()];
        let u_below = &self.u[lo + 1..hi + 1];
        let g = &self.grid.axial_weight[r.clone()];
        let ca = &self.ca[r.clone()];
        let cb = &self.cb[r.clone()];
        let normal = &self.normal[r.clone()];
        let (na, nb, nc) = (
            &self.grid.normal_a[r.clone()],
            &self.grid.normal_b[r.clone()],
            &self.grid.normal_c[r.clone()],
        );
        let mass = &self.grid.mass[r.clone()];
        let kept_damping = &self.node_damping[r.clone()];
        let u_next = &mut self.u_next[r.clone()];
        let v = &mut self.v[r.clone()];
        let fr = &mut self.friction[r.clone()];
        let applied = &mut self.applied_friction[r.clone()];
        // Only LuGre's damping makes the applied force differ from the state.
        let _ = &applied;
        let s2 = &mut self.sensors.block_sum_sq[r.clone()];
        let peak = &mut self.sensors.peak_abs[r];
        for i in 0..m {
            let vel = v[i];
            let u_i = u_here[i];
            let t_above = k_above[i] * (u_i - u_above[i]);
            let t_below = k_below[i] * (u_below[i] - u_i);
            let other = t_below - t_above + g[i];
            let n_i = if FULL {
                full_normal(na[i], nb[i], nc[i], 0.5 * (t_above + t_below))
            } else {
                normal[i]
            };
            let damping = || {
                if FULL {
                    law.node_damping(n_i, mass[i])
                } else {
                    kept_damping[i]
                }
            };
            let f = match LAW {
                SPRING_SLIDER => {
                    let f = law.spring_slider(&mut fr[i], vel, n_i, damping());
                    applied[i] = f;
                    f
                }
                ELASTOPLASTIC => {
                    let f = law.elastoplastic_damped(&mut fr[i], vel, n_i, damping());
                    applied[i] = f;
                    f
                }
                PAPER => {
                    let f = law.paper(vel, n_i);
                    fr[i] = f;
                    f
                }
                DAHL => {
                    let f = law.dahl(fr[i], vel, n_i);
                    fr[i] = f;
                    f
                }
                LUGRE => {
                    let f = law.lugre_damped(&mut fr[i], vel, n_i, damping());
                    applied[i] = f;
                    f
                }
                _ => {
                    let f = law.karnopp(vel, other, n_i, ca[i], cb[i]);
                    fr[i] = f;
                    f
                }
            };
            let v_new = ca[i] * vel + cb[i] * (other - f);
            let a = (v_new - vel) * inv_tau;
            s2[i] += a * a;
            peak[i] = peak[i].max(a.abs());
            v[i] = v_new;
            u_next[i] = u_i + tau * v_new;
        }
    }

    // ---- control inputs ----

    /// New excitation amplitude (N or m) and frequency (Hz), phase-continuous.
    pub fn set_excitation(&mut self, amplitude: f64, frequency: f64) {
        self.exciter.retune(amplitude, frequency);
    }

    /// A new nominal WOB (N): the driller resets the hook load by eq. (12)
    /// with the same static friction total.
    pub fn set_nominal_wob(&mut self, wob: f64) {
        self.hook_static += self.nominal_wob - wob;
        self.nominal_wob = wob;
    }

    /// The given constants of the bit's ROP law replace the current ones
    /// (`rop_coefficient` in m/s per kN^a, `wob_critical` in N); the others
    /// stay. Takes effect from the next step.
    pub fn set_bit_law(
        &mut self,
        rop_coefficient: Option<f64>,
        wob_critical: Option<f64>,
        wob_exponent: Option<f64>,
    ) {
        if let Some(k) = rop_coefficient {
            self.bit.rop_coefficient = k;
        }
        if let Some(w) = wob_critical {
            self.bit.wob_critical = w;
        }
        if let Some(a) = wob_exponent {
            self.bit.wob_exponent = a;
        }
    }

    /// The bit's ROP law now.
    pub fn bit_law(&self) -> BitSpec {
        self.bit
    }

    /// Room for `count` friction intervals, so that setting them later
    /// allocates nothing (each may add two zone boundaries).
    pub fn reserve_friction_intervals(&mut self, count: usize) {
        self.zones.reserve(1 + 2 * count);
    }

    /// The nodes whose MD lies in `[from_md, to_md]` (m) feel these wall
    /// friction coefficients from the next step on (other friction
    /// parameters stay; a later interval overrides an earlier one where they
    /// overlap). Normal forces, the static friction total and the hook load
    /// are not recomputed. Allocates nothing within the room reserved by
    /// [`Model::reserve_friction_intervals`].
    pub fn set_friction_interval(
        &mut self,
        from_md: f64,
        to_md: f64,
        mu_static: f64,
        mu_dynamic: f64,
    ) {
        let md = &self.grid.md;
        let n = md.len();
        let a = md.iter().position(|&m| m >= from_md).unwrap_or(n);
        let b = md.iter().rposition(|&m| m <= to_md).map_or(0, |i| i + 1);
        if a >= b {
            return;
        }
        if self.zones.is_empty() {
            self.zones.push(FrictionZone {
                start: 0,
                law: self.law,
            });
        }
        let new = self.law.with_coefficients(mu_static, mu_dynamic);
        for p in a..b {
            self.node_damping[p] = new.node_damping(self.normal[p], self.grid.mass[p]);
        }
        // What resumes at b, then every boundary in [a, b] goes.
        let resume = self.law_at(b);
        self.zones.retain(|z| z.start < a || z.start > b);
        let at = self.zones.partition_point(|z| z.start < a);
        self.zones.insert(at, FrictionZone { start: a, law: new });
        if b < n {
            self.zones.insert(
                at + 1,
                FrictionZone {
                    start: b,
                    law: resume,
                },
            );
        }
    }

    /// Whether every node's velocity is finite, in one pass (a sum is
    /// non-finite once any term is): a state that diverged spreads NaN to
    /// every output, so callers check this each tick or every few steps.
    pub fn state_is_finite(&self) -> bool {
        self.lane_sum(&self.v).is_finite() && self.u[0].is_finite()
    }

    /// [`lane_sum`] in the node loop's width (the same bits in every copy:
    /// the lanes are the eight partial sums whatever the vector width).
    pub fn lane_sum(&self, x: &[f64]) -> f64 {
        match self.simd {
            // SAFETY: `Simd::Avx512` and `Simd::Avx2` are only chosen when the
            // CPU reports those features (`Simd::detect`).
            #[cfg(target_arch = "x86_64")]
            Simd::Avx512 => unsafe { lane_sum_avx512(x) },
            #[cfg(target_arch = "x86_64")]
            Simd::Avx2 => unsafe { lane_sum_avx2(x) },
            _ => lane_sum(x),
        }
    }

    /// Where the state is not finite: the first node whose displacement or
    /// velocity is NaN or infinite, with its MD, m.
    pub fn divergence(&self) -> Option<Divergence> {
        let node =
            (0..self.u.len()).find(|&p| !(self.u[p].is_finite() && self.v[p].is_finite()))?;
        Some(Divergence {
            time_s: self.time(),
            step: self.steps(),
            node,
            md_m: self.grid.md[node],
        })
    }

    /// The wall friction coefficients node `p` feels now (static, dynamic).
    pub fn friction_coefficients(&self, p: usize) -> (f64, f64) {
        let law = self.law_at(p);
        (law.mu_static, law.mu_dynamic)
    }

    /// Moves the rock face `clearance` m below the bit: the bit is then off bottom.
    pub fn lift_off_bottom(&mut self, clearance: f64) {
        self.rock += clearance;
        self.rop = 0.0;
        self.wob = 0.0;
    }

    /// Nodes nearest to these MDs (m) are probed every step (at most
    /// [`MAX_PROBES`]; extra ones are ignored). Returns the node indices.
    pub fn set_probes(&mut self, mds: &[f64]) -> Vec<usize> {
        let count = mds.len().min(MAX_PROBES);
        let last = self.grid.len() - 1;
        for (i, &md) in mds.iter().take(count).enumerate() {
            let node = (md / self.grid.h).round().clamp(0.0, last as f64) as usize;
            self.probes.node[i] = node;
            self.probes.acceleration[i] = 0.0;
        }
        self.probes.count = count;
        self.probes.node[..count].to_vec()
    }

    /// The probed nodes now, in the order given to [`Model::set_probes`].
    pub fn probes(&self) -> impl Iterator<Item = ProbeReading> + '_ {
        (0..self.probes.count).map(|i| {
            let p = self.probes.node[i];
            ProbeReading {
                node: p,
                md: self.grid.md[p],
                displacement: self.u[p],
                velocity: self.v[p],
                acceleration: self.probes.acceleration[i],
            }
        })
    }

    /// Forces a compiled copy of the node loop (tests compare them).
    pub fn set_simd(&mut self, simd: Simd) {
        let best = Simd::detect();
        self.simd = match (simd, best) {
            (Simd::Baseline, _) => Simd::Baseline,
            (Simd::Avx2, Simd::Baseline) | (Simd::Avx512, Simd::Baseline) => Simd::Baseline,
            (Simd::Avx2, _) => Simd::Avx2,
            (Simd::Avx512, b) => b,
        };
    }

    /// Restarts peak and overall acceleration statistics (after a settle time).
    pub fn arm_sensors(&mut self) {
        self.sensors.arm();
    }

    /// Mutable access to the state (displacements, velocities) for set-ups
    /// such as mode-shape initial conditions in validation.
    pub fn state_mut(&mut self) -> (&mut [f64], &mut [f64]) {
        (&mut self.u, &mut self.v)
    }

    // ---- read-out ----

    /// What the surface and bit sensors read now.
    pub fn outputs(&self) -> Outputs {
        let bit = self.grid.len() - 1;
        Outputs {
            time: self.time,
            wob: self.wob,
            rop: self.rop,
            hook_load: self.hook_load,
            bit_depth: self.grid.md[bit] + self.u[bit],
            surface_acceleration: self.top_accel,
            surface_velocity: self.v[0],
            excitation: self.exciter.value(),
            phase: self.exciter.phase,
            off_bottom: self.wob == 0.0,
        }
    }

    pub fn grid(&self) -> &Grid {
        &self.grid
    }
    pub fn dt(&self) -> f64 {
        self.tau
    }
    /// The running-RMS window as built, s (the config's `rms_window_s`
    /// rounded to whole solver steps).
    pub fn rms_window_s(&self) -> f64 {
        self.sensors.window_steps() as f64 * self.tau
    }
    pub fn stability_limit(&self) -> f64 {
        self.stability_limit
    }
    pub fn time(&self) -> f64 {
        self.time
    }
    pub fn steps(&self) -> u64 {
        self.steps
    }
    pub fn nodes(&self) -> usize {
        self.grid.len()
    }
    /// Node displacements, m (downhole positive, from the initial reference).
    pub fn displacement(&self) -> &[f64] {
        &self.u
    }
    /// Node velocities at the last half step, m/s.
    pub fn velocity(&self) -> &[f64] {
        &self.v
    }
    /// Segment tensions now, N (tension positive).
    pub fn tensions(&self) -> impl Iterator<Item = f64> + '_ {
        (0..self.grid.len() - 1).map(|j| self.segment_tension(j))
    }
    /// Friction force each node felt in the last step, N (uphole positive).
    pub fn applied_friction(&self) -> &[f64] {
        match self.law.model {
            FrictionModel::Lugre | FrictionModel::Elastoplastic => &self.applied_friction,
            _ => &self.friction,
        }
    }
    pub fn sensors(&self) -> &Accelerometers {
        &self.sensors
    }
    pub fn exciter(&self) -> Exciter {
        self.exciter
    }
    /// The nominal WOB the hook load is set for, N.
    pub fn nominal_wob(&self) -> f64 {
        self.nominal_wob
    }
    /// Hook load constant part of eq. (12), N.
    pub fn hook_static(&self) -> f64 {
        self.hook_static
    }
    /// F_fs of eq. (12), N.
    pub fn static_friction_total(&self) -> f64 {
        self.static_friction_total
    }
    /// G_t of eq. (12), N.
    pub fn axial_weight_total(&self) -> f64 {
        self.axial_weight_total
    }
    /// The initial static equilibrium.
    pub fn initial_state(&self) -> &StaticState {
        &self.initial
    }
    /// The vibrator's envelope; `None` when it is an ideal force source.
    pub fn vibrator_spec(&self) -> Option<VibratorSpec> {
        self.vibrator.map(|e| e.spec())
    }
    /// Time each envelope limit bound and the peaks reached (`None`
    /// without an envelope).
    pub fn vibrator_saturation(&self) -> Option<VibratorSaturation> {
        self.vibrator.map(|e| e.saturation())
    }
    /// Stroke used, piston speed, force and power of the last step, and
    /// which limits bound (`None` without an envelope).
    pub fn vibrator_state(&self) -> Option<VibratorState> {
        self.vibrator.map(|e| e.state())
    }
    /// What the envelope did since the last call (binding flags of any
    /// step, the peak stroke), starting a new window; `None` without an
    /// envelope. The plant calls it once per tick.
    pub fn take_vibrator_window(&mut self) -> Option<VibratorWindow> {
        self.vibrator.as_mut().map(Envelope::take_window)
    }
    /// Characteristic impedance A sqrt(E rho) of the top section, N s/m:
    /// the force per unit velocity of a wave leaving the top.
    pub fn top_impedance(&self) -> f64 {
        self.top_impedance
    }
    /// Starts the vibrator's saturation counters afresh (no-op without an
    /// envelope).
    pub fn reset_vibrator_saturation(&mut self) {
        if let Some(e) = self.vibrator.as_mut() {
            e.reset_saturation();
        }
    }
    /// The vibrator's mount (the slow mean of the top's motion), m.
    pub fn vibrator_mount(&self) -> Option<f64> {
        self.vibrator.map(|e| e.mount())
    }
}

/// A model state that is no longer finite: when and where it was found.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Divergence {
    pub time_s: f64,
    pub step: u64,
    pub node: usize,
    pub md_m: f64,
}

impl std::fmt::Display for Divergence {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "the model diverged: node {} (MD {:.1} m) is not finite at step {} (t = {:.4} s); \
             a smaller dt or a less stiff friction law may help",
            self.node, self.md_m, self.step, self.time_s
        )
    }
}

/// Which compiled copy of the node loop runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Simd {
    /// The baseline target (SSE2 on x86_64).
    Baseline,
    /// AVX2, when the CPU has it.
    Avx2,
    /// AVX-512 (F, VL, DQ), when the CPU has it.
    Avx512,
}

impl Simd {
    /// Every copy the CPU runs, widest first (the first is [`Simd::detect`]).
    pub fn available() -> Vec<Simd> {
        let best = Simd::detect();
        [Simd::Avx512, Simd::Avx2, Simd::Baseline]
            .into_iter()
            .filter(|&s| match best {
                Simd::Avx512 => true,
                Simd::Avx2 => s != Simd::Avx512,
                Simd::Baseline => s == Simd::Baseline,
            })
            .collect()
    }

    /// The best the CPU offers.
    pub fn detect() -> Simd {
        #[cfg(target_arch = "x86_64")]
        {
            if std::is_x86_feature_detected!("avx512f")
                && std::is_x86_feature_detected!("avx512vl")
                && std::is_x86_feature_detected!("avx512dq")
            {
                return Simd::Avx512;
            }
            if std::is_x86_feature_detected!("avx2") {
                return Simd::Avx2;
            }
        }
        Simd::Baseline
    }
}

const DAHL: u8 = 0;
const LUGRE: u8 = 1;
const COULOMB: u8 = 2;
const ELASTOPLASTIC: u8 = 3;
const PAPER: u8 = 4;
/// Elastoplastic at breakaway ratio 1 ([`FrictionLaw::spring_slider`]).
const SPRING_SLIDER: u8 = 5;

/// The stuck elastoplastic contact is a spring `k = mu_d N / delta` to the
/// wall, so the leapfrog limit gains a term: `tau <= 2 / sqrt(max_p
/// (2 (k_above + k_below) + k_wall) / m_p)` (Gershgorin, as
/// [`Grid::stability_limit`]). Checked with the static normal forces (full
/// mode: those of the initial tensions, which move as the string does; at the
/// default 20 um and dt the paper's grid has a margin of about 100x in wall
/// stiffness). The contact damper is explicit too and is kept within
/// `2 zeta omega_wall tau <= 1`. Refuses a pre-sliding displacement that
/// breaks either, naming the smallest one that does not.
fn check_contact_stability(
    grid: &Grid,
    law: &FrictionLaw,
    initial: &StaticState,
    tau: f64,
) -> Result<(), ModelError> {
    let n = grid.len();
    let headroom = 4.0 / (tau * tau);
    let mut omega2_max: f64 = 0.0;
    let mut min_presliding: f64 = 0.0;
    let mut damping_max: f64 = 0.0;
    let zeta = law.contact_damping_ratio();
    for p in 0..n {
        let left = if p > 0 {
            grid.seg_stiffness[p - 1]
        } else {
            0.0
        };
        let right = if p + 1 < n {
            grid.seg_stiffness[p]
        } else {
            0.0
        };
        let normal = initial.normal[p];
        let axial = 2.0 * (left + right) / grid.mass[p];
        let wall = law.wall_stiffness(normal) / grid.mass[p];
        omega2_max = omega2_max.max(axial + wall);
        // delta >= mu_d N / (m (4 / tau^2 - axial)); the axial part alone is
        // already checked against eq. (23).
        let room = (headroom - axial).max(f64::MIN_POSITIVE);
        min_presliding = min_presliding.max(law.mu_dynamic * normal / (grid.mass[p] * room));
        // The explicit contact damper, sigma1 tau / m = 2 zeta omega_wall tau,
        // is kept at most 1: delta >= 4 zeta^2 tau^2 mu_d N / m.
        damping_max = damping_max.max(wall);
        min_presliding = min_presliding
            .max(4.0 * zeta * zeta * tau * tau * law.mu_dynamic * normal / grid.mass[p]);
    }
    let mut max_dt = 2.0 / omega2_max.sqrt();
    if zeta > 0.0 {
        max_dt = max_dt.min(1.0 / (2.0 * zeta * damping_max.sqrt()));
    }
    if tau > max_dt * (1.0 + 1e-12) {
        return Err(ModelError::ContactUnstable {
            presliding: law.presliding(),
            dt: tau,
            min_presliding,
            max_dt,
        });
    }
    Ok(())
}

/// The default step: `DEFAULT_COURANT` of the limit, rounded down to a
/// whole divisor of the real-time tick.
pub fn default_time_step(limit: f64) -> f64 {
    let target = DEFAULT_COURANT * limit;
    if target >= TICK {
        return target;
    }
    TICK / (TICK / target).ceil()
}

/// The sum of `x` in eight partial sums (independent adds, which the
/// compiler puts in vector lanes), then those eight and the remainder. A
/// plain `iter().sum()` is one chain of dependent adds, about 0.7 us for the
/// paper's 841 nodes: a sixth of a lockstep tick (`surfvib bench tick`), a
/// quarter of `simulate`. Not the same bits as the chained sum: use it for
/// checks and statistics, not for the state.
#[inline(always)]
pub fn lane_sum(x: &[f64]) -> f64 {
    let mut lanes = [0.0f64; 8];
    let chunks = x.chunks_exact(8);
    let rest: f64 = chunks.remainder().iter().sum();
    for c in chunks {
        for (l, v) in lanes.iter_mut().zip(c) {
            *l += v;
        }
    }
    lanes.iter().sum::<f64>() + rest
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx512vl,avx512dq")]
#[inline(never)]
unsafe fn lane_sum_avx512(x: &[f64]) -> f64 {
    lane_sum(x)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline(never)]
unsafe fn lane_sum_avx2(x: &[f64]) -> f64 {
    lane_sum(x)
}

#[cfg(test)]
mod tests {
    use super::*;
    use surfvib_shared::config::{Config, FrictionModel};

    #[test]
    fn kept_damping_follows_friction_intervals() {
        for model in [FrictionModel::Elastoplastic, FrictionModel::Lugre] {
            let mut cfg = Config::paper_default();
            cfg.friction.model = model;
            cfg.friction.lugre_damping_ratio = 0.5;
            let spec = ModelSpec::from_config(&cfg, None).unwrap();
            let mut m = Model::new(&spec).unwrap();
            m.set_friction_interval(1000.0, 2500.0, 0.5, 0.4);
            m.set_friction_interval(2000.0, 3000.0, 0.2, 0.1);
            let mut changed = 0;
            for p in 0..m.nodes() {
                let want = m.law_at(p).node_damping(m.normal[p], m.grid.mass[p]);
                assert_eq!(m.node_damping[p].to_bits(), want.to_bits(), "node {p}");
                if want != m.law.node_damping(m.normal[p], m.grid.mass[p]) {
                    changed += 1;
                }
            }
            assert!(changed > 300, "{model:?}: {changed} nodes changed");
        }
    }
}
