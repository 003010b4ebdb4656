//! Axial vibration grades: the paper's Table 1 (Baker Hughes INTEQ).
//!
//! | grade | axial RMS (g) | colour | evaluation |
//! |-------|---------------|--------|------------|
//! | 0     | [0.0, 0.5)    | green  | safe       |
//! | 1     | [0.5, 1.0)    | green  | safe       |
//! | 2     | [1.0, 2.0)    | yellow | caution    |
//! | 3     | [2.0, 3.0)    | yellow | caution    |
//! | 4     | [3.0, 5.0)    | red    | danger     |
//! | 5     | [5.0, 8.0)    | red    | danger     |
//! | 6     | [8.0, 15.0)   | red    | danger     |
//! | 7     | [15.0, inf)   | red    | danger     |
//!
//! The plant grades its RMS profile with it, the controller uses the same
//! thresholds for its safe band, and reports count time per grade.

use std::fmt;

/// Lower RMS bound of each grade, in g; grade `i` covers `[LOWER_G[i], LOWER_G[i+1])`.
pub const LOWER_G: [f64; 8] = [0.0, 0.5, 1.0, 2.0, 3.0, 5.0, 8.0, 15.0];

/// Number of grades (0..=7).
pub const COUNT: usize = LOWER_G.len();

/// The evaluation a grade carries in Table 1.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Evaluation {
    Safe,
    Caution,
    Danger,
}

impl Evaluation {
    pub fn as_str(self) -> &'static str {
        match self {
            Evaluation::Safe => "safe",
            Evaluation::Caution => "caution",
            Evaluation::Danger => "danger",
        }
    }

    /// The colour marking of Table 1.
    pub fn colour(self) -> &'static str {
        match self {
            Evaluation::Safe => "green",
            Evaluation::Caution => "yellow",
            Evaluation::Danger => "red",
        }
    }
}

/// A vibration grade 0..=7.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct Grade(u8);

impl Grade {
    /// The grade of an axial RMS acceleration in g. Non-finite or negative
    /// input is graded 7: an estimate that cannot be trusted is not safe.
    pub fn from_rms_g(rms_g: f64) -> Grade {
        if !(rms_g.is_finite() && rms_g >= 0.0) {
            return Grade(7);
        }
        let idx = LOWER_G.iter().rposition(|&lo| rms_g >= lo).unwrap_or(0);
        Grade(idx as u8)
    }

    /// The grade with this number; `None` above 7.
    pub fn new(number: u8) -> Option<Grade> {
        (usize::from(number) < COUNT).then_some(Grade(number))
    }

    pub fn number(self) -> u8 {
        self.0
    }

    pub fn index(self) -> usize {
        usize::from(self.0)
    }

    /// RMS range of the grade in g, upper bound `f64::INFINITY` for grade 7.
    pub fn range_g(self) -> (f64, f64) {
        let i = self.index();
        let hi = LOWER_G.get(i + 1).copied().unwrap_or(f64::INFINITY);
        (LOWER_G[i], hi)
    }

    pub fn evaluation(self) -> Evaluation {
        match self.0 {
            0 | 1 => Evaluation::Safe,
            2 | 3 => Evaluation::Caution,
            _ => Evaluation::Danger,
        }
    }

    /// All grades, lowest first.
    pub fn all() -> impl Iterator<Item = Grade> {
        (0..COUNT as u8).map(Grade)
    }
}

impl fmt::Display for Grade {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bounds_are_half_open() {
        assert_eq!(Grade::from_rms_g(0.0).number(), 0);
        assert_eq!(Grade::from_rms_g(0.499_999).number(), 0);
        assert_eq!(Grade::from_rms_g(0.5).number(), 1);
        assert_eq!(Grade::from_rms_g(1.0).number(), 2);
        assert_eq!(Grade::from_rms_g(1.999).number(), 2);
        assert_eq!(Grade::from_rms_g(2.0).number(), 3);
        assert_eq!(Grade::from_rms_g(4.9).number(), 4);
        assert_eq!(Grade::from_rms_g(7.9).number(), 5);
        assert_eq!(Grade::from_rms_g(14.9).number(), 6);
        assert_eq!(Grade::from_rms_g(15.0).number(), 7);
        assert_eq!(Grade::from_rms_g(1e9).number(), 7);
    }

    #[test]
    fn untrustworthy_estimates_are_not_safe() {
        assert_eq!(Grade::from_rms_g(f64::NAN).number(), 7);
        assert_eq!(Grade::from_rms_g(-1.0).number(), 7);
        assert_eq!(Grade::from_rms_g(f64::INFINITY).number(), 7);
    }

    #[test]
    fn evaluations_match_table_1() {
        let evals: Vec<_> = Grade::all().map(|g| g.evaluation().as_str()).collect();
        assert_eq!(
            evals,
            ["safe", "safe", "caution", "caution", "danger", "danger", "danger", "danger"]
        );
        assert_eq!(Grade::new(3).unwrap().range_g(), (2.0, 3.0));
        assert_eq!(Grade::new(7).unwrap().range_g().1, f64::INFINITY);
        assert!(Grade::new(8).is_none());
    }
}
