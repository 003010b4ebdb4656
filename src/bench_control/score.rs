//! Scoring, free of I/O: what "safe" means, settle time, total variation,
//! runs of several seeds folded into one summary, the oracle and the
//! ranking.
//!
//! **Safe** (the definition every report states): zero time at grade 3 or
//! above, and under 1% of the time at grade 2, of the largest running RMS
//! anywhere along the string (ground truth). With several seeds a case is
//! safe only if every seed is, and its safety figures are the worst seed's;
//! WOB, ROP and the command variation are means over the seeds.

use super::RunMetrics;

/// Grade 2 may take less than this fraction of the run and still be safe.
pub const MAX_GRADE2_FRACTION: f64 = 0.01;
/// The settle band: within this fraction of the final WOB.
pub const SETTLE_BAND: f64 = 0.05;
/// The final WOB is the mean over this last stretch of the run, s.
pub const FINAL_WINDOW_S: f64 = 5.0;
/// The adaptive law's target: this fraction of the oracle's WOB.
pub const TARGET_ORACLE_FRACTION: f64 = 0.95;

/// A grid setting is within the vibrator's envelope when the envelope cut
/// the commanded force for at most this fraction of the run (the start-up,
/// while the mount catches up with the string, may touch the stroke).
pub const MAX_ENVELOPE_BOUND_FRACTION: f64 = 0.01;

/// The definition of within the envelope, as the reports state it.
pub const WITHIN_ENVELOPE_DEFINITION: &str = "within the envelope = the vibrator's envelope (stroke, piston speed, force, power) cut the commanded force for at most 1% of the run; the oracle is the safe grid setting within the envelope with the most WOB";

/// The definition of safe, as the reports state it.
pub const SAFE_DEFINITION: &str = "safe = zero time at grade >= 3 (RMS >= 2 g) and under 1% of the time at grade 2 (1-2 g), of the largest running RMS anywhere along the string (ground truth); with several seeds, every seed";

/// Seconds at grade 2.
pub fn grade2_s(m: &RunMetrics) -> f64 {
    m.time_in_grade_s.get(2).copied().unwrap_or(0.0)
}

/// Seconds at grade 3 or above.
pub fn grade3plus_s(m: &RunMetrics) -> f64 {
    m.time_in_grade_s.iter().skip(3).sum()
}

/// `part` as a percentage of `whole` (0 for an empty run).
pub fn percent(part: f64, whole: f64) -> f64 {
    if whole > 0.0 {
        100.0 * part / whole
    } else {
        0.0
    }
}

/// Sum of the absolute steps between successive values.
pub fn total_variation(xs: &[f64]) -> f64 {
    xs.windows(2).map(|w| (w[1] - w[0]).abs()).sum()
}

/// Time to reach and stay within [`SETTLE_BAND`] of the final WOB: the
/// start of the first block after which every block mean is in the band.
/// The final WOB is the mean of the blocks of the last [`FINAL_WINDOW_S`].
/// None without blocks, or when the last block is still outside the band.
pub fn settle_time_s(blocks: &[f64], block_s: f64) -> Option<f64> {
    if blocks.is_empty() {
        return None;
    }
    let tail = ((FINAL_WINDOW_S / block_s).round() as usize).clamp(1, blocks.len());
    let last = &blocks[blocks.len() - tail..];
    let target = last.iter().sum::<f64>() / last.len() as f64;
    let band = SETTLE_BAND * target.abs();
    match blocks.iter().rposition(|b| (b - target).abs() > band) {
        None => Some(0.0),
        Some(i) if i + 1 == blocks.len() => None,
        Some(i) => Some((i + 1) as f64 * block_s),
    }
}

/// One case (a law, a grid setting, no vibration) on one scenario, over its seeds.
#[derive(Debug, Clone, PartialEq)]
pub struct Summary {
    pub seeds: usize,
    pub sim_time_s: f64,
    pub wob_mean_n: f64,
    pub rop_mean_m_s: f64,
    pub grade2_s: f64,
    pub grade2_percent: f64,
    pub grade3plus_s: f64,
    pub grade3plus_percent: f64,
    pub rms_peak_m_s2: f64,
    /// None if some seed never settled.
    pub settle_s: Option<f64>,
    pub tv_amplitude_n: f64,
    pub tv_frequency_hz: f64,
    pub watchdog_trips: u64,
    /// Share of the run the envelope cut the force, % (worst seed).
    pub envelope_bound_percent: f64,
}

impl Summary {
    /// [`SAFE_DEFINITION`].
    pub fn safe(&self) -> bool {
        self.grade3plus_s == 0.0 && self.grade2_percent < 100.0 * MAX_GRADE2_FRACTION
    }

    /// [`WITHIN_ENVELOPE_DEFINITION`]: the vibrator delivered what was set.
    pub fn within_envelope(&self) -> bool {
        self.envelope_bound_percent <= 100.0 * MAX_ENVELOPE_BOUND_FRACTION
    }
}

/// Folds the runs of one case's seeds (at least one).
pub fn summarize(runs: &[&RunMetrics], block_s: f64) -> Summary {
    let n = runs.len().max(1) as f64;
    let mean = |f: &dyn Fn(&RunMetrics) -> f64| runs.iter().map(|r| f(r)).sum::<f64>() / n;
    let worst = |f: &dyn Fn(&RunMetrics) -> f64| runs.iter().map(|r| f(r)).fold(0.0, f64::max);
    let settles: Vec<Option<f64>> = runs
        .iter()
        .map(|r| settle_time_s(&r.wob_blocks_n, block_s))
        .collect();
    Summary {
        seeds: runs.len(),
        sim_time_s: mean(&|r| r.sim_time_s),
        wob_mean_n: mean(&|r| r.wob_mean_n),
        rop_mean_m_s: mean(&|r| r.rop_mean_m_s),
        grade2_s: worst(&grade2_s),
        grade2_percent: worst(&|r| percent(grade2_s(r), r.sim_time_s)),
        grade3plus_s: worst(&grade3plus_s),
        grade3plus_percent: worst(&|r| percent(grade3plus_s(r), r.sim_time_s)),
        rms_peak_m_s2: worst(&|r| r.rms_peak_m_s2),
        settle_s: settles
            .iter()
            .try_fold(0.0, |acc: f64, s| s.map(|s| acc.max(s))),
        tv_amplitude_n: mean(&|r| r.tv_amplitude_n),
        tv_frequency_hz: mean(&|r| r.tv_frequency_hz),
        watchdog_trips: runs.iter().map(|r| r.watchdog_trips).max().unwrap_or(0),
        envelope_bound_percent: worst(&|r| percent(r.envelope_bound_s, r.sim_time_s)),
    }
}

/// The order to list cases in: safety first (every case with time at
/// grade 3 or above after every case without), then by mean WOB, highest
/// first; ties keep the input order.
pub fn ranking(cases: &[&Summary]) -> Vec<usize> {
    let mut order: Vec<usize> = (0..cases.len()).collect();
    order.sort_by(|&a, &b| {
        let (x, y) = (cases[a], cases[b]);
        (x.grade3plus_s > 0.0)
            .cmp(&(y.grade3plus_s > 0.0))
            .then(y.wob_mean_n.total_cmp(&x.wob_mean_n))
    });
    order
}

/// The oracle among the grid's settings: the safe one within the
/// vibrator's envelope with the most WOB (the first of equals). None when
/// no setting is both.
pub fn oracle(grid: &[&Summary]) -> Option<usize> {
    grid.iter()
        .enumerate()
        .filter(|(_, s)| s.safe() && s.within_envelope())
        .fold(None, |best: Option<(usize, f64)>, (i, s)| match best {
            Some((_, w)) if w >= s.wob_mean_n => best,
            _ => Some((i, s.wob_mean_n)),
        })
        .map(|(i, _)| i)
}

/// Whether a law meets the adaptive law's target on one scenario, and if
/// not, every reason.
pub fn target_misses(law: &Summary, oracle_wob_n: Option<f64>) -> Vec<String> {
    let mut why = Vec::new();
    match oracle_wob_n {
        None => why.push("no safe fixed setting on the grid, so no oracle to compare with".into()),
        Some(o) if law.wob_mean_n < TARGET_ORACLE_FRACTION * o => why.push(format!(
            "WOB {:.1}% of the oracle's (target >= {:.0}%)",
            percent(law.wob_mean_n, o),
            100.0 * TARGET_ORACLE_FRACTION
        )),
        Some(_) => {}
    }
    if law.grade3plus_s > 0.0 {
        why.push(format!(
            "{:.2} s at grade >= 3 (target 0)",
            law.grade3plus_s
        ));
    }
    if law.grade2_percent >= 100.0 * MAX_GRADE2_FRACTION {
        why.push(format!(
            "{:.2}% of the time at grade 2 (target < {:.0}%)",
            law.grade2_percent,
            100.0 * MAX_GRADE2_FRACTION
        ));
    }
    why
}

#[cfg(test)]
mod tests {
    use super::*;

    fn run(wob_kn: f64, grades_s: &[f64]) -> RunMetrics {
        let mut time_in_grade_s = vec![0.0; 8];
        time_in_grade_s[..grades_s.len()].copy_from_slice(grades_s);
        RunMetrics {
            sim_time_s: 100.0,
            wob_mean_n: wob_kn * 1e3,
            time_in_grade_s,
            ..RunMetrics::default()
        }
    }

    fn summary(r: &RunMetrics) -> Summary {
        summarize(&[r], 1.0)
    }

    #[test]
    fn a_law_at_grade_3_ranks_below_every_law_that_is_not() {
        let strong_but_grade3 = summary(&run(200.0, &[90.0, 9.0, 0.0, 1.0]));
        let weak = summary(&run(80.0, &[100.0]));
        let grade2_heavy = summary(&run(150.0, &[50.0, 0.0, 50.0]));
        let grade4 = summary(&run(190.0, &[99.9, 0.0, 0.0, 0.0, 0.1]));
        let order = ranking(&[&strong_but_grade3, &weak, &grade2_heavy, &grade4]);
        // Grade 2 is not penalised in the ranking (only in "safe").
        assert_eq!(order, [2, 1, 0, 3]);
        assert!(!strong_but_grade3.safe() && !grade4.safe() && !grade2_heavy.safe());
        assert!(weak.safe());
    }

    #[test]
    fn safe_means_no_grade_3_and_under_one_percent_at_grade_2() {
        assert!(summary(&run(1.0, &[99.01, 0.0, 0.99])).safe());
        assert!(!summary(&run(1.0, &[99.0, 0.0, 1.0])).safe());
        assert!(!summary(&run(1.0, &[99.999, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.001])).safe());
    }

    #[test]
    fn the_oracle_is_within_the_envelope() {
        let mut cut = run(200.0, &[100.0]);
        cut.envelope_bound_s = 1.5; // 1.5% of the 100 s run
        let mut touched = run(180.0, &[100.0]);
        touched.envelope_bound_s = 1.0; // the start-up's 1%: still within
        let free = run(170.0, &[100.0]);
        let (cut, touched, free) = (summary(&cut), summary(&touched), summary(&free));
        assert!(!cut.within_envelope() && touched.within_envelope());
        assert_eq!(oracle(&[&cut, &touched, &free]), Some(1));
        assert_eq!(oracle(&[&cut]), None);
    }

    #[test]
    fn the_oracle_is_the_safe_setting_with_most_wob() {
        let a = summary(&run(150.0, &[100.0]));
        let b = summary(&run(190.0, &[98.0, 0.0, 2.0]));
        let c = summary(&run(170.0, &[100.0]));
        let d = summary(&run(170.0, &[100.0]));
        assert_eq!(oracle(&[&a, &b, &c, &d]), Some(2));
        assert_eq!(oracle(&[&b]), None);
    }

    #[test]
    fn settle_time_is_when_wob_enters_the_band_for_good() {
        // Final WOB (last 5 blocks) 100.2; 94 is outside the 5% band, 96 inside.
        let blocks = [
            0.0, 50.0, 96.0, 94.0, 99.0, 101.0, 100.0, 100.0, 100.0, 100.0,
        ];
        assert_eq!(settle_time_s(&blocks, 1.0), Some(4.0));
        // Half-second blocks: the final window is then 10 blocks.
        let mut halves = vec![0.0; 10];
        halves.extend([100.0; 10]);
        assert_eq!(settle_time_s(&halves, 0.5), Some(5.0));
        assert_eq!(settle_time_s(&[100.0; 4], 1.0), Some(0.0));
        assert_eq!(settle_time_s(&[], 1.0), None);
        // Still moving at the end: never settled.
        let ramp: Vec<f64> = (0..20).map(|i| f64::from(i) * 10.0).collect();
        assert_eq!(settle_time_s(&ramp, 1.0), None);
    }

    #[test]
    fn total_variation_sums_every_step() {
        assert_eq!(total_variation(&[0.0, 10.0, 5.0, 5.0, 20.0]), 30.0);
        assert_eq!(total_variation(&[3.0]), 0.0);
        assert_eq!(total_variation(&[]), 0.0);
    }

    #[test]
    fn seeds_fold_into_means_and_worst_cases() {
        let a = run(100.0, &[99.5, 0.0, 0.5]);
        let mut b = run(120.0, &[98.0, 0.0, 2.0]);
        b.rms_peak_m_s2 = 12.0;
        let s = summarize(&[&a, &b], 1.0);
        assert_eq!(s.seeds, 2);
        assert_eq!(s.wob_mean_n, 110e3);
        assert_eq!((s.grade2_s, s.grade2_percent), (2.0, 2.0));
        assert_eq!(s.rms_peak_m_s2, 12.0);
        assert!(!s.safe(), "one unsafe seed makes the case unsafe");
    }

    #[test]
    fn the_target_names_every_miss() {
        let ok = summary(&run(96.0, &[100.0]));
        assert!(target_misses(&ok, Some(100e3)).is_empty());
        let bad = summary(&run(90.0, &[97.0, 0.0, 2.0, 1.0]));
        let why = target_misses(&bad, Some(100e3));
        assert_eq!(why.len(), 3, "{why:?}");
        assert!(why[0].contains("90.0% of the oracle"), "{why:?}");
        assert_eq!(target_misses(&ok, None).len(), 1);
    }
}
