//! Well trajectory: the borehole centreline as a function of measured depth (MD).
//!
//! The soft-string model (paper eq. 5-10) needs, at every MD, the inclination
//! `alpha`, its rate `k_alpha`, the azimuth rate `k_phi` and the total bending
//! curvature `k_b`. This module turns survey stations (a CSV survey, or the
//! paper's planar build profile) into a continuous path that supplies them.
//!
//! # Why minimum curvature
//! Between two stations the hole is taken to be the circular arc tangent to
//! both station directions (the industry-standard minimum-curvature method).
//! It is the common method that is exact for the paper's constant-build
//! profile, so a survey sampled from that profile reproduces it, and each arc
//! has a constant, well-defined `k_b`. Every quantity is evaluated on the arc
//! itself rather than interpolated between stations, so position, tangent and
//! curvature stay consistent: the curvature is the exact derivative of the
//! tangent, and the tangent is the exact derivative of the position.
//!
//! # Conventions
//! - SI inside: metres and radians. Degrees appear only in the CSV and in
//!   error messages (which also use the CSV/TOML key names and units).
//! - Coordinates are north, east, down (NED) from the wellhead; TVD is
//!   positive downward.
//! - `inc` is measured from vertical: 0 is straight down, range `[0, pi]`.
//! - `azi` is clockwise from north seen from above and is reported in
//!   `[0, 2pi)`; constructors accept any finite azimuth and normalise it.
//!   Directions are handled as unit vectors, so 359 deg -> 1 deg is a 2 deg
//!   turn without special cases (a known bug class in torque-and-drag tools).
//! - MD starts at 0 at the surface; the first station must be at MD 0
//!   because the string hangs from the surface.
//! - `tangent` points downhole. `curvature = d tangent / d md` points to the
//!   centre of the arc, so in a build (inclination increasing) it has a
//!   negative (upward) down-component. `k_phi > 0` is a right (clockwise) turn.
//! - Where the hole is vertical the azimuth is undefined: we report the
//!   azimuth the hole takes as it leaves the vertical going downhole, set
//!   `k_phi = 0`, and give `k_alpha = +-k_b` as the one-sided rate (downhole
//!   side; at TD only the uphole side exists).

// One job per file: `survey` reads the CSV, `arc` is the minimum-curvature
// geometry of one interval, `error` says what is wrong with a survey or a
// profile. This file builds a path from stations and evaluates it.

mod arc;
mod error;
mod survey;

#[cfg(test)]
mod tests;

use std::f64::consts::PI;

use arc::{add, heading_azimuths, wrap_azimuth, Angles, Arc, Vec3};
pub use error::{StationRef, TrajectoryError};
use survey::{content_lines, parse_header, parse_row};

/// A dogleg within this (rad) of 180 deg has no defined arc plane: the two
/// directions are opposite and any half-circle between them fits.
const MIN_DOGLEG_GAP_TO_PI: f64 = 1e-6;
/// Profile builds steeper than this (170 deg) are split into two arcs, to keep
/// every arc well away from the ill-conditioned 180 deg dogleg.
const PROFILE_SPLIT_BUILD: f64 = 170.0 * PI / 180.0;

/// One survey station.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Station {
    /// Measured depth, m.
    pub md: f64,
    /// Inclination from vertical, rad, in `[0, pi]`.
    pub inc: f64,
    /// Azimuth clockwise from north, rad; a [`Trajectory`] stores it in `[0, 2pi)`.
    pub azi: f64,
}

/// The paper's planar profile: vertical to kickoff, constant build to landing, hold to TD.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ProfileSpec {
    /// MD where the build starts, m (`kickoff_md_m`).
    pub kickoff_md: f64,
    /// MD where the build ends, m (`landing_md_m`).
    pub landing_md: f64,
    /// Build rate, rad/m (`build_rate_deg_per_30m`; the paper: 0.0524 rad / 30 m).
    pub build_rate: f64,
    /// Total depth, m (`td_md_m`).
    pub td_md: f64,
    /// Azimuth of the well plane, rad (`azimuth_deg`).
    pub azimuth: f64,
}

/// A point on the path, interpolated by minimum curvature (each interval between stations is a circular arc).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PathPoint {
    /// Measured depth, m.
    pub md: f64,
    /// True vertical depth below the wellhead, m (positive down).
    pub tvd: f64,
    /// North coordinate, m.
    pub north: f64,
    /// East coordinate, m.
    pub east: f64,
    /// Inclination from vertical, rad, `[0, pi]`.
    pub inc: f64,
    /// Azimuth clockwise from north, rad, `[0, 2pi)`.
    pub azi: f64,
    /// Unit tangent (N, E, D), pointing downhole (increasing MD).
    pub tangent: [f64; 3],
    /// d(tangent)/d(md), 1/m: points to the centre of curvature, magnitude `k_b`.
    pub curvature: [f64; 3],
    /// d(inc)/d(md), rad/m.
    pub k_alpha: f64,
    /// d(azi)/d(md), rad/m (0 where the hole is vertical, sin(inc) < 1e-9).
    pub k_phi: f64,
    /// Total curvature |d tangent / d md| = sqrt(k_alpha^2 + k_phi^2 sin^2 inc), rad/m.
    pub k_b: f64,
}

/// The well path: stations plus what is needed to evaluate the arcs between them.
#[derive(Debug, Clone)]
pub struct Trajectory {
    stations: Vec<Station>,
    /// Cumulative (N, E, D) of each station.
    positions: Vec<Vec3>,
    /// One arc per interval: `arcs[i]` joins `stations[i]` and `stations[i + 1]`.
    arcs: Vec<Arc>,
    /// Per station, the azimuth to report where the hole is vertical.
    heading_azi: Vec<f64>,
}

impl Trajectory {
    /// Builds a trajectory from stations (SI, rad). The first station must be
    /// at MD 0, MD must increase strictly, `inc` must lie in `[0, pi]`; any
    /// finite azimuth is accepted and normalised into `[0, 2pi)`.
    pub fn from_stations(stations: Vec<Station>) -> Result<Trajectory, TrajectoryError> {
        let rows = stations
            .into_iter()
            .enumerate()
            .map(|(i, s)| (StationRef::Index(i), s))
            .collect();
        Self::build(rows)
    }

    /// Builds the paper's planar profile: stations at the surface, kickoff,
    /// landing and TD (the kickoff or TD station is skipped where it would
    /// duplicate another). A build steeper than 170 deg gets an extra station
    /// at its midpoint; the build is still one exact circular arc.
    pub fn from_profile(p: &ProfileSpec) -> Result<Trajectory, TrajectoryError> {
        check_profile(p)?;
        // The tolerance admits a build meant to reach exactly 180 deg that
        // rounding pushed an ulp above.
        let landing_inc = (p.build_rate * (p.landing_md - p.kickoff_md)).min(PI);
        let at = |md: f64, inc: f64| Station {
            md,
            inc,
            azi: p.azimuth,
        };
        let mut stations = vec![at(0.0, 0.0)];
        if p.kickoff_md > 0.0 {
            stations.push(at(p.kickoff_md, 0.0));
        }
        if landing_inc > PROFILE_SPLIT_BUILD {
            stations.push(at(0.5 * (p.kickoff_md + p.landing_md), 0.5 * landing_inc));
        }
        stations.push(at(p.landing_md, landing_inc));
        if p.td_md > p.landing_md {
            stations.push(at(p.td_md, landing_inc));
        }
        Self::from_stations(stations)
    }

    /// Parses a survey CSV. The first non-blank, non-`#` line is the header
    /// and must name md_m, inc_deg and azi_deg once each, in any order
    /// (whitespace around names and values is ignored). Every further
    /// non-blank, non-`#` line is a station, in degrees. CRLF is accepted.
    pub fn from_survey_csv(text: &str) -> Result<Trajectory, TrajectoryError> {
        let mut lines = content_lines(text);
        let (header_line, header) = lines.next().ok_or(TrajectoryError::MissingHeader)?;
        let columns = parse_header(header_line, header)?;
        let rows = lines
            .map(|(line, row)| Ok((StationRef::Line(line), parse_row(line, row, &columns)?)))
            .collect::<Result<Vec<_>, TrajectoryError>>()?;
        Self::build(rows)
    }

    /// The stations, with azimuths normalised into `[0, 2pi)`.
    pub fn stations(&self) -> &[Station] {
        &self.stations
    }

    /// MD of the last station, m.
    pub fn td(&self) -> f64 {
        self.stations[self.stations.len() - 1].md
    }

    /// The path at `md`, clamped to `[0, td]`; a NaN `md` gives NaN fields.
    /// O(log n) in the number of stations.
    pub fn point(&self, md: f64) -> PathPoint {
        let md = md.clamp(0.0, self.td());
        let (i, s) = self.locate(md);
        let arc = &self.arcs[i];
        let state = arc.state(s);
        let r = add(self.positions[i], state.offset);
        let k_b = arc.k_b();
        // Only at TD can a point sit at the end of its arc; there the
        // one-sided rates must be taken from the uphole side.
        let leaving = s < arc.dmd;
        let fallback_azi = self.heading_azi[if leaving { i } else { i + 1 }];
        let angles = Angles::of(state.tangent, state.curvature, k_b, leaving, fallback_azi);
        PathPoint {
            md,
            tvd: r[2],
            north: r[0],
            east: r[1],
            inc: angles.inc,
            azi: angles.azi,
            tangent: state.tangent,
            curvature: state.curvature,
            k_alpha: angles.k_alpha,
            k_phi: angles.k_phi,
            k_b,
        }
    }

    /// Vertical-depth difference tvd(md_b) - tvd(md_a) between two MDs
    /// (both clamped to `[0, td]`), exact on the minimum-curvature arcs: the
    /// integral of cos(inc) d(md).
    pub fn tvd_between(&self, md_a: f64, md_b: f64) -> f64 {
        self.position(md_b)[2] - self.position(md_a)[2]
    }

    fn build(rows: Vec<(StationRef, Station)>) -> Result<Trajectory, TrajectoryError> {
        validate(&rows)?;
        let stations: Vec<Station> = rows
            .iter()
            .map(|&(_, s)| Station {
                azi: wrap_azimuth(s.azi),
                ..s
            })
            .collect();
        let mut arcs = Vec::with_capacity(stations.len() - 1);
        for (pair, &(at, _)) in stations.windows(2).zip(&rows[1..]) {
            let arc = Arc::between(&pair[0], &pair[1]);
            if arc.beta > PI - MIN_DOGLEG_GAP_TO_PI {
                return Err(TrajectoryError::DoglegTooLarge {
                    at,
                    dogleg_deg: arc.beta.to_degrees(),
                });
            }
            arcs.push(arc);
        }
        let mut positions = Vec::with_capacity(stations.len());
        positions.push([0.0; 3]);
        for arc in &arcs {
            positions.push(add(positions[positions.len() - 1], arc.chord()));
        }
        let heading_azi = heading_azimuths(&stations);
        Ok(Trajectory {
            stations,
            positions,
            arcs,
            heading_azi,
        })
    }

    /// The interval holding `md` (already clamped) and the distance along it.
    /// A station's own MD belongs to the interval that starts there, so only
    /// TD is ever at the end of an arc.
    fn locate(&self, md: f64) -> (usize, f64) {
        let after = self.stations.partition_point(|s| s.md <= md);
        let i = after.saturating_sub(1).min(self.arcs.len() - 1);
        (i, md - self.stations[i].md)
    }

    fn position(&self, md: f64) -> Vec3 {
        let (i, s) = self.locate(md.clamp(0.0, self.td()));
        add(self.positions[i], self.arcs[i].state(s).offset)
    }
}

/// Checks each station and the MD sequence. Per-row problems are reported
/// before the station count so a one-row survey with a bad value names it.
fn validate(rows: &[(StationRef, Station)]) -> Result<(), TrajectoryError> {
    let mut previous: Option<f64> = None;
    for &(at, s) in rows {
        check_station(at, &s)?;
        match previous {
            None if s.md != 0.0 => return Err(TrajectoryError::FirstMdNotZero { at, md_m: s.md }),
            Some(p) if s.md <= p => {
                return Err(TrajectoryError::MdNotIncreasing {
                    at,
                    md_m: s.md,
                    previous_md_m: p,
                })
            }
            _ => {}
        }
        previous = Some(s.md);
    }
    if rows.len() < 2 {
        return Err(TrajectoryError::TooFewStations { found: rows.len() });
    }
    Ok(())
}

fn check_station(at: StationRef, s: &Station) -> Result<(), TrajectoryError> {
    let fields = [
        ("md_m", s.md, s.md),
        ("inc_deg", s.inc, s.inc.to_degrees()),
        ("azi_deg", s.azi, s.azi.to_degrees()),
    ];
    for (field, raw, value) in fields {
        if !raw.is_finite() {
            return Err(TrajectoryError::NonFinite { at, field, value });
        }
    }
    if !(0.0..=PI).contains(&s.inc) {
        return Err(TrajectoryError::InclinationOutOfRange {
            at,
            inc_deg: s.inc.to_degrees(),
        });
    }
    Ok(())
}

fn check_profile(p: &ProfileSpec) -> Result<(), TrajectoryError> {
    let rate_deg = rate_deg_per_30m(p.build_rate);
    let fields = [
        ("kickoff_md_m", p.kickoff_md, p.kickoff_md),
        ("landing_md_m", p.landing_md, p.landing_md),
        ("build_rate_deg_per_30m", p.build_rate, rate_deg),
        ("td_md_m", p.td_md, p.td_md),
        ("azimuth_deg", p.azimuth, p.azimuth.to_degrees()),
    ];
    for (field, raw, value) in fields {
        if !raw.is_finite() {
            return Err(TrajectoryError::ProfileNonFinite { field, value });
        }
    }
    if p.kickoff_md < 0.0 {
        return Err(TrajectoryError::KickoffNegative {
            kickoff_md_m: p.kickoff_md,
        });
    }
    if p.landing_md <= p.kickoff_md {
        return Err(TrajectoryError::KickoffNotAboveLanding {
            kickoff_md_m: p.kickoff_md,
            landing_md_m: p.landing_md,
        });
    }
    if p.td_md < p.landing_md {
        return Err(TrajectoryError::TdAboveLanding {
            td_md_m: p.td_md,
            landing_md_m: p.landing_md,
        });
    }
    if p.build_rate <= 0.0 {
        return Err(TrajectoryError::BuildRateNotPositive {
            build_rate_deg_per_30m: rate_deg,
        });
    }
    let build_length = p.landing_md - p.kickoff_md;
    let landing_inc = p.build_rate * build_length;
    if landing_inc > PI * (1.0 + 1e-12) {
        return Err(TrajectoryError::LandingInclinationTooLarge {
            landing_inc_deg: landing_inc.to_degrees(),
            build_rate_deg_per_30m: rate_deg,
            build_length_m: build_length,
        });
    }
    Ok(())
}

fn rate_deg_per_30m(rad_per_m: f64) -> f64 {
    rad_per_m.to_degrees() * 30.0
}
