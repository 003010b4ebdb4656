//! Spatial discretization of the string: nodes every h from the surface to
//! the bit, lumped masses, segment stiffnesses and per-cell weight integrals.
//!
//! Node p sits at MD `p h` and owns the cell `[(p - 1/2) h, (p + 1/2) h]`
//! clipped to the string, as in the paper's eq. (15). Cell integrals are taken
//! over the actual sections and the actual (minimum-curvature) path, so a
//! section change or a bend inside a cell is integrated, not sampled:
//!
//! - mass `A^p` (eq. 20) and axial weight `g^p` (eq. 21: exact, from TVD);
//! - the normal force coefficients of eq. (10): with T constant over a cell,
//!   `N_p = | T kappa_p + G_p |` where `kappa_p` is the integral of the
//!   curvature vector over the cell and `G_p` that of the buoyant weight's
//!   part normal to the hole. Hence `N_p = sqrt(a T^2 + b T + c)`.
//!
//! The sign of eq. (10) follows from geometry, not from the paper's eq. (7):
//! tension pulls the string towards the centre of curvature, so in a build
//! (where the centre is above the hole) tension lifts the pipe off the low
//! side and compression presses it on.

use super::spec::{ModelSpec, SectionSpec};
use super::trajectory::Trajectory;

/// Sub-intervals per cell for the normal-force integrals (midpoint rule).
const SUBSAMPLES: usize = 8;

/// The discretized string. All vectors are indexed by node (length `n`)
/// except the segment vectors (length `n - 1`, segment j joins nodes j, j+1).
#[derive(Debug, Clone)]
pub struct Grid {
    /// Effective space step, m (the requested dx rounded so nodes hit both ends).
    pub h: f64,
    /// Node MD, m.
    pub md: Vec<f64>,
    /// Length of each node's cell, m (h, or h/2 at the ends).
    pub cell_length: Vec<f64>,
    /// Lumped node mass, kg.
    pub mass: Vec<f64>,
    /// Segment axial stiffness EA/h (series over sections), N/m.
    pub seg_stiffness: Vec<f64>,
    /// Axial part of the buoyant weight in the cell, N (downhole positive).
    pub axial_weight: Vec<f64>,
    /// Gravity-only normal force in the cell, N: integral of w |g_perp|.
    pub gravity_normal: Vec<f64>,
    /// `a` of N = sqrt(a T^2 + b T + c), 1 (dimensionless: |kappa integral|^2).
    pub normal_a: Vec<f64>,
    /// `b` of N = sqrt(a T^2 + b T + c), N.
    pub normal_b: Vec<f64>,
    /// `c` of N = sqrt(a T^2 + b T + c), N^2.
    pub normal_c: Vec<f64>,
    /// Index of the section each node's MD falls in (0 = bottom section).
    pub section_of_node: Vec<usize>,
}

impl Grid {
    /// Discretizes `spec`'s string along its trajectory.
    pub fn new(spec: &ModelSpec) -> Grid {
        let length = spec.length();
        let segments = (length / spec.dx).round().max(1.0) as usize;
        let n = segments + 1;
        let h = length / segments as f64;
        let layout = SectionLayout::new(&spec.sections, length);
        let md: Vec<f64> = (0..n).map(|p| (p as f64 * h).min(length)).collect();

        let mut grid = Grid {
            h,
            md: md.clone(),
            cell_length: vec![0.0; n],
            mass: vec![0.0; n],
            seg_stiffness: vec![0.0; n - 1],
            axial_weight: vec![0.0; n],
            gravity_normal: vec![0.0; n],
            normal_a: vec![0.0; n],
            normal_b: vec![0.0; n],
            normal_c: vec![0.0; n],
            section_of_node: md.iter().map(|&s| layout.section_at(s)).collect(),
        };
        for j in 0..n - 1 {
            // Springs in series: h / EA_eff = sum of l_i / (E_i A_i).
            let compliance: f64 = layout
                .pieces(md[j], md[j + 1])
                .map(|(sec, a, b)| (b - a) / sec.axial_stiffness())
                .sum();
            grid.seg_stiffness[j] = 1.0 / compliance;
        }
        for (p, &node_md) in md.iter().enumerate() {
            let lo = (node_md - 0.5 * h).max(0.0);
            let hi = (node_md + 0.5 * h).min(length);
            grid.cell_length[p] = hi - lo;
            grid.fill_cell(p, lo, hi, &layout, &spec.trajectory, spec.mud_density);
        }
        grid
    }

    fn fill_cell(
        &mut self,
        p: usize,
        lo: f64,
        hi: f64,
        layout: &SectionLayout<'_>,
        path: &Trajectory,
        mud_density: f64,
    ) {
        let mut mass = 0.0;
        let mut axial = 0.0;
        let mut grav_normal = 0.0;
        let mut kappa = [0.0; 3];
        let mut g_perp = [0.0; 3];
        for (sec, a, b) in layout.pieces(lo, hi) {
            let w = sec.buoyant_weight_per_length(mud_density);
            mass += sec.mass_per_length() * (b - a);
            axial += w * path.tvd_between(a, b);
            let ds = (b - a) / SUBSAMPLES as f64;
            for k in 0..SUBSAMPLES {
                let pt = path.point(a + (k as f64 + 0.5) * ds);
                let t = pt.tangent;
                // Gravity's part normal to the hole: e_down - (e_down . t) t.
                let gn = [-t[2] * t[0], -t[2] * t[1], 1.0 - t[2] * t[2]];
                for i in 0..3 {
                    kappa[i] += pt.curvature[i] * ds;
                    g_perp[i] += w * gn[i] * ds;
                }
                grav_normal += w * norm(gn) * ds;
            }
        }
        self.mass[p] = mass;
        self.axial_weight[p] = axial;
        self.gravity_normal[p] = grav_normal;
        self.normal_a[p] = dot(kappa, kappa);
        self.normal_b[p] = 2.0 * dot(kappa, g_perp);
        self.normal_c[p] = dot(g_perp, g_perp);
    }

    /// Number of nodes.
    pub fn len(&self) -> usize {
        self.md.len()
    }

    /// Always false: a grid has at least two nodes.
    pub fn is_empty(&self) -> bool {
        self.md.is_empty()
    }

    /// Full eq. (10) normal force of node p's cell for a tension T (N, tension positive).
    #[inline(always)]
    pub fn full_normal(&self, p: usize, tension: f64) -> f64 {
        full_normal(
            self.normal_a[p],
            self.normal_b[p],
            self.normal_c[p],
            tension,
        )
    }

    /// Stability limit of the explicit scheme, s. For a uniform string this is
    /// eq. (23), h / sqrt(E/rho); in general the Gershgorin bound on the
    /// highest natural frequency of the lumped system, tau <= 2 / omega_max.
    pub fn stability_limit(&self) -> f64 {
        let n = self.len();
        let mut omega2_max: f64 = 0.0;
        for p in 0..n {
            let left = if p > 0 {
                self.seg_stiffness[p - 1]
            } else {
                0.0
            };
            let right = if p + 1 < n {
                self.seg_stiffness[p]
            } else {
                0.0
            };
            omega2_max = omega2_max.max(2.0 * (left + right) / self.mass[p]);
        }
        2.0 / omega2_max.sqrt()
    }

    /// Total buoyant weight of the string, N.
    pub fn buoyant_weight(&self, spec: &ModelSpec) -> f64 {
        spec.sections
            .iter()
            .map(|s| s.buoyant_weight_per_length(spec.mud_density) * s.length)
            .sum()
    }

    /// Axial component of the buoyant weight of the whole string, G_t of eq. (12), N.
    pub fn axial_weight_total(&self) -> f64 {
        self.axial_weight.iter().sum()
    }
}

/// N = sqrt(a T^2 + b T + c), clamped at zero against rounding.
#[inline(always)]
pub fn full_normal(a: f64, b: f64, c: f64, tension: f64) -> f64 {
    ((a * tension + b) * tension + c).max(0.0).sqrt()
}

fn dot(x: [f64; 3], y: [f64; 3]) -> f64 {
    x[0] * y[0] + x[1] * y[1] + x[2] * y[2]
}

fn norm(x: [f64; 3]) -> f64 {
    dot(x, x).sqrt()
}

/// Where each section lies along the string, measured from the surface.
struct SectionLayout<'a> {
    /// Sections from the bit up.
    sections: &'a [SectionSpec],
    /// MD of the bottom of each section (the bit is at `length`).
    bottom_md: Vec<f64>,
}

impl<'a> SectionLayout<'a> {
    fn new(sections: &'a [SectionSpec], length: f64) -> Self {
        let mut bottom = length;
        let bottom_md = sections
            .iter()
            .map(|s| {
                let b = bottom;
                bottom -= s.length;
                b
            })
            .collect();
        SectionLayout {
            sections,
            bottom_md,
        }
    }

    fn top_md(&self, i: usize) -> f64 {
        self.bottom_md[i] - self.sections[i].length
    }

    fn section_at(&self, md: f64) -> usize {
        (0..self.sections.len())
            .find(|&i| md >= self.top_md(i) - 1e-9)
            .unwrap_or(self.sections.len() - 1)
    }

    /// The pieces of [lo, hi] that lie in each section: (section, from, to).
    fn pieces(&self, lo: f64, hi: f64) -> impl Iterator<Item = (&'a SectionSpec, f64, f64)> + '_ {
        (0..self.sections.len()).filter_map(move |i| {
            let a = lo.max(self.top_md(i));
            let b = hi.min(self.bottom_md[i]);
            (b > a).then(|| (&self.sections[i], a, b))
        })
    }
}
