//! Well trajectory (placeholder; being written).

/// A point on the well path, interpolated by minimum curvature.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PathPoint {
    pub md: f64,
    pub tvd: f64,
    pub north: f64,
    pub east: f64,
    pub inc: f64,
    pub azi: f64,
    pub tangent: [f64; 3],
    pub curvature: [f64; 3],
    pub k_alpha: f64,
    pub k_phi: f64,
    pub k_b: f64,
}
