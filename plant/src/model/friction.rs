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
        }
    }

    /// The same law with other static and dynamic coefficients (the
    /// constants that depend on them recomputed; everything else kept).
    pub fn with_coefficients(&self, mu_static: f64, mu_dynamic: f64) -> FrictionLaw {
        FrictionLaw {
            mu_static,
            mu_dynamic,
            x_per_speed_static: self.tau_over_delta * mu_dynamic / mu_static.max(1e-300),
            delta_over_mu_d: self.presliding / mu_dynamic.max(1e-300),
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

    /// LuGre (Canudas de Wit 1995) with a Stribeck curve
    /// g(v) = F_c + (F_s - F_c) exp(-(v/v_s)^2). `bristle` is sigma0 z (N),
    /// updated in place; returns the friction force sigma0 z + sigma1 dz/dt.
    /// The Stribeck exponential uses [`decay`] too (within 0.012 (F_s - F_c)
    /// of the exact curve, the same shape, and no libm call in the node loop).
    #[inline(always)]
    pub fn lugre(&self, bristle: &mut f64, v: f64, normal: f64, mass: f64) -> f64 {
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
            let sigma0 = normal / self.delta_over_mu_d;
            new + self.lugre_damping * (mass / sigma0).sqrt() * (new - old)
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
}
