//! Wall friction laws, one node at a time.
//!
//! Sign convention: a friction force `f > 0` acts uphole, opposing downhole
//! (positive) motion; it enters a node's balance as `- f`.
//!
//! The bristle models (Dahl, LuGre) carry the friction force itself as their
//! state. Over one step the node velocity `v` is held fixed, which makes the
//! bristle ODE `dF/dt = K v (1 - F sgn(v) / F_c)` linear with the exact solution
//! `F' = F_ss + (F - F_ss) exp(-K |v| tau / F_c)`, `F_ss = sgn(v) F_c`.
//! That update is a convex combination of the old force and the steady one, so
//! `|F| <= F_c` holds and it is stable for any step; explicit Euler is not
//! (it overshoots once `K |v| tau / F_c > 1`). The exponential is replaced by
//! `1 / (1 + x + x^2/2 + x^3/6 + x^4/24)`: also in (0, 1] for every `x >= 0`
//! (so the same bound and stability hold), within 0.012 of `exp(-x)` everywhere
//! and O(x^5) for the small `x` of every practical step, and cheap enough for
//! the node loop (no libm call, vectorizes).
//!
//! With `K = mu_d F_n / delta` (delta: pre-sliding displacement) the exponent
//! is `x = (mu_d / mu) |v| tau / delta`, independent of the normal force, so a
//! node whose normal force is zero (vertical hole) simply carries no friction.
//!
//! Bristle models drift: under a bias force below breakaway plus any small
//! oscillation they creep without bound, because `dF/du` never vanishes below
//! the limit (Dupont, Hayward, Armstrong, Altpeter 2002, "Single state
//! elastoplastic friction models", IEEE TAC 47(5)). The elastoplastic law
//! ([`FrictionLaw::elastoplastic`], the default) is their fix, written in
//! force units with the same stiffness `k = mu_d F_n / delta`: purely elastic
//! (`dF = k du`) while the force along the motion is below `beta L`
//! (`beta` = `breakaway_ratio`, `L = mu(v) F_n` with the paper's mu_s/mu_d
//! switch at v_cri), `dF = k du (1 - alpha F/L)` between, with `alpha` rising
//! smoothly from 0 at `beta L` to 1 at `L`, and sliding at `L`. At `beta = 1`
//! it is the spring-slider (Jenkins element) `F' = clamp(F + k v tau, -L, L)`.
//!
//! The time step holds the node velocity `v_{k-1/2}` fixed, so `v tau` is
//! exactly the displacement `u_k - u_{k-1}` and the stuck contact is a linear
//! spring in the leapfrog scheme: stable while
//! `tau <= 2 / sqrt(max_p (2 (k_{p-1/2} + k_{p+1/2}) + k_wall,p) / m_p)`
//! (Gershgorin on the stiffness matrix; with `k_wall = 0` this is eq. (23)),
//! checked by [`super::Model::new`]. On the paper's grid at the default
//! 20 um and 0.5 ms the wall term is 1% of the axial one. The paper's printed
//! scheme ([`FrictionLaw::paper`]) has no state at all.

use super::spec::FrictionSpec;
use surfvib_shared::config::FrictionModel;

/// Precomputed constants of the selected law for a given time step.
#[derive(Debug, Clone, Copy)]
pub struct FrictionLaw {
    pub model: FrictionModel,
    pub mu_static: f64,
    pub mu_dynamic: f64,
    /// Dahl: switch speed, m/s.
    pub v_critical: f64,
    /// Dahl: bristle exponent per unit speed when mu = mu_static, s/m.
    x_per_speed_static: f64,
    /// Dahl: the same when mu = mu_dynamic, s/m.
    x_per_speed_dynamic: f64,
    /// LuGre: tau / delta, s/m.
    tau_over_delta: f64,
    /// LuGre: 1 / v_s^2.
    inv_stribeck2: f64,
    /// LuGre: sigma1 / sigma0 / tau = 2 zeta sqrt(m / sigma0) / tau needs the
    /// node's mass and normal force; this is 2 zeta / tau.
    lugre_damping: f64,
    /// LuGre: delta / mu_dynamic (so sigma0 = F_n / this).
    delta_over_mu_d: f64,
    /// Coulomb: Karnopp window, m/s.
    pub karnopp_window: f64,
    /// Pre-sliding displacement, m (to rebuild the constants for other
    /// coefficients, [`FrictionLaw::with_coefficients`]).
    presliding: f64,
    /// Elastoplastic: k tau per newton of normal force, mu_d tau / delta, s/m.
    stiffness_tau_per_normal: f64,
    /// Elastoplastic: breakaway ratio beta = z_ba / z_max, in (0, 1].
    pub breakaway_ratio: f64,
    /// Elastoplastic: 1 / (1 - beta) (0 for the spring-slider, beta = 1).
    inv_transition: f64,
    /// Elastoplastic: twice the contact damping ratio, 2 zeta (so that
    /// sigma1 = this * sqrt(k m)).
    contact_damping: f64,
}

/// exp(-x) for x >= 0 by the reciprocal of its Taylor polynomial: in (0, 1].
#[inline(always)]
pub fn decay(x: f64) -> f64 {
    1.0 / (1.0 + x * (1.0 + x * (0.5 + x * (1.0 / 6.0 + x * (1.0 / 24.0)))))
}

impl FrictionLaw {
    pub fn new(spec: &FrictionSpec, tau: f64) -> FrictionLaw {
        let tau_over_delta = tau / spec.presliding;
        FrictionLaw {
            model: spec.model,
            mu_static: spec.mu_static,
            mu_dynamic: spec.mu_dynamic,
            v_critical: spec.v_critical,
            x_per_speed_static: tau_over_delta * spec.mu_dynamic / spec.mu_static.max(1e-300),
            x_per_speed_dynamic: tau_over_delta,
            tau_over_delta,
            inv_stribeck2: 1.0 / (spec.stribeck_velocity * spec.stribeck_velocity),
            lugre_damping: 2.0 * spec.lugre_damping_ratio / tau,
            delta_over_mu_d: spec.presliding / spec.mu_dynamic.max(1e-300),
            karnopp_window: spec.karnopp_window,
            presliding: spec.presliding,
            stiffness_tau_per_normal: spec.mu_dynamic * tau / spec.presliding,
            breakaway_ratio: spec.breakaway_ratio,
            inv_transition: if spec.breakaway_ratio < 1.0 {
                1.0 / (1.0 - spec.breakaway_ratio)
            } else {
                0.0
            },
            contact_damping: 2.0 * spec.contact_damping_ratio,
        }
    }

    /// The tangential (wall) stiffness of a contact with normal force
    /// `normal`, N/m: k = mu_d N / delta (elastoplastic, and the small-motion
    /// stiffness of Dahl and LuGre).
    pub fn wall_stiffness(&self, normal: f64) -> f64 {
        self.mu_dynamic * normal / self.presliding
    }

    /// The pre-sliding displacement delta, m.
    pub fn presliding(&self) -> f64 {
        self.presliding
    }

    /// The elastoplastic contact damping ratio zeta.
    pub fn contact_damping_ratio(&self) -> f64 {
        0.5 * self.contact_damping
    }

    /// The same law with other static and dynamic coefficients (the
    /// constants that depend on them recomputed; everything else kept).
    pub fn with_coefficients(&self, mu_static: f64, mu_dynamic: f64) -> FrictionLaw {
        FrictionLaw {
            mu_static,
            mu_dynamic,
            x_per_speed_static: self.tau_over_delta * mu_dynamic / mu_static.max(1e-300),
            delta_over_mu_d: self.presliding / mu_dynamic.max(1e-300),
            stiffness_tau_per_normal: mu_dynamic * self.tau_over_delta,
            ..*self
        }
    }

    /// Dahl with the paper's static/dynamic switch: the new friction force for
    /// a node with normal force `normal` moving at `v` over the step.
    #[inline(always)]
    pub fn dahl(&self, force: f64, v: f64, normal: f64) -> f64 {
        let speed = v.abs();
        let slow = speed < self.v_critical;
        let mu = if slow {
            self.mu_static
        } else {
            self.mu_dynamic
        };
        let x_rate = if slow {
            self.x_per_speed_static
        } else {
            self.x_per_speed_dynamic
        };
        let steady = (mu * normal).copysign(v);
        steady + (force - steady) * decay(speed * x_rate)
    }

    /// The friction limit `L = mu(v) N` with the paper's switch: mu_s below
    /// v_cri, mu_d at and above.
    #[inline(always)]
    fn limit(&self, speed: f64, normal: f64) -> f64 {
        let mu = if speed < self.v_critical {
            self.mu_static
        } else {
            self.mu_dynamic
        };
        mu * normal
    }

    /// Elastoplastic friction (Dupont et al. 2002) of a node with normal
    /// force `normal` and mass `mass` that moved `v tau` over the step.
    /// `spring` is the contact's elastic force `k z` (N), updated in place;
    /// it never leaves `[-L, L]`, and with `beta = 1` it is exactly
    /// `clamp(F + k v tau, -L, L)`. Returns the force applied to the node:
    /// the spring force plus, while the contact is elastic, Dupont's
    /// `sigma1 dz/dt = sigma1 v`, `sigma1 = 2 zeta sqrt(k m)`, the total held
    /// within `[-L, L]` (the damper sits in parallel with the spring, both in
    /// series with the slider).
    #[inline(always)]
    pub fn elastoplastic(&self, spring: &mut f64, v: f64, normal: f64, mass: f64) -> f64 {
        self.elastoplastic_damped(spring, v, normal, self.contact_sigma1(normal, mass))
    }

    /// Dupont's contact damper coefficient `sigma1 = 2 zeta sqrt(k m)`,
    /// `k = mu_d N / delta`, N s/m. A node whose normal force does not move
    /// (gravity mode) can keep it: [`FrictionLaw::elastoplastic_damped`] with
    /// it gives the same bits as [`FrictionLaw::elastoplastic`], without the
    /// square root and division per step.
    #[inline(always)]
    pub fn contact_sigma1(&self, normal: f64, mass: f64) -> f64 {
        self.contact_damping * (self.mu_dynamic * normal * mass / self.presliding).sqrt()
    }

    /// [`FrictionLaw::elastoplastic`] given the node's
    /// [`FrictionLaw::contact_sigma1`].
    #[inline(always)]
    pub fn elastoplastic_damped(&self, spring: &mut f64, v: f64, normal: f64, sigma1: f64) -> f64 {
        let limit = self.limit(v.abs(), normal);
        let (new, elastic) = self.elastoplastic_spring(*spring, v, normal, limit);
        *spring = new;
        self.contact_total(new, elastic, sigma1, v, limit)
    }

    /// [`FrictionLaw::elastoplastic_damped`] for the spring-slider
    /// (`breakaway_ratio` 1, [`FrictionLaw::is_spring_slider`]), the default:
    /// the same operations without the transition branch, which a vectorized
    /// node loop cannot skip per lane and would otherwise compute (two
    /// divisions and a polynomial) and throw away for every node.
    #[inline(always)]
    pub fn spring_slider(&self, spring: &mut f64, v: f64, normal: f64, sigma1: f64) -> f64 {
        debug_assert!(self.is_spring_slider());
        let limit = self.limit(v.abs(), normal);
        let (new, elastic) = self.slider_spring(*spring, v, normal, limit);
        *spring = new;
        self.contact_total(new, elastic, sigma1, v, limit)
    }

    /// The per-node damping coefficient of this law for a node with a fixed
    /// normal force: [`FrictionLaw::contact_sigma1`] (elastoplastic),
    /// [`FrictionLaw::lugre_sigma1_ratio`] (LuGre), 0 for the others.
    pub fn node_damping(&self, normal: f64, mass: f64) -> f64 {
        match self.model {
            FrictionModel::Elastoplastic => self.contact_sigma1(normal, mass),
            FrictionModel::Lugre => self.lugre_sigma1_ratio(normal, mass),
            _ => 0.0,
        }
    }

    /// Whether the elastoplastic law is the spring-slider (no transition
    /// between breakaway and the limit).
    #[inline(always)]
    pub fn is_spring_slider(&self) -> bool {
        self.inv_transition == 0.0
    }

    /// Spring plus, while elastic, the damper, held within `[-L, L]` (the
    /// damper sits in parallel with the spring, both in series with the
    /// slider).
    #[inline(always)]
    fn contact_total(&self, spring: f64, elastic: bool, sigma1: f64, v: f64, limit: f64) -> f64 {
        let damper = if elastic { sigma1 * v } else { 0.0 };
        (spring + damper).max(-limit).min(limit)
    }

    /// The spring-slider's spring force after the step, and whether the
    /// step was elastic: `clamp(F + k v tau, -L, L)`.
    #[inline(always)]
    fn slider_spring(&self, force: f64, v: f64, normal: f64, limit: f64) -> (f64, bool) {
        let step = self.stiffness_tau_per_normal * normal * v; // k du, N
        let trial = force + step;
        let new = trial.max(-limit).min(limit);
        (new, new == trial)
    }

    /// The spring force after the step and whether the step was elastic.
    #[inline(always)]
    fn elastoplastic_spring(&self, force: f64, v: f64, normal: f64, limit: f64) -> (f64, bool) {
        if self.is_spring_slider() {
            return self.slider_spring(force, v, normal, limit);
        }
        let step = self.stiffness_tau_per_normal * normal * v; // k du, N
        let trial = force + step;
        // Along the motion: f0 now, f1 if the whole step were elastic.
        let s = if v < 0.0 { -1.0 } else { 1.0 };
        let f0 = force * s;
        let f1 = trial * s;
        let breakaway = self.breakaway_ratio * limit;
        // The part of the step beyond breakaway, in units of L, from r1 on.
        let start = f0.max(breakaway);
        let inv_limit = 1.0 / limit.max(f64::MIN_POSITIVE);
        let r1 = start * inv_limit;
        let g = (f1 - start).max(0.0) * inv_limit;
        // dr/dg = 1 - alpha(r) r with alpha frozen at the step's midpoint
        // (predicted): r2 = r1 e + (1 - e)/alpha, e = exp(-alpha g), written
        // without dividing by alpha (see `transition_gain`).
        let predicted = (r1 + g).min(1.0);
        let alpha = self.alpha(0.5 * (r1 + predicted));
        let x = alpha * g;
        let e = decay(x);
        let r2 = (e * (r1 + g * transition_gain(x))).min(1.0);
        let elastic = f1 <= breakaway;
        let along = if elastic { trial } else { s * r2 * limit };
        (along.max(-limit).min(limit), elastic)
    }

    /// Dupont's alpha over the transition `beta <= r <= 1` (r = F/L along
    /// the motion): 0 below, 1 above, the cubic smoothstep between (the same
    /// end values and zero end slopes as their half sine, within 0.01 of it,
    /// and no libm call in the node loop).
    #[inline(always)]
    fn alpha(&self, r: f64) -> f64 {
        let t = ((r - self.breakaway_ratio) * self.inv_transition).clamp(0.0, 1.0);
        t * t * (3.0 - 2.0 * t)
    }

    /// The paper's eqs. (15)-(18) as printed: `sgn(u_k - u_{k-1}) mu N`,
    /// mu_s below v_cri and mu_d above. No state: sgn(0) = 0, so a node at
    /// exact rest feels no friction and a creeping one the full static
    /// limit against its motion (it chatters instead of sticking).
    #[inline(always)]
    pub fn paper(&self, v: f64, normal: f64) -> f64 {
        let speed = v.abs();
        let f = self.limit(speed, normal).copysign(v);
        if v == 0.0 {
            0.0
        } else {
            f
        }
    }

    /// LuGre (Canudas de Wit 1995) with a Stribeck curve
    /// g(v) = F_c + (F_s - F_c) exp(-(v/v_s)^2). `bristle` is sigma0 z (N),
    /// updated in place; returns the friction force sigma0 z + sigma1 dz/dt.
    /// The Stribeck exponential uses [`decay`] too (within 0.012 (F_s - F_c)
    /// of the exact curve, the same shape, and no libm call in the node loop).
    #[inline(always)]
    pub fn lugre(&self, bristle: &mut f64, v: f64, normal: f64, mass: f64) -> f64 {
        self.lugre_damped(bristle, v, normal, self.lugre_sigma1_ratio(normal, mass))
    }

    /// LuGre's `sigma1 / sigma0` per step, `2 zeta sqrt(m / sigma0) / tau`
    /// (used only while damping is on and the normal force positive). Like
    /// [`FrictionLaw::contact_sigma1`] a node with a fixed normal force can
    /// keep it for [`FrictionLaw::lugre_damped`].
    #[inline(always)]
    pub fn lugre_sigma1_ratio(&self, normal: f64, mass: f64) -> f64 {
        let sigma0 = normal / self.delta_over_mu_d;
        self.lugre_damping * (mass / sigma0).sqrt()
    }

    /// [`FrictionLaw::lugre`] given the node's
    /// [`FrictionLaw::lugre_sigma1_ratio`].
    #[inline(always)]
    pub fn lugre_damped(&self, bristle: &mut f64, v: f64, normal: f64, ratio: f64) -> f64 {
        let speed = v.abs();
        let mu = self.mu_dynamic
            + (self.mu_static - self.mu_dynamic) * decay(v * v * self.inv_stribeck2);
        let steady = (mu * normal).copysign(v);
        let x = speed * self.tau_over_delta * self.mu_dynamic / mu.max(1e-300);
        let old = *bristle;
        let new = steady + (old - steady) * decay(x);
        *bristle = new;
        if self.lugre_damping > 0.0 && normal > 0.0 {
            // sigma1 dz/dt = (sigma1 / sigma0) dF0/dt, sigma1 = 2 zeta sqrt(m sigma0).
            new + ratio * (new - old)
        } else {
            new
        }
    }

    /// Coulomb with a Karnopp stick window. `other` is every other force on
    /// the node (N); `ca`, `cb` are the node's velocity-update coefficients
    /// (v' = ca v + cb (other - f)). Inside the window the node sticks when the
    /// static limit can hold it: the friction is whatever stops it this step.
    #[inline(always)]
    pub fn karnopp(&self, v: f64, other: f64, normal: f64, ca: f64, cb: f64) -> f64 {
        if v.abs() < self.karnopp_window {
            let hold = other + ca * v / cb;
            let limit = self.mu_static * normal;
            hold.clamp(-limit, limit)
        } else {
            (self.mu_dynamic * normal).copysign(v)
        }
    }
}

/// The `p(x)` of `decay(x) = 1 / (1 + x p(x))`. Since `(1 - e) / a = g p(x) e`
/// for `x = a g`, `e = decay(x)`, the update `e (r1 + g p(x))` solves
/// `dr/dg = 1 - a r` (with `decay` for `exp`) without dividing by `a`, and at
/// `a = 0` it is the elastic line `r1 + g`.
#[inline(always)]
fn transition_gain(x: f64) -> f64 {
    1.0 + x * (0.5 + x * (1.0 / 6.0 + x * (1.0 / 24.0)))
}

#[cfg(test)]
mod tests {
    use super::*;
    use surfvib_shared::config::NormalForce;

    fn spec(model: FrictionModel) -> FrictionSpec {
        FrictionSpec {
            model,
            normal_force: NormalForce::Gravity,
            mu_static: 0.3,
            mu_dynamic: 0.25,
            v_critical: 0.01,
            presliding: 1e-3,
            stribeck_velocity: 0.01,
            lugre_damping_ratio: 0.0,
            karnopp_window: 1e-4,
            breakaway_ratio: 1.0,
            contact_damping_ratio: 0.0,
        }
    }

    #[test]
    fn decay_is_a_bounded_approximation_of_exp() {
        let mut worst: f64 = 0.0;
        for i in 0..100_000 {
            let x = i as f64 * 1e-3;
            let d = decay(x);
            assert!(d > 0.0 && d <= 1.0, "decay({x}) = {d}");
            worst = worst.max((d - (-x).exp()).abs());
        }
        assert!(worst < 2e-2, "worst error {worst}");
        // Small arguments (every practical step) are essentially exact.
        assert!((decay(1e-2) - (-1e-2f64).exp()).abs() < 1e-12);
    }

    #[test]
    fn dahl_stays_bounded_for_any_step() {
        // A step a million times too long for explicit Euler.
        let law = FrictionLaw::new(&spec(FrictionModel::Dahl), 10.0);
        let normal = 1000.0;
        let mut f = 0.0;
        for k in 0..1000 {
            let v = if k % 2 == 0 { 5.0 } else { -3.0 };
            f = law.dahl(f, v, normal);
            assert!(f.abs() <= 0.3 * normal + 1e-9, "f = {f}");
        }
    }

    #[test]
    fn dahl_converges_to_coulomb_when_sliding() {
        let law = FrictionLaw::new(&spec(FrictionModel::Dahl), 1e-4);
        let mut f = 0.0;
        // 1 m/s for 0.1 s: 100 pre-sliding lengths.
        for _ in 0..1000 {
            f = law.dahl(f, 1.0, 1000.0);
        }
        assert!((f - 250.0).abs() < 1e-6, "f = {f}");
        for _ in 0..1000 {
            f = law.dahl(f, -1.0, 1000.0);
        }
        assert!((f + 250.0).abs() < 1e-6, "f = {f}");
    }

    #[test]
    fn dahl_matches_its_exact_solution_in_presliding() {
        // From rest, moving delta/10 at constant speed: F = Fc (1 - exp(-K s / Fc)).
        let tau = 1e-5;
        let law = FrictionLaw::new(&spec(FrictionModel::Dahl), tau);
        let (normal, v) = (1000.0, 0.005); // below v_critical: mu = mu_s
        let mut f = 0.0;
        let steps = 20;
        for _ in 0..steps {
            f = law.dahl(f, v, normal);
        }
        let fc = 0.3 * normal;
        let k = 0.25 * normal / 1e-3;
        let s = v * tau * steps as f64;
        let exact = fc * (1.0 - (-k * s / fc).exp());
        assert!((f - exact).abs() < 1e-9 * fc, "{f} vs {exact}");
    }

    #[test]
    fn lugre_has_a_stribeck_peak() {
        let law = FrictionLaw::new(&spec(FrictionModel::Lugre), 1e-4);
        let settle = |v: f64| {
            let mut z = 0.0;
            let mut f = 0.0;
            for _ in 0..100_000 {
                f = law.lugre(&mut z, v, 1000.0, 100.0);
            }
            f
        };
        let slow = settle(1e-3);
        let fast = settle(1.0);
        assert!((slow - 300.0).abs() < 1.0, "slow {slow}");
        assert!((fast - 250.0).abs() < 1e-6, "fast {fast}");
    }

    #[test]
    fn karnopp_holds_within_the_static_limit_and_slips_beyond() {
        let law = FrictionLaw::new(&spec(FrictionModel::Coulomb), 1e-4);
        let (ca, cb) = (1.0, 1e-6);
        // At rest with 200 N pushing: held (friction equals the push).
        assert_eq!(law.karnopp(0.0, 200.0, 1000.0, ca, cb), 200.0);
        // 400 N exceeds mu_s N = 300 N: friction saturates.
        assert_eq!(law.karnopp(0.0, 400.0, 1000.0, ca, cb), 300.0);
        // Sliding: dynamic, opposing motion.
        assert_eq!(law.karnopp(-0.5, 0.0, 1000.0, ca, cb), -250.0);
    }

    fn elastoplastic(ratio: f64) -> FrictionLaw {
        let mut sp = spec(FrictionModel::Elastoplastic);
        sp.presliding = 2e-5;
        sp.breakaway_ratio = ratio;
        FrictionLaw::new(&sp, 5e-4)
    }

    #[test]
    fn spring_slider_is_exactly_the_clamp() {
        let law = elastoplastic(1.0);
        let normal = 1000.0;
        let k_tau = 0.25 * 5e-4 / 2e-5 * normal;
        let mut spring = 0.0;
        for k in 0..200 {
            let v = 0.004 * ((k as f64) * 0.37).sin();
            let limit = if v.abs() < 0.01 { 300.0 } else { 250.0 };
            let want = (spring + k_tau * v).clamp(-limit, limit);
            let applied = law.elastoplastic(&mut spring, v, normal, 100.0);
            assert_eq!(spring, want);
            assert_eq!(applied, want, "no damping configured");
        }
    }

    /// The elastoplastic force as first written, with sigma1 formed inline
    /// (the reference the kept-sigma1 and spring-slider paths must match
    /// bit for bit).
    fn reference_elastoplastic(
        law: &FrictionLaw,
        spring: &mut f64,
        v: f64,
        normal: f64,
        mass: f64,
    ) -> f64 {
        let limit = law.limit(v.abs(), normal);
        let (new, elastic) = law.elastoplastic_spring(*spring, v, normal, limit);
        *spring = new;
        let sigma1 = law.contact_damping * (law.mu_dynamic * normal * mass / law.presliding).sqrt();
        let damper = if elastic { sigma1 * v } else { 0.0 };
        (new + damper).max(-limit).min(limit)
    }

    #[test]
    fn kept_sigma1_and_the_spring_slider_give_the_same_bits() {
        for ratio in [0.5, 1.0] {
            let mut sp = spec(FrictionModel::Elastoplastic);
            sp.presliding = 2e-5;
            sp.breakaway_ratio = ratio;
            sp.contact_damping_ratio = 0.5;
            let law = FrictionLaw::new(&sp, 5e-4);
            let (normal, mass) = (873.4, 121.7);
            let sigma1 = law.contact_sigma1(normal, mass);
            let (mut a, mut b, mut c) = (0.0, 0.0, 0.0);
            let mut elastic_steps = 0;
            for k in 0..5000 {
                // Sticking, slipping and reversing, at both sides of v_cri.
                let v = 0.02 * ((k as f64) * 0.011).sin() * ((k as f64) * 0.0007).cos();
                let want = reference_elastoplastic(&law, &mut a, v, normal, mass);
                let got = law.elastoplastic_damped(&mut b, v, normal, sigma1);
                assert_eq!((got.to_bits(), b.to_bits()), (want.to_bits(), a.to_bits()));
                if law.is_spring_slider() {
                    let slider = law.spring_slider(&mut c, v, normal, sigma1);
                    assert_eq!(
                        (slider.to_bits(), c.to_bits()),
                        (want.to_bits(), a.to_bits())
                    );
                }
                if want != a {
                    elastic_steps += 1;
                }
            }
            // The damper acted (the comparison covers it, not only the spring).
            assert!(elastic_steps > 100, "{ratio}: {elastic_steps}");
        }
    }

    #[test]
    fn kept_lugre_damping_gives_the_same_bits() {
        let mut sp = spec(FrictionModel::Lugre);
        sp.lugre_damping_ratio = 0.5;
        let law = FrictionLaw::new(&sp, 1e-4);
        for normal in [0.0, 873.4] {
            let mass = 121.7;
            let ratio = law.node_damping(normal, mass);
            let (mut a, mut b) = (0.0, 0.0);
            for k in 0..2000 {
                let v = 0.02 * ((k as f64) * 0.011).sin();
                // LuGre as first written, sigma1 / sigma0 formed inline.
                let speed = v.abs();
                let mu = law.mu_dynamic
                    + (law.mu_static - law.mu_dynamic) * decay(v * v * law.inv_stribeck2);
                let steady = (mu * normal).copysign(v);
                let x = speed * law.tau_over_delta * law.mu_dynamic / mu.max(1e-300);
                let old = a;
                let new = steady + (old - steady) * decay(x);
                a = new;
                let want = if normal > 0.0 {
                    let sigma0 = normal / law.delta_over_mu_d;
                    new + law.lugre_damping * (mass / sigma0).sqrt() * (new - old)
                } else {
                    new
                };
                let got = law.lugre_damped(&mut b, v, normal, ratio);
                assert_eq!((got.to_bits(), b.to_bits()), (want.to_bits(), a.to_bits()));
                if normal > 0.0 && k > 0 {
                    assert_ne!(want, new, "the damping acts");
                }
            }
        }
    }

    #[test]
    fn elastoplastic_never_leaves_the_limit() {
        for ratio in [0.2, 0.5, 0.9, 1.0] {
            let mut sp = spec(FrictionModel::Elastoplastic);
            sp.presliding = 2e-5;
            sp.breakaway_ratio = ratio;
            sp.contact_damping_ratio = 1.0;
            let law = FrictionLaw::new(&sp, 5e-4);
            let mut spring = 0.0;
            for k in 0..10_000 {
                let v = 0.05 * ((k as f64) * 0.013).sin() + if k % 7 == 0 { 1.0 } else { 0.0 };
                let f = law.elastoplastic(&mut spring, v, 1000.0, 100.0);
                assert!(
                    f.abs() <= 300.0 + 1e-9 && spring.abs() <= 300.0 + 1e-9,
                    "{ratio}: {f}"
                );
            }
        }
    }

    #[test]
    fn elastoplastic_transition_reaches_the_limit_smoothly() {
        // From rest, moving steadily below v_cri: elastic to beta L, then
        // creeping up to L, never past it.
        let law = elastoplastic(0.5);
        let mut spring = 0.0;
        let mut last = 0.0;
        for _ in 0..2000 {
            law.elastoplastic(&mut spring, 1e-4, 1000.0, 100.0);
            assert!(spring >= last && spring <= 300.0);
            last = spring;
        }
        // After 5 pre-sliding lengths it is within 0.3% of the limit (the
        // approach is exponential, as Dupont's z -> z_ss).
        assert!(spring > 299.0, "{spring}");
        // A 2 um step (k du = 25 N, below beta L = 150 N) is purely elastic.
        let mut s = 0.0;
        law.elastoplastic(&mut s, 0.2e-5 / 5e-4, 1000.0, 100.0);
        assert!((s - 0.25 * 1000.0 / 2e-5 * 0.2e-5).abs() < 1e-9, "{s}");
    }

    #[test]
    fn paper_scheme_has_no_stick_state() {
        let law = FrictionLaw::new(&spec(FrictionModel::Paper), 5e-4);
        assert_eq!(law.paper(0.0, 1000.0), 0.0);
        assert_eq!(law.paper(1e-9, 1000.0), 300.0);
        assert_eq!(law.paper(-0.02, 1000.0), -250.0);
    }
}
