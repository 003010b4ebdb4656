//! What is wrong with a survey or a profile, in the CSV/TOML key names and
//! units (degrees, m).

use std::fmt;

use surfvib_shared::checks::shown_rounded;

use super::survey::HEADER_TEXT;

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
