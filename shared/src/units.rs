//! Unit conversions used at the edges (CLI, config files, reports).
//!
//! Everything inside surfvib is SI (N, m, s, kg, rad). These helpers exist so
//! that a conversion is written once and named, never as a bare literal.

/// Standard gravity, m/s^2: the "g" of accelerometers and of Table 1.
pub const STANDARD_GRAVITY: f64 = 9.80665;

/// Newtons per kilonewton.
pub const N_PER_KN: f64 = 1000.0;

/// Seconds per hour.
pub const S_PER_H: f64 = 3600.0;

/// kN -> N.
pub fn kn_to_n(kn: f64) -> f64 {
    kn * N_PER_KN
}

/// N -> kN.
pub fn n_to_kn(n: f64) -> f64 {
    n / N_PER_KN
}

/// m/s -> m/h.
pub fn m_per_s_to_m_per_h(v: f64) -> f64 {
    v * S_PER_H
}

/// m/s^2 -> g.
pub fn m_per_s2_to_g(a: f64) -> f64 {
    a / STANDARD_GRAVITY
}

/// g -> m/s^2.
pub fn g_to_m_per_s2(g: f64) -> f64 {
    g * STANDARD_GRAVITY
}

/// Degrees -> radians.
pub fn deg_to_rad(d: f64) -> f64 {
    d.to_radians()
}

/// Radians -> degrees.
pub fn rad_to_deg(r: f64) -> f64 {
    r.to_degrees()
}

/// A build or dogleg rate given in deg/30 m -> rad/m.
pub fn deg_per_30m_to_rad_per_m(rate: f64) -> f64 {
    rate.to_radians() / 30.0
}

/// A rate in rad/m -> deg/30 m.
pub fn rad_per_m_to_deg_per_30m(rate: f64) -> f64 {
    rate.to_degrees() * 30.0
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_build_rate_round_trips() {
        // The paper's 0.0524 rad/30 m is 3.0023 deg/30 m.
        let r = 0.0524 / 30.0;
        assert!((rad_per_m_to_deg_per_30m(r) - 3.002_28).abs() < 1e-4);
        assert!((deg_per_30m_to_rad_per_m(rad_per_m_to_deg_per_30m(r)) - r).abs() < 1e-15);
    }

    #[test]
    fn one_g_is_standard_gravity() {
        assert_eq!(m_per_s2_to_g(STANDARD_GRAVITY), 1.0);
        assert_eq!(kn_to_n(n_to_kn(1234.5)), 1234.5);
        assert_eq!(m_per_s_to_m_per_h(1.0), 3600.0);
    }
}
