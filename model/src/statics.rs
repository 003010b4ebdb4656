//! Static equilibrium under static friction (eq. 14) and the friction totals.
//!
//! The driller's hook load of eq. (12) is computed for a string that slacks
//! off onto the bit with friction at its static limit everywhere:
//! marching from the bit up, `T(L) = -WOB` and each node's balance
//! `0 = T_right - T_left + g_p - mu N_p` gives the segment tensions, the hook
//! load `F_top = G_t - WOB - F_fs`, and (integrating the strain) the initial
//! displacements with `u(L) = 0`. The march is the discrete balance the
//! solver uses, so the initial state is an exact equilibrium of the scheme.
//!
//! With the `full` normal force N depends on the tension it produces; each
//! node's balance is solved by a few fixed-point passes (the contraction factor
//! is `mu |kappa| h / 2`, far below one).

use super::grid::Grid;
use surfvib_shared::config::NormalForce;

/// The static state of the string for one friction coefficient.
#[derive(Debug, Clone)]
pub struct StaticState {
    /// Segment tensions, N (tension positive), length n - 1.
    pub tension: Vec<f64>,
    /// Normal force of each node's cell, N.
    pub normal: Vec<f64>,
    /// Friction of each node at the limit, N (uphole positive).
    pub friction: Vec<f64>,
    /// Node displacements with u(bit) = 0, m.
    pub displacement: Vec<f64>,
    /// Hook load, N.
    pub hook_load: f64,
    /// Total friction, N.
    pub friction_total: f64,
}

/// The node tension used for its normal force: the mean of its two segments.
#[inline(always)]
pub fn node_tension(tension: &[f64], p: usize) -> f64 {
    let n = tension.len() + 1;
    match p {
        0 => tension[0],
        _ if p == n - 1 => tension[p - 1],
        _ => 0.5 * (tension[p - 1] + tension[p]),
    }
}

/// Solves the slack-off equilibrium with friction coefficient `mu` and WOB `wob` (N).
pub fn slack_off(grid: &Grid, mode: NormalForce, mu: f64, wob: f64) -> StaticState {
    let n = grid.len();
    let mut tension = vec![0.0; n - 1];
    let mut normal = vec![0.0; n];
    let mut friction = vec![0.0; n];
    let normal_of = |p: usize, t: f64| match mode {
        NormalForce::Gravity => grid.gravity_normal[p],
        NormalForce::Full => grid.full_normal(p, t),
    };

    // Bit node: 0 = -T[n-2] + g - f - WOB, with its tension that of the segment above.
    let bit = n - 1;
    let mut t_above = -wob;
    for _ in 0..4 {
        let f = mu * normal_of(bit, t_above);
        t_above = grid.axial_weight[bit] - f - wob;
    }
    normal[bit] = normal_of(bit, t_above);
    friction[bit] = mu * normal[bit];
    tension[bit - 1] = grid.axial_weight[bit] - friction[bit] - wob;

    // Interior nodes: T[p-1] = T[p] + g_p - f_p, with N at the mean tension.
    for p in (1..bit).rev() {
        let below = tension[p];
        let mut above = below;
        for _ in 0..4 {
            let f = mu * normal_of(p, 0.5 * (above + below));
            above = below + grid.axial_weight[p] - f;
        }
        normal[p] = normal_of(p, 0.5 * (above + below));
        friction[p] = mu * normal[p];
        tension[p - 1] = below + grid.axial_weight[p] - friction[p];
    }

    // Top node: F_top = T[0] + g_0 - f_0.
    normal[0] = normal_of(0, tension[0]);
    friction[0] = mu * normal[0];
    let hook_load = tension[0] + grid.axial_weight[0] - friction[0];

    let mut displacement = vec![0.0; n];
    for j in (0..n - 1).rev() {
        displacement[j] = displacement[j + 1] - tension[j] / grid.seg_stiffness[j];
    }
    let friction_total = friction.iter().sum();
    StaticState {
        tension,
        normal,
        friction,
        displacement,
        hook_load,
        friction_total,
    }
}
