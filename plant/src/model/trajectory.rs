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

use std::f64::consts::{PI, TAU};
use std::fmt;

use surfvib_shared::checks::shown_rounded;

/// Doglegs below this (rad) are straight lines: the arc radius dMD/beta is
/// astronomically large and the plane of the arc is numerically undefined.
const STRAIGHT_DOGLEG: f64 = 1e-9;
/// Below this sin(inc) the hole is vertical and its azimuth is undefined.
const VERTICAL_SIN_INC: f64 = 1e-9;
/// Below this dogleg (rad) the ratio factor uses its series, because
/// tan(beta/2)/beta loses digits to cancellation.
const RF_SERIES_DOGLEG: f64 = 1e-4;
/// A dogleg within this (rad) of 180 deg has no defined arc plane: the two
/// directions are opposite and any half-circle between them fits.
const MIN_DOGLEG_GAP_TO_PI: f64 = 1e-6;
/// Profile builds steeper than this (170 deg) are split into two arcs, to keep
/// every arc well away from the ill-conditioned 180 deg dogleg.
const PROFILE_SPLIT_BUILD: f64 = 170.0 * PI / 180.0;
/// The survey CSV columns, in their canonical order.
const COLUMNS: [&str; 3] = ["md_m", "inc_deg", "azi_deg"];
const HEADER_TEXT: &str = "md_m,inc_deg,azi_deg";

type Vec3 = [f64; 3];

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

/// Where a bad station came from, so messages can point at it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StationRef {
    /// 1-based line number in the survey CSV text.
    Line(usize),
    /// 0-based index into the `Vec<Station>` given to [`Trajectory::from_stations`].
    Index(usize),
}

impl fmt::Display for StationRef {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Line(line) => write!(f, "survey line {line}"),
            Self::Index(index) => write!(f, "station index {index}"),
        }
    }
}

/// Why a trajectory could not be built. Values are reported in the units of
/// the field named (degrees, deg/30 m, m), as a user wrote them.
#[derive(Debug, Clone, PartialEq)]
pub enum TrajectoryError {
    /// The survey text is empty or holds only blank and `#` comment lines.
    MissingHeader,
    /// The header row does not name each of md_m, inc_deg, azi_deg exactly once.
    BadHeader {
        /// 1-based line of the header.
        line: usize,
        /// The header row as found (trimmed).
        found: String,
    },
    /// The header row has the three required columns plus others.
    ExtraColumns {
        /// 1-based line of the header.
        line: usize,
        /// The unexpected column names.
        names: Vec<String>,
    },
    /// A data row does not have exactly three values.
    WrongFieldCount {
        /// 1-based line of the row.
        line: usize,
        /// Values required per row.
        expected: usize,
        /// Values found in the row.
        found: usize,
    },
    /// A CSV value does not parse as a number.
    NotANumber {
        /// 1-based line of the row.
        line: usize,
        /// Column name.
        field: &'static str,
        /// The text found.
        text: String,
    },
    /// A value is NaN or infinite.
    NonFinite {
        /// The offending station.
        at: StationRef,
        /// Field name (md_m, inc_deg or azi_deg).
        field: &'static str,
        /// The value, in the field's unit.
        value: f64,
    },
    /// Inclination outside [0, 180] deg.
    InclinationOutOfRange {
        /// The offending station.
        at: StationRef,
        /// The inclination, deg.
        inc_deg: f64,
    },
    /// The first station is not at MD 0 (the string starts at the surface).
    FirstMdNotZero {
        /// The first station.
        at: StationRef,
        /// Its MD, m.
        md_m: f64,
    },
    /// A station's MD is not greater than the previous one.
    MdNotIncreasing {
        /// The offending station.
        at: StationRef,
        /// Its MD, m.
        md_m: f64,
        /// The previous station's MD, m.
        previous_md_m: f64,
    },
    /// Two consecutive stations point in (nearly) opposite directions, so the
    /// plane of the arc between them is undefined.
    DoglegTooLarge {
        /// The second station of the interval.
        at: StationRef,
        /// The dogleg, deg.
        dogleg_deg: f64,
    },
    /// Fewer than two stations.
    TooFewStations {
        /// Stations found.
        found: usize,
    },
    /// A profile value is NaN or infinite.
    ProfileNonFinite {
        /// TOML key name.
        field: &'static str,
        /// The value, in the key's unit.
        value: f64,
    },
    /// kickoff_md_m < 0.
    KickoffNegative {
        /// Kickoff MD, m.
        kickoff_md_m: f64,
    },
    /// kickoff_md_m >= landing_md_m.
    KickoffNotAboveLanding {
        /// Kickoff MD, m.
        kickoff_md_m: f64,
        /// Landing MD, m.
        landing_md_m: f64,
    },
    /// td_md_m < landing_md_m.
    TdAboveLanding {
        /// TD, m.
        td_md_m: f64,
        /// Landing MD, m.
        landing_md_m: f64,
    },
    /// build_rate_deg_per_30m <= 0.
    BuildRateNotPositive {
        /// Build rate, deg/30 m.
        build_rate_deg_per_30m: f64,
    },
    /// The build would end above 180 deg inclination.
    LandingInclinationTooLarge {
        /// Landing inclination the profile implies, deg.
        landing_inc_deg: f64,
        /// Build rate, deg/30 m.
        build_rate_deg_per_30m: f64,
        /// landing_md_m - kickoff_md_m, m.
        build_length_m: f64,
    },
}

impl fmt::Display for TrajectoryError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::MissingHeader => write!(
                f,
                "survey: no header row (the text is empty or holds only blank and '#' lines); \
                 expected {HEADER_TEXT}"
            ),
            Self::BadHeader { line, found } => {
                write!(f, "survey line {line}: header must be {HEADER_TEXT}, found {found:?}")
            }
            Self::ExtraColumns { line, names } => write!(
                f,
                "survey line {line}: unexpected column(s) {names:?} in header \
                 (only {HEADER_TEXT} are allowed)"
            ),
            Self::WrongFieldCount { line, expected, found } => {
                write!(f, "survey line {line}: expected {expected} values, found {found}")
            }
            Self::NotANumber { line, field, text } => {
                write!(f, "survey line {line}: {field} = {text:?} is not a number")
            }
            Self::NonFinite { at, field, value } => {
                write!(f, "{at}: {field} = {value} is not finite (NaN and infinity are not allowed)")
            }
            Self::InclinationOutOfRange { at, inc_deg } => write!(
                f,
                "{at}: inc_deg = {} is outside [0, 180] (inclination is measured from vertical)",
                shown_rounded(*inc_deg)
            ),
            Self::FirstMdNotZero { at, md_m } => write!(
                f,
                "{at}: md_m = {} for the first station must be 0 (the string starts at the surface)",
                shown_rounded(*md_m)
            ),
            Self::MdNotIncreasing { at, md_m, previous_md_m } => write!(
                f,
                "{at}: md_m = {} is not greater than the previous station's {} \
                 (measured depth must increase strictly)",
                shown_rounded(*md_m),
                shown_rounded(*previous_md_m)
            ),
            Self::DoglegTooLarge { at, dogleg_deg } => write!(
                f,
                "{at}: dogleg of {} deg from the previous station leaves the arc's plane undefined \
                 (must be less than 180 deg; add an intermediate station)",
                shown_rounded(*dogleg_deg)
            ),
            Self::TooFewStations { found } => {
                write!(f, "trajectory: found {found} station(s), at least 2 are required")
            }
            Self::ProfileNonFinite { field, value } => write!(
                f,
                "profile: {field} = {value} is not finite (NaN and infinity are not allowed)"
            ),
            Self::KickoffNegative { kickoff_md_m } => {
                write!(f, "profile: kickoff_md_m = {} must be at least 0", shown_rounded(*kickoff_md_m))
            }
            Self::KickoffNotAboveLanding { kickoff_md_m, landing_md_m } => write!(
                f,
                "profile: kickoff_md_m = {} must be less than landing_md_m = {}",
                shown_rounded(*kickoff_md_m),
                shown_rounded(*landing_md_m)
            ),
            Self::TdAboveLanding { td_md_m, landing_md_m } => write!(
                f,
                "profile: td_md_m = {} must be at least landing_md_m = {}",
                shown_rounded(*td_md_m),
                shown_rounded(*landing_md_m)
            ),
            Self::BuildRateNotPositive { build_rate_deg_per_30m } => write!(
                f,
                "profile: build_rate_deg_per_30m = {} must be greater than 0",
                shown_rounded(*build_rate_deg_per_30m)
            ),
            Self::LandingInclinationTooLarge {
                landing_inc_deg,
                build_rate_deg_per_30m,
                build_length_m,
            } => write!(
                f,
                "profile: landing inclination of {} deg (build_rate_deg_per_30m = {} over \
                 landing_md_m - kickoff_md_m = {} m) exceeds 180 deg",
                shown_rounded(*landing_inc_deg),
                shown_rounded(*build_rate_deg_per_30m),
                shown_rounded(*build_length_m)
            ),
        }
    }
}

impl std::error::Error for TrajectoryError {}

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

/// Numbered (1-based), trimmed lines that carry content: not blank, not `#`.
fn content_lines(text: &str) -> impl Iterator<Item = (usize, &str)> {
    // Spreadsheet exports often start with a byte-order mark.
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    text.lines()
        .enumerate()
        .map(|(i, l)| (i + 1, l.trim()))
        .filter(|(_, l)| !l.is_empty() && !l.starts_with('#'))
}

/// For each of md, inc, azi (in [`COLUMNS`] order), its position in a row.
fn parse_header(line: usize, text: &str) -> Result<[usize; 3], TrajectoryError> {
    let names: Vec<&str> = text.split(',').map(str::trim).collect();
    let mut index = [0; 3];
    for (slot, column) in index.iter_mut().zip(COLUMNS) {
        let mut hits = names.iter().enumerate().filter(|(_, n)| **n == column);
        match (hits.next(), hits.next()) {
            (Some((i, _)), None) => *slot = i,
            _ => {
                return Err(TrajectoryError::BadHeader {
                    line,
                    found: text.to_string(),
                })
            }
        }
    }
    let extra: Vec<String> = names
        .iter()
        .filter(|n| !COLUMNS.contains(n))
        .map(|n| n.to_string())
        .collect();
    if !extra.is_empty() {
        return Err(TrajectoryError::ExtraColumns { line, names: extra });
    }
    Ok(index)
}

fn parse_row(line: usize, text: &str, columns: &[usize; 3]) -> Result<Station, TrajectoryError> {
    let values: Vec<&str> = text.split(',').map(str::trim).collect();
    if values.len() != COLUMNS.len() {
        return Err(TrajectoryError::WrongFieldCount {
            line,
            expected: COLUMNS.len(),
            found: values.len(),
        });
    }
    let mut v = [0.0; 3];
    for ((slot, field), &column) in v.iter_mut().zip(COLUMNS).zip(columns) {
        *slot = parse_value(line, field, values[column])?;
    }
    let [md, inc_deg, azi_deg] = v;
    // Checked in degrees, as written, so 180 is accepted even though
    // 180.to_radians() may land an ulp above pi (clamped below).
    if !(0.0..=180.0).contains(&inc_deg) {
        return Err(TrajectoryError::InclinationOutOfRange {
            at: StationRef::Line(line),
            inc_deg,
        });
    }
    Ok(Station {
        md,
        inc: inc_deg.to_radians().min(PI),
        azi: azi_deg.to_radians(),
    })
}

fn parse_value(line: usize, field: &'static str, text: &str) -> Result<f64, TrajectoryError> {
    let value: f64 = text.parse().map_err(|_| TrajectoryError::NotANumber {
        line,
        field,
        text: text.to_string(),
    })?;
    // Rust parses "nan" and "inf"; they are numbers, but not usable ones.
    if !value.is_finite() {
        return Err(TrajectoryError::NonFinite {
            at: StationRef::Line(line),
            field,
            value,
        });
    }
    Ok(value)
}

/// For each station, the azimuth to report where the hole is vertical and
/// straight: that of the next inclined station downhole (where the hole is
/// heading), else the last inclined one uphole, else the station's own.
fn heading_azimuths(stations: &[Station]) -> Vec<f64> {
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
fn wrap_azimuth(a: f64) -> f64 {
    let w = a.rem_euclid(TAU);
    if w >= TAU {
        0.0
    } else {
        w
    }
}

/// Unit tangent (N, E, D) of a direction given by inclination and azimuth.
fn unit_tangent(inc: f64, azi: f64) -> Vec3 {
    let (si, ci) = inc.sin_cos();
    let (sa, ca) = azi.sin_cos();
    [si * ca, si * sa, ci]
}

/// Inclination, azimuth and their rates at a point, from tangent and curvature.
struct Angles {
    inc: f64,
    azi: f64,
    k_alpha: f64,
    k_phi: f64,
}

impl Angles {
    fn of(t: Vec3, c: Vec3, k_b: f64, leaving: bool, fallback_azi: f64) -> Angles {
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
    fn vertical(inc: f64, t_z: f64, c: Vec3, k_b: f64, leaving: bool, fallback_azi: f64) -> Angles {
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
struct Arc {
    t1: Vec3,
    t2: Vec3,
    /// Unit vector in the plane of t1, t2, perpendicular to t1, towards t2.
    n: Vec3,
    /// Dogleg, rad.
    beta: f64,
    dmd: f64,
}

/// Offset from the arc's start station, tangent and curvature at a point.
struct ArcState {
    offset: Vec3,
    tangent: Vec3,
    curvature: Vec3,
}

impl Arc {
    fn between(a: &Station, b: &Station) -> Arc {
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

    fn is_straight(&self) -> bool {
        self.beta < STRAIGHT_DOGLEG
    }

    fn k_b(&self) -> f64 {
        if self.is_straight() {
            0.0
        } else {
            self.beta / self.dmd
        }
    }

    /// Station-to-station offset by the standard ratio-factor form
    /// dMD/2 * RF * (t1 + t2), RF = (2/beta) tan(beta/2).
    fn chord(&self) -> Vec3 {
        let rf = if self.beta < RF_SERIES_DOGLEG {
            1.0 + self.beta * self.beta / 12.0
        } else {
            2.0 / self.beta * (0.5 * self.beta).tan()
        };
        scale(add(self.t1, self.t2), 0.5 * self.dmd * rf)
    }

    /// The arc at distance `s` (0..=dMD) from its start.
    fn state(&self, s: f64) -> ArcState {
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
    fn straight_state(&self, s: f64) -> ArcState {
        let f = s / self.dmd;
        let d = sub(self.t2, self.t1);
        ArcState {
            offset: add(scale(self.t1, s), scale(d, 0.5 * s * f)),
            tangent: normalize(add(self.t1, scale(d, f))),
            curvature: [0.0; 3],
        }
    }
}

fn add(a: Vec3, b: Vec3) -> Vec3 {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

fn sub(a: Vec3, b: Vec3) -> Vec3 {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

fn scale(a: Vec3, k: f64) -> Vec3 {
    [a[0] * k, a[1] * k, a[2] * k]
}

fn dot(a: Vec3, b: Vec3) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn norm(a: Vec3) -> f64 {
    dot(a, a).sqrt()
}

fn normalize(a: Vec3) -> Vec3 {
    scale(a, 1.0 / norm(a))
}

#[cfg(test)]
mod tests {
    use super::*;

    const PAPER_RATE: f64 = 0.0524 / 30.0;

    fn paper() -> ProfileSpec {
        ProfileSpec {
            kickoff_md: 1290.0,
            landing_md: 2190.0,
            build_rate: PAPER_RATE,
            td_md: 4200.0,
            azimuth: 0.0,
        }
    }

    fn paper_delta() -> f64 {
        PAPER_RATE * 900.0
    }

    fn paper_radius() -> f64 {
        1.0 / PAPER_RATE
    }

    fn horizontal(p: &PathPoint) -> f64 {
        p.north.hypot(p.east)
    }

    fn station(md: f64, inc_deg: f64, azi_deg: f64) -> Station {
        Station {
            md,
            inc: inc_deg.to_radians(),
            azi: azi_deg.to_radians(),
        }
    }

    /// Into (-pi, pi], for comparing azimuths.
    fn wrap_pi(a: f64) -> f64 {
        let w = wrap_azimuth(a);
        if w > PI {
            w - TAU
        } else {
            w
        }
    }

    fn assert_close(a: f64, b: f64, tol: f64, what: &str) {
        assert!((a - b).abs() <= tol, "{what}: {a} vs {b} (tol {tol})");
    }

    fn assert_vec_close(a: Vec3, b: Vec3, tol: f64, what: &str) {
        assert!(norm(sub(a, b)) <= tol, "{what}: {a:?} vs {b:?} (tol {tol})");
    }

    /// A 3D well whose arcs change inclination and azimuth together.
    fn three_d() -> Trajectory {
        Trajectory::from_stations(vec![
            station(0.0, 0.0, 0.0),
            station(200.0, 5.0, 20.0),
            station(500.0, 35.0, 80.0),
            station(800.0, 60.0, 150.0),
            station(1100.0, 85.0, 250.0),
        ])
        .unwrap()
    }

    /// MDs strictly inside each interval, away from stations where one-sided
    /// derivatives differ.
    fn interior_mds(t: &Trajectory) -> Vec<f64> {
        t.stations()
            .windows(2)
            .flat_map(|w| {
                let (a, b) = (w[0].md, w[1].md);
                (1..10).map(move |k| a + (b - a) * (k as f64 - 0.5) / 9.0)
            })
            .collect()
    }

    fn err(text: &str) -> TrajectoryError {
        Trajectory::from_survey_csv(text).unwrap_err()
    }

    fn profile_err(p: ProfileSpec) -> TrajectoryError {
        Trajectory::from_profile(&p).unwrap_err()
    }

    #[test]
    fn paper_profile_landing_matches_closed_form() {
        let t = Trajectory::from_profile(&paper()).unwrap();
        let (delta, r) = (paper_delta(), paper_radius());
        let p = t.point(2190.0);
        assert_close(p.inc, delta, 1e-12, "landing inc");
        assert!(
            (p.inc.to_degrees() - 90.06).abs() < 0.01,
            "{}",
            p.inc.to_degrees()
        );
        assert_close(p.tvd, 1290.0 + r * delta.sin(), 1e-9, "landing tvd");
        assert_close(
            horizontal(&p),
            r * (1.0 - delta.cos()),
            1e-9,
            "landing displacement",
        );
    }

    #[test]
    fn paper_profile_td_follows_the_hold() {
        let t = Trajectory::from_profile(&paper()).unwrap();
        let (delta, r) = (paper_delta(), paper_radius());
        let p = t.point(4200.0);
        assert_close(t.td(), 4200.0, 0.0, "td");
        assert_close(
            p.tvd,
            1290.0 + r * delta.sin() + 2010.0 * delta.cos(),
            1e-9,
            "td tvd",
        );
        let disp = r * (1.0 - delta.cos()) + 2010.0 * delta.sin();
        assert_close(horizontal(&p), disp, 1e-9, "td displacement");
        assert_close(p.inc, delta, 1e-12, "td inc");
    }

    #[test]
    fn paper_profile_curvature_by_section() {
        let t = Trajectory::from_profile(&paper()).unwrap();
        for md in [0.0, 500.0, 1289.9] {
            assert_eq!(t.point(md).k_b, 0.0, "vertical at {md}");
        }
        for md in [1290.0, 1300.0, 1700.0, 2189.9] {
            let p = t.point(md);
            assert_close(p.k_b, PAPER_RATE, 1e-15, "build k_b");
            assert_close(p.k_alpha, PAPER_RATE, 1e-12, "build k_alpha");
            assert_close(norm(p.curvature), PAPER_RATE, 1e-15, "build |curvature|");
        }
        for md in [2190.0, 3000.0, 4200.0] {
            assert_eq!(t.point(md).k_b, 0.0, "lateral at {md}");
        }
    }

    #[test]
    fn paper_profile_integral_of_sin_inc_is_the_displacement() {
        let t = Trajectory::from_profile(&paper()).unwrap();
        let (delta, r) = (paper_delta(), paper_radius());
        // Midpoint rule, 1 m steps.
        let integral: f64 = (0..4200).map(|k| t.point(k as f64 + 0.5).inc.sin()).sum();
        let expected = r * (1.0 - delta.cos()) + 2010.0 * delta.sin();
        assert!(
            ((integral - expected) / expected).abs() < 1e-6,
            "{integral} vs {expected}"
        );
    }

    #[test]
    fn tvd_between_is_exact_on_arcs() {
        let t = Trajectory::from_profile(&paper()).unwrap();
        let (delta, r) = (paper_delta(), paper_radius());
        assert_close(
            t.tvd_between(1290.0, 2190.0),
            r * delta.sin(),
            1e-9,
            "build tvd",
        );
        let theta = PAPER_RATE * 300.0;
        assert_close(
            t.tvd_between(1290.0, 1590.0),
            r * theta.sin(),
            1e-9,
            "partial build",
        );
        assert_close(
            t.tvd_between(2190.0, 1290.0),
            -r * delta.sin(),
            1e-9,
            "reversed",
        );
        assert_close(
            t.tvd_between(-10.0, 1000.0),
            1000.0,
            1e-12,
            "clamped vertical",
        );
    }

    #[test]
    fn sampled_survey_reproduces_the_profile() {
        let spec = ProfileSpec {
            azimuth: 37f64.to_radians(),
            ..paper()
        };
        let exact = Trajectory::from_profile(&spec).unwrap();
        let mut csv = String::from("md_m,inc_deg,azi_deg\n");
        for k in 0..=140 {
            let md = 30.0 * k as f64;
            let inc = (PAPER_RATE * (md - 1290.0)).clamp(0.0, paper_delta());
            csv.push_str(&format!("{md},{},37\n", inc.to_degrees()));
        }
        let sampled = Trajectory::from_survey_csv(&csv).unwrap();
        assert_eq!(sampled.stations().len(), 141);
        for k in 0..=600 {
            let md = 7.0 * k as f64;
            let (a, b) = (exact.point(md), sampled.point(md));
            let (ra, rb) = ([a.north, a.east, a.tvd], [b.north, b.east, b.tvd]);
            assert_vec_close(ra, rb, 1e-6, &format!("position at {md}"));
            assert_close(a.k_b, b.k_b, 1e-12, "k_b");
        }
    }

    #[test]
    fn azimuth_wraps_across_north() {
        let csv = "md_m,inc_deg,azi_deg\n0,90,359\n100,90,1\n";
        let t = Trajectory::from_survey_csv(csv).unwrap();
        let end = t.point(100.0);
        let dogleg = t.point(50.0).k_b * 100.0;
        assert_close(dogleg.to_degrees(), 2.0, 1e-9, "dogleg deg");
        assert!(end.north > 99.99, "north {}", end.north);
        assert!(end.east.abs() < 1e-6, "east {}", end.east);
        let mid = t.point(50.0);
        assert!(wrap_pi(mid.azi).abs() < 1e-9, "mid azi {}", mid.azi);
        assert_close(
            mid.k_phi,
            2f64.to_radians() / 100.0,
            1e-12,
            "k_phi (right turn)",
        );
        assert!(mid.curvature[1] > 0.0, "turning towards east at north");
    }

    #[test]
    fn three_d_arc_satisfies_frenet_identities() {
        let t = three_d();
        for md in interior_mds(&t) {
            let p = t.point(md);
            assert_close(norm(p.tangent), 1.0, 1e-12, "|t|");
            assert_close(dot(p.tangent, p.curvature), 0.0, 1e-12, "t . c");
            assert_close(norm(p.curvature), p.k_b, 1e-12, "|c| = k_b");
            let identity = (p.k_alpha.powi(2) + (p.k_phi * p.inc.sin()).powi(2)).sqrt();
            assert_close(identity, p.k_b, 1e-12, "k_b identity");
            assert_vec_close(
                p.tangent,
                unit_tangent(p.inc, p.azi),
                1e-12,
                "t from angles",
            );
        }
    }

    #[test]
    fn three_d_arc_derivatives_match_finite_differences() {
        let t = three_d();
        let h = 1e-4;
        for md in interior_mds(&t) {
            let (p, a, b) = (t.point(md), t.point(md - h), t.point(md + h));
            let dt = scale(sub(b.tangent, a.tangent), 0.5 / h);
            assert_vec_close(p.curvature, dt, 1e-6, "curvature vs d tangent");
            let dr = scale(
                sub([b.north, b.east, b.tvd], [a.north, a.east, a.tvd]),
                0.5 / h,
            );
            assert_vec_close(p.tangent, dr, 1e-6, "tangent vs d position");
            assert_close(p.k_alpha, (b.inc - a.inc) * 0.5 / h, 1e-6, "k_alpha");
            assert_close(p.k_phi, wrap_pi(b.azi - a.azi) * 0.5 / h, 1e-6, "k_phi");
        }
    }

    #[test]
    fn build_curvature_points_up_and_along_azimuth() {
        let az = 45f64.to_radians();
        let t = Trajectory::from_profile(&ProfileSpec {
            azimuth: az,
            ..paper()
        })
        .unwrap();
        // Strictly inside and below 90 deg: at the kickoff the curvature is horizontal,
        // and past 90 deg (the paper lands at 90.06) it points slightly back.
        for md in [1290.5, 1500.0, 2000.0, 2100.0] {
            let c = t.point(md).curvature;
            assert!(c[2] < 0.0, "down component {} at {md}", c[2]);
            assert!(
                c[0] * az.cos() + c[1] * az.sin() > 0.0,
                "along azimuth at {md}"
            );
            assert_close(c[0] * az.sin() - c[1] * az.cos(), 0.0, 1e-15, "planar");
        }
    }

    #[test]
    fn station_positions_match_arc_ends() {
        let t = Trajectory::from_stations(vec![
            station(0.0, 0.0, 0.0),
            station(1000.0, 0.0, 0.0),
            station(1500.0, 1e-5, 10.0),
            station(2000.0, 30.0, 350.0),
            station(2400.0, 170.0, 200.0),
            station(2500.0, 170.0, 200.0),
            station(3000.0, 10.0, 15.0),
        ])
        .unwrap();
        for (i, arc) in t.arcs.iter().enumerate() {
            let end = add(t.positions[i], arc.state(arc.dmd).offset);
            assert_vec_close(end, t.positions[i + 1], 1e-9, &format!("arc {i} end"));
            assert_vec_close(arc.state(arc.dmd).tangent, arc.t2, 1e-12, "arc end tangent");
        }
        // Just below each station must agree with the station itself.
        for s in &t.stations()[1..] {
            let (a, b) = (t.point(s.md - 1e-9), t.point(s.md));
            assert_vec_close(
                [a.north, a.east, a.tvd],
                [b.north, b.east, b.tvd],
                1e-8,
                "continuity",
            );
        }
    }

    #[test]
    fn dogleg_matches_the_field_notes_formula() {
        let pairs = [
            (10.0, 20.0, 30.0, 40.0),
            (90.0, 359.0, 90.0, 1.0),
            (5.0, 0.0, 175.0, 180.0),
        ];
        for (i1, a1, i2, a2) in pairs {
            let (a, b) = (station(0.0, i1, a1), station(1.0, i2, a2));
            let arc = Arc::between(&a, &b);
            let cos_b = (b.inc - a.inc).cos()
                - a.inc.sin() * b.inc.sin() * (1.0 - wrap_pi(b.azi - a.azi).cos());
            assert_close(arc.beta, cos_b.clamp(-1.0, 1.0).acos(), 1e-9, "dogleg");
        }
    }

    #[test]
    fn point_clamps_md_to_the_well() {
        let t = three_d();
        assert_eq!(t.point(-5.0), t.point(0.0));
        assert_eq!(t.point(1e9), t.point(1100.0));
        assert_eq!(t.point(1e9).md, 1100.0);
        assert!(t.point(f64::NAN).tvd.is_nan());
    }

    #[test]
    fn vertical_points_report_heading_azimuth_and_build_rate() {
        let az = 120f64.to_radians();
        let t = Trajectory::from_profile(&ProfileSpec {
            azimuth: az,
            ..paper()
        })
        .unwrap();
        let top = t.point(100.0);
        assert_close(top.azi, az, 1e-12, "vertical-section azimuth");
        assert_eq!((top.k_phi, top.k_alpha, top.inc), (0.0, 0.0, 0.0));
        let kickoff = t.point(1290.0);
        assert_close(kickoff.azi, az, 1e-12, "kickoff azimuth");
        assert_eq!(kickoff.k_alpha, kickoff.k_b);
        assert_eq!(kickoff.k_phi, 0.0);
    }

    #[test]
    fn drop_to_vertical_at_td_decreases_inclination() {
        let t = Trajectory::from_stations(vec![station(0.0, 20.0, 60.0), station(100.0, 0.0, 0.0)])
            .unwrap();
        let td = t.point(100.0);
        assert!(td.inc.abs() < 1e-12);
        assert_close(td.k_alpha, -td.k_b, 1e-15, "k_alpha at td");
        assert_close(td.azi, 60f64.to_radians(), 1e-9, "incoming azimuth");
        assert_close(t.point(99.0).k_alpha, -td.k_b, 1e-12, "k_alpha above td");
    }

    #[test]
    fn straight_inclined_interval_is_a_line() {
        let t =
            Trajectory::from_stations(vec![station(0.0, 30.0, 200.0), station(50.0, 30.0, 200.0)])
                .unwrap();
        let p = t.point(20.0);
        let expected = scale(unit_tangent(30f64.to_radians(), 200f64.to_radians()), 20.0);
        assert_vec_close([p.north, p.east, p.tvd], expected, 1e-12, "line");
        assert_eq!((p.k_b, p.curvature), (0.0, [0.0; 3]));
    }

    #[test]
    fn profile_build_to_180_is_a_semicircle() {
        let spec = ProfileSpec {
            kickoff_md: 0.0,
            landing_md: PI * 100.0,
            build_rate: 0.01,
            td_md: PI * 100.0,
            azimuth: 0.0,
        };
        let t = Trajectory::from_profile(&spec).unwrap();
        assert_eq!(
            t.stations().len(),
            3,
            "split build, no kickoff or hold station"
        );
        let end = t.point(t.td());
        assert_close(end.tvd, 0.0, 1e-9, "back at surface depth");
        assert_close(end.north, 200.0, 1e-9, "diameter");
        assert_close(end.inc, PI, 1e-9, "pointing up");
    }

    #[test]
    fn csv_accepts_spaces_crlf_comments_and_any_order() {
        let a = Trajectory::from_survey_csv(
            "\u{feff}# survey\r\n md_m , inc_deg , azi_deg \r\n\r\n0,0,0\r\n  # mid\r\n100, 10 ,45\r\n",
        )
        .unwrap();
        let b = Trajectory::from_survey_csv("azi_deg,md_m,inc_deg\n0,0,0\n45,100,10").unwrap();
        assert_eq!(a.stations(), b.stations());
        assert_eq!(a.stations()[1], station(100.0, 10.0, 45.0));
        let w = Trajectory::from_survey_csv("md_m,inc_deg,azi_deg\n0,0,-90\n10,0,720\n").unwrap();
        assert_close(
            w.stations()[0].azi,
            1.5 * PI,
            1e-12,
            "negative azimuth wrapped",
        );
        assert_eq!(w.stations()[1].azi, 0.0);
    }

    #[test]
    fn csv_garbage_never_panics() {
        let fixed = [
            "",
            "\u{0}\u{ff}",
            "md_m,inc_deg,azi_deg",
            " md_m , inc_deg , azi_deg ",
            "md_m,inc_deg,azi_deg\r\n0,0,0\r\n",
            ",,,\n,,,",
            "md_m,inc_deg,azi_deg\n0,0,0\n1e308,180,1e308\n",
            "md_m,inc_deg,azi_deg\n0,0,0\n1e-300,90,0\n",
            "\r\r\r",
            "md_m,inc_deg,azi_deg\n0,0,0\n0.1,180,0\n",
        ];
        for text in fixed {
            if let Ok(t) = Trajectory::from_survey_csv(text) {
                let _ = t.point(t.td() * 0.5);
            }
        }
        // Deterministic pseudo-random text from CSV-ish characters and bytes.
        let alphabet: Vec<char> = "0123456789.,-+e#\n\r nanifmd_incazideg\u{0}\u{ff}é"
            .chars()
            .collect();
        let mut state: u64 = 0x2545_f491_4f6c_dd1d;
        for _ in 0..3000 {
            let mut text = String::from(if state & 1 == 0 {
                "md_m,inc_deg,azi_deg\n"
            } else {
                ""
            });
            for _ in 0..(state % 60) {
                state ^= state << 13;
                state ^= state >> 7;
                state ^= state << 17;
                text.push(alphabet[(state % alphabet.len() as u64) as usize]);
            }
            if let Ok(t) = Trajectory::from_survey_csv(&text) {
                let p = t.point(t.td() * 0.37);
                assert!(p.k_b.is_finite() && p.tvd.is_finite(), "{text:?}");
            }
        }
    }

    #[test]
    fn csv_rejects_missing_header() {
        for text in ["", "\n  \n# only a comment\n"] {
            assert_eq!(err(text), TrajectoryError::MissingHeader);
        }
        assert!(err("").to_string().contains("md_m,inc_deg,azi_deg"));
    }

    #[test]
    fn csv_rejects_bad_header() {
        let e = err("md,inc\n0,0\n");
        assert!(
            matches!(e, TrajectoryError::BadHeader { line: 1, .. }),
            "{e:?}"
        );
        assert_eq!(
            e.to_string(),
            "survey line 1: header must be md_m,inc_deg,azi_deg, found \"md,inc\""
        );
        let dup = err("# c\nmd_m,md_m,inc_deg,azi_deg\n");
        assert!(
            matches!(dup, TrajectoryError::BadHeader { line: 2, .. }),
            "{dup:?}"
        );
    }

    #[test]
    fn csv_rejects_extra_columns() {
        let e = err("md_m,inc_deg,tvd_m,azi_deg,dls\n");
        assert_eq!(
            e,
            TrajectoryError::ExtraColumns {
                line: 1,
                names: vec!["tvd_m".into(), "dls".into()]
            }
        );
        let msg = e.to_string();
        assert!(
            msg.contains("survey line 1") && msg.contains("tvd_m") && msg.contains("dls"),
            "{msg}"
        );
    }

    #[test]
    fn csv_rejects_wrong_field_count() {
        let e = err("md_m,inc_deg,azi_deg\n0,0,0\n\n# c\n30,1\n");
        assert_eq!(
            e,
            TrajectoryError::WrongFieldCount {
                line: 5,
                expected: 3,
                found: 2
            }
        );
        assert_eq!(e.to_string(), "survey line 5: expected 3 values, found 2");
    }

    #[test]
    fn csv_rejects_non_numbers() {
        let e = err("md_m,inc_deg,azi_deg\n0,0,0\n30,abc,0\n");
        assert!(
            matches!(
                e,
                TrajectoryError::NotANumber {
                    line: 3,
                    field: "inc_deg",
                    ..
                }
            ),
            "{e:?}"
        );
        assert_eq!(
            e.to_string(),
            "survey line 3: inc_deg = \"abc\" is not a number"
        );
    }

    #[test]
    fn csv_rejects_non_finite() {
        let e = err("md_m,inc_deg,azi_deg\n0,0,0\n30,1,NaN\n");
        assert!(
            matches!(
                e,
                TrajectoryError::NonFinite {
                    field: "azi_deg",
                    ..
                }
            ),
            "{e:?}"
        );
        assert!(
            e.to_string().starts_with("survey line 3: azi_deg = NaN"),
            "{e}"
        );
        let e = err("md_m,inc_deg,azi_deg\n0,0,0\ninf,1,0\n");
        assert!(e.to_string().contains("survey line 3: md_m = inf"), "{e}");
    }

    #[test]
    fn csv_rejects_inclination_out_of_range() {
        for (bad, shown) in [("190", "190"), ("-0.5", "-0.5")] {
            let e = err(&format!("md_m,inc_deg,azi_deg\n0,0,0\n30,{bad},0\n"));
            assert!(
                matches!(e, TrajectoryError::InclinationOutOfRange { .. }),
                "{e:?}"
            );
            let msg = e.to_string();
            assert!(
                msg.starts_with(&format!("survey line 3: inc_deg = {shown} ")),
                "{msg}"
            );
            assert!(msg.contains("[0, 180]"), "{msg}");
        }
    }

    #[test]
    fn csv_rejects_non_increasing_md() {
        let e = err("md_m,inc_deg,azi_deg\n0,0,0\n500,1,0\n400,2,0\n");
        assert_eq!(
            e.to_string(),
            "survey line 4: md_m = 400 is not greater than the previous station's 500 \
             (measured depth must increase strictly)"
        );
        let equal = err("md_m,inc_deg,azi_deg\n0,0,0\n500,1,0\n500,2,0\n");
        assert!(
            matches!(equal, TrajectoryError::MdNotIncreasing { .. }),
            "{equal:?}"
        );
    }

    #[test]
    fn csv_rejects_first_md_not_zero() {
        let e = err("md_m,inc_deg,azi_deg\n12.5,0,0\n30,1,0\n");
        assert!(matches!(e, TrajectoryError::FirstMdNotZero { .. }), "{e:?}");
        let msg = e.to_string();
        assert!(
            msg.starts_with("survey line 2: md_m = 12.5") && msg.contains("must be 0"),
            "{msg}"
        );
    }

    #[test]
    fn csv_rejects_too_few_stations() {
        assert_eq!(
            err("md_m,inc_deg,azi_deg\n"),
            TrajectoryError::TooFewStations { found: 0 }
        );
        let e = err("md_m,inc_deg,azi_deg\n0,0,0\n");
        assert_eq!(e, TrajectoryError::TooFewStations { found: 1 });
        assert!(e.to_string().contains("found 1 station"), "{e}");
    }

    #[test]
    fn stations_errors_name_the_index() {
        let nan = Trajectory::from_stations(vec![
            station(0.0, 0.0, 0.0),
            Station {
                inc: f64::NAN,
                ..station(10.0, 0.0, 0.0)
            },
        ]);
        let e = nan.unwrap_err();
        assert!(
            matches!(
                e,
                TrajectoryError::NonFinite {
                    at: StationRef::Index(1),
                    field: "inc_deg",
                    ..
                }
            ),
            "{e:?}"
        );
        assert!(
            e.to_string().starts_with("station index 1: inc_deg = NaN"),
            "{e}"
        );
        let steep =
            Trajectory::from_stations(vec![station(0.0, 0.0, 0.0), station(10.0, 200.0, 0.0)]);
        let msg = steep.unwrap_err().to_string();
        assert!(msg.starts_with("station index 1: inc_deg = 200 "), "{msg}");
        assert!(Trajectory::from_stations(vec![]).is_err());
    }

    #[test]
    fn rejects_a_180_degree_dogleg() {
        let e = err("md_m,inc_deg,azi_deg\n0,90,0\n100,90,180\n");
        assert!(
            matches!(
                e,
                TrajectoryError::DoglegTooLarge {
                    at: StationRef::Line(3),
                    ..
                }
            ),
            "{e:?}"
        );
        assert!(
            e.to_string().contains("survey line 3: dogleg of 180 deg"),
            "{e}"
        );
    }

    #[test]
    fn profile_rejects_kickoff_below_landing() {
        let e = profile_err(ProfileSpec {
            kickoff_md: 2500.0,
            ..paper()
        });
        assert!(
            matches!(e, TrajectoryError::KickoffNotAboveLanding { .. }),
            "{e:?}"
        );
        assert_eq!(
            e.to_string(),
            "profile: kickoff_md_m = 2500 must be less than landing_md_m = 2190"
        );
    }

    #[test]
    fn profile_rejects_negative_kickoff() {
        let e = profile_err(ProfileSpec {
            kickoff_md: -1.0,
            ..paper()
        });
        assert_eq!(e, TrajectoryError::KickoffNegative { kickoff_md_m: -1.0 });
        assert!(e.to_string().contains("kickoff_md_m = -1"), "{e}");
    }

    #[test]
    fn profile_rejects_td_above_landing() {
        let e = profile_err(ProfileSpec {
            td_md: 2000.0,
            ..paper()
        });
        assert!(matches!(e, TrajectoryError::TdAboveLanding { .. }), "{e:?}");
        assert_eq!(
            e.to_string(),
            "profile: td_md_m = 2000 must be at least landing_md_m = 2190"
        );
    }

    #[test]
    fn profile_rejects_non_positive_build_rate() {
        let e = profile_err(ProfileSpec {
            build_rate: -1f64.to_radians() / 30.0,
            ..paper()
        });
        assert!(
            matches!(e, TrajectoryError::BuildRateNotPositive { .. }),
            "{e:?}"
        );
        assert!(
            e.to_string().contains("build_rate_deg_per_30m = -1 "),
            "{e}"
        );
        assert!(Trajectory::from_profile(&ProfileSpec {
            build_rate: 0.0,
            ..paper()
        })
        .is_err());
    }

    #[test]
    fn profile_rejects_landing_inclination_over_180() {
        // 7 deg/30 m over 900 m lands at 210 deg.
        let e = profile_err(ProfileSpec {
            build_rate: 7f64.to_radians() / 30.0,
            ..paper()
        });
        assert!(
            matches!(e, TrajectoryError::LandingInclinationTooLarge { .. }),
            "{e:?}"
        );
        let msg = e.to_string();
        assert!(
            msg.contains("of 210 deg") && msg.contains("build_rate_deg_per_30m = 7 "),
            "{msg}"
        );
        assert!(
            msg.contains("= 900 m") && msg.contains("exceeds 180 deg"),
            "{msg}"
        );
        // Exactly 180 deg is allowed.
        let flip = ProfileSpec {
            build_rate: 6f64.to_radians() / 30.0,
            ..paper()
        };
        assert!(Trajectory::from_profile(&flip).is_ok());
    }

    #[test]
    fn profile_rejects_non_finite() {
        let e = profile_err(ProfileSpec {
            azimuth: f64::NAN,
            ..paper()
        });
        assert_eq!(
            e.to_string(),
            "profile: azimuth_deg = NaN is not finite (NaN and infinity are not allowed)"
        );
        let e = profile_err(ProfileSpec {
            td_md: f64::INFINITY,
            ..paper()
        });
        assert!(
            matches!(
                e,
                TrajectoryError::ProfileNonFinite {
                    field: "td_md_m",
                    ..
                }
            ),
            "{e:?}"
        );
    }
}
