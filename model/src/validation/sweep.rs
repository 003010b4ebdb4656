//! Check 10: The paper's amplitude x frequency sweep (Table 2, Figs. 7-8): per case
//! mean WOB, std, RMS and grade by depth, and the paper's three claims on
//! the optimal frequency, the near-bit grade and where grade 3 occurs.

use surfvib_shared::grade::Grade;

use super::{
    friction_name, kn, num, paper_config, run_offline, spec_of, sweep_cell_name, Entry, Quality,
    Verdict, SECTION_SWEEP,
};
use crate::offline::RunResult;

/// The paper's frequencies, Hz.
pub const FREQUENCIES: [f64; 7] = [0.5, 1.0, 5.0, 10.0, 20.0, 25.0, 30.0];

/// The paper's amplitudes, kN.
pub const AMPLITUDES: [f64; 3] = [10.0, 20.0, 30.0];

fn times(q: Quality) -> (f64, f64) {
    (q.pick(30.0, 8.0), q.pick(10.0, 3.0))
}

fn run_case(amplitude_kn: f64, frequency_hz: f64, q: Quality) -> RunResult {
    let mut cfg = paper_config();
    cfg.operation.amplitude_kn = amplitude_kn;
    cfg.operation.frequency_hz = if amplitude_kn > 0.0 {
        frequency_hz
    } else {
        10.0
    };
    let (duration, settle) = times(q);
    run_offline(&spec_of(&cfg), duration, settle).0
}

/// Grade by depth as the paper's Table 2 writes it: "0~1230: 0, ~1755: 1".
pub fn intervals(r: &RunResult) -> String {
    r.profile
        .grade_intervals()
        .into_iter()
        .enumerate()
        .map(|(i, (a, b, g))| {
            if i == 0 {
                format!("{a:.0}~{b:.0}: {}", g.number())
            } else {
                format!("~{b:.0}: {}", g.number())
            }
        })
        .collect::<Vec<_>>()
        .join(", ")
}

/// Total string length in each grade: "0: 1230 m, 1: 2970 m".
pub fn length_by_grade(r: &RunResult) -> String {
    let mut total = [0.0f64; surfvib_shared::grade::COUNT];
    for (a, b, g) in r.profile.grade_intervals() {
        total[g.index()] += b - a;
    }
    total
        .iter()
        .enumerate()
        .filter(|(_, &l)| l > 0.0)
        .map(|(g, l)| format!("{g}: {l:.0} m"))
        .collect::<Vec<_>>()
        .join(", ")
}

fn max_grade(r: &RunResult) -> Grade {
    r.profile
        .grades()
        .into_iter()
        .max()
        .unwrap_or(Grade::from_rms_g(0.0))
}

fn near_bit_grade(r: &RunResult) -> Grade {
    Grade::from_rms_g(r.profile.rms_near_bit_g())
}

/// A sweep cell; `with_note` puts the set-up in the note (once per report).
fn cell(amplitude_kn: f64, frequency_hz: f64, r: &RunResult, q: Quality, with_note: bool) -> Entry {
    let s = &r.stats;
    let (duration, settle) = times(q);
    let note = if with_note {
        format!(
            "every sweep cell: paper case ({}, 60 kN nominal), {} s, statistics after {} s; \
             grade from the largest 1 s running RMS (AC) per node; near bit = within 30 m of the bit; \
             envelope: the vibrator limit that cut the force longest and the share of the \
             statistics time any limit did (- none, ideal: no envelope)",
            friction_name(paper_config().friction.model),
            num(duration),
            num(settle)
        )
    } else {
        String::new()
    };
    Entry::new(
        SECTION_SWEEP,
        sweep_cell_name(amplitude_kn, frequency_hz),
        "",
        format!(
            "mean WOB: {} | WOB std: {:.2} kN | ROP: {:.2} m/h | rms max: {:.3} g | near-bit rms: {:.3} g | \
             near-bit grade: {} | max grade: {} | envelope: {} | length by grade: {} | grades: {}",
            kn(s.wob_mean),
            s.wob_std / 1e3,
            s.rop_mean * 3600.0,
            r.profile.rms_max_g(),
            r.profile.rms_near_bit_g(),
            near_bit_grade(r).number(),
            max_grade(r).number(),
            r.vibrator
                .map_or("ideal".to_string(), |(_, sat)| sat.describe(s.time)),
            length_by_grade(r),
            intervals(r)
        ),
        Verdict::Info,
        note,
    )
}

/// The no-vibration column of Table 2.
pub fn baseline(q: Quality) -> Vec<Entry> {
    let r = run_case(0.0, 0.0, q);
    vec![cell(0.0, 0.0, &r, q, true)]
}

/// One amplitude across the paper's frequencies, with the three claims.
pub fn amplitude(amplitude_kn: f64, q: Quality) -> Vec<Entry> {
    let results: Vec<RunResult> = FREQUENCIES
        .iter()
        .map(|&f| run_case(amplitude_kn, f, q))
        .collect();
    let mut out: Vec<Entry> = FREQUENCIES
        .iter()
        .zip(&results)
        .map(|(&f, r)| cell(amplitude_kn, f, r, q, false))
        .collect();
    let a = num(amplitude_kn);

    // Optimal frequency.
    let means: Vec<f64> = results.iter().map(|r| r.stats.wob_mean).collect();
    let best = (0..means.len())
        .max_by(|&i, &j| means[i].total_cmp(&means[j]))
        .unwrap_or(0);
    let at10 = FREQUENCIES.iter().position(|&f| f == 10.0).unwrap_or(0);
    let listing = FREQUENCIES
        .iter()
        .zip(&means)
        .map(|(f, m)| format!("{} Hz {:.1}", num(*f), m / 1e3))
        .collect::<Vec<_>>()
        .join(", ");
    out.push(Entry::new(
        SECTION_SWEEP,
        format!("{a} kN: frequency of the highest mean WOB"),
        "\"There is an optimal frequency for a given case (10 Hz in this paper)\"",
        format!(
            "{} Hz ({}); at 10 Hz {}",
            num(FREQUENCIES[best]),
            kn(means[best]),
            kn(means[at10])
        ),
        Verdict::trend(best == at10),
        {
            let rising_from = (0..means.len())
                .find(|&i| means[i..].windows(2).all(|w| w[1] > w[0]))
                .unwrap_or(means.len() - 1);
            if best != at10 && rising_from + 1 < means.len() && best == means.len() - 1 {
                format!(
                    "mean WOB (kN) by frequency: {listing}; it rises with every step in frequency \
                     from {} Hz up to {} Hz, the highest swept: no optimum inside the swept range",
                    num(FREQUENCIES[rising_from]),
                    num(FREQUENCIES[FREQUENCIES.len() - 1])
                )
            } else {
                format!("mean WOB (kN) by frequency: {listing}")
            }
        },
    ));

    // Near-bit grade.
    let nb: Vec<Grade> = results.iter().map(near_bit_grade).collect();
    let nb_list = FREQUENCIES
        .iter()
        .zip(&results)
        .zip(&nb)
        .map(|((f, r), g)| {
            format!(
                "{} Hz: {} ({:.2} g)",
                num(*f),
                g.number(),
                r.profile.rms_near_bit_g()
            )
        })
        .collect::<Vec<_>>()
        .join(", ");
    out.push(Entry::new(
        SECTION_SWEEP,
        format!("{a} kN: near-bit grade"),
        "\"the drill-string near bit is all in the caution (two grade) state\"",
        nb_list,
        Verdict::trend(nb.iter().all(|g| g.number() == 2)),
        "near-bit RMS: the largest 1 s running RMS within 30 m of the bit",
    ));

    // Where grade >= 3 occurs.
    let hot: Vec<(f64, String)> = FREQUENCIES
        .iter()
        .zip(&results)
        .filter(|(_, r)| max_grade(r).number() >= 3)
        .map(|(&f, r)| {
            let hot: Vec<(f64, f64, Grade)> = r
                .profile
                .grade_intervals()
                .into_iter()
                .filter(|(_, _, g)| g.number() >= 3)
                .collect();
            let length: f64 = hot.iter().map(|(a, b, _)| b - a).sum();
            let from = hot.first().map_or(0.0, |h| h.0);
            let to = hot.last().map_or(0.0, |h| h.1);
            let top = hot.iter().map(|h| h.2.number()).max().unwrap_or(0);
            (
                f,
                format!(
                    "{} Hz: {length:.0} m of string (in {} intervals within {from:.0}~{to:.0} m), \
                     up to grade {top}",
                    num(f),
                    hot.len()
                ),
            )
        })
        .collect();
    let expected_hot: Vec<f64> = if amplitude_kn >= 30.0 {
        FREQUENCIES
            .iter()
            .copied()
            .filter(|&f| !(1.0..=25.0).contains(&f))
            .collect()
    } else {
        Vec::new()
    };
    let hot_f: Vec<f64> = hot.iter().map(|(f, _)| *f).collect();
    out.push(Entry::new(
        SECTION_SWEEP,
        format!("{a} kN: where grade 3 or more occurs"),
        "\"Only when the amplitude of the exciting force equals 30 kN and the frequency is lower \
         than 1 Hz or more than 25 Hz, is it certain that the well section is in the caution \
         (three grade) state\"",
        if hot.is_empty() {
            "nowhere".to_string()
        } else {
            hot.iter()
                .map(|(_, s)| s.as_str())
                .collect::<Vec<_>>()
                .join("; ")
        },
        Verdict::trend(hot_f == expected_hot),
        format!(
            "expected at {}: {}",
            a,
            if expected_hot.is_empty() {
                "no frequency".to_string()
            } else {
                expected_hot
                    .iter()
                    .map(|f| format!("{} Hz", num(*f)))
                    .collect::<Vec<_>>()
                    .join(", ")
            }
        ),
    ));
    out
}
