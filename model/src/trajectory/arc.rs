//! Minimum curvature: the circular arc between two stations, tangent to
//! both directions, and the small vector algebra it needs (NED, m).

use std::f64::consts::TAU;

use super::Station;

/// Doglegs below this (rad) are straight lines: the arc radius dMD/beta is
/// astronomically large and the plane of the arc is numerically undefined.
const STRAIGHT_DOGLEG: f64 = 1e-9;
/// Below this sin(inc) the hole is vertical and its azimuth is undefined.
const VERTICAL_SIN_INC: f64 = 1e-9;
/// Below this dogleg (rad) the ratio factor uses its series, because
/// tan(beta/2)/beta loses digits to cancellation.
const RF_SERIES_DOGLEG: f64 = 1e-4;

pub(super) type Vec3 = [f64; 3];

/// For each station, the azimuth to report where the hole is vertical and
/// straight: that of the next inclined station downhole (where the hole is
/// heading), else the last inclined one uphole, else the station's own.
pub(super) fn heading_azimuths(stations: &[Station]) -> Vec<f64> {
    let inclined = |s: &Station| s.inc.sin() >= VERTICAL_SIN_INC;
    let mut seen = None;
    let mut next: Vec<Option<f64>> = stations
        .iter()
        .rev()
        .map(|s| {
            if inclined(s) {
                seen = Some(s.azi);
            }
            seen
        })
        .collect();
    next.reverse();
    let mut previous = None;
    stations
        .iter()
        .zip(next)
        .map(|(s, next)| {
            if inclined(s) {
                previous = Some(s.azi);
            }
            next.or(previous).unwrap_or(s.azi)
        })
        .collect()
}

/// Into `[0, 2pi)`. `rem_euclid` alone can return 2pi for tiny negative input.
pub(super) fn wrap_azimuth(a: f64) -> f64 {
    let w = a.rem_euclid(TAU);
    if w >= TAU {
        0.0
    } else {
        w
    }
}

/// Unit tangent (N, E, D) of a direction given by inclination and azimuth.
pub(super) fn unit_tangent(inc: f64, azi: f64) -> Vec3 {
    let (si, ci) = inc.sin_cos();
    let (sa, ca) = azi.sin_cos();
    [si * ca, si * sa, ci]
}

/// Inclination, azimuth and their rates at a point, from tangent and curvature.
pub(super) struct Angles {
    pub(super) inc: f64,
    pub(super) azi: f64,
    pub(super) k_alpha: f64,
    pub(super) k_phi: f64,
}

impl Angles {
    pub(super) fn of(t: Vec3, c: Vec3, k_b: f64, leaving: bool, fallback_azi: f64) -> Angles {
        let h2 = t[0] * t[0] + t[1] * t[1];
        let sin_inc = h2.sqrt();
        // atan2 keeps precision near vertical where acos(t_z) loses half the digits.
        let inc = sin_inc.atan2(t[2]);
        if sin_inc < VERTICAL_SIN_INC {
            return Self::vertical(inc, t[2], c, k_b, leaving, fallback_azi);
        }
        Angles {
            inc,
            azi: wrap_azimuth(t[1].atan2(t[0])),
            // t_z = cos(inc), so d(t_z)/ds = -sin(inc) k_alpha.
            k_alpha: -c[2] / sin_inc,
            k_phi: (t[0] * c[1] - t[1] * c[0]) / h2,
        }
    }

    /// At a vertical point inc(s) has a kink (|inc| grows either way), so the
    /// rate is one-sided: leaving straight down increases inc at the full
    /// curvature, arriving at it decreases inc (mirrored for straight up).
    /// The curvature there is horizontal and points where the hole goes next.
    pub(super) fn vertical(
        inc: f64,
        t_z: f64,
        c: Vec3,
        k_b: f64,
        leaving: bool,
        fallback_azi: f64,
    ) -> Angles {
        let side = if leaving { 1.0 } else { -1.0 };
        let down = if t_z > 0.0 { 1.0 } else { -1.0 };
        let azi = if k_b > 0.0 {
            wrap_azimuth((side * c[1]).atan2(side * c[0]))
        } else {
            fallback_azi
        };
        Angles {
            inc,
            azi,
            k_alpha: side * down * k_b,
            k_phi: 0.0,
        }
    }
}

/// The circular arc between two stations, t(theta) = cos(theta) t1 + sin(theta) n
/// with theta = beta * s / dMD. This equals the slerp between t1 and t2 and is
/// written in the (t1, n) frame so the position and curvature follow from it by
/// exact integration and differentiation.
#[derive(Debug, Clone)]
pub(super) struct Arc {
    pub(super) t1: Vec3,
    pub(super) t2: Vec3,
    /// Unit vector in the plane of t1, t2, perpendicular to t1, towards t2.
    pub(super) n: Vec3,
    /// Dogleg, rad.
    pub(super) beta: f64,
    pub(super) dmd: f64,
}

/// Offset from the arc's start station, tangent and curvature at a point.
pub(super) struct ArcState {
    pub(super) offset: Vec3,
    pub(super) tangent: Vec3,
    pub(super) curvature: Vec3,
}

impl Arc {
    pub(super) fn between(a: &Station, b: &Station) -> Arc {
        let t1 = unit_tangent(a.inc, a.azi);
        let t2 = unit_tangent(b.inc, b.azi);
        let u = sub(t2, t1);
        // |t2 - t1| = 2 sin(beta/2), |t2 + t1| = 2 cos(beta/2): full precision
        // for tiny and near-180 doglegs, unlike acos(t1.t2). Equal to the
        // field-notes formula acos(cos dI - sin I1 sin I2 (1 - cos dA)).
        let beta = 2.0 * norm(u).atan2(norm(add(t2, t1)));
        let n = if beta < STRAIGHT_DOGLEG {
            [0.0; 3]
        } else {
            // Gram-Schmidt on t2 - t1 rather than (t2 - cos(beta) t1) / sin(beta),
            // which is the same vector but divides by a rounded sine.
            normalize(sub(u, scale(t1, dot(u, t1))))
        };
        Arc {
            t1,
            t2,
            n,
            beta,
            dmd: b.md - a.md,
        }
    }

    pub(super) fn is_straight(&self) -> bool {
        self.beta < STRAIGHT_DOGLEG
    }

    pub(super) fn k_b(&self) -> f64 {
        if self.is_straight() {
            0.0
        } else {
            self.beta / self.dmd
        }
    }

    /// Station-to-station offset by the standard ratio-factor form
    /// dMD/2 * RF * (t1 + t2), RF = (2/beta) tan(beta/2).
    pub(super) fn chord(&self) -> Vec3 {
        let rf = if self.beta < RF_SERIES_DOGLEG {
            1.0 + self.beta * self.beta / 12.0
        } else {
            2.0 / self.beta * (0.5 * self.beta).tan()
        };
        scale(add(self.t1, self.t2), 0.5 * self.dmd * rf)
    }

    /// The arc at distance `s` (0..=dMD) from its start.
    pub(super) fn state(&self, s: f64) -> ArcState {
        if self.is_straight() {
            return self.straight_state(s);
        }
        let theta = self.beta * s / self.dmd;
        let radius = self.dmd / self.beta;
        let (sin, cos) = theta.sin_cos();
        let half = (0.5 * theta).sin();
        ArcState {
            // 1 - cos(theta) written as 2 sin^2(theta/2) to avoid cancellation.
            offset: add(
                scale(self.t1, radius * sin),
                scale(self.n, 2.0 * radius * half * half),
            ),
            tangent: add(scale(self.t1, cos), scale(self.n, sin)),
            curvature: scale(add(scale(self.t1, -sin), scale(self.n, cos)), self.k_b()),
        }
    }

    /// The beta -> 0 limit of the arc to first order in beta, which ends
    /// exactly at the chord dMD/2 (t1 + t2) so stations stay continuous.
    pub(super) fn straight_state(&self, s: f64) -> ArcState {
        let f = s / self.dmd;
        let d = sub(self.t2, self.t1);
        ArcState {
            offset: add(scale(self.t1, s), scale(d, 0.5 * s * f)),
            tangent: normalize(add(self.t1, scale(d, f))),
            curvature: [0.0; 3],
        }
    }
}

pub(super) fn add(a: Vec3, b: Vec3) -> Vec3 {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

pub(super) fn sub(a: Vec3, b: Vec3) -> Vec3 {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

pub(super) fn scale(a: Vec3, k: f64) -> Vec3 {
    [a[0] * k, a[1] * k, a[2] * k]
}

pub(super) fn dot(a: Vec3, b: Vec3) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

pub(super) fn norm(a: Vec3) -> f64 {
    dot(a, a).sqrt()
}

pub(super) fn normalize(a: Vec3) -> Vec3 {
    scale(a, 1.0 / norm(a))
}
